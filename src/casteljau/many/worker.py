"""What a worker runs: one batch of tracks, fitted with the same options."""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Sequence
from typing import Any

from ..fit import FitResult, fit
from ..manifolds.base import Manifold
from .records import TrackError, error_record


def fit_batch(
    manifold: Manifold, tracks: Sequence[tuple[Any, Any, Any]], **options: Any
) -> list[FitResult | Exception]:
    """One result (or the exception it raised) per ``(t, data, weights)`` track, in order.

    The tracks are fitted one after another with :func:`casteljau.fit`.  Stacking them
    into large arrays instead would save nothing: a fit is arithmetic, not overhead
    (``benchmarks/batching_bound.py``: one evaluation of a typical storm track costs less
    alone than per track inside a stack of 100, and a stacked solver without any cost of
    its own would be about as fast as the loop), so the speed of many fits comes from the
    cores.

    Any ``Exception`` a track's fit raises (a bad input's ``ValueError``, a
    ``RuntimeError`` from a callback or a manifold, a ``MemoryError``) is that track's
    result: a failure in one track never costs another track of the batch its fit.
    """
    results: list[FitResult | Exception] = []
    for t, data, weights in tracks:
        try:
            results.append(fit(manifold, data, t, weights=weights, **options))
        except Exception as error:  # this track's failure only (not KeyboardInterrupt)
            results.append(error)
    return results


def _thread_limit(enabled: bool):
    if not enabled:
        return contextlib.nullcontext()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # then the libraries keep their own thread counts
        return contextlib.nullcontext()
    return threadpool_limits(limits=1)


def run_batch(
    manifold: Manifold,
    items: list[tuple[Any, Any, Any]],
    ids: list[Any],
    positions: list[int],
    options: dict,
    send: str,
    limit_threads: bool,
) -> list:
    """Fit one batch with :func:`~casteljau.fit_batch`; one outcome per track.

    An outcome is a :class:`TrackError` or, as ``send`` says, the :class:`FitResult`
    (``"results"``), its curve (``"curves"``) or the row of
    :func:`casteljau.results_store.result_row` (``"rows"``); curves and rows are much
    smaller to send back than results.  Never raises: a batch that fails as a whole
    gives each of its tracks the error.  Pure (it only computes), so a scheduler may run
    it twice.
    """
    with _thread_limit(limit_threads):
        try:
            outcomes = list(fit_batch(manifold, items, **options))
            if len(outcomes) != len(items):
                raise RuntimeError(
                    f"fit_batch returned {len(outcomes)} results for {len(items)} tracks"
                )
            failure = None
        except Exception as error:  # the batch as a whole (e.g. MemoryError): every track
            failure, outcomes = error, [None] * len(items)
    converted: list = []
    for track_id, outcome in zip(ids, outcomes, strict=True):
        if failure is not None:
            outcome = error_record(track_id, failure, f"the batch of {len(items)} tracks failed: ")
        elif isinstance(outcome, BaseException):
            outcome = error_record(track_id, outcome)
        elif not isinstance(outcome, FitResult):
            outcome = TrackError(
                track_id, f"fit_batch returned {type(outcome).__name__}", "TypeError"
            )
        converted.append(outcome)
    if send == "curves":
        return [o.curve if isinstance(o, FitResult) else o for o in converted]
    if send != "rows":
        return converted
    from ..results_store import result_row

    return [
        result_row(i, p, outcome, manifold)
        for i, p, outcome in zip(ids, positions, converted, strict=True)
    ]


def _exit_with(parent: int, period: float = 0.5) -> None:
    """End this process soon after process ``parent`` has gone.

    A pool's workers outlive a main process killed by a signal it cannot handle
    (SIGKILL, or a crash): they are children of the fork server, not of the main
    process, and nothing else tells them.  They would fit until their batch is done
    and then sit idle forever."""
    while True:
        time.sleep(period)
        if not _alive(parent):
            os._exit(1)


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs.  A killed process whose parent has not collected it
    yet (a zombie) has gone: its parent may be waiting for its output to close, which
    these workers hold open."""
    if os.path.exists("/proc/self/stat"):  # Linux: the state tells zombies apart
        try:
            with open(f"/proc/{pid}/stat") as f:
                return f.read().rsplit(")", 1)[1].split()[0] != "Z"
        except FileNotFoundError:
            return False
        except (OSError, IndexError):
            pass
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. permission: it exists
        pass
    return True


def init_worker(parent: int | None = None) -> None:
    """Pool initializer: one BLAS thread per process (the processes fill the cores), and
    a watch on the main process ``parent``: the worker ends when it has gone."""
    if parent is not None:
        threading.Thread(
            target=_exit_with, args=(parent,), name="casteljau-parent-watch", daemon=True
        ).start()
    # load every BLAS the fits use first: threadpoolctl limits the libraries loaded now
    import scipy.linalg
    import scipy.sparse.linalg  # noqa: F401

    from .. import fit as _fit  # noqa: F401

    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    global _LIMITS
    _LIMITS = threadpool_limits(limits=1)


_LIMITS = None
