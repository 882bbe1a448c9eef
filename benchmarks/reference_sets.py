r"""Reference data for cubic smoothing splines on ℝ¹: R's ``smooth.spline`` and an exact GCV curve.

Writes ``tests/data/spline_references.json`` (needs R; base R only, no extra packages):

    python benchmarks/reference_sets.py            # about 2.5 minutes

Contents: 26 *fitting* sets (noisy samples of smooth truths; regular, irregular, clustered,
weighted and tied designs), each with three fits by R's
``smooth.spline(x, y, w, all.knots=TRUE)`` -- ``gcv`` (the default ``cv=FALSE``), ``cv``
(``cv=TRUE``, ordinary leave-one-out) and ``fixed`` (``lambda = 10 * gcv$lambda``) -- and a
GCV curve computed without R (``scipy_gcv``); 25 *interpolation* sets (distinct x, gap ratios
1 … 1e5) whose reference, scipy's natural ``CubicSpline``, the tests compute.  Every set is
drawn from ``numpy.random.default_rng([SEED, index])`` (plus ``spec.seed`` where given): the
output is deterministic.  The R code is ``benchmarks/r_smooth_spline.R``; data go to it and
back as C99 hexadecimal floats (``float.hex`` / ``sprintf("%a")``) in a temporary folder, so
the exchange is exact (checked: R echoes the input, ``r.echo_exact``).  Input x is sorted
except in ``tie_irr_bump_n60_shuffled``; all weights are positive, so m₊ = n.

What R does (R 4.2.2: ``print(smooth.spline)``; C/Fortran ``sbart.c``, ``sslvrg.f``, ``sgram.f``)
-----------------------------------------------------------------------------------------------
* Weights: ``w <- w * sum(w > 0) / sum(w)``, so the normalised weights w̃ sum to
  m₊ = #{wᵢ > 0}; without weights w = 1 (``no.wgts``).
* Ties: x equal after ``round((x - mean(x)) / tol)``, ``tol = 1e-6 * IQR(x)``, are one unique
  x.  Per unique x_g: W̃_g = Σ w̃ᵢ (``fit$w``), ȳ_g = Σ w̃ᵢ yᵢ / W̃_g (``fit$yin``); the
  within-tie scatter SSW = Σᵢ w̃ᵢ (yᵢ - ȳ_{g(i)})² is passed aside (``r.ssw``).  Here no two
  distinct x are closer than a few ``tol`` (checked: ``fit$x`` is the exact unique x).
* Scaling: x̃ = (x - x₁)/r with r = ``r.ux`` = max x - min x; knots at all unique x̃ (nk =
  n_x + 2 cubic B-splines); minimised: Σ_g W̃_g (ȳ_g - f(x̃_g))² + λ_R cᵀΣc (the C code passes
  √W̃ and squares it back).  λ_R = ``fit$lambda``.  When searched, λ_R = ratio·256^(3 spar - 1),
  ratio = tr(XᵀW̃X)/tr(Σ) over the inner diagonal entries, spar by Brent's ``fmin`` on
  [-1.5, 1.5] (tol 1e-4).  ``r.search_lam_scipy`` is that interval in scipy's units.
* Σ is *not* exactly ∫ B''ᵢ B''ⱼ: ``sgram.f`` integrates, on each knot interval, the linear
  B'' = a + b s (s ∈ [0, 1]) as h (a a' + (a b' + b a')/2 + b b' · .3330), i.e. with 0.333
  for 1/3.  So R's penalty is 0 … 0.4 % below ∫ f''² and not proportional to it; R's fits
  differ from the exact smoothing spline at the same λ by up to ~6e-5 of the range of y here
  (``checks.fitted_vs_scipy_over_range``), and R's df is 1e-5 … 1e-2 too high.  The same
  B-spline problem with the 0.333 Gram matrix (``bspline_penalty_fit``) reproduces R's fitted
  values, predictions and leverages to ~1e-8 (``checks.*_r_penalty*``), which also confirms
  the conversion of λ below.
* GCV (``cv=FALSE``; df.offset = 0, penalty = 1), ``fit$crit``:
      GCV = [(SSW + Σ_g W̃_g (ȳ_g - f_g)²) / m₊] / (1 - df/m₊)²,   df = Σ_g lev_g = tr S,
  lev_g the hat-matrix diagonal of the merged (unique-x) problem -- in the original weights:
  [Σᵢ wᵢ (yᵢ - f(xᵢ))² / Σᵢ wᵢ] / (1 - tr S/m₊)².  ``fit$cv.crit`` is recomputed in R on the
  original points, weighted.mean((y - f)², w̃)/(1 - df/n)²: the same number when all w > 0.
* Ordinary CV (``cv=TRUE``), ``fit$crit`` = (1/n_x) Σ_g W̃_g (ȳ_g - f_g)² / (1 - lev_g)² over
  the unique x (no SSW); ``fit$cv.crit`` = weighted.mean(rᵢ²/(1 - lev_g w̃ᵢ/W̃_g)², w̃) over the
  original points.  With ties R 4.2.2 does not refuse ``cv=TRUE``: it warns
  "cross-validation with non-unique 'x' values seems doubtful" and fits; that fit is stored
  as ``r.cv_with_ties`` (with its warning) and ``r.cv`` is null.
* ``fit$pen.crit`` = Σ_g W̃_g (ȳ_g - f_g)² (no SSW and, despite the name, no penalty).
* Brent's loop ends without refitting at its best spar: ``spar`` and ``crit`` belong to the
  best point, ``lambda``, ``df``, ``lev``, ``y``, ``cv.crit`` and the coefficients to the last
  one evaluated (within ~1e-4 in spar).  Everything here uses ``lambda`` (consistent with the
  fitted values); ``r.<fit>.crit_at_lambda`` holds both criteria recomputed at ``lambda`` from
  R's own outputs.  ``near_interpolation``: df > n_x - 1e-3 (R's criteria there are dominated
  by round-off).

λ conventions
-------------
With x̃ = (x - x₁)/r, ∫ f''(x̃)² dx̃ = r³ ∫ g''(x)² dx, and W̃ = w m₊/Σw, R's objective is
(m₊/Σw) · [Σ wᵢ (yᵢ - g(xᵢ))² + λ_R r³ (Σw/m₊) ∫ g''²], hence (the 0.333 aside)

    lam_scipy = λ_R · r³ · Σw / m₊      (Σw and m₊ of the original, un-normalised weights)

for ``scipy.interpolate.make_smoothing_spline(x, y, w, lam=lam_scipy)``, which minimises
Σ wᵢ (yᵢ - f(xᵢ))² + lam ∫ f''² in the original x and weights (with ties: on the unique x
with the summed original weights and the weighted means; SSW is a constant).  Ours,
¼∫f''² + (λ/2) Σ w r², is that objective times λ/2:

    lam_ours = 1 / (2 · lam_scipy).

``scipy_gcv``: the exact GCV curve (no R)
-----------------------------------------
GCV(lam) = [Σᵢ wᵢ (yᵢ - f(xᵢ))² / Σw] / (1 - tr S/m₊)² of the exact natural smoothing
spline (this is R's criterion without the 0.333), on lam = 10^(k/20) from tr S ≥ n_x - 0.5
to tr S ≤ 2.02 (ends to a quarter decade; 20 per decade to keep the file near 2 MB).  With
ties: the merged problem (unique x, summed weights, weighted means), the within-tie scatter
Σ wᵢ (yᵢ - ȳ_g)² added to the RSS, m₊ = the number of points -- exactly as R does.

scipy alone is not accurate enough at large lam on irregular or clustered designs
(make_smoothing_spline's banded solve of X + lam W⁻¹E loses up to all digits: trace errors
up to 1e2 for gap ratio 1e5, 1e-2 already for n = 2000 irregular).  The stored ``scores``
and ``traces`` are therefore the Reinsch form (Green & Silverman 1994, written
independently): tr S = 2 + tr((R + lam QᵀW⁻¹Q)⁻¹ R), f = y - lam W⁻¹Qγ, with O(n) banded
LDLᵀ and the selected inverse inside the band, in numpy long double, redone with 40-digit
mpmath wherever float64 and long double disagree by more than 2e-7 in GCV or 2e-5 in tr S
(``checks.mp_points``).  scipy -- make_smoothing_spline for f and the trace of its exact
hat matrix (the spline of every unit vector e_j, same x and w; at every grid point for
n_x ≤ 500, at every 8th for larger n_x) -- is compared at every grid point:
``scipy_ok_runs`` are the index ranges where its GCV is within 1e-8 (relative) and its tr S
within 1e-7 of the stored ones.  ``best_lam`` is the grid argmin, ``refined_lam`` a bounded
Brent refinement between its neighbours, ``local_minima_lams`` all interior local minima of
the grid, and ``interpolation_limit_score`` the limit of GCV as lam → 0 (finite without ties).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import mpmath
import numpy as np
import scipy
from scipy import sparse
from scipy.interpolate import BSpline, make_smoothing_spline
from scipy.linalg import cho_factor, cho_solve
from scipy.optimize import minimize_scalar

HERE = Path(__file__).resolve().parent
R_SCRIPT = HERE / "r_smooth_spline.R"
OUT = HERE.parent / "tests" / "data" / "spline_references.json"
SEED = 20250611
GRID_POINTS = 201
PER_DECADE = 20
TRACE_HIGH = 2.02  # the grid reaches tr S <= 2.02 ...
TRACE_GAP = 0.5  # ... and tr S >= n_x - 0.5
MP_DIGITS = 40
# float64 vs long double: beyond these differences in GCV (relative) or tr S, 40-digit mpmath
# (long double carries 11 more bits, so its own error is ~2000 times smaller)
ESCALATE_SCORE = 2e-7
ESCALATE_TRACE = 2e-5
SCIPY_OK_REL = 1e-8  # scipy agrees: GCV within 1e-8 (relative) and tr S within 1e-7
SCIPY_OK_TRACE = 1e-7
HAT_ALL = 500  # scipy hat-matrix trace at every grid point up to this n_x ...
HAT_STRIDE = 8  # ... else at every 8th
R_THIRD = 0.333  # R's sgram.f: ∫₀¹ s² ds taken as .3330
# numpy's long double is the x87 80-bit format on x86-64 Linux; elsewhere it may be float64,
# and the 40-digit mpmath engine (much slower) takes its place
EXTENDED = "longdouble" if np.finfo(np.longdouble).nmant >= 63 else MP_DIGITS

# ---------------------------------------------------------------------------- truths


def _poly(t):
    return 20.0 * (t - 0.15) * (t - 0.55) * (t - 0.9)


TRUTHS = {
    "sine": lambda t: np.sin(2.0 * np.pi * t),
    "sine_mix": lambda t: np.sin(6.0 * np.pi * t) + 0.5 * np.cos(2.0 * np.pi * t),
    "poly": _poly,
    "bump": lambda t: np.exp(-0.5 * ((t - 0.45) / 0.08) ** 2),
    "runge": lambda t: 1.0 / (1.0 + 25.0 * (2.0 * t - 1.0) ** 2),
}


@dataclass(frozen=True)
class FitSpec:
    name: str
    n: int
    design: str  # regular | irregular | clustered
    noise: float  # noise sd / range of the true signal at the data
    truth: str
    x0: float = 0.0
    width: float = 1.0
    y_scale: float = 1.0
    y_shift: float = 0.0
    weights: str | None = None  # None | uniform | lognormal
    ties: str | None = None  # None | triples | mixed
    gap: float | None = None  # clustered: longest / shortest step
    clusters: int = 3
    shuffle: bool = False
    seed: int = 0  # extra key for the set's random generator (0: none)


FITTING = [
    FitSpec("reg_sine_n8", 8, "regular", 0.2, "sine", seed=1),  # seed: a GCV minimum inside
    FitSpec("reg_poly_n12_x1000", 12, "regular", 0.1, "poly", width=1000.0),
    FitSpec("irr_bump_n20", 20, "irregular", 0.1, "bump"),
    FitSpec("reg_sine_n50_lownoise", 50, "regular", 1e-3, "sine"),
    FitSpec("reg_mix_n100", 100, "regular", 0.1, "sine_mix"),
    FitSpec("irr_mix_n300_x1000", 300, "irregular", 0.3, "sine_mix", width=1000.0),
    FitSpec("irr_bump_n1000", 1000, "irregular", 0.1, "bump"),
    FitSpec("irr_sine_n2000_offset", 2000, "irregular", 0.2, "sine", x0=1e6, width=10.0),
    FitSpec("reg_poly_n100_noise1", 100, "regular", 1.0, "poly"),
    FitSpec("irr_runge_n30_offset", 30, "irregular", 0.05, "runge", x0=1e6),
    FitSpec("irr_sine_n75_y1e3", 75, "irregular", 0.05, "sine", width=1000.0, y_scale=1e3),
    FitSpec("reg_bump_n40_ysmall", 40, "regular", 0.02, "bump", y_scale=1e-3, y_shift=5e-3),
    FitSpec("irr_runge_n150_lownoise", 150, "irregular", 3e-3, "runge", x0=-5.0, width=10.0),
    FitSpec("clu_sine_r1e2_n60", 60, "clustered", 0.05, "sine", gap=1e2),
    FitSpec("clu_bump_r1e3_n90", 90, "clustered", 0.05, "bump", gap=1e3, clusters=4),
    FitSpec("clu_poly_r1e4_n120_x1000", 120, "clustered", 0.02, "poly", width=1000.0, gap=1e4),
    FitSpec("clu_sine_r1e5_n150", 150, "clustered", 0.05, "sine", gap=1e5),
    FitSpec(
        "clu_mix_r1e5_n200_offset",
        200,
        "clustered",
        0.1,
        "sine_mix",
        x0=1e6,
        width=1000.0,
        gap=1e5,
        clusters=4,
    ),
    FitSpec("wgt_reg_sine_n50", 50, "regular", 0.05, "sine", weights="uniform"),
    FitSpec("wgt_irr_bump_n200", 200, "irregular", 0.1, "bump", weights="lognormal"),
    FitSpec("wgt_clu_poly_r1e3_n100", 100, "clustered", 0.05, "poly", weights="uniform", gap=1e3),
    FitSpec(
        "wgt_irr_mix_n250_x1000",
        250,
        "irregular",
        0.2,
        "sine_mix",
        width=1000.0,
        y_scale=100.0,
        weights="lognormal",
    ),
    FitSpec("tie_reg_sine_n30", 30, "regular", 0.1, "sine", ties="triples"),
    FitSpec("tie_irr_bump_n60_shuffled", 60, "irregular", 0.05, "bump", ties="mixed", shuffle=True),
    FitSpec("tie_wgt_poly_n120", 120, "irregular", 0.05, "poly", weights="uniform", ties="mixed"),
    FitSpec("tie_irr_sine_n250_x1000", 250, "irregular", 0.3, "sine", width=1000.0, ties="mixed"),
]


# ---------------------------------------------------------------------------- designs


def regular(m):
    return np.linspace(0.0, 1.0, m)


def irregular(rng, m):
    """Sorted uniform points, rescaled to [0, 1]; steps below 0.01/m are raised to 0.01/m (so
    that R's tie tolerance, 1e-6 IQR(x), never merges two points)."""
    u = np.sort(rng.uniform(0.0, 1.0, m))
    steps = np.maximum(np.diff(u), 0.01 / m)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    return t / t[-1]


def clustered(rng, m, gap, k):
    """k tight clusters; within a cluster steps δ·U(1, 3) (one exactly δ), gaps between clusters
    gap·δ·U(0.5, 1) (one exactly gap·δ): longest / shortest step = gap."""
    sizes = np.full(k, m // k)
    sizes[: m % k] += 1
    steps = []
    for j, s in enumerate(sizes):
        inner = rng.uniform(1.0, 3.0, s - 1)
        if j == 0:
            inner[rng.integers(s - 1)] = 1.0
        steps.extend(inner)
        if j < k - 1:
            steps.append(gap * (1.0 if j == 0 else rng.uniform(0.5, 1.0)))
    t = np.concatenate([[0.0], np.cumsum(steps)])
    return t / t[-1]


def tie_counts(rng, spec):
    if spec.ties == "triples":
        return np.full(spec.n // 3, 3)
    counts = []
    while sum(counts) < spec.n:
        counts.append(int(rng.choice([1, 2, 3, 4], p=[0.35, 0.3, 0.2, 0.15])))
    counts[-1] -= sum(counts) - spec.n
    if counts[-1] == 0:
        counts.pop()
    return np.array(counts)


def gap_ratio(x):
    h = np.diff(np.unique(x))
    return float(h.max() / h.min())


def make_fitting_set(index, spec):
    rng = np.random.default_rng([SEED, index, spec.seed] if spec.seed else [SEED, index])
    counts = tie_counts(rng, spec) if spec.ties else None
    m = spec.n if counts is None else len(counts)
    if spec.design == "regular":
        t = regular(m)
    elif spec.design == "irregular":
        t = irregular(rng, m)
    else:
        t = clustered(rng, m, spec.gap, spec.clusters)
    if counts is not None:
        t = np.repeat(t, counts)
    x = spec.x0 + spec.width * t
    truth = TRUTHS[spec.truth](t)
    sd = spec.noise * float(truth.max() - truth.min())
    if spec.weights == "uniform":
        w = rng.uniform(0.2, 5.0, spec.n)
    elif spec.weights == "lognormal":
        w = np.exp(rng.normal(0.0, 1.0, spec.n))
    else:
        w = None
    scale = np.ones(spec.n) if w is None else np.sqrt(w.mean() / w)  # sd_i ∝ 1/√w_i
    y = spec.y_scale * (truth + sd * scale * rng.standard_normal(spec.n)) + spec.y_shift
    if spec.shuffle:
        order = rng.permutation(spec.n)
        x, y, truth = x[order], y[order], truth[order]
        w = None if w is None else w[order]
    assert len(x) == spec.n
    return {
        "name": spec.name,
        "n": spec.n,
        "n_unique": len(np.unique(x)),
        "design": spec.design,
        "truth": spec.truth,
        "noise": spec.noise,
        "noise_sd": sd * spec.y_scale,
        "x_range": [float(x.min()), float(x.max())],
        "y_scale": spec.y_scale,
        "y_shift": spec.y_shift,
        "weights": spec.weights,
        "ties": spec.ties,
        "has_ties": counts is not None,
        "sorted": bool(np.all(np.diff(x) >= 0)),
        "gap_ratio": gap_ratio(x),
        "x": x,
        "y": y,
        "w": w,
        "grid": np.linspace(x.min(), x.max(), GRID_POINTS),
    }


# ---------------------------------------------------------------------------- interpolation


INTERP_Y = {
    "smooth": lambda t: np.sin(3.0 * t) + 0.3 * np.cos(11.0 * t) + t**2,
    "smooth_exp": lambda t: np.exp(-2.0 * t) * np.cos(5.0 * t),
}

# name, n, design, target gap ratio, y kind, x offset, x width
INTERPOLATION = [
    ("int_reg_n4", 4, "regular", 1.0, "smooth", 0.0, 1.0),
    ("int_reg_n5_random", 5, "regular", 1.0, "random", 0.0, 1.0),
    ("int_reg_n10", 10, "regular", 1.0, "smooth_exp", -1.0, 2.0),
    ("int_reg_n50_random", 50, "regular", 1.0, "random", 0.0, 1.0),
    ("int_reg_n200_x1000", 200, "regular", 1.0, "smooth", 0.0, 1000.0),
    ("int_reg_n500", 500, "regular", 1.0, "smooth", 0.0, 1.0),
    ("int_geom_r1e1_n6", 6, "geometric", 1e1, "smooth", 0.0, 1.0),
    ("int_geom_r1e1_n30_random", 30, "geometric", 1e1, "random", 0.0, 1.0),
    ("int_geom_r1e2_n40", 40, "geometric", 1e2, "smooth_exp", 0.0, 1.0),
    ("int_geom_r1e3_n60_random", 60, "geometric", 1e3, "random", 0.0, 1.0),
    ("int_geom_r1e4_n4", 4, "geometric", 1e4, "smooth", 0.0, 1.0),
    ("int_geom_r1e4_n80", 80, "geometric", 1e4, "smooth", 0.0, 1000.0),
    ("int_geom_r1e5_n100", 100, "geometric", 1e5, "smooth", 0.0, 1.0),
    ("int_geom_r1e5_n300_random", 300, "geometric", 1e5, "random", 0.0, 1.0),
    ("int_clu_r1e2_n25", 25, "clustered", 1e2, "smooth", 0.0, 1.0),
    ("int_clu_r1e3_n45_random", 45, "clustered", 1e3, "random", 0.0, 1.0),
    ("int_clu_r1e4_n90", 90, "clustered", 1e4, "smooth_exp", 0.0, 1.0),
    ("int_clu_r1e5_n150_random", 150, "clustered", 1e5, "random", 0.0, 1.0),
    ("int_clu_r1e5_n500_offset", 500, "clustered", 1e5, "smooth", 1e6, 1000.0),
    ("int_tiny_r1e1_n8", 8, "tiny_step", 1e1, "smooth", 0.0, 1.0),
    ("int_tiny_r1e3_n20_random", 20, "tiny_step", 1e3, "random", 0.0, 1.0),
    ("int_tiny_r1e5_n12", 12, "tiny_step", 1e5, "smooth", 0.0, 1.0),
    ("int_irr_n7_random", 7, "irregular", None, "random", 0.0, 1.0),
    ("int_irr_n100", 100, "irregular", None, "smooth", 0.0, 1.0),
    ("int_irr_n250_random_offset", 250, "irregular", None, "random", 1e6, 1.0),
]


def make_interpolation_set(index, spec):
    name, n, design, ratio, ykind, x0, width = spec
    rng = np.random.default_rng([SEED, 1000 + index])
    if design == "regular":
        h = width / (n - 1)
        step = 2.0 ** math.floor(math.log2(h))  # a power of two: exactly equal steps
        x = x0 + step * np.arange(n, dtype=float)
    else:
        if design == "geometric":  # graded mesh, steps ratio^(i/(n-2)) in random order
            steps = ratio ** (np.arange(n - 1) / (n - 2))
            steps = rng.permutation(steps) if n > 10 else steps
        elif design == "clustered":
            t = clustered(rng, n, ratio, 3 if n < 100 else 5)
            steps = np.diff(t)
        elif design == "tiny_step":  # equal steps except one, ratio times shorter
            steps = np.ones(n - 1)
            steps[(n - 1) // 2] = 1.0 / ratio
        else:
            t = irregular(rng, n)
            steps = np.diff(t)
        t = np.concatenate([[0.0], np.cumsum(steps)])
        x = x0 + width * (t / t[-1])
    t = (x - x[0]) / (x[-1] - x[0])
    y = rng.standard_normal(n) if ykind == "random" else INTERP_Y[ykind](3.0 * t)
    assert np.all(np.diff(x) > 0)
    return {
        "name": name,
        "n": n,
        "design": design,
        "target_gap_ratio": ratio,
        "gap_ratio": gap_ratio(x),
        "y_kind": ykind,
        "x": x,
        "y": y,
    }


# ---------------------------------------------------------------------------- R


def write_hex_csv(path, columns):
    names = list(columns)
    rows = zip(*(columns[k] for k in names), strict=True)
    lines = [",".join(names)]
    for row in rows:
        lines.append(",".join("NA" if v is None else float(v).hex() for v in row))
    path.write_text("\n".join(lines) + "\n")


def parse_r_value(token):
    if token == "NA":
        return None
    if token in ("Inf", "-Inf", "NaN"):
        return float(token.lower())
    return float.fromhex(token)


def read_r_fit(path):
    record, warnings = {}, None
    for line in path.read_text().splitlines():
        key, _, rest = line.partition(" ")
        if key == "warning":
            warnings = rest
            continue
        record[key] = [parse_r_value(tok) for tok in rest.split()]
    if not record:
        return None, warnings
    scalars = ("lambda", "spar", "ratio", "df", "crit", "cv_crit", "pen_crit", "range")
    for key in (*scalars, "iterations", "ier"):
        (record[key],) = record[key]
    record["iterations"] = None if record["iterations"] is None else int(record["iterations"])
    record["ier"] = None if record["ier"] is None else int(record["ier"])
    for key in ("x", "w", "yin", "y", "lev", "pred"):
        record[key] = np.array(record[key], dtype=float)
    return record, warnings


def run_r(sets, workdir):
    names = [s["name"] for s in sets]
    (workdir / "sets.txt").write_text("\n".join(names) + "\n")
    for s in sets:
        w = [None] * s["n"] if s["w"] is None else s["w"]
        write_hex_csv(workdir / f"{s['name']}.csv", {"x": s["x"], "y": s["y"], "w": w})
        write_hex_csv(workdir / f"{s['name']}_grid.csv", {"g": s["grid"]})
    done = subprocess.run(
        ["Rscript", "--vanilla", str(R_SCRIPT), str(workdir)], capture_output=True, text=True
    )
    if done.returncode:  # (R's C code also prints harmless notes, e.g. "spar-finding: …")
        sys.exit(f"R failed:\n{done.stdout}\n{done.stderr}")
    version = (workdir / "r_version.txt").read_text().strip()
    results = {}
    for s in sets:
        echo = {}
        for line in (workdir / f"{s['name']}_echo.txt").read_text().splitlines():
            key, _, rest = line.partition(" ")
            echo[key] = np.array([parse_r_value(t) for t in rest.split()])
        exact = bool(np.array_equal(echo["x"], s["x"]) and np.array_equal(echo["y"], s["y"]))
        fits = {}
        for kind in ("gcv", "cv", "fixed"):
            fits[kind] = read_r_fit(workdir / f"{s['name']}_{kind}.txt")
        results[s["name"]] = (fits, exact)
    return results, version


# ---------------------------------------------------------------------------- merged data


def merged(x, y, w):
    """Unique sorted x, summed weights, weighted means (y itself at untied x), within-tie
    weighted scatter (original weights)."""
    w = np.ones_like(x) if w is None else w
    ux, inverse, counts = np.unique(x, return_inverse=True, return_counts=True)
    W = np.bincount(inverse, w)
    ybar = np.bincount(inverse, w * y) / W
    single = counts[inverse] == 1
    ybar[inverse[single]] = y[single]
    tied = ~single
    ssw = float(np.sum(w[tied] * (y[tied] - ybar[inverse[tied]]) ** 2))
    return ux, ybar, W, ssw


# ---------------------------------------------------------------------------- Reinsch form


class Reinsch:
    """Natural cubic smoothing spline in the Reinsch form (Green & Silverman 1994, §2.3).

    Minimises Σ wᵢ (yᵢ - gᵢ)² + lam ∫ g''²;  ∫ g''² = gᵀ Q R⁻¹ Qᵀ g.  Written from the textbook
    formulas, independently of scipy's B-spline code.  ``digits``: None for float64,
    "longdouble" for numpy's extended precision, an integer for the same recursions in mpmath
    with that many significant digits (for the ill-conditioned cases)."""

    def __init__(self, x, w, digits=None):
        self.digits = digits
        if digits is None:
            self.dtype = float
            conv = np.asarray
        elif digits == "longdouble":
            self.dtype = np.longdouble

            def conv(a):
                return np.asarray(a, dtype=np.longdouble)

        else:
            self.dtype = object

            def conv(a):
                return np.array([mpmath.mpf(float(v)) for v in a], dtype=object)

        self.conv = conv
        with self._precision():
            x, w = conv(x), conv(w)
            h = np.diff(x)
            self.n = n = len(x)
            self.q0, self.q1, self.q2 = 1 / h[:-1], -(1 / h[:-1] + 1 / h[1:]), 1 / h[1:]
            self.r0 = (h[:-1] + h[1:]) / 3
            self.r1 = h[1:-1] / 6
            self.iw = iw = 1 / w
            q0, q1, q2 = self.q0, self.q1, self.q2
            self.m0 = q0**2 * iw[:-2] + q1**2 * iw[1:-1] + q2**2 * iw[2:]
            self.m1 = q1[:-1] * q0[1:] * iw[1 : n - 2] + q2[:-1] * q1[1:] * iw[2 : n - 1]
            self.m2 = q2[:-2] * q0[2:] * iw[2 : n - 2]

    def _precision(self):
        if not isinstance(self.digits, int):
            return contextlib.nullcontext()
        return mpmath.workdps(self.digits)

    def _factor(self, lams):
        """LDLᵀ of A = R + lam QᵀW⁻¹Q (pentadiagonal) for every lam (columns)."""
        N = self.n - 2
        L = len(lams)
        dtype = self.dtype
        a0 = self.r0[:, None] + lams * self.m0[:, None]
        a1 = self.r1[:, None] + lams * self.m1[:, None]
        a2 = lams * self.m2[:, None]
        D = np.zeros((N, L), dtype=dtype)
        l1 = np.zeros((N, L), dtype=dtype)
        l2 = np.zeros((N, L), dtype=dtype)
        for j in range(N):
            d = a0[j].copy()
            if j >= 1:
                d = d - l1[j - 1] ** 2 * D[j - 1]
            if j >= 2:
                d = d - l2[j - 2] ** 2 * D[j - 2]
            D[j] = d
            if j + 1 < N:
                a = a1[j].copy()
                if j >= 1:
                    a = a - l2[j - 1] * l1[j - 1] * D[j - 1]
                l1[j] = a / d
            if j + 2 < N:
                l2[j] = a2[j] / d
        return D, l1, l2

    def _band_inverse(self, D, l1, l2):
        """Band (0, 1, 2) of A⁻¹ (selected inverse: Σ = D⁻¹L⁻¹ + (I - Lᵀ) Σ)."""
        N, L = D.shape
        dtype = D.dtype
        s0 = np.zeros((N + 2, L), dtype=dtype)
        s1 = np.zeros((N + 1, L), dtype=dtype)
        s2 = np.zeros((N, L), dtype=dtype)
        for i in range(N - 1, -1, -1):
            if i + 2 < N:
                s2[i] = -(l1[i] * s1[i + 1] + l2[i] * s0[i + 2])
            if i + 1 < N:
                s1[i] = -(l1[i] * s0[i + 1] + l2[i] * s1[i + 1])
            s0[i] = 1 / D[i] - l1[i] * s1[i] - l2[i] * s2[i]
        return s0[:N], s1[: N - 1], s2[: N - 2]

    def _solve(self, y, lams):
        """LDLᵀ, band of A⁻¹, tr S = 2 + tr(A⁻¹R), and Qγ with γ = A⁻¹Qᵀy (forward and back
        substitution), all in the working precision."""
        D, l1, l2 = self._factor(lams)
        s0, s1, s2 = self._band_inverse(D, l1, l2)
        trace = 2 + (self.r0[:, None] * s0).sum(0) + 2 * (self.r1[:, None] * s1).sum(0)
        N = self.n - 2
        z = np.zeros(D.shape, dtype=D.dtype)
        qty = self.q0 * y[:-2] + self.q1 * y[1:-1] + self.q2 * y[2:]
        for j in range(N):
            zj = qty[j] + 0 * lams
            if j >= 1:
                zj = zj - l1[j - 1] * z[j - 1]
            if j >= 2:
                zj = zj - l2[j - 2] * z[j - 2]
            z[j] = zj
        gamma = np.zeros(D.shape, dtype=D.dtype)
        for j in range(N - 1, -1, -1):
            gj = z[j] / D[j]
            if j + 1 < N:
                gj = gj - l1[j] * gamma[j + 1]
            if j + 2 < N:
                gj = gj - l2[j] * gamma[j + 2]
            gamma[j] = gj
        qg = np.zeros((self.n, len(lams)), dtype=D.dtype)
        qg[:-2] += self.q0[:, None] * gamma
        qg[1:-1] += self.q1[:, None] * gamma
        qg[2:] += self.q2[:, None] * gamma
        return trace, qg, (s0, s1, s2)

    def _q_band_q(self, band):
        """diag(Q Σ Qᵀ) for Σ given by its band; row i of Q holds Q[i, i] = q0[i],
        Q[i, i-1] = q1[i-1], Q[i, i-2] = q2[i-2]."""
        n, N = self.n, self.n - 2
        dtype = band[0].dtype
        qa = [np.zeros((n,), dtype=dtype) for _ in range(3)]
        qa[0][:N], qa[1][1 : N + 1], qa[2][2:] = self.q0, self.q1, self.q2
        qsq = np.zeros((n, band[0].shape[1]), dtype=dtype)
        for a in range(3):
            for b in range(a, 3):
                # Σ[i-b, i-a] = band[b-a][i-b], for 0 <= i-b and i-a < N
                i = np.arange(b, min(n, N + a))
                term = qa[a][i, None] * qa[b][i, None] * band[b - a][i - b]
                qsq[i] += term if a == b else 2 * term
        return qsq

    def solve(self, y, lams, leverages=False):
        """Fitted values (n × len(lams)) and tr S (len(lams)) as float64; with ``leverages``,
        also diag S = 1 - lam (QA⁻¹Qᵀ)_ii / wᵢ (n × len(lams))."""
        with self._precision():
            lams = self.conv(np.atleast_1d(np.asarray(lams, dtype=float)))
            y = self.conv(y)
            trace, qg, band = self._solve(y, lams)
            fitted = y[:, None] - lams * self.iw[:, None] * qg
            out = [fitted.astype(float), trace.astype(float)]
            if leverages:
                qsq = self._q_band_q(band)
                out.append((1 - lams * self.iw[:, None] * qsq).astype(float))
            return tuple(out)

    def interpolation_limit(self, y):
        """(Σ (Qγ)ᵢ²/wᵢ, Σ (QR⁻¹Qᵀ)ᵢᵢ/wᵢ) with γ = R⁻¹Qᵀy: as lam → 0, y - f = lam W⁻¹Qγ + O(lam²)
        and tr(I - S) = lam Σ (QR⁻¹Qᵀ)ᵢᵢ/wᵢ + O(lam²)."""
        with self._precision():
            lams = self.conv(np.zeros(1))
            y = self.conv(y)
            _, qg, band = self._solve(y, lams)
            a = (qg[:, 0] ** 2 * self.iw).sum()
            b = (self._q_band_q(band)[:, 0] * self.iw).sum()
            return float(a), float(b)


# ---------------------------------------------------------------------------- B-spline form


def bspline_penalty_fit(x, y, w, lam, third=1.0 / 3.0):
    """Penalised least squares in the cubic B-spline basis with knots at all (distinct, sorted)
    x -- R's ``all.knots=TRUE`` space -- minimising Σ w (y - f)² + lam cᵀGc, G assembled as R's
    ``sgram``: on each knot interval B'' is linear, a + b s (s ∈ [0, 1]), and ∫ (a + b s)² =
    h (a² + a b + ``third`` b²).  third = 1/3 is the exact ∫ f''² (scipy's problem); R's Fortran
    has ``.3330``.  Returns the spline, its values at x and the leverages."""
    nk = len(x) + 2
    t = np.r_[[x[0]] * 3, x, [x[-1]] * 3]
    B = BSpline.design_matrix(x, t, 3)
    D2 = sparse.csr_matrix(BSpline(t, np.eye(nk), 3).derivative(2)(x))
    h = sparse.diags(np.diff(x))
    a, d = D2[:-1], D2[1:] - D2[:-1]
    G = a.T @ h @ a + 0.5 * (d.T @ h @ a + a.T @ h @ d) + third * (d.T @ h @ d)
    M = (B.T @ sparse.diags(w) @ B + lam * G).toarray()
    factor = cho_factor(M)
    c = cho_solve(factor, B.T @ (w * y))
    Bd = B.toarray()
    lev = w * np.einsum("ij,ji->i", Bd, cho_solve(factor, Bd.T))
    return BSpline(t, c, 3), Bd @ c, lev


# ---------------------------------------------------------------------------- GCV curve


def fit_and_hat_diagonal(x, y, w, lam):
    """scipy's smoothing spline of y at x, and the diagonal of its hat matrix: the same call
    also smooths every unit vector e_j (extra columns of the right-hand side), evaluated at x_j."""
    n = len(x)
    spline = make_smoothing_spline(x, np.column_stack([y, np.eye(n)]), w, lam=lam)
    B = BSpline.design_matrix(x, spline.t, 3).tocoo()
    fitted = B @ spline.c[:, 0]
    diagonal = np.bincount(B.row, B.data * spline.c[B.col, 1 + B.row], minlength=n)
    return fitted, diagonal


def scipy_fit(x, y, w, lam):
    spline = make_smoothing_spline(x, y, w, lam=lam)
    return BSpline.design_matrix(x, spline.t, 3) @ spline.c


class GCVCurve:
    """GCV(lam) = [Σ w (y - f)² / Σw] / (1 - tr S / m₊)² for the natural smoothing spline, no R.

    Reference values: the Reinsch form in long double, redone in 40-digit mpmath wherever
    float64 and long double disagree by more than ESCALATE_TRACE in tr S or ESCALATE_FIT·range
    in f (i.e. wherever long double itself may be off by more than ~1e-9).  scipy
    (make_smoothing_spline, and the trace of its hat matrix) is evaluated at every grid point
    and flagged where its GCV value is off the reference by more than SCIPY_OK_REL."""

    def __init__(self, x, y, w):
        self.ux, self.ybar, self.W, self.ssw = merged(x, y, w)
        self.sum_w = float(self.W.sum())
        self.m_pos = len(x)  # all weights here are positive
        self.span = float(self.ybar.max() - self.ybar.min())
        self.engines = [Reinsch(self.ux, self.W, d) for d in (None, EXTENDED, MP_DIGITS)]
        self.timing = {}

    def scores(self, fitted, traces):
        rss = self.ssw + (self.W[:, None] * (self.ybar[:, None] - fitted) ** 2).sum(0)
        return (rss / self.sum_w) / (1.0 - traces / self.m_pos) ** 2

    def reference(self, lams, leverages=False, trace_only=False):
        lams = np.atleast_1d(np.asarray(lams, dtype=float))
        double, extended, precise = self.engines
        out_d = double.solve(self.ybar, lams, leverages)
        out = list(extended.solve(self.ybar, lams, leverages))
        bad = np.abs(out_d[1] - out[1]) > ESCALATE_TRACE
        if not trace_only:
            s_d, s_x = self.scores(out_d[0], out_d[1]), self.scores(out[0], out[1])
            bad |= np.abs(s_d - s_x) > ESCALATE_SCORE * s_x
        if leverages:
            bad |= np.max(np.abs(out_d[2] - out[2]), axis=0) > ESCALATE_TRACE
        if bad.any():
            redo = precise.solve(self.ybar, lams[bad], leverages)
            out[0][:, bad] = redo[0]
            out[1][bad] = redo[1]
            if leverages:
                out[2][:, bad] = redo[2]
        return (*out, bad)

    def reference_score(self, lam):
        fitted, trace, _ = self.reference([lam])
        return float(self.scores(fitted, trace)[0]), float(trace[0])

    def reference_trace(self, k):
        return float(self.reference([10.0 ** (k / PER_DECADE)], trace_only=True)[1][0])

    def lam_bounds(self):
        """k range (lam = 10^(k/PER_DECADE)) from tr S >= n_x - 0.5 up to tr S <= 2.02, to a
        quarter decade: a float64 scan over whole decades 1e-40 … 1e40, then steps of a quarter
        decade with the reference trace from there."""
        nx, quarter = len(self.ux), PER_DECADE // 4
        decades = np.arange(-40, 41)
        _, tr = self.engines[0].solve(self.ybar, 10.0 ** decades.astype(float))
        k_lo = PER_DECADE * int(decades[np.nonzero(tr >= nx - TRACE_GAP)[0][-1]])
        k_hi = PER_DECADE * int(decades[np.nonzero(tr <= TRACE_HIGH)[0][0]])
        while self.reference_trace(k_lo) < nx - TRACE_GAP:
            k_lo -= quarter
        while self.reference_trace(k_lo + quarter) >= nx - TRACE_GAP:
            k_lo += quarter
        while self.reference_trace(k_hi) > TRACE_HIGH:
            k_hi += quarter
        while self.reference_trace(k_hi - quarter) <= TRACE_HIGH:
            k_hi -= quarter
        return k_lo, k_hi

    def grid(self):
        clock = time.perf_counter()
        k_lo, k_hi = self.lam_bounds()
        k = np.arange(k_lo, k_hi + 1)
        lams = 10.0 ** (k / PER_DECADE)
        fitted, traces, escalated = self.reference(lams)
        self.timing["reference"] = time.perf_counter() - clock
        scores = self.scores(fitted, traces)
        # scipy at every grid point; its hat-matrix trace at every point for n_x <= HAT_ALL,
        # else at every HAT_STRIDE-th point (elsewhere the reference trace is used)
        hat = np.ones(len(lams), bool) if len(self.ux) <= HAT_ALL else (k - k_lo) % HAT_STRIDE == 0
        s_fit = np.empty_like(fitted)
        s_tr = traces.copy()
        for j, lam in enumerate(lams):
            if hat[j]:
                s_fit[:, j], diagonal = fit_and_hat_diagonal(self.ux, self.ybar, self.W, lam)
                s_tr[j] = diagonal.sum()
            else:
                s_fit[:, j] = scipy_fit(self.ux, self.ybar, self.W, lam)
        s_scores = self.scores(s_fit, s_tr)
        self.timing["scipy"] = time.perf_counter() - clock - self.timing["reference"]
        rel = np.abs(s_scores - scores) / scores
        scipy_ok = (rel <= SCIPY_OK_REL) & (np.abs(s_tr - traces) <= SCIPY_OK_TRACE)
        i = int(np.argmin(scores))
        lo, hi = k[max(i - 1, 0)] / PER_DECADE, k[min(i + 1, len(k) - 1)] / PER_DECADE
        res = minimize_scalar(
            lambda e: self.reference_score(10.0**e)[0],
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-6},
        )
        refined_score, refined_trace = self.reference_score(10.0**res.x)
        refined_lam = 10.0**res.x
        if refined_score > scores[i]:  # keep the grid point if the refinement did not help
            refined_lam, refined_score, refined_trace = lams[i], scores[i], traces[i]
        interior = np.nonzero((scores[1:-1] < scores[:-2]) & (scores[1:-1] < scores[2:]))[0] + 1
        ok_lams = lams[scipy_ok]
        if self.ssw > 0:  # within-tie scatter: GCV -> infinity as lam -> 0
            limit = None
        else:
            a, b = self.engines[2].interpolation_limit(self.ybar)
            limit = (a / self.sum_w) / (b / self.m_pos) ** 2
        return {
            "lams": lams,
            "scores": scores,
            "traces": traces,
            "scipy_ok_runs": runs(scipy_ok),
            "best_lam": float(lams[i]),
            "best_score": float(scores[i]),
            "best_trace": float(traces[i]),
            "best_at_edge": bool(i in (0, len(lams) - 1)),
            "interpolation_limit_score": limit,
            "refined_lam": float(refined_lam),
            "refined_score": float(refined_score),
            "refined_trace": float(refined_trace),
            "local_minima_lams": [float(v) for v in lams[interior]],
            "merged_ties": bool(len(self.ux) < self.m_pos),
            "checks": {
                "mp_points": int(escalated.sum()),
                "hat_points": int(hat.sum()),
                "scipy_ok_points": int(scipy_ok.sum()),
                "scipy_ok_lam_range": [float(ok_lams.min()), float(ok_lams.max())]
                if len(ok_lams)
                else None,
                "scipy_score_max_rel_err": float(rel.max()),
                "scipy_trace_max_abs_err": float(np.max(np.abs(s_tr - traces)[hat])),
                "scipy_fit_max_err_over_range": float(np.max(np.abs(s_fit - fitted))) / self.span,
            },
        }


# ---------------------------------------------------------------------------- assembly


def runs(mask):
    """[[start, stop), …] index ranges where mask is true."""
    edges = np.diff(np.r_[0, mask.astype(int), 0])
    return [
        [int(a), int(b)]
        for a, b in zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0], strict=True)
    ]


def lam_conversions(s, lam_r):
    w = np.ones(s["n"]) if s["w"] is None else s["w"]
    r = float(np.max(s["x"]) - np.min(s["x"]))
    m_pos = int(np.count_nonzero(w > 0))
    lam_scipy = lam_r * r**3 * float(w.sum()) / m_pos
    return lam_scipy, 1.0 / (2.0 * lam_scipy)


def r_record(s, fit, curve):
    """One R fit as stored, plus the checks against scipy and the reproductions."""
    lam_scipy, lam_ours = lam_conversions(s, fit["lambda"])
    ux, ybar, W, ssw = curve.ux, curve.ybar, curve.W, curve.ssw
    m_pos = s["n"]
    rss = ssw * m_pos / float(W.sum()) + float(np.sum(fit["w"] * (fit["yin"] - fit["y"]) ** 2))
    df = float(np.sum(fit["lev"]))
    crit_gcv = (rss / m_pos) / (1.0 - df / m_pos) ** 2
    with np.errstate(divide="ignore"):
        crit_cv = float(np.mean(fit["w"] * (fit["yin"] - fit["y"]) ** 2 / (1 - fit["lev"]) ** 2))
    span = float(np.ptp(s["y"]))
    spline = make_smoothing_spline(ux, ybar, W, lam=lam_scipy)
    r_spline, r_fitted, r_lev = bspline_penalty_fit(ux, ybar, W, lam_scipy, third=R_THIRD)
    fitted, traces, lev, _ = curve.reference([lam_scipy], leverages=True)
    exact_score = float(curve.scores(fitted, traces)[0])
    record = {
        "lambda": fit["lambda"],
        "spar": fit["spar"],
        "ratio": fit["ratio"],
        "df": fit["df"],
        "crit": fit["crit"],
        "cv_crit": fit["cv_crit"],
        "pen_crit": fit["pen_crit"],
        "iterations": fit["iterations"],
        "near_interpolation": bool(df > len(ux) - 1e-3),
        "lam_scipy": lam_scipy,
        "lam_ours": lam_ours,
        "y": fit["y"],
        "lev": fit["lev"],
        "pred": fit["pred"],
        "crit_at_lambda": {"gcv": crit_gcv, "cv": crit_cv},
        "exact_at_lambda": {"gcv": exact_score, "trace": float(traces[0])},
        "checks": {
            "fitted_vs_scipy_over_range": float(np.max(np.abs(spline(ux) - fit["y"]))) / span,
            "pred_vs_scipy_over_range": float(np.max(np.abs(spline(s["grid"]) - fit["pred"])))
            / span,
            "fitted_vs_r_penalty_over_range": float(np.max(np.abs(r_fitted - fit["y"]))) / span,
            "pred_vs_r_penalty_over_range": float(np.max(np.abs(r_spline(s["grid"]) - fit["pred"])))
            / span,
            "lev_vs_r_penalty_max_abs": float(np.max(np.abs(r_lev - fit["lev"]))),
            "lev_vs_exact_max_abs": float(np.max(np.abs(lev[:, 0] - fit["lev"]))),
            "df_minus_exact_trace": df - float(traces[0]),
        },
    }
    if fit["ier"] not in (None, 0):
        record["ier"] = fit["ier"]
    return record


def assemble_fitting(s, fits, exact, engine):
    gcv_fit, _ = fits["gcv"]
    common = {k: gcv_fit[k] for k in ("x", "w", "yin")}
    for kind, (fit, _) in fits.items():
        if fit is not None:
            for k, v in common.items():
                assert np.array_equal(fit[k], v), (s["name"], kind, k)
    ux = np.unique(s["x"])
    assert np.array_equal(common["x"], ux), f"{s['name']}: R merged x values beyond exact ties"
    r = {
        "x": common["x"],
        "w": common["w"],
        "yin": common["yin"],
        "ssw": engine.ssw * s["n"] / engine.sum_w,  # with R's normalised weights
        "range": gcv_fit["range"],
        "search_lam_scipy": [
            lam_conversions(s, gcv_fit["ratio"] * 256.0 ** (3.0 * sp - 1.0))[0]
            for sp in (-1.5, 1.5)
        ],
        "echo_exact": exact,
    }
    for kind in ("gcv", "cv", "fixed"):
        fit, warning = fits[kind]
        rec = None if fit is None else r_record(s, fit, engine)
        if rec is not None:
            rec["warning"] = warning
        if kind == "cv" and s["has_ties"]:
            r["cv"], r["cv_with_ties"] = None, rec
        else:
            r[kind] = rec
    out = {k: v for k, v in s.items()}
    out["r"] = r
    return out


# ---------------------------------------------------------------------------- JSON


def to_json(obj, indent=0, step=1):
    """JSON with full-precision floats (repr), arrays on one line, nested objects indented."""
    pad, inner = " " * indent, " " * (indent + step)
    if isinstance(obj, dict):
        items = [
            f"{inner}{json.dumps(k)}: {to_json(v, indent + step, step)}" for k, v in obj.items()
        ]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}" if items else "{}"
    if isinstance(obj, np.ndarray):
        obj = obj.tolist()
    if isinstance(obj, list | tuple):
        if all(not isinstance(v, dict | list | tuple | np.ndarray) for v in obj):
            return "[" + ",".join(to_json(v) for v in obj) + "]"
        items = [inner + to_json(v, indent + step, step) for v in obj]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    if isinstance(obj, bool | np.bool_):
        return "true" if obj else "false"
    if obj is None:
        return "null"
    if isinstance(obj, int | np.integer):
        return str(int(obj))
    if isinstance(obj, float | np.floating):
        v = float(obj)
        return repr(v) if math.isfinite(v) else "null"
    return json.dumps(obj)


# ---------------------------------------------------------------------------- main


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--only", help="regular expression: fit only the matching sets (testing)")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    fitting = [make_fitting_set(i, spec) for i, spec in enumerate(FITTING)]
    if args.only:
        fitting = [s for s in fitting if re.search(args.only, s["name"])]
    interpolation = [make_interpolation_set(i, spec) for i, spec in enumerate(INTERPOLATION)]
    with tempfile.TemporaryDirectory(prefix="r_smooth_spline_") as tmp:
        r_results, r_version = run_r(fitting, Path(tmp))
    print(f"R done ({time.perf_counter() - start:.1f} s)", file=sys.stderr)
    stored = []
    for s in fitting:
        t0 = time.perf_counter()
        engine = GCVCurve(s["x"], s["y"], s["w"])
        fits, exact = r_results[s["name"]]
        out = assemble_fitting(s, fits, exact, engine)
        t_r = time.perf_counter() - t0
        out["scipy_gcv"] = engine.grid()
        stored.append(out)
        parts = ", ".join(f"{k} {v:.1f}" for k, v in engine.timing.items())
        print(
            f"{s['name']:32s} {time.perf_counter() - t0:6.1f} s (R checks {t_r:.1f}, {parts})",
            file=sys.stderr,
        )
    doc = {
        "description": "Cubic smoothing-spline references on R^1; see benchmarks/reference_sets.py",
        "generator": "benchmarks/reference_sets.py",
        "seed": SEED,
        "r_version": r_version,
        "scipy_version": scipy.__version__,
        "numpy_version": np.__version__,
        "grid_points": GRID_POINTS,
        "per_decade": PER_DECADE,
        "conventions": {
            "lam_scipy": "lambda_R * (max x - min x)**3 * sum(w) / count(w > 0)",
            "lam_ours": "1 / (2 * lam_scipy)",
            "r_gcv": "[(SSW + sum_g Wn_g (yin_g - f_g)^2) / m+] / (1 - df/m+)^2, Wn = w m+/sum w",
            "r_cv": "(1/n_unique) sum_g Wn_g (yin_g - f_g)^2 / (1 - lev_g)^2",
            "r_penalty": "R's Gram matrix uses 0.333 for 1/3 (sgram.f): R != exact spline",
            "scipy_gcv": "[sum w (y - f)^2 / sum w] / (1 - tr S / m+)^2, exact natural spline",
            "scipy_gcv_grid": "lam = 10**(k / per_decade), k integer",
        },
        "fitting": stored,
        "interpolation": interpolation,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(to_json(doc) + "\n")
    size = args.out.stat().st_size
    print(f"wrote {args.out} ({size / 1e6:.2f} MB, {time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
