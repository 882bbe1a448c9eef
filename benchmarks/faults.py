"""The fault cases of the command line, ``fit_many`` and the library, each with its outcome.

Every case of the "nothing lost, nothing silent" battery is run in a fresh process in a
scratch folder, and ends in one verdict:

* ``ok``: a correct result (checked);
* ``refused``: an error that names what is wrong (the message is shown);
* ``LOST``, ``WRONG``, ``TRACEBACK``, ``LEFT RUNNING``, ``OBSCURE``: what the battery
  exists to catch (an output lost, a silent wrong answer, a traceback, processes left
  after the command, a message that names neither the parameter, the column nor the row).

The cases use the public API only, so the same script measures an older checkout::

    python benchmarks/faults.py                       # the installed casteljau
    python benchmarks/faults.py --src OLD/src         # another checkout's sources
    python benchmarks/faults.py --markdown            # a table for a note

The assertions that keep these outcomes live in ``tests/test_faults_*.py``; this script
is the table of them, before and after a change.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import textwrap
import time

PRELUDE = '''
import json, os, signal, subprocess, sys, time, warnings
import numpy as np
import pandas as pd
warnings.simplefilter("ignore")

def say(verdict, detail=""):
    print(f"{verdict}|{' '.join(str(detail).split())[:300]}")
    sys.exit(0)

def last_line(text):
    lines = [line for line in text.splitlines() if line.strip()]
    return lines[-1] if lines else ""

def cli(*args, timeout=180):
    run = subprocess.run([sys.executable, "-m", "casteljau.cli", *map(str, args)],
                         capture_output=True, text=True, timeout=timeout)
    return run.returncode, run.stderr

def judge(code, err, *words):
    """Refused with a message that names all of ``words``; else the failure seen."""
    if "Traceback" in err:
        say("TRACEBACK", last_line(err))
    if code == 0:
        return False
    named = [line for line in err.splitlines() if words and all(w in line for w in words)]
    message = named[0] if named else last_line(err)
    say("refused" if all(w in err for w in words) else "OBSCURE", message)

def storms(path="storms.csv", edit=None, n=8, ids=("A", "B")):
    rows, start = [], np.datetime64("2015-08-14T00:00")
    for name, lon0, lat0 in zip(ids, [119.0, 120.0], [12.0, 15.0]):
        for k in range(n):
            when = str(start + np.timedelta64(6 * k, "h"))
            rows.append((name, when, lon0 + 0.5 * k + 0.05 * (-1) ** k, lat0 + 0.3 * k))
    frame = pd.DataFrame(rows, columns=["storm", "when", "lon", "lat"]).astype(object)
    if edit is not None:
        edit(frame)
    frame.to_csv(path, index=False)
    return path

FIT = ["fit", "storms.csv", "--lonlat", "lon,lat", "--time", "when", "--id", "storm"]

def tracks(sizes=(6, 7, 5, 8, 6, 5)):
    import casteljau
    out = []
    for k, m in enumerate(sizes):
        t = np.cumsum(np.r_[0.0, np.linspace(0.8, 1.3, m - 1)])
        lon, lat = 120 + 2 * k + 0.6 * t, 10 + 0.4 * t + 0.05 * np.sin(3 * t)
        out.append((t, casteljau.lonlat_to_sphere(lon, lat)))
    return out

def descendants(root):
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

def running(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False

class KillIf:
    """A callback that kills the process that calls it while the file ``flag`` exists."""

    def __init__(self, flag):
        self.flag = os.path.abspath(flag)

    def __call__(self, *args):
        if os.path.exists(self.flag):
            os.kill(os.getpid(), 9)

def many_storms(path="many.csv", count=400, fixes=80):
    rng = np.random.default_rng(0)
    start = np.datetime64("2015-08-14T00:00")
    k = np.tile(np.arange(fixes), count)
    frame = pd.DataFrame({
        "storm": np.repeat([f"T{j}" for j in range(count)], fixes),
        "when": (start + (6 * k).astype("timedelta64[h]")).astype(str),
        "lon": np.repeat(rng.uniform(100, 160, count), fixes) + 0.5 * k,
        "lat": np.repeat(rng.uniform(-30, 30, count), fixes) + 0.3 * k,
    })
    frame.to_csv(path, index=False)
    return path

def signalled(sig):
    """Start a 2-worker run, send ``sig`` once the pool works; (status, stderr, left)."""
    many_storms()
    command = [sys.executable, "-m", "casteljau.cli", "fit", "many.csv", "--lonlat",
               "lon,lat", "--time", "when", "--id", "storm", "--workers", "2", "--out", "o.csv"]
    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    deadline = time.monotonic() + 60
    while len(descendants(process.pid)) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    started = descendants(process.pid)
    time.sleep(0.5)
    if sig == signal.SIGINT:
        os.killpg(process.pid, sig)  # Ctrl-C on a terminal reaches the whole group
    else:
        process.send_signal(sig)
    err = process.communicate(timeout=60)[1]
    time.sleep(3)
    left = [pid for pid in started if running(pid)]
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    return process.returncode, err, left
'''

# (group, case, code): the code ends by calling say(verdict, detail)
CASES: list[tuple[str, str, str]] = [
    # -- lost ---------------------------------------------------------------------------
    (
        "lost",
        "--out r.csv --plot r.csv",
        """
storms()
code, err = cli(*FIT, "--out", "r.csv", "--plot", "r.csv")
judge(code, err, "--plot")
say("LOST", "exit 0: the plot replaced the table" if open("r.csv", "rb").read(4) == b"\\x89PNG"
    else "exit 0")
""",
    ),
    (
        "lost",
        "--out r.json --curves r.json",
        """
storms()
code, err = cli(*FIT, "--out", "r.json", "--curves", "r.json")
judge(code, err, "--curves")
say("LOST", "exit 0: one output replaced the other")
""",
    ),
    (
        "lost",
        "one track raising RuntimeError, 6 tracks, workers=1",
        """
import casteljau
from casteljau.many import worker
real = worker.fit
def flaky(manifold, data, t, **options):
    if len(t) == 7:
        raise RuntimeError("the manifold's exp broke")
    return real(manifold, data, t, **options)
worker.fit = flaky
out = casteljau.fit_many(casteljau.Sphere(2), tracks(), workers=1, batch_size=6,
                         progress=False, lam=10.0)
failed = [k for k, r in enumerate(out) if isinstance(r, casteljau.TrackError)]
say("ok" if failed == [1] else "LOST", f"tracks that failed: {failed}: {out[1].reason}")
""",
    ),
    (
        "lost",
        "an unpicklable track (a generator as t), workers=2",
        """
import casteljau
good = tracks()
bad = [*good[:5], ((float(h) for h in range(6)), good[5][1])]
out = casteljau.fit_many(casteljau.Sphere(2), bad, workers=2, batch_size=3, progress=False,
                         lam=10.0)
failed = [k for k, r in enumerate(out) if isinstance(r, casteljau.TrackError)]
say("ok" if failed == [5] else "LOST", f"tracks that failed: {failed}: {out[5].reason}")
""",
    ),
    (
        "lost",
        "resume=True after the workers died",
        """
import casteljau
open("die", "w").close()
options = dict(workers=2, batch_size=3, progress=False, lam=10.0, out="results", retries=0)
S2 = casteljau.Sphere(2)
casteljau.fit_many(S2, tracks(), callback=KillIf("die"), **options)
os.unlink("die")
again = casteljau.fit_many(S2, tracks(), callback=KillIf("die"), resume=True,
                           return_results=True, **options)
fitted = sum(isinstance(r, casteljau.FitResult) for r in again)
say("ok" if fitted == 6 else "LOST", f"{fitted} of 6 crashed tracks refitted on resume")
""",
    ),
    (
        "lost",
        "fit_many in a script read on stdin (python - < script.py)",
        """
script = "\\n".join([
    "import casteljau, numpy as np",
    "t = np.arange(6.0)",
    "tracks = [(t, casteljau.lonlat_to_sphere(120 + k + 0.5 * t, 10 + 0.3 * t))",
    "          for k in range(6)]",
    "out = casteljau.fit_many(casteljau.Sphere(2), tracks, workers=2, batch_size=2,",
    "                         progress=False, lam=10.0)",
    "print(sum(isinstance(r, casteljau.FitResult) for r in out))",
])
run = subprocess.run([sys.executable, "-"], input=script, capture_output=True, text=True)
if run.returncode != 0:
    say("LOST", last_line(run.stderr))
got = run.stdout.strip()
say("ok" if got == "6" else "LOST", f"{got} of 6 tracks fitted; {last_line(run.stderr)}")
""",
    ),
    # -- garbage --------------------------------------------------------------------------
    (
        "garbage",
        "a row with lon = 400 in a track near 119°E",
        """
storms(edit=lambda f: f.__setitem__("lon", f["lon"].where(f.index != 3, 400.0)))
code, err = cli(*FIT, "--out", "o.csv")
judge(code, err, "lon", "row 5")
say("WRONG", "exit 0: 400 read as 40°E")
""",
    ),
    (
        "garbage",
        "rows with an empty track id (CLI)",
        """
storms(edit=lambda f: f.__setitem__("storm", f["storm"].where(~f.index.isin([2, 12]), None)))
code, err = cli(*FIT, "--out", "o.csv")
judge(code, err, "storm", "row 4")
say("WRONG", "exit 0: the rows without an id were fitted as a track of their own")
""",
    ),
    (
        "garbage",
        "NaN track ids in a DataFrame (fit_many)",
        """
import casteljau
frame = pd.read_csv(storms())
frame.loc[[2, 12], "storm"] = np.nan
try:
    out = casteljau.fit_many(casteljau.Sphere(2), frame, id_column="storm", time_column="when",
                             lonlat=["lon", "lat"], progress=False, lam=10.0)
except (ValueError, TypeError) as error:
    say("refused" if "storm" in str(error) else "OBSCURE", error)
say("WRONG", f"{len(out)} results: the rows without an id fitted as one more track")
""",
    ),
    (
        "garbage",
        "--out o.csv.gz",
        """
import gzip
storms()
code, err = cli(*FIT, "--out", "o.csv.gz")
judge(code, err, "--out")
head = open("o.csv.gz", "rb").read(2)
if head != b"\\x1f\\x8b":
    say("WRONG", "plain CSV under a .gz name")
rows = gzip.open("o.csv.gz", "rt").read().splitlines()
say("ok", f"gzip, {len(rows)} lines")
""",
    ),
    (
        "garbage",
        "two resume runs at once on one --results folder",
        """
import casteljau
S2 = casteljau.Sphere(2)
options = dict(workers=1, batch_size=2, progress=False, lam=10.0, out="results")
first = casteljau.fit_many(S2, tracks(), as_completed=True, **options)
next(first)
try:
    casteljau.fit_many(S2, tracks(), resume=True, **options)
except Exception as error:
    list(first)
    say("refused" if "results" in str(error) else "OBSCURE", error)
list(first)
rows = len(casteljau.read_results("results"))
say("WRONG" if rows > 6 else "ok", f"{rows} rows for 6 tracks")
""",
    ),
    (
        "garbage",
        "resume after the input data changed",
        """
import casteljau
S2 = casteljau.Sphere(2)
options = dict(workers=1, progress=False, lam=10.0, out="results")
before = tracks()
casteljau.fit_many(S2, before, **options)
t, data = before[2]
moved = casteljau.lonlat_to_sphere(*(np.array(casteljau.sphere_to_lonlat(data)) + 2.0))
changed = [*before[:2], (t, moved), *before[3:]]
with warnings.catch_warnings(record=True) as seen:
    warnings.simplefilter("always")
    again = casteljau.fit_many(S2, changed, resume=True, return_results=True, **options)
refitted = [k for k, r in enumerate(again) if r is not None]
said = "; ".join(str(w.message) for w in seen)[:160]
say("ok" if refitted == [2] else "WRONG", f"refitted {refitted}; warning: {said}")
""",
    ),
    (
        "garbage",
        "load of a file with two curves under one key",
        """
import casteljau
fit = casteljau.fit(casteljau.Sphere(2), tracks()[0][1], tracks()[0][0], lam=10.0)
casteljau.save(fit, "c.json")
text = open("c.json").read()
doc = json.loads(text)
key = next(iter(doc)) if isinstance(doc, dict) else None
body = text.strip()[1:-1]
open("two.json", "w").write("{" + body + ", " + body + "}")
try:
    casteljau.load("two.json")
except Exception as error:
    say("refused" if "two.json" in str(error) else "OBSCURE", error)
say("WRONG", "loaded: one of the two curves dropped")
""",
    ),
    (
        "garbage",
        "lam=1e-11 on 20 hourly points, times in seconds",
        """
import casteljau
rng = np.random.default_rng(3)
t = 3600.0 * np.arange(20)
data = casteljau.lonlat_to_sphere(120 + 0.5 * np.arange(20) + rng.normal(0, 0.1, 20),
                                  15 + 0.3 * np.arange(20) + rng.normal(0, 0.1, 20))
S2 = casteljau.Sphere(2)
r = casteljau.fit(S2, data, t, lam=1e-11)
w = casteljau.fit(S2, data, t, lam=1e-11, init=r)
ratio = r.cost / w.cost
ok = (not r.converged) or ratio < 1 + 1e-6
shown = f"converged={r.converged} after {r.iterations}, cost/warm = {ratio:.9g}"
say("ok" if ok else "WRONG", shown)
""",
    ),
    (
        "garbage",
        "lam=1e300 and lam=1e20",
        """
import casteljau
S2, (t, data) = casteljau.Sphere(2), tracks()[3]
shown = []
for lam in (1e300, 1e20):
    try:
        r = casteljau.fit(S2, data, t, lam=lam)
    except ValueError as error:
        if "lam" not in str(error):
            say("OBSCURE", error)
        shown.append(f"{lam:g}: refused: {error}")
        continue
    g = float(getattr(r, "gradient_norm", 0.0))
    if r.converged and not (np.isfinite(g) and g < 1e-3):
        say("WRONG", f"lam={lam:g}: converged with gradient norm {g:g}")
    shown.append(f"{lam:g}: converged={r.converged}, gradient norm {g:.2g}")
say("ok", "; ".join(shown))
""",
    ),
    (
        "garbage",
        "Euclidean data scaled by 1e-15",
        """
import casteljau
rng = np.random.default_rng(1)
t = np.linspace(0, 1, 12)
data = np.stack([np.cos(3 * t), np.sin(2 * t)], axis=-1) + 0.05 * rng.standard_normal((12, 2))
E = casteljau.Euclidean(2)
ref = casteljau.fit(E, data, t, lam=10.0)
start = ref.x + 0.1 * rng.standard_normal(ref.x.shape)
small = casteljau.fit(E, 1e-15 * data, t, lam=10.0, init=1e-15 * start)
error = np.max(np.abs(small.x - 1e-15 * ref.x)) / np.max(np.abs(1e-15 * ref.x))
say("ok" if error < 1e-6 else "WRONG", f"{small.iterations} iterations, off by {error:.1e}")
""",
    ),
    # -- tracebacks -------------------------------------------------------------------------
    (
        "traceback",
        "a numeric time column with --every 1h",
        """
storms(edit=lambda f: f.__setitem__("when", np.arange(len(f)) % 8 * 6.0))
code, err = cli(*FIT, "--every", "1h", "--out", "o.csv")
judge(code, err, "--every")
say("ok", "exit 0")
""",
    ),
    (
        "traceback",
        "--every 2 with ISO times",
        """
storms()
code, err = cli(*FIT, "--every", "2", "--out", "o.csv")
judge(code, err, "--every")
say("ok", "exit 0")
""",
    ),
    (
        "traceback",
        "--every 1ns with ISO times",
        """
storms()
code, err = cli(*FIT, "--every", "1ns", "--out", "o.csv", timeout=120)
judge(code, err, "--every")
say("ok", "exit 0")
""",
    ),
    (
        "traceback",
        "--scheduler tcp://127.0.0.1:9",
        """
storms()
start = time.monotonic()
code, err = cli(*FIT, "--scheduler", "tcp://127.0.0.1:9", "--out", "o.csv")
took = time.monotonic() - start
if "Traceback" in err:
    say("TRACEBACK", f"after {took:.0f} s: {last_line(err)}")
judge(code, err, "--scheduler")
say("WRONG", "exit 0")
""",
    ),
    (
        "traceback",
        "--curves no/dir/c.npz",
        """
storms()
code, err = cli(*FIT, "--curves", "no/dir/c.npz", "--out", "o.csv")
if code != 0 and os.path.exists("o.csv"):
    say("LOST", "the CSV was written, then: " + last_line(err))
judge(code, err, "--curves")
say("WRONG", "exit 0")
""",
    ),
    (
        "traceback",
        "--plot nope/p.png creates folders",
        """
storms()
code, err = cli(*FIT, "--plot", "nope/p.png", "--out", "o.csv")
judge(code, err, "--plot")
say("WRONG", "exit 0: created the folder nope/")
""",
    ),
    (
        "traceback",
        "Ctrl-C (SIGINT to the process group)",
        """
code, err, left = signalled(signal.SIGINT)
if "Traceback" in err or "KeyboardInterrupt" in err:
    say("TRACEBACK", f"exit {code}: {last_line(err)}")
if left:
    say("LEFT RUNNING", f"exit {code}: {len(left)} processes left")
say("ok" if code == 130 else "WRONG", f"exit {code}: {last_line(err)}")
""",
    ),
    # -- left running --------------------------------------------------------------------------
    (
        "left running",
        "SIGTERM to the command",
        """
code, err, left = signalled(signal.SIGTERM)
if left:
    say("LEFT RUNNING", f"exit {code}: {len(left)} processes left after 3 s")
if "Traceback" in err:
    say("TRACEBACK", last_line(err))
say("ok" if code == 143 else "WRONG", f"exit {code}: {last_line(err)}")
""",
    ),
    (
        "left running",
        "SIGKILL to the command",
        """
code, err, left = signalled(signal.SIGKILL)
say("LEFT RUNNING" if left else "ok",
    f"{len(left)} processes left 3 s after exit {code}" if left else "no process left")
""",
    ),
    # -- obscure -------------------------------------------------------------------------------
    (
        "obscure",
        "a header with spaces",
        """
storms()
text = open("storms.csv").read().split("\\n", 1)
open("storms.csv", "w").write(text[0].replace(",", ", ") + "\\n" + text[1])
code, err = cli(*FIT, "--out", "o.csv")
judge(code, err, "lon")
say("ok", "exit 0: the header's spaces stripped")
""",
    ),
    (
        "obscure",
        'a latitude "abc"',
        """
storms(edit=lambda f: f.__setitem__("lat", f["lat"].where(f.index != 3, "abc")))
code, err = cli(*FIT, "--out", "o.csv")
judge(code, err, "lat", "row 5")
say("WRONG", "exit 0")
""",
    ),
    (
        "obscure",
        "INPUT is a directory",
        """
os.mkdir("folder")
code, err = cli("fit", "folder", "--lonlat", "lon,lat", "--time", "when", "--out", "o.csv")
judge(code, err, "directory")
say("WRONG", "exit 0")
""",
    ),
    (
        "obscure",
        "a foreign parquet file in --results",
        """
storms()
code, err = cli(*FIT, "--results", "results", "--out", "o.csv")
if code != 0:
    say("WRONG", "the first run failed: " + last_line(err))
pd.DataFrame({"a": [1, 2]}).to_parquet("results/part-foreign.parquet")
os.remove("o.csv")
code, err = cli(*FIT, "--results", "results", "--resume", "--out", "o.csv")
if "Traceback" not in err and len(err) > 2000:
    say("OBSCURE", f"{len(err)} characters: " + err[:120])
judge(code, err, "part-foreign.parquet")
say("WRONG", "exit 0")
""",
    ),
    (
        "obscure",
        "a JSON nested 100,000 deep",
        """
import casteljau
open("deep.json", "w").write("[" * 100000 + "]" * 100000)
try:
    casteljau.load("deep.json")
except RecursionError as error:
    say("TRACEBACK", f"RecursionError: {error}")
except Exception as error:
    say("refused" if "deep.json" in str(error) else "OBSCURE", error)
say("WRONG", "loaded")
""",
    ),
    (
        "obscure",
        "save to a missing folder",
        """
import casteljau
t, data = tracks()[0]
fit = casteljau.fit(casteljau.Sphere(2), data, t, lam=10.0)
try:
    casteljau.save(fit, "missing/c.npz")
except Exception as error:
    say("refused" if "missing" in str(error) and ".tmp" not in str(error) else "OBSCURE",
        error)
say("WRONG", "saved")
""",
    ),
    # -- the earlier battery ------------------------------------------------------------
    (
        "earlier",
        "complex data",
        """
import casteljau
t, data = tracks()[0]
try:
    casteljau.fit(casteljau.Sphere(2), data + 1e-3j, t, lam=10.0)
except (ValueError, TypeError) as error:
    say("refused" if "data" in str(error) else "OBSCURE", error)
say("WRONG", "cast to real and fitted")
""",
    ),
    (
        "earlier",
        'the manifold as "sphere" or the class Sphere',
        """
import casteljau
t, data = tracks()[0]
shown = []
for manifold in ("sphere", casteljau.Sphere):
    try:
        casteljau.fit(manifold, data, t, lam=10.0)
    except Exception as error:
        if "manifold" not in str(error):
            say("OBSCURE", f"{type(error).__name__}: {error}")
        shown.append(str(error))
        continue
    say("WRONG", f"{manifold!r} accepted")
say("refused", shown[-1])
""",
    ),
    (
        "earlier",
        "H² points at 1e150",
        """
import casteljau
H = casteljau.Hyperbolic(2)
s = np.array([[1e150, 0.0], [0.0, 1e150], [-1e150, 0.0]])
data = np.concatenate([np.sqrt(1 + np.sum(s**2, -1))[:, None], s], -1)
try:
    casteljau.fit(H, data, lam=10.0)
except ValueError as error:
    say("OBSCURE" if "NaN or inf" in str(error) else "refused", error)
say("WRONG", "fitted")
""",
    ),
    # -- a newcomer's first hour -------------------------------------------------------------
    (
        "newcomer",
        "--lam gcv",
        """
storms()
code, err = cli(*FIT, "--lam", "gcv", "--out", "o.csv")
judge(code, err, "--lam")
say("ok", "exit 0, " + str(len(pd.read_csv("o.csv"))) + " rows")
""",
    ),
    (
        "newcomer",
        "--every 10ms on 2 s of microsecond data",
        """
start = np.datetime64("2015-08-14T00:00:00.000000")
when = [str(start + np.timedelta64(int(k), "us")) for k in np.linspace(0, 2e6, 9).round()]
pd.DataFrame({"storm": "A", "when": when, "lon": 119 + 1e-4 * np.arange(9),
              "lat": 12 + 1e-4 * np.arange(9) ** 1.5}).to_csv("storms.csv", index=False)
code, err = cli(*FIT, "--every", "10ms", "--out", "o.csv")
judge(code, err, "--every")
times = pd.read_csv("o.csv").iloc[:, 1]
distinct = times.nunique()
say("ok" if distinct == len(times) > 100 else "WRONG", f"{distinct} distinct output times")
""",
    ),
    (
        "newcomer",
        "casteljau --version",
        """
code, err = cli("--version")
out = subprocess.run([sys.executable, "-m", "casteljau.cli", "--version"],
                     capture_output=True, text=True).stdout.strip()
say("ok" if code == 0 and out else "WRONG", out or last_line(err))
""",
    ),
    (
        "newcomer",
        "an order error and a domain speak in dates",
        """
import casteljau
when = np.array(["2015-08-14T00", "2015-08-14T06", "2015-08-14T03", "2015-08-14T12"],
                dtype="datetime64[h]")
data = casteljau.lonlat_to_sphere([119, 119.5, 120, 120.5], [12, 12.3, 12.6, 12.9])
try:
    casteljau.fit(casteljau.Sphere(2), data, when, lam=10.0)
except ValueError as error:
    first = str(error)
good = np.sort(when)
curve = casteljau.fit(casteljau.Sphere(2), data, good, lam=10.0).curve
try:
    curve(np.datetime64("2015-08-20T00"))
    second = "evaluated outside its domain"
except ValueError as error:
    second = str(error)
dated = "2015-08-14" in first and "2015-08-14" in second
say("refused" if dated else "OBSCURE", first + " / " + second)
""",
    ),
    (
        "newcomer",
        "a bad row named by its row in the file",
        """
storms(edit=lambda f: f.__setitem__("lat", f["lat"].where(f.index != 11, 95.0)))
code, err = cli(*FIT, "--out", "o.csv")
if code == 0:
    say("WRONG", "exit 0")
ok = "row 13" in err and "colatitude=True" not in err
named = [line for line in err.splitlines() if "row" in line]
say("refused" if ok else "OBSCURE", named[0] if named else last_line(err))
""",
    ),
    (
        "newcomer",
        "a NaN latitude",
        """
storms(edit=lambda f: f.__setitem__("lat", f["lat"].where(f.index != 11, np.nan)))
code, err = cli(*FIT, "--out", "o.csv")
if code == 0:
    say("WRONG", "exit 0")
named = [line for line in err.splitlines() if "row" in line]
say("OBSCURE" if "nan is not in" in err else "refused", named[0] if named else last_line(err))
""",
    ),
    (
        "newcomer",
        "progress counts the tracks done",
        """
many_storms(count=300)
run = subprocess.run([sys.executable, "-m", "casteljau.cli", "fit", "many.csv", "--lonlat",
                      "lon,lat", "--time", "when", "--id", "storm", "--workers", "2",
                      "--out", "o.csv"], capture_output=True, text=True)
lines = run.stderr.replace("\\r", "\\n").split("\\n")
counts = [int(line.split("/")[0].split()[-1]) for line in lines if "/300 tracks" in line]
final = [line for line in lines if "fitted" in line]
fitted = len(pd.read_csv("o.csv").iloc[:, 0].unique())
ok = counts == sorted(counts) and all(c <= 300 for c in counts) and fitted == 300
say("ok" if ok else "WRONG", f"counts {counts}, then: {final[-1] if final else ''}")
""",
    ),
    (
        "newcomer",
        "--segments help",
        """
out = subprocess.run([sys.executable, "-m", "casteljau.cli", "fit", "--help"],
                     capture_output=True, text=True).stdout
text = " ".join(out.split())
stale = "about one per 10 points" in text
say("WRONG" if stale else "ok", text[text.rfind("--segments") :][:160])
""",
    ),
    (
        "newcomer",
        "load of a saved result",
        """
import casteljau
t, data = tracks()[0]
fit = casteljau.fit(casteljau.Sphere(2), data, t, lam=10.0)
casteljau.save(fit, "c.npz")
back = casteljau.load("c.npz")
have = [name for name in ("curve", "lam", "cost", "options") if hasattr(back, name)]
say("ok" if len(have) == 4 else "WRONG", f"{type(back).__name__} with {have}")
""",
    ),
]


def run_case(code: str, env: dict, timeout: float) -> tuple[str, str, float]:
    # a script file with a main guard, as a user writes one: the pools' workers import it
    script = PRELUDE + "\n\ndef case():\n" + textwrap.indent(textwrap.dedent(code), "    ")
    script += '\n\nif __name__ == "__main__":\n    case()\n'
    with tempfile.TemporaryDirectory(prefix="casteljau-fault-") as folder:
        with open(os.path.join(folder, "case.py"), "w", encoding="utf-8") as f:
            f.write(script)
        start = time.monotonic()
        try:
            run = subprocess.run(
                [sys.executable, "case.py"],
                cwd=folder,
                env=env,
                capture_output=True,
                text=True,
                timeout=timeout,
            )
        except subprocess.TimeoutExpired:
            return "TIMEOUT", f"after {timeout:.0f} s", time.monotonic() - start
        took = time.monotonic() - start
    lines = [line for line in run.stdout.splitlines() if "|" in line]
    if lines:
        verdict, detail = lines[-1].split("|", 1)
    else:
        err = [line for line in run.stderr.splitlines() if line.strip()]
        verdict, detail = "TRACEBACK", err[-1] if err else f"exit {run.returncode}"
    # the scratch folder and this machine's name are not part of the message
    detail = detail.replace(folder + os.sep, "").replace(folder, ".")
    return verdict, detail.replace(f" on {socket.gethostname()};", " on HOST;"), took


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--src", help="put this folder first on PYTHONPATH (another checkout)")
    parser.add_argument("-k", dest="only", help="only the cases whose name contains this")
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    parser.add_argument("--timeout", type=float, default=240.0, help="seconds per case")
    args = parser.parse_args(argv)
    env = dict(os.environ)
    if args.src:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [args.src, env.get("PYTHONPATH")]))
    cases = [c for c in CASES if not args.only or args.only in c[1]]
    if args.markdown:
        print("| group | case | outcome | message or detail |\n|---|---|---|---|")
    failures = 0
    for group, name, code in cases:
        verdict, detail, took = run_case(code, env, args.timeout)
        failures += verdict not in ("ok", "refused")
        if args.markdown:
            detail = detail.replace("|", "\\|")
            print(f"| {group} | {name} | {verdict} | {detail} |", flush=True)
        else:
            print(f"{verdict:>12}  {name}  ({took:.1f} s)\n              {detail}", flush=True)
    print(f"\n{len(cases) - failures} of {len(cases)} cases end as a user expects", flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
