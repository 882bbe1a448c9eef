"""Where the batches run: this process, a local pool of processes, or a Dask cluster."""

from __future__ import annotations

import itertools
import multiprocessing
import os
import threading
import uuid
import warnings
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent import futures
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from .records import Batch, TrackError, error_record
from .worker import init_worker, run_batch

Payload = Callable[[Batch], tuple]


def failed_records(batch: Batch, error: BaseException, what: str) -> list[TrackError]:
    return [error_record(t.track_id, error, f"{what}: ") for t in batch.tracks]


def split(batch: Batch) -> list[Batch]:
    """The tracks of ``batch`` as batches of one (same index, options and attempts)."""
    return [Batch(batch.index, [track], batch.options, batch.attempt) for track in batch.tracks]


def _pickling_error(batch: Batch) -> Exception | None:
    """Why the tracks of ``batch`` cannot be pickled (distributed's own error says it
    inside a dump of its task graph); ``None`` if they can."""
    try:
        import cloudpickle

        cloudpickle.dumps([(t.t, t.data, t.weights) for t in batch.tracks])
    except Exception as error:
        return error
    return None


def in_process(batches: Iterable[Batch], payload: Payload) -> Iterator[tuple[Batch, list]]:
    for batch in batches:
        yield batch, batch.ready if batch.ready is not None else run_batch(*payload(batch))


def _context():
    """Where available, a fork server that has imported casteljau once: each worker then
    starts in milliseconds instead of a second or more, and is still forked from a
    process without threads (unlike "fork" from this one).  Else "spawn"."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["casteljau.many"])
        return context
    return multiprocessing.get_context("spawn")


def start_server() -> None:
    """Start the fork server of the pools now, in a thread, while this process does other
    work (reads the tracks): it takes a new interpreter that imports casteljau, about a
    second, which the first pool of a session otherwise waits for.  Nothing happens
    where there is no fork server, or when it runs already."""
    if _context().get_start_method() != "forkserver":
        return
    from multiprocessing import forkserver

    def start() -> None:
        try:
            forkserver.ensure_running()
        except Exception:  # e.g. in a process still starting: the pool will say so
            pass

    threading.Thread(target=start, name="casteljau-server", daemon=True).start()


def _ready() -> bool:
    """The first task of a pool: done once a worker process has started."""
    return True


class PoolCannotStart(RuntimeWarning):
    """The worker processes died before running anything: the tracks run in this process."""


def local_pool(
    batches: Iterable[Batch], payload: Payload, workers: int, retries: int
) -> Iterator[tuple[Batch, list]]:
    """Run the batches in a pool of ``workers`` processes, a few batches in flight each.

    A worker that dies breaks the whole pool (``BrokenProcessPool`` for every batch in
    flight): the pool is replaced and those batches run again, each at most
    ``retries`` more times, then they become error records.  A pool whose processes
    die before they run anything (the main module fails when they import it, e.g. a
    script without ``if __name__ == "__main__":``) cannot fit anything: the batches
    then run in this process, with a :class:`PoolCannotStart` warning.  A batch that
    cannot be run for another reason (a track that cannot be pickled to be sent) is run
    again track by track, so that only the track at fault gets an error record.
    """
    context = _context()

    def new_pool():
        return futures.ProcessPoolExecutor(
            workers, mp_context=context, initializer=init_worker, initargs=(os.getpid(),)
        )

    source, again = iter(batches), deque()
    in_flight: dict[futures.Future, Batch] = {}
    pool = new_pool()
    try:
        try:  # the first worker's start, before any batch is given to the pool
            pool.submit(_ready).result()
        except BrokenProcessPool:
            warnings.warn(
                "fit_many: the worker processes died as they started (a script must call "
                "fit_many under if __name__ == '__main__':, see the errors above): the "
                "tracks run in this process",
                PoolCannotStart,
                stacklevel=5,  # fit_many's caller, through fit_many, iterate, _executed
            )
            yield from in_process(source, payload)
            return
        while True:
            # at most two batches per process in flight: memory stays bounded for a stream
            while len(in_flight) < 2 * workers:
                batch = again.popleft() if again else next(source, None)
                if batch is None:
                    break
                if batch.ready is not None:
                    yield batch, batch.ready
                    continue
                in_flight[pool.submit(run_batch, *payload(batch))] = batch
            if not in_flight:
                return
            done, _ = futures.wait(in_flight, return_when=futures.FIRST_COMPLETED)
            broken: list[Batch] = []
            for future in done:
                batch = in_flight.pop(future)
                try:
                    outcomes = future.result()
                except BrokenProcessPool:
                    broken.append(batch)
                    continue
                except Exception as error:  # e.g. a track that cannot be pickled
                    if len(batch.tracks) > 1:  # find the culprit: each track on its own
                        again.extend(split(batch))
                        continue
                    outcomes = failed_records(
                        batch, error, "the track could not be sent to a worker process"
                    )
                yield batch, outcomes
            if broken:
                broken += list(in_flight.values())  # they all fail with the pool
                in_flight.clear()
                pool.shutdown(wait=True, cancel_futures=True)
                pool = new_pool()
                for batch in sorted(broken, key=lambda b: b.index):
                    batch.attempt += 1
                    if batch.attempt > retries:
                        error = BrokenProcessPool("a worker process died while fitting it")
                        yield batch, failed_records(batch, error, f"after {batch.attempt} tries")
                    else:
                        again.append(batch)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def on_dask(
    client: Any, batches: Iterable[Batch], payload: Payload, retries: int
) -> Iterator[tuple[Batch, list]]:
    """Run the batches as tasks on a Dask cluster, yielding them as they finish.

    The tasks have unique keys and no side effects; Dask reruns those of a worker
    that dies (up to its ``distributed.scheduler.allowed-failures``).  A task that
    fails anyway (``KilledWorker``, ...) becomes error records for its tracks.  A batch
    that cannot be sent (a track that cannot be pickled) is sent again track by track:
    only the track at fault gets an error record.
    """
    import logging

    from distributed import as_completed

    run = uuid.uuid4().hex[:12]
    keys = itertools.count()
    limit = max(8, 4 * sum(client.nthreads().values()))  # enough to keep every thread busy
    source = iter(batches)
    pending: dict[str, tuple[Batch, Any]] = {}
    ready: deque[Batch] = deque()
    queue = as_completed(loop=client.loop)

    def refill() -> None:
        while len(pending) < limit:
            batch = next(source, None)
            if batch is None:
                return
            if batch.ready is not None:
                ready.append(batch)
                continue
            submit(batch)

    def submit(batch: Batch) -> None:
        # distributed logs the traceback of what it cannot serialize: the error record
        # of the track says it instead
        quiet = logging.getLogger("distributed.protocol.pickle")
        was, quiet.disabled = quiet.disabled, True
        try:
            future = client.submit(
                run_batch,
                *payload(batch),
                key=f"casteljau-fit_many-{run}-{batch.index}-{next(keys)}",  # a failed
                # submit leaves its key taken: a split batch's parts need new ones
                pure=False,
                retries=retries,
            )
        except Exception as error:  # e.g. a track that cannot be pickled
            if len(batch.tracks) > 1:
                for part in split(batch):
                    submit(part)
                return
            batch.ready = failed_records(
                batch,
                _pickling_error(batch) or error,
                "the track could not be sent to a Dask worker",
            )
            ready.append(batch)
            return
        finally:
            quiet.disabled = was
        pending[future.key] = (batch, future)
        queue.add(future)

    try:
        refill()
        while pending or ready:
            while ready:
                batch = ready.popleft()
                yield batch, batch.ready
            if not pending:
                refill()
                continue
            future = next(queue)
            batch, _ = pending.pop(future.key)
            try:
                outcomes = future.result()
            except Exception as error:  # KilledWorker, CancelledError, ...
                outcomes = failed_records(batch, error, "the Dask task failed")
            future.release()
            refill()
            yield batch, outcomes
    finally:
        if pending:
            client.cancel([future for _, future in pending.values()])
