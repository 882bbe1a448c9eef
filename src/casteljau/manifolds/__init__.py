"""Manifolds behind one interface (:class:`Manifold`)."""

from .base import Manifold, beta_weight
from .euclidean import Euclidean
from .grassmann import Grassmann
from .hyperbolic import Hyperbolic
from .power import Power
from .product import Product
from .rotations import Rotations
from .spd import SPD
from .special_euclidean import SpecialEuclidean
from .sphere import Sphere

__all__ = ["Euclidean", "Manifold", "Power", "Rotations", "Sphere", "beta_weight"]
__all__ += ["SPD", "Grassmann", "Hyperbolic", "Product", "SpecialEuclidean"]
