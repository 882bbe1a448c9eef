"""Every script in ``examples/`` runs, lowers the cost from its starting curve, draws its
picture, and is a sphinx-gallery script (an rst title, cells, a main block)."""

from __future__ import annotations

import ast
import re
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.py"))


@pytest.fixture
def pyplot():
    """matplotlib's pyplot on the Agg backend, every figure closed afterwards."""
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    plt.close("all")
    yield plt
    plt.close("all")


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_and_improves(path, pyplot):
    namespace = runpy.run_path(str(path), run_name="example")  # not "__main__": no run yet
    out = namespace["main"](verbose=False)
    if out is None:  # an example on a data file that is not shipped, and absent here
        pytest.skip(f"{path.name}: its data file is absent")
    assert np.isfinite(out["final_cost"])
    assert out["final_cost"] < out["initial_cost"]
    # it optimised: iterations, or a start that was already converged (on ℝⁿ the default
    # start is the optimum; by GCV the last fit starts at the flat model's prediction)
    result = out.get("result")
    assert out["iterations"] > 0 or (result is not None and result.converged)
    if "error_fit" in out:  # the fitted curve is closer to the truth than the raw data
        assert out["error_fit"] < out["error_data"]
    # its picture: a figure with something drawn in every panel (drawing is cheap; the
    # fit above is what takes the time)
    figure = namespace["draw"](out)
    panels = [ax for ax in figure.get_axes() if ax.get_visible()]
    assert panels
    for ax in panels:
        assert ax.lines or ax.collections or ax.patches, f"{path.name}: an empty panel"
    figure.canvas.draw()


def test_examples_exist():
    assert len(EXAMPLES) >= 11


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_is_a_gallery_script(path):
    """What sphinx-gallery needs: a docstring opening with an rst title, text cells, and
    the run under ``if __name__ == "__main__":`` (it executes the file as ``__main__``,
    without ``__file__``); and what the tests call: ``main`` and ``draw``."""
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source)
    lines = (ast.get_docstring(tree, clean=False) or "").strip("\n").splitlines()
    assert len(lines) >= 3, f"{path.name}: no docstring with a title"
    title, underline = lines[0], lines[1]
    assert title.strip() and re.fullmatch(r"=+", underline), f"{path.name}: no rst title"
    assert len(underline) >= len(title), f"{path.name}: the title's underline is too short"
    assert re.search(r"^# %%\n# \S", source, re.M), f"{path.name}: no text cell"
    functions = {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}
    assert {"main", "draw"} <= functions
    guards = [
        node
        for node in tree.body
        if isinstance(node, ast.If) and "__main__" in ast.unparse(node.test)
    ]
    assert guards, f"{path.name}: no main block"
    assert "__file__" not in source, f"{path.name}: sphinx-gallery sets no __file__"
    assert "plt.close" not in source, f"{path.name}: the gallery captures open figures"


@pytest.mark.parametrize("name", ["euclidean_smoothing", "hyperbolic_gaussians"])
def test_main_block_leaves_figures_open(name, pyplot, monkeypatch):
    """Run as sphinx-gallery does (as ``__main__``, no arguments, Agg): the figures stay
    open for its scraper, and nothing is written."""
    path = next(p for p in EXAMPLES if p.stem == name)
    monkeypatch.setattr(sys, "argv", [str(path)])
    monkeypatch.setattr(pyplot, "show", lambda *args, **kwargs: None)
    runpy.run_path(str(path), run_name="__main__")
    assert len(pyplot.get_fignums()) >= 1


@pytest.mark.parametrize("name", ["sphere_typhoon_goni", "euclidean_smoothing"])
def test_example_writes_its_picture(name, tmp_path, pyplot):
    path = next(p for p in EXAMPLES if p.stem == name)
    out = tmp_path / "sub" / f"{name}.png"
    runpy.run_path(str(path), run_name="example")["main"](verbose=False, out=str(out))
    assert out.read_bytes()[:4] == b"\x89PNG" and out.stat().st_size > 10_000
    assert not pyplot.get_fignums()  # written and closed
