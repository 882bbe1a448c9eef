"""The small real trajectories shipped with casteljau (``casteljau/data/``, see its README).

Both files hold times rescaled to [0, 1] and angles in radians, with the **colatitude** in
the column named ``latitude``; the loaders return what a fit takes: times and unit vectors
on S².
"""

from __future__ import annotations

import csv
from importlib import resources

import numpy as np

from .convert import lonlat_to_sphere
from .manifolds.base import Array

__all__ = ["polar_wander", "typhoon_goni"]


def _spheresmooth_file(name: str) -> tuple[Array, Array]:
    with (resources.files("casteljau") / "data" / name).open() as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time"]) for r in rows])
    colatitude = np.array([float(r["latitude"]) for r in rows])
    longitude = np.array([float(r["longitude"]) for r in rows])
    return t, lonlat_to_sphere(longitude, colatitude, degrees=False, colatitude=True)


def typhoon_goni() -> tuple[Array, Array]:
    """Typhoon Goni (August 2015): 69 times in [0, 1] and positions on S², shape (69, 3)."""
    return _spheresmooth_file("typhoon_goni_2015.csv")


def polar_wander() -> tuple[Array, Array]:
    """Apparent polar wander, 243–144 Ma: 31 ages in [0, 1] (8 of them repeated) and poles."""
    return _spheresmooth_file("polar_wander_apw.csv")
