"""The Bernstein basis of degree K: the flat Bézier curve, for the flat model and ℝⁿ."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

Array = np.ndarray


def bernstein(degree: int, u: ArrayLike) -> Array:
    r"""Bernstein polynomials :math:`\binom Kj u^j (1-u)^{K-j}`, shape ``(len(u), K + 1)``."""
    u = np.asarray(u, dtype=float)
    powers = np.ones((len(u), degree + 1))
    co_powers = np.ones((len(u), degree + 1))
    for j in range(1, degree + 1):  # products, not float powers
        powers[:, j] = powers[:, j - 1] * u
        co_powers[:, degree - j] = co_powers[:, degree - j + 1] * (1.0 - u)
    binomial = np.array([math.comb(degree, j) for j in range(degree + 1)], dtype=float)
    return binomial * powers * co_powers
