"""Saving and loading curves and results: every manifold, both formats, bad files."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from test_derivative import _c1_curve
from test_manifolds import MANIFOLDS

import casteljau
from casteljau import Euclidean, Power, Product, Sphere
from casteljau.convert import TimeAxis
from casteljau.io import FORMAT_VERSION, manifold_from_spec, manifold_spec

FORMATS = ["npz", "json"]


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("m", MANIFOLDS)
def test_round_trip_evaluates_bit_identically(m, fmt, tmp_path):
    curve = _c1_curve(m)
    path = casteljau.save(curve, tmp_path / f"curve.{fmt}")
    loaded = casteljau.load(path)
    assert type(loaded.manifold) is type(m) and repr(loaded.manifold) == repr(m)
    np.testing.assert_array_equal(loaded.control_points, curve.control_points)
    np.testing.assert_array_equal(loaded.knots, curve.knots)
    t = np.linspace(*curve.domain, 57)
    assert np.array_equal(loaded(t), curve(t))  # bit for bit
    assert np.array_equal(loaded.derivative(t), curve.derivative(t))


def test_specs_rebuild_nested_manifolds():
    for param in MANIFOLDS:
        m = param.values[0]
        spec = manifold_spec(m)
        assert json.loads(json.dumps(spec)) == spec
        assert repr(manifold_from_spec(spec)) == repr(m)
    assert manifold_spec(Euclidean(shape=(2, 3))) == {"type": "Euclidean", "shape": [2, 3]}
    nested = Power(Product(Sphere(2), Euclidean(1)), 2)
    assert repr(manifold_from_spec(manifold_spec(nested))) == repr(nested)
    assert manifold_spec(casteljau.SpecialEuclidean(3)) == {"type": "SpecialEuclidean", "n": 3}


@pytest.mark.parametrize("fmt", FORMATS)
def test_fit_result_summary_origin_and_time_axis(fmt, tmp_path):
    data = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])
    result = casteljau.fit(Sphere(2), data, t=1e6 + np.array([0, 1, 2.5, 3]), lam=10.0, samples=101)
    result.curve.time_axis = TimeAxis(np.datetime64("2015-08-20T00:00"), "h")
    loaded, summary = casteljau.load(casteljau.save(result, tmp_path / f"r.{fmt}"), summary=True)
    assert loaded.origin == result.curve.origin == 1e6
    assert loaded.time_axis == result.curve.time_axis
    t = np.linspace(*result.curve.domain, 31)
    assert np.array_equal(loaded(t), result.curve(t))
    assert summary["lam"] == 10.0 and summary["degree"] == 3 and summary["samples"] == 101
    for name in ("cost", "acceleration", "data_term", "gradient_norm"):
        assert summary[name] == getattr(result, name)
    assert summary["reason"] == result.reason and summary["converged"] == result.converged
    assert summary["iterations"] == result.iterations and summary["data_points"] == 4
    # interpolation: lam = inf survives (as the string "inf" in standard JSON)
    result = casteljau.interpolate(Sphere(2), data, samples=101)
    path = casteljau.save(result, tmp_path / f"i.{fmt}")
    _, summary = casteljau.load(path, summary=True)
    assert summary["lam"] == np.inf and summary["interpolation"] is True
    # a bare curve has no summary
    _, summary = casteljau.load(casteljau.save(result.curve, tmp_path / f"c.{fmt}"), summary=True)
    assert summary is None


@pytest.mark.parametrize("fmt", FORMATS)
def test_many_curves_in_one_file(fmt, tmp_path):
    curves = {"goni": _c1_curve(Sphere(2)), 7: _c1_curve(casteljau.Rotations(3))}
    loaded = casteljau.load(casteljau.save(curves, tmp_path / f"many.{fmt}"))
    assert list(loaded) == ["goni", 7]
    for key, curve in curves.items():
        assert np.array_equal(loaded[key](curve.knots), curve(curve.knots))


def test_json_is_standard_and_floats_are_exact(tmp_path):
    curve = _c1_curve(Sphere(2))
    path = casteljau.save(curve, tmp_path / "c.json")
    doc = json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"non-standard {c}"))
    assert doc["format"] == "casteljau" and doc["version"] == FORMAT_VERSION
    assert doc["curves"][0]["manifold"] == {"type": "Sphere", "n": 2}
    assert np.array_equal(np.array(doc["curves"][0]["control_points"]), curve.control_points)


def _rewrite_json(path, change):
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.update(version=FORMAT_VERSION + 1), r"format version 2 is newer than this"),
        (lambda d: d.update(version="one"), r"unknown format version 'one'"),
        (lambda d: d.update(format="other"), r"not a casteljau curve file"),
        (lambda d: d["curves"][0]["manifold"].update(type="Torus"), r"unknown manifold 'Torus'"),
        (lambda d: d["curves"][0]["manifold"].update(n=-1), r"invalid manifold spec"),
        (lambda d: d["curves"][0].update(degree=5), r"control points have shape"),
        (lambda d: d["curves"][0].pop("knots"), r"curve 0 is corrupt \(KeyError"),
        (lambda d: d["curves"][0]["control_points"][0][1].append(0.5), r"curve 0 is corrupt"),
        (lambda d: d.update(curves=[]), r"no curves in the file"),
    ],
)
def test_bad_json_files(tmp_path, change, message):
    path = casteljau.save(_c1_curve(Sphere(2)), tmp_path / "c.json")
    _rewrite_json(path, change)
    with pytest.raises(ValueError, match=message):
        casteljau.load(path)


def test_bad_npz_and_other_files(tmp_path):
    path = casteljau.save(_c1_curve(Sphere(2)), tmp_path / "c.npz")
    data = path.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"cut.npz.*not a readable .npz file"):
        casteljau.load(tmp_path / "cut.npz")
    np.savez(tmp_path / "plain.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match=r"no 'meta' record"):
        casteljau.load(tmp_path / "plain.npz")
    with zipfile.ZipFile(path) as z:
        meta = json.loads(str(np.load(z.open("meta.npy"))))
    meta["version"] = 99
    np.savez(tmp_path / "future.npz", meta=np.array(json.dumps(meta)))
    with pytest.raises(ValueError, match=r"format version 99 is newer"):
        casteljau.load(tmp_path / "future.npz")
    (tmp_path / "garbage.json").write_text("{not json")
    with pytest.raises(ValueError, match=r"not valid JSON"):
        casteljau.load(tmp_path / "garbage.json")
    with pytest.raises(ValueError, match=r"use a .npz or .json file name"):
        casteljau.save(_c1_curve(Sphere(2)), tmp_path / "c.csv")
    with pytest.raises(ValueError, match=r"use a .npz or .json file name"):
        casteljau.load(tmp_path / "c.txt")
    with pytest.raises(FileNotFoundError):
        casteljau.load(tmp_path / "missing.json")
    with pytest.raises(TypeError, match="save takes a BezierCurve"):
        casteljau.save(np.zeros(3), tmp_path / "x.json")
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_unknown_manifold_class_cannot_be_saved(tmp_path):
    class Round(Sphere):
        pass

    curve = casteljau.BezierCurve(Round(2), np.array([[[0, 0, 1.0], [0, 1.0, 0]]]))
    with pytest.raises(ValueError, match=r"only the manifolds of casteljau.manifolds"):
        casteljau.save(curve, tmp_path / "c.json")
    assert not (tmp_path / "c.json").exists()


def test_saved_files_get_the_usual_permissions(tmp_path):
    """The atomic writer's temporary file is private; the saved file must not stay so."""
    import os

    points = [[0, 0, 1.0], [0, 1.0, 0], [1.0, 0, 0]]
    curve = casteljau.fit(casteljau.Sphere(2), points, lam=10.0).curve
    path = tmp_path / "curve.json"
    casteljau.save(curve, path)
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(path).st_mode & 0o777 == 0o666 & ~umask
