"""The paper's Figs 7–11 as PNG files, and a report of the paper's values against ours.

:func:`write_figures` draws, for each experiment, the data, the initial curve, the
tangent-space linear method (LS) where the paper shows it, our optimum and the
first-order differences along the curves (the paper's panels b).  Fig. 9 shows the
family of optima for λ = 10, 1, 0.1, 0.01, 0.001 (solved as one warm-started path),
with the interpolating curve (λ = ∞).  Fig. 11 shows the frames of the SO(3) data along
the blended spline of Gousenbourger, Massart & Absil (:mod:`casteljau.blended`, the
paper's start there) and along our optimum, and the differences of the initial curve,
the blended spline and the optimum.  ``report.md`` holds the table printed by ``casteljau paper``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from . import experiments as ex
from .baselines import tangent_space_fit
from .blended import blended_fit
from .fit import fit, interpolate
from .manifolds import Euclidean, Rotations, Sphere
from .paths import fit_path
from .plot import CURVE_COLOR, DATA_COLOR, plot_frames, plot_speed, plot_sphere, save_figure

FIGURES = ("fig7", "fig8", "fig9", "fig10", "fig11")
FIG9_LAMS = (10.0, 1.0, 0.1, 0.01, 0.001)
SIZE = (9.0, 4.0)  # inches
DPI = 80  # so each PNG is 720 × 320 pixels


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _figure(title: str, left_3d: bool = True):
    plt = _pyplot()
    fig = plt.figure(figsize=SIZE, dpi=DPI)
    left = fig.add_axes((0.0, 0.0, 0.42, 0.9), projection="3d" if left_3d else None)
    right = fig.add_axes((0.5, 0.14, 0.47, 0.74))
    fig.suptitle(title, fontsize=10)
    return fig, left, right


def _paper_time(ax, distance: str = "rad") -> None:
    """Label a speed panel in the paper's time, a parameter without unit (the curves'
    default unit of float times, hours, would have the speeds read in rad/h)."""
    ax.set_xlabel("t")
    ax.set_ylabel(f"speed ({distance} per unit of t)")


def _initial_speed(ax, curve, samples: int) -> None:
    plot_speed(
        curve,
        ax,
        samples=samples,
        differences=False,
        knots=False,
        color="black",
        label="initial",
        legend="best",
    )
    ax.lines[-1].set_linestyle("--")
    ax.set_xlabel("t")


def _ls_speed(ax, curve, samples: int) -> None:
    plot_speed(
        curve,
        ax,
        samples=samples,
        differences=False,
        knots=False,
        color="tab:orange",
        label="LS",
        legend="best",
    )
    ax.lines[-1].set_linestyle(":")
    ax.lines[-1].set_linewidth(2.5)
    ax.set_xlabel("t")


def _fig7(options) -> object:
    R3 = Euclidean(3)
    initial = ex.curve_26(R3)
    result = fit(R3, ex.DATA_25, lam=50.0, samples=1601, init=initial, **options)
    ls = tangent_space_fit(R3, ex.DATA_25, lam=50.0, samples=1601)
    fig, left, right = _figure(
        f"Fig. 7  ℝ³, λ = 50:  initial A = {ex.acceleration(initial, 1601):.4f},  "
        f"optimum F = {result.cost:.6f}"
    )
    for curve, style in [
        (initial, dict(color="black", linestyle="--", label="initial")),
        (result.curve, dict(color=CURVE_COLOR, linewidth=2.0, label="optimum (ours)")),
        (ls, dict(color="tab:orange", linestyle=":", linewidth=2.5, label="LS")),
    ]:
        left.plot(*curve.sample(400)[1].T, **style)
    left.scatter(*ex.DATA_25.T, color=DATA_COLOR, edgecolor="black", s=24, depthshade=False)
    left.set_box_aspect((1, 1, 1))
    left.view_init(elev=25, azim=-50)
    left.tick_params(labelsize=7)
    left.legend(fontsize="small", loc="upper left")
    _initial_speed(right, initial, 1601)
    plot_speed(result, right, samples=1601, label="optimum", legend="best")
    _ls_speed(right, ls, 1601)
    _paper_time(right, "distance")  # ℝ³
    return fig


def _fig8(options) -> object:
    S2 = Sphere(2)
    initial = ex.curve_fig8()
    result = interpolate(S2, ex.DATA_FIG8, samples=201, init=initial, **options)
    distance = ex.great_circle_distance(result.curve.sample(201)[1])
    fig, left, right = _figure(
        f"Fig. 8  S², geodesic case (λ = ∞):  A = {result.acceleration:.2e},  "
        f"distance to the great circle {distance:.1e}"
    )
    plot_sphere(result, left, initial=initial, view=(10.0, 10.0), title=False)
    _initial_speed(right, initial, 201)
    plot_speed(result, right, samples=201, label="optimum", legend="best")
    _paper_time(right)
    return fig


def _fig9(options) -> object:
    plt = _pyplot()
    S2 = Sphere(2)
    initial = ex.curve_table1()
    path = fit_path(S2, ex.DATA_TABLE1, FIG9_LAMS, samples=100, init=initial, **options)
    interp = interpolate(S2, ex.DATA_TABLE1, samples=100, init=initial, **options)
    fig, left, right = _figure("Fig. 9  S², Table 1's data:  the λ family")
    plot_sphere(
        interp, left, initial=initial, color="tab:red", label="λ = ∞", tangents=False, title=False
    )
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, len(FIG9_LAMS)))
    for lam, res, colour in zip(path.lams, path.results, colours, strict=True):
        _, points = res.curve.sample(400)
        left.plot(*points.T, color=colour, linewidth=1.5, label=f"λ = {lam:g}")
        inner = res.curve.control_points[:, 1:-1].reshape(-1, 3)
        left.scatter(*inner.T, color=colour, s=8, depthshade=False)
    left.legend(fontsize="x-small", loc="upper left")
    t, _ = initial.sample(400)
    step = (t[-1] - t[0]) / (len(t) - 1)
    mid = 0.5 * (t[:-1] + t[1:])
    for curve, style in [
        (initial, dict(color="black", linestyle="--", label="initial")),
        (interp.curve, dict(color="tab:red", label="λ = ∞")),
        *[
            (res.curve, dict(color=colour, label=f"λ = {lam:g}"))
            for lam, res, colour in zip(path.lams, path.results, colours, strict=True)
        ],
    ]:
        points = curve(t)
        right.plot(mid, S2.dist(points[:-1], points[1:]) / step, linewidth=1.4, **style)
    for k in initial.times[1:-1]:
        right.axvline(k, color="0.8", linewidth=0.6, zorder=0)
    right.set_xlim(t[0], t[-1])
    right.set_ylim(bottom=0.0)
    right.set_xlabel("t")
    right.set_ylabel("first-order differences")
    right.legend(fontsize="x-small", ncol=2)
    return fig


def _fig10(options) -> object:
    S2 = Sphere(2)
    initial = ex.curve_26(S2)
    result = fit(S2, ex.DATA_25, lam=10.0, samples=1601, init=initial, **options)
    ls = tangent_space_fit(S2, ex.DATA_25, lam=10.0, samples=1601)
    # F of the LS curve (mapped back by exp, it is not exactly C¹ on S², so computed here)
    residual = S2.dist(ls(np.arange(len(ex.DATA_25), dtype=float)), ex.DATA_25)
    ls_cost = ex.acceleration(ls, 1601) + 5.0 * float(np.sum(residual**2))
    fig, left, right = _figure(
        f"Fig. 10  S², λ = 10:  LS F = {ls_cost:.4f},  optimum F = {result.cost:.4f}"
    )
    plot_sphere(result, left, initial=initial, label="optimum (ours)", title=False)
    left.plot(*ls.sample(400)[1].T, color="tab:orange", linestyle=":", linewidth=2.5, label="LS")
    left.legend(fontsize="small", loc="upper left")
    _initial_speed(right, initial, 1601)
    _ls_speed(right, ls, 1601)
    plot_speed(result, right, samples=1601, label="optimum", legend="best")
    _paper_time(right)
    return fig


def _fig11(options) -> object:
    plt = _pyplot()
    SO3, data = Rotations(3), ex.data_so3()
    result = fit(SO3, data, lam=10.0, samples=401, **options)
    problem = result.problem
    initial = problem.curve(problem.initial_point())
    # the blended spline of [GMA18] as the paper shows it: its control points' Bézier curve
    blended = blended_fit(SO3, data, lam=10.0, samples=401)
    blended_cost = problem.cost(problem.from_curve(blended))
    fig = plt.figure(figsize=SIZE, dpi=DPI)
    left = fig.add_axes((0.07, 0.42, 0.42, 0.46))
    right = fig.add_axes((0.56, 0.42, 0.42, 0.46))
    bottom = fig.add_axes((0.3, 0.12, 0.45, 0.2))
    fig.suptitle(
        f"Fig. 11  SO(3), λ = 10, N = 401:  blended F = {blended_cost:.4f} (paper 0.6464),  "
        f"optimum F = {result.cost:.4f} (paper 0.2909)",
        fontsize=10,
    )
    plot_frames(SimpleNamespace(curve=blended, problem=problem), left, control_points=True)
    plot_frames(result, right, data=False, control_points=True)
    left.set_title("blended spline [GMA18]", fontsize=9, color="tab:orange")
    right.set_title("optimum (ours)", fontsize=9, color=CURVE_COLOR)
    _initial_speed(bottom, initial, 401)
    plot_speed(result, bottom, samples=401, label="optimum", legend="best")
    plot_speed(
        blended,
        bottom,
        samples=401,
        differences=False,
        knots=False,
        color="tab:orange",
        label="blended",
    )
    bottom.lines[-1].set_linestyle("-.")
    left.set_xlabel("t")
    right.set_xlabel("t")
    _paper_time(bottom)
    bottom.xaxis.labelpad = 1
    bottom.legend(fontsize="x-small", loc="center left", bbox_to_anchor=(1.02, 0.5))
    return fig


_DRAW: dict[str, Callable] = {
    "fig7": _fig7,
    "fig8": _fig8,
    "fig9": _fig9,
    "fig10": _fig10,
    "fig11": _fig11,
}


def report(rows: Sequence[tuple]) -> str:
    """The rows of :func:`casteljau.experiments.reproduce` as a Markdown table."""
    notes = {case.name: case.note for case in ex.cases()}
    lines = [
        "# The paper's values against casteljau's",
        "",
        "| case | paper | casteljau | rel. diff | note |",
        "|---|---:|---:|---:|---|",
    ]
    for name, paper, ours, rel in rows:
        lines.append(f"| {name} | {paper:.7g} | {ours:.9g} | {rel:.2e} | {notes.get(name, '')} |")
    return "\n".join(lines) + "\n"


def write_figures(
    directory: str | Path,
    *,
    only: Iterable[str] | None = None,
    rows: Sequence[tuple] | None = None,
    **solver_options,
) -> list[Path]:
    """Write ``fig7.png`` … ``fig11.png`` and ``report.md`` into ``directory``.

    ``only`` restricts the figures (names as in :data:`FIGURES`); ``rows`` are the rows
    of :func:`casteljau.experiments.reproduce`, computed (silently) when not given.
    ``solver_options`` go to every fit.  Returns the paths written.
    """
    _pyplot()  # the Agg backend, before anything is drawn
    names = FIGURES if only is None else tuple(only)
    unknown = sorted(set(names) - set(FIGURES))
    if unknown:
        raise ValueError(f"unknown figures {unknown}; choose from {list(FIGURES)}")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    if rows is None:
        rows = ex.reproduce(print_table=lambda _line: None, **solver_options)
    written = [out / "report.md"]
    written[0].write_text(report(rows), encoding="utf-8")
    for name in names:
        fig = _DRAW[name](solver_options)
        path = out / f"{name}.png"
        save_figure(fig, path, dpi=DPI, tight=False)  # the paper's figure size, exactly
        written.append(path)
    return written
