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
    assert np.isfinite(out["final_cost"])
    assert out["final_cost"] < out["initial_cost"]
    assert out["iterations"] > 0
    if "error_fit" in out:  # the fitted curve is closer to the truth than the raw data
        assert out["error_fit"] < out["error_data"]


def test_examples_exist():
    assert len(EXAMPLES) >= 5
