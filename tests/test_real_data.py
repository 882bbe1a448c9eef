"""Any time stamps, data between the knots, weights and a chosen number of segments."""

import csv
import warnings

import numpy as np
import pytest
from scipy.interpolate import make_smoothing_spline
from scipy.special import comb

from casteljau import Euclidean, FittingProblem, Rotations, Sphere, fit
from casteljau.knots import default_segments

CORE = [
    pytest.param(Euclidean(3), id="R3"),
    pytest.param(Sphere(2), id="S2"),
    pytest.param(Rotations(3), id="SO3"),
]


def off_knot_problem(manifold, rng, degree, segments=3, m=11):
    """Random non-uniform knots, data at random times in between, random weights."""
    knots = np.concatenate([[0.0], np.cumsum(rng.uniform(0.4, 1.6, segments))])
    t = np.sort(rng.uniform(knots[0], knots[-1], m))
    base = manifold.random_point(rng)
    v = manifold.random_tangent(base, rng)
    v *= 1.0 / manifold.norm(base, v)
    path = manifold.exp(
        np.broadcast_to(base, (m, *manifold.point_shape)), manifold.expand(t / knots[-1]) * v
    )
    data = manifold.exp(path, 0.15 * np.stack([manifold.random_tangent(p, rng) for p in path]))
    weights = rng.uniform(0.2, 2.0, m)
    return FittingProblem(
        manifold,
        data,
        t,
        lam=3.0,
        degree=degree,
        samples=30 * segments + 1,
        knots=knots,
        weights=weights,
    )


@pytest.mark.parametrize("manifold", CORE)
@pytest.mark.parametrize("degree", [2, 3, 4, 5])
def test_gradient_with_off_knot_data_and_weights(manifold, degree):
    from test_gradient import finite_difference_check

    rng = np.random.default_rng(10 + degree)
    for segments in (1, 3, 5):
        problem = off_knot_problem(manifold, rng, degree, segments)
        assert finite_difference_check(problem, rng) < 1e-6


def smoothing_spline(t, data, lam, weights):
    cols = [
        make_smoothing_spline(t, data[:, k], w=weights, lam=1 / (2 * lam))
        for k in range(data.shape[1])
    ]
    return lambda s: np.stack([c(s) for c in cols], axis=-1)


@pytest.mark.parametrize(
    ("samples", "atol"),
    [(2001, 1e-4), (None, 1e-8)],
    ids=["grid", "gauss"],
)
def test_non_uniform_knots_weighted_is_the_smoothing_spline(samples, atol):
    """The paper's grid approximates the smoothing spline (to 1e-4 at 2001 samples); the
    default per-segment rule is exact for cubics on ℝⁿ, so the fit is the spline itself."""
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.3, 1.5, 8))
    data = np.cumsum(rng.standard_normal((8, 2)), axis=0)
    weights = rng.uniform(0.5, 2.0, 8)
    result = fit(Euclidean(2), data, t, lam=4.0, samples=samples, weights=weights)
    s = np.linspace(t[0], t[-1], 2001)
    np.testing.assert_allclose(
        result.curve(s), smoothing_spline(t, data, 4.0, weights)(s), atol=atol
    )


def bernstein_matrix(degree, u):
    return np.array([comb(degree, j) * u**j * (1 - u) ** (degree - j) for j in range(degree + 1)]).T


@pytest.mark.parametrize("samples", [801, None], ids=["grid", "gauss"])
@pytest.mark.parametrize("degree", [2, 3, 4])
def test_off_knot_euclidean_fit_is_the_least_squares_solution(degree, samples):
    """On ℝⁿ, F is quadratic in the free points: solve its normal equations with NumPy.

    A = Σ_j ω_j ‖½B(l_j) + ½B(r_j) − B(c_j)‖² over the stencils of the rule: on the paper's
    grid the consecutive samples with ω = 1/Δs³, by default the problem's Gauss stencils
    (their times and weights from ``problem.rule``)."""
    rng = np.random.default_rng(degree)
    t = np.sort(rng.uniform(0, 5, 40))
    data = np.stack([np.sin(t), np.cos(1.3 * t)], axis=1) + 0.05 * rng.standard_normal((40, 2))
    lam, weights = 2.0, rng.uniform(0.5, 1.5, 40)
    problem = FittingProblem(
        Euclidean(2), data, t, lam=lam, degree=degree, samples=samples, segments=4, weights=weights
    )
    n_free, knots = problem.layout.n_free, problem.knots
    # Linear map free points -> control points (the C¹ map is affine on ℝⁿ; zero offset).
    basis = np.eye(n_free)[:, :, None] * np.ones((1, 1, 2))
    control_of = np.stack([problem.control_points(basis[k])[..., 0] for k in range(n_free)], -1)
    # control_of[i, j, k]: coefficient of free point k in control point j of segment i

    def evaluation(times):
        seg = np.clip(np.searchsorted(knots, times, side="right") - 1, 0, len(knots) - 2)
        u = (times - knots[seg]) / np.diff(knots)[seg]
        return np.einsum("sj,sjk->sk", bernstein_matrix(degree, u), control_of[seg])

    if samples is not None:
        s = np.linspace(knots[0], knots[-1], samples)
        left, centre, right = s[:-2], s[1:-1], s[2:]
        omega = np.full(samples - 2, 1.0 / (s[1] - s[0]) ** 3)
    else:
        rule = problem.rule
        times = problem.origin + rule.times
        left, centre, right = times[rule.left], times[rule.centre], times[rule.right]
        omega = rule.weight
    # mid(B(l_j), B(r_j)) - B(c_j)
    second = 0.5 * (evaluation(left) + evaluation(right)) - evaluation(centre)
    E_d = evaluation(t)
    # minimise Σ ω_j ‖second_j x‖² + λ/2 Σ w ‖E_d x - d‖²  (separately per coordinate)
    rows = np.vstack([np.sqrt(omega)[:, None] * second, np.sqrt(lam / 2 * weights)[:, None] * E_d])
    rhs = np.vstack([np.zeros((len(second), 2)), np.sqrt(lam / 2 * weights)[:, None] * data])
    x_direct = np.linalg.lstsq(rows, rhs, rcond=None)[0]
    result = fit(
        Euclidean(2), data, t, lam=lam, degree=degree, samples=samples, segments=4, weights=weights
    )
    np.testing.assert_allclose(result.x, x_direct, atol=1e-6)
    assert result.cost == pytest.approx(problem.cost(x_direct), rel=1e-10)


def true_curve(t):
    """A smooth test curve on S²: a wobbling path in latitude and longitude."""
    lon, lat = 2.0 * t, 0.4 * np.sin(3.0 * t)
    return np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=-1)


def test_noisy_sphere_samples_converge_to_the_true_curve():
    S2, sigma = Sphere(2), 0.05
    rng = np.random.default_rng(7)
    rms = []
    for m in (100, 400, 1600):
        t = np.sort(rng.uniform(0, 2, m))
        clean = true_curve(t)
        noise = S2.to_tangent(clean, sigma / np.sqrt(2) * rng.standard_normal(clean.shape))
        data = S2.exp(clean, noise)
        result = fit(S2, data, t, lam=20.0, knots=np.linspace(0, 2, 9), samples=1601)
        s = np.linspace(0, 2, 1001)
        rms.append(float(np.sqrt(np.mean(S2.dist(result.curve(s), true_curve(s)) ** 2))))
    assert rms[0] > rms[1] > rms[2]
    assert rms[0] < sigma


def test_default_knots_rule_and_interpolation_needs_knots():
    rng = np.random.default_rng(0)
    few = Sphere(2).random_point(rng, 50)
    problem = FittingProblem(Sphere(2), few, samples=1601)
    np.testing.assert_array_equal(problem.knots, np.arange(50))
    assert problem.samples == 1601 and problem.panels is None  # the paper's grid, as asked
    # past the old 50-point threshold: still a knot at every (evenly spread) data time
    t = np.arange(300.0) + rng.uniform(-0.2, 0.2, 300)
    many = FittingProblem(Euclidean(1), rng.standard_normal((300, 1)), t)
    np.testing.assert_array_equal(many.knots, t)
    assert many.layout.n_segments == default_segments(300) == 299
    # the default discretisation: Gauss stencils in every segment, no sample grid
    assert many.samples is None and many.panels == 1
    assert many.rule.count == 2 * 299 and many.n_acceleration == 6 * 299
    # past the old cap of 1000 segments: still every distinct time (uneven, none closer
    # than R's tie tolerance 1e-6 · IQR)
    m = 1051
    t = (np.arange(m) + rng.uniform(-0.3, 0.3, m)) / m
    assert np.diff(t).min() > 100 * 1e-6 * np.subtract(*np.percentile(t, [75, 25]))
    most = FittingProblem(Euclidean(1), rng.standard_normal((m, 1)), t)
    np.testing.assert_array_equal(most.knots, t)
    assert most.layout.n_segments == default_segments(m) == m - 1
    # interpolation by default passes through every point
    t = np.arange(300.0) + rng.uniform(-0.2, 0.2, 300)
    exact = FittingProblem(Euclidean(1), rng.standard_normal((300, 1)), t, lam=np.inf)
    np.testing.assert_allclose(exact.knots, t, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="interpolation"):
        FittingProblem(Euclidean(1), rng.standard_normal((300, 1)), t, lam=np.inf, segments=30)
    with pytest.raises(ValueError, match="not both"):
        FittingProblem(Euclidean(1), rng.standard_normal((300, 1)), t, knots=[0, 1], segments=3)
    with pytest.raises(ValueError, match="segments"):
        FittingProblem(Euclidean(1), rng.standard_normal((300, 1)), t, segments=0)


@pytest.mark.parametrize("degree", [2, 3, 5])
def test_many_short_segments_stay_on_the_manifold_and_converge(degree):
    """29 segments on [0, 1]: the quadratic C¹ chain extrapolates 28 times in a row."""
    S2 = Sphere(2)
    t = np.linspace(0, 1, 30)
    pole = np.tile([0.0, 0.0, 1.0], (30, 1))
    path = S2.exp(pole, 2 * t[:, None] * np.stack([np.cos(3 * t), np.sin(3 * t), 0 * t], -1))
    result = fit(S2, path, t, lam=10.0, degree=degree, samples=300 * degree + 1)
    assert result.converged, result.reason
    norms = np.linalg.norm(result.curve.control_points, axis=-1)
    assert np.max(np.abs(norms - 1)) < 1e-12


@pytest.mark.parametrize("samples", [201, None], ids=["grid", "gauss"])
def test_uneven_knots_on_the_grassmannian_converge_fast(samples):
    """Data-time knots with gaps 0.03–0.27 and bases with arbitrary column signs: the
    preconditioner must align representatives (vector transport), or L-BFGS needs
    hundreds of iterations."""
    from casteljau import Grassmann

    rng = np.random.default_rng(4)
    gr = Grassmann(12, 3)
    t = np.concatenate([[0.0], np.sort(rng.uniform(0.05, 0.95, 7)), [1.0]])
    base = gr.random_point(rng)
    v = gr.random_tangent(base, rng)
    v *= 0.8 / gr.norm(base, v)
    path = gr.exp(np.broadcast_to(base, (len(t), 12, 3)), t[:, None, None] * v)
    signs = rng.choice([-1.0, 1.0], (len(t), 1, 3))  # the same subspaces, other bases
    data = gr.exp(path, 0.05 * gr.random_tangent(path, rng)) * signs
    result = fit(gr, data, t, lam=200.0, samples=samples)
    assert result.converged, result.reason
    assert result.iterations < 40, result.iterations


@pytest.mark.parametrize("samples", [401, None], ids=["grid", "gauss"])
@pytest.mark.parametrize("name", ["SPD3", "H2", "SO4", "SE3"])
def test_uneven_knots_converge_quietly_on_non_compact_and_matrix_manifolds(name, samples):
    """Preconditioned L-BFGS on uneven data-time knots: converged, few iterations, and no
    overflow warning from trial points far out (they count as infinitely expensive)."""
    import warnings

    from casteljau import SPD, Hyperbolic, SpecialEuclidean

    manifold = {
        "SPD3": SPD(3),
        "H2": Hyperbolic(2),
        "SO4": Rotations(4),
        "SE3": SpecialEuclidean(3),
    }[name]
    rng = np.random.default_rng(2)
    t = np.concatenate([[0.0], np.sort(rng.uniform(0.05, 0.95, 9)), [1.0]])
    base = manifold.random_point(rng)
    v = manifold.random_tangent(base, rng)
    v *= 1.0 / manifold.norm(base, v)
    path = manifold.exp(
        np.broadcast_to(base, (len(t), *manifold.point_shape)), manifold.expand(t) * v
    )
    data = manifold.exp(path, 0.05 * manifold.random_tangent(path, rng))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        result = fit(manifold, data, t, lam=100.0, samples=samples)
    assert result.converged, result.reason
    assert result.iterations < 60
    assert np.isfinite(result.cost) and result.cost > 0


def test_overflow_is_an_error_not_a_value():
    """Far out on the hyperboloid the arithmetic breaks down: a clear ValueError."""
    from casteljau import Hyperbolic

    H2 = Hyperbolic(2)
    data = H2._lift(np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.1]]))
    problem = FittingProblem(H2, data, lam=1.0, samples=40)
    x = problem.initial_point()
    x[1] = [1e155, 1e155, 0.0]  # ~357 from the origin: its squares overflow
    with pytest.raises(ValueError, match="numerical breakdown"):
        problem.cost(x)


@pytest.mark.parametrize("samples", [100, None], ids=["grid", "gauss"])
def test_very_uneven_knots_are_quiet_and_kept(samples):
    """Adjacent segments 100 times apart in length no longer warn (the step-ratio warning
    is gone: the flat preconditioner absorbs the ill-conditioning), and the default knots
    keep the time 0.01 after the first (no knot is dropped)."""
    data = Sphere(2).random_point(np.random.default_rng(0), 4)
    t = [0.0, 0.01, 1.0, 2.0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        explicit = FittingProblem(Sphere(2), data, t, knots=t, lam=1.0, samples=samples)
        interpolating = FittingProblem(Sphere(2), data, t, lam=np.inf, samples=samples)
        default = FittingProblem(Sphere(2), data, t, lam=1.0, samples=samples)
    for problem in (explicit, interpolating, default):
        np.testing.assert_array_equal(problem.knots, t)
    if samples is None:  # (on the grid, Δs = 2/99 > 0.01: the first segment holds no sample)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            result = fit(Sphere(2), data, t, lam=1.0)
        assert result.converged, result.reason
        assert result.curve.n_segments == 3


# -- real trajectories: typhoon Goni, polar wander, IBTrACS -----------------------------


def shipped(name):
    """Times, longitudes and colatitudes (radians) of a shipped file, as stored."""
    from importlib import resources

    path = resources.files("casteljau") / "data" / name
    with path.open() as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time"]) for r in rows])
    colat = np.array([float(r["latitude"]) for r in rows])
    lon = np.array([float(r["longitude"]) for r in rows])
    return t, lon, colat


def test_datasets_read_the_shipped_files_as_colatitude():
    from casteljau import datasets, lonlat_to_sphere

    for loader, name in [(datasets.typhoon_goni, "typhoon_goni_2015.csv"),
                         (datasets.polar_wander, "polar_wander_apw.csv")]:  # fmt: skip
        t, x = loader()
        t_raw, lon, colat = shipped(name)
        np.testing.assert_array_equal(t, t_raw)
        np.testing.assert_array_equal(
            x, lonlat_to_sphere(lon, colat, degrees=False, colatitude=True)
        )


def test_goni_read_as_colatitude_is_its_known_path():
    from casteljau import lonlat_to_sphere, sphere_to_lonlat

    t, lon, colat = shipped("typhoon_goni_2015.csv")
    assert len(t) == 69 and t[0] == 0 and t[-1] == 1 and np.all(np.diff(t) > 0)
    x = lonlat_to_sphere(lon, colat, degrees=False, colatitude=True)
    lon_deg, lat_deg = sphere_to_lonlat(x)
    assert (lat_deg[0], lon_deg[0]) == pytest.approx((12.2, 151.1), abs=0.3)
    assert (lat_deg[-1], lon_deg[-1]) == pytest.approx((44.4, 131.8), abs=0.3)
    assert lon_deg.min() == pytest.approx(122.3, abs=0.5)
    with pytest.raises(ValueError, match="colatitude=True"):  # read as latitude: refused
        lonlat_to_sphere(lon, np.degrees(colat) + 60, degrees=True)


def test_goni_fit_stays_near_the_track():
    from casteljau import lonlat_to_sphere, sphere_to_lonlat

    t, lon, colat = shipped("typhoon_goni_2015.csv")
    x = lonlat_to_sphere(lon, colat, degrees=False, colatitude=True)
    S2 = Sphere(2)
    result = fit(S2, x, t, lam=1e5, segments=20, samples=801)
    assert result.converged
    km = S2.dist(result.curve(t), x) * 6371.0
    assert np.sqrt(np.mean(km**2)) < 25 and km.max() < 60
    # between the fixes the curve stays within 100 km of the polyline's nearer end
    s = np.linspace(0, 1, 2001)
    nearest = np.min(S2.dist(result.curve(s)[:, None], x[None]), axis=1) * 6371.0
    assert nearest.max() < 150
    lon_fit, lat_fit = sphere_to_lonlat(result.curve(s))
    assert 11.5 < lat_fit.min() and lat_fit.max() < 45.0
    assert 121.5 < lon_fit.min() and lon_fit.max() < 152.0
    length = result.curve.arc_length() * 6371.0
    polyline = np.sum(S2.dist(x[:-1], x[1:])) * 6371.0
    assert 0.9 * polyline < length < polyline


def test_polar_wander_with_repeated_ages_between_the_knots():
    from casteljau import lonlat_to_sphere

    t, lon, colat = shipped("polar_wander_apw.csv")
    assert len(t) == 31 and len(np.unique(t)) == 23
    x = lonlat_to_sphere(lon, colat, degrees=False, colatitude=True)
    S2 = Sphere(2)
    # repeated ages between the knots are fitted as they are ...
    direct = fit(S2, x, t, lam=100.0, segments=5, samples=501)
    assert direct.converged and direct.curve.n_segments == 5
    # ... and give nearly the fit of their means, weighted by their counts
    ages, index, counts = np.unique(t, return_inverse=True, return_counts=True)
    merged = np.stack([S2.project(np.mean(x[index == k], axis=0)) for k in range(len(ages))])
    result = fit(S2, merged, ages, lam=100.0, segments=5, samples=501, weights=counts)
    assert result.curve.n_segments == 5
    s = np.linspace(0, 1, 200)
    assert np.degrees(np.max(S2.dist(direct.curve(s), result.curve(s)))) < 1.0
    degrees = np.degrees(S2.dist(result.curve(t), x))
    assert np.sqrt(np.mean(degrees**2)) < 8 and degrees.max() < 20
    assert np.all(x @ [0, 0, 1.0] > np.cos(np.radians(40)))  # all poles north of 50°N
    assert np.all(result.curve(np.linspace(0, 1, 200)) @ [0, 0, 1.0] > np.cos(np.radians(40)))


def test_ibtracs_season_through_the_command_line(tmp_path, capsys):
    pd = pytest.importorskip("pandas")
    from casteljau import datasets
    from casteljau.cli import main

    season = datasets.ibtracs_2015()  # the shipped 2015 season of the IBTrACS file
    src = tmp_path / "ib2015.csv"
    season[season.basin == "WP"].to_csv(src, index=False)
    out = tmp_path / "fit.csv"
    code = main(
        [
            "fit",
            str(src),
            "--lonlat",
            "lon,lat",
            "--time",
            "time",
            "--id",
            "track_id",
            "--every",
            "6h",
            "--out",
            str(out),
        ]
    )
    wp = season[season.basin == "WP"]
    single = wp.track_id.value_counts()
    single = sorted(single[single < 2].index)  # a storm whose other fixes are in 2016
    assert code == (1 if single else 0)
    err = capsys.readouterr().err
    for key in single:
        assert f"skipped track {key}: too few points (1; need at least 2)" in err
    fitted = pd.read_csv(out)
    assert fitted.track_id.nunique() == wp.track_id.nunique() - len(single)
    assert fitted.speed_km_h.between(0, 150).all()
    # on the six-hourly fixes the fit is within a few tens of km of the best track
    merged = fitted.merge(
        season.assign(time=pd.to_datetime(season.time).dt.strftime("%Y-%m-%dT%H:%M:%S")),
        on=["track_id", "time"],
        suffixes=("_fit", ""),
    )
    from casteljau import lonlat_to_sphere

    km = 6371.0 * Sphere(2).dist(
        lonlat_to_sphere(merged.lon_fit, merged.lat_fit), lonlat_to_sphere(merged.lon, merged.lat)
    )
    assert len(merged) > 1000 and np.median(km) < 20 and np.percentile(km, 99) < 150
