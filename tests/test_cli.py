"""The ``casteljau fit`` command on small tables."""

import subprocess
import sys

import numpy as np
import pytest

from casteljau.cli import main

pd = pytest.importorskip("pandas")


def tracks_csv(path, bad=False):
    rows = []
    start = np.datetime64("2015-08-14T00:00")
    for name, lon0, lat0 in [("A", 150.0, 12.0), ("B", 350.0, -20.0)]:
        for k in range(8):
            when = start + np.timedelta64(6 * k, "h")
            rows.append((name, str(when), lon0 - 1.1 * k + 0.1 * (-1) ** k, lat0 + 0.7 * k))
    if bad:
        rows += [("C", "2015-08-14T00:00", 120.0, 95.0), ("C", "2015-08-14T06:00", 121.0, 20.0)]
        rows += [("D", "2015-08-14T00:00", 120.0, 10.0)]
        rows += [("E", "yesterday", 120.0, 10.0), ("E", "2015-08-14T06:00", 121.0, 11.0)]
        rows += [("F", "2015-08-14T00:00", np.nan, 10.0), ("F", "2015-08-14T06:00", 121.0, 11.0)]
    pd.DataFrame(rows, columns=["storm", "when", "lon", "lat"]).to_csv(path, index=False)
    return path


def run(*argv):
    return main(["fit", *map(str, argv)])


def test_fit_lonlat_tracks_every_hour(tmp_path, capsys):
    src, out, curves = tracks_csv(tmp_path / "in.csv"), tmp_path / "out.csv", tmp_path / "c.npz"
    code = run(
        src,
        "--lonlat",
        "lon,lat",
        "--time",
        "when",
        "--id",
        "storm",
        "--every",
        "1h",
        "--lam",
        "10",
        "--out",
        out,
        "--curves",
        curves,
    )
    assert code == 0
    table = pd.read_csv(out)
    assert list(table.columns) == ["storm", "when", "lon", "lat", "speed_km_h"]
    assert table.groupby("storm").size().to_dict() == {"A": 43, "B": 43}
    assert table["when"].iloc[1] == "2015-08-14T01:00:00"
    b = table[table.storm == "B"]
    assert b.lon.between(0, 360).all() and b.lon.iloc[0] == pytest.approx(350.1, abs=0.05)
    a = table[table.storm == "A"]
    assert a.lon.iloc[0] == pytest.approx(150.1, abs=0.05)
    # about 1.3° per 6 h at these latitudes: 20-30 km/h
    assert a.speed_km_h.between(10, 40).all()
    import casteljau

    saved = casteljau.load(curves)
    assert set(saved) == {"A", "B"}
    assert "2 fitted, 0 skipped, 86 rows" in capsys.readouterr().err


def test_bad_tracks_are_skipped_with_a_reason(tmp_path, capsys):
    src, out = tracks_csv(tmp_path / "in.csv", bad=True), tmp_path / "out.csv"
    code = run(
        src,
        "--lonlat",
        "lon,lat",
        "--time",
        "when",
        "--id",
        "storm",
        "--samples",
        "5",
        "--out",
        out,
    )
    assert code == 1
    err = capsys.readouterr().err
    assert "skipped track C: file row 18: lat 95 is not a latitude in [-90, 90]" in err
    assert "skipped track D: too few points (1; need at least 2)" in err
    assert "skipped track E: times: file row 21: cannot parse 'yesterday'" in err
    assert "skipped track F: file row 23: lon is missing" in err
    assert sorted(pd.read_csv(out).storm.unique()) == ["A", "B"]
    assert len(pd.read_csv(out)) == 10


def test_usage_errors_exit_2_and_the_input_is_never_overwritten(tmp_path, capsys):
    src = tracks_csv(tmp_path / "in.csv")
    before = src.read_bytes()
    assert run(src, "--lonlat", "lon,lat", "--time", "when", "--out", src) == 2
    assert "is the INPUT file; refusing to overwrite it" in capsys.readouterr().err
    assert src.read_bytes() == before
    assert run(src, "--lonlat", "lon,lat", "--time", "date", "--out", tmp_path / "o.csv") == 2
    assert "INPUT has no column 'date'" in capsys.readouterr().err
    assert (
        run(
            tmp_path / "none.csv",
            "--lonlat",
            "lon,lat",
            "--time",
            "when",
            "--out",
            tmp_path / "o.csv",
        )
        == 2
    )
    assert run(src, "--lonlat", "lon", "--time", "when", "--out", tmp_path / "o.csv") == 2
    assert (
        run(
            src,
            "--lonlat",
            "lon,lat",
            "--time",
            "when",
            "--every",
            "soon",
            "--out",
            tmp_path / "o.csv",
        )
        == 2
    )
    assert "is not a duration" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        run(
            src,
            "--lonlat",
            "lon,lat",
            "--time",
            "when",
            "--every",
            "1h",
            "--samples",
            "3",
            "--out",
            tmp_path / "o.csv",
        )
    assert exit_.value.code == 2
    assert not (tmp_path / "o.csv").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["in.csv"]  # no temporary files left


def test_quaternions_and_columns(tmp_path):
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_rotvec(np.outer(np.linspace(0, 1.5, 9), [0.2, 0.5, 0.1]))
    q = rot.as_quat()
    frame = pd.DataFrame(q, columns=["qx", "qy", "qz", "qw"])
    frame["t"] = np.arange(9.0)
    frame["x"], frame["y"] = np.cos(frame.t / 3), np.sin(frame.t / 3)
    src = tmp_path / "q.csv"
    frame.to_csv(src, index=False)
    out = tmp_path / "q_out.csv"
    assert (
        run(
            src,
            "--quat",
            "qx,qy,qz,qw",
            "--time",
            "t",
            "--lam",
            "inf",
            "--samples",
            "9",
            "--out",
            out,
        )
        == 0
    )
    table = pd.read_csv(out)
    assert list(table.columns) == ["t", "qx", "qy", "qz", "qw", "speed"]
    np.testing.assert_allclose(table[["qx", "qy", "qz", "qw"]].to_numpy(), q, atol=1e-9)
    np.testing.assert_allclose(table.speed, 1.5 / 8 * np.linalg.norm([0.2, 0.5, 0.1]), rtol=1e-6)
    out = tmp_path / "s_out.csv"
    assert (
        run(
            src,
            "--columns",
            "x,y",
            "--manifold",
            "sphere",
            "--time",
            "t",
            "--every",
            "0.5",
            "--out",
            out,
        )
        == 0
    )
    table = pd.read_csv(out)
    assert len(table) == 17
    np.testing.assert_allclose(np.hypot(table.x, table.y), 1.0, atol=1e-12)
    np.testing.assert_allclose(table.speed, 1 / 3, rtol=1e-3)
    assert run(src, "--columns", "x,y", "--time", "t", "--samples", "4", "--out", out) == 0
    assert list(pd.read_csv(out).columns) == ["t", "x", "y", "speed"]


def test_parquet_round_trip_and_plot(tmp_path):
    pytest.importorskip("pyarrow")
    pytest.importorskip("matplotlib")
    src = tmp_path / "in.parquet"
    pd.read_csv(tracks_csv(tmp_path / "in.csv")).to_parquet(src)
    out, png = tmp_path / "out.parquet", tmp_path / "fit.png"
    assert (
        run(
            src,
            "--lonlat",
            "lon,lat",
            "--time",
            "when",
            "--id",
            "storm",
            "--samples",
            "7",
            "--out",
            out,
            "--plot",
            png,
        )
        == 0
    )
    table = pd.read_parquet(out)
    assert len(table) == 14 and set(table.storm) == {"A", "B"}
    assert png.stat().st_size > 5000 and png.read_bytes()[:4] == b"\x89PNG"


def test_help_documents_the_options():
    done = subprocess.run(
        [sys.executable, "-m", "casteljau.cli", "fit", "--help"], capture_output=True, text=True
    )
    assert done.returncode == 0
    for word in (
        "--lonlat",
        "--quat",
        "--columns",
        "--manifold",
        "--every",
        "--samples",
        "--curves",
        "--plot",
        "--id",
        "km/h",
        "Parquet",
        "Exit status",
        "skipped",
    ):
        assert word in done.stdout


def test_progress_lines_when_stderr_is_not_a_terminal(capsys):
    """The command's progress is fit_many's reporter, counting skipped tracks apart."""
    from casteljau.many.progress import Progress

    progress = Progress(3, 1e-9, label="casteljau fit", failures="skipped")
    for skipped in (0, 1, 0):
        progress.update(1, skipped)
    progress.close(last_line=False)
    err = capsys.readouterr().err
    assert "casteljau fit: 1/3 tracks, 0 skipped" in err
    assert "casteljau fit: 2/3 tracks, 1 skipped" in err


def test_repeated_times_are_merged_not_skipped(tmp_path, capsys):
    """Two fixes at one time (as in the polar wander file) are fitted through their mean."""
    src, out = tracks_csv(tmp_path / "in.csv"), tmp_path / "out.csv"
    table = pd.read_csv(src)
    extra = table[table.storm == "A"].iloc[[3]].assign(lat=lambda f: f.lat + 0.2)
    pd.concat([table, extra]).to_csv(src, index=False)
    code = run(src, "--lonlat", "lon,lat", "--time", "when", "--id", "storm", "--samples", "9",
               "--out", out)  # fmt: skip
    assert code == 0, capsys.readouterr().err
    assert "2 fitted, 0 skipped" in capsys.readouterr().err
    fitted = pd.read_csv(out)
    assert fitted.groupby("storm").size().to_dict() == {"A": 9, "B": 9}


def test_lam_takes_gcv_cv_or_a_number(tmp_path, capsys):
    src, out = tracks_csv(tmp_path / "in.csv"), tmp_path / "out.csv"
    common = ("--lonlat", "lon,lat", "--time", "when", "--id", "storm", "--samples", "5")
    for lam in ("gcv", "CV", "25"):
        assert run(src, *common, "--lam", lam, "--out", out) == 0
        assert len(pd.read_csv(out)) == 10
    capsys.readouterr()
    for bad in ("abc", "-1"):
        with pytest.raises(SystemExit) as exit_info:
            run(src, *common, "--lam", bad, "--out", out)
        assert exit_info.value.code == 2
        assert "--lam" in capsys.readouterr().err


def test_resampling_many_curves_at_once_equals_each_curve():
    """The command resamples all curves in a few vectorised calls: the same points and
    speeds as curve(s) and curve.speed(s) one curve at a time (bit for bit where those
    calls take the compiled tree, at 16 times or more)."""
    import argparse

    import casteljau
    from casteljau.cli import output

    rng = np.random.default_rng(2)
    curves = []
    for k in range(12):
        t = np.cumsum(rng.uniform(0.5, 3.0, 5 + k))
        lon, lat = 150 - 1.5 * t + np.sin(t + k), 10 + 0.6 * t
        curve = casteljau.fit(
            casteljau.Sphere(2), casteljau.lonlat_to_sphere(lon, lat), t + 1e3 * k
        )
        curves.append(curve.curve)
    for samples, exact in [(101, True), (5, False)]:
        args = argparse.Namespace(every=None, samples=samples)
        times, owner = output.resample_times(args, curves)
        points, speed = output.evaluate_all(curves, times, owner)
        for k, curve in enumerate(curves):
            s = times[owner == k]
            np.testing.assert_array_equal(s, np.linspace(*curve.domain, samples))
            if exact:
                np.testing.assert_array_equal(points[owner == k], curve(s))
                np.testing.assert_array_equal(speed[owner == k], curve.speed(s))
            else:
                np.testing.assert_allclose(points[owner == k], curve(s), rtol=0, atol=1e-14)
                np.testing.assert_allclose(speed[owner == k], curve.speed(s), rtol=1e-13)
    knots = [np.sort(rng.uniform(0, 10, n)) for n in rng.integers(2, 40, 50)]
    values = [rng.uniform(-1, 11, 30) for _ in knots]
    flat, count = np.concatenate(knots), np.array([len(k) for k in knots])
    owner = np.repeat(np.arange(len(knots)), 30)
    found = output.searchsorted_right(flat, np.cumsum(count) - count, count, np.concatenate(values),
                                    owner)  # fmt: skip
    want = [np.searchsorted(k, v, side="right") for k, v in zip(knots, values, strict=True)]
    np.testing.assert_array_equal(found, np.concatenate(want))


def test_quaternion_signs_continuous_per_track_at_once():
    from scipy.spatial.transform import Rotation

    from casteljau.cli import output
    from casteljau.convert import matrices_to_quaternions

    rng = np.random.default_rng(8)
    tracks = [Rotation.random(n, random_state=k).as_matrix() for k, n in enumerate([1, 5, 9, 2])]
    owner = np.repeat(np.arange(len(tracks)), [len(m) for m in tracks])
    q = matrices_to_quaternions(np.concatenate(tracks), continuous=False)
    q *= rng.choice([-1.0, 1.0], size=(len(q), 1))
    got = output.continuous_signs(q, owner)
    for k, m in enumerate(tracks):
        np.testing.assert_array_equal(got[owner == k], matrices_to_quaternions(m))


def test_csv_lines_are_the_text_pandas_writes():
    from casteljau.cli import output

    values = [0.1 + 0.2, -0.0, 1e-05, 1e16, 172.5, 2.0 / 3.0, 5e-324, 180.0]
    frame = pd.DataFrame(
        {
            "id": ["A", "B", "C", "D", "E", "F", "G", "H"],
            "n": np.arange(8),
            "when": np.datetime_as_string(np.datetime64("2015-08-14") + np.arange(8), unit="s"),
            "x": values,
        }
    )
    want = frame.to_csv(index=False, header=False).splitlines(keepends=True)
    assert output.csv_lines(frame) == want
    for name, value in [("id", "a,b"), ("id", 'say "hi"'), ("x", np.nan), ("x", np.inf)]:
        odd = frame.copy()
        odd.loc[3, name] = value
        assert output.csv_lines(odd) == odd.to_csv(index=False, header=False).splitlines(True)
    odd = frame.copy()
    odd.loc[3, "id"] = "two\nlines"
    assert output.csv_lines(odd) is None  # a field spans lines: the caller writes the table whole


def test_output_rows_follow_the_first_appearance_of_each_track(tmp_path, capsys):
    """Tracks interleaved and out of order, 300 of them (the pool, resampled as they come):
    the output follows the first appearance of each id, rows sorted by time."""
    rng = np.random.default_rng(6)
    rows = []
    for k in range(300):
        for i in range(6):
            when = np.datetime64("2015-08-14T00:00") + np.timedelta64(6 * i + k, "h")
            rows.append((f"T{k:03d}", str(when), 100 + 0.5 * k - i, 10 + 0.3 * i))
    frame = pd.DataFrame(rows, columns=["storm", "when", "lon", "lat"])
    frame = frame.iloc[rng.permutation(len(frame))]
    src, out = tmp_path / "in.csv", tmp_path / "out.csv"
    frame.to_csv(src, index=False)
    assert run(src, "--lonlat", "lon,lat", "--time", "when", "--id", "storm", "--samples",
               "3", "--lam", "10", "--workers", "2", "--out", out) == 0  # fmt: skip
    table = pd.read_csv(out)
    assert list(table.storm.drop_duplicates()) == list(frame.storm.drop_duplicates())
    first = table.groupby("storm", sort=False).when.first()
    want = frame.groupby("storm", sort=False).when.min()
    assert (first == want.loc[first.index].str.replace(" ", "T") + ":00").all()
    assert "300 fitted, 0 skipped, 900 rows" in capsys.readouterr().err
