"""Longitude and latitude (degrees or radians, latitude or colatitude) ↔ unit vectors on
S², and the longitude convention of a track, to give results back as the input had them."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..manifolds.base import Array
from ..validation import first_index

#: The Earth's mean radius in km: speeds and distances of lon/lat tracks on S².
EARTH_RADIUS_KM = 6371.0


def lonlat_to_sphere(
    lon: ArrayLike, lat: ArrayLike, degrees: bool = True, colatitude: bool = False
) -> Array:
    r"""Unit vectors :math:`(\cos\varphi\cos\lambda,\ \cos\varphi\sin\lambda,\ \sin\varphi)`.

    Converts longitudes :math:`\lambda` and latitudes :math:`\varphi` to points of
    ``Sphere(2)``, the data :func:`fit` takes; :func:`sphere_to_lonlat` converts back.

    .. math::

        x = \bigl(\cos\varphi\cos\lambda,\ \cos\varphi\sin\lambda,\ \sin\varphi\bigr)

    Parameters
    ----------
    lon, lat : array_like, broadcastable
        Longitudes :math:`\lambda` (any value, any convention) and latitudes
        :math:`\varphi` in [-90, 90] (or colatitudes :math:`90 - \varphi` in [0, 180]
        with ``colatitude=True``), in degrees, or radians with ``degrees=False``.
    degrees : bool
        Angles in degrees (default) or radians.
    colatitude : bool
        ``lat`` holds colatitudes (angles from the north pole).

    Returns
    -------
    ndarray, shape ``(*broadcast shape, 3)``
        Points on :math:`\mathbb S^2` (north pole ``(0, 0, 1)``, ``(1, 0, 0)`` at
        longitude 0 on the equator).

    Raises
    ------
    ValueError
        For a latitude out of range, or NaN / inf anywhere, naming the first bad row
        (and suggesting ``colatitude=True`` for a latitude in (90, 180]).

    See Also
    --------
    sphere_to_lonlat : The inverse.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> casteljau.lonlat_to_sphere([0, 90, 10], [0, 0, 90]).round(6) + 0.0
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    >>> np.round(casteljau.lonlat_to_sphere(45, 30), 6)
    array([0.612372, 0.612372, 0.5     ])
    """
    lon, lat = np.broadcast_arrays(np.asarray(lon, dtype=float), np.asarray(lat, dtype=float))
    quarter = 90.0 if degrees else np.pi / 2
    name = "colatitude" if colatitude else "latitude"
    lo, hi = (0.0, 2 * quarter) if colatitude else (-quarter, quarter)
    bad_lon = ~np.isfinite(lon)
    bad_lat = ~((lat >= lo) & (lat <= hi))  # also NaN
    bad = bad_lon | bad_lat
    if np.any(bad):
        i = first_index(bad)
        if bad_lon.ravel()[i]:
            raise ValueError(f"row {i}: longitude is {lon.ravel()[i]} (must be finite)")
        unit = "degrees" if degrees else "radians"
        value = lat.ravel()[i]
        hint = (
            "; pass colatitude=True if the column holds colatitudes"
            if not colatitude and hi < value <= 2 * hi
            else ""
        )
        raise ValueError(f"row {i}: {name} {value:g} is not in [{lo:g}, {hi:g}] ({unit}){hint}")
    if degrees:
        lon, lat = np.deg2rad(lon), np.deg2rad(lat)
    if colatitude:
        sin_lat, cos_lat = np.cos(lat), np.sin(lat)
    else:
        sin_lat, cos_lat = np.sin(lat), np.cos(lat)
    return np.stack([cos_lat * np.cos(lon), cos_lat * np.sin(lon), sin_lat], axis=-1)


def longitude_convention(lon: ArrayLike, degrees: bool = True) -> str | float:
    """The convention of a track's longitudes, for :func:`sphere_to_lonlat`.

    So that a fitted track can be given back in the longitudes its data came in:

    * ``"360"`` for a track in [0, 360), ``"180"`` for one in (-180, 180] (a track in
      both, i.e. in [0, 180], gets the one whose boundary it stays away from);
    * for an unwrapped track, continuous across 0 or ±180 and outside both ranges
      (say 350 → 370), the first longitude as a float: a *reference*, so that points
      converted back continue the track continuously from there.

    Parameters
    ----------
    lon : array_like
        The track's longitudes (NaN and inf are ignored).
    degrees : bool
        Degrees (default) or radians.

    Returns
    -------
    str or float
        ``"180"``, ``"360"``, or a reference longitude; ``"180"`` for no finite
        longitude.

    See Also
    --------
    sphere_to_lonlat : Takes the convention.

    Examples
    --------
    >>> import casteljau
    >>> casteljau.longitude_convention([10, 200, 350])
    '360'
    >>> casteljau.longitude_convention([-170, 10])
    '180'
    >>> casteljau.longitude_convention([350, 365, 370])  # unwrapped past 360
    350.0
    >>> points = casteljau.lonlat_to_sphere([350, 365, 370], [0, 0, 0])
    >>> casteljau.sphere_to_lonlat(points, convention=350.0)[0]
    array([350., 365., 370.])
    """
    lon = np.asarray(lon, dtype=float).ravel()
    lon = lon[np.isfinite(lon)]
    half = 180.0 if degrees else np.pi
    if lon.size == 0:
        return "180"
    in_360 = bool(np.all((lon >= 0) & (lon < 2 * half)))
    in_180 = bool(np.all((lon > -half) & (lon <= half)))
    jumps = bool(np.any(np.abs(np.diff(lon)) > half))
    if in_360 and in_180:
        return "360" if np.mean(lon) > half / 2 else "180"
    if in_360:
        return "360"
    if in_180:
        return "180"
    if jumps:  # wrapped, in neither range: the closer one
        return "360" if np.mean(lon) > 0 else "180"
    return float(lon[0])


def longitude_conventions(lon: ArrayLike, starts: ArrayLike, degrees: bool = True) -> list:
    """:func:`longitude_convention` of many tracks at once, track ``k`` being
    ``lon[starts[k]:starts[k + 1]]`` (finite, at least one longitude each).

    The same answers as one call per track: the tests of the ranges and the jumps are
    exact, and a track whose mean lies within rounding of a boundary (where a sum in
    another order could fall on the other side) gets its mean as ``numpy.mean`` has it.
    """
    lon = np.asarray(lon, dtype=float)
    starts = np.asarray(starts)
    if lon.size == 0:
        return ["180"] * max(len(starts) - 1, 0)
    half = 180.0 if degrees else np.pi
    first, count = starts[:-1], np.diff(starts)
    in_360 = np.logical_and.reduceat((lon >= 0) & (lon < 2 * half), first)
    in_180 = np.logical_and.reduceat((lon > -half) & (lon <= half), first)
    step = np.zeros(len(lon), dtype=bool)
    step[1:] = np.abs(np.diff(lon)) > half
    step[first] = False  # no jump between two tracks
    jumps = np.logical_or.reduceat(step, first)
    mean = np.add.reduceat(lon, first) / count
    for boundary in (half / 2, 0.0):
        for k in np.flatnonzero(np.abs(mean - boundary) <= 1e-9 * half):
            mean[k] = np.mean(lon[starts[k] : starts[k + 1]])
    out: list = []
    for k in range(len(first)):
        if in_360[k] and in_180[k]:
            out.append("360" if mean[k] > half / 2 else "180")
        elif in_360[k]:
            out.append("360")
        elif in_180[k]:
            out.append("180")
        elif jumps[k]:
            out.append("360" if mean[k] > 0 else "180")
        else:
            out.append(float(lon[first[k]]))
    return out


def sphere_to_lonlat(
    x: ArrayLike,
    degrees: bool = True,
    convention: str | float = "180",
    colatitude: bool = False,
) -> tuple[Array, Array]:
    r"""Longitudes and latitudes of unit vectors (inverse of :func:`lonlat_to_sphere`).

    With :math:`x = (x_1, x_2, x_3)`,
    :math:`\lambda = \operatorname{atan2}(x_2, x_1)` and
    :math:`\varphi = \operatorname{atan2}\bigl(x_3, \sqrt{x_1^2 + x_2^2}\bigr)`, the
    longitudes then put in the requested convention.

    Parameters
    ----------
    x : array_like, shape ``(..., 3)``
        Points on :math:`\mathbb S^2` (not checked; the direction is what counts).
    degrees : bool
        Degrees (default) or radians.
    convention : ``"180"``, ``"360"``, ``"unwrap"`` or float
        Longitudes in (-180, 180] (``"180"``) or [0, 360) (``"360"``); or continuous
        along the first axis (a track), ``numpy.unwrap``-ed, starting within half a turn
        of a reference longitude (a float, e.g. from :func:`longitude_convention`;
        ``"unwrap"`` is reference 0).
    colatitude : bool
        Return colatitudes (angle from the north pole) instead of latitudes.

    Returns
    -------
    lon : ndarray, shape ``(...)``
        Longitudes in the convention asked for (at the poles the longitude is
        arbitrary: ``arctan2(y, x)`` of rounding-level components).
    lat : ndarray, shape ``(...)``
        Latitudes (or colatitudes) from ``arctan2(z, hypot(x, y))``, accurate up to
        the poles.

    Raises
    ------
    ValueError
        For ``x`` whose last axis is not of length 3, or an unknown ``convention``.

    See Also
    --------
    lonlat_to_sphere : The inverse.
    longitude_convention : The convention of given longitudes.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> points = casteljau.lonlat_to_sphere([170, 190, 200], [10, 20, 30])
    >>> lon, lat = casteljau.sphere_to_lonlat(points)
    >>> lon.round(6), lat.round(6)
    (array([ 170., -170., -160.]), array([10., 20., 30.]))
    >>> casteljau.sphere_to_lonlat(points, convention="360")[0].round(6)
    array([170., 190., 200.])
    """
    x = np.asarray(x, dtype=float)
    if x.shape[-1:] != (3,):
        raise ValueError(f"points on S² must have trailing shape (3,), got {x.shape}")
    lon = np.arctan2(x[..., 1], x[..., 0])
    lat = np.arctan2(x[..., 2], np.hypot(x[..., 0], x[..., 1]))
    turn = 360.0 if degrees else 2 * np.pi
    if degrees:
        lon, lat = np.rad2deg(lon), np.rad2deg(lat)
    if colatitude:
        lat = turn / 4 - lat
    if isinstance(convention, str):
        if convention == "180":
            r = np.mod(turn / 2 - lon, turn)
            lon = turn / 2 - np.where(r >= turn, r - turn, r)
        elif convention == "360":
            lon = np.mod(lon, turn)
            lon = np.where(lon >= turn, lon - turn, lon)
        elif convention == "unwrap":
            lon = _unwrap(lon, 0.0, turn)
        else:
            raise ValueError(
                f'convention must be "180", "360", "unwrap" or a reference longitude, '
                f"got {convention!r}"
            )
    else:
        lon = _unwrap(lon, float(convention), turn)
    return lon, lat


def _unwrap(lon: Array, reference: float, turn: float) -> Array:
    """Continuous along axis 0, the first value within half a turn of ``reference``."""
    if lon.ndim == 0:
        return lon + turn * np.round((reference - lon) / turn)
    lon = np.unwrap(lon, period=turn, axis=0)
    return lon + turn * np.round((reference - lon[:1]) / turn)
