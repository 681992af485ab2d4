"""The HTML report's page: reading ``vibelab identify``'s output and rendering it.

See :mod:`vibelab.report` for what the page holds. Figures are inlined as base64 PNG;
all text is escaped.
"""

from __future__ import annotations

import base64
import html
import json
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path

from ..errors import FileFormatError, ParameterError
from ..io.output import protecting, write_text

__all__ = ["load_output", "render_report", "write_report", "SECTION_IDS"]

#: ``id`` of the fixed sections, in page order (experiments come between them as
#: ``exp-<experiment>``).
SECTION_IDS = ("summary", "experiments", "failed", "provenance", "history")

_CSS = """
*{box-sizing:border-box}
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0 auto;
max-width:1200px;padding:0 16px 48px;color:#1d232a;background:#fff}
h1{font-size:1.6em;margin:.8em 0 .2em}h2{border-bottom:2px solid #d0d7de;padding-bottom:.2em;
margin-top:1.6em}h3{margin-bottom:.3em}
table{border-collapse:collapse;width:100%;table-layout:fixed;margin:.4em 0 1em}
th,td{border:1px solid #d0d7de;padding:3px 6px;text-align:left;vertical-align:top;
overflow-wrap:anywhere;word-break:break-word}
th{background:#f3f5f7}
td.num{font-variant-numeric:tabular-nums}
code,.mono{font-family:ui-monospace,SFMono-Regular,Menlo,Consolas,monospace;font-size:.92em;
overflow-wrap:anywhere;word-break:break-all}
.ok{color:#1a7f37;font-weight:600}.failed{color:#cf222e;font-weight:600}
.grid{display:flex;flex-wrap:wrap;gap:12px}
figure{margin:0;flex:1 1 360px;max-width:100%;min-width:0}
figure img{display:block;max-width:100%;height:auto;border:1px solid #d0d7de}
figcaption{font-size:.85em;color:#57606a;overflow-wrap:anywhere}
.system{border:1px solid #d0d7de;border-radius:6px;padding:4px 14px 10px;margin:12px 0}
nav ul{display:flex;flex-wrap:wrap;gap:4px 16px;list-style:none;padding:0}
.note{color:#57606a}
details{margin:2px 0}summary{cursor:pointer;overflow-wrap:anywhere}
ol{padding-left:1.6em}li{overflow-wrap:anywhere}
"""


# --------------------------------------------------------------------------- reading
def load_output(out) -> dict:
    """Read what ``vibelab identify`` wrote into ``out``.

    Parameters
    ----------
    out : str or os.PathLike
        The output folder.

    Returns
    -------
    dict
        ``results``, ``details`` (empty when ``details.json`` is absent), ``ppf``
        (``{system: parsed TOML}``) and ``out`` (the folder as a Path).

    Raises
    ------
    ParameterError
        ``out`` is not a folder or holds no ``results.json``.
    FileFormatError
        ``results.json``/``details.json`` is not JSON, or a PPF file is not TOML.
    """
    out = Path(out)
    results_path = out / "results.json"
    if not out.is_dir() or not results_path.is_file():
        raise ParameterError(
            "holds no results.json", path=out,
            hint="give the --out folder of a `vibelab identify` run",
        )
    results = _json(results_path)
    details_path = out / "details.json"
    details = _json(details_path) if details_path.is_file() else {}
    ppf = {}
    for system, entry in (results.get("systems") or {}).items():
        name = (entry or {}).get("ppf_file")
        if name:
            path = out / name
            try:
                ppf[system] = tomllib.loads(path.read_text(encoding="utf-8"))
            except FileNotFoundError:
                ppf[system] = None
            except tomllib.TOMLDecodeError as exc:
                raise FileFormatError(f"not valid TOML: {exc}", path=path,
                                      hint="rerun vibelab identify to rewrite it") from None
    return {"results": results, "details": details, "ppf": ppf, "out": out}


def _json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except ValueError as exc:
        raise FileFormatError(f"not valid JSON: {exc}", path=path,
                              hint="rerun vibelab identify to rewrite it") from None


# --------------------------------------------------------------------------- formatting
def _e(text) -> str:
    return html.escape(str(text), quote=True)


def _fmt(value, depth: int = 0) -> str:
    """A value as escaped HTML text: numbers to 4 significant digits, lists shortened."""
    if value is None:
        return "&ndash;"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return _e(value)
    if isinstance(value, float):
        return _e(f"{value:.4g}") if math.isfinite(value) else _e(value)
    if isinstance(value, str):
        return _e(value)
    if isinstance(value, Mapping):
        if depth >= 2:
            return _e(f"{{{len(value)} items}}")
        return "; ".join(f"{_e(k)} = {_fmt(v, depth + 1)}" for k, v in value.items())
    if isinstance(value, list | tuple):
        if depth >= 3:
            return _e(f"[{len(value)} items]")
        shown = [_fmt(v, depth + 1) for v in value[:12]]
        more = f", &hellip; ({len(value) - 12} more)" if len(value) > 12 else ""
        return "[" + ", ".join(shown) + more + "]"
    return _e(value)


def _kv_table(rows, head=("quantity", "value")) -> str:
    body = "".join(f"<tr><th>{_e(k)}</th><td class='num'>{v}</td></tr>" for k, v in rows)
    return (f"<table><colgroup><col style='width:32%'><col></colgroup>"
            f"<thead><tr><th>{_e(head[0])}</th><th>{_e(head[1])}</th></tr></thead>"
            f"<tbody>{body}</tbody></table>")


def _table(header, rows, widths=None) -> str:
    cols = "".join(f"<col style='width:{w}'>" if w else "<col>" for w in widths or [])
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    return (f"<table>{f'<colgroup>{cols}</colgroup>' if cols else ''}<thead><tr>{head}</tr>"
            f"</thead><tbody>{body}</tbody></table>")


def _figure(out: Path, rel, caption: str) -> str:
    if not rel:
        return ""
    path = out / rel
    try:
        data = path.read_bytes()
    except OSError:
        return f"<p class='note'>figure {_e(rel)} is missing</p>"
    if path.suffix.lower() == ".svg":
        src = "data:image/svg+xml;base64," + base64.b64encode(data).decode("ascii")
    else:
        src = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
    return (f"<figure><img src='{src}' alt='{_e(caption)}'>"
            f"<figcaption>{_e(caption)}</figcaption></figure>")


def _status(status) -> str:
    cls = "ok" if status == "ok" else "failed"
    return f"<span class='{cls}'>{_e(status)}</span>"


#: Unit suffixes of vibelab's keys (longest first) and how the report writes them.
_UNITS = {"_rad_s_per_step": "rad/s per step", "_rad_s2": "rad/s²", "_rad_s": "rad/s",
          "_rad": "rad", "_hz": "Hz", "_percent": "%", "_kg_m2": "kg m²",
          "_nm_s_per_rad": "N m s/rad", "_nm": "N m", "_s": "s", "_m": "m"}


def _label(key: str) -> str:
    """``practical_max_velocity_rad_s`` -> ``practical max velocity [rad/s]``."""
    for suffix, unit in _UNITS.items():
        if key.endswith(suffix):
            return f"{key[: -len(suffix)].replace('_', ' ')} [{unit}]"
    return key.replace("_", " ")


# --------------------------------------------------------------------------- sections
def _summary(doc) -> str:
    results, details, out = doc["results"], doc["details"], doc["out"]
    dsys = details.get("systems") or {}
    parts = ["<section id='summary'><h2>Summary</h2>"]
    n_runs = len(results.get("runs") or [])
    n_failed = sum(r.get("status") != "ok" for r in results.get("runs") or [])
    cache = details.get("cache") or {}
    parts.append(
        f"<p>{n_runs} runs, {n_runs - n_failed} ok, "
        f"<span class='{'failed' if n_failed else 'ok'}'>{n_failed} failed</span>"
        + (f"; {_e(cache.get('hits'))} from the cache" if cache else "") + ".</p>")
    systems = results.get("systems") or {}
    if not systems:
        parts.append("<p class='note'>No system was summarised.</p>")
    for system, entry in systems.items():
        entry = entry or {}
        extra = dsys.get(system) or {}
        parts.append(f"<div class='system' id='system-{_e(system)}'><h3>System: "
                     f"{_e(system)}</h3>")
        if extra.get("error"):
            parts.append(f"<p class='failed'>The summary failed: {_e(extra['error'])}</p>")
        rows = [(_label(k), _fmt(entry.get(k))) for k in
                ("stall_velocity_rad_s", "practical_max_velocity_rad_s",
                 "acceleration_rad_s2", "dead_zone", "avoid_bands_rad_s")]
        rows.append(("best controller", _fmt(entry.get("best_controller"))))
        rows.append(("PPF file", _fmt(entry.get("ppf_file"))
                     + (f" and {_e(extra['ppf']['header'])}" if extra.get("ppf") else "")))
        check = entry.get("ppf_check")
        if isinstance(check, Mapping):
            said = check.get("summary") or ("held" if check.get("verified") else
                                            f"not verified: {check.get('reason')}")
            rows.append(("PPF check on the rig's twin",
                         f"<span class='{'ok' if check.get('verified') else 'failed'}'>"
                         f"{_e(said)}</span>"))
        parts.append(_kv_table(rows))
        ppf = doc["ppf"].get(system)
        if ppf:
            section = ppf.get("ppf", ppf)
            parts.append("<h4>PPF configuration</h4>")
            parts.append(_kv_table([(k, _fmt(v)) for k, v in section.items()
                                    if not isinstance(v, Mapping)], ("key", "value")))
        elif entry.get("ppf_file") is None:
            parts.append("<p class='note'>No PPF configuration: the runs did not give a "
                         "maximum velocity.</p>")
        curve = entry.get("max_jump_curve") or []
        if curve:
            parts.append("<h4>Acceleration: the max-jump curve</h4>")
            parts.append(_table(
                ["initial velocity [rad/s]", "largest survived jump [rad/s]",
                 "smallest stalled jump [rad/s]"],
                [[_fmt(p.get("initial_velocity_rad_s")), _fmt(p.get("max_survived_jump_rad_s")),
                  _fmt(p.get("min_stalled_jump_rad_s"))] for p in curve]))
        figs = extra.get("figures") or {}
        if figs:
            parts.append("<div class='grid'>" + "".join(
                _figure(out, rel, f"{system}: {name}") for name, rel in figs.items())
                + "</div>")
        summary = extra.get("summary") or {}
        more = [(k, v) for k, v in summary.items() if k not in entry]
        if more:
            parts.append("<details><summary>All summary values</summary>"
                         + _kv_table([(_label(k), _fmt(v)) for k, v in more]) + "</details>")
        parts.append("</div>")
    parts.append("</section>")
    return "".join(parts)


def _experiments(doc) -> str:
    results, details, out = doc["results"], doc["details"], doc["out"]
    runs = results.get("runs") or []
    druns = details.get("runs") or [{} for _ in runs]
    order = list(details.get("experiments") or [])
    order += [r.get("experiment") for r in runs if r.get("experiment") not in order]
    parts = ["<section id='experiments'><h2>Experiments</h2>"]
    present = [e for e in order if any(r.get("experiment") == e for r in runs)]
    parts.append("<nav><ul>" + "".join(f"<li><a href='#exp-{_e(e)}'>{_e(e)}</a></li>"
                                       for e in present) + "</ul></nav></section>")
    for experiment in present:
        members = [(r, d) for r, d in zip(runs, druns, strict=False)
                   if r.get("experiment") == experiment]
        parts.append(f"<section id='exp-{_e(experiment)}' class='experiment'>"
                     f"<h2>{_e(experiment)}</h2>")
        rows = []
        for r, d in members:
            res = r.get("result") or {}
            cells = "<br>".join(f"{_e(_label(k))}: {_fmt(v)}" for k, v in res.items()) \
                if res else _e(r.get("error") or "")
            warn = "<br>".join(_e(w) for w in (d.get("warnings") or []))
            rows.append([f"<code>{_e(r.get('file'))}</code>", _e(r.get("system")),
                         _status(r.get("status")), cells, warn or "&ndash;"])
        parts.append(_table(["file", "system", "status", "result", "warnings"], rows,
                            ["20%", "7%", "7%", "46%", "20%"]))
        figs = [_figure(out, d.get("figure"), f"{r.get('file')} ({r.get('system')})")
                for r, d in members if d.get("figure")]
        if figs:
            parts.append("<div class='grid'>" + "".join(figs) + "</div>")
        parts.append("</section>")
    return "".join(parts)


def _failed(doc) -> str:
    runs = doc["results"].get("runs") or []
    bad = [r for r in runs if r.get("status") != "ok"]
    errors = (doc["details"].get("system_errors") or {})
    parts = ["<section id='failed'><h2>Failed runs</h2>"]
    if not bad and not errors:
        parts.append("<p class='ok'>None: every run was analysed.</p>")
    if bad:
        parts.append(_table(["file", "experiment", "system", "error"],
                            [[f"<code>{_e(r.get('file'))}</code>", _e(r.get("experiment")),
                              _e(r.get("system")), _e(r.get("error"))] for r in bad],
                            ["22%", "14%", "8%", "56%"]))
    for system, err in errors.items():
        parts.append(f"<p class='failed'>Summary of {_e(system)} failed: {_e(err)}</p>")
    parts.append("</section>")
    return "".join(parts)


def _provenance(doc) -> str:
    results, details = doc["results"], doc["details"]
    prov = details.get("provenance") or {}
    rig = results.get("rig") or {}
    manifest = prov.get("manifest") or {}
    execution = details.get("execution") or {}
    cache = details.get("cache") or {}
    rows = [("vibelab version", _fmt(results.get("vibelab_version"))),
            ("created (UTC)", _fmt(results.get("created"))),
            ("rig", _fmt(rig.get("name")) + (f" (<code>{_e(rig.get('path'))}</code>)"
                                             if rig.get("path") else "")),
            ("rig SHA-256", f"<code>{_e(rig.get('sha256'))}</code>"),
            ("manifest", f"<code>{_e(manifest.get('path'))}</code>"),
            ("manifest SHA-256", f"<code>{_e(manifest.get('sha256'))}</code>"),
            ("Python, numpy, scipy", _fmt(", ".join(str(prov.get(k)) for k in
                                                   ("python", "numpy", "scipy")))),
            ("execution", _fmt(execution)),
            ("cache", _fmt(cache))]
    parts = ["<section id='provenance'><h2>Provenance</h2>", _kv_table(rows, ("item", "value"))]
    files = prov.get("files") or [{"file": r.get("file")} for r in results.get("runs") or []]
    parts.append(_table(["file", "SHA-256", "bytes"],
                        [[f"<code>{_e(f.get('file'))}</code>",
                          f"<code>{_e(f.get('sha256'))}</code>", _fmt(f.get("size_bytes"))]
                         for f in files], ["30%", "58%", "12%"]))
    parts.append("</section>")
    return "".join(parts)


def _history(doc) -> str:
    runs = doc["results"].get("runs") or []
    druns = doc["details"].get("runs") or []
    parts = ["<section id='history'><h2>Processing history</h2>"]
    if not druns:
        parts.append("<p class='note'>No details.json: the history was not recorded.</p>")
    for r, d in zip(runs, druns, strict=False):
        steps = "".join(f"<li>{_e(h)}</li>" for h in d.get("history") or [])
        parts.append(f"<details><summary><code>{_e(r.get('file'))}</code> "
                     f"{_status(r.get('status'))}</summary><ol>{steps}</ol></details>")
    parts.append("</section>")
    return "".join(parts)


# --------------------------------------------------------------------------- the page
def render_report(out) -> str:
    """The report of the identification written into ``out``, as one HTML page.

    Parameters
    ----------
    out : str or os.PathLike
        The output folder of ``vibelab identify`` (see :func:`load_output`).

    Returns
    -------
    str
        A self-contained HTML document (inline CSS, figures as data URIs, no scripts,
        no network access).
    """
    doc = load_output(out)
    manifest = ((doc["details"].get("provenance") or {}).get("manifest") or {}).get("path")
    title = "vibelab identification" + (f": {manifest}" if manifest else "")
    toc = "".join(f"<li><a href='#{s}'>{_e(s.capitalize())}</a></li>" for s in SECTION_IDS)
    body = "".join([_summary(doc), _experiments(doc), _failed(doc), _provenance(doc),
                    _history(doc)])
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        "<meta http-equiv='Content-Security-Policy' content=\"default-src 'none'; "
        "img-src data:; style-src 'unsafe-inline'\">"
        f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>"
        f"<h1>{_e(title)}</h1><p class='note'>vibelab "
        f"{_e(doc['results'].get('vibelab_version'))}, {_e(doc['results'].get('created'))}"
        f"</p><nav><ul>{toc}</ul></nav>{body}</body></html>\n"
    )


def write_report(out, html_path=None) -> Path:
    """Write :func:`render_report` of ``out`` to ``html_path`` (default ``out/report.html``).

    Parameters
    ----------
    out : str or os.PathLike
        The output folder of ``vibelab identify`` (see :func:`load_output`).
    html_path : str or os.PathLike, optional
        The HTML file to write; ``out/report.html`` when None.

    Returns
    -------
    pathlib.Path
        The file written (atomically, by :func:`vibelab.io.output.write_text`).

    Raises
    ------
    ParameterError
        ``html_path`` is a file of ``out`` other than ``report.html`` (the results, a
        PPF file or a figure the report is made from), or cannot be written.
    """
    out = Path(out)
    target = out / "report.html" if html_path is None else Path(html_path)
    page = render_report(out)
    # what identify wrote is the report's input: only the report itself may be replaced
    inputs = [p for p in out.rglob("*") if p.is_file() and p.name != "report.html"]
    with protecting(inputs):
        return write_text(target, page)
