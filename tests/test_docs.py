"""The documentation's cheap checks: README, the API page, the toctrees, the worked example.

The site itself is built by ``make docs`` (Sphinx with warnings as errors), not here.
"""

from __future__ import annotations

import importlib
import re
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest

import casteljau

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
README = ROOT / "README.md"
GUIDE = sorted((DOCS / "guide").glob("*.rst"))


def _conf_namespace() -> dict:
    """``api_names`` of docs/conf.py, without running Sphinx (``setup`` is not called)."""
    pytest.importorskip("matplotlib")
    return runpy.run_path(str(DOCS / "conf.py"))


def _toctree_entries(path: Path) -> set[str]:
    """The documents the toctrees of one page list, as paths relative to docs/."""
    entries = set()
    in_tree = False
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith(".. toctree::"):
            in_tree = True
            continue
        if in_tree:
            if not line.strip() or line.lstrip().startswith(":"):
                continue
            if not line.startswith("   "):
                in_tree = False
                continue
            entry = line.strip()
            if entry.startswith("/"):
                entries.add(entry.lstrip("/"))
            else:
                folder = path.parent.relative_to(DOCS)
                entries.add(str(folder / entry).replace("\\", "/"))
    return {str(Path(e)).replace("\\", "/") for e in entries}


def _normalise(entry: str) -> str:
    parts: list[str] = []
    for part in entry.split("/"):
        if part == "..":
            parts.pop()
        elif part not in ("", "."):
            parts.append(part)
    return "/".join(parts)


# -- README ---------------------------------------------------------------------------


def test_readme_is_a_front_page():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 150, f"README.md has {len(lines)} lines; the details go in docs/"


def _readme_python_blocks() -> list[str]:
    text = README.read_text(encoding="utf-8")
    return re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)


def test_readme_example_runs():
    blocks = _readme_python_blocks()
    assert blocks, "README.md has no python example"
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    result = namespace["result"]
    assert isinstance(result, casteljau.FitResult)
    assert result.converged
    points = namespace["points"]
    assert np.allclose(np.linalg.norm(points, axis=-1), 1.0)


def test_readme_links_point_to_files():
    text = README.read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    relative = [t for t in targets if "://" not in t and not t.startswith("mailto:")]
    assert relative, "README.md links nowhere into the docs"
    missing = [t for t in relative if not (ROOT / t).exists()]
    assert not missing, f"README.md links to missing files: {missing}"


# -- the site's sources -----------------------------------------------------------------


def test_api_page_lists_every_public_name():
    api_names = _conf_namespace()["api_names"]
    listed = api_names((DOCS / "api.rst").read_text(encoding="utf-8"))
    missing = [name for name in casteljau.__all__ if name not in listed]
    assert not missing, f"docs/api.rst lacks {missing}"
    assert len(listed) == len(set(listed)), "docs/api.rst lists a name twice"
    for name in listed:  # every entry resolves, as autosummary will need
        module, _, attribute = f"casteljau.{name}".rpartition(".")
        obj = getattr(importlib.import_module(module), attribute)
        assert obj.__doc__, f"casteljau.{name} has no docstring"


def test_api_names_parser_sees_the_blocks():
    api_names = _conf_namespace()["api_names"]
    text = ".. autosummary::\n   :toctree: generated\n\n   fit\n   Sphere\n\nText\n"
    assert api_names(text) == ["fit", "Sphere"]


def test_every_guide_page_is_in_a_toctree():
    assert len(GUIDE) >= 9
    listed: set[str] = set()
    for page in DOCS.rglob("*.rst"):
        if "_build" in page.parts or "_templates" in page.parts or "generated" in page.parts:
            continue
        listed |= {_normalise(e) for e in _toctree_entries(page)}
    for page in GUIDE:
        name = str(page.relative_to(DOCS).with_suffix("")).replace("\\", "/")
        assert name in listed, f"{name} is in no toctree"
    assert "accuracy" in listed, "docs/accuracy.md is in no toctree"
    assert "api" in listed and "gallery/index" in listed


def test_doc_references_point_to_pages():
    pages = {
        str(p.relative_to(DOCS).with_suffix("")).replace("\\", "/")
        for p in [*DOCS.glob("*.rst"), *DOCS.glob("*.md"), *GUIDE]
    }
    pages.add("gallery/index")  # made by sphinx-gallery at build time
    for page in [DOCS / "index.rst", DOCS / "api.rst", *GUIDE]:
        folder = page.parent.relative_to(DOCS)
        for target in re.findall(r":doc:`(?:[^`<]*<)?([^`>]+)>?`", page.read_text("utf-8")):
            if target.startswith("/"):
                name = target.lstrip("/")
            else:
                name = _normalise(str(folder / target).replace("\\", "/"))
            assert name in pages, f"{page.name}: :doc:`{target}` is no page"


def test_no_machine_paths_in_the_docs():
    sources = [README, DOCS / "index.rst", DOCS / "api.rst", DOCS / "conf.py", *GUIDE]
    sources += (DOCS / "guide").glob("*.py")
    for path in sources:
        text = path.read_text(encoding="utf-8")
        for marker in ["/" + folder + "/" for folder in ("work", "tmp", "home", "root")]:
            assert marker not in text, f"{path.name} mentions {marker}"


# -- the worked example of "Adding a manifold" ------------------------------------------


@pytest.fixture(scope="module")
def round_sphere():
    return runpy.run_path(str(DOCS / "guide" / "round_sphere.py"), run_name="round_sphere")


def test_new_manifold_example_matches_the_unit_sphere(round_sphere):
    on_unit, on_earth = round_sphere["demo"](r=6371.0)
    assert on_unit.converged and on_earth.converged
    assert on_earth.cost / on_unit.cost / 6371.0**2 == pytest.approx(1.0, rel=1e-8)
    times = np.linspace(0.0, 1.0, 7)
    assert np.max(np.abs(on_earth.curve(times) / 6371.0 - on_unit.curve(times))) < 1e-8


def test_new_manifold_passes_the_manifold_battery(round_sphere):
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        import test_manifolds as battery
    finally:
        sys.path.remove(str(ROOT / "tests"))
    m = round_sphere["RoundSphere"](2.0)
    battery.test_exp_log_inverse(m)
    battery.test_dist(m)
    battery.test_geodesic(m)
    battery.test_transport(m)
    battery.test_jacobi_scale_limits(m)
    battery.test_coincident_points(m)
    battery.test_batching(m)
    for t in battery.TIMES:
        battery.test_adjoint_geodesic(m, t)
    for degree in (2, 3):
        battery.test_objective_gradient(m, degree, 7.5)
        battery.test_objective_gradient(m, degree, np.inf)
