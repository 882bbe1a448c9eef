"""What the fit_many tests share: small wiggly tracks on S² and the comparison of results."""

import numpy as np

import casteljau
from casteljau import FitResult


def track(k, m):
    """A wiggly track of ``m`` hourly fixes, different for each k."""
    t = 1.0 * np.arange(m)
    lon = 120.0 + 7 * k - 0.8 * np.arange(m) + 1.5 * np.sin(1.3 * np.arange(m) + k)
    lat = 10.0 + 3 * np.sin(k) + 0.5 * np.arange(m)
    return t, casteljau.lonlat_to_sphere(lon, lat)


def assert_same(results, expected):
    """Every result a FitResult equal to the expected one (cost to 1e-12, same convergence)."""
    assert len(results) == len(expected)
    for got, want in zip(results, expected, strict=True):
        assert isinstance(got, FitResult), got
        np.testing.assert_allclose(got.cost, want.cost, rtol=1e-12, atol=0)
        assert got.converged == want.converged and got.iterations == want.iterations
        np.testing.assert_allclose(
            got.curve.control_points, want.curve.control_points, rtol=0, atol=1e-12
        )


class RecordPid:
    """A callback that notes the process it runs in (a file named by its id in ``folder``)."""

    def __init__(self, folder):
        self.folder = str(folder)

    def __call__(self, *args):
        import os

        open(os.path.join(self.folder, str(os.getpid())), "a").close()
