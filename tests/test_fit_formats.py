"""fit / interpolate on dates/times and on rotations given as scipy objects or quaternions."""

import datetime as dt

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import casteljau
from casteljau import Rotations, Sphere, fit, interpolate, lonlat_to_sphere

START = np.datetime64("2015-08-14T00:00", "ns")


def track(m=12, seed=0):
    rng = np.random.default_rng(seed)
    hours = np.concatenate([[0.0], np.cumsum(rng.choice([3.0, 6.0], m - 1))])
    lon = 150 - 1.2 * hours / 6 + 0.2 * rng.standard_normal(m)
    lat = 12 + 0.5 * hours / 6 + 0.2 * rng.standard_normal(m)
    return hours, lonlat_to_sphere(lon, lat)


def test_datetime64_times_fit_as_hours_floats():
    hours, data = track()
    stamps = START + (hours * 3600e9).astype("timedelta64[ns]")
    by_float = fit(Sphere(2), data, hours, lam=5.0, samples=301)
    for times in (
        stamps,
        [str(s) for s in stamps],
        list(stamps.astype("datetime64[us]").astype(object)),
    ):
        by_date = fit(Sphere(2), data, times, lam=5.0, samples=301)
        assert by_date.iterations == by_float.iterations
        np.testing.assert_allclose(by_date.x, by_float.x, atol=1e-12)
        assert by_date.curve.time_axis.origin == START
        assert by_date.curve.time_axis.unit == "h"


def test_pandas_times_and_other_units():
    pd = pytest.importorskip("pandas")
    hours, data = track()
    stamps = pd.Series(pd.Timestamp("2015-08-14") + pd.to_timedelta(hours, unit="h"))
    by_float = fit(Sphere(2), data, hours * 60, lam=5.0 / 3600, samples=301)
    by_date = fit(Sphere(2), data, stamps, lam=5.0 / 3600, samples=301, time_unit="min")
    np.testing.assert_allclose(by_date.x, by_float.x, atol=1e-10)
    assert by_date.curve.domain == (0.0, hours[-1] * 60)


def test_curve_evaluates_at_datetimes():
    hours, data = track()
    stamps = START + (hours * 3600e9).astype("timedelta64[ns]")
    curve = fit(Sphere(2), data, stamps, lam=5.0, samples=301).curve
    half = START + np.timedelta64(90, "m")
    np.testing.assert_allclose(curve(half), curve(1.5), atol=1e-15)
    np.testing.assert_allclose(curve(stamps), curve(hours), atol=1e-15)
    np.testing.assert_allclose(curve(dt.datetime(2015, 8, 14, 3)), curve(3.0), atol=1e-15)
    np.testing.assert_allclose(curve("2015-08-14T06:00"), curve(6.0), atol=1e-15)
    assert curve.speed(half) == pytest.approx(float(curve.speed(1.5)))
    with pytest.raises(ValueError, match="domain"):
        curve(START - np.timedelta64(1, "D"))


def test_knots_as_datetimes():
    hours, data = track()
    stamps = START + (hours * 3600e9).astype("timedelta64[ns]")
    knots = np.linspace(0, hours[-1], 4)
    by_float = fit(Sphere(2), data, hours, lam=5.0, samples=301, knots=knots)
    knot_stamps = START + (knots * 3600e9).astype("timedelta64[ns]")
    by_date = fit(Sphere(2), data, stamps, lam=5.0, samples=301, knots=knot_stamps)
    np.testing.assert_allclose(by_date.x, by_float.x, atol=1e-12)


def test_forty_datetime64_points_do_not_converge_in_zero_iterations():
    rng = np.random.default_rng(3)
    hours = 6.0 * np.arange(40)
    lon = 150 - 0.8 * np.arange(40) + 0.3 * rng.standard_normal(40)
    lat = 10 + 0.6 * np.arange(40) + 0.3 * rng.standard_normal(40)
    stamps = START + (hours * 3600e9).astype("timedelta64[ns]")
    data = lonlat_to_sphere(lon, lat)
    result = fit(Sphere(2), data, stamps, lam=10.0)
    assert result.iterations > 0
    assert result.converged
    assert "zero up to its rounding" not in result.reason
    assert result.acceleration > 0 and result.data_term > 0
    np.testing.assert_allclose(result.x, fit(Sphere(2), data, hours, lam=10.0).x, atol=1e-12)
    assert result.curve.domain == (0.0, hours[-1])


@pytest.mark.parametrize("scalar_first", [False, True])
def test_quaternions_interpolated_give_back_the_rotations(scalar_first):
    rotations = Rotation.from_rotvec(
        np.cumsum(np.random.default_rng(1).normal(0, 0.4, (6, 3)), axis=0)
    )
    q = rotations.as_quat()
    if scalar_first:
        q = np.concatenate([q[:, 3:], q[:, :3]], axis=1)
    t = np.array([0.0, 1.0, 2.5, 3.0, 4.5, 6.0])
    result = interpolate(Rotations(3), q, t, samples=301, scalar_first=scalar_first)
    back = casteljau.matrices_to_rotation(result.curve(t))
    np.testing.assert_allclose(back.as_matrix(), rotations.as_matrix(), atol=1e-9)
    assert np.max((back.inv() * rotations).magnitude()) < 1e-9
    # a Rotation stack gives the same curve
    same = interpolate(Rotations(3), rotations, t, samples=301)
    np.testing.assert_allclose(same.x, result.x, atol=1e-6)  # to solver tolerance


def test_quaternions_on_other_manifolds_are_refused():
    q = Rotation.random(4, random_state=0).as_quat()
    with pytest.raises(ValueError, match="shape"):
        fit(Sphere(2), q, samples=100)
