"""Conversions: lon/lat ↔ S², datetimes ↔ float times, rotations ↔ SO(3)/SE(3), data checks."""

from __future__ import annotations

import datetime as dt
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import casteljau
from casteljau import SPD, Grassmann, Hyperbolic, Rotations, SpecialEuclidean, Sphere
from casteljau.convert import (
    TimeAxis,
    as_manifold_points,
    curve_times,
    longitude_convention,
    lonlat_to_sphere,
    matrices_to_quaternions,
    matrices_to_rotation,
    poses_to_se3,
    prepare_inputs,
    quaternions_to_matrices,
    rotations_to_matrices,
    se3_to_poses,
    sphere_to_lonlat,
    to_float_times,
)

pd = pytest.importorskip("pandas")


# -- lon/lat ------------------------------------------------------------------------------

TRACKS = {
    "180, across the date line": np.array([170.0, 175, 179.5, -178, -170, -160]),
    "360, across the date line": np.array([170.0, 175, 179.5, 182, 190, 200]),
    "360, across Greenwich": np.array([350.0, 355, 359.5, 0.25, 2, 10]),
    "180, across Greenwich": np.array([-10.0, -5, -0.5, 0.25, 2, 10]),
    "unwrapped, east of 180": np.array([150.0, 170, 179.9, 185, 200, 230]),
    "unwrapped, west of -180": np.array([-150.0, -170, -179.9, -185, -200, -230]),
    "unwrapped twice around": np.array([0.0, 100, 200, 300, 400, 500]),
}


@pytest.mark.parametrize("name", list(TRACKS))
@pytest.mark.parametrize(
    "lat", [np.linspace(-30, 60, 6), np.array([80, 89, 89.99, 89.9999, 89, 88])]
)
def test_lonlat_round_trip_keeps_the_convention(name, lat):
    lon = TRACKS[name]
    x = lonlat_to_sphere(lon, lat)
    np.testing.assert_allclose(np.sum(x * x, axis=-1), 1.0, rtol=1e-15)
    back_lon, back_lat = sphere_to_lonlat(x, convention=longitude_convention(lon))
    np.testing.assert_allclose(back_lat, lat, atol=1e-9, rtol=0)
    np.testing.assert_allclose(back_lon, lon, atol=1e-9, rtol=0)


def test_lonlat_conventions_poles_radians_and_colatitude():
    x = lonlat_to_sphere([0, 90, 180, -90, 45], [0, 0, 0, 0, 90])
    np.testing.assert_allclose(x[:4], [[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], atol=2e-16)
    np.testing.assert_allclose(x[4], [0, 0, 1], atol=1e-16)
    lon, _ = sphere_to_lonlat(lonlat_to_sphere([-180, 180, 359.9, -0.1], 0))
    np.testing.assert_allclose(lon, [180, 180, -0.1, -0.1], atol=1e-12)
    lon, _ = sphere_to_lonlat(lonlat_to_sphere([-180, 180, 359.9, -0.1], 0), convention="360")
    np.testing.assert_allclose(lon, [180, 180, 359.9, 359.9], atol=1e-12)
    assert np.all((lon >= 0) & (lon < 360))
    # a point a rounding error below longitude 0 stays in [0, 360)
    lon, _ = sphere_to_lonlat(np.array([1.0, -1e-300, 0]), convention="360")
    assert 0 <= lon < 360
    # radians and colatitude (the small data files' convention)
    rad = lonlat_to_sphere(np.deg2rad(30.0), np.deg2rad(30.0), degrees=False, colatitude=True)
    np.testing.assert_allclose(rad, lonlat_to_sphere(30.0, 60.0), atol=1e-15)
    lon, colat = sphere_to_lonlat(rad, degrees=False, colatitude=True)
    assert lon == pytest.approx(np.pi / 6) and colat == pytest.approx(np.pi / 6)
    # unwrap from a reference, and a single point
    lon, _ = sphere_to_lonlat(lonlat_to_sphere([170, -170], 0), convention="unwrap")
    np.testing.assert_allclose(lon, [170, 190])
    lon, _ = sphere_to_lonlat(lonlat_to_sphere(10.0, 0), convention=725.0)
    assert lon == pytest.approx(730.0)


def test_longitude_convention_detection():
    assert longitude_convention([10, 20, 30]) == "180"
    assert longitude_convention([100, 150, 175]) == "360"  # nearer 180 than 0
    assert longitude_convention([-10, 20]) == "180"
    assert longitude_convention([200, 350]) == "360"
    assert longitude_convention([170, 190]) == "360"
    assert longitude_convention([-170, -190]) == -170.0
    assert longitude_convention(np.deg2rad([-170, -190]), degrees=False) == pytest.approx(
        np.deg2rad(-170)
    )


@pytest.mark.parametrize(
    ("lon", "lat", "kw", "message"),
    [
        (
            [0, 1, 2],
            [0, 91, 0],
            {},
            r"row 1: latitude 91 is not in \[-90, 90\] \(degrees\); pass colatitude",
        ),
        ([0, 1, 2], [0, 10, np.nan], {}, r"row 2: latitude nan is not in"),
        ([0, 1, 2], [-90.5, 10, np.nan], {}, r"row 0: latitude -90.5"),
        ([0, np.nan, 2], [0, 10, 95], {}, r"row 1: longitude is nan"),
        (
            [0, 1],
            [0, 1.6],
            {"degrees": False},
            r"row 1: latitude 1.6 is not in \[-1.5708, 1.5708\] \(radians\)",
        ),
        ([0, 1], [0, -1], {"colatitude": True}, r"row 1: colatitude -1 is not in \[0, 180\]"),
    ],
)
def test_lonlat_bad_input(lon, lat, kw, message):
    with pytest.raises(ValueError, match=message):
        lonlat_to_sphere(lon, lat, **kw)


def test_sphere_to_lonlat_bad_input():
    with pytest.raises(ValueError, match="trailing shape"):
        sphere_to_lonlat(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="convention"):
        sphere_to_lonlat([0, 0, 1.0], convention="east")


# -- times --------------------------------------------------------------------------------

HOURS = np.array([0.0, 6.0, 12.0, 30.5])
STAMPS = np.datetime64("2015-08-20T00:00") + (HOURS * 60).astype("timedelta64[m]")


@pytest.mark.parametrize(
    "t",
    [
        STAMPS,
        STAMPS.astype("datetime64[s]"),
        [str(s) for s in STAMPS],
        [str(s) + "Z" for s in STAMPS],
        [str(s).replace("T", " ") for s in STAMPS],
        np.array([str(s) + "+00:00" for s in STAMPS]),
        [s.astype(dt.datetime) for s in STAMPS],
        [s.astype(dt.datetime).replace(tzinfo=dt.timezone.utc) for s in STAMPS],
        [
            (s.astype(dt.datetime) + dt.timedelta(hours=9)).replace(
                tzinfo=dt.timezone(dt.timedelta(hours=9))
            )
            for s in STAMPS
        ],
        pd.DatetimeIndex(STAMPS),
        pd.DatetimeIndex(STAMPS).tz_localize("UTC").tz_convert("Asia/Tokyo"),
        pd.Series(STAMPS),
        pd.Series(STAMPS).dt.tz_localize("UTC"),
        pd.Series([str(s) for s in STAMPS]),
        pd.Index([pd.Timestamp(s) for s in STAMPS]),
    ],
    ids=lambda t: type(t).__name__ + (f"[{type(t[0]).__name__}]" if len(t) else ""),
)
def test_to_float_times_accepts_every_kind_of_time(t):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        times, axis = to_float_times(t)
    np.testing.assert_array_equal(times, HOURS)
    assert axis == TimeAxis(np.datetime64("2015-08-20T00:00"), "h")
    np.testing.assert_array_equal(axis.to_datetime(times), STAMPS.astype("datetime64[ns]"))
    np.testing.assert_array_equal(axis.to_float(t), HOURS)


def test_time_units_scalars_numbers_and_durations():
    times, axis = to_float_times(STAMPS, unit="min")
    np.testing.assert_array_equal(times, HOURS * 60)
    assert axis.unit == "min" and TimeAxis(None, "hours").unit == "h"
    times, axis = to_float_times(STAMPS, unit="D")
    np.testing.assert_allclose(times, HOURS / 24, rtol=1e-15)
    # numbers stay as they are, with no origin
    times, axis = to_float_times([3, 4.5, 10])
    np.testing.assert_array_equal(times, [3, 4.5, 10])
    assert times.dtype == float and axis.origin is None
    with pytest.raises(ValueError, match="no date origin"):
        axis.to_datetime(times)
    # durations: floats in the unit, no origin
    times, axis = to_float_times(pd.to_timedelta(["0h", "90min"]))
    np.testing.assert_array_equal(times, [0, 1.5])
    assert axis.origin is None
    # one time
    times, axis = to_float_times(pd.Timestamp("2015-08-20T06:00"))
    assert times == 0 and axis.origin == np.datetime64("2015-08-20T06:00")
    assert axis.to_float("2015-08-20T07:30") == 1.5
    assert axis.to_float(2.0) == 2.0  # numbers pass
    # nanosecond resolution survives the round trip
    fine = np.datetime64("2015-08-20T00:00:00.000000001")
    assert TimeAxis.from_dict(TimeAxis(fine, "s").to_dict()).origin == fine


@pytest.mark.parametrize(
    ("t", "message"),
    [
        (["2015-08-20", "tomorrow"], r"row 1: cannot parse 'tomorrow' as an ISO-8601"),
        (np.array(["2015-08-20", "NaT"], dtype="datetime64[ns]"), r"row 1 is missing \(NaT\)"),
        (pd.Series([pd.Timestamp("2015-08-20"), pd.NaT]), r"row 1 is missing"),
        ([dt.datetime(2015, 8, 20), None], r"row 1 is missing"),
        ([object(), object()], r"row 0: .* is not a date/time"),
    ],
)
def test_bad_times(t, message):
    with pytest.raises(ValueError, match=message):
        to_float_times(t)


def _one_by_one(strings):
    from casteljau.convert.times import _parse_one

    return np.array([_parse_one(v, i) for i, v in enumerate(strings)], dtype="datetime64[ns]")


def test_many_strings_are_read_at_once_to_the_values_of_one_by_one():
    """Past a hundred strings pandas reads the common ISO forms in one call; every other
    form still goes through the parser of one string: the same values either way."""
    rng = np.random.default_rng(3)
    stamps = np.datetime64("2015-08-20T00:00") + rng.integers(0, 10**9, 400) * np.timedelta64(
        1, "ms"
    )
    forms = [
        lambda s: str(s),  # 2015-08-20T01:02:03.456
        lambda s: str(s.astype("datetime64[s]")).replace("T", " "),
        lambda s: str(s.astype("datetime64[m]")) + "Z",
        lambda s: str(s.astype("datetime64[us]")) + "+05:30",
        lambda s: str(s.astype("datetime64[D]")),
        lambda s: str(s.astype("datetime64[h]")),  # 2015-08-20T01: one by one
        lambda s: " " + str(s.astype("datetime64[s]")) + " ",  # spaces: one by one
        lambda s: str(s.astype("datetime64[s]")).replace("-", "").replace(":", ""),  # basic
    ]
    strings = np.array([forms[k % len(forms)](s) for k, s in enumerate(stamps)], dtype=object)
    times, axis = to_float_times(strings, "s")
    want = _one_by_one(strings)
    np.testing.assert_array_equal(axis.to_datetime(times), want)
    np.testing.assert_array_equal(times, (want - want[0]).astype(np.int64) / 1e9)


@pytest.mark.parametrize(
    ("row", "value", "message"),
    [
        (250, "yesterday", r"times: row 250: cannot parse 'yesterday' as an ISO-8601"),
        (7, None, r"times: row 7 is missing"),
        (99, "today", r"times: row 99: cannot parse 'today'"),  # no ISO-8601 (pandas reads it)
        (3, "1500-01-01", r"times: row 3: '1500-01-01' is outside 1677-09-22 to 2262-04-11"),
    ],
)
def test_a_bad_time_among_many_is_named_by_its_row(row, value, message):
    strings = [str(np.datetime64("2015-08-20T00:00") + np.timedelta64(k, "h")) for k in range(300)]
    strings[row] = value
    with pytest.raises(ValueError, match=message):
        to_float_times(np.array(strings, dtype=object))
    if value is not None:  # a NumPy string array, read by NumPy: the same refusal
        with pytest.raises(ValueError, match=message.replace("'", ".")):
            to_float_times(np.array(strings))


def test_times_outside_what_nanoseconds_hold_are_refused_not_wrapped():
    """datetime64[ns] holds 1677-09-22 to 2262-04-11; later years used to wrap around."""
    for t, message in [
        ([dt.datetime(1200, 1, 1), dt.datetime(2015, 1, 1)], r"row 0: datetime.datetime\(1200"),
        (np.array(["2015-01-01", "3000-01-01"], dtype="datetime64[D]"), r"row 1: 3000-01-01"),
        (["2015-01-01", "2263-01-01T00:00"], r"row 1: '2263-01-01T00:00' is outside"),
    ]:
        with pytest.raises(ValueError, match=message):
            to_float_times(t)
    times, _ = to_float_times(np.array(["1678-01-01", "1900-01-01"], dtype="datetime64[D]"))
    assert times[1] == pytest.approx(222 * 365.2425 * 24, rel=1e-4)
    with pytest.raises(ValueError, match=r"row 1: 2262-01-01.* more than 292 years from 1678"):
        to_float_times(np.array(["1678-01-01", "2262-01-01"], dtype="datetime64[D]"))


def test_longitude_conventions_of_many_tracks_are_those_of_each():
    from casteljau.convert import longitude_conventions

    rng = np.random.default_rng(5)
    tracks = [
        [10.0, 20.0],  # in both ranges, away from 0/360: "180"
        [100.0, 170.0],  # in both, mean > 90: "360"
        [-10.0, 5.0],
        [350.0, 359.9],
        [170.0, 190.0],
        [-170.0, -190.0],  # unwrapped, no jump: a reference
        [179.0, -179.0],  # wrapped in (-180, 180]
        [80.0, 100.0],  # mean exactly 90
        [-1e-300, 1e-300, 0.0],
        [370.0, 10.0],  # a jump, mean > 0
    ] + [list(rng.uniform(-400, 400, rng.integers(1, 30))) for _ in range(200)]
    lon = np.concatenate(tracks)
    starts = np.cumsum([0] + [len(t) for t in tracks])
    got = longitude_conventions(lon, starts)
    assert got == [longitude_convention(t) for t in tracks]
    assert longitude_conventions(np.zeros(0), [0, 0]) == ["180"]


def test_bad_unit():
    with pytest.raises(ValueError, match="unknown time unit 'fortnight'"):
        to_float_times(STAMPS, unit="fortnight")


def test_curve_times():
    curve = casteljau.BezierCurve(Sphere(2), np.array([[[0, 0, 1.0], [0, 1.0, 0]]]))
    np.testing.assert_array_equal(curve_times(curve, [0, 0.5]), [0, 0.5])
    with pytest.raises(ValueError, match="numeric times"):
        curve_times(curve, STAMPS)
    curve.time_axis = TimeAxis(STAMPS[0], "D")
    np.testing.assert_array_equal(curve_times(curve, ["2015-08-20T12:00"]), [0.5])
    np.testing.assert_allclose(curve.derivative("2015-08-20T12:00"), curve.derivative(0.5))


# -- rotations ---------------------------------------------------------------------------


def test_quaternions_and_rotations():
    r = Rotation.random(20, random_state=3)
    q = r.as_quat()
    m = quaternions_to_matrices(q)
    np.testing.assert_allclose(m, r.as_matrix(), atol=1e-15)
    q_first = np.concatenate([q[:, 3:], q[:, :3]], axis=1)
    np.testing.assert_allclose(quaternions_to_matrices(q_first, scalar_first=True), m, atol=1e-15)
    np.testing.assert_allclose(quaternions_to_matrices(-3.0 * q), m, atol=1e-15)  # normalised
    np.testing.assert_array_equal(rotations_to_matrices(r), r.as_matrix())
    np.testing.assert_array_equal(rotations_to_matrices(m), m)
    np.testing.assert_allclose(rotations_to_matrices(q_first, scalar_first=True), m, atol=1e-15)
    assert (matrices_to_rotation(m) * r.inv()).magnitude().max() < 1e-12
    assert matrices_to_rotation(m[0]).single
    # continuous signs along a track, the first with a non-negative scalar part
    path = Rotation.from_rotvec(np.linspace(0, 6, 40)[:, None] * np.array([0.0, 0.6, 0.8]))
    quats = matrices_to_quaternions(path.as_matrix())
    assert np.all(np.sum(quats[1:] * quats[:-1], axis=1) > 0) and quats[0, 3] >= 0
    np.testing.assert_allclose(quaternions_to_matrices(quats), path.as_matrix(), atol=1e-15)
    first = matrices_to_quaternions(path.as_matrix(), scalar_first=True)
    np.testing.assert_array_equal(first, np.concatenate([quats[:, 3:], quats[:, :3]], axis=1))
    with pytest.raises(ValueError, match="quaternion 1 is zero"):
        quaternions_to_matrices([[0, 0, 0, 1.0], [0, 0, 0, 0]])
    with pytest.raises(ValueError, match="shape"):
        rotations_to_matrices(np.zeros((3, 5)))


def test_se3_pairs():
    r = Rotation.random(5, random_state=4)
    p = np.arange(15.0).reshape(5, 3)
    x = poses_to_se3(r.as_quat(), p)
    se3 = SpecialEuclidean(3)
    assert x.shape == (5, 12)
    np.testing.assert_allclose(se3.rotation(x), r.as_matrix(), atol=1e-15)
    np.testing.assert_array_equal(se3.translation(x), p)
    np.testing.assert_array_equal(poses_to_se3(r, p), se3.point(r.as_matrix(), p))
    q, t = se3_to_poses(x)
    assert (Rotation.from_quat(q) * r.inv()).magnitude().max() < 1e-12
    np.testing.assert_array_equal(t, p)
    with pytest.raises(
        ValueError, match=r"rotations of batch shape \(5,\) but translations of batch shape \(3,\)"
    ):
        poses_to_se3(r, p[:3])


# -- data on the manifold -----------------------------------------------------------------


@pytest.mark.parametrize(
    "m", [Sphere(2), Rotations(3), SPD(3), Grassmann(5, 2), Hyperbolic(3), SpecialEuclidean(3)]
)
def test_single_precision_data_are_projected_and_far_data_refused(m):
    rng = np.random.default_rng(5)
    x = m.random_point(rng, 6)
    y = as_manifold_points(m, x.astype(np.float32))
    assert y.dtype == np.float64
    m.check_point(y, atol=1e-12)
    assert np.max(m.dist(x, y)) < 1e-6
    assert as_manifold_points(m, x) is not None
    np.testing.assert_array_equal(as_manifold_points(m, x), x)  # float64 on M: unchanged
    off = x + 1e-4 * rng.standard_normal(x.shape)
    with pytest.raises(ValueError, match=r"off the manifold by up to .*M\.project"):
        as_manifold_points(m, off)
    with pytest.raises(ValueError, match=r"more than the 1e-06 allowed for float32"):
        as_manifold_points(m, off.astype(np.float32))


def test_manifold_points_bad_input():
    with pytest.raises(ValueError, match="data point 1 contains NaN"):
        as_manifold_points(Sphere(2), [[0, 0, 1.0], [np.nan, 0, 1]])
    with pytest.raises(ValueError, match=r"shape \(m, 3\)"):
        as_manifold_points(Sphere(2), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="numeric"):
        as_manifold_points(Sphere(2), [["a", "b", "c"]])


# -- prepare_inputs, and what fit() makes of it ----------------------------------------------


def test_prepare_inputs_rotations_and_datetimes_interpolate():
    rotations = Rotation.from_rotvec(
        np.array([[0, 0, 0], [0.3, 0.1, 0], [0.5, 0.6, 0.2], [0.4, 1.0, 0.9], [0.1, 1.2, 1.5]])
    )
    stamps = pd.date_range("2024-03-01", periods=5, freq="30min")
    for data in (rotations, rotations.as_quat(), rotations.as_quat().astype(np.float32)):
        points, t, axis = prepare_inputs(Rotations(3), data, stamps, time_unit="min")
        np.testing.assert_array_equal(t, [0, 30, 60, 90, 120])
        assert axis.origin == np.datetime64("2024-03-01") and axis.unit == "min"
        result = casteljau.interpolate(Rotations(3), points, t, samples=201)
        back = matrices_to_rotation(result.curve(t))
        assert (back * rotations.inv()).magnitude().max() < 1e-6
    points, _, _ = prepare_inputs(Rotations(3), rotations, None)
    points_first, _, _ = prepare_inputs(
        Rotations(3), np.roll(rotations.as_quat(), 1, axis=1), None, scalar_first=True
    )
    np.testing.assert_allclose(points_first, points, atol=1e-15)
    result = casteljau.interpolate(Rotations(3), points, samples=201)
    assert (
        matrices_to_rotation(result.curve([0, 1, 2, 3, 4])) * rotations.inv()
    ).magnitude().max() < 1e-9


def test_prepare_inputs_se3_sphere_and_errors():
    r = Rotation.random(4, random_state=6)
    p = np.arange(12.0).reshape(4, 3)
    se3 = SpecialEuclidean(3)
    expected = se3.point(r.as_matrix(), p)
    for data in ((r, p), (r.as_quat(), p), (r.as_matrix(), p), se3.to_matrix(expected)):
        points, t, axis = prepare_inputs(se3, data, [0.0, 1.0, 2.5, 4.0])
        np.testing.assert_allclose(points, expected, atol=1e-15)
        np.testing.assert_array_equal(t, [0, 1, 2.5, 4])
        assert axis.origin is None
    bad = se3.to_matrix(expected)
    bad[2, 3, 0] = 1.0
    with pytest.raises(ValueError, match=r"homogeneous matrix 2 does not end"):
        prepare_inputs(se3, bad)
    with pytest.raises(ValueError, match="a scipy Rotation is data for Rotations"):
        prepare_inputs(Sphere(2), r)
    with pytest.raises(ValueError, match=r"for SE\(3\) pass \(rotations, translations\)"):
        prepare_inputs(se3, r)
    # sphere data from lon/lat, float32, ISO times
    x = lonlat_to_sphere([150.0, 140, 130], [12.0, 16, 20]).astype(np.float32)
    points, t, axis = prepare_inputs(
        Sphere(2), x, ["2015-08-20T00:00", "2015-08-20T06:00", "2015-08-21"]
    )
    np.testing.assert_array_equal(t, [0, 6, 24])
    assert points.dtype == np.float64 and axis.unit == "h"
    points, t, axis = prepare_inputs(Sphere(2), x, None)
    assert t is None and axis.origin is None
