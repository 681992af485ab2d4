"""Regenerate the tables of the docs that come from the code.

Each generated table sits between two marker lines in a Markdown file::

    <!-- generated: NAME (docs/generate.py) -->
    ...
    <!-- end generated: NAME -->

and :data:`BLOCKS` says which function writes it. ``tests/test_experiment_registry.py``
fails when a file's block differs from what the function gives now; run

    .venv/bin/python docs/generate.py

to rewrite every block (the rest of each file is left as it is).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _blocks() -> dict[str, tuple[str, ...]]:
    """Block name -> the files that hold it."""
    return {
        "experiments": ("docs/experiments.md",),
        "experiment-parameters": ("docs/experiments.md",),
        "commands": ("README.md", "docs/cli.md"),
        "synopsis": ("docs/cli.md",),
        "rig-parameters": ("docs/formats.md",),
    }


def _subcommands():
    """(name, one-line help, sub-parser) of each command, in the parser's order."""
    import argparse

    from vibelab.cli import build_parser

    sub = next(a for a in build_parser()._actions
               if isinstance(a, argparse._SubParsersAction))
    return [(a.dest, a.help, sub.choices[a.dest]) for a in sub._choices_actions]


def markdown_commands() -> str:
    """One row per command: its name and its one-line help."""
    rows = ["| command | what it does |", "|---|---|"]
    rows += [f"| `vibelab {name}` | {text.replace('|', chr(92) + '|')} |"
             for name, text, _ in _subcommands()]
    return "\n".join(rows) + "\n"


def synopsis() -> str:
    """Each command's usage line (argparse's, ``[-h]`` left out), in a code block."""
    lines = []
    for _, _, parser in _subcommands():
        usage = " ".join(parser.format_usage().split())
        lines.append(usage.removeprefix("usage: ").replace(" [-h]", ""))
    return "```\n" + "\n".join(lines) + "\n```\n"


def rig_parameters() -> str:
    """The rig.toml keys, with the simulator's field each sets and its default there."""
    import dataclasses

    from vibelab import rig
    from vibelab.drive import DriveParams

    defaults = {f.name: f.default for f in dataclasses.fields(DriveParams)
                if f.default is not dataclasses.MISSING}
    return rig.markdown_rig_parameters(sim_defaults=defaults)


def render(name: str) -> str:
    """The text of a block now (from the registries, the rig's specs, the command line's parser)."""
    from vibelab import experiments

    return {"experiments": experiments.markdown_experiments,
            "experiment-parameters": experiments.markdown_parameters,
            "rig-parameters": rig_parameters,
            "commands": markdown_commands, "synopsis": synopsis}[name]()


def _pattern(name: str) -> re.Pattern:
    return re.compile(rf"(<!-- generated: {re.escape(name)} \(docs/generate.py\) -->\n)"
                      rf"(.*?)(<!-- end generated: {re.escape(name)} -->)", re.S)


def current(path: Path, name: str) -> str | None:
    """The block's text in the file, or None when the file has no such block."""
    m = _pattern(name).search(path.read_text(encoding="utf-8"))
    return None if m is None else m.group(2)


def stale() -> list[str]:
    """``file: block`` for every block that is missing or differs from :func:`render`."""
    out = []
    for name, files in _blocks().items():
        want = render(name)
        for rel in files:
            if current(ROOT / rel, name) != want:
                out.append(f"{rel}: {name}")
    return out


def main() -> int:
    """Rewrite every block in place; a file without its markers is an error."""
    from vibelab.io.output import write_text

    for name, files in _blocks().items():
        want = render(name)
        for rel in files:
            path = ROOT / rel
            text = path.read_text(encoding="utf-8")
            new, n = _pattern(name).subn(lambda m, w=want: m.group(1) + w + m.group(3), text)
            if n != 1:
                print(f"{rel}: no (or more than one) '{name}' block", file=sys.stderr)
                return 2
            if new != text:
                write_text(path, new)
                print(f"rewrote {rel}: {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
