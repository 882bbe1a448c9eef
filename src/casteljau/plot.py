"""Pictures of fitted curves, in the look of the paper's figures (matplotlib, optional).

``pip install casteljau[plot]`` installs matplotlib; ``import casteljau`` works without
it, and these functions raise ``ImportError`` saying what to install.  Each takes a
:class:`~casteljau.FitResult` (data and curve) or a :class:`~casteljau.BezierCurve`,
draws into ``ax`` (a new figure when ``None``) and returns the axes (the figure is
``ax.figure``):

* :func:`plot_sphere` -- the sphere with the data, the curve, its control points and
  the junction tangents :math:`\\log_{p_i} b_i^\\pm` (paper, Figs 3, 8–10);
* :func:`plot_lonlat` -- tracks on a longitude/latitude map, continuous across the
  date line;
* :func:`plot_speed` -- the speed :math:`\\|\\mathbf B'(t)\\|` along ``t`` and the
  first-order differences :math:`d(\\mathbf B(s_j), \\mathbf B(s_{j+1}))/\\Delta s` of
  the paper's Figs 7b–10b;
* :func:`plot_frames` -- orientations on SO(3) (or rigid motions on SE(3)) as frames of
  three coloured axes along the curve (paper, Fig. 11).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .convert import EARTH_RADIUS_KM, sphere_to_lonlat
from .curve import BezierCurve
from .manifolds import Rotations, SpecialEuclidean, Sphere

__all__ = ["plot_frames", "plot_lonlat", "plot_speed", "plot_sphere", "save_figure"]

#: Colours in the spirit of the paper: data and junctions cyan, inner control points
#: green, tangents and the fitted curve blue.
DATA_COLOR = "#00b4d8"
CONTROL_COLOR = "#2a9d3f"
CURVE_COLOR = "#1f4fbf"
TANGENT_COLOR = "#1f77b4"
AXIS_COLORS = ("#d62728", "#2ca02c", "#1f5fd6")


def _pyplot():
    try:
        import matplotlib.pyplot as plt
    except ImportError as err:
        raise ImportError(
            "casteljau.plot needs matplotlib, an optional dependency: pip install casteljau[plot]"
        ) from err
    return plt


def save_figure(fig, path, dpi: int = 100, tight: bool = True) -> None:
    """Write ``fig`` as a PNG to ``path`` (folders created, written atomically), then close it.

    ``tight`` trims the margins to what is drawn, legends outside the axes included;
    ``False`` keeps the figure's own size in pixels.
    """
    import os

    from .io import write_atomically

    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    try:
        # tight: labels and legends placed outside the axes are kept, not clipped
        box = "tight" if tight else None
        write_atomically(path, lambda f: fig.savefig(f, dpi=dpi, format="png", bbox_inches=box))
    finally:
        _pyplot().close(fig)


def _unpack(obj: Any) -> tuple[BezierCurve, np.ndarray | None, np.ndarray | None]:
    """The curve, and the data and their times when ``obj`` is a fit result."""
    if isinstance(obj, BezierCurve):
        return obj, None, None
    curve = getattr(obj, "curve", None)
    if not isinstance(curve, BezierCurve):
        raise TypeError(f"expected a FitResult or a BezierCurve, got {type(obj).__name__}")
    problem = getattr(obj, "problem", None)
    if problem is None:
        return curve, None, None
    return curve, np.asarray(problem.data), np.asarray(problem.t)


def _new_axes(ax, projection: str | None = None, figsize=(5.0, 5.0)):
    if ax is not None:
        return ax
    plt = _pyplot()
    if projection:
        return plt.figure(figsize=figsize).add_subplot(projection=projection)
    # constrained layout: axis labels and outside legends fit in the figure
    return plt.figure(figsize=figsize, layout="constrained").add_subplot()


def _title(result: Any, curve: BezierCurve) -> str:
    """``M: n points, λ = …`` of a fit result (the manifold alone for a bare curve)."""
    problem = getattr(result, "problem", None)
    if problem is None:
        return repr(curve.manifold)
    lam = getattr(problem, "lam", None)
    text = "interpolation" if lam is None or np.isinf(lam) else f"λ = {lam:.3g}"
    return f"{curve.manifold!r}: {len(np.asarray(problem.data))} points, {text}"


def _time_label(curve: BezierCurve) -> str:
    axis = getattr(curve, "time_axis", None)
    if axis is None:
        return "t"
    if axis.origin is None:
        return f"t ({axis.unit})"
    return f"t ({axis.unit} since {np.datetime_as_string(axis.origin, 'm')})"


# -- the sphere -------------------------------------------------------------------------------


def plot_sphere(
    result: Any,
    ax=None,
    *,
    data: Any = None,
    initial: BezierCurve | None = None,
    samples: int = 400,
    control_points: bool | None = None,
    tangents: bool | None = None,
    wireframe: bool = True,
    color: str = CURVE_COLOR,
    label: str | None = None,
    view: tuple[float, float] | None = None,
    title: str | bool = True,
):
    """The curve on the sphere S², in the look of the paper's Figs 3 and 8–10.

    Draws a wireframe sphere, the data (cyan dots), the curve (solid), the junction
    points :math:`p_i` (cyan) and inner control points :math:`b_i^\\pm` (green) and the
    tangent vectors :math:`\\log_{p_i} b_i^\\pm` at the junctions (blue arrows), whose
    opposite directions show the C¹ condition.  ``initial`` adds another curve, dashed
    black (the paper's starting curve).  ``data`` overrides a result's data.  ``view``
    is ``(elevation, azimuth)`` in degrees; by default the camera looks at the curve.
    ``title``: a string, ``True`` for the manifold, the number of points and λ, or
    ``False``.  The data are drawn first and small, so that they do not hide the curve;
    control points and tangents are drawn by default only for curves of at most 12
    segments (beyond, their markers would cover the curve).
    """
    curve, result_data, _ = _unpack(result)
    if not isinstance(curve.manifold, Sphere) or curve.manifold.n != 2:
        raise ValueError(f"plot_sphere draws curves on Sphere(2), not on {curve.manifold!r}")
    data = result_data if data is None else np.asarray(data, dtype=float)
    created = ax is None
    ax = _new_axes(ax, "3d")
    _, points = curve.sample(int(samples))
    if view is None:
        centre = np.mean(points, axis=0)
        lon, lat = sphere_to_lonlat(centre / max(np.linalg.norm(centre), 1e-12))
        view = (float(np.clip(lat, -60, 60)), float(lon))
    ax.view_init(elev=view[0], azim=view[1])
    # draw in the order given (wireframe, data, curve, markers), not by mean depth, which
    # puts a scatter of many data over the curve; the camera faces the curve anyway
    ax.computed_zorder = False
    if wireframe:
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
        ax.plot_wireframe(
            np.cos(u) * np.sin(v),
            np.sin(u) * np.sin(v),
            np.cos(v),
            color="0.82",
            linewidth=0.4,
        )
    if data is not None:
        ax.scatter(
            *np.asarray(data).reshape(-1, 3).T,
            color=DATA_COLOR,
            s=7,
            alpha=0.8,
            depthshade=False,
            label="data",
            zorder=2,
        )
    if initial is not None:
        _, start = initial.sample(int(samples))
        ax.plot(*start.T, color="black", linestyle="--", linewidth=1.2, label="initial")
    ax.plot(*points.T, color=color, linewidth=2.0, label=label or "curve", zorder=3)
    control = curve.control_points
    few = len(control) <= 12
    control_points = few if control_points is None else control_points
    tangents = few if tangents is None else tangents
    if control_points:
        inner = control[:, 1:-1].reshape(-1, 3)
        junctions = curve.junctions()
        ax.scatter(*inner.T, color=CONTROL_COLOR, s=16, depthshade=False, zorder=4)
        ax.scatter(
            *junctions.T, color=DATA_COLOR, edgecolor="black", s=22, depthshade=False, zorder=4
        )
    if tangents:
        M = curve.manifold
        base = np.concatenate([control[:, 0], control[:, -1]])
        tips = np.concatenate([control[:, 1], control[:, -2]])
        vectors = M.log(base, tips)
        ax.quiver(
            *base.T,
            *vectors.T,
            color=TANGENT_COLOR,
            linewidth=1.2,
            arrow_length_ratio=0.25,
            zorder=4,
        )
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1, 1)
    ax.set_zlim(-1, 1)
    ax.set_box_aspect((1, 1, 1), zoom=1.35)
    ax.set_axis_off()
    if title:
        ax.set_title(title if isinstance(title, str) else _title(result, curve), fontsize=10)
    if created:
        ax.figure.subplots_adjust(0, 0, 1, 0.95 if title else 1)
    return ax


# -- longitude / latitude maps ------------------------------------------------------------------


def _tracks(results: Any) -> list[tuple[str | None, Any]]:
    if isinstance(results, Mapping):
        return [(str(k), v) for k, v in results.items()]
    if isinstance(results, Sequence) and not isinstance(results, (str, bytes)):
        return [(None, r) for r in results]
    return [(None, results)]


def _wrap180(lon: np.ndarray) -> np.ndarray:
    return 180.0 - np.mod(180.0 - lon, 360.0)


def _lon_label(value: float, _pos=None) -> str:
    w = float(_wrap180(np.asarray(value)))
    if abs(w) < 1e-9 or abs(abs(w) - 180) < 1e-9:
        return f"{abs(w):g}°"
    return f"{abs(w):g}°{'E' if w > 0 else 'W'}"


def _lat_label(value: float, _pos=None) -> str:
    if abs(value) < 1e-9:
        return "0°"
    return f"{abs(value):g}°{'N' if value > 0 else 'S'}"


def plot_lonlat(
    results: Any,
    ax=None,
    *,
    data: Any = None,
    samples: int = 400,
    labels: Sequence[str] | None = None,
    legend: bool | None = None,
):
    """Tracks on a longitude/latitude map (degrees, equirectangular).

    ``results`` is one fit result or curve on Sphere(2), a sequence of them or a mapping
    ``{name: result}`` (names label the tracks).  Each track's data are dots and its
    curve a line of the same colour.  Date-line aware: every track is drawn continuous
    (unwrapped) around a common central longitude, so a track crossing ±180° is one
    line, and the axis labels read the longitudes modulo 360° (E/W).  ``data`` gives
    the data (unit vectors) of curves passed bare, one array per track.
    """
    plt = _pyplot()
    from matplotlib.ticker import FuncFormatter

    tracks = _tracks(results)
    extra = [None] * len(tracks) if data is None else list(_tracks(data))
    if len(extra) != len(tracks):
        raise ValueError(f"{len(tracks)} tracks but {len(extra)} data arrays")
    drawn = []
    for (name, obj), given in zip(tracks, extra, strict=True):
        curve, points, _ = _unpack(obj)
        if not isinstance(curve.manifold, Sphere) or curve.manifold.n != 2:
            raise ValueError(f"plot_lonlat draws tracks on Sphere(2), not on {curve.manifold!r}")
        if given is not None:
            points = np.asarray(given[1] if isinstance(given, tuple) else given, dtype=float)
        _, line = curve.sample(int(samples))
        drawn.append((name, line, points))
    # the common centre: circular mean of every track's points
    every = np.concatenate([line for _, line, _ in drawn])
    centre = float(np.rad2deg(np.arctan2(np.sum(every[:, 1]), np.sum(every[:, 0]))))
    every_lat = np.rad2deg(np.arcsin(np.clip(every[:, 2], -1.0, 1.0)))
    # a degree of longitude is cos(latitude) of a degree of latitude: the map's aspect at
    # the tracks' middle latitude, and a new figure shaped to it (no blank margins)
    stretch = 1.0 / max(np.cos(np.deg2rad(np.median(every_lat))), 0.2)
    if ax is None:
        turn = np.unwrap(np.deg2rad(sphere_to_lonlat(every, convention="180")[0]))
        wide = max(np.rad2deg(np.ptp(turn)), 1.0) / stretch
        tall = max(np.ptp(every_lat), 1.0)
        ax = _new_axes(ax, figsize=(float(np.clip(4.2 * wide / tall + 1.2, 3.5, 11.0)), 4.2))
    # many tracks: smaller dots, so that the data do not hide the fitted lines
    marker = 3.0 if len(drawn) <= 12 else 1.0
    seen_lon, seen_lat = [], []
    for i, (name, line, points) in enumerate(drawn):
        colour = f"C{i % 10}"
        lon, lat = sphere_to_lonlat(line, convention="180")
        reference = centre + float(_wrap180(np.asarray(lon[0] - centre)))
        lon, lat = sphere_to_lonlat(line, convention=reference)
        text = labels[i] if labels is not None else name
        ax.plot(lon, lat, color=colour, linewidth=1.6, label=text, zorder=3)
        seen_lon.append(lon)
        seen_lat.append(lat)
        if points is not None:
            plon, plat = sphere_to_lonlat(points, convention=reference)
            # data continue the curve's unwrapping: nearest turn to the curve's start
            plon = plon + 360.0 * np.round((lon[0] - plon[0]) / 360.0)
            # hollow, beneath the line: the data are told from the curve at a glance
            ax.plot(
                plon,
                plat,
                "o",
                markerfacecolor="white",
                markeredgecolor=colour,
                markeredgewidth=0.8,
                markersize=marker + 1.5,
                linestyle="none",
                zorder=2,
            )
            seen_lon.append(plon)
            seen_lat.append(plat)
    ax.xaxis.set_major_formatter(FuncFormatter(_lon_label))
    ax.yaxis.set_major_formatter(FuncFormatter(_lat_label))
    ax.set_xlabel("longitude")
    ax.set_ylabel("latitude")
    # Limits from the tracks, latitudes kept within ±90°: the box, not the limits,
    # takes up the equal aspect (letting the limits adjust runs past the poles).
    lons, lats = np.concatenate(seen_lon), np.concatenate(seen_lat)
    pad = 0.05 * max(np.ptp(lons), np.ptp(lats), 1.0)
    ax.set_xlim(lons.min() - pad, lons.max() + pad)
    ax.set_ylim(max(lats.min() - pad, -90.0), min(lats.max() + pad, 90.0))
    ax.set_aspect(stretch, adjustable="box")
    ax.grid(True, linewidth=0.4, color="0.85")
    _coastlines(ax)
    show = (
        legend
        if legend is not None
        else (any(n is not None for n, _, _ in drawn) or labels is not None) and len(drawn) <= 12
    )
    if show:  # outside the map, where it covers no track
        ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    plt.setp(ax.get_xticklabels(), fontsize="small")
    return ax


def _coastlines(ax) -> None:
    """Coastlines under the tracks where cartopy and its Natural Earth data are installed;
    plain axes otherwise (nothing is downloaded: the data must already be there)."""
    import os

    try:
        import cartopy
        from cartopy.io import shapereader
    except ImportError:
        return
    name = os.path.join("shapefiles", "natural_earth", "physical", "ne_110m_coastline.shp")
    folders = [cartopy.config.get(key) for key in ("pre_existing_data_dir", "data_dir")]
    found = [os.path.join(f, name) for f in folders if f and os.path.exists(os.path.join(f, name))]
    if not found:
        return
    low, high = ax.get_xlim()
    for geometry in shapereader.Reader(found[0]).geometries():
        for line in getattr(geometry, "geoms", [geometry]):
            lon, lat = np.asarray(line.coords).T
            for turn in (-360.0, 0.0, 360.0):  # the map may be centred anywhere
                shifted = lon + turn
                if shifted.max() >= low and shifted.min() <= high:
                    ax.plot(shifted, lat, color="0.6", linewidth=0.5, zorder=1)
    ax.set_xlim(low, high)


# -- speed ------------------------------------------------------------------------------------


_SPEED_GID = "casteljau.plot_speed"
_EARTH = "casteljau.plot_speed.earth"


def plot_speed(
    result: Any,
    ax=None,
    *,
    samples: int | None = None,
    differences: bool = True,
    knots: bool = True,
    color: str = CURVE_COLOR,
    label: str | None = None,
    scale: float = 1.0,
    unit: str | None = None,
    legend: str | None = "above",
):
    """Speed along ``t``: :math:`\\|\\mathbf B'(t)\\|` and the first-order differences.

    The solid line is the exact speed (:meth:`BezierCurve.speed`); the dotted one the
    paper's first-order differences :math:`d(\\mathbf B(s_j), \\mathbf B(s_{j+1}))/\\Delta s`
    at the midpoints of ``samples`` equispaced times (default: the problem's ``N``, or
    401), as in Figs 7b–10b.  Grey lines mark the knots.  Call again with the same
    ``ax`` to compare curves.  ``scale`` multiplies the speeds (e.g. 6371 for km per
    time unit on the Earth) and ``unit`` labels them; by default the label gives the
    manifold's unit of distance per unit of time (radians per hour on the sphere), and
    on S² with times from dates a second axis on the right reads km/h on the Earth
    (radius 6371 km).  ``legend``: ``"above"`` the plot (where it hides no line), a
    matplotlib location such as ``"best"``, or ``None``.
    """
    curve, _, _ = _unpack(result)
    problem = getattr(result, "problem", None)
    n = int(samples or getattr(problem, "samples", 0) or 401)
    ax = _new_axes(ax, figsize=(6.0, 3.5))
    t, points = curve.sample(max(n, 2))
    speed = scale * curve.speed(t)
    ax.plot(t, speed, color=color, linewidth=1.8, label=label or "speed ‖B′(t)‖", gid=_SPEED_GID)
    if differences:
        step = (t[-1] - t[0]) / (len(t) - 1)
        diff = scale * curve.manifold.dist(points[:-1], points[1:]) / step
        ax.plot(
            0.5 * (t[:-1] + t[1:]),
            diff,
            color="black",
            linestyle=":",
            linewidth=1.4,
            label="first-order differences" if label is None else f"{label}, differences",
            gid=_SPEED_GID,
        )
    if knots:
        for k in curve.times[1:-1]:
            ax.axvline(k, color="0.8", linewidth=0.6, zorder=0)
    ax.set_xlabel(_time_label(curve))
    axis = getattr(curve, "time_axis", None)
    per = axis.unit if axis is not None else "unit of t"
    if unit is None and scale == 1.0:
        radians = isinstance(curve.manifold, (Sphere, Rotations))
        unit = f"rad/{per}" if radians else f"distance/{per}"
        dated = axis is not None and axis.origin is not None
        sphere = isinstance(curve.manifold, Sphere) and curve.manifold.n == 2
        if dated and sphere and ax.get_label() != _EARTH:
            ax.set_label(_EARTH)  # once per axes, however many curves are compared
            earth = ax.secondary_yaxis(
                "right", functions=(lambda v: EARTH_RADIUS_KM * v, lambda v: v / EARTH_RADIUS_KM)
            )
            earth.set_ylabel(f"km/{per} on the Earth")
    ax.set_ylabel("speed" if unit is None else f"speed ({unit})")
    # limits over every line drawn so far (this call may add to earlier ones)
    mine = [line for line in ax.lines if line.get_gid() == _SPEED_GID]
    xs = np.concatenate([np.asarray(line.get_xdata(), dtype=float) for line in mine])
    ys = np.concatenate([np.asarray(line.get_ydata(), dtype=float) for line in mine])
    ys = ys[np.isfinite(ys)]
    ax.set_xlim(float(np.min(xs)), float(np.max(xs)))
    ax.set_ylim(0.0, 1.08 * float(np.max(ys, initial=0.0)) or 1.0)
    if legend == "above":  # where it hides no part of the lines
        ax.legend(
            fontsize="small", loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=2, frameon=False
        )
    elif legend is not None:
        ax.legend(fontsize="small", loc=legend)
    return ax


# -- frames on SO(3) / SE(3) ----------------------------------------------------------------------


def _frames(ax, centres: np.ndarray, rotations: np.ndarray, length: float, width: float = 1.6):
    """Three coloured axes per frame, in 3-D axes."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    for axis, colour in enumerate(AXIS_COLORS):
        tips = centres + length * rotations[:, :, axis]
        ax.add_collection3d(
            Line3DCollection(np.stack([centres, tips], axis=1), colors=colour, linewidths=width)
        )


def _camera(elevation: float, azimuth: float) -> np.ndarray:
    """Rows: screen right, screen up, towards the viewer (orthographic camera)."""
    e, a = np.deg2rad(elevation), np.deg2rad(azimuth)
    towards = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    return np.stack([right, np.cross(towards, right), towards])


def _projected_frames(ax, centres: np.ndarray, rotations: np.ndarray, length: float, camera):
    """Frames drawn flat (2-D axes), each axis projected, the nearer ones on top."""
    from matplotlib.collections import LineCollection

    tips = np.einsum("ij,mjk->mik", camera, rotations)  # (m, 3 screen coords, 3 axes)
    segments, colours, depth = [], [], []
    for axis, colour in enumerate(AXIS_COLORS):
        end = centres + length * tips[:, :2, axis]
        segments.append(np.stack([centres, end], axis=1))
        colours += [colour] * len(centres)
        depth.append(tips[:, 2, axis])
    order = np.argsort(np.concatenate(depth), kind="stable")
    lines = LineCollection(
        np.concatenate(segments)[order],
        colors=[colours[i] for i in order],
        linewidths=2.0,
        capstyle="round",
    )
    ax.add_collection(lines)


def plot_frames(
    result: Any,
    ax=None,
    *,
    samples: int = 17,
    data: bool = True,
    control_points: bool = False,
    length: float | None = None,
):
    """Orientations along the curve as frames of three axes (x red, y green, z blue).

    On ``Rotations(3)``, in the look of the paper's Fig. 11: rows of frames along a
    time axis -- the data (top, cyan; at most one frame per ``samples`` spacing, so that
    dense data do not pile up), ``samples`` equispaced points of the curve (middle, blue)
    and, with ``control_points``, the control points (bottom, green; each at its place in
    its segment, :math:`t_i + j h_i / K`).  On ``SpecialEuclidean(3)`` the frames sit at
    the translations, along the curve's path.  ``length`` sets the size of the axes.
    """
    curve, points, times = _unpack(result)
    M = curve.manifold
    so3 = isinstance(M, Rotations) and M.n == 3
    se3 = isinstance(M, SpecialEuclidean) and M.n == 3
    if not (so3 or se3):
        raise ValueError(
            f"plot_frames draws curves on Rotations(3) or SpecialEuclidean(3), not on {M!r}"
        )
    t = np.linspace(*curve.domain, int(samples))
    sampled = curve(t)
    if so3:
        ax = _new_axes(ax, figsize=(8.0, 2.8))
        K = curve.degree
        offsets = np.arange(K + 1) / K
        knots = curve.times
        control_t = (knots[:-1, None] + np.diff(knots)[:, None] * offsets).reshape(-1)
        control = curve.control_points.reshape(-1, 3, 3)
        rows = [(sampled, t, CURVE_COLOR, "curve")]
        span = curve.domain[1] - curve.domain[0]
        step = span / max(int(samples) - 1, 1)
        if data and points is not None:
            # thin the data to the curve's spacing: frames closer than that overlap
            keep = [0]
            for i in range(1, len(times)):
                if times[i] - times[keep[-1]] >= 0.9 * step:
                    keep.append(i)
            rows.insert(0, (points[keep], times[keep], DATA_COLOR, "data"))
        if control_points:
            rows.append((control, control_t, CONTROL_COLOR, "control points"))
        size = length if length is not None else 0.45 * step
        height = 2.6 * size
        camera = _camera(20.0, -60.0)
        for k, (rot, when, colour, name) in enumerate(rows):
            y = (len(rows) - 1 - k) * height
            centres = np.stack([when, np.full_like(when, y)], axis=-1)
            _projected_frames(ax, centres, rot, size, camera)
            ax.plot(*centres.T, "o", color=colour, markersize=3.5, zorder=3)
            ax.text(curve.domain[0] - 1.6 * size, y, name, ha="right", va="center", fontsize=9)
        ax.set_xlim(curve.domain[0] - 1.3 * size - 0.16 * span, curve.domain[1] + 1.3 * size)
        ax.set_ylim(-1.3 * size, (len(rows) - 1) * height + 1.3 * size)
        ax.set_aspect("equal")
        ax.set_yticks([])
        for side in ("left", "right", "top"):
            ax.spines[side].set_visible(False)
        ax.set_xlabel(_time_label(curve))
        return ax
    # SE(3): frames at the translations
    ax = _new_axes(ax, "3d")
    ax.set_proj_type("ortho")
    control = curve.control_points.reshape(-1, *M.point_shape)
    _, path = curve.sample(400)
    rot, trans = M.split(sampled)
    path_t = M.translation(path)
    extent = float(np.max(np.ptp(path_t, axis=0), initial=0.0)) or 1.0
    size = length if length is not None else 0.08 * extent
    ax.plot(*path_t.T, color=CURVE_COLOR, linewidth=1.2)
    _frames(ax, trans, rot, size)
    if data and points is not None:
        drot, dtrans = M.split(points)
        _frames(ax, dtrans, drot, 0.7 * size, width=1.0)
        ax.scatter(*dtrans.T, color=DATA_COLOR, s=14, depthshade=False)
    if control_points:
        ax.scatter(*M.translation(control).T, color=CONTROL_COLOR, s=10, depthshade=False)
    everything = np.concatenate([path_t, trans])
    low, high = everything.min(axis=0) - size, everything.max(axis=0) + size
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(low[2], high[2])
    ax.set_box_aspect(tuple(np.maximum(high - low, 1e-9 + 0.05 * (high - low).max())))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    return ax
