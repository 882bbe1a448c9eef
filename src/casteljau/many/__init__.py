r"""Fit many tracks: :func:`fit_many` cuts them into batches and runs the batches in parallel.

Each batch is fitted by :func:`casteljau.many.worker.fit_batch` (every track of a batch
with the same options), in this process, in a local pool of processes, or on a Dask
cluster.  Every track gets a :class:`~casteljau.FitResult` or a :class:`TrackError`
that names it and says why: one bad track never stops the others, and a batch that
fails as a whole (a ``MemoryError``, a worker process that died more often than
``retries``) becomes an error record for each of its tracks, so no track is lost.

>>> import numpy as np, casteljau
>>> S2 = casteljau.Sphere(2)
>>> def track(k):
...     t = np.arange(6.0)
...     return t, casteljau.lonlat_to_sphere(10 * k + 2 * t, t)
>>> results = casteljau.fit_many(S2, [track(k) for k in range(3)], progress=False)
>>> [type(r).__name__ for r in results]
['FitResult', 'FitResult', 'FitResult']

Where the batches run
---------------------
* ``workers=None`` (default): a pool of ``os.cpu_count()`` processes when there is
  more than one batch, else this process.  ``workers=1``: always this process;
  ``workers=N``: a pool of ``N`` processes.  The pool starts its processes from a
  fork server (``"forkserver"``, ``"spawn"`` where there is none), safe with threads
  and numba, and limits the BLAS threads in each to one (``threadpoolctl``), since
  the processes already use the cores; the fork server starts in the background as
  soon as there are more tracks than one batch.  As with any process pool, a *script*
  that calls ``fit_many`` must do so under ``if __name__ == "__main__":`` -- a new
  process imports the main script, which would otherwise start the fit again.  Where
  the pool cannot work, the tracks run in this process with a warning instead, and
  none is lost: a script read on standard input (no file for the processes to
  import); a function or class defined in a notebook or an interactive session (a
  callback, a manifold subclass: the processes cannot load it; otherwise sessions get
  the pool); processes that die as they start (a script without that guard).
* ``client=distributed.Client(...)``: the batches are tasks on that Dask cluster;
  ``scheduler="tcp://host:8786"`` connects a client to that address for the call
  (``pip install 'casteljau[dask]'``).  A worker that dies is replaced and its
  tasks rerun by Dask; tasks only compute (they write nothing), so running one
  twice is harmless.

Results on disk
---------------
``out=DIR`` writes every finished batch as a Parquet partition of
:mod:`casteljau.results_store` (``read_results``, ``load_curves``,
``curve_from_row``).  An interrupted run is continued with ``resume=True``: the
tracks already written are skipped and the directory ends as a run without
interruption would have left it.
"""

from __future__ import annotations

import contextlib
import inspect
import io
import itertools
import os
import pickle
import sys
import types
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np

from ..fit import FitResult, fit
from ..manifolds.base import Manifold
from ..validation import check_callback, check_keywords, solver_option_names
from .executors import Payload, in_process, local_pool, on_dask, start_server
from .progress import Progress
from .records import PER_TRACK_OPTIONS, Batch, Track, TrackError
from .tracks import cut_batches, from_frame, from_items, is_frame, track_size

__all__ = ["PER_TRACK_OPTIONS", "TrackError", "fit_many"]


def _check_options(fit_options: dict) -> None:
    for name in ("data", "t", "weights"):
        if name in fit_options:
            raise TypeError(
                f"fit_many: {name}= belongs to each track: pass tracks as mappings "
                f"{{'t': ..., 'data': ..., 'weights': ...}}"
            )
    own = set(inspect.signature(fit).parameters) - {"manifold", "data", "t", "weights"}
    own.discard("solver_options")
    check_keywords(fit_options, fit_many, own | solver_option_names())
    check_callback(fit_options.get("callback"))


def _main_importable() -> bool:
    """Whether new processes can import the main module, as a pool's workers do: a script
    read on standard input (``python - < script.py``, ``__file__ = "<stdin>"``) is not a
    file they can run.  A notebook or an interactive session has no ``__file__``: fine."""
    path = getattr(sys.modules.get("__main__"), "__file__", None)
    return path is None or os.path.exists(path)


def _defined_in_session(objects: Any) -> str | None:
    """The name of a function or class that ``objects`` hold (or are instances of) and
    that is defined in a notebook or an interactive session, whose ``__main__`` has no
    file for a pool's processes to import: they could not load it.  ``None`` if there
    is none, or ``__main__`` is a file (the processes import it)."""
    if getattr(sys.modules.get("__main__"), "__file__", None) is not None:
        return None
    found: list[str] = []

    class Finder(pickle.Pickler):
        def reducer_override(self, obj):
            defined = obj if isinstance(obj, (type, types.FunctionType)) else type(obj)
            if not found and getattr(defined, "__module__", None) == "__main__":
                found.append(getattr(defined, "__qualname__", repr(defined)))
            return NotImplemented

    try:
        Finder(io.BytesIO()).dump(objects)
    except Exception:  # not picklable at all: _check_picklable says so
        return None
    return found[0] if found else None


def _positive(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def fit_many(
    manifold: Manifold,
    tracks: Any,
    *,
    batch_size: int = 64,
    batch_points: int = 50_000,
    workers: int | None = None,
    client: Any = None,
    scheduler: str | None = None,
    as_completed: bool = False,
    progress: bool | float = True,
    out: str | os.PathLike | None = None,
    resume: bool = False,
    return_results: bool | str | None = None,
    retries: int = 2,
    id_column: Any = None,
    time_column: Any = None,
    lonlat: Any = None,
    quat: Any = None,
    columns: Any = None,
    weight_column: Any = None,
    **fit_options: Any,
) -> list | Iterator[tuple[Any, Any]]:
    r"""Fit one curve per track with :func:`casteljau.fit`'s options, in parallel batches.

    Every track is fitted as :func:`casteljau.fit` fits it, minimising
    :math:`F = A + \frac\lambda2\sum_i w_i d(B(t_i), d_i)^2` (or choosing λ by GCV, the
    default); tracks of similar lengths are fitted together in batches, and the
    batches run in this process, in a local pool of processes or on a Dask cluster
    (see the module docstring).  A track that cannot be fitted gets a
    :class:`TrackError` that says why; it never stops the others.

    Parameters
    ----------
    manifold : Manifold
        Where every track lives.
    tracks : iterable or pandas.DataFrame
        One of

        * an iterable of ``(t, data)`` pairs or ``(t, data, weights)`` triples
          (``t`` may be ``None``: times ``0, …, m-1``), ids ``0, 1, …``;
        * an iterable of mappings ``{"data": …, "t": …, "weights": …, "id": …}``, which
          may also set the track's own ``lam``, ``degree``, ``segments`` or
          ``samples`` (:data:`PER_TRACK_OPTIONS`); the id defaults to the position;
        * a pandas DataFrame, one track per value of ``id_column`` (the whole table
          when ``None``), rows sorted by ``time_column`` (``None``: the rows' order),
          coordinates in ``lonlat=(LON, LAT)`` (degrees, on ``Sphere(2)``),
          ``quat=(QX, QY, QZ, QW)`` (scalar last unless ``scalar_first=True``, on
          ``Rotations(3)``) or ``columns=[...]`` (a point's numbers in C order), per
          point weights in ``weight_column``; as ``casteljau fit`` reads tables.

        Iterables are read as a stream, a window of batches at a time.
    batch_size, batch_points : int
        A batch holds at most ``batch_size`` tracks and (unless one track is larger)
        ``batch_points`` data points.  Tracks of similar lengths are batched together
        (sorted by length within a window of 16 batches); the output keeps the input
        order.
    workers : int, optional
        Processes of the local pool (see the module docstring): ``None`` for
        ``os.cpu_count()`` when there is more than one batch, ``1`` for this process.
    client : distributed.Client, optional
        Run the batches on this Dask cluster instead.
    scheduler : str, optional
        Address of a Dask scheduler (``"tcp://host:8786"``) to connect to for this call.
    as_completed : bool
        ``False``: return a list, one entry per track in input order.  ``True``: return
        an iterator of ``(track_id, result)`` in the order the batches finish, each
        track once.
    progress : bool or float
        A tqdm bar over the tracks on a terminal (with tqdm installed), with the rate
        and the failures; when stderr is not a terminal, a line every 5 s (or every
        ``progress`` seconds for a number) and one at the end.  ``False``: silent.
    out : path, optional
        Write every finished batch to this directory as a Parquet partition
        (:mod:`casteljau.results_store`; needs pyarrow).  It must be new or empty
        unless ``resume``.
    resume : bool
        Continue the results in ``out``: tracks whose id (as a string) is there are
        skipped (``None`` in the list; not yielded by the iterator).  The manifold and
        options must be those of the first run.  Not skipped, but fitted again: a track
        whose input (times, data, weights, own options) changed since its row was written
        (with a ``RuntimeWarning``; the new row supersedes the old), and a track whose
        error record says that the run failed, not the track (a worker process died, a
        pool broke, a Dask task was lost, ``MemoryError``:
        :data:`casteljau.results_store.RETRIED`).  An error record of bad input stays
        done: the same input would fail the same way.  While a run writes to ``out``,
        another that tries to is refused (``RuntimeError`` naming the directory and the
        process holding it).
    return_results : bool or "curves", optional
        Keep the :class:`~casteljau.FitResult`\ s (default: yes without ``out``, no
        with it: a result holds its problem, tens of kB a track).  ``"curves"``: keep
        only each result's :class:`~casteljau.BezierCurve` (a quarter of the size, and
        the workers send no more).  When not kept, the entry of a fitted track is
        ``None`` (its row is in ``out``); errors are still returned.
    retries : int
        How often a batch whose local worker process died is run again (Dask retries
        tasks by itself; this is also passed to ``client.submit``).
    id_column, time_column, lonlat, quat, columns, weight_column : optional
        For a DataFrame of tracks: the column names described under ``tracks``.
    **fit_options :
        Keywords of :func:`casteljau.fit`, the same for every track: ``lam`` (also
        ``"gcv"``), ``degree``, ``segments``, ``knots``, ``samples``, ``solver``,
        ``time_unit``, solver options, ....  A misspelt name raises ``TypeError``.

    Returns
    -------
    list or iterator
        Per track a :class:`~casteljau.FitResult` (a :class:`~casteljau.BezierCurve`
        with ``return_results="curves"``), a :class:`TrackError`, or ``None`` (see
        ``return_results`` and ``resume``).  Ids must be unique (``ValueError``).

    Raises
    ------
    TypeError
        For a misspelt option, table options (``lonlat=``, ``columns=``, ...) without a
        DataFrame, a track that is neither a pair, a triple nor a mapping (or a
        mapping without ``"data"``), an unhashable id, or options that cannot be sent
        to worker processes.
    ValueError
        For a non-positive ``batch_size``, ``batch_points`` or ``workers``, negative
        ``retries``, ``client`` and ``scheduler`` together (or with ``workers``),
        ``resume`` without ``out``, an ``out`` that is not empty without ``resume`` or
        holds another run's results, or an id used twice.  Bad data of one track
        is not raised: it becomes that track's :class:`TrackError`.
    RuntimeError
        For an ``out`` another run is writing to.
    ImportError
        For ``out`` without pyarrow, or ``scheduler`` without Dask.

    See Also
    --------
    fit : One track.
    read_results, load_curves : The results written to ``out``.

    Examples
    --------
    Three short tracks on the sphere, one of them too short to fit, in this process:

    >>> import numpy as np, casteljau
    >>> t = np.arange(5.0)
    >>> tracks = [
    ...     {"id": "a", "t": t, "data": casteljau.lonlat_to_sphere(2 * t, t)},
    ...     {"id": "b", "t": t, "data": casteljau.lonlat_to_sphere(10 + 3 * t, -t)},
    ...     {"id": "c", "t": t[:1], "data": casteljau.lonlat_to_sphere([0], [0])},
    ... ]
    >>> results = casteljau.fit_many(
    ...     casteljau.Sphere(2), tracks, lam=10.0, workers=1, progress=False
    ... )
    >>> [type(r).__name__ for r in results]
    ['FitResult', 'FitResult', 'TrackError']
    >>> bool(results[0].converged), results[0].curve.domain
    (True, (0.0, 4.0))
    >>> print(results[2])
    track 'c': data: need at least 2 data points, got 1 (ValueError)
    """
    _check_options(fit_options)
    batch_size = _positive("batch_size", batch_size)
    batch_points = _positive("batch_points", batch_points)
    if workers is not None:
        workers = _positive("workers", workers)
    if isinstance(retries, bool) or not isinstance(retries, (int, np.integer)) or retries < 0:
        raise ValueError(f"retries must be a non-negative integer, got {retries!r}")
    if client is not None and scheduler is not None:
        raise ValueError("give client= or scheduler=, not both")
    if workers is not None and (client is not None or scheduler is not None):
        raise ValueError(
            "workers= sizes the local process pool; a Dask cluster (client=, scheduler=) "
            "has its own workers"
        )
    if resume and out is None:
        raise ValueError("resume=True continues the results in out=: give out=DIR")
    if not (
        return_results is None or isinstance(return_results, bool) or return_results == "curves"
    ):
        raise ValueError(
            f"return_results must be True, False, None or 'curves', got {return_results!r}"
        )
    frame_options = {
        "id_column": id_column,
        "time_column": time_column,
        "lonlat": lonlat,
        "quat": quat,
        "columns": columns,
        "weight_column": weight_column,
    }
    if is_frame(tracks):
        raw = from_frame(
            tracks, manifold, time_unit=fit_options.get("time_unit", "h"), **frame_options
        )
        total = 1 if id_column is None else int(tracks[id_column].nunique(dropna=False))
    else:
        named = [k for k, v in frame_options.items() if v is not None]
        if named:
            raise TypeError(f"{named[0]}= is for a pandas DataFrame of tracks")
        raw = from_items(tracks)
        total = len(tracks) if hasattr(tracks, "__len__") else None
    writer = None
    if out is not None:
        from ..results_store import ResultsWriter

        # recorded with fit's defaults filled in: lam=10 given or not is the same fit
        defaults = {
            name: parameter.default
            for name, parameter in inspect.signature(fit).parameters.items()
            if parameter.default is not inspect.Parameter.empty and name not in ("t", "weights")
        }
        writer = ResultsWriter(out, manifold, {**defaults, **fit_options}, resume=resume)
    try:
        run = _start(manifold, raw, fit_options, writer, return_results, total,
                      batch_size=batch_size, batch_points=batch_points, workers=workers,
                      client=client, scheduler=scheduler, retries=int(retries),
                      progress=progress)  # fmt: skip
    except BaseException:
        if writer is not None:
            writer.close()
        raise
    if as_completed:
        return run.iterate()
    results: dict[int, Any] = {}
    for track, result in run.iterate(positions=True):  # closes the writer at the end
        results[track] = result
    return [results.get(p) for p in range(run.seen)]


def _start(manifold, raw, fit_options, writer, return_results, total, **settings) -> _Run:
    client, scheduler, workers = settings["client"], settings["scheduler"], settings["workers"]
    batch_size = settings["batch_size"]
    if return_results is None:
        return_results = writer is None
    local = client is None and scheduler is None and (workers or os.cpu_count() or 1) > 1
    if local and total is not None and total > batch_size and _main_importable():
        start_server()  # while the tracks are read and cut into batches
    run = _Run(
        manifold,
        raw,
        fit_options,
        writer=writer,
        return_results=bool(return_results),
        curves_only=return_results == "curves",
        **{**settings, "progress": Progress(total, settings["progress"])},
    )
    return run


class _Run:
    """One call of :func:`fit_many`: reads the tracks, runs the batches, writes, reports."""

    def __init__(self, manifold, raw, fit_options, **settings):
        self.manifold, self.raw, self.fit_options = manifold, raw, fit_options
        self.__dict__.update(settings)
        self.seen = 0
        self.errors = 0
        self.changed = 0
        self.ids: dict[Any, int] = {}

    def _tracks(self) -> Iterator[Track]:
        for item in self.raw:
            self.seen += 1
            position, track_id = item[0], item[1]
            key = str(track_id) if self.writer is not None else track_id
            if key in self.ids:
                raise ValueError(
                    f"tracks: the id {track_id!r} is used twice (positions {self.ids[key]} "
                    f"and {position}); ids must be unique"
                    + (" as strings" if self.writer is not None else "")
                )
            self.ids[key] = position
            digest = None
            if self.writer is not None:
                from ..results_store import input_digest

                digest = input_digest(*item[2:]) if len(item) == 6 else input_digest(*item[3])
            if self.writer is not None and key in self.writer.done:
                old = self.writer.done[key]
                if old is None or digest is None or old == digest:
                    self.progress.skip()
                    continue
                if not self.changed:
                    warnings.warn(
                        f"fit_many: the input of track {track_id!r} is not the one whose "
                        f"result out={str(self.writer.directory)!r} holds: it is fitted "
                        "again, as is every track whose input changed",
                        RuntimeWarning,
                        stacklevel=2,
                    )
                self.changed += 1
            if len(item) == 4:  # refused on input
                yield Track(position, track_id, None, None, None, (), 0, error=item[2],
                            digest=digest)  # fmt: skip
                continue
            _, _, t, data, weights, own = item
            yield Track(position, track_id, t, data, weights, own, track_size(t, data),
                        digest=digest)  # fmt: skip

    def _payload(self, limit_threads: bool) -> Payload:
        if self.writer is not None:  # rows, or results to make rows of here
            send = "results" if self.return_results else "rows"
        else:
            send = "curves" if self.curves_only else "results"

        def payload(batch: Batch) -> tuple:
            return (
                self.manifold,
                [(t.t, t.data, t.weights) for t in batch.tracks],
                [t.track_id for t in batch.tracks],
                [t.position for t in batch.tracks],
                {**self.fit_options, **batch.options},
                send,
                limit_threads,
            )

        return payload

    def _executed(self) -> Iterator[tuple[Batch, list]]:
        batches = cut_batches(self._tracks(), self.batch_size, self.batch_points)
        if self.client is not None or self.scheduler is not None:
            yield from self._on_dask(batches)
            return
        # a pool only pays for its start-up when there are at least two batches to share
        peeked: list[Batch] = []
        runnable = 0
        for batch in batches:
            peeked.append(batch)
            runnable += batch.ready is None
            if runnable >= 2:
                break
        batches = itertools.chain(peeked, batches)
        workers = self.workers or os.cpu_count() or 1
        if workers > 1 and runnable >= 2 and not _main_importable():
            warnings.warn(
                "fit_many: worker processes cannot start from a main module that is not a "
                "file (a script read on standard input): the tracks run in this process; "
                "save the script to a file for the pool",
                RuntimeWarning,
                stacklevel=4,  # fit_many's caller (through iterate and this generator)
            )
            workers = 1
        session = None
        if workers > 1 and runnable >= 2:
            session = _defined_in_session([self.manifold, self.fit_options])
        if session is not None:
            warnings.warn(
                f"fit_many: {session} is defined in this interactive session (a notebook), "
                "which worker processes cannot load: the tracks run in this process; define "
                "it in a module for the pool",
                RuntimeWarning,
                stacklevel=4,
            )
            workers = 1
        if workers == 1 or runnable < 2:
            yield from in_process(batches, self._payload(limit_threads=False))
            return
        self._check_picklable()
        yield from local_pool(batches, self._payload(limit_threads=False), workers, self.retries)

    def _on_dask(self, batches: Iterator[Batch]) -> Iterator[tuple[Batch, list]]:
        client, opened = self.client, None
        if client is None:
            try:
                from distributed import Client
            except ImportError:
                raise ImportError(
                    "scheduler= runs on Dask: pip install 'casteljau[dask]'"
                ) from None
            client = opened = Client(self.scheduler, set_as_default=False)
        try:
            self._check_picklable(dask=True)
            yield from on_dask(client, batches, self._payload(limit_threads=True), self.retries)
        finally:
            if opened is not None:
                opened.close()

    def _check_picklable(self, dask: bool = False) -> None:
        """The options go to other processes: refuse, by name, one that cannot."""
        dumps = pickle.dumps
        if dask:  # Dask sends functions with cloudpickle (lambdas too)
            with contextlib.suppress(ImportError):
                import cloudpickle

                dumps = cloudpickle.dumps
        for name, value in [("manifold", self.manifold), *self.fit_options.items()]:
            try:
                dumps(value)
            except Exception as error:
                raise TypeError(
                    f"fit_many: {name}={value!r} cannot be sent to worker processes "
                    f"({type(error).__name__}: {error}); use workers=1"
                ) from None

    def iterate(self, positions: bool = False) -> Iterator[tuple[Any, Any]]:
        """``(track_id, result)`` (or ``(position, result)``) per track, batch by batch."""
        from ..results_store import result_row

        executed = self._executed()
        try:
            for batch, outcomes in executed:
                done = []
                rows = []
                failed = 0
                for track, outcome in zip(batch.tracks, outcomes, strict=True):
                    if isinstance(outcome, dict):  # a row made by the worker
                        outcome["input_hash"] = track.digest
                        rows.append(outcome)
                        result = (
                            None
                            if outcome["ok"]
                            else TrackError(track.track_id, outcome["error"], outcome["error_type"])
                        )
                    else:
                        result = outcome
                        if self.writer is not None:
                            row = (track.track_id, track.position, outcome, self.manifold)
                            rows.append(result_row(*row, track.digest))
                    if isinstance(result, TrackError):
                        failed += 1
                    elif not self.return_results:
                        result = None
                    elif self.curves_only and isinstance(result, FitResult):
                        result = result.curve  # the row (with out=) is made from the result
                    done.append((track, result))
                if self.writer is not None:
                    self.writer.write(rows)  # before the results are handed out: none is lost
                self.errors += failed
                self.progress.update(len(done), failed)
                for track, result in sorted(done, key=lambda pair: pair[0].position):
                    yield (track.position if positions else track.track_id), result
        finally:
            executed.close()  # now, not when collected: stops the pool or cancels the tasks
            self.progress.close()
            if self.writer is not None:
                self.writer.close()  # the directory's lock
