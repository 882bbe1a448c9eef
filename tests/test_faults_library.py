"""Faults of the library's entry points ("Nothing lost, nothing silent"): each ends in a
clear error naming the parameter, or in a correct result."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import casteljau
from casteljau.manifolds import Euclidean, Hyperbolic, Sphere

HOURLY = np.arange(20) * 3600.0  # 20 hourly points, times in seconds


def _sphere_data(m=20, seed=0):
    return Sphere(2).random_point(np.random.default_rng(seed), m)


def _plane_data():
    rng = np.random.default_rng(0)
    s = np.linspace(0.0, 3.0, 20)
    return np.stack([s, np.sin(3 * s)], axis=1) + 0.05 * rng.standard_normal((20, 2))


# -- 1. convergence claims at extreme λ and tiny scales ------------------------------------


@pytest.mark.parametrize("lam", [1e20, 1e300])
def test_lam_beyond_representable_is_refused_naming_lam(lam):
    # before: converged at 0 iterations, gradient norm 1.5e4 (1e20) or inf (1e300)
    with pytest.raises(ValueError, match=r"^lam = .* too large to represent.*numpy\.inf"):
        casteljau.fit(Sphere(2), _sphere_data(), HOURLY, lam=lam)


def test_large_representable_lam_still_fits_close_to_interpolation():
    data = _sphere_data()
    result = casteljau.fit(Sphere(2), data, HOURLY, lam=1e3)
    reference = casteljau.interpolate(Sphere(2), data, HOURLY)
    assert result.converged
    assert result.acceleration == pytest.approx(reference.cost, rel=1e-9)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_infinite_gradient_is_never_converged():
    class Overflowing:  # finite entries whose norm overflows, as at lam = 1e300
        manifold = Euclidean(2)

        def cost(self, x):
            return 1e300

        def gradient(self, x):
            return np.array([1e200, 1e200])

        def preconditioner(self, x, g):
            return 1e-320 * g

        def decrement_floor(self):
            return 1e300

    result = casteljau.solvers.minimize(Overflowing(), np.zeros(2))
    assert not result.converged and "not finite" in result.reason


def test_small_lam_converges_to_the_warm_started_cost():
    data = _sphere_data()
    result = casteljau.fit(Sphere(2), data, HOURLY, lam=1e-11)
    warm = casteljau.fit(Sphere(2), data, HOURLY, lam=1e-11, init=result)
    assert result.converged
    assert result.cost == pytest.approx(warm.cost, rel=1e-9)
    # the same problem in hours (λ scales as time⁻³) has the same cost, scaled
    hours = casteljau.fit(Sphere(2), data, HOURLY / 3600, lam=1e-11 * 3600**3)
    assert result.cost == pytest.approx(hours.cost / 3600**3, rel=1e-9)


def test_tiny_euclidean_data_fit_as_the_scaled_fit():
    # before: 0 iterations, "cost zero up to its rounding noise", 7.4% off
    data, E = _plane_data(), Euclidean(2)
    reference = casteljau.fit(E, data, lam=10.0)
    start = reference.x + 0.1 * np.random.default_rng(1).standard_normal(reference.x.shape)
    scaled = casteljau.fit(E, 1e-15 * data, lam=10.0, init=1e-15 * start)
    assert scaled.converged
    error = np.max(np.abs(scaled.x - 1e-15 * reference.x)) / np.max(np.abs(1e-15 * reference.x))
    assert error < 1e-8


# -- 2. complex data or times ------------------------------------------------------------


@pytest.mark.parametrize("which", ["data", "t"])
def test_complex_inputs_are_refused_before_any_conversion(which):
    data, t = _plane_data()[:6], np.arange(6.0)
    kwargs = {"data": data, "t": t}
    kwargs[which] = kwargs[which] + 1e-3j
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning on the way
        with pytest.raises(TypeError, match=rf"^{which} must be real numbers, got complex"):
            casteljau.fit(Euclidean(2), lam=1.0, **kwargs)


# -- 3. a manifold given as a name or a class ---------------------------------------------


@pytest.mark.parametrize("manifold", ["sphere", Sphere])
def test_manifold_name_or_class_is_refused_naming_manifold(manifold):
    with pytest.raises(TypeError, match=r"^manifold must be .*Sphere\(2\)"):
        casteljau.fit(manifold, _sphere_data(6), lam=1.0)


# -- 4. points too far out -------------------------------------------------------------


def test_far_out_hyperbolic_points_are_too_far_out_not_nan():
    def point(a, b):
        return np.array([np.sqrt(1 + a * a + b * b), a, b])

    s = 1e150
    data = np.stack([point(s, 0), point(0, s), point(-s, 0), point(0, -s)])
    with pytest.raises(ValueError, match=r"^data: points too far out to represent") as err:
        casteljau.fit(Hyperbolic(2), data, lam=1.0)
    assert "NaN" not in str(err.value)


# -- 5. files ----------------------------------------------------------------------------


def _result():
    return casteljau.fit(Euclidean(2), _plane_data()[:6], lam=1.0)


@pytest.mark.parametrize("fmt", ["json", "npz"])
def test_save_to_a_missing_folder_names_the_folder(tmp_path, fmt):
    folder = tmp_path / "missing"
    with pytest.raises(FileNotFoundError, match=r"the folder .*missing.* does not exist") as err:
        casteljau.save(_result(), folder / f"fit.{fmt}")
    assert ".tmp" not in str(err.value)


def test_load_refuses_two_curves_under_one_key(tmp_path):
    path = casteljau.save({"a": _result(), "b": _result()}, tmp_path / "two.json")
    doc = json.loads(path.read_text())
    doc["keys"] = ["a", "a"]
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="two curves under the same key 'a'"):
        casteljau.load(path)
    # a JSON object with a key twice (json keeps the last) is refused too
    path.write_text('{"format": "casteljau", "format": "casteljau", "version": 1}')
    with pytest.raises(ValueError, match="the key 'format' appears twice"):
        casteljau.load(path)


def test_load_of_deeply_nested_json_names_the_file(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ValueError, match=r"deep\.json.*nested too deeply"):
        casteljau.load(path)


# -- 6. a saved result loads as a result ----------------------------------------------------


@pytest.mark.parametrize("fmt", ["json", "npz"])
def test_load_of_a_saved_result_returns_curve_lam_cost_and_options(tmp_path, fmt):
    result = _result()
    loaded = casteljau.load(casteljau.save(result, tmp_path / f"fit.{fmt}"))
    assert loaded.lam == 1.0 and loaded.cost == result.cost
    assert loaded.converged == result.converged and loaded.reason == result.reason
    assert loaded.options["degree"] == 3 and loaded.options["solver"] == "lbfgs"
    t = np.linspace(*result.curve.domain, 11)
    assert np.array_equal(loaded.curve(t), result.curve(t))
    # backward compatible: it evaluates and reads like the curve load used to return
    assert np.array_equal(loaded(t), result.curve(t))
    np.testing.assert_array_equal(loaded.knots, result.curve.knots)
    # saved again, it keeps its summary
    again = casteljau.load(casteljau.save(loaded, tmp_path / f"again.{fmt}"))
    assert again.lam == 1.0 and again.cost == result.cost
    # and warm-starts a fit as the result did
    warm = casteljau.fit(Euclidean(2), _plane_data()[:6], lam=1.0, init=loaded)
    assert warm.iterations == 0 and warm.cost == pytest.approx(result.cost, rel=1e-12)


def test_time_messages_speak_in_the_dates_given():
    """Times given as dates are reported as dates: an order error names them, and a time
    outside a curve's domain gets the domain in dates too ("domain [0, 516]" alone said
    nothing about which days)."""
    hours = np.datetime64("2020-09-01T00") + np.arange(8) * np.timedelta64(6, "h")
    x = casteljau.lonlat_to_sphere(np.linspace(120, 135, 8), np.linspace(15, 30, 8))
    swapped = hours.copy()
    swapped[3], swapped[4] = hours[4], hours[3]
    with pytest.raises(
        ValueError, match=r"t\[3\] = 2020-09-02T00:00:00 and t\[4\] = 2020-09-01T18"
    ):
        casteljau.fit(casteljau.Sphere(2), x, swapped, lam=10.0)
    curve = casteljau.fit(casteljau.Sphere(2), x, hours, lam=10.0).curve
    with pytest.raises(ValueError, match="2020-09-01T00:00:00 to 2020-09-02T18:00:00"):
        curve(np.datetime64("2020-09-05T00"))
