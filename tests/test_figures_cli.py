"""Figures: a long side list fits its axes, the daq_validation evidence stays readable on
a log of thousands of steps, and every command that writes a figure says so."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from vibelab import io as vio
from vibelab.cli import main
from vibelab.identify.validation import daq_validation
from vibelab.plot.tables import side_table
from vibelab.recording import Recording


def _rendered(fig):
    FigureCanvasAgg(fig).draw()
    return fig.canvas.get_renderer()


def test_a_long_side_list_is_cut_to_the_axes_with_and_n_more():
    fig = Figure(figsize=(8, 3.5))
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, 1])
    rows = [f"{100 + k:7.4g} Hz tone, on the full-step x{k} (60 rad/s, aliased from "
            f"{1000 * k} Hz) excitation line" for k in range(80)]
    side_table(ax, "modes (--), tones (:)", rows)
    fig.tight_layout()
    renderer = _rendered(fig)
    (text,) = ax.texts
    lines = text.get_text().splitlines()
    # fewer rows than given, the rest summed up; no row longer than 36 characters
    assert lines[-1].startswith("and ") and lines[-1].endswith(" more")
    shown = len(lines) - 2  # heading and the summary
    assert int(lines[-1].split()[1]) == 80 - shown
    assert max(len(r) for r in lines[1:]) <= 36
    # inside the figure: the block does not run off its bottom or right edge
    box = text.get_window_extent(renderer)
    assert box.y0 >= 0 and box.x1 <= fig.bbox.x1 + 1
    # the axes keep most of the width (the list beside it does not squeeze it)
    assert ax.get_position().width > 0.5


def test_daq_validation_evidence_draws_no_line_per_step():
    # 2000 steps of a full step every 5 ms at 10 kHz: one axvline per step would
    # cover the plot; the steps are ticks on the trace instead
    fs, interval = 10000.0, 0.005
    t = np.arange(int(10.0 * fs)) / fs
    alpha = 2 * math.pi / 200
    theta = alpha * np.floor(t / interval)
    rec = Recording(theta[:, None], fs, ["motor_angle"], ["rad"])
    analysis = daq_validation(rec, system="motor", params={"step_interval_s": interval})
    assert analysis.result["measured_interval_s"] == pytest.approx(interval, abs=2 / fs)
    fig = Figure(figsize=(8, 4.5))
    ax = fig.add_subplot()
    analysis.plot(ax)
    full_height = [ln for ln in ax.lines if list(ln.get_ydata()) == [0, 1]]
    assert full_height == [] and len(ax.lines) <= 3
    assert not ax.patches  # no shading


@pytest.fixture()
def accel_file(tmp_path):
    t = np.arange(20000) / 5000.0
    x = np.sin(2 * math.pi * 120 * t) * np.exp(-0.0 * t) + \
        0.01 * np.random.default_rng(0).standard_normal(t.size)
    path = tmp_path / "a.tdms"
    vio.write(Recording(x[:, None], 5000.0, ["accel_bearing_y"], ["m/s^2"]), path)
    return path


@pytest.mark.parametrize("command", [
    ["spectrum", "--channel", "accel_bearing_y"],
    ["spectrum", "--channel", "accel_bearing_y", "--envelope", "50:500"],
    ["levels"],
    ["modes"],
])
def test_every_figure_written_is_named(accel_file, tmp_path, capsys, command):
    png = tmp_path / "fig.png"
    assert main([command[0], str(accel_file), *command[1:], "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert out.rstrip().splitlines()[-1] == f"written: {png}"
    assert png.stat().st_size > 1000


def test_identify_run_names_its_evidence_figure(tmp_path, capsys):
    from vibelab.drive import experiments as ex
    from vibelab.io import thesis_rig

    run = ex.daq_validation(thesis_rig(), "motor", seed=1, daq_rate_hz=1000.0,
                            duration_s=2.0)
    path = run.write(tmp_path / "daq.tdms")
    png = tmp_path / "daq.png"
    assert main(["identify-run", str(path), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert out.rstrip().splitlines()[-1] == f"written: {png}"
