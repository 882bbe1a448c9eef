"""The records of :func:`~casteljau.fit_many`: tracks, batches and the error record of a track."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["PER_TRACK_OPTIONS", "Batch", "Track", "TrackError", "error_record"]

#: Options a track given as a mapping may set for itself (tracks are batched by them).
PER_TRACK_OPTIONS = ("lam", "degree", "segments", "samples")

TRACK_KEYS = ("t", "data", "weights", "id", *PER_TRACK_OPTIONS)


@dataclass(frozen=True)
class TrackError:
    """The error record of a track that could not be fitted.

    :func:`~casteljau.fit_many` returns one in place of the
    :class:`~casteljau.FitResult` of a track whose fit raised (bad data, a batch
    that failed as a whole), so that one track never stops the others.  With
    ``out=`` it is written as a row with ``ok = False``.

    Attributes
    ----------
    track_id : object
        The track's id (its position in the input unless given).
    reason : str
        Why: the message of the exception the fit raised.
    exception_type : str
        The name of that exception's type, e.g. ``"ValueError"``.

    See Also
    --------
    fit_many : Returns it.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> t = np.arange(4.0)
    >>> points = casteljau.lonlat_to_sphere(t, t)
    >>> tracks = [(t, points), (t, np.full((4, 3), np.nan))]
    >>> fitted, error = casteljau.fit_many(
    ...     casteljau.Sphere(2), tracks, lam=1.0, workers=1, progress=False
    ... )
    >>> error.track_id, error.exception_type
    (1, 'ValueError')
    >>> "NaN" in error.reason
    True
    """

    track_id: Any
    reason: str
    exception_type: str

    def __str__(self) -> str:
        return f"track {self.track_id!r}: {self.reason} ({self.exception_type})"


@dataclass
class Track:
    position: int
    track_id: Any
    t: Any
    data: Any
    weights: Any
    options: tuple  # the track's own options, (name, value) pairs in PER_TRACK_OPTIONS order
    size: int
    error: TrackError | None = None
    digest: str | None = None  # of the input, with out= (results_store.input_digest)


@dataclass
class Batch:
    index: int
    tracks: list[Track]
    options: dict
    attempt: int = 0
    ready: list | None = None  # outcomes known without fitting (tracks refused on input)


def error_record(track_id: Any, error: BaseException, prefix: str = "") -> TrackError:
    return TrackError(track_id, prefix + (str(error) or type(error).__name__), type(error).__name__)
