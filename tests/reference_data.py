"""Loader for ``tests/data/spline_references.json`` (written by ``benchmarks/reference_sets.py``).

Cubic smoothing-spline references on ℝ¹: 26 fitting sets with R's ``smooth.spline`` fits and an
exact GCV curve, 25 interpolation sets.  See the generator's docstring for what every field
means and for the λ conventions (``lam_scipy``, ``lam_ours``).
"""

from __future__ import annotations

import json
from functools import lru_cache
from numbers import Real
from pathlib import Path

import numpy as np

PATH = Path(__file__).resolve().parent / "data" / "spline_references.json"


@lru_cache(maxsize=1)
def _parsed():
    return json.loads(PATH.read_text())


def load_references():
    """The parsed JSON (a fresh dict on every call; floats, lists and None as stored)."""
    return json.loads(PATH.read_text())


def _arrays(obj):
    """Lists of numbers -> float arrays (None -> nan), recursively."""
    if isinstance(obj, dict):
        return {k: _arrays(v) for k, v in obj.items()}
    if isinstance(obj, list):
        if (
            obj
            and all(v is None or (isinstance(v, Real) and not isinstance(v, bool)) for v in obj)
            and any(v is not None for v in obj)
        ):
            return np.array([np.nan if v is None else v for v in obj], dtype=float)
        return [_arrays(v) for v in obj]
    return obj


def fitting_sets(ties=None):
    """The fitting sets, numbers lists as numpy arrays; ``ties`` True/False filters."""
    sets = [_arrays(s) for s in _parsed()["fitting"]]
    return sets if ties is None else [s for s in sets if s["has_ties"] == ties]


def fitting_set(name):
    (s,) = [_arrays(s) for s in _parsed()["fitting"] if s["name"] == name]
    return s


def interpolation_sets():
    """The interpolation sets (distinct increasing x, y, measured gap ratio) with arrays."""
    return [_arrays(s) for s in _parsed()["interpolation"]]


def scipy_ok_mask(curve):
    """Boolean mask over ``curve["lams"]``: where scipy's make_smoothing_spline (and its hat
    matrix) reproduce the stored GCV values to 1e-8 and the traces to 1e-7."""
    mask = np.zeros(len(curve["lams"]), bool)
    for start, stop in curve["scipy_ok_runs"]:
        mask[int(start) : int(stop)] = True
    return mask
