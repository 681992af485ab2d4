"""The README is a newcomer's page: short, its example runs and says what it prints, and
every document it points to exists; the reference moved to docs/ (docs/cli.md, formats.md,
identification.md, experiments.md ...) and CHANGELOG.md.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, re.S)


def test_the_readme_is_short_and_its_links_exist():
    text = README.read_text(encoding="utf-8")
    # pvlib's is 167 lines, python-control's 183: a page a newcomer reads
    assert len(text.splitlines()) <= 160
    links = re.findall(r"\]\(([^)#]+)\)", text)
    assert {"docs/cli.md", "docs/formats.md", "docs/identification.md", "docs/experiments.md",
            "CHANGELOG.md", "docs/figures/report.png"} <= set(links)
    for link in links:
        assert (ROOT / link).exists(), link
    # the anchor of the set-up's pointer to the report
    assert "(#the-report)" in text and "\n## The report\n" in text


def test_the_readme_example_runs_and_prints_what_it_says(tmp_path):
    code = _python_blocks(README.read_text(encoding="utf-8"))[0]
    assert len([ln for ln in code.splitlines() if ln.strip()]) <= 12
    (tmp_path / "data").symlink_to(ROOT / "data")  # the example's relative paths
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    peaks_line, stall_line = proc.stdout.strip().splitlines()[-2:]
    peaks = np.array([float(v) for v in peaks_line.strip("[] ").split()])
    # data/README.md: the example run's structural resonance is 760 Hz (make_example.py);
    # within the 2 Hz resolution the example asks for
    assert abs(peaks[0] - 760.0) < 2.0
    # then the stepper's lines at 60 rad/s folded by the 5 kHz sampling (docs/cli.md, Modes)
    assert np.allclose(peaks[1:3], [1910.0, 1180.0], atol=2.0)
    assert (tmp_path / "ramp.tdms").exists()
    # the stall against the simulator's truth: the set-point of the ideal ramp (rest
    # 0.05 s, approach at 100 rad/s^2 to 30 rad/s, then 20 rad/s^2) at the true first
    # pole slip; the firmware's pulse timing lags that ideal ramp by ~10 ms (0.2 rad/s
    # here, docs/simulator.md), hence 1 rad/s
    from vibelab.drive import SimOptions, run_experiment

    run = run_experiment("max_velocity", ROOT / "data/rig.toml", "motor",
                         {"ramp_rate_rad_s2": 20.0}, SimOptions(noise=False), seed=1)
    truth = 30.0 + 20.0 * (run.stall_time - (0.05 + 30.0 / 100.0))
    assert abs(float(stall_line) - truth) < 1.0
    # and what the README's comments print
    assert "# 760, 1910, 1180 Hz" in code and f"# {float(stall_line):.1f}" in code
