"""Sphinx configuration of the casteljau documentation.

Build with ``make docs`` (the site lands in ``docs/_build/html``).  Besides the usual
configuration this file writes, before Sphinx reads the sources, the pages that come out
of the code itself into ``docs/_generated`` (not versioned):

* the paper's Figs 7–11 and the table of ``casteljau paper`` (``paper/``, about 10 s,
  redone only when a file of the package is newer than them);
* the help text of ``casteljau fit`` (``cli_fit_help.txt``).

It also checks that the API reference (``api.rst``) lists every name of
``casteljau.__all__`` and stops the build if one is missing.
"""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import casteljau

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
GENERATED = HERE / "_generated"

# -- project -------------------------------------------------------------------------

project = "casteljau"
author = "the casteljau authors"
copyright = "2026, the casteljau authors"
release = casteljau.__version__
version = release

# -- general -------------------------------------------------------------------------

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax served from the site itself: no network needed
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "myst_parser",
]
templates_path = ["_templates"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "_generated", "_templates", "guide/*.py", "Thumbs.db", ".DS_Store"]
# accuracy.md (written by benchmarks/accuracy.py) goes from its title straight to H3
suppress_warnings = ["myst.header"]
root_doc = "index"
language = "en"
default_role = "literal"  # `name` in the guide is code, as in the README

# -- API reference -------------------------------------------------------------------

autosummary_generate = True
autosummary_generate_overwrite = True
autodoc_typehints = "none"  # the numpydoc sections say the types
autodoc_member_order = "bysource"
autodoc_inherit_docstrings = True
numpydoc_show_class_members = False  # the class template lists the members
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

# -- gallery -------------------------------------------------------------------------

sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "gallery",
    "filename_pattern": r"\.py$",  # run every example at build time
    "ignore_pattern": r"__init__\.py",
    "image_scrapers": ("matplotlib",),
    "within_subsection_order": "FileNameSortKey",
    "abort_on_example_error": False,  # run them all, then fail listing the broken ones
    "only_warn_on_example_error": False,  # a broken example fails the build
    "download_all_examples": False,
    "backreferences_dir": None,
    "remove_config_comments": True,
    "show_memory": False,
    "show_signature": False,
    "reset_modules": ("matplotlib",),
}

# -- output --------------------------------------------------------------------------

html_theme = "pydata_sphinx_theme"
html_title = f"casteljau {release}"
html_static_path = ["_static"]
html_css_files = ["casteljau.css"]
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_sidebars = {"index": []}
html_show_sourcelink = False
html_copy_source = False

# -- pages made from the code --------------------------------------------------------


def _newest_source() -> float:
    package = ROOT / "src" / "casteljau"
    return max(path.stat().st_mtime for path in package.rglob("*.py"))


def write_paper_figures() -> None:
    """``casteljau paper --figures``: Figs 7–11, ``report.md`` and the table as reST."""
    from casteljau import experiments
    from casteljau.figures import FIGURES, write_figures

    folder = GENERATED / "paper"
    wanted = [folder / f"{name}.png" for name in FIGURES] + [folder / "table.rst"]
    if all(path.exists() for path in wanted):
        if min(path.stat().st_mtime for path in wanted) > _newest_source():
            return
    folder.mkdir(parents=True, exist_ok=True)
    rows = experiments.reproduce(print_table=lambda _line: None)
    write_figures(folder, rows=rows)
    notes = {case.name: case.note for case in experiments.cases()}
    lines = [
        ".. list-table::",
        "   :header-rows: 1",
        "",
        "   * - case",
        "     - paper",
        "     - casteljau",
        "     - rel. diff.",
        "     - note",
    ]
    for name, paper, ours, rel in rows:
        lines += [
            f"   * - {name}",
            f"     - {paper:.7g}",
            f"     - {ours:.9g}",
            f"     - {rel:.2e}",
            f"     - {notes.get(name, '')}",
        ]
    (folder / "table.rst").write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_cli_help() -> None:
    """The text of ``casteljau fit --help``, 88 columns wide."""
    from casteljau import cli

    GENERATED.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    previous = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "88"
    try:
        with contextlib.redirect_stdout(buffer), contextlib.suppress(SystemExit):
            cli.main(["fit", "--help"])
    finally:
        if previous is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = previous
    text = buffer.getvalue()
    path = GENERATED / "cli_fit_help.txt"
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


def api_names(text: str) -> list[str]:
    """The names listed under the ``autosummary`` directives of ``api.rst``."""
    names = []
    in_block = False
    for line in text.splitlines():
        if line.startswith(".. autosummary::"):
            in_block = True
            continue
        if in_block:
            if not line.strip() or line.lstrip().startswith(":"):
                continue
            if not line.startswith("   "):
                in_block = False
                continue
            names.append(line.strip())
    return names


def check_api_page() -> None:
    """Every name of ``casteljau.__all__`` must have its entry in api.rst.

    Names with a dot (``plot.plot_sphere``) are from submodules outside ``__all__``.
    """
    listed = set(api_names((HERE / "api.rst").read_text(encoding="utf-8")))
    missing = [name for name in casteljau.__all__ if name not in listed]
    unknown = sorted(name for name in listed - set(casteljau.__all__) if "." not in name)
    if missing or unknown:
        raise RuntimeError(
            f"docs/api.rst: missing from the reference {missing}; not in casteljau.__all__ "
            f"{unknown}"
        )


def setup(app) -> None:
    check_api_page()
    write_cli_help()
    write_paper_figures()
