"""A damaged results.json or details.json is one line naming the file and the key.

The report validates both against its schema on read; a bounded, seeded fuzz of type
mutations checks that no mutation gives anything but a page or that one line (no
AttributeError, TypeError or RecursionError).
"""

from __future__ import annotations

import json
import random
import time

import pytest
from test_report import _folder
from test_report_page import _rich

from vibelab.cli import main
from vibelab.errors import FileFormatError
from vibelab.report import load_output, render_report

DEEP = "__deep__"


def _edit(out, name, path, value):
    doc = json.loads((out / name).read_text())
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    text = json.dumps(doc)
    if value == DEEP:
        text = text.replace(json.dumps(DEEP), "[" * 100_000 + "]" * 100_000)
    (out / name).write_text(text)


@pytest.mark.parametrize("name, path, value, match", [
    ("results.json", ["runs", 0, "result"], [], r"results\.json: key runs\[0\]\.result: "
     r"expected an object or null, found a list of 0"),
    ("results.json", ["runs", 1], "x", r"results\.json: key runs\[1\]: expected an object"),
    ("results.json", ["systems", "motor", "dead_zone"], {"counts": [930]},
     r"key systems\.motor\.dead_zone\.counts: expected a number or null, found a list"),
    ("results.json", ["systems", "motor", "avoid_bands_rad_s"], [[1, 2, 3]],
     r"key systems\.motor\.avoid_bands_rad_s\[0\]: expected a list of 2 numbers"),
    ("results.json", ["systems", "motor", "stall_velocity_rad_s"], True,
     r"stall_velocity_rad_s: expected a number or null, found a boolean"),
    ("results.json", ["systems"], [], r"key systems: expected an object of objects"),
    ("results.json", ["systems", "motor", "max_jump_curve", 0], None,
     r"key systems\.motor\.max_jump_curve\[0\]: expected an object, found null"),
    ("results.json", ["systems", "motor", "ppf_file"], 7, r"key systems\.motor\.ppf_file"),
    ("details.json", ["runs", 0, "warnings"], "w", r"details\.json: key runs\[0\]\.warnings:"
     r" expected a list of strings or null, found a string"),
    ("details.json", ["systems", "motor", "figures"], ["fig/a.png"],
     r"key systems\.motor\.figures: expected an object of strings"),
    ("details.json", ["provenance", "files", 0, "size_bytes"], "10",
     r"key provenance\.files\[0\]\.size_bytes: expected a whole number"),
    ("details.json", ["cache"], DEEP, r"details\.json: not valid JSON: nested too deeply"),
])
def test_a_wrong_type_names_the_file_and_the_key(tmp_path, capsys, name, path, value, match):
    out = _folder(tmp_path)
    _edit(out, name, path, value)
    with pytest.raises(FileFormatError, match=match):
        load_output(out)
    assert main(["report", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("vibelab: error:") and name in err


def test_a_top_level_that_is_not_an_object(tmp_path):
    out = _folder(tmp_path)
    (out / "results.json").write_text("[1, 2]")
    with pytest.raises(FileFormatError, match=r"key \(top level\): expected an object"):
        load_output(out)


def test_the_ppf_file_must_hold_a_table(tmp_path):
    out = _folder(tmp_path, ppf_text="ppf = 3\n")
    with pytest.raises(FileFormatError, match=r"ppf_motor\.toml: key ppf: expected a table"):
        load_output(out)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*prefix, i))


def _other_type(value, rng):
    pool = [None, 0, -1.5, float("nan"), "x", "", [], {}, True, [1, "a", None],
            {"a": 1, "b": [2]}, [[1, 2], "z"], DEEP, "<script>"]
    same = {type(None): None, int: 0, float: 0.0, str: "", list: [], dict: {}, bool: True}
    choices = [v for v in pool if type(v) is not type(value)
               or v is DEEP and not isinstance(value, str)]
    choices = choices or [same.get(type(value))]
    return rng.choice(choices)


def test_fuzz_type_mutations(tmp_path, capsys):
    """150 seeded type mutations of a value anywhere in either file (the folder with
    every field the page formats, twin check and next runs included): a page (exit 0)
    or one line naming the file (exit 2), never another exception; < 30 s."""
    rng = random.Random(20241)
    base = _rich(tmp_path / "base", extras=True)
    docs = {n: json.loads((base / n).read_text()) for n in ("results.json", "details.json")}
    targets = [(n, p) for n, d in docs.items() for p in _paths(d) if p]
    counts = {0: 0, 2: 0}
    t0 = time.perf_counter()
    for i in range(150):
        name, path = rng.choice(targets)
        out = _rich(tmp_path / f"m{i}", extras=True)
        node = docs[name]
        for key in path:
            node = node[key]
        _edit(out, name, list(path), _other_type(node, rng))
        rc = main(["report", str(out)])
        captured = capsys.readouterr()
        assert rc in counts, (name, path, captured.err)
        counts[rc] += 1
        if rc == 2:
            assert captured.err.count("\n") == 1, captured.err
            assert f"{name}:" in captured.err, (path, captured.err)
        else:
            assert (out / "report.html").read_text().endswith("</html>\n")
            render_report(out)
    assert time.perf_counter() - t0 < 30
    # the mutations reach both outcomes (the seed is fixed, so these counts are too)
    assert counts[0] > 10 and counts[2] > 10, counts
