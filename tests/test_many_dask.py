"""fit_many on a Dask cluster: same results as locally, nothing lost when a worker dies."""

import os
import signal
import time

import numpy as np
import pytest
from many_tracks_helpers import assert_same, track

import casteljau
from casteljau import FitResult, Sphere, TrackError, fit_many

distributed = pytest.importorskip("distributed")

S2 = Sphere(2)


TRACKS = [track(k, 4 + k % 9) for k in range(24)]


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        yield cluster


@pytest.fixture(scope="module")
def client(cluster):
    with distributed.Client(cluster, set_as_default=False) as client:
        yield client


@pytest.fixture(scope="module")
def local():
    return fit_many(S2, TRACKS, workers=1, progress=False)


def test_results_equal_the_local_ones(client, local):
    assert_same(fit_many(S2, TRACKS, client=client, batch_size=3, progress=False), local)


def test_curves_only_are_the_local_results_curves(client, local):
    curves = fit_many(S2, TRACKS, client=client, batch_size=5, progress=False,
                      return_results="curves")  # fmt: skip
    for curve, result in zip(curves, local, strict=True):
        assert type(curve) is casteljau.BezierCurve
        assert np.array_equal(curve.control_points, result.curve.control_points)


def test_scheduler_address(cluster, local):
    results = fit_many(S2, TRACKS[:5], scheduler=cluster.scheduler_address, progress=False)
    assert_same(results, local[:5])


def test_a_bad_track_becomes_an_error_record(client):
    tracks = [{"id": "one point", "t": [0.0], "data": TRACKS[0][1][:1]}, TRACKS[1]]
    results = fit_many(S2, tracks, client=client, batch_size=1, progress=False)
    assert isinstance(results[0], TrackError) and results[0].track_id == "one point"
    assert "at least 2 data points" in results[0].reason
    assert isinstance(results[1], FitResult)


def test_a_killed_worker_loses_nothing(client, local, tmp_path):
    pytest.importorskip("pyarrow")
    # slow fits (a callback that sleeps), one track per task: the kill lands mid-run
    slow = lambda *args: time.sleep(0.05)  # noqa: E731
    run = fit_many(S2, TRACKS, client=client, batch_size=1, progress=False, as_completed=True,
                   callback=slow, out=tmp_path / "r", return_results=True)  # fmt: skip
    got = {}
    victim = None
    for track_id, result in run:
        got[track_id] = result
        if len(got) == 3 and victim is None:  # 21 tracks still to fit
            victim = next(iter(client.run(os.getpid).values()))
            os.kill(victim, signal.SIGKILL)
    assert victim is not None
    assert sorted(got) == list(range(len(TRACKS)))
    assert_same([got[k] for k in range(len(TRACKS))], local)
    frame = casteljau.read_results(tmp_path / "r")
    assert list(frame.track_id) == [str(k) for k in range(len(TRACKS))] and frame.ok.all()
    np.testing.assert_allclose(frame.cost, [r.cost for r in local], rtol=1e-12)
    client.wait_for_workers(2, timeout=60)  # the nanny restarts the killed worker
    assert victim not in client.run(os.getpid).values()
