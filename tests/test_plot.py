"""Pictures: each plot renders with Agg to a PNG of the expected size, without warnings."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402

import casteljau  # noqa: E402
from casteljau import experiments, plot  # noqa: E402
from casteljau.convert import lonlat_to_sphere, poses_to_se3  # noqa: E402


@pytest.fixture(scope="module")
def sphere_fit():
    return casteljau.fit(casteljau.Sphere(2), experiments.DATA_25, lam=10.0, samples=201)


@pytest.fixture(scope="module")
def so3_fit():
    return casteljau.fit(casteljau.Rotations(3), experiments.data_so3(), lam=10.0, samples=201)


def _tracks():
    a = lonlat_to_sphere([170, 175, 179.5, -178, -172, -165.0], [10, 13, 17, 20, 24, 30.0])
    b = lonlat_to_sphere([140, 145, 150, 158, 165.0], [-20, -24, -27, -29, -30.0])
    fit = casteljau.Sphere(2)
    return {
        "across the date line": casteljau.fit(fit, a, lam=50.0, samples=101),
        "south": casteljau.fit(fit, b, lam=50.0, samples=101),
    }


def _se3_fit():
    rotvec = np.array([[0, 0, 0], [0.5, 0.2, 0], [1.0, 0.8, 0.3], [1.2, 1.5, 1.0]])
    from scipy.spatial.transform import Rotation

    points = poses_to_se3(
        Rotation.from_rotvec(rotvec), [[0, 0, 0], [1, 0.5, 0], [2, 0.5, 0.5], [3, 0, 1]]
    )
    return casteljau.fit(casteljau.SpecialEuclidean(3), points, lam=10.0, samples=101)


def _render(draw, path, figsize=(4.0, 3.0), dpi=50):
    """Draw into a fresh figure, save it as PNG, return the image; any warning fails."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = plt.figure(figsize=figsize)
        try:
            ax = draw(fig)
            assert ax.figure is fig
            fig.savefig(path, dpi=dpi)
        finally:
            plt.close(fig)
    assert path.stat().st_size > 2000
    image = mpimg.imread(path)
    assert image.shape[:2] == (int(figsize[1] * dpi), int(figsize[0] * dpi))
    assert np.ptp(image[..., :3]) > 0.5  # something drawn, not a blank page
    return image


def test_plot_sphere(sphere_fit, tmp_path):
    initial = experiments.curve_26(casteljau.Sphere(2))
    _render(
        lambda fig: plot.plot_sphere(sphere_fit, fig.add_subplot(projection="3d"), initial=initial),
        tmp_path / "sphere.png",
    )
    _render(
        lambda fig: plot.plot_sphere(
            sphere_fit.curve, fig.add_subplot(projection="3d"), view=(20, 30)
        ),
        tmp_path / "bare.png",
    )


def test_plot_lonlat(tmp_path):
    tracks = _tracks()
    _render(
        lambda fig: plot.plot_lonlat(tracks, fig.add_subplot()), tmp_path / "lonlat.png", (6, 4)
    )
    one = tracks["across the date line"]
    ax = _render(
        lambda fig: _check_continuous(plot.plot_lonlat(one, fig.add_subplot())),
        tmp_path / "one.png",
    )
    del ax


def test_plot_lonlat_draws_coastlines_where_cartopy_has_them(tmp_path, monkeypatch):
    """With cartopy's Natural Earth file present the map gets coastlines (a fake cartopy
    here: the real one is not a dependency), shifted by 360° to reach a map centred past
    the date line; with the file absent, plain axes and no error."""
    import types

    folder = tmp_path / "cartopy"
    shapefile = folder / "shapefiles" / "natural_earth" / "physical" / "ne_110m_coastline.shp"
    coast = types.SimpleNamespace(coords=[(172.0, 10.0), (178.0, 20.0)])

    class Reader:
        def __init__(self, path):
            assert path == str(shapefile)

        def geometries(self):
            return [types.SimpleNamespace(geoms=[coast])]

    cartopy = types.ModuleType("cartopy")
    cartopy.config = {"pre_existing_data_dir": "", "data_dir": str(folder)}
    shapereader = types.ModuleType("cartopy.io.shapereader")
    shapereader.Reader = Reader
    cartopy.io = types.ModuleType("cartopy.io")
    cartopy.io.shapereader = shapereader
    for name, module in [
        ("cartopy", cartopy),
        ("cartopy.io", cartopy.io),
        ("cartopy.io.shapereader", shapereader),
    ]:
        monkeypatch.setitem(sys.modules, name, module)
    track = _tracks()["across the date line"]

    def grey_lines(ax):
        return [line for line in ax.lines if line.get_color() == "0.6"]

    fig = plt.figure()
    assert grey_lines(plot.plot_lonlat(track, fig.add_subplot())) == []  # no file yet
    shapefile.parent.mkdir(parents=True)
    shapefile.write_bytes(b"")
    ax = plot.plot_lonlat(track, fig.add_subplot())
    (line,) = grey_lines(ax)  # one copy: the one in view, whichever way the map is centred
    low, high = ax.get_xlim()
    lon = np.asarray(line.get_xdata())
    assert low <= lon.min() and lon.max() <= high
    assert np.allclose(np.mod(lon, 360.0), [172.0, 178.0])
    assert np.allclose(line.get_ydata(), [10.0, 20.0])
    assert line.get_zorder() < ax.lines[0].get_zorder()  # under the tracks
    plt.close(fig)


def _check_continuous(ax):
    line = ax.lines[0]
    lon = np.asarray(line.get_xdata())
    assert np.max(np.abs(np.diff(lon))) < 5  # no jump across the date line
    assert lon.min() < -180 or lon.max() > 180  # drawn past ±180°, labelled modulo 360°
    assert plot._lon_label(190.0) == "170°W" and plot._lon_label(-180.0) == "180°"
    return ax


def test_plot_speed(sphere_fit, tmp_path):
    def draw(fig):
        ax = plot.plot_speed(sphere_fit, fig.add_subplot())
        initial = experiments.curve_26(casteljau.Sphere(2))
        return plot.plot_speed(initial, ax, color="0.5", label="initial", differences=False)

    _render(draw, tmp_path / "speed.png", (5, 3))
    ax = plot.plot_speed(sphere_fit, samples=101, scale=6371.0, unit="km per unit")
    speed, differences = ax.lines[0].get_ydata(), ax.lines[1].get_ydata()
    np.testing.assert_allclose(differences, 0.5 * (speed[1:] + speed[:-1]), rtol=2e-3)
    assert ax.get_ylabel() == "speed (km per unit)"
    plt.close(ax.figure)


def test_plot_frames(so3_fit, tmp_path):
    _render(
        lambda fig: plot.plot_frames(so3_fit, fig.add_subplot()), tmp_path / "so3.png", (6, 2.4)
    )
    _render(
        lambda fig: plot.plot_frames(_se3_fit(), fig.add_subplot(projection="3d")),
        tmp_path / "se3.png",
    )


def test_default_figures_and_wrong_manifolds(sphere_fit, so3_fit):
    for draw in (
        lambda: plot.plot_sphere(sphere_fit),
        lambda: plot.plot_lonlat([sphere_fit]),
        lambda: plot.plot_speed(so3_fit),
        lambda: plot.plot_frames(so3_fit.curve),
    ):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            ax = draw()
        assert ax.figure is not None
        plt.close(ax.figure)
    with pytest.raises(ValueError, match="Sphere"):
        plot.plot_sphere(so3_fit)
    with pytest.raises(ValueError, match="Sphere"):
        plot.plot_lonlat(so3_fit)
    with pytest.raises(ValueError, match="Rotations"):
        plot.plot_frames(sphere_fit)
    with pytest.raises(TypeError, match="FitResult or a BezierCurve"):
        plot.plot_speed(np.zeros(3))


def test_without_matplotlib(monkeypatch, sphere_fit):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)
    with pytest.raises(ImportError, match=r"pip install casteljau\[plot\]"):
        plot.plot_sphere(sphere_fit)
    code = (
        "import sys; sys.modules['matplotlib'] = None; import casteljau, casteljau.plot; "
        "print(casteljau.fit(casteljau.Sphere(2), [[0, 0, 1.0], [0, 1.0, 0]], lam=10.0).cost)"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr


def test_pictures_a_user_would_show(sphere_fit):
    """What looking at the pictures asked for: hollow data under the lines, legends outside
    the map, units on the speed axis (km/h on the Earth for dated tracks), a title, and no
    control-point markers covering a curve of many segments."""
    tracks = _tracks()
    ax = plot.plot_lonlat(tracks)
    fig = ax.figure
    fig.canvas.draw()
    legend = ax.get_legend().get_window_extent()
    assert legend.x0 >= ax.get_window_extent().x1  # beside the map, not on it
    data_lines = [line for line in ax.lines if line.get_linestyle() == "None"]
    assert data_lines and all(line.get_markerfacecolor() == "white" for line in data_lines)
    plt.close(fig)

    hours = np.datetime64("2020-09-01T00") + np.arange(8) * np.timedelta64(6, "h")
    lon, lat = np.linspace(120, 135, 8), np.linspace(15, 30, 8)
    dated = casteljau.fit(casteljau.Sphere(2), lonlat_to_sphere(lon, lat), hours, lam=10.0)
    ax = plot.plot_speed(dated)
    labels = [a.get_ylabel() for a in ax.figure.axes] + [
        child.get_ylabel() for child in ax.child_axes
    ]
    assert "speed (rad/h)" in labels and "km/h on the Earth" in labels
    plt.close(ax.figure)

    ax = plot.plot_sphere(sphere_fit)
    assert ax.get_title().startswith("Sphere(2):")
    plt.close(ax.figure)
    many = np.linspace(0.0, 1.0, 40)
    track = lonlat_to_sphere(100 + 30 * many, 10 + 20 * many)
    ax = plot.plot_sphere(casteljau.fit(casteljau.Sphere(2), track, lam=10.0))
    assert len(ax.collections) <= 2  # the wireframe and the data: no control points
    plt.close(ax.figure)
