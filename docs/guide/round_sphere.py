"""A new manifold in a few lines: the sphere of radius r in ℝ³.

The geometry a manifold must supply is ``exp``, ``log``, ``inner``,
``transport_direction`` and ``jacobi_scale``, with the point checks ``check_point``,
``project``, ``to_tangent`` and ``random_point``.  Everything else (geodesics, distance,
transport between points, the adjoint differentials of a geodesic that the gradient is
built from) is derived in :class:`casteljau.Manifold`.
"""

from __future__ import annotations

import numpy as np

import casteljau
from casteljau import Manifold, beta_weight


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


class RoundSphere(Manifold):
    """The sphere of radius ``r`` in ℝ³: sectional curvature 1/r²."""

    ambient_metric = 1.0  # the metric is the ambient dot product

    def __init__(self, r: float = 1.0):
        self.r = float(r)
        self.point_shape = (3,)
        self.dim = 2

    # -- the geometry

    def exp(self, x, v):
        x, v = np.asarray(x, dtype=float), np.asarray(v, dtype=float)
        d = np.sqrt(_dot(v, v))[..., None] / self.r  # the angle travelled
        sinc = np.sinc(d / np.pi)  # sin(d)/d, 1 at d = 0
        return np.cos(d) * x + sinc * v

    def log(self, x, y):
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        c = _dot(x, y)[..., None] / self.r**2
        u = y - c * x
        s = np.sqrt(_dot(u, u))[..., None] / self.r
        if np.any((s < 1e-12) & (c < 0)):
            raise ValueError("RoundSphere.log: antipodal points")
        angle = np.arctan2(s, c)
        return self.r * angle * u / np.where(s > 0, self.r * s, 1.0)

    def inner(self, x, u, v):
        return _dot(u, v)

    def transport_direction(self, x, v, w):
        # along the great circle only the component of w along v turns
        x, v, w = (np.asarray(a, dtype=float) for a in (x, v, w))
        length = np.sqrt(_dot(v, v))[..., None]
        unit = v / np.where(length > 0, length, 1.0)
        d = length / self.r
        turned = (np.cos(d) - 1.0) * unit - np.sin(d) * x / self.r
        return w + _dot(w, unit)[..., None] * turned

    def jacobi_scale(self, x, v, w, s):
        # R(., v)v has eigenvalue 0 along v and |v|²/r² across it (paper, eq. (11))
        v, w = np.asarray(v, dtype=float), np.asarray(w, dtype=float)
        s = self.expand(s)
        v2 = _dot(v, v)[..., None]
        along = _dot(w, v)[..., None] / np.where(v2 > 0, v2, 1.0) * v
        return s * along + beta_weight(v2 / self.r**2, s) * (w - along)

    def cut_locus_margin(self, x, y):
        # optional, but a sphere has a cut locus: the antipode, at distance π r
        return np.pi * self.r - self.dist(x, y)

    # -- points and tangent vectors

    def check_point(self, x, atol=1e-8):
        x = self._as_points(x)  # shape, finite values
        error = np.abs(np.sqrt(_dot(x, x)) / self.r - 1.0)
        if np.any(error > atol):
            raise ValueError(f"{self!r}: points must have norm {self.r}")
        return x

    def project(self, x):
        x = np.asarray(x, dtype=float)
        return self.r * x / np.sqrt(_dot(x, x))[..., None]

    def to_tangent(self, x, v):
        x, v = np.asarray(x, dtype=float), np.asarray(v, dtype=float)
        return v - _dot(x, v)[..., None] * x / self.r**2

    def random_point(self, rng, size=()):
        size = (size,) if np.isscalar(size) else tuple(size)
        return self.project(rng.standard_normal((*size, 3)))

    def __repr__(self):
        return f"RoundSphere({self.r:g})"


def demo(r: float = 6371.0) -> tuple[casteljau.FitResult, casteljau.FitResult]:
    """Fit the same track on the unit sphere and on a sphere of radius ``r``."""
    t, unit_points = casteljau.datasets.typhoon_goni()
    lam = 10.0
    on_unit = casteljau.fit(casteljau.Sphere(2), unit_points, t=t, lam=lam)
    on_earth = casteljau.fit(RoundSphere(r), r * unit_points, t=t, lam=lam)
    return on_unit, on_earth


if __name__ == "__main__":
    on_unit, on_earth = demo()
    # distances scale by r, so the cost scales by r² and the curve by r
    print(on_earth.cost / on_unit.cost / 6371.0**2)  # 1.0
    times = np.linspace(0.0, 1.0, 5)
    print(np.max(np.abs(on_earth.curve(times) / 6371.0 - on_unit.curve(times))))  # ~1e-9
