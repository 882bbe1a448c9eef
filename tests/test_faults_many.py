"""fit_many under faults: nothing lost, nothing silent (one test per case of the issue)."""

import os
import subprocess
import sys

import numpy as np
import pytest
from many_tracks_helpers import track

import casteljau
from casteljau import FitResult, Sphere, TrackError, fit, fit_many
from casteljau import results_store as store
from casteljau.many import worker

S2 = Sphere(2)
LAM = 10.0
TRACKS = [track(k, m) for k, m in enumerate([6, 7, 5, 8, 6, 5])]


def fits(results):
    return [k for k, r in enumerate(results) if isinstance(r, FitResult)]


def errors(results):
    return {k: r for k, r in enumerate(results) if isinstance(r, TrackError)}


def test_a_track_that_raises_runtime_error_fails_alone(monkeypatch):
    real = worker.fit

    def flaky(manifold, data, t, **options):  # e.g. a manifold or callback that raises
        if len(t) == 7:
            raise RuntimeError("the manifold's exp broke")
        return real(manifold, data, t, **options)

    monkeypatch.setattr(worker, "fit", flaky)
    results = fit_many(S2, TRACKS, workers=1, batch_size=6, progress=False, lam=LAM)
    assert fits(results) == [0, 2, 3, 4, 5]
    assert errors(results) == {1: TrackError(1, "the manifold's exp broke", "RuntimeError")}
    for k in fits(results):
        assert results[k].cost == fit(S2, TRACKS[k][1], TRACKS[k][0], lam=LAM).cost


def test_an_unpicklable_track_fails_alone_in_the_pool():
    tracks = [*TRACKS[:5], ((float(h) for h in range(6)), TRACKS[5][1])]  # a generator as t
    results = fit_many(S2, tracks, workers=2, batch_size=3, progress=False, lam=LAM)
    assert fits(results) == [0, 1, 2, 3, 4]
    bad = errors(results)[5]
    assert bad.track_id == 5 and bad.exception_type == "TypeError"
    assert bad.reason.startswith("the track could not be sent to a worker process: ")
    assert "generator" in bad.reason


class KillIf:
    """A callback that kills the process that calls it while the flag file exists."""

    def __init__(self, flag):
        self.flag = str(flag)

    def __call__(self, *args):
        if os.path.exists(self.flag):
            os.kill(os.getpid(), 9)


def test_resume_refits_the_tracks_of_a_crash_but_not_bad_input(tmp_path):
    pytest.importorskip("pyarrow")
    flag, out = tmp_path / "die", tmp_path / "results"
    flag.touch()
    tracks = [*TRACKS[:5], ([0.0], TRACKS[5][1][:1])]  # the last: too short, bad input
    options = dict(workers=2, batch_size=3, progress=False, lam=LAM, out=out, retries=0)
    first = fit_many(S2, tracks, callback=KillIf(flag), **options)
    assert all(isinstance(r, TrackError) for r in first)
    assert {r.exception_type for r in first} == {"BrokenProcessPool"}
    assert "a worker process died while fitting it" in first[0].reason
    flag.unlink()
    again = fit_many(S2, tracks, callback=KillIf(flag), resume=True, return_results=True,
                     **options)  # fmt: skip
    assert fits(again) == [0, 1, 2, 3, 4]  # every crashed track is fitted again
    assert errors(again)[5].exception_type == "ValueError"
    frame = casteljau.read_results(out)  # one row per track: the last written
    assert list(frame.track_id) == [str(k) for k in range(6)]
    assert list(frame.ok) == [True] * 5 + [False]
    assert frame.error.iloc[5] == "data: need at least 2 data points, got 1"
    # the bad input's error record stays done: a third run fits nothing
    assert fit_many(S2, tracks, callback=KillIf(flag), resume=True, **options) == [None] * 6


def test_a_second_writer_of_the_results_folder_is_refused(tmp_path):
    pytest.importorskip("pyarrow")
    out = tmp_path / "results"
    options = dict(workers=1, batch_size=2, progress=False, lam=LAM, out=out)
    running = fit_many(S2, TRACKS, as_completed=True, **options)
    next(running)  # a run in progress holds the folder
    with pytest.raises(RuntimeError) as raised:
        fit_many(S2, TRACKS, resume=True, **options)
    message = str(raised.value)
    assert f"out={str(out)!r} is being written by another fit_many run (pid {os.getpid()}" in (
        message
    )
    assert "wait for it to finish, or write to another directory" in message
    assert len(list(running)) == len(TRACKS) - 1  # the first run is not disturbed
    assert fit_many(S2, TRACKS, resume=True, **options) == [None] * 6  # released: done
    assert len(casteljau.read_results(out)) == len(TRACKS)  # no duplicates
    assert not (out / store.LOCK_NAME).exists()


def test_the_lock_of_another_process_is_named_and_a_dead_ones_is_not_stale(tmp_path):
    pytest.importorskip("pyarrow")
    out = tmp_path / "results"
    fit_many(S2, TRACKS[:2], workers=1, progress=False, lam=LAM, out=out)
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import json, sys, time, casteljau\n"
         "from casteljau.results_store import META_NAME, ResultsWriter\n"
         "options = json.load(open(f'{sys.argv[1]}/{META_NAME}'))['options']\n"
         "w = ResultsWriter(sys.argv[1], casteljau.Sphere(2), options, resume=True)\n"
         "print('locked', flush=True)\n"
         "time.sleep(120)\n", str(out)],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(RuntimeError, match=rf"another fit_many run \(pid {holder.pid} on "):
            fit_many(S2, TRACKS, workers=1, progress=False, lam=LAM, out=out, resume=True)
    finally:
        holder.kill()  # dies holding the lock: its lock file stays behind
        holder.wait()
    assert (out / store.LOCK_NAME).exists()
    results = fit_many(S2, TRACKS, workers=1, progress=False, lam=LAM, out=out, resume=True,
                       return_results=True)  # fmt: skip
    assert results[:2] == [None, None] and fits(results) == [2, 3, 4, 5]


def test_resume_refits_a_track_whose_input_changed(tmp_path):
    pytest.importorskip("pyarrow")
    out = tmp_path / "results"
    options = dict(workers=1, batch_size=2, progress=False, lam=LAM, out=out)
    fit_many(S2, TRACKS, **options)
    t, x = track(40, 7)  # track 1, moved far away
    changed = [*TRACKS[:1], (t, x), *TRACKS[2:]]
    with pytest.warns(RuntimeWarning, match="the input of track 1 is not the one whose result"):
        results = fit_many(S2, changed, resume=True, return_results=True, **options)
    assert fits(results) == [1] and results[0] is None
    frame = casteljau.read_results(out)
    assert list(frame.track_id) == [str(k) for k in range(6)]
    assert frame.cost.iloc[1] == fit(S2, x, t, lam=LAM).cost
    curve = casteljau.load_curves(out)["1"]
    np.testing.assert_allclose(curve(t), results[1].curve(t), rtol=0, atol=1e-15)
    weighted = [*changed[:3], (*changed[3], np.linspace(1, 2, len(changed[3][0]))), *changed[4:]]
    with pytest.warns(RuntimeWarning, match="track 3"):  # new weights: a new input too
        assert fits(fit_many(S2, weighted, resume=True, return_results=True, **options)) == [3]
    assert fit_many(S2, weighted, resume=True, **options) == [None] * 6


def _storm_frame(pd):
    """The first three tracks as a DataFrame of storms S0, S1, S2 (hour, lon, lat)."""
    rows = []
    for k, (t, x) in enumerate(TRACKS[:3]):
        lon, lat = casteljau.sphere_to_lonlat(x)
        rows += [(f"S{k}", h, a, b) for h, a, b in zip(t, lon, lat, strict=True)]
    return pd.DataFrame(rows, columns=["storm", "hour", "lon", "lat"])


def test_rows_without_a_track_id_are_refused_with_their_row_numbers():
    pd = pytest.importorskip("pandas")
    frame = _storm_frame(pd)
    frame.loc[[2, 3, 9], "storm"] = np.nan  # rows of two storms without their id
    options = dict(id_column="storm", time_column="hour", lonlat=("lon", "lat"), workers=1,
                   progress=False, lam=LAM)  # fmt: skip
    with pytest.raises(ValueError) as raised:
        fit_many(S2, frame, **options)
    assert str(raised.value).startswith(
        "id_column='storm': 3 rows have no track id (missing or empty): rows 2, 3, 9 "
        "(0-based positions in the DataFrame)"
    )
    frame.loc[[2, 3, 9], "storm"] = ""
    with pytest.raises(ValueError, match="rows 2, 3, 9"):
        fit_many(S2, frame, **options)


def test_a_foreign_parquet_file_in_the_results_folder_is_named(tmp_path):
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    out = tmp_path / "results"
    fit_many(S2, TRACKS, workers=1, batch_size=3, progress=False, lam=LAM, out=out)
    foreign = out / "part-foreign.parquet"
    pq.write_table(pa.table({"a": [1, 2]}), foreign)
    message = (
        f"{foreign} is not a fit_many results partition (it has no column track_id, "
        "position, ok, ... (25 of 26)): "
    )
    with pytest.raises(ValueError) as raised:
        casteljau.read_results(out)
    assert str(raised.value).startswith(message)
    assert str(raised.value).endswith("move it out of the results directory")
    with pytest.raises(ValueError, match="is not a fit_many results partition"):
        fit_many(S2, TRACKS, workers=1, progress=False, lam=LAM, out=out, resume=True)
    table = pq.read_table(sorted(out.glob("part-*.parquet"))[0])
    table = table.set_column(0, "track_id", pa.array(range(len(table))))  # not strings
    pq.write_table(table, foreign)
    with pytest.raises(
        ValueError, match=r"part-foreign.parquet .*\(track_id is int64, not string\)"
    ):
        casteljau.load_curves(out)


def test_the_progress_bar_shows_every_finished_batch(monkeypatch):
    pytest.importorskip("tqdm")
    import io

    from casteljau.many.progress import Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    bar = Progress(117, True)
    bar.update(1, 1)  # a track refused on input, then a batch of 64 right after
    bar.update(64, 0)
    shown = terminal.getvalue().split("\r")[-1]
    assert "65/117" in shown and "failed=1" in shown
    bar.close()


STDIN_SCRIPT = """
import os, sys, tempfile
import numpy as np, casteljau
from casteljau import Sphere
tracks = []
for k in range(30):
    t = np.arange(6.0)
    v = np.column_stack([0.1 * t, 0.05 * np.sin(t + k), 0 * t])
    tracks.append((t, Sphere(2).exp(np.broadcast_to([0, 0, 1.0], (6, 3)), v)))
want = [casteljau.fit(Sphere(2), x, t, lam=10.0).cost for t, x in tracks]
res = casteljau.fit_many(Sphere(2), tracks, lam=10.0, batch_size=5, progress=False)
print("list", all(isinstance(r, casteljau.FitResult) for r in res)
      and [r.cost for r in res] == want)
out = os.path.join(tempfile.mkdtemp(), "results")
casteljau.fit_many(Sphere(2), tracks, lam=10.0, batch_size=5, progress=False, out=out)
print("out", list(casteljau.read_results(out).cost) == want)
"""


def test_a_script_on_standard_input_gets_every_tracks_result():
    run = subprocess.run([sys.executable, "-"], input=STDIN_SCRIPT, capture_output=True,
                         text=True, timeout=300)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert run.stdout.split("\n")[:2] == ["list True", "out True"]
    assert "cannot start from a main module that is not a file" in run.stderr


def test_an_unpicklable_track_fails_alone_on_dask():
    distributed = pytest.importorskip("distributed")
    tracks = [*TRACKS[:5], ((float(h) for h in range(6)), TRACKS[5][1])]
    with (
        distributed.LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None) as c,
        distributed.Client(c, set_as_default=False) as client,
    ):
        results = fit_many(S2, tracks, client=client, batch_size=3, progress=False, lam=LAM)
    assert fits(results) == [0, 1, 2, 3, 4]
    assert errors(results)[5] == TrackError(
        5, "the track could not be sent to a Dask worker: cannot pickle 'generator' object",
        "TypeError",
    )  # fmt: skip


def test_resume_refits_a_dataframe_track_refused_on_input_once_it_is_fixed(tmp_path):
    pytest.importorskip("pyarrow")
    pd = pytest.importorskip("pandas")
    frame = _storm_frame(pd)
    good = frame.lat.iloc[8]
    frame.loc[8, "lat"] = 95.0  # S1 refused on input
    options = dict(id_column="storm", time_column="hour", lonlat=("lon", "lat"), workers=1,
                   progress=False, lam=LAM, out=tmp_path / "r", return_results=True)  # fmt: skip
    first = fit_many(S2, frame, **options)
    assert "latitude 95 is not in [-90, 90]" in first[1].reason
    assert fit_many(S2, frame, resume=True, **options) == [None] * 3  # unchanged: done
    frame.loc[8, "lat"] = good
    with pytest.warns(RuntimeWarning, match="the input of track 'S1' is not the one"):
        again = fit_many(S2, frame, resume=True, **options)
    assert fits(again) == [1]
    assert casteljau.read_results(tmp_path / "r").ok.all()
