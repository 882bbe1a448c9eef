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


AUTO = """
import json, sys, time
import casteljau
from casteljau.manifolds import _compiled, _sphere_kernels

t = [0.0, 3.0, 7.5, 9.0, 15.0, 18.0]
x = casteljau.lonlat_to_sphere([120, 121, 122.5, 123, 125, 126], [10, 10.5, 11, 12, 13, 13.2])
fits, first = [], None
deadline = time.monotonic() + float(sys.argv[1])
while True:
    ready = _compiled.ready()
    fits.append([casteljau.fit(casteljau.Sphere(2), x, t, lam=10.0).cost, ready])
    if ready or time.monotonic() > deadline:
        break
    time.sleep(0.5)
print(json.dumps({
    "fits": fits,
    "lock": _compiled.stamp_path().with_suffix(".lock").exists(),
    "compiled": type(_sphere_kernels.tree_level_kernel).__name__,
}))
"""


def run_auto(cache, wait: float) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "CASTELJAU_NUMBA"}
    env["NUMBA_CACHE_DIR"] = str(cache)
    out = subprocess.run(
        [sys.executable, "-c", AUTO, str(wait)], env=env, capture_output=True, text=True,
        timeout=600,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.splitlines()[-1])


@pytest.mark.skipif(find_spec("numba") is None, reason="numba not installed")
def test_by_default_the_first_fits_take_numpy_while_the_kernels_compile_aside(tmp_path):
    """Without CASTELJAU_NUMBA, a fresh cache: the fits run in NumPy at once and one
    background process compiles the kernels into the cache; the process switches to them
    once they are there, and a later process uses them from its first fit."""
    first = run_auto(tmp_path, wait=0)
    assert first["fits"][0][1] is False  # nothing compiled: NumPy
    assert first["lock"]  # and the compiler runs
    assert first["compiled"] == "_Lazy"
    waited = run_auto(tmp_path, wait=300)  # sees the compiler's stamp while it fits
    assert waited["fits"][-1][1] is True and waited["compiled"] == "CPUDispatcher"
    assert not waited["lock"]
    assert [p.suffix for p in tmp_path.glob("casteljau-kernels-*")] == [".ready"]
    later = run_auto(tmp_path, wait=0)
    assert later["fits"] == [[later["fits"][0][0], True]]  # the kernels from the first fit
    assert later["compiled"] == "CPUDispatcher"
    costs = [cost for run in (first, waited, later) for cost, _ in run["fits"]]
    assert max(costs) == pytest.approx(min(costs), rel=1e-9)  # the same fit either way


def test_a_failed_compiler_is_not_started_again(tmp_path, monkeypatch):
    from casteljau.manifolds import _compiled

    stamp = tmp_path / "casteljau-kernels-x.ready"
    stamp.with_suffix(".failed").write_text("Traceback ...")
    started = []
    monkeypatch.setattr(_compiled.subprocess, "Popen", lambda *a, **k: started.append(a))
    _compiled._start_compiler(stamp)
    assert started == [] and not stamp.with_suffix(".lock").exists()
    stamp.with_suffix(".failed").unlink()
    _compiled._start_compiler(stamp)  # no compiler ran here: it is started, once
    _compiled._start_compiler(stamp)
    assert len(started) == 1 and stamp.with_suffix(".lock").exists()
