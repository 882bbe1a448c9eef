"""Rotations: scipy ``Rotation`` or quaternions (scipy's scalar-last order by default) ↔
SO(3) matrices, and (quaternion, translation) pairs ↔ points of ``SpecialEuclidean(3)``."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..manifolds.base import Array
from ..manifolds.special_euclidean import SpecialEuclidean
from ..validation import first_index


def _is_rotation(obj: Any) -> bool:
    return type(obj).__module__.startswith("scipy.spatial.transform") and hasattr(obj, "as_matrix")


def quaternions_to_matrices(q: ArrayLike, scalar_first: bool = False) -> Array:
    r"""Rotation matrices ``(..., 3, 3)`` of quaternions ``(..., 4)``, normalised first.

    Order ``(x, y, z, w)`` as scipy (``scalar_first=True``: ``(w, x, y, z)``); ``q`` and
    ``-q`` give the same rotation.  A zero or non-finite quaternion raises ``ValueError``.
    For a unit quaternion :math:`(x, y, z, w)`,

    .. math::

        R = \begin{pmatrix}
            1 - 2(y^2 + z^2) & 2(xy - zw) & 2(xz + yw) \\
            2(xy + zw) & 1 - 2(x^2 + z^2) & 2(yz - xw) \\
            2(xz - yw) & 2(yz + xw) & 1 - 2(x^2 + y^2)
        \end{pmatrix}.

    Parameters
    ----------
    q : array_like, shape ``(..., 4)``
        Quaternions, not necessarily of unit norm.
    scalar_first : bool
        ``(w, x, y, z)`` order instead of scipy's ``(x, y, z, w)``.

    Returns
    -------
    ndarray, shape ``(..., 3, 3)``
        Rotation matrices, points of ``Rotations(3)``.

    Raises
    ------
    ValueError
        For a last axis not of length 4, or a zero or non-finite quaternion.

    See Also
    --------
    matrices_to_quaternions : The inverse.

    Examples
    --------
    A quarter turn about z, in both orders:

    >>> import numpy as np, casteljau
    >>> c = np.cos(np.pi / 4)
    >>> casteljau.quaternions_to_matrices([0, 0, c, c]).round(6) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    >>> bool(np.allclose(casteljau.quaternions_to_matrices([c, 0, 0, c], scalar_first=True),
    ...                  casteljau.quaternions_to_matrices([0, 0, c, c])))
    True
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,):
        raise ValueError(f"quaternions must have trailing shape (4,), got {q.shape}")
    norm = np.sqrt(np.sum(q * q, axis=-1))
    bad = ~(np.isfinite(norm) & (norm > 0))
    if np.any(bad):
        raise ValueError(f"quaternion {first_index(bad)} is zero or not finite")
    q = q / norm[..., None]
    if scalar_first:
        w, x, y, z = np.moveaxis(q, -1, 0)
    else:
        x, y, z, w = np.moveaxis(q, -1, 0)
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def rotations_to_matrices(rotations: Any, scalar_first: bool = False) -> Array:
    """SO(3) matrices from a scipy ``Rotation`` (one or a stack), quaternions or matrices.

    Quaternions have shape ``(..., 4)``, scalar-last as scipy unless ``scalar_first``;
    arrays of shape ``(..., 3, 3)`` are returned as float arrays.

    Parameters
    ----------
    rotations : scipy.spatial.transform.Rotation or array_like
        A ``Rotation``, quaternions ``(..., 4)`` or matrices ``(..., 3, 3)``.
    scalar_first : bool
        Quaternions in ``(w, x, y, z)`` order.

    Returns
    -------
    ndarray, shape ``(..., 3, 3)``
        Rotation matrices.

    Raises
    ------
    ValueError
        For an array of another shape, or a zero or non-finite quaternion.

    See Also
    --------
    matrices_to_rotation : Back to a scipy ``Rotation``.

    Examples
    --------
    >>> import casteljau
    >>> from scipy.spatial.transform import Rotation
    >>> turns = Rotation.from_euler("z", [[0], [90]], degrees=True)
    >>> casteljau.rotations_to_matrices(turns).shape
    (2, 3, 3)
    """
    if _is_rotation(rotations):
        return np.asarray(rotations.as_matrix(), dtype=float)
    arr = np.asarray(rotations, dtype=float)
    if arr.shape[-1:] == (4,):
        return quaternions_to_matrices(arr, scalar_first)
    if arr.shape[-2:] == (3, 3):
        return arr
    raise ValueError(
        "rotations must be a scipy Rotation, quaternions of shape (..., 4) or matrices of "
        f"shape (..., 3, 3), got shape {arr.shape}"
    )


def matrices_to_rotation(matrices: ArrayLike):
    """A scipy ``Rotation`` (a stack for ``(m, 3, 3)``) of SO(3) matrices, such as ``curve(t)``.

    Parameters
    ----------
    matrices : array_like, shape ``(3, 3)`` or ``(m, 3, 3)``
        Rotation matrices.

    Returns
    -------
    scipy.spatial.transform.Rotation
        One rotation, or a stack of ``m``.

    Raises
    ------
    ValueError
        For another shape.

    See Also
    --------
    rotations_to_matrices : The inverse.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> quarter = casteljau.quaternions_to_matrices([0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    >>> rotation = casteljau.matrices_to_rotation(quarter)
    >>> rotation.as_euler("xyz", degrees=True).round(6) + 0.0
    array([ 0.,  0., 90.])
    """
    from scipy.spatial.transform import Rotation

    m = np.asarray(matrices, dtype=float)
    if m.shape[-2:] != (3, 3) or m.ndim > 3:
        raise ValueError(f"need matrices of shape (3, 3) or (m, 3, 3), got {m.shape}")
    return Rotation.from_matrix(m)


def matrices_to_quaternions(
    matrices: ArrayLike, scalar_first: bool = False, continuous: bool = True
) -> Array:
    """Unit quaternions ``(..., 4)`` of SO(3) matrices.

    With ``continuous`` (default), signs are chosen along the first axis so that
    consecutive quaternions have a non-negative inner product (no jumps from ``q`` to
    ``-q`` in a resampled track); the first has a non-negative scalar part.

    Parameters
    ----------
    matrices : array_like, shape ``(..., 3, 3)``
        Rotation matrices (e.g. a fitted curve's points).
    scalar_first : bool
        Return ``(w, x, y, z)`` instead of scipy's ``(x, y, z, w)``.
    continuous : bool
        Choose the signs for continuity along the first axis.

    Returns
    -------
    ndarray, shape ``(..., 4)``
        Unit quaternions.

    Raises
    ------
    ValueError
        For matrices of another shape.

    See Also
    --------
    quaternions_to_matrices : The inverse.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> quarter = casteljau.quaternions_to_matrices([0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    >>> casteljau.matrices_to_quaternions(np.stack([np.eye(3), quarter])).round(6)
    array([[0.      , 0.      , 0.      , 1.      ],
           [0.      , 0.      , 0.707107, 0.707107]])
    >>> casteljau.matrices_to_quaternions(quarter, scalar_first=True).round(6)
    array([0.707107, 0.      , 0.      , 0.707107])
    """
    m = np.asarray(matrices, dtype=float)
    if m.shape[-2:] != (3, 3):
        raise ValueError(f"need matrices of shape (..., 3, 3), got {m.shape}")
    flat = m.reshape(-1, 3, 3)
    q = np.asarray(matrices_to_rotation(flat).as_quat()).reshape((*m.shape[:-2], 4))
    if continuous and q.ndim == 1:
        q = -q if q[3] < 0 else q
    elif continuous and len(q) > 0:
        flips = np.where(np.sum(q[1:] * q[:-1], axis=-1) < 0, -1.0, 1.0)
        sign = np.cumprod(np.concatenate([np.ones((1, *flips.shape[1:])), flips]), axis=0)
        sign = sign * np.where(q[0, ..., 3] < 0, -1.0, 1.0)
        q = q * sign[..., None]
    if scalar_first:
        q = np.concatenate([q[..., 3:], q[..., :3]], axis=-1)
    return q


def poses_to_se3(rotations: Any, translations: ArrayLike, scalar_first: bool = False) -> Array:
    """Points of ``SpecialEuclidean(3)``, flat ``(..., 12)``, from rotations and translations.

    ``rotations`` as for :func:`rotations_to_matrices` (a ``Rotation``, quaternions or
    matrices), ``translations`` of shape ``(..., 3)``.  The layout is
    ``(R.ravel(), p)`` (:meth:`SpecialEuclidean.point`).

    Parameters
    ----------
    rotations : scipy.spatial.transform.Rotation or array_like
        Orientations: a ``Rotation``, quaternions ``(..., 4)`` or matrices ``(..., 3, 3)``.
    translations : array_like, shape ``(..., 3)``
        Positions, one per rotation.
    scalar_first : bool
        Quaternions in ``(w, x, y, z)`` order.

    Returns
    -------
    ndarray, shape ``(..., 12)``
        Points of ``SpecialEuclidean(3)``.

    Raises
    ------
    ValueError
        For rotations or translations of the wrong shape, or different batch shapes.

    See Also
    --------
    se3_to_poses : The inverse.

    Examples
    --------
    >>> import casteljau
    >>> from scipy.spatial.transform import Rotation
    >>> turns = Rotation.from_euler("z", [[0], [90]], degrees=True)
    >>> poses = casteljau.poses_to_se3(turns, [[0, 0, 0], [1, 2, 3]])
    >>> poses.shape
    (2, 12)
    >>> quaternions, translations = casteljau.se3_to_poses(poses)
    >>> quaternions.round(6)
    array([[0.      , 0.      , 0.      , 1.      ],
           [0.      , 0.      , 0.707107, 0.707107]])
    >>> translations
    array([[0., 0., 0.],
           [1., 2., 3.]])
    """
    r = rotations_to_matrices(rotations, scalar_first)
    p = np.asarray(translations, dtype=float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"translations must have trailing shape (3,), got {p.shape}")
    if r.shape[:-2] != p.shape[:-1]:
        raise ValueError(
            f"rotations of batch shape {r.shape[:-2]} but translations of batch shape "
            f"{p.shape[:-1]}"
        )
    return SpecialEuclidean(3).point(r, p)


def se3_to_poses(points: ArrayLike, scalar_first: bool = False) -> tuple[Array, Array]:
    """Quaternions ``(..., 4)`` (continuous signs) and translations ``(..., 3)`` of SE(3) points.

    The inverse of :func:`poses_to_se3`, e.g. for a fitted curve's points
    ``curve(t)`` on ``SpecialEuclidean(3)``.

    Parameters
    ----------
    points : array_like, shape ``(..., 12)``
        Points of ``SpecialEuclidean(3)``.
    scalar_first : bool
        Return quaternions in ``(w, x, y, z)`` order.

    Returns
    -------
    quaternions : ndarray, shape ``(..., 4)``
        Unit quaternions, signs continuous along the first axis
        (:func:`matrices_to_quaternions`).
    translations : ndarray, shape ``(..., 3)``
        Positions.

    See Also
    --------
    poses_to_se3 : The inverse.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> pose = casteljau.poses_to_se3(np.eye(3), [1.0, 2.0, 3.0])
    >>> casteljau.se3_to_poses(pose)
    (array([0., 0., 0., 1.]), array([1., 2., 3.]))
    """
    se3 = SpecialEuclidean(3)
    r, p = se3.split(points)
    return matrices_to_quaternions(r, scalar_first), p
