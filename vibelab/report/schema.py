"""The shape of ``results.json`` and ``details.json`` as the report reads them.

Both files can be edited by hand (or damaged); the report checks every value it uses
against the schema below before formatting anything, so a wrong type is one line naming
the file and the key (``results.json: key systems.motor.dead_zone.counts: expected a
number or null, found a list``) instead of an ``AttributeError`` deep in the page.
Keys the schema does not name are allowed (newer writers add them) and a missing key is
an absent value; free-form values (a run's ``result`` and ``evidence``, a summary) are
only required to be JSON objects, and are formatted with a depth bound.

The schema is a tree of small spec objects; checking walks the schema, not the data, so
its depth is bounded by the schema whatever the file holds.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping

from ..errors import FileFormatError

__all__ = ["RESULTS_SCHEMA", "DETAILS_SCHEMA", "check_document"]


class _Spec:
    """One node of the schema: ``describe()`` for the message, ``check()`` raises."""

    nullable = False

    def describe(self) -> str:  # pragma: no cover - every spec defines it
        raise NotImplementedError

    def ok(self, value) -> bool:  # pragma: no cover - every spec defines it
        raise NotImplementedError

    def children(self, value, where):
        return ()


class _Scalar(_Spec):
    def __init__(self, kind: str, nullable: bool = True):
        self.kind, self.nullable = kind, nullable

    def describe(self) -> str:
        text = {"str": "a string", "num": "a number", "int": "a whole number",
                "bool": "true or false", "any": "any value", "obj": "an object"}[self.kind]
        return text + (" or null" if self.nullable and self.kind != "any" else "")

    def ok(self, value) -> bool:
        if value is None:
            return self.nullable or self.kind == "any"
        if self.kind == "any":
            return True
        if self.kind == "str":
            return isinstance(value, str)
        if self.kind == "bool":
            return isinstance(value, bool)
        if self.kind == "obj":
            return isinstance(value, Mapping)
        if isinstance(value, bool) or not isinstance(value, int | float):
            return False
        if self.kind == "int":
            return isinstance(value, int) or (math.isfinite(value) and value == int(value))
        return True


class _List(_Spec):
    def __init__(self, item: _Spec, nullable: bool = True, length: int | None = None):
        self.item, self.nullable, self.length = item, nullable, length

    def describe(self) -> str:
        n = f"{self.length} " if self.length else ""
        return f"a list of {n}{_plural(self.item)}" + (" or null" if self.nullable else "")

    def ok(self, value) -> bool:
        if value is None:
            return self.nullable
        return isinstance(value, list) and (self.length is None or len(value) == self.length)

    def children(self, value, where):
        return () if value is None else (
            (f"{where}[{i}]", v, self.item) for i, v in enumerate(value))


class _Map(_Spec):
    """An object whose keys are names (systems, figures) and values all one spec."""

    def __init__(self, value: _Spec, nullable: bool = True):
        self.value, self.nullable = value, nullable

    def describe(self) -> str:
        return f"an object of {_plural(self.value)}" + (" or null" if self.nullable else "")

    def ok(self, value) -> bool:
        return isinstance(value, Mapping) or (value is None and self.nullable)

    def children(self, value, where):
        return () if value is None else (
            (_join(where, k), v, self.value) for k, v in value.items())


class _Obj(_Spec):
    """An object with known keys (each optional; other keys are allowed)."""

    def __init__(self, fields: Mapping[str, _Spec], nullable: bool = True):
        self.fields, self.nullable = dict(fields), nullable

    def describe(self) -> str:
        return "an object" + (" or null" if self.nullable else "")

    def ok(self, value) -> bool:
        return isinstance(value, Mapping) or (value is None and self.nullable)

    def children(self, value, where):
        return () if value is None else (
            (_join(where, k), value[k], spec) for k, spec in self.fields.items() if k in value)


class _OneOf(_Spec):
    def __init__(self, *options: _Spec):
        self.options = options
        self.nullable = any(o.nullable for o in options)

    def describe(self) -> str:
        return " or ".join(o.describe().removesuffix(" or null") for o in self.options) + (
            " or null" if self.nullable else "")

    def _pick(self, value):
        return next((o for o in self.options if o.ok(value)), None)

    def ok(self, value) -> bool:
        return self._pick(value) is not None

    def children(self, value, where):
        option = self._pick(value)
        return () if option is None else option.children(value, where)


def _plural(spec: _Spec) -> str:
    text = spec.describe().removesuffix(" or null")
    return {"a string": "strings", "a number": "numbers", "an object": "objects",
            "true or false": "booleans", "a whole number": "whole numbers"}.get(text, text)


def _join(where: str, key) -> str:
    text = str(key)
    if not text.isidentifier():
        text = json.dumps(text, ensure_ascii=True)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{where}.{text}" if where else text


def _type_name(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, Mapping):
        return "an object"
    return type(value).__name__


STR, NUM, INT, BOOL, ANY, OBJ = (_Scalar(k) for k in ("str", "num", "int", "bool", "any",
                                                      "obj"))
_STR_LIST = _List(STR)

_DEAD_ZONE = _OneOf(NUM, _Obj({"counts": NUM, "velocity_rad_s": NUM, "criterion": STR,
                               "evidence": _Obj({"velocities_rad_s": _List(NUM),
                                                 "perfect": _List(_Scalar("bool")),
                                                 "raised_out_of_band_rad_s": ANY})}))

_PPF_CHECK = _Obj({
    "verified": BOOL,
    "motions": _List(_Obj({"name": STR, "held": BOOL, "min_margin_steps": NUM},
                          nullable=False)),
    "limits": _Obj({"omega_max_rad_s": NUM, "alpha_rate": NUM}),
    "twin": STR, "twin_file": STR, "reason": STR,
})

_SYSTEM = _Obj({
    "stall_velocity_rad_s": NUM, "practical_max_velocity_rad_s": NUM,
    "max_jump_curve": _List(_Obj({"initial_velocity_rad_s": NUM,
                                  "max_survived_jump_rad_s": NUM,
                                  "min_stalled_jump_rad_s": NUM}, nullable=False)),
    "acceleration_rad_s2": NUM, "dead_zone": _DEAD_ZONE,
    "avoid_bands_rad_s": _List(_List(NUM, nullable=False, length=2)),
    "best_controller": OBJ, "ppf_file": STR, "ppf_check": _PPF_CHECK,
})

#: What the report reads of ``results.json``.
RESULTS_SCHEMA = _Obj({
    "vibelab_version": STR, "created": STR,
    "rig": _Obj({"name": STR, "path": STR, "sha256": STR}),
    "runs": _List(_Obj({"file": STR, "experiment": STR, "system": STR, "status": STR,
                        "error": STR, "result": OBJ, "elapsed_s": NUM}, nullable=False)),
    "systems": _Map(_SYSTEM),
    "next_runs": _List(_Obj({"file": STR, "experiment": STR, "system": STR, "params": OBJ,
                             "why": STR}, nullable=False)),
}, nullable=False)

#: What the report reads of ``details.json``.
DETAILS_SCHEMA = _Obj({
    "created": STR,
    "cache": _Obj({"hits": INT, "analysed": INT}),
    "execution": _Obj({"scheduler": STR, "jobs": INT, "analyser": STR}),
    "experiments": _STR_LIST,
    "runs": _List(_Obj({"file": STR, "status": STR, "figure": STR, "warnings": _STR_LIST,
                        "history": _STR_LIST, "evidence": OBJ}, nullable=False)),
    "systems": _Map(_Obj({
        "summary": OBJ, "figures": _Map(STR), "error": STR, "figure_error": STR,
        "ppf": _Obj({"toml": STR, "header": STR}),
    })),
    "system_errors": _Map(STR),
    "provenance": _Obj({
        "python": STR, "numpy": STR, "scipy": STR, "vibelab_version": STR,
        "manifest": _Obj({"path": STR, "sha256": STR}),
        "rig": _Obj({"name": STR, "path": STR, "sha256": STR}),
        "files": _List(_Obj({"file": STR, "sha256": STR, "size_bytes": INT},
                            nullable=False)),
    }),
}, nullable=False)


def check_document(doc, schema, path) -> None:
    """Check a parsed JSON document against a schema; the first mismatch is an error.

    Parameters
    ----------
    doc : object
        The parsed file (``json.loads``).
    schema : object
        :data:`RESULTS_SCHEMA` or :data:`DETAILS_SCHEMA`.
    path : str or os.PathLike
        The file, for the message.

    Raises
    ------
    FileFormatError
        A value the report uses has the wrong type: the message names the file and the
        key (``runs[3].result``) and what was expected.
    """
    stack = [("", doc, schema)]
    while stack:
        where, value, spec = stack.pop()
        if not spec.ok(value):
            raise FileFormatError(
                f"key {where or '(top level)'}: expected {spec.describe()}, found "
                f"{_type_name(value)}", path=path,
                hint="rerun vibelab identify to rewrite it")
        stack.extend(reversed(list(spec.children(value, where))))
