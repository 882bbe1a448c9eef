"""The compiled kernels are lazy, and the NumPy path (``CASTELJAU_NUMBA=0``) fits alone.

In fresh interpreters: whether the kernels are on is decided per process, and whether
numba is imported is seen only in a process that has not imported it yet.
"""

import json
import os
import subprocess
import sys
from importlib.util import find_spec

import numpy as np
import pytest

FITS = """
import json, sys
import numpy as np
import casteljau

rng = np.random.default_rng(0)
t = np.concatenate([[0.0], np.cumsum(rng.uniform(3.0, 9.0, 15))])
x = casteljau.Sphere(2).project(
    np.stack([np.cos(0.02 * t), np.sin(0.02 * t), 0.3 + 0.01 * rng.standard_normal(16)], -1)
)
R = casteljau.Rotations(3).exp(np.eye(3), 0.3 * np.array([[0, -1, 0.5], [1, 0, -1], [-0.5, 1, 0]]))
R = np.stack([np.linalg.matrix_power(R, k) for k in range(12)])
imported = "numba" in sys.modules
sphere = casteljau.fit(casteljau.Sphere(2), x, t)
rotations = casteljau.interpolate(casteljau.Rotations(3), R, np.arange(12.0) ** 1.2)
print(json.dumps({
    "imported_before_fit": imported,
    "imported_after_fit": "numba" in sys.modules,
    "sphere": [sphere.cost, float(sphere.lam), sphere.curve.control_points.tolist()],
    "rotations": [rotations.cost, rotations.curve.control_points.tolist()],
}))
"""


def run(numba: bool) -> dict:
    env = {**os.environ, "CASTELJAU_NUMBA": "1" if numba else "0"}
    out = subprocess.run(
        [sys.executable, "-c", FITS], env=env, capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.splitlines()[-1])


@pytest.mark.skipif(find_spec("numba") is None, reason="numba not installed")
def test_numpy_path_fits_like_the_kernels_without_importing_numba():
    compiled, alone = run(numba=True), run(numba=False)
    # numba is imported by the first kernel call, not by import casteljau
    assert not compiled["imported_before_fit"] and compiled["imported_after_fit"]
    assert not alone["imported_before_fit"] and not alone["imported_after_fit"]
    # the same fits: rounding-level differences may move a stopping test, not the optimum
    assert alone["sphere"][0] == pytest.approx(compiled["sphere"][0], rel=1e-8)
    assert alone["sphere"][1] == pytest.approx(compiled["sphere"][1], rel=1e-3)
    np.testing.assert_allclose(alone["sphere"][2], compiled["sphere"][2], atol=1e-6)
    assert alone["rotations"][0] == pytest.approx(compiled["rotations"][0], rel=1e-8)
    np.testing.assert_allclose(alone["rotations"][1], compiled["rotations"][1], atol=1e-6)
