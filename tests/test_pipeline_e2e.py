"""`vibelab identify` end to end: the example campaign through the real identification.

The example campaign is simulated, so its README states the truth (the set-point at
which each system's max_velocity ramp lost synchronism); the command must recover it.
The runner-only properties (ordering, caching, failures) are in test_pipeline.py with a
stand-in analyser; here they are shown once more with the real one, as a user runs it.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from test_pipeline import _damage, _subset, _without_ts  # the tests folder

import vibelab.io as vio
from vibelab.cli import main

REPO = Path(__file__).resolve().parent.parent
CAMPAIGN = REPO / "data" / "example-campaign"

identify = pytest.importorskip("vibelab.identify")


def _truth() -> dict:
    """Per system, the set-point at stall that the campaign's README states. [rad/s]"""
    text = (CAMPAIGN / "README.md").read_text(encoding="utf-8")
    out = {}
    for system, body in re.findall(r"^### (\w+)\n(.*?)(?=^### |\Z)", text, re.M | re.S):
        m = re.search(r"set-point at stall[^:]*: ([0-9.]+) rad/s", body)
        if m:
            out[system] = float(m.group(1))
    assert set(out) == {"motor", "drive"}, "the campaign README no longer states the truth"
    return out


def _identify(capsys, *args) -> tuple[int, str, str]:
    code = main(["identify", *map(str, args)])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    """The example campaign as a fresh clone has it, identified with the default options."""
    root = tmp_path_factory.mktemp("e2e")
    camp = root / "example-campaign"
    shutil.copytree(CAMPAIGN, camp)
    out = root / "out"
    with pytest.MonkeyPatch.context() as mp:
        import io
        import sys

        mp.setattr(sys, "stdout", io.StringIO())
        mp.setattr(sys, "stderr", io.StringIO())
        code = main(["identify", str(camp), "--out", str(out)])
        stdout, stderr = sys.stdout.getvalue(), sys.stderr.getvalue()
    return {"camp": camp, "out": out, "code": code, "stdout": stdout, "stderr": stderr,
            "results": json.loads((out / "results.json").read_text())}


def test_example_campaign_exits_0_with_ppf_files_load_ppf_accepts(full):
    assert full["code"] == 0, full["stderr"]
    for entry in full["results"]["systems"].values():
        path = full["out"] / entry["ppf_file"]
        config = identify.load_ppf(path)
        # the twin may lower omega_max from the practical maximum, never raise it
        assert config.omega_max_rad_s <= entry["practical_max_velocity_rad_s"] * (1 + 1e-12)
        assert path.with_suffix(".h").is_file()
    assert (full["out"] / "report.html").stat().st_size > 0
    assert "cache: 0 hits" in full["stdout"]


def test_the_ppf_file_agrees_with_results_and_says_what_the_twin_changed(full):
    """The practical maximum stays the measured one (5 % under the stall) in the file and
    in results.json, and a value the twin check moved says so in [provenance] rules."""
    import tomllib

    for entry in full["results"]["systems"].values():
        doc = tomllib.loads((full["out"] / entry["ppf_file"]).read_text(encoding="utf-8"))
        ppf, rules = doc["ppf"], doc["provenance"]["rules"]
        assert ppf["practical_max_velocity_rad_s"] == pytest.approx(
            entry["practical_max_velocity_rad_s"], rel=1e-12)
        assert ppf["practical_max_velocity_rad_s"] == pytest.approx(
            0.95 * entry["stall_velocity_rad_s"], rel=1e-9)
        proposal = entry["ppf_check"]
        for key, rule in (("omega_max_rad_s", "omega_max"), ("alpha_rate", "alpha_rate")):
            moved = "then the twin check" in rules[rule]
            # the proposal's omega_max is the practical maximum; its alpha_rate is in
            # the rule's own text: moved exactly when the written value differs
            if key == "omega_max_rad_s":
                assert moved is (ppf[key] < ppf["practical_max_velocity_rad_s"]), rules[rule]
            elif moved:
                assert f"set {ppf[key]:g}" in rules[rule]
        assert proposal["verified"] is True


def test_every_ppf_written_was_checked_on_the_rigs_twin_and_says_so(full):
    sha = full["results"]["rig"]["sha256"]
    for system, entry in full["results"]["systems"].items():
        check = entry["ppf_check"]
        assert {"verified", "motions", "limits", "twin"} <= set(check), system
        assert check["twin"] == sha
        assert {m["name"] for m in check["motions"]} == {
            "reversal_full", "reversal_half", "start_full", "move_p"}
        assert all({"name", "held", "min_margin_steps"} <= set(m) for m in check["motions"])
        assert {"omega_max_rad_s", "alpha_rate"} <= set(check["limits"])
        assert check["verified"] is True, (system, check.get("reason"))
        assert all(m["held"] for m in check["motions"])
        config = identify.load_ppf(full["out"] / entry["ppf_file"])
        assert config.provenance["ppf_check"]["verified"] is True
        assert config.provenance["ppf_check"]["twin"] == sha
        header = (full["out"] / entry["ppf_file"]).with_suffix(".h").read_text()
        assert "Verified on the simulated twin" in header and sha in header
        # results.json's values are the PPF's: its ramp, its bands, its dead zone
        assert entry["acceleration_rad_s2"] == pytest.approx(
            config.ramp_acceleration_rad_s2())
        assert [tuple(b) for b in entry["avoid_bands_rad_s"]] == list(
            config.avoid_bands_rad_s)
        assert entry["dead_zone"]["counts"] == config.dead_zone


def test_stall_velocity_within_3_percent_of_the_campaign_truth(full):
    truth = _truth()
    for system, entry in full["results"]["systems"].items():
        # 3 %: the tolerance; the set-point is read at a ramp of 2.5 rad/s^2
        # sampled at 1 kHz, so the reading itself is good to 0.0025 rad/s
        assert entry["stall_velocity_rad_s"] == pytest.approx(truth[system], rel=0.03), system


def test_rerun_after_changing_one_file_reanalyses_that_run_only(full, tmp_path, capsys):
    from nptdms import RootObject, TdmsWriter

    camp, out = tmp_path / "camp", tmp_path / "out"
    shutil.copytree(full["camp"], camp)
    shutil.copytree(full["out"], out)
    n = len(vio.load_runs(camp))
    code, stdout, _ = _identify(capsys, camp, "--out", out, "--jobs", "1")
    assert f"cache: {n} hits, 0 analysed" in stdout
    changed = vio.load_runs(camp).runs[-1]
    with TdmsWriter(changed.path, mode="a") as w:  # the operator adds a note to one file
        w.write_segment([RootObject({"note": "checked"})])
    code, stdout, _ = _identify(capsys, camp, "--out", out, "--jobs", "1")
    assert f"cache: {n - 1} hits, 1 analysed" in stdout
    details = json.loads((out / "details.json").read_text())
    assert [r["file"] for r in details["runs"] if not r["cached"]] == [changed.file]
    again = _without_ts(json.loads((out / "results.json").read_text()))
    first = _without_ts(full["results"])
    assert again["runs"] == first["runs"]  # the added note changes no result
    assert again["systems"] == first["systems"]


PICKS = {"max_acceleration": 2, "ppf_tuning": 2, "step_response": 2}


def test_damaged_file_and_missing_parameter(full, tmp_path, capsys):
    camp = _subset(tmp_path / "camp", PICKS)
    damaged, missing = _damage(camp, "max_acceleration", ("ppf_tuning", "omega_max_rad_s"))
    code, _, stderr = _identify(capsys, camp, "--out", tmp_path / "out", "--jobs", "1")
    assert code == 3
    doc = json.loads((tmp_path / "out" / "results.json").read_text())
    failed = {r["file"]: r["error"] for r in doc["runs"] if r["status"] == "failed"}
    assert set(failed) == {damaged, missing}
    assert "omega_max_rad_s" in failed[missing]
    lines = stderr.splitlines()
    assert len(lines) == 2 and {damaged, missing} == {
        f for f in (damaged, missing) for line in lines if f in line}
    clean = {r["file"]: r["result"] for r in full["results"]["runs"]}
    for r in doc["runs"]:
        if r["status"] == "ok":
            assert r["result"] == clean[r["file"]], r["file"]


def test_same_results_from_jobs_1_jobs_2_and_a_local_dask_cluster(tmp_path, capsys):
    pytest.importorskip("distributed")
    camp = _subset(tmp_path / "camp", PICKS)
    docs = []
    for opts in (["--jobs", "1"], ["--jobs", "2"], ["--scheduler", "local", "--jobs", "2"]):
        out = tmp_path / "_".join(opts).strip("-")
        code, stdout, _ = _identify(capsys, camp, "--out", out, *opts)
        assert code == 0 and "cache: 0 hits" in stdout
        docs.append(_without_ts(json.loads((out / "results.json").read_text())))
    assert docs[1] == docs[0]
    assert docs[2] == docs[0]


def test_next_runs_toml_and_results_list_the_same_runs(full):
    # `vibelab identify` proposes what to record next; the TOML is a runs.toml the
    # project's reader takes, the same list as results.json's next_runs
    text = (full["out"] / "next_runs.toml").read_text()
    from vibelab.io.manifests import parse_runs

    camp = parse_runs(text)
    listed = full["results"]["next_runs"]
    assert listed and [(r.file, r.experiment, r.system, dict(r.params)) for r in camp] == \
        [(r["file"], r["experiment"], r["system"], r["params"]) for r in listed]
    assert all(set(r) == {"file", "experiment", "system", "params", "why"} for r in listed)
    assert text.count("# why: ") == len(listed)
    # the PPF-tuning grid is centred on each system's proposed configuration
    for system, entry in full["results"]["systems"].items():
        config = identify.load_ppf(full["out"] / entry["ppf_file"])
        centre = [r["params"] for r in listed if r["system"] == system
                  and r["experiment"] == "ppf_tuning"][0]
        assert centre["omega_max_rad_s"] == pytest.approx(config.omega_max_rad_s, abs=0.005)
        assert centre["alpha_rate"] == pytest.approx(config.alpha_rate, abs=0.05)


def test_the_best_controller_of_each_system_is_a_step_response_that_truly_held(full):
    """The example campaign's step responses run with the PPF tuned from its own runs
    (thesis 4.2.3), so a controller is chosen for both systems, and the chosen run is
    judged from the true rotor angle of its re-simulation (its parameters, PPF and seed
    as the files record them), not from the verdict: never 4 full steps (a pole slip)
    from the commanded steps, and within one full step of the set-point at the end."""
    import tomllib

    import numpy as np

    from vibelab.drive import experiments as ex

    runs = {r["file"]: r for r in tomllib.loads(
        (full["camp"] / "runs.toml").read_text())["runs"]}
    for system, entry in full["results"]["systems"].items():
        best = entry["best_controller"]
        assert best is not None, system
        spec = runs[best["file"]]
        params = dict(spec["params"])
        flat = params.pop("ppf_avoid_bands_rad_s", None)
        assert flat, system  # it ran with the tuned PPF's avoid bands
        params["avoid_bands_rad_s"] = tuple(zip(flat[::2], flat[1::2], strict=True))
        params.pop("daq_rate_hz")
        rec = vio.read(full["camp"] / best["file"], rig=full["camp"] / "rig.toml")
        rec = rec if not isinstance(rec, dict) else next(iter(rec.values()))
        run = ex.run_experiment("step_response", full["camp"] / "rig.toml", system, params,
                                seed=int(rec.meta["file_properties"]["seed"]))
        t = np.asarray(run.truth["t"])
        th = np.asarray(run.truth["motor_angle"])
        a = run.step_angle_rad
        assert run.stall_time is None, system
        assert np.max(np.abs(run.pulses.steps_at(t) * run.pulses.alpha - th)) < 4 * a, system
        assert abs(params["setpoint_rad"] - th[-1]) <= a, system
