"""``casteljau fit`` faults: nothing lost, nothing silent (one test per case).

Each case ends as a user expects: a clear error naming the option, column or row of
INPUT (exit status 2, or 1 for a skipped track), or a correct result; never a lost
output, a silent wrong answer, a traceback or a process left behind.
"""

import gzip
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from casteljau.cli import main

pd = pytest.importorskip("pandas")


def storms(path, edit=None, n=8):
    """Two tracks near 119°E and 120°E, six-hourly; ``edit(frame)`` spoils a row."""
    rows = []
    start = np.datetime64("2015-08-14T00:00")
    for name, lon0, lat0 in [("A", 119.0, 12.0), ("B", 120.0, 15.0)]:
        for k in range(n):
            when = str(start + np.timedelta64(6 * k, "h"))
            rows.append((name, when, lon0 + 0.5 * k + 0.05 * (-1) ** k, lat0 + 0.3 * k))
    frame = pd.DataFrame(rows, columns=["storm", "when", "lon", "lat"]).astype(object)
    if edit is not None:
        edit(frame)
    frame.to_csv(path, index=False)
    return path


def run(src, *argv, out=None):
    args = ["fit", str(src), "--lonlat", "lon,lat", "--time", "when", "--id", "storm"]
    return main([*args, *map(str, argv), *(["--out", str(out)] if out is not None else [])])


def set_cell(row, column, value):
    def edit(frame):
        frame.loc[row, column] = value

    return edit


# -- 1. outputs that are the same file ---------------------------------------------------


def test_outputs_that_are_one_file_are_refused_before_any_work(tmp_path, capsys):
    src = storms(tmp_path / "in.csv")
    r = tmp_path / "r.csv"
    assert run(src, "--plot", r, out=r) == 2
    err = capsys.readouterr().err
    assert "--out and --plot are the same file" in err and "Traceback" not in err
    assert not r.exists()
    j = tmp_path / "r.json"
    assert run(src, "--curves", tmp_path / "." / "r.json", out=j) == 2
    assert "--out and --curves are the same file" in capsys.readouterr().err
    assert not j.exists()
    before = src.read_bytes()
    assert run(src, "--curves", src, out=tmp_path / "o.csv") == 2
    assert "--curves" in (err := capsys.readouterr().err) and "is the INPUT file" in err
    assert src.read_bytes() == before and not (tmp_path / "o.csv").exists()


# -- 2. compressed OUTPUT ----------------------------------------------------------------


def test_compressed_output_is_compressed_as_its_suffix_says(tmp_path, capsys):
    src = storms(tmp_path / "in.csv")
    plain, packed = tmp_path / "o.csv", tmp_path / "o.csv.gz"
    assert run(src, "--lam", "10", out=plain) == 0
    assert run(src, "--lam", "10", out=packed) == 0
    assert gzip.decompress(packed.read_bytes()) == plain.read_bytes()
    for suffix in ("bz2", "xz"):
        target = tmp_path / f"o.csv.{suffix}"
        assert run(src, "--lam", "10", out=target) == 0
        assert pd.read_csv(target).equals(pd.read_csv(plain))
        assert target.read_bytes() != plain.read_bytes()
    capsys.readouterr()
    assert run(src, out=tmp_path / "o.csv.zip") == 2
    assert "--out" in capsys.readouterr().err and not (tmp_path / "o.csv.zip").exists()
    assert run(src, out=tmp_path / "o.parquet.gz") == 2
    assert "a Parquet file compresses itself" in capsys.readouterr().err


# -- 3. coordinates that cannot be used, named by column and file row -----------------


def test_bad_coordinates_name_the_column_and_the_file_row(tmp_path, capsys):
    out = tmp_path / "o.csv"
    # row 3 of the table is file row 5 (the header is file row 1)
    cases = [
        (set_cell(3, "lon", 400.0), "file row 5: lon 400 is not a longitude in [-180, 360]"),
        (set_cell(3, "lat", "abc"), "file row 5: lat 'abc' is not a number"),
        (set_cell(3, "lat", 95.0), "file row 5: lat 95 is not a latitude in [-90, 90]"),
        (set_cell(3, "lat", np.nan), "file row 5: lat is missing"),
    ]
    for edit, message in cases:
        src = storms(tmp_path / "in.csv", edit)
        assert run(src, "--lam", "10", out=out) == 1
        err = capsys.readouterr().err
        assert f"skipped track A: {message}" in err, err
        assert "colatitude=True" not in err and "Traceback" not in err
        table = pd.read_csv(out)
        assert set(table.storm) == {"B"}  # track A is not fitted through a wrong point
        assert table.lon.between(119, 125).all()


# -- 4. rows without a track id ------------------------------------------------------------


def test_rows_without_a_track_id_are_refused_with_their_rows(tmp_path, capsys):
    def edit(frame):
        frame.loc[3, "storm"] = None
        frame.loc[9, "storm"] = ""

    src = storms(tmp_path / "in.csv", edit)
    out = tmp_path / "o.csv"
    assert run(src, out=out) == 2
    err = capsys.readouterr().err
    assert "--id 'storm'" in err and "file row 5, file row 11" in err
    assert not out.exists()


# -- 5. time steps ---------------------------------------------------------------------------


def test_every_must_fit_the_time_column_and_the_output_stay_sane(tmp_path, capsys):
    numbers = tmp_path / "num.csv"
    numbers.write_text("t,x,y\n0,0,0\n1,1,1\n2,2,1\n3,3,0\n")
    out = tmp_path / "o.csv"
    args = ["fit", str(numbers), "--columns", "x,y", "--time", "t", "--out", str(out)]
    assert main([*args, "--every", "1h"]) == 2
    assert "--every '1h' is a duration, but the times in 't' are numbers" in (
        capsys.readouterr().err
    )
    assert main([*args, "--every", "0.5", "--lam", "10"]) == 0
    assert len(pd.read_csv(out)) == 7
    src, out = storms(tmp_path / "in.csv"), tmp_path / "o2.csv"
    assert run(src, "--every", "2", out=out) == 2
    assert "--every '2' has no unit" in capsys.readouterr().err
    start = time.perf_counter()
    assert run(src, "--every", "1ns", out=out) == 2
    err = capsys.readouterr().err
    assert "--every 1ns would resample the 2 track(s) to" in err and "MemoryError" not in err
    assert time.perf_counter() - start < 5
    assert run(src, "--samples", "20000000", out=out) == 2
    assert "--samples 20000000 would resample the 2 track(s) to 40,000,000 rows" in (
        capsys.readouterr().err
    )
    assert not out.exists()


# -- 6. output folders ------------------------------------------------------------------------


def test_missing_output_folders_are_refused_before_any_work(tmp_path, capsys):
    src, out = storms(tmp_path / "in.csv"), tmp_path / "o.csv"
    assert run(src, "--curves", tmp_path / "no" / "dir" / "c.npz", out=out) == 2
    err = capsys.readouterr().err
    assert "--curves" in err and "does not exist" in err and ".tmp" not in err
    assert not out.exists()
    assert run(src, "--plot", tmp_path / "nope" / "p.png", out=out) == 2
    assert "--plot" in capsys.readouterr().err
    assert not (tmp_path / "nope").exists() and not out.exists()
    assert run(src, out=tmp_path / "gone" / "o.csv") == 2
    assert "--out" in capsys.readouterr().err


# -- 7. Ctrl-C and SIGTERM ------------------------------------------------------------------


def _descendants(root):
    children = {}
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                with open(f"/proc/{name}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(name))
    found, todo = [], [root]
    while todo:
        kids = children.get(todo.pop(), [])
        found += kids
        todo += kids
    return found


def _running(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.fixture(scope="module")
def many_storms(tmp_path_factory):
    rng = np.random.default_rng(0)
    tracks, fixes = 500, 80
    start = np.datetime64("2015-08-14T00:00")
    k = np.tile(np.arange(fixes), tracks)
    frame = pd.DataFrame(
        {
            "storm": np.repeat([f"T{j}" for j in range(tracks)], fixes),
            "when": (start + (6 * k).astype("timedelta64[h]")).astype(str),
            "lon": np.repeat(rng.uniform(100, 160, tracks), fixes) + 0.5 * k,
            "lat": np.repeat(rng.uniform(-30, 30, tracks), fixes) + 0.3 * k,
        }
    )
    frame["lon"] += rng.normal(0, 0.2, len(frame))
    frame["lat"] += rng.normal(0, 0.2, len(frame))
    path = tmp_path_factory.mktemp("many") / "many.csv"
    frame.to_csv(path, index=False)
    return path


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("name, code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_signals_exit_cleanly_and_stop_the_pool(many_storms, tmp_path, name, code):
    out = tmp_path / "o.csv"
    command = [sys.executable, "-m", "casteljau.cli", "fit", str(many_storms), "--lonlat"]
    command += ["lon,lat", "--time", "when", "--id", "storm", "--workers", "2"]
    process = subprocess.Popen(
        [*command, "--out", str(out)], stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 30
        while len(_descendants(process.pid)) < 3 and time.monotonic() < deadline:
            time.sleep(0.05)  # the fork server and two workers
        started = _descendants(process.pid)
        assert len(started) >= 3, "the pool did not start"
        time.sleep(0.3)
        if name == "SIGINT":  # as Ctrl-C on a terminal: the whole process group
            os.killpg(process.pid, signal.SIGINT)
        else:
            process.send_signal(signal.SIGTERM)
        err = process.communicate(timeout=30)[1]
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == code, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert "OUTPUT" in err and "was not written" in err
    assert not out.exists()
    time.sleep(0.2)
    assert [pid for pid in started if _running(pid)] == []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_command_leaves_no_process_behind(many_storms, tmp_path):
    """SIGKILL cannot be handled: the workers and the fork server notice on their own,
    also while the killed command is a zombie whose parent waits for its stderr to close
    (the workers hold it open), as here."""
    command = [sys.executable, "-m", "casteljau.cli", "fit", str(many_storms), "--lonlat"]
    command += ["lon,lat", "--time", "when", "--id", "storm", "--workers", "2"]
    process = subprocess.Popen(
        [*command, "--out", str(tmp_path / "o.csv")],
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    started = []
    try:
        deadline = time.monotonic() + 30
        while len(_descendants(process.pid)) < 3 and time.monotonic() < deadline:
            time.sleep(0.05)
        started = _descendants(process.pid)
        assert len(started) >= 3, "the pool did not start"
        time.sleep(0.3)  # the workers are fitting
        process.kill()
        process.communicate(timeout=10)  # returns once every holder of stderr has gone
        time.sleep(0.2)
        left = [pid for pid in started if _running(pid)]
    finally:
        for pid in [pid for pid in started if _running(pid)]:
            os.kill(pid, signal.SIGKILL)
        process.kill()
        process.wait()
    assert left == []


# -- 8. a scheduler that does not answer ------------------------------------------------------


def test_a_scheduler_that_does_not_answer_is_named_quickly(tmp_path, capsys):
    src, out = storms(tmp_path / "in.csv"), tmp_path / "o.csv"
    start = time.perf_counter()
    assert run(src, "--scheduler", "tcp://127.0.0.1:9", out=out) == 2
    assert time.perf_counter() - start < 10
    err = capsys.readouterr().err
    assert "--scheduler 'tcp://127.0.0.1:9': cannot connect to 127.0.0.1:9" in err
    assert not out.exists()


# -- 9. messages ---------------------------------------------------------------------------------


def test_messages_name_the_header_the_directory_and_the_file_row(tmp_path, capsys):
    src = storms(tmp_path / "in.csv")
    spaced = tmp_path / "spaced.csv"
    lines = src.read_text().splitlines(keepends=True)
    spaced.write_text("storm, when, lon , lat\n" + "".join(lines[1:]))
    out = tmp_path / "o.csv"
    assert run(spaced, "--lam", "10", out=out) == 0
    assert list(pd.read_csv(out).columns) == ["storm", "when", "lon", "lat", "speed_km_h"]
    assert run(tmp_path, out=out) == 2
    assert "it is a directory" in capsys.readouterr().err
    bad = storms(tmp_path / "bad.csv", set_cell(12, "when", "yesterday"))
    assert run(bad, "--lam", "10", out=out) == 1
    assert "skipped track B: times: file row 14: cannot parse 'yesterday'" in (
        capsys.readouterr().err
    )


# -- 10. newcomer items -------------------------------------------------------------------------


def test_version_and_sub_second_output_times(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    from casteljau import __version__

    assert capsys.readouterr().out.strip() == f"casteljau {__version__}"
    start = np.datetime64("2020-01-01T00:00:00.000000")
    t = start + np.arange(0, 2_000_001, 100_000).astype("timedelta64[us]") + np.timedelta64(7, "us")
    src, out = tmp_path / "us.csv", tmp_path / "o.csv"
    k = np.arange(len(t))
    pd.DataFrame({"when": t.astype(str), "x": np.sin(k), "y": np.cos(k)}).to_csv(src, index=False)
    args = ["fit", str(src), "--columns", "x,y", "--time", "when", "--lam", "1"]
    assert main([*args, "--every", "10ms", "--out", str(out)]) == 0
    times = pd.read_csv(out)["when"]
    assert times.nunique() == len(times) == 201
    assert times.iloc[1] == "2020-01-01T00:00:00.010007"
    assert main([*args, "--lam", "gcv", "--out", str(out)]) == 0  # as the README says


def test_segments_help_says_what_the_default_does(tmp_path, capsys):
    import casteljau

    with pytest.raises(SystemExit):
        main(["fit", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "one between every two distinct times" in help_text
    assert "one per 10 points" not in help_text
    t = np.arange(87.0)
    src, curves = tmp_path / "t87.csv", tmp_path / "c.npz"
    pd.DataFrame({"t": t, "x": np.sin(t / 9), "y": np.cos(t / 7)}).to_csv(src, index=False)
    args = ["fit", str(src), "--columns", "x,y", "--time", "t", "--lam", "10"]
    assert main([*args, "--out", str(tmp_path / "o.csv"), "--curves", str(curves)]) == 0
    (curve,) = casteljau.load(curves).values()
    assert len(getattr(curve, "curve", curve).knots) - 1 == 86


def test_parquet_rows_are_counted_from_one(tmp_path, capsys):
    pytest.importorskip("pyarrow")
    storms(tmp_path / "in.csv", set_cell(3, "lon", 400.0))
    src = tmp_path / "in.parquet"
    pd.read_csv(tmp_path / "in.csv").to_parquet(src)
    assert run(src, "--lam", "10", out=tmp_path / "o.csv") == 1
    assert "skipped track A: row 4: lon 400 is not a longitude" in capsys.readouterr().err


def test_messages_of_a_fit_name_the_file_row_and_its_time():
    from casteljau.cli.checks import RowNames, file_rows

    times = np.array(["2015-08-14T00:00", "2015-08-14T06:00", "2015-08-14T12:00"])
    message = "t must be increasing: t[1] = 306 and t[2] = 300 are decreasing"
    named = file_rows(message, np.array([0, 2, 1]), RowNames("in.csv"), times)
    assert named == (
        "t must be increasing: file row 4 (2015-08-14T12:00) and file row 3 "
        "(2015-08-14T06:00) are decreasing"
    )
    assert file_rows("row 1: NaN", np.array([7, 9]), RowNames("in.pq")) == "row 10: NaN"


# -- a results folder another run is writing --------------------------------------------------


def test_a_locked_results_folder_is_a_usage_error(tmp_path, capsys):
    """A second writer of ``--results`` is refused with the folder named, exit 2, no
    traceback (fit_many's lock, held here as a running first run would hold it)."""
    fcntl = pytest.importorskip("fcntl")
    src = storms(tmp_path / "in.csv")
    results = tmp_path / "res"
    out = tmp_path / "o.csv"
    assert run(src, "--lam", 10, "--every", "6h", "--results", results, out=out) == 0
    capsys.readouterr()
    fd = os.open(results / ".casteljau-lock", os.O_CREAT | os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        again = tmp_path / "o2.csv"
        code = run(src, "--lam", 10, "--every", "6h", "--results", results, "--resume", out=again)
        err = capsys.readouterr().err
    finally:
        os.close(fd)
    assert code == 2
    assert "--results" in err and "being written by another" in err and "Traceback" not in err
    assert not again.exists()
