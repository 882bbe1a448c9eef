"""Saving and loading fitted curves: ``.npz`` or JSON, with a format version and the manifold.

:func:`save` writes a :class:`~casteljau.BezierCurve`, a :class:`~casteljau.FitResult`
(its curve and a summary: λ, degree, cost, acceleration, data term, stopping reason,
...) or a mapping of them (one per track) to a file; :func:`load` reads it back.
The file records

* ``format`` (``"casteljau"``) and ``version`` (:data:`FORMAT_VERSION`);
* per curve: the manifold as a *spec* (:func:`manifold_spec`, e.g.
  ``{"type": "Product", "factors": [{"type": "Sphere", "n": 2}, ...]}``), the control
  points, the knots and their ``origin``, the time axis (unit, and the date origin for
  curves fitted to dates/times) and the result summary.

Floats are stored exactly (binary in ``.npz``, ``repr`` in JSON, which round-trips),
so a loaded curve evaluates bit-identically.  The ``.npz`` file holds the control
points as arrays and everything else as one JSON string; it is read with
``allow_pickle=False``.  Files are written atomically (a temporary file, then a
rename).  Non-finite summary values (``lam = inf`` for interpolation) are written as
the strings ``"inf"``, ``"-inf"``, ``"nan"`` to keep the JSON standard.
"""

from __future__ import annotations

import inspect
import json
import os
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import manifolds as _manifolds
from .convert import TimeAxis
from .curve import BezierCurve
from .manifolds.base import Manifold
from .result import SavedResult

__all__ = ["FORMAT_VERSION", "load", "manifold_from_spec", "manifold_spec", "save"]

#: Version of the file layout written by :func:`save`; :func:`load` reads this and older.
FORMAT_VERSION = 1
_FORMAT = "casteljau"

#: Manifold classes a file may name.
_CLASSES: dict[str, type[Manifold]] = {
    name: getattr(_manifolds, name)
    for name in _manifolds.__all__
    if isinstance(getattr(_manifolds, name), type)
    and issubclass(getattr(_manifolds, name), Manifold)
    and getattr(_manifolds, name) is not Manifold
}

#: Constructor arguments a manifold keeps under another attribute name.
_ATTRIBUTE = {"shape": "point_shape"}

#: Summary fields taken from a FitResult (and its problem), with their types.
_SUMMARY_FLOATS = ("lam", "cost", "acceleration", "data_term", "gradient_norm")


class FileFormatError(ValueError):
    """A file that is not a readable casteljau curve file (a ``ValueError``)."""


# -- manifolds as specs ---------------------------------------------------------------------


def manifold_spec(manifold: Manifold) -> dict:
    """A JSON-able description of a manifold that :func:`manifold_from_spec` rebuilds.

    Read from the constructor's signature: each argument is taken from the attribute
    of the same name (``shape`` from ``point_shape``; ``*factors`` from ``factors``),
    nested manifolds as nested specs.  Only the classes of :mod:`casteljau.manifolds`
    are accepted, and the spec is checked to rebuild an equal manifold.
    """
    cls = type(manifold)
    name = cls.__name__
    if _CLASSES.get(name) is not cls:
        raise ValueError(
            f"cannot record the manifold {manifold!r}: only the manifolds of "
            f"casteljau.manifolds can be saved ({', '.join(sorted(_CLASSES))})"
        )
    spec: dict[str, Any] = {"type": name}
    for param in list(inspect.signature(cls.__init__).parameters.values())[1:]:
        attribute = _ATTRIBUTE.get(param.name, param.name)
        if not hasattr(manifold, attribute):
            continue
        value = getattr(manifold, attribute)
        if param.kind is inspect.Parameter.VAR_POSITIONAL:
            spec[param.name] = [manifold_spec(f) for f in value]
        else:
            spec[param.name] = _spec_value(value)
    rebuilt = manifold_from_spec(spec)
    if repr(rebuilt) != repr(manifold) or rebuilt.point_shape != manifold.point_shape:
        raise ValueError(f"cannot record the manifold {manifold!r}: its spec rebuilds {rebuilt!r}")
    return spec


def _spec_value(value: Any) -> Any:
    if isinstance(value, Manifold):
        return manifold_spec(value)
    if isinstance(value, (tuple, list)):
        return [_spec_value(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    raise ValueError(f"cannot record the manifold argument {value!r}")


def manifold_from_spec(spec: Any) -> Manifold:
    """The manifold a :func:`manifold_spec` describes; ``ValueError`` for an unknown one."""
    if not isinstance(spec, Mapping) or not isinstance(spec.get("type"), str):
        raise FileFormatError(f"a manifold spec must be a dict with a 'type', got {spec!r}")
    name = spec["type"]
    cls = _CLASSES.get(name)
    if cls is None:
        raise FileFormatError(
            f"unknown manifold {name!r} (this casteljau knows {', '.join(sorted(_CLASSES))})"
        )
    args, kwargs = [], {}
    params = list(inspect.signature(cls.__init__).parameters.values())[1:]
    known = {p.name for p in params}
    unknown = set(spec) - known - {"type"}
    if unknown:
        raise FileFormatError(f"manifold {name}: unknown arguments {sorted(unknown)}")
    for param in params:
        if param.name not in spec:
            continue
        value = spec[param.name]
        if param.kind is inspect.Parameter.VAR_POSITIONAL:
            if not isinstance(value, list):
                raise FileFormatError(f"manifold {name}: {param.name} must be a list")
            args.extend(manifold_from_spec(v) for v in value)
        else:
            kwargs[param.name] = _from_spec_value(value)
    try:
        return cls(*args, **kwargs)
    except (TypeError, ValueError) as err:
        raise FileFormatError(f"invalid manifold spec {dict(spec)!r}: {err}") from None


def _from_spec_value(value: Any) -> Any:
    if isinstance(value, Mapping):
        return manifold_from_spec(value)
    if isinstance(value, list):
        return tuple(_from_spec_value(v) for v in value)
    return value


# -- save -----------------------------------------------------------------------------------


def _float(value: Any) -> float | str | None:
    if value is None:
        return None
    value = float(value)
    if np.isfinite(value):
        return value
    return "nan" if np.isnan(value) else ("inf" if value > 0 else "-inf")


def _unfloat(value: Any) -> float | None:
    if value is None:
        return None
    if isinstance(value, str):
        if value not in ("inf", "-inf", "nan"):
            raise FileFormatError(f"not a number: {value!r}")
        return float(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FileFormatError(f"not a number: {value!r}")
    return float(value)


def _summary(result: Any) -> dict | None:
    """The result summary of a FitResult (``None`` for a bare curve)."""
    if isinstance(result, BezierCurve):
        return None
    if isinstance(result, SavedResult):
        return {
            key: (_float(value) if key in _SUMMARY_FLOATS else value)
            for key, value in result.summary.items()
        }
    problem = getattr(result, "problem", None)
    solver = getattr(result, "solver", None)
    summary = {
        "lam": _float(getattr(problem, "lam", None)),
        "degree": int(result.curve.degree),
        "samples": None if problem is None or problem.samples is None else int(problem.samples),
        "data_points": None if problem is None else len(problem.data),
        "interpolation": None if problem is None else bool(problem.interpolation),
        "cost": _float(result.cost),
        "acceleration": _float(result.acceleration),
        "data_term": _float(result.data_term),
        "gradient_norm": _float(getattr(result, "gradient_norm", None)),
        "iterations": int(result.iterations),
        "converged": bool(result.converged),
        "reason": str(result.reason),
        "solver": None if solver is None else str(getattr(solver, "method", "")),
    }
    return summary


def _entry(obj: Any) -> tuple[dict, np.ndarray]:
    """Metadata and control points of one curve or result."""
    curve = obj if isinstance(obj, BezierCurve) else getattr(obj, "curve", None)
    if not isinstance(curve, BezierCurve):
        raise TypeError(
            f"save takes a BezierCurve, a FitResult or a mapping of them, got {type(obj).__name__}"
        )
    axis = getattr(curve, "time_axis", None) or getattr(obj, "time_axis", None)
    control = np.asarray(curve.control_points, dtype=float)
    meta = {
        "manifold": manifold_spec(curve.manifold),
        "degree": int(curve.degree),
        "n_segments": int(curve.n_segments),
        "point_shape": list(curve.manifold.point_shape),
        "knots": [float(k) for k in curve.knots],
        "origin": float(getattr(curve, "origin", 0.0)),
        "time_axis": None if axis is None else axis.to_dict(),
        "summary": _summary(obj),
    }
    return meta, control


def _key(key: Any) -> str | int:
    if isinstance(key, (np.integer, np.str_)):
        key = key.item()
    if isinstance(key, bool) or not isinstance(key, (str, int)):
        raise TypeError(f"curve names must be strings or integers, got {key!r}")
    return key


def save(obj: Any, path: str | os.PathLike) -> Path:
    """Write a curve, a fit result, or a mapping ``{name: curve or result}`` to ``path``.

    The format follows the extension: ``.npz`` (binary) or ``.json`` (text).  See the
    module docstring for the contents.  Returns the path.  The file is replaced
    atomically; on error nothing is written.

    The file records the manifold, the control points, the knots and their origin,
    the time axis (for curves fitted to dates/times) and, for a fit result, its
    summary (λ, cost, acceleration, data term, solver outcome, options), all floats
    exactly: a loaded curve evaluates bit-identically.  The problem and the solver's
    history are not saved.

    Parameters
    ----------
    obj : BezierCurve, FitResult or mapping
        What to save; a mapping's keys (strings or integers) name its curves.
    path : str or os.PathLike
        The file, ending in ``.npz`` or ``.json``.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        For another extension, or a manifold whose arguments cannot be recorded.
    TypeError
        For an object that is neither a curve nor a result (nor a mapping of them),
        or a name that is neither a string nor an integer.
    FileNotFoundError
        For a folder that does not exist.

    See Also
    --------
    load : Reads the file back.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np, casteljau
    >>> data = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])
    >>> result = casteljau.fit(casteljau.Sphere(2), data, lam=10.0, samples=101)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = casteljau.save(result, pathlib.Path(folder) / "fit.json")
    ...     loaded = casteljau.load(path)
    >>> path.name
    'fit.json'
    >>> loaded.lam, round(loaded.cost, 4), loaded.converged
    (10.0, 2.6497, True)
    >>> bool(np.array_equal(loaded(1.5), result.curve(1.5)))  # bit-identical
    True
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".npz", ".json"):
        raise ValueError(f"cannot tell the format of {str(path)!r}: use a .npz or .json file name")
    if isinstance(obj, Mapping):
        keys = [_key(k) for k in obj]
        entries = [_entry(v) for v in obj.values()]
    else:
        keys, entries = None, [_entry(obj)]
    doc = {
        "format": _FORMAT,
        "version": FORMAT_VERSION,
        "keys": keys,
        "curves": [meta for meta, _ in entries],
    }
    if suffix == ".json":
        for meta, control in entries:
            meta["control_points"] = control.tolist()
        payload = json.dumps(doc, allow_nan=False, ensure_ascii=False, indent=1).encode()
        write_atomically(path, lambda f: f.write(payload))
    else:
        arrays = {f"control_points_{i}": control for i, (_, control) in enumerate(entries)}
        meta = np.array(json.dumps(doc, allow_nan=False, ensure_ascii=False))
        write_atomically(path, lambda f: np.savez(f, meta=meta, **arrays))
    return path


def write_atomically(path: str | Path, write) -> None:
    """``write(f)`` into a temporary file beside ``path``, then rename it to ``path``.

    ``f`` is the temporary file, open in binary mode; a reader never sees a half-written
    ``path``, and on error nothing is left behind.
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        what = "is not a folder" if directory.exists() else "does not exist"
        raise FileNotFoundError(
            f"cannot write {str(path)!r}: the folder {str(directory)!r} {what} (create it first)"
        )
    handle, temporary = tempfile.mkstemp(dir=directory, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as f:
            write(f)
        # mkstemp makes the file private (0600); give it the permissions open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, path)
    except BaseException:
        try:
            os.unlink(temporary)
        except OSError:
            pass
        raise


# -- load -----------------------------------------------------------------------------------


def _read(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    suffix = path.suffix.lower()
    if suffix == ".json":
        try:
            doc = _json(path.read_bytes().decode())
        except UnicodeDecodeError as err:
            raise FileFormatError(f"not valid JSON ({err})") from None
        return doc, {}
    if suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as f:
                arrays = {name: f[name] for name in f.files}
        except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as err:
            raise FileFormatError(f"not a readable .npz file ({err})") from None
        if "meta" not in arrays:
            raise FileFormatError("no 'meta' record: not a casteljau file")
        try:
            doc = _json(str(arrays.pop("meta")))
        except FileFormatError as err:
            raise FileFormatError(f"corrupt 'meta' record ({err})") from None
        return doc, arrays
    raise ValueError(f"cannot tell the format of {str(path)!r}: use a .npz or .json file name")


def _unique_pairs(pairs: list[tuple[str, Any]]) -> dict:
    """A JSON object, refusing a key given twice (``json`` would keep only the last)."""
    out: dict = {}
    for key, value in pairs:
        if key in out:
            raise FileFormatError(f"the key {key!r} appears twice in one JSON object")
        out[key] = value
    return out


def _json(text: str) -> Any:
    """``json.loads`` with the errors a corrupt or hostile file can raise as
    :class:`FileFormatError`: invalid JSON, duplicate keys, nesting too deep to parse."""
    try:
        return json.loads(text, object_pairs_hook=_unique_pairs)
    except json.JSONDecodeError as err:
        raise FileFormatError(f"not valid JSON ({err})") from None
    except RecursionError:
        raise FileFormatError(
            "JSON nested too deeply to read (a casteljau file nests a few levels)"
        ) from None


def _curve(meta: Any, control: Any) -> tuple[BezierCurve, dict | None]:
    if not isinstance(meta, Mapping):
        raise FileFormatError("a curve record must be a dict")
    manifold = manifold_from_spec(meta["manifold"])
    control = np.asarray(control, dtype=float)
    expected = (int(meta["n_segments"]), int(meta["degree"]) + 1, *manifold.point_shape)
    if control.shape != expected:
        raise FileFormatError(
            f"control points have shape {control.shape}, the record says {expected}"
        )
    knots = np.asarray(meta["knots"], dtype=float)
    origin = _unfloat(meta.get("origin", 0.0))
    curve = BezierCurve(manifold, control, knots, origin=origin)
    axis = meta.get("time_axis")
    if axis is not None:
        curve.time_axis = TimeAxis.from_dict(axis)
    summary = meta.get("summary")
    if summary is not None:
        summary = dict(summary)
        for name in _SUMMARY_FLOATS:
            if name in summary:
                summary[name] = _unfloat(summary[name])
    return curve, summary


def load(path: str | os.PathLike, summary: bool = False) -> Any:
    """Read what :func:`save` wrote.

    Returns, for a saved fit result, a :class:`~casteljau.result.SavedResult`: its
    ``curve``, ``lam``, ``cost`` (and ``acceleration``, ``data_term``,
    ``gradient_norm``, ``iterations``, ``converged``, ``reason``) and ``options``
    (``degree``, ``samples``, ``solver``, ...); it also evaluates and reads like its
    curve (``loaded(t)``, ``loaded.knots``), as ``load`` returned the bare curve before.
    For a saved bare curve, the :class:`~casteljau.BezierCurve` (with ``time_axis``
    set when it was fitted to dates/times, so that it can be evaluated at them).  For a
    file saved from a mapping, a dict ``{name: either}``; a file naming two curves
    alike is refused.  With ``summary=True`` (the older interface) each curve comes as
    a pair ``(curve, summary)``, the summary a dict or ``None`` for a saved bare curve.

    A file that is not a casteljau file, is corrupt (also: a JSON key twice, nesting
    too deep to parse), comes from a newer format version or names an unknown manifold
    raises ``ValueError`` naming the file and saying so.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.npz`` or ``.json`` file written by :func:`save`.
    summary : bool
        Return ``(curve, summary)`` pairs instead (the older interface).

    Returns
    -------
    SavedResult, BezierCurve or dict
        What was saved, as described above.

    Raises
    ------
    ValueError
        For a file that is not a casteljau file or is corrupt, of a newer format
        version, naming an unknown manifold, or with another extension (a subclass,
        ``FileFormatError``, for the file's contents).
    FileNotFoundError
        For a file that does not exist.

    See Also
    --------
    save : Writes the file.
    SavedResult : What a saved fit result becomes.

    Examples
    --------
    A curve and a result saved together, read back as a dict:

    >>> import tempfile, pathlib
    >>> import numpy as np, casteljau
    >>> data = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])
    >>> result = casteljau.fit(casteljau.Sphere(2), data, lam=10.0, samples=101)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = pathlib.Path(folder) / "curves.npz"
    ...     _ = casteljau.save({"fit": result, "curve": result.curve}, path)
    ...     both = casteljau.load(path)
    >>> {name: type(item).__name__ for name, item in both.items()}
    {'fit': 'SavedResult', 'curve': 'BezierCurve'}
    >>> both["fit"].options["samples"], both["curve"].knots
    (101, array([0., 1., 2., 3.]))
    """
    path = Path(path)
    try:
        doc, arrays = _read(path)
        if not isinstance(doc, Mapping) or doc.get("format") != _FORMAT:
            raise FileFormatError("not a casteljau curve file (no 'format': 'casteljau')")
        version = doc.get("version")
        if isinstance(version, bool) or not isinstance(version, int) or version < 1:
            raise FileFormatError(f"unknown format version {version!r}")
        if version > FORMAT_VERSION:
            raise FileFormatError(
                f"format version {version} is newer than this casteljau reads "
                f"({FORMAT_VERSION}); upgrade casteljau to read it"
            )
        records = doc["curves"]
        if not isinstance(records, list) or not records:
            raise FileFormatError("no curves in the file")
        curves = []
        for i, meta in enumerate(records):
            if arrays:
                name = f"control_points_{i}"
                if name not in arrays:
                    raise FileFormatError(f"curve {i}: control points missing")
                control = arrays[name]
            else:
                control = meta["control_points"]
            try:
                curves.append(_curve(meta, control))
            except FileFormatError as err:
                raise FileFormatError(f"curve {i}: {err}") from None
            except (KeyError, TypeError, ValueError) as err:
                kind = type(err).__name__
                raise FileFormatError(f"curve {i} is corrupt ({kind}: {err})") from None
        keys = doc.get("keys")
    except FileFormatError as err:
        raise FileFormatError(f"{str(path)!r}: {err}") from None
    except (KeyError, TypeError, AttributeError) as err:
        kind = type(err).__name__
        raise FileFormatError(f"{str(path)!r}: corrupt file ({kind}: {err})") from None
    if summary:
        out = curves
    else:  # a saved result comes back as one (a bare curve as the curve)
        out = [c if s is None else SavedResult.from_summary(c, s) for c, s in curves]
    if keys is None:
        if len(out) != 1:
            raise FileFormatError(f"{str(path)!r}: {len(out)} curves but no names")
        return out[0]
    if not isinstance(keys, list) or len(keys) != len(out):
        raise FileFormatError(f"{str(path)!r}: corrupt file (names do not match the curves)")
    seen: set = set()
    for key in keys:
        if not isinstance(key, (str, int)) or isinstance(key, bool):
            raise FileFormatError(f"{str(path)!r}: corrupt file (curve name {key!r})")
        if key in seen:
            raise FileFormatError(
                f"{str(path)!r}: two curves under the same key {key!r}; a file holds one "
                "curve per key (refusing to drop one)"
            )
        seen.add(key)
    return dict(zip(keys, out, strict=True))
