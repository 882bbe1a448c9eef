"""Progress over tracks, of :func:`~casteljau.fit_many` and of ``casteljau fit``.

tqdm on a terminal, else a line every few seconds.
"""

from __future__ import annotations

import sys
import time


class Progress:
    """tqdm over the tracks on a terminal; elsewhere a line every ``interval`` seconds.

    ``label`` begins every line (``fit_many``, ``casteljau fit``) and ``failures`` names
    the tracks counted apart (``failed``, or ``skipped`` for the command).
    """

    def __init__(
        self,
        total: int | None,
        progress: bool | float,
        label: str = "fit_many",
        failures: str = "failed",
    ):
        self.label, self.failures = label, failures
        self.enabled = progress is not False and progress is not None
        self.total, self.done, self.failed, self.shown = total, 0, 0, 0
        self.start = self.last = time.perf_counter()
        self.bar = None
        if not self.enabled:
            return
        tty = bool(getattr(sys.stderr, "isatty", lambda: False)())
        given = None if isinstance(progress, bool) else float(progress)
        self.interval = 5.0 if given is None else given
        if tty:
            try:
                from tqdm.auto import tqdm
            except ImportError:  # tqdm is optional: then no bar
                self.enabled = False
                return
            self.bar = tqdm(
                total=total,
                unit="track",
                desc=label,
                file=sys.stderr,
                mininterval=0.1 if given is None else given,
                dynamic_ncols=True,
            )

    def skip(self) -> None:
        """A track already in ``out`` (``resume``): it is not counted."""
        if self.total is not None:
            self.total -= 1
            if self.bar is not None:
                self.bar.total = self.total
                self.bar.refresh()

    def update(self, tracks: int, failed: int) -> None:
        if not self.enabled:
            return
        self.done += tracks
        self.failed += failed
        if self.bar is not None:
            self.bar.set_postfix({self.failures: self.failed}, refresh=False)
            self.bar.update(tracks)
            # tqdm shows an update only ``mininterval`` after the last one: a batch that
            # finishes right after another would stay unseen until the next one finished
            # (1/117 while 64 are done); batches are few, so show each at once
            self.bar.refresh()
            return
        now = time.perf_counter()
        if now - self.last >= self.interval:
            self._line(now)

    def _line(self, now: float) -> None:
        self.last, self.shown = now, self.done
        elapsed = now - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        of = "" if self.total is None else f"/{self.total}"
        print(
            f"{self.label}: {self.done}{of} tracks, {self.failed} {self.failures}, "
            f"{rate:.1f} tracks/s, "
            f"{elapsed:.1f} s",
            file=sys.stderr,
            flush=True,
        )

    def write(self, text: str) -> None:
        """A message on stderr that does not break the bar."""
        if self.bar is not None:
            self.bar.write(text, file=sys.stderr)
        else:
            print(text, file=sys.stderr, flush=True)

    def close(self, last_line: bool = True) -> None:
        """Close the bar; elsewhere print the last count (``last_line``, unless a summary
        of the caller's own follows)."""
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.close()
        elif last_line and self.done != self.shown:
            self._line(time.perf_counter())  # the last word: how many, how fast
        self.enabled = False
