"""Every figure of ``spectrum``, ``modes`` and ``levels``: a title naming file and channel,
units on every axis, and no two text labels overlapping (extents from the renderer)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.text import Text
from modal_scenarios import runup_recording

from vibelab import io as vio
from vibelab.cli import main
from vibelab.recording import Recording


@pytest.fixture()
def captured(monkeypatch):
    """The figures the commands save (savefig still writes the file)."""
    figs = []
    original = Figure.savefig

    def spy(self, *a, **kw):
        figs.append(self)
        return original(self, *a, **kw)

    monkeypatch.setattr(Figure, "savefig", spy)
    return figs


def texts(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig) if not hasattr(fig.canvas, "get_renderer") else fig.canvas
    canvas.draw()
    renderer = canvas.get_renderer()
    out = []
    for t in fig.findobj(Text):
        if t.get_visible() and t.get_text().strip() and t.figure is fig:
            out.append((t.get_text(), t.get_window_extent(renderer)))
    return out


def check_figure(fig, name, channel):
    items = texts(fig)
    for (ta, a), (tb, b) in itertools.combinations(items, 2):
        assert not a.overlaps(b), f"{ta!r} overlaps {tb!r}"
    titles = [ax.get_title(loc) for ax in fig.axes for loc in ("left", "center")] + [
        fig._suptitle.get_text() if fig._suptitle is not None else ""]
    assert any(name in t and channel in t for t in titles), titles
    for ax in fig.axes:
        if ax.get_label() == "<colorbar>":
            continue
        for label in (ax.get_xlabel(), ax.get_ylabel()):  # a unit in brackets, not empty
            assert "[" in label and "[]" not in label, label


def close_modes_file(tmp_path):
    """Two close ring-down modes and a line: labels that used to land on each other."""
    fs = 2000.0
    t = np.arange(int(6 * fs)) / fs
    x = sum(a * np.exp(-z * 2 * math.pi * f * t) * np.sin(2 * math.pi * f * t)
            for f, z, a in ((11.76, 0.02, 1.0), (12.5, 0.02, 1.0), (165.0, 0.01, 0.5)))
    x = x + 0.01 * np.sin(2 * math.pi * 60 * t)
    x = x + 1e-4 * np.random.default_rng(0).standard_normal(t.size)
    rec = Recording(x[:, None], fs, ["accel_table_z"], ["m/s^2"], meta={"source": "close"})
    path = tmp_path / "close.tdms"
    vio.write(rec, path)
    return path


def test_spectrum_figure(tmp_path, captured, capsys):
    path = close_modes_file(tmp_path)
    png = tmp_path / "s.png"
    assert main(["spectrum", str(path), "--channel", "accel_table_z", "--peaks", "6",
                 "--plot", str(png)]) == 0
    (fig,) = captured
    check_figure(fig, "close.tdms", "accel_table_z")


def test_modes_figure_with_a_runup(tmp_path, captured, capsys):
    path = tmp_path / "runup.tdms"
    vio.write(runup_recording(0, duration=30.0), path)
    png = tmp_path / "m.png"
    assert main(["modes", str(path), "--plot", str(png)]) == 0
    (fig,) = captured
    check_figure(fig, "runup.tdms", "accel_bearing_y")
    assert png.stat().st_size > 1000


def test_modes_figure_of_close_modes(tmp_path, captured, capsys):
    path = close_modes_file(tmp_path)
    assert main(["modes", str(path), "--plot", str(tmp_path / "m.png")]) == 0
    (fig,) = captured
    check_figure(fig, "close.tdms", "accel_table_z")


def test_levels_figure(tmp_path, captured, capsys):
    path = close_modes_file(tmp_path)
    assert main(["levels", str(path), "--band", "5:200", "--plot",
                 str(tmp_path / "l.png")]) == 0
    (fig,) = captured
    check_figure(fig, "close.tdms", "accel_table_z")


# --------------------------------------------------------------------------- identify
def check_inside(fig):
    """What ``fig`` draws lies inside it (nothing clipped at an edge): each axes' title
    from its renderer's extent, and everything drawn from the figure's tight bounding
    box (which counts only the tick labels inside the view)."""
    texts(fig)  # draws
    renderer = fig.canvas.get_renderer()
    width, height = fig.bbox.width, fig.bbox.height
    for ax in fig.axes:
        box = ax.title.get_window_extent(renderer)
        assert box.x0 >= -0.5 and box.x1 <= width + 0.5, (ax.get_title(), box, width)
        assert box.y1 <= height + 0.5, (ax.get_title(), box, height)
    tight = fig.get_tightbbox(renderer)  # inches
    w_in, h_in = fig.get_size_inches()
    assert tight.x0 >= -0.01 and tight.y0 >= -0.01, tight
    assert tight.x1 <= w_in + 0.01 and tight.y1 <= h_in + 0.01, (tight, w_in, h_in)


@pytest.fixture(scope="module")
def example_runs():
    from vibelab.io import load_runs

    campaign = load_runs(Path(__file__).parent.parent / "data" / "example-campaign")
    return campaign


def _evidence_figure(analysis, captured):
    from vibelab import pipeline

    captured.clear()
    assert pipeline._plot_png(analysis, []) is not None  # drawn as identify draws it
    (fig,) = captured
    return fig


@pytest.mark.parametrize("experiment", ["displacement_validation", "max_acceleration",
                                        "velocity_validation", "daq_validation"])
def test_evidence_figure_titles_fit(tmp_path, example_runs, captured, experiment):
    """The title of a run's evidence figure, long file name included, stays inside the
    figure (it was clipped at the right edge)."""
    import shutil

    from vibelab.identify import analyse_file

    spec = next(r for r in example_runs if r.experiment == experiment)
    long = tmp_path / f"{Path(spec.file).stem}_bench_B_second_operator_repeat.tdms"
    shutil.copy(spec.path, long)
    for path in (spec.path, long):
        analysis = analyse_file(path, experiment=spec.experiment, system=spec.system,
                                params=spec.params, rig=example_runs.rig)
        fig = _evidence_figure(analysis, captured)
        check_inside(fig)
        title = fig.axes[0].get_title()
        assert Path(path).name in title.replace("\n", " ") and experiment in title


def test_system_figure_titles_fit(example_runs):
    from vibelab.identify import analyse_file, summarise_system

    picks = {"max_velocity": 2, "velocity_validation": 3, "max_acceleration": 6,
             "displacement_validation": 11}
    dicts = []
    for spec in example_runs:
        if spec.system == "motor" and picks.get(spec.experiment, 0) > 0:
            picks[spec.experiment] -= 1
            dicts.append(analyse_file(spec.path, experiment=spec.experiment,
                                      system=spec.system, params=spec.params,
                                      rig=example_runs.rig).to_dict())
    figs = summarise_system("motor", dicts, rig=example_runs.rig).figures()
    assert set(figs) == {"stall", "velocity", "max_jump", "displacement"}
    for fig in figs.values():
        check_inside(fig)
