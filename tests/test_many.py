"""fit_many: many tracks in batches, in order, with error records and Parquet results."""

import os
import signal

import numpy as np
import pytest
from many_tracks_helpers import assert_same, track

import casteljau
from casteljau import FitResult, Sphere, TrackError, fit, fit_many
from casteljau import results_store as store
from casteljau.many import worker

S2 = Sphere(2)


TRACKS = [track(k, m) for k, m in enumerate([6, 11, 4, 9, 7, 5, 12, 8, 6, 10])]


def one_by_one(tracks, **options):
    return [fit(S2, data, t, **options) for t, data in tracks]


@pytest.fixture(scope="module")
def expected():
    return one_by_one(TRACKS)


def test_pairs_in_input_order_equal_one_fit_per_track(expected):
    # small batches of sorted lengths: the batches hold the tracks out of order
    results = fit_many(S2, TRACKS, batch_size=3, workers=1, progress=False)
    assert_same(results, expected)


def test_mappings_with_ids_weights_and_their_own_lam():
    tracks = [
        {"id": f"T{k}", "t": t, "data": x, "weights": np.linspace(1, 2, len(t))}
        for k, (t, x) in enumerate(TRACKS[:4])
    ]
    tracks[1]["lam"] = 100.0
    results = fit_many(S2, tracks, batch_size=2, workers=1, progress=False)
    for item, result in zip(tracks, results, strict=True):
        want = fit(S2, item["data"], item["t"], weights=item["weights"], lam=item.get("lam", "gcv"))
        assert result.lam == want.lam
        np.testing.assert_allclose(result.cost, want.cost, rtol=1e-12)
    pairs = dict(fit_many(S2, tracks, batch_size=2, workers=1, progress=False, as_completed=True))
    assert sorted(pairs) == ["T0", "T1", "T2", "T3"]


def test_dataframe_of_tracks_with_dates():
    pd = pytest.importorskip("pandas")
    rows = []
    start = np.datetime64("2015-08-14T00:00")
    for k, (t, x) in enumerate(TRACKS[:3]):
        lon, lat = casteljau.sphere_to_lonlat(x)
        for i in range(len(t)):
            rows.append((f"S{k}", start + np.timedelta64(int(t[i]), "h"), lon[i], lat[i]))
    frame = pd.DataFrame(rows, columns=["storm", "when", "lon", "lat"])
    frame = frame.sample(frac=1.0, random_state=1)  # rows out of order: sorted by time per track
    frame.loc[len(frame)] = ("BAD", start, 10.0, 95.0)
    frame.loc[len(frame)] = ("BAD", start + np.timedelta64(6, "h"), 11.0, 20.0)
    results = fit_many(
        S2,
        frame,
        id_column="storm",
        time_column="when",
        lonlat=("lon", "lat"),
        workers=1,
        progress=False,
    )
    assert len(results) == 4
    order = list(dict.fromkeys(frame.storm))  # the tracks in the order they first appear
    for name, result in zip(order[:3], results[:3], strict=True):
        t, x = TRACKS[int(name[1:])]
        np.testing.assert_allclose(result.cost, fit(S2, x, t).cost, rtol=1e-7)
        assert result.curve.time_axis.origin == start
    bad = results[3]
    assert isinstance(bad, TrackError) and bad.track_id == "BAD"
    assert "latitude 95 is not in [-90, 90]" in bad.reason and bad.exception_type == "ValueError"
    with pytest.raises(ValueError, match="time_column='date'"):
        fit_many(S2, frame, id_column="storm", time_column="date", lonlat=("lon", "lat"))
    with pytest.raises(ValueError, match="exactly one of lonlat"):
        fit_many(S2, frame, id_column="storm", time_column="when")


def test_dataframe_with_columns_quaternions_and_weights():
    pd = pytest.importorskip("pandas")
    from scipy.spatial.transform import Rotation

    t = np.arange(7.0)
    frame = pd.DataFrame({"id": np.repeat([3, 1], 7), "t": np.tile(t, 2)})
    frame["x"], frame["y"] = np.cos(frame.t / 2) + 0.1 * np.sin(3 * frame.t), frame.t / 4
    frame["w"] = 1.0 + frame.t / 7
    quat = Rotation.from_rotvec(np.outer(frame.t, [0.1, 0.3, 0.2]) ** 1.5).as_quat()
    frame[["qx", "qy", "qz", "qw"]] = quat
    plane = casteljau.Euclidean(2)
    results = fit_many(plane, frame, id_column="id", time_column="t", columns=["x", "y"],
                       weight_column="w", workers=1, progress=False)  # fmt: skip
    for k, (_, group) in enumerate(frame.groupby("id", sort=False)):
        want = fit(plane, group[["x", "y"]].to_numpy(), group.t.to_numpy(), weights=group.w)
        np.testing.assert_allclose(results[k].cost, want.cost, rtol=1e-12)
    so3 = casteljau.Rotations(3)
    results = fit_many(so3, frame, id_column="id", time_column="t",
                       quat=("qx", "qy", "qz", "qw"), workers=1, progress=False)  # fmt: skip
    want = fit(so3, quat[7:], t)
    np.testing.assert_allclose(results[1].cost, want.cost, rtol=1e-12)
    with pytest.raises(ValueError, match="quat= names 4 columns and fits on Rotations"):
        fit_many(plane, frame, id_column="id", quat=("qx", "qy", "qz", "qw"))


def test_bad_tracks_become_error_records_naming_them(expected):
    nan = TRACKS[1][1].copy()
    nan[3] = np.nan
    tracks = [
        {"id": "good", "t": TRACKS[0][0], "data": TRACKS[0][1]},
        {"id": "nan", "t": TRACKS[1][0], "data": nan},
        {"id": "single", "t": [0.0], "data": TRACKS[2][1][:1]},
        {"id": "also good", "t": TRACKS[3][0], "data": TRACKS[3][1]},
    ]
    results = fit_many(S2, tracks, batch_size=4, workers=1, progress=False)
    assert_same([results[0], results[3]], [expected[0], expected[3]])
    assert results[1] == TrackError(
        "nan", "Sphere(2): data point 3 contains NaN or inf", "ValueError"
    )
    assert results[2].track_id == "single" and "at least 2 data points" in results[2].reason
    assert "track 'single'" in str(results[2])


def test_a_batch_that_fails_as_a_whole_gives_every_track_an_error(monkeypatch):
    real = worker.fit_batch

    def fragile(manifold, tracks, **options):
        if any(len(t) == 12 for t, _, _ in tracks):
            raise MemoryError("no room")
        return real(manifold, tracks, **options)

    monkeypatch.setattr(worker, "fit_batch", fragile)
    results = fit_many(S2, TRACKS, batch_size=2, workers=1, progress=False)
    failed = [k for k, r in enumerate(results) if isinstance(r, TrackError)]
    assert 6 in failed and len(failed) == 2  # the 12-point track and its batch mate
    assert all("MemoryError" == results[k].exception_type for k in failed)
    assert "the batch of 2 tracks failed: no room" in results[6].reason
    assert sum(isinstance(r, FitResult) for r in results) == 8


def test_iterator_yields_every_track_once():
    seen = list(fit_many(S2, TRACKS, batch_size=3, workers=1, progress=False, as_completed=True))
    assert sorted(i for i, _ in seen) == list(range(len(TRACKS)))
    assert all(isinstance(r, FitResult) for _, r in seen)


def test_process_pool_equals_in_process(expected):
    results = fit_many(S2, TRACKS, batch_size=3, workers=2, progress=False)
    assert_same(results, expected)


@pytest.mark.parametrize("workers", [1, 2])
def test_curves_only_are_the_results_curves_bit_for_bit(workers, expected, tmp_path):
    tracks = [*TRACKS, ([0.0], TRACKS[0][1][:1])]  # and a refused track: still its error
    curves = fit_many(S2, tracks, batch_size=3, workers=workers, progress=False,
                      return_results="curves")  # fmt: skip
    assert isinstance(curves[-1], TrackError)
    for curve, result in zip(curves, expected, strict=False):
        assert type(curve) is casteljau.BezierCurve
        s = np.linspace(*result.curve.domain, 17)
        assert np.array_equal(curve(s), result.curve(s))
        assert np.array_equal(curve.control_points, result.curve.control_points)
    if workers == 1:  # with out=: the rows hold the whole results' summaries, as ever
        pytest.importorskip("pyarrow")
        kept = fit_many(S2, tracks[:3], workers=1, progress=False, out=tmp_path / "r",
                        return_results="curves")  # fmt: skip
        frame = casteljau.read_results(tmp_path / "r")
        assert [type(c).__name__ for c in kept] == ["BezierCurve"] * 3
        assert list(frame.cost) == [r.cost for r in expected[:3]]
    with pytest.raises(ValueError, match="return_results must be"):
        fit_many(S2, TRACKS, return_results="curve")


class DieOnce:
    """A callback that kills the first process that calls it (the flag file says so)."""

    def __init__(self, flag):
        self.flag = str(flag)

    def __call__(self, *args):
        try:
            os.close(os.open(self.flag, os.O_CREAT | os.O_EXCL))
        except FileExistsError:
            return None
        os.kill(os.getpid(), signal.SIGKILL)


def test_a_worker_process_that_dies_loses_nothing(tmp_path, expected):
    results = fit_many(S2, TRACKS, batch_size=2, workers=2, progress=False,
                       callback=DieOnce(tmp_path / "died"))  # fmt: skip
    assert (tmp_path / "died").exists()  # a worker did die, and the pool was replaced
    assert_same(results, expected)


def test_options_and_arguments_are_checked():
    with pytest.raises(TypeError, match="did you mean 'lam'"):
        fit_many(S2, TRACKS, lamda=1.0)
    with pytest.raises(TypeError, match="weights= belongs to each track"):
        fit_many(S2, TRACKS, weights=[1.0])
    with pytest.raises(ValueError, match="batch_size must be a positive integer"):
        fit_many(S2, TRACKS, batch_size=0)
    with pytest.raises(TypeError, match=r"tracks\[0\]: unknown key 'times'"):
        fit_many(S2, [{"times": [0, 1], "data": TRACKS[0][1][:2]}], progress=False)
    with pytest.raises(ValueError, match="the id 'a' is used twice"):
        fit_many(S2, [{"id": "a", "data": x} for _, x in TRACKS[:2]], progress=False)
    with pytest.raises(TypeError, match="id_column= is for a pandas DataFrame"):
        fit_many(S2, TRACKS, id_column="storm")
    with pytest.raises(TypeError, match=r"callback=.* cannot be sent to worker processes"):
        fit_many(S2, TRACKS, batch_size=2, workers=2, callback=lambda *a: None)


def test_parquet_results_rebuild_the_curves(tmp_path, expected):
    pytest.importorskip("pyarrow")
    tracks = [*TRACKS[:5], ([0.0], TRACKS[0][1][:1])]
    out = tmp_path / "results"
    results = fit_many(S2, tracks, batch_size=2, workers=1, progress=False, out=out,
                       return_results=True)  # fmt: skip
    frame = casteljau.read_results(out)
    assert list(frame.track_id) == [str(k) for k in range(6)]
    assert list(frame.ok) == [True] * 5 + [False]
    assert frame.error.iloc[5] == "data: need at least 2 data points, got 1"
    assert frame.error_type.iloc[5] == "ValueError"
    for k in range(5):
        row = frame.iloc[k]
        assert row.manifold == "Sphere(2)" and row.lam == results[k].lam  # by GCV
        assert row.cost == results[k].cost and row.iterations == results[k].iterations
        curve = casteljau.curve_from_row(row)
        s = np.linspace(*results[k].curve.domain, 13)
        assert np.array_equal(curve(s), results[k].curve(s))  # bit for bit
        assert np.array_equal(curve.knots, results[k].curve.knots)
    curves = casteljau.load_curves(out, S2)
    assert list(curves) == ["0", "1", "2", "3", "4"]
    with pytest.raises(ValueError, match="track '5' was not fitted"):
        casteljau.curve_from_row(frame.iloc[5])
    # without results kept: None for fitted tracks, the errors still come back
    again = fit_many(S2, tracks, batch_size=2, workers=1, progress=False, out=tmp_path / "b")
    assert again[:5] == [None] * 5 and isinstance(again[5], TrackError)
    assert store.read_results(tmp_path / "b").equals(frame)


def test_resume_after_an_interruption_gives_the_same_dataset(tmp_path):
    pytest.importorskip("pyarrow")
    pd = pytest.importorskip("pandas")
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    fit_many(S2, TRACKS, batch_size=2, workers=1, progress=False, out=whole)
    # an interrupted run: the consumer stops after the first batches
    run = fit_many(S2, TRACKS, batch_size=2, workers=1, progress=False, out=cut,
                   as_completed=True)  # fmt: skip
    for k, _ in enumerate(run):
        if k == 2:
            break
    run.close()
    written = store.written_ids(cut)
    assert 2 <= len(written) < len(TRACKS)
    # a partition that was being written when the process died
    (cut / ".part-x-000009.parquet.abc123.tmp").write_bytes(b"PAR1 half")
    with pytest.raises(ValueError, match="pass resume=True"):
        fit_many(S2, TRACKS, out=cut, progress=False)
    with pytest.raises(ValueError, match=r"resume=True, but .* holds results fitted with options"):
        fit_many(S2, TRACKS, out=cut, resume=True, lam=1.0, progress=False)
    results = fit_many(S2, TRACKS, batch_size=2, workers=1, progress=False, out=cut,
                       resume=True, return_results=True)  # fmt: skip
    assert sum(r is None for r in results) == len(written)  # those were skipped
    assert all(isinstance(r, FitResult) for k, r in enumerate(results) if str(k) not in written)
    pd.testing.assert_frame_equal(store.read_results(cut), store.read_results(whole))
    # resuming a finished run fits nothing and changes nothing
    assert fit_many(S2, TRACKS, out=cut, resume=True, progress=False) == [None] * len(TRACKS)
    pd.testing.assert_frame_equal(store.read_results(cut), store.read_results(whole))


def test_progress_lines_and_silence(capsys):
    fit_many(S2, TRACKS[:4], batch_size=2, workers=1, progress=0.0)
    err = capsys.readouterr().err
    assert "fit_many: 2/4 tracks, 0 failed" in err and "fit_many: 4/4 tracks, 0 failed" in err
    assert "tracks/s" in err
    fit_many(S2, TRACKS[:4], batch_size=2, workers=1, progress=False)
    assert capsys.readouterr().err == ""


def test_importing_casteljau_does_not_import_dask():
    import subprocess
    import sys

    code = "import sys, casteljau; print('distributed' in sys.modules, 'dask' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ}, check=True)  # fmt: skip
    assert done.stdout.split() == ["False", "False"]


def test_command_line_results_and_resume(tmp_path, capsys):
    pytest.importorskip("pyarrow")
    pd = pytest.importorskip("pandas")
    from casteljau.cli import main

    rows = []
    start = np.datetime64("2015-08-14T00:00")
    for k, (t, x) in enumerate(TRACKS[:5]):
        lon, lat = casteljau.sphere_to_lonlat(x)
        rows += [(f"S{k}", str(start + np.timedelta64(int(h), "h")), a, b)
                 for h, a, b in zip(t, lon, lat, strict=True)]  # fmt: skip
    rows.append(("ONE", str(start), 10.0, 10.0))
    src = tmp_path / "in.csv"
    pd.DataFrame(rows, columns=["storm", "when", "lon", "lat"]).to_csv(src, index=False)

    def run(out, *extra):
        argv = ["fit", src, "--lonlat", "lon,lat", "--time", "when", "--id", "storm",
                "--samples", "5", "--out", out, *extra]  # fmt: skip
        return main([str(a) for a in argv])

    assert run(tmp_path / "plain.csv") == 1  # ONE is skipped
    results = tmp_path / "results"
    assert run(tmp_path / "a.csv", "--results", results, "--workers", "1") == 1
    frame = casteljau.read_results(results)
    assert sorted(frame.track_id) == ["S0", "S1", "S2", "S3", "S4"] and frame.ok.all()
    assert frame.time_origin.iloc[0] == "2015-08-14T00:00:00.000000000"
    # an interrupted run: only some partitions were written
    for part in sorted(results.glob("part-*.parquet"))[1:]:
        part.unlink()
    assert run(tmp_path / "b.csv", "--results", results) == 2
    assert "pass --resume" in capsys.readouterr().err
    assert run(tmp_path / "b.csv", "--results", results, "--resume", "--workers", "1") == 1
    err = capsys.readouterr().err
    assert "skipped track ONE: too few points" in err and "5 fitted, 1 skipped" in err
    expected = pd.read_csv(tmp_path / "plain.csv")
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "a.csv"), expected)
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "b.csv"), expected)
    pd.testing.assert_frame_equal(casteljau.read_results(results), frame)
    assert run(tmp_path / "c.csv", "--resume") == 2
    assert "--resume continues the fits in --results DIR" in capsys.readouterr().err


def test_a_script_on_standard_input_gets_every_track():
    """Worker processes cannot run a main module read from stdin: fit_many runs the
    tracks in this process instead, with a warning, and loses none."""
    import subprocess
    import sys

    script = (
        "import numpy as np, casteljau\n"
        "from casteljau import Sphere\n"
        "tracks = []\n"
        "for k in range(30):\n"
        "    t = np.arange(6.0)\n"
        "    v = np.column_stack([0.1 * t, 0.05 * np.sin(t + k), 0 * t])\n"
        "    tracks.append((t, Sphere(2).exp(np.broadcast_to([0, 0, 1.0], (6, 3)), v)))\n"
        "res = casteljau.fit_many(Sphere(2), tracks, lam=10.0, workers=2, progress=False,\n"
        "                         batch_size=5)\n"
        "print(sum(isinstance(r, casteljau.TrackError) for r in res), len(res))\n"
    )
    run = subprocess.run(
        [sys.executable, "-"], input=script, capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["0", "30"]
    assert "cannot start from a main module that is not a file" in run.stderr


SESSION = """
import os, sys, warnings
import numpy as np, casteljau
from many_tracks_helpers import RecordPid, track
tracks = [track(k, 6) for k in range(12)]

def own_callback(*args):  # defined here, in the session: no worker can load it
    return None

for name, callback in [("module", RecordPid(sys.argv[1])), ("session", own_callback)]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = casteljau.fit_many(casteljau.Sphere(2), tracks, lam=10.0, workers=2,
                                 batch_size=3, progress=False, callback=callback)
    lost = sum(not isinstance(r, casteljau.FitResult) for r in res)
    print(name, len(res), lost, "|".join(str(w.message) for w in caught))
print("main", os.getpid())
"""


def run_python(*argv, **options):
    import subprocess
    import sys

    tests = os.path.dirname(os.path.abspath(__file__))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([tests, os.environ.get("PYTHONPATH", "")])}
    return subprocess.run(
        [sys.executable, *map(str, argv)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        **options,
    )


def test_an_interactive_session_gets_the_pool_or_runs_its_own_functions_here(tmp_path):
    """A notebook's main module has no file: workers load the tracks and casteljau's
    objects fine, but not a function defined in the session, which would lose every
    track in the pool; fit_many runs those here instead, with a warning."""
    run = run_python("-c", SESSION, tmp_path)
    assert run.returncode == 0, run.stderr
    lines = dict(line.split(" ", 1) for line in run.stdout.splitlines())
    assert lines["module"] == "12 0 "  # the pool, silently
    workers = {int(name) for name in os.listdir(tmp_path)}
    assert workers and int(lines["main"]) not in workers  # the callback ran in the workers
    count, lost, warning = lines["session"].split(" ", 2)
    assert (count, lost) == ("12", "0")
    assert "own_callback is defined in this interactive session" in warning


def test_a_script_without_the_main_guard_gets_every_track(tmp_path):
    """Each worker imports the main script, which starts the fit again and kills the worker:
    the pool never starts, so the tracks run in this process, with a warning."""
    script = tmp_path / "unguarded.py"
    script.write_text(
        "import numpy as np, casteljau\n"
        "from many_tracks_helpers import track\n"
        "tracks = [track(k, 6) for k in range(12)]\n"
        "res = casteljau.fit_many(casteljau.Sphere(2), tracks, lam=10.0, workers=2,\n"
        "                         batch_size=3, progress=False)\n"
        "print(len(res), sum(not isinstance(r, casteljau.FitResult) for r in res))\n"
    )
    run = run_python(script)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["12", "0"]
    assert "PoolCannotStart: fit_many: the worker processes died as they started" in run.stderr


def test_a_dataframe_track_with_an_unreadable_time_is_named_as_fit_names_it():
    pd = pytest.importorskip("pandas")
    rows = []
    for name, shift in [("A", 0), ("B", 3), ("C", 7)]:
        t, x = track(shift, 8)
        lon, lat = casteljau.sphere_to_lonlat(x)
        for i in range(len(t)):
            rows.append((name, str(np.datetime64("2015-08-14T00:00") + np.timedelta64(6 * i, "h")),
                         lon[i], lat[i]))  # fmt: skip
    frame = pd.DataFrame(rows, columns=["storm", "when", "lon", "lat"])
    frame = pd.concat([frame] * 6, ignore_index=True)  # over a hundred times: read at once
    frame["storm"] = frame["storm"] + (frame.index // 24).astype(str)
    frame = frame.sample(frac=1.0, random_state=4)
    bad = frame.index[frame.storm == "B3"][2]
    frame.loc[bad, "when"] = "noon"
    results = fit_many(S2, frame, id_column="storm", time_column="when", lonlat=("lon", "lat"),
                       workers=1, progress=False, lam=10.0)  # fmt: skip
    order = list(dict.fromkeys(frame.storm))
    failed = {order[k]: r for k, r in enumerate(results) if isinstance(r, TrackError)}
    assert list(failed) == ["B3"]
    group = frame[frame.storm == "B3"]
    with pytest.raises(ValueError) as raised:
        fit(S2, casteljau.lonlat_to_sphere(group.lon, group.lat), group.when.to_numpy())
    assert failed["B3"].reason == str(raised.value) and "cannot parse 'noon'" in str(raised.value)
    for name, result in zip(order, results, strict=True):
        if name != "B3":
            group = frame[frame.storm == name].sort_values("when", kind="stable")
            data = casteljau.lonlat_to_sphere(group.lon, group.lat)
            want = fit(S2, data, group.when.to_numpy(), lam=10.0)
            assert result.cost == want.cost
