"""The campaign runner (vibelab.pipeline, `vibelab identify`), with an injected analyser.

The analyser here is a small, fully known stand-in for vibelab.identify: it reads the
file (so a damaged file fails as it would for real), requires one parameter per
experiment (so a missing one fails), and returns numbers computed from the data (so
results can be compared across runs, workers and schedulers). That isolates what the
runner itself promises: every run analysed once, in manifest order, failures contained
and named, the cache keyed on content, the same results whatever executes the tasks.
The end-to-end tests with the real identification are in test_pipeline_e2e.py.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

import vibelab.io as vio
from vibelab import pipeline
from vibelab.cli import main
from vibelab.errors import ConfigError, ParameterError

REPO = Path(__file__).resolve().parent.parent
CAMPAIGN = REPO / "data" / "example-campaign"

#: A parameter the stand-in analyser requires per experiment (manifest or file property).
REQUIRED = {"max_velocity": "ramp_rate_rad_s2", "velocity_validation": "velocity_rad_s",
            "single_step": "duration_s", "ppf_tuning": "omega_max_rad_s",
            "max_acceleration": "target_velocity_rad_s"}


class FakeAnalysis:
    """What the stand-in analyser returns: the contract's to_dict() and plot(ax)."""

    def __init__(self, path, experiment, system, result):
        self.path, self.experiment, self.system, self.result = path, experiment, system, result

    def to_dict(self):
        return {"file": str(self.path), "experiment": self.experiment, "system": self.system,
                "result": self.result, "evidence": {"history": ["read_all", "summed"]},
                "warnings": []}

    def plot(self, ax=None):
        ax.plot([0.0, 1.0], [0.0, self.result["motor_turns"]])
        ax.set_title(Path(self.path).name)
        return ax


def fake_analyse(path, *, experiment, system, params, rig):
    """Read the run, check its required parameter, return data-derived numbers."""
    recs = vio.read_all(path, rig=rig)
    rec = next(r for r in recs.values() if "motor_angle" in r.channels)
    merged = {**rec.meta.get("file_properties", {}), **params}
    need = REQUIRED.get(experiment)
    if need is not None and need not in merged:
        raise ParameterError(f"{experiment} needs the parameter {need}", path=path,
                             hint=f"add {need} to the run's [runs.params]")
    if merged.get("explode"):
        raise RuntimeError("boom")
    angle = rec["motor_angle"]
    return FakeAnalysis(path, experiment, system, {
        "samples": int(len(rec)), "duration_s": len(rec) / rec.fs,
        "motor_turns": float((angle[-1] - angle[0]) / (2 * np.pi)),
        "param": merged.get(need) if need else None, "not_finite": float("nan")})


class FakeSummary:
    def __init__(self, system, dicts):
        self.system, self.dicts = system, dicts
        self.ppf = {"system": system, "omega_max_rad_s": 50.0} if dicts else None

    def to_dict(self):
        stall = [d["result"]["param"] for d in self.dicts if d["experiment"] == "max_velocity"]
        return {"stall_velocity_rad_s": float(len(self.dicts)),
                "practical_max_velocity_rad_s": None, "max_jump_curve": [],
                "acceleration_rad_s2": None, "dead_zone": None, "avoid_bands_rad_s": [],
                "best_controller": None, "runs_seen": len(self.dicts), "ramp_rates": stall}

    def figures(self):
        from matplotlib.figure import Figure

        fig = Figure(figsize=(4, 3))
        fig.add_subplot().bar([0], [len(self.dicts)])
        return {"runs": fig}


def fake_summarise(system, run_dicts, *, rig=None):
    return FakeSummary(system, run_dicts)


def fake_write_ppf(config, toml_path, header_path=None, *, provenance=None):
    from vibelab.io.output import write_text

    write_text(toml_path, "[ppf]\n" + "".join(
        f"{k} = {json.dumps(v)}\n" for k, v in config.items()))
    write_text(header_path, f"#define PPF_OMEGA_MAX_RAD_S {config['omega_max_rad_s']}\n")


DOUBLES = {"analyse": fake_analyse, "summarise": fake_summarise, "write_ppf": fake_write_ppf}


def _subset(dst: Path, picks: dict[str, int]) -> Path:
    """A campaign folder of the first ``n`` runs of each experiment named in ``picks``."""
    dst.mkdir(parents=True, exist_ok=True)
    campaign = vio.load_runs(CAMPAIGN)
    taken = {k: 0 for k in picks}
    lines = ['rig = "rig.toml"', ""]
    for r in campaign:
        if taken.get(r.experiment, 1 << 30) >= picks.get(r.experiment, 0):
            continue
        taken[r.experiment] += 1
        shutil.copy(r.path, dst / r.file)
        lines += ["[[runs]]", f'file = "{r.file}"', f'experiment = "{r.experiment}"',
                  f'system = "{r.system}"', "[runs.params]"]
        lines += [f"{k} = {json.dumps(v)}" for k, v in r.params.items()]
        lines.append("")
    shutil.copy(CAMPAIGN / "rig.toml", dst / "rig.toml")
    (dst / "runs.toml").write_text("\n".join(lines), encoding="utf-8")
    return dst


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """Eight runs of five experiments, both systems."""
    return _subset(tmp_path_factory.mktemp("camp") / "small",
                   {"max_velocity": 2, "single_step": 2, "velocity_validation": 2,
                    "ppf_tuning": 1, "daq_validation": 1})


def _without_ts(results: dict) -> dict:
    doc = json.loads(json.dumps(results))
    doc.pop("created")
    for r in doc["runs"]:
        r.pop("elapsed_s")
    return doc


def test_every_run_analysed_in_manifest_order(small, tmp_path):
    res = pipeline.identify_campaign(small, tmp_path / "out", jobs=1, **DOUBLES)
    manifest = vio.load_runs(small)
    assert [r["file"] for r in res.results["runs"]] == [r.file for r in manifest]
    assert res.exit_code == 0 and res.cache_hits == 0 and res.analysed == len(manifest)
    # results.json holds exactly the keys, at every level
    doc = json.loads((tmp_path / "out" / "results.json").read_text())
    assert list(doc) == ["vibelab_version", "created", "rig", "runs", "systems", "next_runs"]
    for r in doc["next_runs"]:
        assert list(r) == ["file", "experiment", "system", "params", "why"]
    for r in doc["runs"]:
        assert list(r) == ["file", "experiment", "system", "status", "error", "result",
                           "elapsed_s"]
        assert r["status"] == "ok" and r["error"] is None
        assert r["result"]["not_finite"] is None  # NaN written as null (JSON has no NaN)
    for s in doc["systems"].values():
        assert list(s) == list(pipeline.SYSTEM_KEYS)
    # the results are the analyser's, untouched: recompute one directly
    first = manifest.runs[0]
    direct = fake_analyse(first.path, experiment=first.experiment, system=first.system,
                          params=dict(first.params), rig=vio.load_rig(small / "rig.toml"))
    assert doc["runs"][0]["result"]["motor_turns"] == direct.result["motor_turns"]
    # the summariser saw exactly the ok runs of its system
    for system, s in doc["systems"].items():
        n = sum(r.system == system for r in manifest)
        assert s["stall_velocity_rad_s"] == n
        assert s["ppf_file"] == f"ppf_{system}.toml"
        assert (tmp_path / "out" / f"ppf_{system}.h").is_file()
    out = tmp_path / "out"
    details = json.loads((out / "details.json").read_text())
    assert all((out / d["figure"]).stat().st_size > 0 for d in details["runs"])
    assert (out / "report.html").stat().st_size > 0
    assert details["provenance"]["files"][0]["sha256"] == pipeline._sha256_file(
        Path(first.path))[0]


def test_inputs_are_not_modified(small, tmp_path):
    before = {p.name: p.read_bytes() for p in small.iterdir()}
    pipeline.identify_campaign(small, tmp_path / "out", jobs=1, **DOUBLES)
    assert {p.name: p.read_bytes() for p in small.iterdir()} == before


def test_output_into_the_campaign_folder_is_allowed_when_nothing_is_overwritten(tmp_path):
    camp = _subset(tmp_path / "c", {"max_velocity": 1})
    before = {p.name: p.read_bytes() for p in camp.iterdir()}
    res = pipeline.identify_campaign(camp, camp, jobs=1, **DOUBLES)
    assert res.exit_code == 0
    assert all(camp.joinpath(k).read_bytes() == v for k, v in before.items())


@pytest.mark.parametrize("name", ["results.json", "report.html", "ppf_motor.toml",
                                  "fig/x.tdms", ".cache/x.tdms"])
def test_an_output_that_would_overwrite_an_input_is_refused(tmp_path, name):
    camp = _subset(tmp_path / "c", {"max_velocity": 1})
    (camp / name).parent.mkdir(exist_ok=True)
    shutil.copy(camp / "max_velocity_motor_01.tdms", camp / name)
    text = (camp / "runs.toml").read_text().replace("max_velocity_motor_01.tdms", name)
    (camp / "runs.toml").write_text(text)
    before = (camp / name).read_bytes()
    with pytest.raises(ParameterError, match="would overwrite the input"):
        pipeline.identify_campaign(camp, camp, jobs=1, **DOUBLES)
    assert (camp / name).read_bytes() == before


def _damage(camp: Path, damage="velocity_validation", strip=("max_velocity", "ramp_rate_rad_s2")
            ) -> tuple[str, str]:
    """Truncate the first run of ``damage``; strip parameter ``strip[1]`` of the first run
    of experiment ``strip[0]`` from its file's properties and from the manifest."""
    from nptdms import RootObject, TdmsFile, TdmsWriter

    runs = vio.load_runs(camp).runs
    damaged = next(r.file for r in runs if r.experiment == damage)
    data = (camp / damaged).read_bytes()
    (camp / damaged).write_bytes(data[: 300])  # inside the first segment's metadata
    missing = next(r.file for r in runs if r.experiment == strip[0])
    src = TdmsFile.read(camp / missing)
    props = {k: v for k, v in src.properties.items() if k != strip[1]}
    tmp = camp / "stripped.tdms"
    with TdmsWriter(tmp) as w:
        w.write_segment([RootObject(props)] + [g for g in src.groups()]
                        + [c for g in src.groups() for c in g.channels()])
    os.replace(tmp, camp / missing)
    text = (camp / "runs.toml").read_text()
    head, sep, tail = text.partition(f'file = "{missing}"')
    tail = tail.replace(f"{strip[1]} = ", f"# {strip[1]} = ", 1)
    (camp / "runs.toml").write_text(head + sep + tail)
    return damaged, missing


def test_bad_runs_are_reported_and_the_others_complete(small, tmp_path, capsys):
    clean = pipeline.identify_campaign(small, tmp_path / "clean", jobs=1, **DOUBLES)
    bad = tmp_path / "bad"
    shutil.copytree(small, bad)
    damaged, missing = _damage(bad)
    res = pipeline.identify_campaign(bad, tmp_path / "out", jobs=1, **DOUBLES)
    assert res.exit_code == 3
    failed = {r.file: r.error for r in res.failed}
    assert set(failed) == {damaged, missing}
    assert "ramp_rate_rad_s2" in failed[missing]
    assert damaged in failed[damaged]
    by_file = {r["file"]: r for r in clean.results["runs"]}
    for r in res.results["runs"]:
        if r["file"] not in failed:
            assert r["result"] == by_file[r["file"]]["result"]


def test_an_analysis_that_raises_is_a_failed_run_marked_as_a_bug(small, tmp_path):
    camp = tmp_path / "c"
    shutil.copytree(small, camp)
    text = (camp / "runs.toml").read_text().replace("[runs.params]", "[runs.params]\nexplode = true", 1)
    (camp / "runs.toml").write_text(text)
    res = pipeline.identify_campaign(camp, tmp_path / "out", jobs=1, **DOUBLES)
    assert res.exit_code == 3
    (bad,) = res.failed
    assert bad.bug and bad.error == "internal error RuntimeError: boom"
    # a bug is not cached: fixing the analysis must not need --force
    again = pipeline.identify_campaign(camp, tmp_path / "out", jobs=1, **DOUBLES)
    assert again.cache_hits == len(res.runs) - 1


def test_missing_file_is_a_failed_run(small, tmp_path):
    camp = tmp_path / "c"
    shutil.copytree(small, camp)
    gone = vio.load_runs(camp).runs[1].file
    (camp / gone).unlink()
    res = pipeline.identify_campaign(camp, tmp_path / "out", jobs=1, **DOUBLES)
    (bad,) = res.failed
    assert bad.file == gone and "run file not found" in bad.error
    assert res.exit_code == 3


def test_rerun_uses_the_cache_and_reanalyses_only_a_changed_file(small, tmp_path):
    camp = tmp_path / "c"
    shutil.copytree(small, camp)
    out = tmp_path / "out"
    first = pipeline.identify_campaign(camp, out, jobs=1, **DOUBLES)
    n = len(first.runs)
    again = pipeline.identify_campaign(camp, out, jobs=1, **DOUBLES)
    assert (again.cache_hits, again.analysed) == (n, 0)
    assert _without_ts(again.results) == _without_ts(first.results)
    # touching a file (mtime only) keeps its entry: the key is the content
    target = camp / vio.load_runs(camp).runs[2].file
    os.utime(target, (1e9, 1e9))
    assert pipeline.identify_campaign(camp, out, jobs=1, **DOUBLES).cache_hits == n
    # changing its bytes re-analyses that run only
    from nptdms import RootObject, TdmsWriter

    with TdmsWriter(target, mode="a") as w:
        w.write_segment([RootObject({"operator": "re-logged"})])
    changed = pipeline.identify_campaign(camp, out, jobs=1, **DOUBLES)
    assert (changed.cache_hits, changed.analysed) == (n - 1, 1)
    assert [r.cached for r in changed.runs].index(False) == 2
    # so does changing a run's parameters in the manifest, or --force all of them
    text = (camp / "runs.toml").read_text().replace("duration_s = 0.5", "duration_s = 0.5000001", 1)
    (camp / "runs.toml").write_text(text)
    assert pipeline.identify_campaign(camp, out, jobs=1, **DOUBLES).analysed == 1
    assert pipeline.identify_campaign(camp, out, jobs=1, force=True, **DOUBLES).analysed == n


def test_cache_key_changes_with_each_input():
    base = ("a" * 64, "max_velocity", "motor", {"x": 1.0}, "b" * 64, "f")
    key = pipeline.cache_key(*base)
    variants = [("c" * 64,) + base[1:], base[:1] + ("single_step",) + base[2:],
                base[:2] + ("drive",) + base[3:], base[:3] + ({"x": 2.0},) + base[4:],
                base[:4] + ("d" * 64,) + base[5:], base[:5] + ("g",)]
    assert len({key} | {pipeline.cache_key(*v) for v in variants}) == 7
    assert pipeline.cache_key(*base, version="9.9") != key
    # a result names its file: two copies of one file are two cache entries
    assert pipeline.cache_key(*base, file_name="a.tdms") != pipeline.cache_key(
        *base, file_name="b.tdms")
    assert pipeline.cache_key(*base) == key  # and it is stable


def test_damaged_cache_entry_is_a_miss(small, tmp_path):
    out = tmp_path / "out"
    pipeline.identify_campaign(small, out, jobs=1, **DOUBLES)
    entry = sorted((out / ".cache").glob("*.json"))[0]
    entry.write_text("{not json")
    res = pipeline.identify_campaign(small, out, jobs=1, **DOUBLES)
    assert res.analysed == 1


def test_same_results_from_serial_pool_and_a_dask_scheduler_address(small, tmp_path):
    """The process pool and a running Dask cluster (reached by its tcp:// address, as a
    user's cluster is) give this process's results; `--scheduler local` is shown with
    the real identification in test_pipeline_e2e.py."""
    distributed = pytest.importorskip("distributed")
    docs = {}
    for name, kw in {"serial": {"jobs": 1}, "pool": {"jobs": 2}}.items():
        res = pipeline.identify_campaign(small, tmp_path / name, **kw, **DOUBLES)
        assert res.exit_code == 0 and res.analysed == len(res.runs)
        docs[name] = _without_ts(res.results)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        res = pipeline.identify_campaign(small, tmp_path / "tcp",
                                         scheduler=cluster.scheduler_address, **DOUBLES)
    assert cluster.scheduler_address.startswith("tcp://")
    assert res.analysed == len(res.runs)
    docs["tcp"] = _without_ts(res.results)
    assert docs["pool"] == docs["serial"]
    assert docs["tcp"] == docs["serial"]


def test_progress_counts_every_run_once(small, tmp_path):
    seen = []
    pipeline.identify_campaign(small, tmp_path / "o", jobs=2,
                               progress=lambda d, n, f: seen.append((d, n, f)), **DOUBLES)
    n = len(vio.load_runs(small))
    assert [d for d, _, _ in seen] == list(range(1, n + 1))
    assert {f for _, _, f in seen} == {r.file for r in vio.load_runs(small)}


def test_concurrent_writer_is_refused(small, tmp_path):
    import fcntl

    out = tmp_path / "out"
    out.mkdir()
    fd = os.open(out / ".lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        with pytest.raises(ParameterError, match="another vibelab identify is writing"):
            pipeline.identify_campaign(small, out, jobs=1, **DOUBLES)
    finally:
        os.close(fd)
    assert not (out / "results.json").exists()


@pytest.mark.parametrize("kw, match", [
    ({"jobs": 0}, "jobs must be a whole number >= 1"),
    ({"jobs": True}, "jobs must be a whole number >= 1"),
    ({"scheduler": "localhost:8786"}, "is not a Dask scheduler address"),
])
def test_bad_options_are_refused(small, tmp_path, kw, match):
    with pytest.raises(ParameterError, match=match):
        pipeline.identify_campaign(small, tmp_path / "o", **kw, **DOUBLES)


def test_unreachable_scheduler_is_refused(small, tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(pipeline, "SCHEDULER_TIMEOUT_S", 1.0)  # nothing listens on port 9
    with pytest.raises(ParameterError, match="cannot reach the Dask scheduler"):
        pipeline.identify_campaign(small, tmp_path / "o", scheduler="tcp://127.0.0.1:9",
                                   **DOUBLES)


def test_no_manifest_no_rig_bad_out(tmp_path, small):
    with pytest.raises(ConfigError, match="runs manifest not found"):
        pipeline.identify_campaign(tmp_path, tmp_path / "o", **DOUBLES)
    with pytest.raises(ConfigError, match="campaign folder not found"):
        pipeline.identify_campaign(tmp_path / "nope", tmp_path / "o", **DOUBLES)
    camp = tmp_path / "norig"
    shutil.copytree(small, camp)
    (camp / "runs.toml").write_text((camp / "runs.toml").read_text().replace('rig = "rig.toml"', ""))
    with pytest.raises(ConfigError, match="the manifest names no rig"):
        pipeline.identify_campaign(camp, tmp_path / "o", **DOUBLES)
    (tmp_path / "afile").write_text("x")
    with pytest.raises(ParameterError, match="is a file, not a folder"):
        pipeline.identify_campaign(small, tmp_path / "afile", **DOUBLES)


def test_jsonable():
    with pytest.warns(DeprecationWarning, match=r"pipeline\.jsonable is deprecated and is "
                                                r"removed in vibelab 0\.2; use .*json_safe"):
        jsonable = pipeline.jsonable
    assert jsonable({"a": np.float64(1.5), "b": np.arange(2), "c": (np.inf, 1),
                              "d": Path("x"), 3: np.bool_(True)}) == {
        "a": 1.5, "b": [0, 1], "c": [None, 1], "d": "x", "3": True}


# --------------------------------------------------------------------------- CLI
def _cli_doubles(monkeypatch):
    monkeypatch.setattr(pipeline, "_default_analyse", fake_analyse)
    monkeypatch.setattr(pipeline, "_default_summarise", fake_summarise)
    monkeypatch.setattr(pipeline, "_default_write_ppf", fake_write_ppf)


def test_cli_exit_codes_and_messages(small, tmp_path, monkeypatch, capsys):
    _cli_doubles(monkeypatch)
    assert main(["identify", str(small), "--out", str(tmp_path / "o"), "--jobs", "1"]) == 0
    out = capsys.readouterr()
    assert "cache: 0 hits" in out.out and out.err == ""  # no bar: stderr is not a terminal
    assert main(["identify", str(small), "--out", str(tmp_path / "o"), "--jobs", "1"]) == 0
    n = len(vio.load_runs(small))
    assert f"cache: {n} hits, 0 analysed" in capsys.readouterr().out
    bad = tmp_path / "bad"
    shutil.copytree(small, bad)
    damaged, missing = _damage(bad)
    assert main(["identify", str(bad), "--out", str(tmp_path / "b"), "--jobs", "1"]) == 3
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and all(line.startswith("vibelab: run failed: ") for line in err)
    assert damaged in err[0] + err[1] and missing in err[0] + err[1]
    assert main(["identify", str(tmp_path / "nope"), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vibelab: error: ") and err.count("\n") == 1
    assert main(["identify", str(small), "--rig", str(tmp_path / "none.toml"), "--out",
                 str(tmp_path / "x")]) == 2
    assert "rig file not found" in capsys.readouterr().err


def test_cli_report_rewrites_the_report(small, tmp_path, monkeypatch, capsys):
    _cli_doubles(monkeypatch)
    out = tmp_path / "o"
    assert main(["identify", str(small), "--out", str(out), "--jobs", "1"]) == 0
    assert main(["report", str(out), "--html", str(tmp_path / "r.html")]) == 0
    assert (tmp_path / "r.html").read_text() == (out / "report.html").read_text()
    assert main(["report", str(tmp_path)]) == 2
    assert "holds no results.json" in capsys.readouterr().err


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_only_on_a_terminal(small, tmp_path, monkeypatch, capsys):
    _cli_doubles(monkeypatch)
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    assert main(["identify", str(small), "--out", str(tmp_path / "o"), "--jobs", "1"]) == 0
    n = len(vio.load_runs(small))
    # tqdm's bar, drawn with the campaign's total from the start (later frames are
    # throttled to one per 0.1 s, so which of them appear depends on the machine)
    assert f"identify:   0%|          | 0/{n}" in term.getvalue()
    assert "identify: " in capsys.readouterr().out  # the outcome stays on stdout


def test_readme_main_command_and_ci_script():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    blocks = [b.strip() for b in readme.split("```bash")[1:3]]
    main_cmd, test_cmd = (b.split("```")[0].strip() for b in blocks)
    assert main_cmd == ("python3 -m venv .venv && .venv/bin/pip install -q -e . && "
                        ".venv/bin/vibelab identify data/example-campaign --out reports/example")
    assert "reports/example/report.html" in readme
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert test_cmd in ci  # verbatim, one line
    install = "command -v chromium || (apt-get update && apt-get install -y chromium)"
    assert ci.index(install) < ci.index(test_cmd)
