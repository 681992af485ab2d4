"""How the report writes values: escaped text, numbers to 4 significant digits, labels
with units, and every structured value as a table or a sentence (never ``k = v;``)."""

from __future__ import annotations

import html
import math
from collections.abc import Mapping

#: Unit suffixes of vibelab's keys (longest first) and how the report writes them.
UNITS = {"_rad_s_per_step": "rad/s per step", "_rad_s2": "rad/s²", "_rad_s": "rad/s",
         "_rad": "rad", "_hz": "Hz", "_percent": "%", "_kg_m2": "kg m²",
         "_nm_s_per_rad": "N m s/rad", "_nm": "N m", "_steps": "steps", "_bytes": "bytes",
         "_s": "s", "_m": "m"}

#: Most rows of a list of objects shown as a table; most items of a list shown inline.
MAX_ROWS, MAX_ITEMS, MAX_DEPTH = 200, 12, 3


def e(text) -> str:
    """``text`` escaped for HTML (quotes too)."""
    return html.escape(str(text), quote=True)


def unit_of(key: str) -> tuple[str, str]:
    """``practical_max_velocity_rad_s`` -> (``practical max velocity``, ``rad/s``)."""
    for suffix, unit in sorted(UNITS.items(), key=lambda kv: -len(kv[0])):
        if key.endswith(suffix) and len(key) > len(suffix):
            return key[: -len(suffix)].replace("_", " "), unit
    return key.replace("_", " "), ""


def label(key) -> str:
    """``practical_max_velocity_rad_s`` -> ``practical max velocity [rad/s]``."""
    name, unit = unit_of(str(key))
    return f"{name} [{unit}]" if unit else name


def num(value) -> str:
    """A scalar as escaped text: numbers to 4 significant digits, None as a dash."""
    if value is None:
        return "&ndash;"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return e(value)
    if isinstance(value, float):
        return e(f"{value:.4g}") if math.isfinite(value) else e(value)
    return e(value)


def with_unit(value, unit: str) -> str:
    """``12.5 rad/s``; a dash alone when there is no value."""
    if value is None or isinstance(value, Mapping | list):
        return value_html(value)
    return f"{num(value)}&nbsp;{e(unit)}" if unit else num(value)


def is_range(value) -> bool:
    return (isinstance(value, list | tuple) and len(value) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value))


def ranges(value, unit: str = "") -> str:
    """``[[0, 0.93], [6.9, 11.2]]`` -> ``0–0.93, 6.9–11.2 rad/s``; ``none`` when empty."""
    if not value:
        return "none"
    if not isinstance(value, list | tuple) or not all(is_range(v) for v in value):
        return value_html(value)
    text = ", ".join(f"<span class='nw'>{num(a)}&ndash;{num(b)}</span>" for a, b in value)
    return f"{text}&nbsp;{e(unit)}" if unit else text


def _scalar(value) -> bool:
    return value is None or isinstance(value, bool | int | float | str)


def value_html(value, depth: int = 0, key: str = "") -> str:
    """Any JSON value as HTML: a scalar as text, a list of scalars as a short list, a list
    of ranges as ranges, a list of objects as a table, an object as a two-column table;
    nested deeper than :data:`MAX_DEPTH` as a count."""
    if _scalar(value):
        return num(value)
    if isinstance(value, list | tuple):
        if not value:
            return "none"
        if all(is_range(v) for v in value):
            return ranges(value, unit_of(key)[1] if key else "")
        if all(_scalar(v) for v in value):
            shown = ", ".join(num(v) for v in value[:MAX_ITEMS])
            more = f", &hellip; ({len(value) - MAX_ITEMS} more)" if len(value) > MAX_ITEMS else ""
            return shown + more
        if depth >= MAX_DEPTH:
            return e(f"({len(value)} items)")
        if all(isinstance(v, Mapping) for v in value):
            return records_table(value, depth + 1)
        return "<ol class='compact'>" + "".join(
            f"<li>{value_html(v, depth + 1)}</li>" for v in value[:MAX_ROWS]) + "</ol>"
    if isinstance(value, Mapping):
        if not value:
            return "none"
        if depth >= MAX_DEPTH:
            return e(f"({len(value)} values)")
        return kv_table([(label(k), value_html(v, depth + 1, str(k)))
                         for k, v in value.items()], head=None, cls="inner")
    return e(value)


def kv_table(rows, head=("quantity", "value"), cls: str = "") -> str:
    """A two-column table of (escaped label, HTML value) rows."""
    body = "".join(f"<tr><th>{e(k)}</th><td class='num'>{v}</td></tr>" for k, v in rows)
    thead = (f"<thead><tr><th>{e(head[0])}</th><th>{e(head[1])}</th></tr></thead>"
             if head else "")
    return (f"<table class='kv {cls}'><colgroup><col style='width:32%'><col></colgroup>"
            f"{thead}<tbody>{body}</tbody></table>")


def table(header, rows, widths=None, cls: str = "", row_classes=None) -> str:
    """A table of escaped headers and HTML cells (``row_classes``: a class per row)."""
    cols = "".join(f"<col style='width:{w}'>" if w else "<col>" for w in widths or [])
    head = "".join(f"<th>{e(h)}</th>" for h in header)
    row_classes = row_classes or [""] * len(rows)
    body = "".join(
        (f"<tr class='{c}'>" if c else "<tr>") + "".join(f"<td>{x}</td>" for x in row)
        + "</tr>" for row, c in zip(rows, row_classes, strict=False))
    return (f"<table class='{cls}'>{f'<colgroup>{cols}</colgroup>' if cols else ''}"
            f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")


def records_table(records, depth: int = 0, keys=None, marked=None) -> str:
    """A list of objects as one table, a column per key (first-seen order); the row
    whose index is ``marked`` gets the class ``best``; a list that is not all objects
    is formatted as any other value."""
    if not isinstance(records, list | tuple) or not all(isinstance(r, Mapping)
                                                        for r in records):
        return value_html(records, depth) if depth < MAX_DEPTH else e("(a list)")
    if keys is None:
        keys = []
        for r in records[:MAX_ROWS]:
            keys += [k for k in r if k not in keys]
    rows = [[value_html(r.get(k), depth + 1, str(k)) for k in keys] for r in records[:MAX_ROWS]]
    classes = ["best" if i == marked else "" for i in range(len(rows))]
    more = (f"<p class='note'>{len(records) - MAX_ROWS} more rows not shown</p>"
            if len(records) > MAX_ROWS else "")
    return table([label(k) for k in keys], rows, cls="records", row_classes=classes) + more


def params_sentence(params) -> str:
    """``{"omega_max_rad_s": 45}`` -> ``omega max 45 rad/s``, comma-separated."""
    if not isinstance(params, Mapping) or not params:
        return ""
    parts = []
    for k, v in params.items():
        name, unit = unit_of(str(k))
        parts.append(f"{e(name)} {with_unit(v, unit) if _scalar(v) else value_html(v, 1)}")
    return ", ".join(parts)


def series_table(rows) -> str:
    """A table read left to right: ``rows`` of (escaped label, [HTML cells]), the label
    in the first column (short series, such as a curve's points, stay one screen wide)."""
    width = max((len(cells) for _, cells in rows), default=0)
    body = "".join(
        f"<tr><th>{e(name)}</th>" + "".join(f"<td>{c}</td>" for c in cells)
        + "<td></td>" * (width - len(cells)) + "</tr>" for name, cells in rows)
    return (f"<table class='series'><colgroup><col style='width:22%'></colgroup>"
            f"<tbody>{body}</tbody></table>")
