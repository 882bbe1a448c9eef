"""Every script in ``examples/`` runs and lowers the cost from its starting curve."""

from __future__ import annotations

import runpy
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_and_improves(path):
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


def test_examples_exist():
    assert len(EXAMPLES) >= 9


@pytest.mark.parametrize("name", ["sphere_typhoon_goni", "euclidean_smoothing"])
def test_example_writes_its_picture(name, tmp_path):
    pytest.importorskip("matplotlib")
    path = next(p for p in EXAMPLES if p.stem == name)
    out = tmp_path / "sub" / f"{name}.png"
    runpy.run_path(str(path), run_name="example")["main"](verbose=False, out=str(out))
    assert out.read_bytes()[:4] == b"\x89PNG" and out.stat().st_size > 10_000
