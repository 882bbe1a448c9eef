"""``casteljau paper --figures``: the paper's Figs 7–11 as PNGs and the report."""

import warnings

import pytest

pytest.importorskip("matplotlib")

from matplotlib import image

from casteljau.cli import main
from casteljau.experiments import cases
from casteljau.figures import DPI, FIGURES, SIZE, report, write_figures

ROWS = [("R³ initial A, N=1601", 18.8828, 18.8827924, 4.04e-07), ("made up", 1.0, 2.0, 1.0)]


def _check_png(path):
    assert path.stat().st_size > 1000
    assert path.stat().st_size < 300_000
    height, width = image.imread(path).shape[:2]
    assert (width, height) == (round(SIZE[0] * DPI), round(SIZE[1] * DPI))


@pytest.mark.parametrize("name", FIGURES)
def test_each_figure(tmp_path, name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        written = write_figures(tmp_path, only=(name,), rows=ROWS)
    assert [p.name for p in written] == ["report.md", f"{name}.png"]
    _check_png(tmp_path / f"{name}.png")


def test_report_table():
    text = report(ROWS)
    assert "| case | paper | casteljau | rel. diff | note |" in text
    assert "| R³ initial A, N=1601 | 18.8828 | 18.8827924 | 4.04e-07 |  |" in text
    assert "| made up | 1 | 2 | 1.00e+00 |  |" in text


def test_unknown_figure(tmp_path):
    with pytest.raises(ValueError, match="unknown figures"):
        write_figures(tmp_path, only=("fig12",), rows=ROWS)


def test_cli_paper_figures(tmp_path, capsys):
    assert main(["paper", "--figures", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "SO(3) optimum F" in out and "wrote report.md" in out
    text = (tmp_path / "report.md").read_text(encoding="utf-8")
    names = [case.name for case in cases()]
    assert text.count("\n| ") == 1 + len(names)  # the header row and one row per case
    assert all(f"| {name} |" in text for name in names)
    for name in FIGURES:
        _check_png(tmp_path / f"{name}.png")
