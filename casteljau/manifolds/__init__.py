"""Manifolds behind one interface (:class:`Manifold`)."""

from .base import Manifold, beta_weight
from .euclidean import Euclidean
from .power import Power
from .rotations import Rotations
from .sphere import Sphere

__all__ = ["Euclidean", "Manifold", "Power", "Rotations", "Sphere", "beta_weight"]
