r"""Conversions between the formats users have and the arrays the core works on.

* Longitude/latitude (degrees or radians, latitude or colatitude) ↔ unit vectors on
  :math:`\mathbb S^2`: :func:`lonlat_to_sphere`, :func:`sphere_to_lonlat`, and
  :func:`longitude_convention` (:func:`longitude_conventions` for many tracks) to give
  results back in the input's convention.
* Datetimes ↔ float times: :func:`to_float_times` and :class:`TimeAxis` (a unit and an
  origin).  ``numpy.datetime64``, Python ``datetime``, ISO-8601 strings and pandas
  ``Timestamp`` / ``DatetimeIndex`` / datetime ``Series`` are accepted; numbers pass
  through unchanged.
* Rotations: scipy ``Rotation`` or quaternions (scipy's scalar-last order by default)
  ↔ SO(3) matrices (:func:`rotations_to_matrices`, :func:`matrices_to_rotation`,
  :func:`matrices_to_quaternions`), and (quaternion, translation) pairs ↔ points of
  ``SpecialEuclidean(3)`` (:func:`poses_to_se3`, :func:`se3_to_poses`).
* :func:`as_manifold_points`: data cast to float64 and checked on the manifold; single
  precision data on the manifold to their precision are projected, not refused.
* :func:`prepare_inputs`: all of the above for ``fit`` / ``interpolate``.

One module per kind (:mod:`.lonlat`, :mod:`.times`, :mod:`.rotations`, :mod:`.inputs`).
Every conversion is exact to rounding both ways.  pandas is imported only when a
pandas object is passed; once it is loaded, many ISO-8601 strings are read in one
pandas call (to exactly the values of reading them one by one).
"""

from .inputs import as_manifold_points, prepare_inputs
from .lonlat import (
    EARTH_RADIUS_KM,
    longitude_convention,
    longitude_conventions,
    lonlat_to_sphere,
    sphere_to_lonlat,
)
from .rotations import (
    matrices_to_quaternions,
    matrices_to_rotation,
    poses_to_se3,
    quaternions_to_matrices,
    rotations_to_matrices,
    se3_to_poses,
)
from .times import TimeAxis, curve_times, to_float_times

__all__ = [
    "EARTH_RADIUS_KM",
    "TimeAxis",
    "as_manifold_points",
    "curve_times",
    "longitude_convention",
    "longitude_conventions",
    "lonlat_to_sphere",
    "matrices_to_quaternions",
    "matrices_to_rotation",
    "poses_to_se3",
    "prepare_inputs",
    "quaternions_to_matrices",
    "rotations_to_matrices",
    "se3_to_poses",
    "sphere_to_lonlat",
    "to_float_times",
]
