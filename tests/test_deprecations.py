"""The old names still kept: each warns (DeprecationWarning, the replacement named,
"removed in 0.2"), binds the same objects as its replacement, and is in CHANGELOG.md;
vibelab itself uses none of them."""

from __future__ import annotations

import importlib
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_vibelab_io_rig_warns_and_binds_the_new_homes():
    import vibelab.io.manifests as manifests
    import vibelab.rig as model

    sys.modules.pop("vibelab.io.rig", None)
    with pytest.warns(DeprecationWarning, match=r"vibelab\.io\.rig is deprecated and is removed "
                                                r"in vibelab 0\.2; import vibelab\.rig .* or "
                                                r"vibelab\.io\.manifests"):
        old = importlib.import_module("vibelab.io.rig")
    assert old.Rig is model.Rig and old.THESIS_RIG_TOML is manifests.THESIS_RIG_TOML
    assert all(getattr(old, n) is getattr(model, n) for n in model.__all__)
    assert all(getattr(old, n) is getattr(manifests, n) for n in manifests.__all__)


def test_vibelab_io_csv_warns():
    sys.modules.pop("vibelab.io.csv", None)
    with pytest.warns(DeprecationWarning, match=r"vibelab\.io\.csv is deprecated .* 0\.2; "
                                                r"import vibelab\.io\.text"):
        importlib.import_module("vibelab.io.csv")


def test_pipeline_jsonable_warns():
    from vibelab import pipeline
    from vibelab._json import json_safe

    with pytest.warns(DeprecationWarning, match=r"pipeline\.jsonable is deprecated .* 0\.2"):
        assert pipeline.jsonable is json_safe
    with pytest.raises(AttributeError, match="no attribute 'not_there'"):
        pipeline.not_there  # noqa: B018


def test_vibelab_uses_no_deprecated_name():
    code = ("import vibelab, vibelab.io, vibelab.identify, vibelab.pipeline, vibelab.cli, "
            "vibelab.modal, vibelab.drive, vibelab.twin, vibelab.report; "
            "from vibelab.commands import identify_run; "
            "import vibelab.identify.run as r; r._analysers()")
    proc = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c", code],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]


@pytest.mark.parametrize("old", ["vibelab.io.csv", "vibelab.io.rig", "vibelab.modal.theory",
                                 "pipeline.jsonable", "analyse_run(rec, rig, threshold_db="])
def test_each_deprecation_is_in_the_changelog_with_its_release(old):
    rows = [r for r in (ROOT / "CHANGELOG.md").read_text(encoding="utf-8").splitlines()
            if r.startswith("|") and old in r]
    assert rows and any("removed in 0.2" in r or "go in 0.2" in r for r in rows), old
