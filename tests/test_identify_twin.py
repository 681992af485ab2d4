"""`vibelab identify DIR --twin RIG`: the proposed PPF checked on another rig's twin.

The runs are identified with the campaign's rig (a stand-in analyser and summariser,
so the proposal is known); only the twin check changes rig. The reference is
:func:`vibelab.twin.verify_ppf` called directly on the twin file: the pipeline must
record what that call gives, the file's SHA-256 and the path as given, and a cached
summary of another twin must never come back.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import tomllib
from pathlib import Path

import pytest

from vibelab import pipeline
from vibelab.cli import main
from vibelab.errors import ConfigError, ParameterError
from vibelab.identify import PpfConfig
from vibelab.twin import verify_ppf

REPO = Path(__file__).resolve().parent.parent
EXAMPLE = REPO / "data" / "example-campaign"

#: What the stand-in summariser proposes for the motor (the twin check's input).
PROPOSAL = dict(omega_max_rad_s=30.0, alpha_rate=25.0, dead_zone=35.0, system="motor",
                practical_max_velocity_rad_s=30.0)


class _Analysis:
    def __init__(self, path):
        self.path = path

    def to_dict(self):
        return {"result": {"bytes": Path(self.path).stat().st_size}, "evidence": {},
                "warnings": []}


def stub_analyse(path, *, experiment, system, params, rig):
    """The file's size: a run result that does not depend on any rig."""
    return _Analysis(path)


class _Summary:
    def __init__(self, system):
        self.system = system
        self.ppf = PpfConfig(**PROPOSAL) if system == "motor" else None

    def to_dict(self):
        return {k: None for k in pipeline.SYSTEM_KEYS} | {"avoid_bands_rad_s": []}


def stub_summarise(system, run_dicts, *, rig=None):
    return _Summary(system)


STUBS = {"analyse": stub_analyse, "summarise": stub_summarise, "report": True, "jobs": 1}


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """One motor and one drive run with the sourced rig, and a twin at 12 V (another
    verdict on the same proposal: the sourced twin holds 30 rad/s, the 12 V one, whose
    pull-out falls with the supply (31.5 rad/s already at 18 V), does not)."""
    root = tmp_path_factory.mktemp("twin")
    camp = root / "camp"
    camp.mkdir()
    shutil.copy(REPO / "data" / "rig.toml", camp / "rig.toml")
    text = ['rig = "rig.toml"']
    for system in ("motor", "drive"):
        name = f"daq_validation_{system}_01.tdms"
        shutil.copy(EXAMPLE / name, camp / name)
        text += ["[[runs]]", f'file = "{name}"', 'experiment = "daq_validation"',
                 f'system = "{system}"']
    (camp / "runs.toml").write_text("\n".join(text) + "\n", encoding="utf-8")
    rig_text = (REPO / "data" / "rig.toml").read_text(encoding="utf-8")
    twin = root / "rig_calibrated.toml"
    twin.write_text(rig_text.replace("supply_voltage_v = 24.0", "supply_voltage_v = 12.0"),
                    encoding="utf-8")
    assert twin.read_text(encoding="utf-8") != rig_text
    return camp, twin


@pytest.fixture(scope="module")
def direct(campaign):
    """The reference: verify_ppf on each rig, called directly."""
    camp, twin = campaign
    return {"sourced": verify_ppf(PpfConfig(**PROPOSAL), camp / "rig.toml", "motor"),
            "twin": verify_ppf(PpfConfig(**PROPOSAL), twin, "motor")}


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _approx_equal(got, want, where="limits") -> None:
    """Nested dicts and lists equal, floats to 1e-6 relative (JSON's round trip)."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and set(got) == set(want), where
        for k in want:
            _approx_equal(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, (list, tuple)):
        assert isinstance(got, (list, tuple)) and len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            _approx_equal(g, w, f"{where}[{i}]")
    elif isinstance(want, float):
        assert got == pytest.approx(want, rel=1e-6), where
    else:
        assert got == want, where


def _same_check(recorded: dict, check) -> None:
    ref = check.to_dict()
    assert recorded["verified"] is check.verified
    _approx_equal(recorded["limits"], ref["limits"])
    assert [m["name"] for m in recorded["motions"]] == [m["name"] for m in ref["motions"]]
    assert [m["held"] for m in recorded["motions"]] == [m["held"] for m in ref["motions"]]


def test_the_check_runs_on_the_twin_and_says_so(campaign, direct, tmp_path, monkeypatch):
    camp, twin = campaign
    # the two rigs give different verdicts on the proposal (else this test proves nothing)
    assert direct["sourced"].verified != direct["twin"].verified
    monkeypatch.chdir(twin.parent)
    out = tmp_path / "out"
    res = pipeline.identify_campaign(camp, out, twin=twin.name, **STUBS)
    check = res.results["systems"]["motor"]["ppf_check"]
    _same_check(check, direct["twin"])
    assert check["twin"] == _sha(twin)  # the twin's SHA-256, not the campaign rig's
    assert check["twin_file"] == "rig_calibrated.toml"  # the path as given
    assert res.results["rig"]["sha256"] == _sha(camp / "rig.toml")
    assert res.details["provenance"]["twin"] == {
        "source": "calibrated file", "file": "rig_calibrated.toml",
        "name": "Cloutier 2014 FDS bench", "path": "rig_calibrated.toml",
        "sha256": _sha(twin)}
    prov = tomllib.loads((out / "ppf_motor.toml").read_text(encoding="utf-8"))["provenance"]
    assert prov["twin"] == "calibrated file" and prov["twin_file"] == "rig_calibrated.toml"
    assert prov["twin_sha256"] == _sha(twin) and prov["rig_sha256"] == _sha(camp / "rig.toml")
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "Twin: the calibrated file <code>rig_calibrated.toml</code>" in html


def test_without_twin_the_campaign_rig_is_the_twin(campaign, direct, tmp_path):
    camp, _ = campaign
    res = pipeline.identify_campaign(camp, tmp_path / "out", **STUBS)
    check = res.results["systems"]["motor"]["ppf_check"]
    _same_check(check, direct["sourced"])
    assert check["twin"] == _sha(camp / "rig.toml") and check["twin_file"] is None
    assert res.details["provenance"]["twin"]["source"] == "campaign rig"
    prov = tomllib.loads((tmp_path / "out" / "ppf_motor.toml").read_text())["provenance"]
    assert prov["twin"] == "campaign rig" and "twin_file" not in prov  # None: left out
    html = (tmp_path / "out" / "report.html").read_text(encoding="utf-8")
    assert "Twin: the campaign&#x27;s rig" in html or "Twin: the campaign's rig" in html


def test_another_twin_never_hits_the_old_summary(campaign, direct, tmp_path):
    camp, twin = campaign
    out = tmp_path / "out"
    first = pipeline.identify_campaign(camp, out, **STUBS)
    assert not first.details["systems"]["motor"]["cached"]
    second = pipeline.identify_campaign(camp, out, twin=twin, **STUBS)
    # the runs do not depend on the twin: taken from the cache; the summary does: not
    assert second.cache_hits == 2
    assert not second.details["systems"]["motor"]["cached"]
    _same_check(second.results["systems"]["motor"]["ppf_check"], direct["twin"])
    third = pipeline.identify_campaign(camp, out, twin=twin, **STUBS)
    assert third.details["systems"]["motor"]["cached"]  # the same twin: a hit
    assert third.results["systems"]["motor"] == second.results["systems"]["motor"]
    # the same bytes under another name: results.json names the file, so a miss
    copy = tmp_path / "copy.toml"
    shutil.copy(twin, copy)
    fourth = pipeline.identify_campaign(camp, out, twin=copy, **STUBS)
    assert not fourth.details["systems"]["motor"]["cached"]
    assert fourth.results["systems"]["motor"]["ppf_check"]["twin_file"] == str(copy)
    # and back to the campaign's rig: its own (first) entry, not the twin's
    fifth = pipeline.identify_campaign(camp, out, **STUBS)
    assert fifth.details["systems"]["motor"]["cached"]
    assert fifth.results["systems"]["motor"] == first.results["systems"]["motor"]


def _without(text: str, table: str) -> str:
    return re.sub(rf"\[{table}\].*?(?=\n\[)", "", text, flags=re.S)


@pytest.mark.parametrize("make, error, match", [
    (lambda p: None, ConfigError, r"--twin: rig file not found"),
    (lambda p: p.write_text("[motor\n", encoding="utf-8"), ConfigError, r"--twin: "),
    (lambda p: p.write_text(_without((REPO / "data" / "rig.toml").read_text(), "screw"),
                            encoding="utf-8"),
     ParameterError, r"--twin has no \[screw\]: it cannot simulate the drive"),
    (lambda p: p.write_text(_without((REPO / "data" / "rig.toml").read_text(), "motor"),
                            encoding="utf-8"),
     ParameterError, r"--twin has no \[motor\]: it cannot simulate the motor"),
])
def test_a_bad_twin_is_refused_before_anything_runs(campaign, tmp_path, capsys, make, error,
                                                    match):
    camp, _ = campaign
    bad = tmp_path / "bad.toml"
    make(bad)
    out = tmp_path / "out"
    with pytest.raises(error, match=match):
        pipeline.identify_campaign(camp, out, twin=bad, **STUBS)
    assert not out.exists()  # nothing analysed, nothing written
    capsys.readouterr()
    assert main(["identify", str(camp), "--out", str(out), "--twin", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("vibelab: error: ") and "twin" in err[0]
    assert str(bad) in err[0]


def test_cli_twin_flag_reaches_the_check(campaign, direct, tmp_path, capsys, monkeypatch):
    """The command line passes --twin through (the stand-ins through the pipeline's
    defaults, so this one also runs the real summary's absence of a PPF for no run)."""
    camp, twin = campaign
    seen = {}
    real = pipeline.identify_campaign

    def spy(*args, **kwargs):
        seen.update(kwargs)
        return real(*args, **{**kwargs, "analyse": stub_analyse,
                              "summarise": stub_summarise, "jobs": 1})

    monkeypatch.setattr(pipeline, "identify_campaign", spy)
    assert main(["identify", str(camp), "--out", str(tmp_path / "o"), "--twin",
                 str(twin)]) == 0
    assert seen["twin"] == str(twin)
    text = capsys.readouterr().out
    assert "checked on the calibrated twin" in text or "NOT verified on the calibrated twin" \
        in text
    assert f"twin: calibrated file {twin}" in text
    doc = json.loads((tmp_path / "o" / "results.json").read_text(encoding="utf-8"))
    assert doc["systems"]["motor"]["ppf_check"]["twin"] == _sha(twin)
