"""``rig.toml`` and ``runs.toml``: the apparatus, its channel mapping, and a campaign's runs.

The file formats are the contracts in docs/formats.md, *File contracts*. A rig describes every
sensor of the bench and maps file channels (``source``) to canonical names; a
given file holds some of them. Reading with a rig maps the channels that are
present and leaves the rest out; a file channel the rig does not mention keeps
its own name.

The model itself (the dataclasses, the channel kinds' conversion to SI and the
vocabularies) is :mod:`vibelab.rig`; this module holds the file formats only.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
import tomllib
from collections.abc import Mapping
from dataclasses import fields
from pathlib import Path
from types import MappingProxyType

from ..errors import ConfigError, ParameterError
from ..rig import (
    CHANNEL_KINDS,
    EXPERIMENTS,
    SYSTEMS,
    Campaign,
    ChannelSpec,
    DaqSpec,
    DriverSpec,
    MotorSpec,
    Rig,
    RunSpec,
    ScrewSpec,
)
from ..units import normalize_unit
from ._common import check_regular_file

__all__ = [
    "load_rig",
    "parse_rig",
    "load_runs",
    "parse_runs",
    "thesis_rig",
    "THESIS_RIG_TOML",
    "runs_toml_text",
    "rig_toml_text",
    "toml_value",
    "toml_key",
]







#: Largest rig.toml or runs.toml read. [bytes] (100,000 runs take about 15 MB)
TOML_MAX_BYTES = 32 << 20


# --------------------------------------------------------------------------- helpers
class _Section:
    """Validation of one TOML table into a frozen dataclass, naming file and key."""

    def __init__(self, path, section: str, table):
        self.path = path
        self.section = section
        if not isinstance(table, Mapping):
            raise ConfigError(
                f"[{section}] must be a table, got {type(table).__name__}",
                path=path,
                hint=f"write it as a [{section}] section",
            )
        self.table = dict(table)

    def check_keys(self, cls):
        allowed = [f.name for f in fields(cls) if not f.name.startswith("_")]
        unknown = sorted(set(self.table) - set(allowed))
        if unknown:
            raise ConfigError(
                f"[{self.section}] has unknown key(s) {unknown}",
                path=self.path,
                hint=f"valid keys are {allowed}",
            )

    def _where(self, key):
        return f"[{self.section}] {key}"

    def _absent(self, key, required, default, example):
        """``default`` for a key the table does not have; a required one is an error."""
        if required:
            raise ConfigError(
                f"{self._where(key)} is missing",
                path=self.path,
                hint=f"add `{key} = {example}` to [{self.section}]",
            )
        return default

    def number(self, key, *, required=False, default=None):
        """A positive finite number (a channel's ``counts_per_rev``, ``sensitivity_v_per_g``)."""
        if key not in self.table:
            return self._absent(key, required, default, "<value>")
        value = self.table[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(
                f"{self._where(key)} must be a number, got {value!r}", path=self.path
            )
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{self._where(key)} must be finite, got {value}", path=self.path)
        if value <= 0:
            raise ConfigError(
                f"{self._where(key)} must be positive, got {value}", path=self.path
            )
        return value

    def string(self, key, *, required=False, default=None, choices=None):
        if key not in self.table:
            return self._absent(key, required, default, '"..."')
        value = self.table[key]
        if not isinstance(value, str):
            raise ConfigError(
                f"{self._where(key)} must be a string, got {value!r}", path=self.path
            )
        if choices is not None and value not in choices:
            raise ConfigError(
                f"{self._where(key)} = {value!r} is not one of {list(choices)}",
                path=self.path,
            )
        return value


# --------------------------------------------------------------------------- specs












def _parse_spec(path, cls, table):
    """One spec table of rig.toml (``[motor]`` ...) into ``cls``, with its fields' checks.

    The keys, their types, ranges and defaults and the rules between them are the
    spec's (:func:`vibelab.rig.spec_field`); a value they refuse is a ConfigError naming
    the file and the key as ``[section] key``.
    """
    s = _Section(path, cls.section, table)
    s.check_keys(cls)
    for p in cls.parameters():
        if p.required and p.name not in s.table:
            s._absent(p.name, True, None, '"..."' if p.kind == "str" else "<value>")
    try:
        return cls(**cls.checked(s.table, s._where))
    except ParameterError as exc:
        raise ConfigError(exc.message, path=path, hint=exc.hint) from None


def _parse_channel(path, name, table) -> ChannelSpec:
    section = f"channels.{name}"
    s = _Section(path, section, table)
    allowed = ("source", "kind", "counts_per_rev", "sensitivity_v_per_g", "unit")
    unknown = sorted(set(s.table) - set(allowed))
    if unknown:
        raise ConfigError(
            f"[{section}] has unknown key(s) {unknown}",
            path=path,
            hint=f"valid keys are {list(allowed)}",
        )
    source = s.string("source", required=True)
    kind = s.string("kind", required=True)
    if kind not in CHANNEL_KINDS:
        raise ConfigError(
            f"[{section}] kind = {kind!r} is not a known channel kind",
            path=path,
            hint=f"use one of {list(CHANNEL_KINDS)}",
        )
    counts = sens = unit = None
    if kind == "encoder":
        counts = s.number("counts_per_rev", required=True)
    elif kind == "accelerometer":
        sens = s.number("sensitivity_v_per_g", required=True)
    else:
        unit = s.string("unit", required=True)
        if not normalize_unit(unit).known:
            raise ConfigError(
                f"[{section}] unit = {unit!r} is not a unit vibelab can convert to SI",
                path=path,
                hint="use an SI unit such as 'rad/s', 'm', 'V', or 'rpm', 'mm', 'deg', 'g'",
            )
    return ChannelSpec(name=name, source=source, kind=kind, counts_per_rev=counts,
                       sensitivity_v_per_g=sens, unit=unit)


def parse_rig(text: str, path: str | os.PathLike | None = None) -> Rig:
    """Parse the text of a ``rig.toml`` (see :func:`load_rig`).

    Parameters
    ----------
    text : str
        The TOML text.
    path : str or os.PathLike, optional
        Where the text came from: named in errors and kept as :attr:`Rig.path`.

    Returns
    -------
    Rig
        Every value in SI.

    Raises
    ------
    ConfigError
        Not TOML, an unknown section or key, a value out of range, a source mapped
        twice (the message names the key and the fix).
    """
    where = None if path is None else os.fspath(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}", path=where) from None
    known = {"rig", "motor", "driver", "screw", "daq", "channels"}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise ConfigError(
            f"unknown section(s) {unknown}", path=where, hint=f"sections are {sorted(known)}"
        )
    rig_table = _Section(where, "rig", doc.get("rig", {})).table
    name = rig_table.get("name", Path(where).stem if where else "rig")
    if not isinstance(name, str):
        raise ConfigError(f"[rig] name must be a string, got {name!r}", path=where)
    motor = _parse_spec(where, MotorSpec, doc["motor"]) if "motor" in doc else None
    driver = _parse_spec(where, DriverSpec, doc.get("driver", {}))
    screw = _parse_spec(where, ScrewSpec, doc["screw"]) if "screw" in doc else None
    daq = _parse_spec(where, DaqSpec, doc.get("daq", {}))
    chan_table = _Section(where, "channels", doc.get("channels", {})).table
    channels = {n: _parse_channel(where, n, t) for n, t in chan_table.items()}
    sources = [c.source for c in channels.values()]
    dup = sorted({s for s in sources if sources.count(s) > 1})
    if dup:
        raise ConfigError(
            f"source(s) {dup} are mapped by more than one channel",
            path=where,
            hint="each file channel maps to one canonical name",
        )
    return Rig(name=name, motor=motor, driver=driver, screw=screw, daq=daq,
               channels=channels, path=where)


def _read_toml_text(p: Path, what: str) -> str:
    """A TOML file's text (TOML is UTF-8 by definition); a file that is not UTF-8 (a rig
    saved as Latin-1 or UTF-16 by an editor) is a :class:`ConfigError` naming the byte."""
    try:
        # never blocks (a FIFO swapped in after the check opens at once), never reads
        # more than TOML_MAX_BYTES
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise ConfigError(f"the {what} is not a regular file", path=p,
                                  hint=f"give the {what} itself")
            with os.fdopen(fd, "rb", closefd=False) as fh:
                raw = fh.read(TOML_MAX_BYTES + 1)
        finally:
            os.close(fd)
    except OSError as exc:
        raise ConfigError(f"cannot read the {what} ({exc.strerror or exc})", path=p,
                          hint="check that you may read it") from None
    if len(raw) > TOML_MAX_BYTES:
        raise ConfigError(f"the {what} is larger than {TOML_MAX_BYTES} bytes", path=p,
                          hint=f"a {what} is a short text file; give the right one")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise ConfigError(
            f"the {what} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset "
            f"{exc.start}, line {line})", path=p,
            hint="save it as UTF-8, as TOML requires",
        ) from None


def load_rig(path: str | os.PathLike | Rig) -> Rig:
    """Read a ``rig.toml`` (docs/formats.md, *File contracts*); a :class:`Rig` passes through.

    Parameters
    ----------
    path : str, os.PathLike or Rig
        The ``rig.toml`` file (UTF-8 TOML), or a rig already made.

    Returns
    -------
    Rig

    Raises
    ------
    ConfigError
        Naming the file, the key and the fix (unknown kind, missing ``source``,
        a non-positive value, an unknown ``mounting`` ...).
    """
    if isinstance(path, Rig):
        return path
    p = Path(path)
    try:
        check_regular_file(p, "rig.toml", error=ConfigError, folder="directory")
    except ConfigError as exc:
        if exc.message == "file not found":
            raise ConfigError("rig file not found", path=p,
                              hint="give the path of a rig.toml") from None
        raise
    return parse_rig(_read_toml_text(p, "rig.toml"), p)


# --------------------------------------------------------------------------- runs.toml




def _resolved_run(base: Path, base_r: Path, file: str, label: str, where,
                  allow_outside: bool) -> Path:
    """Where a run's ``file`` leads (symbolic links followed), checked to be inside ``base``."""
    try:
        if "\0" in file:
            raise ValueError("embedded null character")
        resolved = (base / file).resolve()
    except (OSError, ValueError, RuntimeError) as exc:  # a symlink loop, a NUL ...
        raise ConfigError(f"{label} file {file!r} is not a usable path ({exc})",
                          path=where, hint="give the path of the run's file") from None
    if not allow_outside and not resolved.is_relative_to(base_r):
        raise ConfigError(
            f"{label} file {file!r} leads outside the campaign folder (to {resolved})",
            path=where, hint="move the file into the campaign folder, or pass "
            "--allow-outside to read it where it is")
    return resolved


def parse_runs(text: str, path: str | os.PathLike | None = None, *,
               allow_outside: bool = False) -> Campaign:
    """Parse the text of a ``runs.toml`` (see :func:`load_runs`).

    Parameters
    ----------
    text : str
        The TOML text.
    path : str or os.PathLike, optional
        Where the text came from: named in errors; run files and ``rig`` are
        resolved against its folder (the current folder without it).
    allow_outside : bool
        Accept run files that lead outside that folder (``../x``, an absolute path,
        a symbolic link to elsewhere); refused by default.

    Returns
    -------
    Campaign

    Raises
    ------
    ConfigError
        Not TOML, no ``[[runs]]``, a run without ``file``/``experiment``/``system``,
        an unknown experiment or system, a file listed twice (however it is spelt:
        ``x.tdms``, ``./x.tdms``, its absolute path or a link to it), a file that leads
        outside the folder (unless ``allow_outside``).
    """
    where = None if path is None else os.fspath(path)
    base = Path(where).parent if where else Path(".")
    try:
        base_r = base.resolve()
    except (OSError, RuntimeError) as exc:
        raise ConfigError(f"cannot resolve the campaign folder ({exc})", path=where) from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}", path=where) from None
    entries = doc.get("runs")
    if not isinstance(entries, list) or not entries:
        raise ConfigError(
            "no [[runs]] entries", path=where, hint="list each run as a [[runs]] table"
        )
    rig = doc.get("rig")
    if rig is not None and not isinstance(rig, str):
        raise ConfigError(f"rig must be a path string, got {rig!r}", path=where)
    runs = []
    seen = {}
    for i, entry in enumerate(entries):
        label = f"[[runs]] #{i + 1}"
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{label} must be a table", path=where)
        for key in ("file", "experiment", "system"):
            if key not in entry:
                raise ConfigError(f"{label} has no `{key}`", path=where,
                                  hint=f"add `{key} = \"...\"`")
            if not isinstance(entry[key], str):
                raise ConfigError(f"{label} {key} must be a string, got {entry[key]!r}",
                                  path=where)
        if entry["experiment"] not in EXPERIMENTS:
            raise ConfigError(
                f"{label} experiment = {entry['experiment']!r} is not a known experiment",
                path=where,
                hint=f"use one of {list(EXPERIMENTS)}",
            )
        if entry["system"] not in SYSTEMS:
            raise ConfigError(
                f"{label} system = {entry['system']!r} is not 'motor' or 'drive'", path=where
            )
        params = entry.get("params", {})
        if not isinstance(params, Mapping):
            raise ConfigError(f"{label} params must be a table ([runs.params])", path=where)
        resolved = _resolved_run(base, base_r, entry["file"], label, where, allow_outside)
        if resolved in seen:
            n, first = seen[resolved]
            also = "" if first == entry["file"] else f" (as {first!r})"
            raise ConfigError(
                f"{label} file {entry['file']!r} is listed already as run #{n}{also}",
                path=where, hint="list each run file once",
            )
        seen[resolved] = (i + 1, entry["file"])
        extra = {k: v for k, v in entry.items()
                 if k not in ("file", "experiment", "system", "params")}
        runs.append(RunSpec(
            file=entry["file"],
            experiment=entry["experiment"],
            system=entry["system"],
            params=MappingProxyType(dict(params)),
            path=str(base / entry["file"]),
            index=i,
            extra=MappingProxyType(extra),
        ))
    rig_path = str(base / rig) if rig else None
    return Campaign(runs=tuple(runs), path=where, rig=rig_path)


def load_runs(path: str | os.PathLike, *, allow_outside: bool = False) -> Campaign:
    """Read a ``runs.toml`` (docs/formats.md, *File contracts*).

    A folder is taken to hold a ``runs.toml``. Files are resolved against the
    manifest's folder but not opened: a missing file is one failed run for the
    pipeline, not a bad manifest. A file must lead inside that folder (after
    following symbolic links), and each file is listed once, however it is spelt.

    Parameters
    ----------
    path : str or os.PathLike
        The ``runs.toml`` file, or the folder that holds it.
    allow_outside : bool
        Accept run files that lead outside the manifest's folder.

    Returns
    -------
    Campaign

    Raises
    ------
    ConfigError
        The manifest is missing, not UTF-8, or not valid (see :func:`parse_runs`).
    """
    p = Path(path)
    if p.is_dir():
        p = p / "runs.toml"
    try:
        check_regular_file(p, "runs.toml", error=ConfigError, folder="directory")
    except ConfigError as exc:
        if exc.message == "file not found":
            raise ConfigError("runs manifest not found", path=p,
                              hint="give a runs.toml or the folder that holds one; "
                                   "draft one from the files with: vibelab manifest "
                                   f"{p.parent}") from None
        raise
    return parse_runs(_read_toml_text(p, "runs.toml"), p, allow_outside=allow_outside)


# --------------------------------------------------------------------------- the thesis rig
#: The bench of Cloutier (2014), Tables 4-1 to 4-5, in rig.toml form. Values the thesis
#: does not give are marked "assumed" with their source.
THESIS_RIG_TOML = """\
# The feed-drive bench of J. Cloutier, "Simulation and Control of a Ball Screw System
# Actuated by a Stepper Motor with Feedback", University of Guelph, 2014 (Tables 4-1 to 4-5).
# Values marked "assumed" are not in the thesis; their source is given.
# Sources are bare channel names, so they match in whichever TDMS group the logger put them
# ("Dev1/ai0" also matches a channel whose NI_ChannelName property is Dev1/ai0).
[rig]
name = "Cloutier 2014 FDS bench"

[motor]                       # NEMA 23, Table 4-3
steps_per_rev = 200
rated_current_a = 3.0
resistance_ohm = 1.7
inductance_h = 7.0e-3         # datasheet 7.0 mH (Table 3-1's 1.6 uH is a typo)
holding_torque_nm = 2.6975    # 382 oz-in, two phases at rated current
supply_voltage_v = 24.0       # assumed: a common TB6560 board supply (abs. max 40 V)
rotor_inertia_kg_m2 = 4.8e-5  # assumed: 480 g cm^2, typical 382 oz-in NEMA 23 datasheets
# rotor bearings, assumed: two 608-2Z deep groove ball bearings (d_m 15 mm, C0 1.37 kN),
# 2.5 N radial (half a 0.5 kg rotor) and a 20 N wave-spring preload each, grease base oil
# 70 mm^2/s. SKF model (Rolling bearings 2018, Friction): rolling moment M_rr ~ w^0.6,
# fitted T_c + B w over 10-100 rad/s, plus 0.5 mu P d (mu 0.0015) for the load part
# (vibelab.mechanics.bearing). No iron/eddy loss (not known for this motor). The thesis's
# Cm = .01 (Appendix code, for its 1.5e-3 kg m^2 rotor) and Table 3-1's 1e-3 are not used.
damping_nm_s_per_rad = 2.1e-5
coulomb_friction_nm = 1.2e-3
detent_torque_nm = 0.135      # assumed: 5 % of the holding torque (Zribi & Chiasson 1991: 5-10 %)

[driver]                      # TB6560 board
microsteps = 1
standstill_current_fraction = 1.0

[screw]                       # MSC ball screw, Table 4-1
lead_m = 0.020
diameter_m = 0.020
length_m = 1.220
mounting = "fixed-supported"  # assumed: thrust bearing at the motor end, support at the far end
root_diameter_m = 0.0175      # assumed: THK BNK2020 minor diameter (THK catalogue)
carriage_mass_kg = 1.5        # assumed: wooden carriage + nut + linear bearings
coupling_inertia_kg_m2 = 5.0e-6                  # assumed: small jaw/bellows coupling
coupling_torsional_stiffness_nm_per_rad = 1000.0  # assumed: catalogue order for the size
nut_axial_stiffness_n_per_m = 1.5e8               # assumed: 150 N/um, small ball nut
bearing_axial_stiffness_n_per_m = 2.0e8           # assumed: angular-contact pair
nut_efficiency = 0.9          # assumed: typical ball nut

[daq]                         # NI USB-6341
rate_hz = 1000.0

[channels.motor_angle]
source = "Motor Encoder"
kind = "encoder"
counts_per_rev = 2400         # 600 PPR, X4 (Table 4-5)

[channels.screw_angle]
source = "Screw Encoder"
kind = "encoder"
counts_per_rev = 2400

[channels.accel_bearing_y]
source = "Dev1/ai0"
kind = "accelerometer"
sensitivity_v_per_g = 0.00977 # Dytran 3225F1, Table 4-4

[channels.command_velocity]
source = "Velocity Setpoint"
kind = "direct"
unit = "rad/s"
"""


def thesis_rig() -> Rig:
    """The thesis bench (:data:`THESIS_RIG_TOML`) as a :class:`Rig`."""
    return parse_rig(THESIS_RIG_TOML, None)


# --------------------------------------------------------------------------- writing
def toml_value(v) -> str:
    """A Python value as a TOML value: bool, int, finite float, str, list/tuple, mapping.

    Parameters
    ----------
    v : bool, int, float, str, list, tuple or mapping
        The value; lists and mappings of these, nested (a mapping becomes an inline
        table).

    Returns
    -------
    str
        TOML text that :mod:`tomllib` reads back as ``v`` (tuples as lists).

    Raises
    ------
    ParameterError
        For a non-finite float or a type TOML has no literal for.
    """
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ParameterError(f"cannot write {v!r} to TOML",
                                 hint="write a finite number, or leave the key out")
        return repr(v)
    if isinstance(v, str):
        # a TOML basic string: json's escapes of quote, backslash and control characters
        # are TOML's; DEL is the one control character json leaves as it is
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, list | tuple):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise ParameterError(f"cannot write {v!r} to TOML",
                         hint="give a bool, number, string, list or mapping")


def toml_key(k) -> str:
    """A TOML key: bare when it can be, quoted otherwise.

    Parameters
    ----------
    k : object
        The key; written as ``str(k)``.

    Returns
    -------
    str
    """
    k = str(k)
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else toml_value(k)


def runs_toml_text(entries, rig_file: str | None = None, header: str | None = None) -> str:
    """The text of a ``runs.toml`` that :func:`parse_runs` reads back.

    Parameters
    ----------
    entries : iterable of mapping
        One per run, in manifest order: ``file``, ``experiment``, ``system`` and
        ``params`` (a mapping of parameter name to a bool, int, float, str or a list of
        them; SI, the unit in the name); other keys are not written.
    rig_file : str, optional
        The ``rig = "..."`` line: path of the campaign's rig.toml, relative to the
        manifest's folder.
    header : str, optional
        A first comment line (it must start with ``#``).

    Returns
    -------
    str
    """
    lines = [] if header is None else [header, ""]
    if rig_file:
        lines += [f"rig = {toml_value(rig_file)}", ""]
    for e in entries:
        lines += ["[[runs]]", f"file = {toml_value(e['file'])}",
                  f"experiment = {toml_value(e['experiment'])}",
                  f"system = {toml_value(e['system'])}", "[runs.params]"]
        lines += [f"{k} = {toml_value(v)}" for k, v in e["params"].items()]
        lines.append("")
    return "\n".join(lines)


def rig_toml_text(rig: Rig) -> str | None:
    """The ``rig.toml`` text a rig was read from, or None when there is none.

    The file's own text when the rig was loaded from one (comments and all), the
    built-in :data:`THESIS_RIG_TOML` for :func:`thesis_rig`, None for a rig built in code.

    Parameters
    ----------
    rig : Rig
        The rig.

    Returns
    -------
    str or None
    """
    if rig.path is not None:
        return Path(rig.path).read_text(encoding="utf-8")
    if rig == thesis_rig():
        return THESIS_RIG_TOML
    return None
