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
    assert "skipped track C: row 0: latitude 95 is not in [-90, 90]" in err
    assert "skipped track D: too few points (1; need at least 2)" in err
    assert "skipped track E: times: row 0: cannot parse 'yesterday'" in err
    assert "skipped track F: row 0: longitude is nan" in err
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
    from casteljau.cli import _Progress

    progress = _Progress(3, every=0.0)
    for skipped in (False, True, False):
        progress.step(skipped)
    progress.close()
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
