"""The HTML report's page: reading ``vibelab identify``'s output and rendering it.

See :mod:`vibelab.report` for what the page holds. Figures are inlined as base64 PNG;
all text is escaped.
"""

from __future__ import annotations

import base64
import json
import tomllib
import warnings
from collections.abc import Mapping
from pathlib import Path

from .. import thesis_data
from ..errors import FileFormatError, ParameterError, VibelabError
from ..io import FileFormatWarning
from ..io.manifests import thesis_rig
from ..io.output import protecting, write_text
from ..io.safe_read import PNG_SIGNATURE, read_inside
from ..rig import SYSTEMS
from ._format import (
    e,
    is_range,
    kv_table,
    label,
    num,
    params_sentence,
    ranges,
    records_table,
    series_table,
    table,
    unit_of,
    value_html,
    with_unit,
)
from .schema import DETAILS_SCHEMA, RESULTS_SCHEMA, check_document

__all__ = ["load_output", "render_report", "write_report", "SECTION_IDS"]

#: ``id`` of the fixed sections, in page order (experiments come between them as
#: ``exp-<experiment>``).
SECTION_IDS = ("summary", "experiments", "failed", "provenance", "history")

_CSS = """
*{box-sizing:border-box}
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0 auto;
max-width:1200px;padding:0 16px 48px;color:#1d232a;background:#fff}
h1{font-size:1.45em;margin:.7em 0 .1em;overflow-wrap:anywhere}
h2{border-bottom:2px solid #d0d7de;padding-bottom:.2em;margin-top:1.5em}
h3{margin:.2em 0 .4em}h4{margin:.8em 0 .3em}
table{border-collapse:collapse;width:100%;table-layout:fixed;margin:.3em 0 .8em}
th,td{border:1px solid #d0d7de;padding:2px 6px;text-align:left;vertical-align:top;
overflow-wrap:anywhere;word-break:break-word}
th{background:#f3f5f7}
td.num,.records td{font-variant-numeric:tabular-nums}
table.inner{margin:0;font-size:.95em}table.inner th{background:#fafbfc;font-weight:500}
table.records{font-size:.88em;table-layout:auto}
table.records.runs{table-layout:fixed}
.warn-text{color:#9a6700;font-size:.9em}
tr.best td{background:#dafbe1;font-weight:600}
code,.mono{font-family:ui-monospace,SFMono-Regular,Menlo,Consolas,monospace;font-size:.92em;
overflow-wrap:anywhere;word-break:normal}
.ok{color:#1a7f37;font-weight:600}.failed{color:#cf222e;font-weight:600}
.warn{color:#9a6700;font-weight:600}
.grid{display:flex;flex-wrap:wrap;gap:12px}
figure{margin:0;flex:1 1 360px;max-width:100%;min-width:0}
figure img{display:block;max-width:100%;height:auto;border:1px solid #d0d7de}
figcaption{font-size:.85em;color:#57606a;overflow-wrap:anywhere}
.thumbs figure{flex:0 1 230px}
.lead+ul+.grid figure,.lead+.grid figure{flex:0 1 440px}
table.series td{text-align:right}
.nw{white-space:nowrap}
.thumbs figure:has(details[open]){flex:1 1 100%}
details.zoom>summary{list-style:none;cursor:zoom-in}
details.zoom>summary::-webkit-details-marker{display:none}
details.zoom[open]>summary{cursor:zoom-out}
.system{border:1px solid #d0d7de;border-radius:6px;padding:6px 14px 8px;margin:10px 0}
.headline{border-left:5px solid #0969da}
.cols{display:grid;grid-template-columns:minmax(0,5fr) minmax(0,7fr);gap:0 18px}
.cols table{margin-top:0}
code.key{font-size:.8em;color:#57606a}
.verdict{margin:.2em 0 .5em}
.lead{margin:.3em 0}
nav ul{display:flex;flex-wrap:wrap;gap:4px 16px;list-style:none;padding:0;margin:.4em 0}
.note,.foot{color:#57606a}.foot{font-size:.85em;margin:.1em 0 .4em}
details{margin:4px 0}summary{cursor:pointer;overflow-wrap:anywhere}
details.runs>summary{font-weight:600;padding:3px 0}
ol{padding-left:1.6em;margin:.2em 0}li{overflow-wrap:anywhere}
ol.compact{padding-left:1.2em}
@page{size:A4;margin:12mm 11mm}
@media print{
body{max-width:none;padding:0;font-size:9.5pt}
nav{display:none}
table.glance{font-size:.9em}
table.records{font-size:8pt}
#history,#provenance details{font-size:7pt}#history ol{padding-left:1.2em}
#history details{margin:0}
code.key{display:none}
h2{break-after:avoid;margin-top:1em}h3,h4{break-after:avoid}
figure,tr,.verdict,table.inner{break-inside:avoid}
.headline{break-inside:avoid}
details::details-content{content-visibility:visible;display:contents}
details>summary{list-style:none}
details.zoom>summary{cursor:default}
.thumbs figure{flex:0 1 30%}
figure img{max-height:120mm;width:auto}
a{color:inherit;text-decoration:none}
section.experiment,#failed,#provenance{break-before:auto}
}
"""


# --------------------------------------------------------------------------- pieces
def _figure(out: Path, rel, caption: str, *, thumb: bool = False) -> str:
    if not rel:
        return ""
    try:
        data = read_inside(out, rel, signature=PNG_SIGNATURE)
    except VibelabError as exc:
        if _missing(out, rel):
            return f"<p class='note'>figure {e(rel)} is missing</p>"
        warnings.warn(f"{exc}; the report leaves it out", FileFormatWarning, stacklevel=2)
        return f"<p class='note'>figure {e(rel)} was refused: {e(exc)}</p>"
    src = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
    img = f"<img src='{src}' alt='{e(caption)}'>"
    if thumb:  # the same image, full width when opened (no script, no copy)
        img = f"<details class='zoom'><summary>{img}</summary></details>"
    return f"<figure>{img}<figcaption>{e(caption)}</figcaption></figure>"


def _missing(out: Path, rel) -> bool:
    """True when ``rel`` is a plain relative name with nothing (not even a link) there."""
    if not isinstance(rel, str) or rel.startswith("/") or ".." in rel.split("/"):
        return False
    path = out / rel
    return not path.exists() and not path.is_symlink()


def _status(status) -> str:
    cls = "ok" if status == "ok" else "failed"
    return f"<span class='{cls}'>{e(status)}</span>"


def _fmt(value) -> str:
    """Any value as HTML (kept for the few callers that format one value)."""
    return value_html(value)


def _summary_of(doc, system) -> dict:
    extra = ((doc["details"].get("systems") or {}).get(system) or {})
    return extra.get("summary") or {}


#: The PPF configuration's keys as the headline names them: (label, unit).
_PPF_ROWS = {
    "omega_max_rad_s": ("full-scale velocity ω_max", "rad/s"),
    "k_ppf": ("velocity gain K_PPF", ""),
    "alpha_rate": ("ramp divisor α (eq. 3.14)", ""),
    "ramp_period_s": ("ramp update period", "s"),
    "dead_zone": ("dead zone", "counts"),
    "full_scale": ("control-signal full scale", "counts"),
    "practical_max_velocity_rad_s": ("practical maximum velocity", "rad/s"),
    "acceleration_rad_s_per_step": ("safe jump per update", "rad/s per step"),
    "acceleration_rad_s2": ("safe acceleration", "rad/s²"),
    "avoid_bands_rad_s": ("velocities to avoid", "rad/s"),
}


def _config_table(section: Mapping) -> str:
    rows = []
    for key, value in section.items():
        if key in ("system", "rules") or isinstance(value, Mapping):
            continue
        name, unit = _PPF_ROWS.get(key) or unit_of(key)
        if key == "avoid_bands_rad_s":
            shown = ranges(value) if value else "none"
        else:
            shown = value_html(value, 1, key)
        rows.append([f"{e(name)}<br><code class='key'>{e(key)}</code>", shown, e(unit)])
    return table(["parameter", "value", "unit"], rows, ["50%", "32%", "18%"], cls="config")


def _verification(check, ppf) -> str:
    """The twin check of the configuration, or why there is none."""
    if not check:
        return ("<p class='verdict warn'>Not verified: no twin check was run.</p>")
    motions = check.get("motions") or []
    held = sum(1 for m in motions if m.get("held") is True)
    twin = check.get("twin")
    twin_text = f" on the twin <code>{e(twin[:16])}&hellip;</code>" if twin else ""
    # which twin: the campaign's own rig (its sourced parameters) or a calibrated file
    file = check.get("twin_file")
    which = (f"<p class='lead'>Twin: the calibrated file <code>{e(file)}</code>.</p>"
             if file else "<p class='lead'>Twin: the campaign's rig (its sourced "
             "parameters).</p>")
    if not check.get("verified"):
        reason = check.get("reason") or "the check did not pass"
        parts = [f"<p class='verdict failed'>Not verified{twin_text}: {e(reason)}"]
        if motions:
            parts.append(f" (held {held} of {len(motions)} motions)")
        parts.append(".</p>")
    else:
        parts = [f"<p class='verdict ok'>Verified{twin_text}: held {held} of "
                 f"{len(motions)} motions.</p>"]
    parts.append(which)
    if check.get("summary"):  # how far the configuration can be pushed before a motion fails
        parts.append(f"<p class='lead'>{e(check['summary'])}</p>")
    limits = check.get("limits") or {}
    bits = []
    if limits.get("omega_max_rad_s") is not None:
        configured = (ppf or {}).get("omega_max_rad_s")
        bits.append(f"ω_max {with_unit(limits['omega_max_rad_s'], 'rad/s')}"
                    + (f" (configured {with_unit(configured, 'rad/s')})"
                       if isinstance(configured, int | float) else ""))
    if limits.get("alpha_rate") is not None:
        configured = (ppf or {}).get("alpha_rate")
        bits.append(f"α {num(limits['alpha_rate'])}"
                    + (f" (configured {num(configured)})"
                       if isinstance(configured, int | float) else ""))
    if bits:
        parts.append(f"<p class='lead'>Limits found on the twin: {', '.join(bits)}.</p>")
    if motions:
        parts.append(table(
            ["motion", "held", "smallest margin [steps]"],
            [[e(m.get("name")), "<span class='ok'>yes</span>" if m.get("held") is True
              else "<span class='failed'>no</span>", num(m.get("min_margin_steps"))]
             for m in motions], ["50%", "20%", "30%"]))
    return "".join(parts)


def _controller_sentence(best) -> str:
    if not isinstance(best, Mapping) or not best:
        return "&ndash;"
    name = str(best.get("controller") or "controller").upper()
    gains = [f"{g} {num(best[g])}" for g in ("kp", "kd") if best.get(g) is not None]
    rate = best.get("feedback_rate_hz")
    text = f"{e(name)} " + ", ".join(gains)
    if rate is not None:
        text += f" at {with_unit(rate, 'Hz')} feedback"
    metrics = []
    if best.get("settling_time_s") is not None:
        metrics.append(f"settles in {with_unit(best['settling_time_s'], 's')}")
    if best.get("peak_time_s") is not None:
        metrics.append(f"peaks at {with_unit(best['peak_time_s'], 's')}")
    if best.get("overshoot_percent") is not None:
        metrics.append(f"overshoot {with_unit(best['overshoot_percent'], '%')}")
    if metrics:
        text += ": " + ", ".join(metrics)
    if best.get("file"):
        text += f" (<code>{e(best['file'])}</code>)"
    return text


def _limits_table(entry, summary, notes) -> str:
    """Stall and practical maximum with their spread, acceleration, dead zone, bands,
    controller: a table of quantity, value and how it was found (footnotes in ``notes``)."""
    rules = summary.get("rules") if isinstance(summary.get("rules"), Mapping) else {}

    def foot(text):
        if not text:
            return ""
        notes.append(text)
        return f"<sup>{len(notes)}</sup>"

    rows = []
    stall = entry.get("stall_velocity_rad_s")
    spread = summary.get("stall_velocity_spread_rad_s")
    runs = summary.get("stall_velocities_rad_s")
    how = []
    if isinstance(runs, list) and runs:
        how.append(f"lowest of {len(runs)} max_velocity runs ({value_html(runs)} rad/s)")
    if spread is not None:
        how.append(f"spread {with_unit(spread, 'rad/s')}")
    rows.append(["stall velocity", with_unit(stall, "rad/s"), "; ".join(how)])
    rows.append(["practical maximum" + foot(rules.get("stall_velocity")),
                 with_unit(entry.get("practical_max_velocity_rad_s"), "rad/s"),
                 f"margin {num(summary['margin'])} below the stall velocity"
                 if isinstance(summary.get("margin"), int | float) else ""])
    accel = entry.get("acceleration_rad_s2")
    per_step = summary.get("acceleration_rad_s_per_step")
    rows.append(["safe acceleration" + foot(rules.get("acceleration")),
                 with_unit(accel, "rad/s²"),
                 f"{with_unit(per_step, 'rad/s per step')} at the ramp update"
                 if per_step is not None else ""])
    dz = entry.get("dead_zone")
    if isinstance(dz, Mapping):
        shown = with_unit(dz.get("counts"), "counts")
        if dz.get("velocity_rad_s") is not None:
            shown += f" ({with_unit(dz.get('velocity_rad_s'), 'rad/s')})"
        rows.append(["dead zone" + foot(dz.get("criterion")), shown,
                     "evidence below" if dz.get("evidence") else ""])
    else:
        rows.append(["dead zone", with_unit(dz, "counts"), ""])
    bands = entry.get("avoid_bands_rad_s")
    # the identification's bands, before the twin check added its own (its proposal)
    check = summary.get("ppf_check") if isinstance(summary.get("ppf_check"), Mapping) else {}
    proposal = (check.get("evidence") or {}).get("proposal") if isinstance(
        check.get("evidence"), Mapping) else None
    swept = (proposal.get("avoid_bands_rad_s") if isinstance(proposal, Mapping)
             else summary.get("avoid_bands_rad_s"))
    if not bands:
        how_bands = "no vibration_sweep result" if bands is None else ""
    elif swept and bands == swept:
        how_bands = "around the vibration_sweep resonances"
    elif isinstance(entry.get("ppf_check"), Mapping):
        how_bands = (("the vibration_sweep resonances and " if swept else "")
                     + "the low-speed bands where the twin lost step (the ramp crosses "
                     "them without dwelling)")
    else:
        how_bands = "around the vibration_sweep resonances"
    rows.append(["bands to avoid", ranges(bands, "rad/s") if bands is not None
                 else "not reported", how_bands])
    best = entry.get("best_controller")
    rows.append(["best controller" + foot((best or {}).get("criterion")
                                          if isinstance(best, Mapping) else None),
                 _controller_sentence(best), ""])
    return table(["quantity", "value", "how it was found"],
                 [[r[0] if "<sup>" in r[0] else e(r[0]), r[1], r[2]] for r in rows],
                 ["25%", "40%", "35%"])


def _next_runs(doc, system) -> str:
    """The runs to record next: one line per experiment (how many, and the first run's why),
    every run listed under a collapsed ``<details>`` (``OUT/next_runs.toml`` holds them)."""
    runs = [r for r in doc["results"].get("next_runs") or [] if r.get("system") == system]
    if not runs:
        return ""
    by_experiment: dict[str, list] = {}
    for r in runs:
        by_experiment.setdefault(str(r.get("experiment")), []).append(r)
    lines = "".join(
        f"<li><b>{e(name)}</b>: {len(group)} run{'s' if len(group) > 1 else ''} "
        f"&mdash; {e(group[0].get('why') or '')}</li>"
        for name, group in by_experiment.items())
    items = "".join(
        f"<li><code>{e(r.get('file'))}</code> ({e(r.get('experiment'))}"
        + (f": {params_sentence(r.get('params'))}" if r.get("params") else "")
        + f") &mdash; {e(r.get('why') or '')}</li>" for r in runs)
    return (f"<h4>Record next</h4><ul>{lines}</ul>"
            f"<details><summary>all {len(runs)} runs (<code>next_runs.toml</code>)</summary>"
            f"<ol>{items}</ol></details>")


def _headline(doc, system, entry) -> str:
    extra = ((doc["details"].get("systems") or {}).get(system) or {})
    summary = extra.get("summary") or {}
    parts = [f"<div class='system headline' id='system-{e(system)}'>"]
    ppf = doc["ppf"].get(system)
    section = (ppf.get("ppf", ppf) if isinstance(ppf, Mapping) else None)
    files = entry.get("ppf_file")
    header = (extra.get("ppf") or {}).get("header")
    if section:
        what = f"<code>{e(files)}</code>" + (f" / <code>{e(header)}</code>" if header else "")
        parts.append(f"<h3>{e(system)}: flash {what}</h3>")
    else:
        parts.append(f"<h3>{e(system)}: no configuration to flash</h3>")
    if extra.get("error"):
        parts.append(f"<p class='failed'>The summary failed: {e(extra['error'])}</p>")
    parts.append(_verification(entry.get("ppf_check"), section))
    notes: list[str] = []
    left = (_config_table(section) if section else
            "<p class='note'>No PPF configuration: the runs did not give a maximum "
            "velocity.</p>" if files is None else
            f"<p class='note'>The PPF file {e(files)} could not be read.</p>")
    right = _limits_table(entry, summary, notes)
    parts.append(f"<div class='cols'><div>{left}</div><div>{right}</div></div>")
    for i, text in enumerate(notes, 1):
        parts.append(f"<p class='foot'><sup>{i}</sup> {e(text)}</p>")
    parts.append(_next_runs(doc, system))
    parts.append("</div>")
    return "".join(parts)


def _glance(doc, systems) -> str:
    """One row per system: what to flash, whether it was checked, the limits."""
    rows = []
    for system, entry in systems.items():
        entry = entry or {}
        ppf = doc["ppf"].get(system)
        section = (ppf.get("ppf", ppf) if isinstance(ppf, Mapping) else None) or {}
        check = entry.get("ppf_check")
        if not check:
            verdict = "<span class='warn'>not verified</span>"
        elif check.get("verified"):
            motions = check.get("motions") or []
            held = sum(1 for m in motions if m.get("held") is True)
            verdict = f"<span class='ok'>held {held} of {len(motions)}</span>"
        else:
            verdict = "<span class='failed'>failed</span>"
        flash = (f"<code>{e(entry.get('ppf_file'))}</code>" if section
                 else "<span class='failed'>nothing</span>")
        rows.append([f"<a href='#system-{e(system)}'>{e(system)}</a>", flash,
                     num(section.get("omega_max_rad_s")), num(section.get("alpha_rate")),
                     num(section.get("dead_zone")), verdict,
                     num(entry.get("stall_velocity_rad_s")),
                     num(entry.get("practical_max_velocity_rad_s")),
                     num(entry.get("acceleration_rad_s2")),
                     ranges(entry.get("avoid_bands_rad_s")) if entry.get(
                         "avoid_bands_rad_s") is not None else "not reported"])
    return table(["system", "flash", "ω_max [rad/s]", "α", "dead zone [counts]",
                  "twin check", "stall [rad/s]", "practical max [rad/s]",
                  "safe acceleration [rad/s²]", "avoid [rad/s]"], rows,
                 ["7%", "13%", "8%", "5%", "8%", "10%", "8%", "9%", "11%", "21%"],
                 cls="glance")


def _evidence(doc, system, entry) -> str:
    """The system's supporting tables and figures, after the headlines."""
    out = doc["out"]
    extra = ((doc["details"].get("systems") or {}).get(system) or {})
    summary = extra.get("summary") or {}
    parts = [f"<div class='system' id='evidence-{e(system)}'><h3>{e(system)}: the evidence"
             "</h3>"]
    dz = entry.get("dead_zone")
    ev = dz.get("evidence") if isinstance(dz, Mapping) else None
    if isinstance(ev, Mapping) and isinstance(ev.get("velocities_rad_s"), list):
        perfect = ev.get("perfect") if isinstance(ev.get("perfect"), list) else []
        cells = [("<span class='ok'>perfect</span>" if p is True else
                  "<span class='failed'>not perfect</span>" if p is False else num(p))
                 for p in perfect[: len(ev["velocities_rad_s"])]]
        parts.append("<h4>Dead zone: the displacement_validation moves</h4>")
        parts.append(series_table([("velocity [rad/s]", [num(v) for v in
                                                         ev["velocities_rad_s"]]),
                                   ("move", cells)]))
        if ev.get("raised_out_of_band_rad_s") is not None:
            parts.append(f"<p class='lead'>Raised out of a resonance band to "
                         f"{with_unit(ev['raised_out_of_band_rad_s'], 'rad/s')}.</p>")
    curve = entry.get("max_jump_curve") or []
    if curve:
        parts.append("<h4>Acceleration: the max-jump curve</h4>")
        parts.append(series_table([
            ("initial velocity [rad/s]", [num(p.get("initial_velocity_rad_s")) for p in curve]),
            ("largest survived jump [rad/s]", [num(p.get("max_survived_jump_rad_s"))
                                               for p in curve]),
            ("smallest stalled jump [rad/s]", [num(p.get("min_stalled_jump_rad_s"))
                                               for p in curve])]))
    figs = extra.get("figures") or {}
    if figs:
        parts.append("<div class='grid'>" + "".join(
            _figure(out, rel, f"{system}: {name}") for name, rel in figs.items()) + "</div>")
    if extra.get("figure_error"):
        parts.append(f"<p class='note'>The summary figures failed: "
                     f"{e(extra['figure_error'])}</p>")
    more = [(k, v) for k, v in summary.items() if k not in entry]
    if more:
        parts.append("<details><summary>All summary values</summary>"
                     + kv_table([(label(k), value_html(v, 0, k)) for k, v in more])
                     + "</details>")
    parts.append("</div>")
    return "".join(parts)


# --------------------------------------------------------------------------- sections
def _summary(doc) -> str:
    results, details = doc["results"], doc["details"]
    parts = ["<section id='summary'><h2>Summary</h2>"]
    runs = results.get("runs") or []
    n_failed = sum(r.get("status") != "ok" for r in runs)
    cache = details.get("cache") or {}
    parts.append(
        f"<p>{len(runs)} runs, {len(runs) - n_failed} ok, "
        f"<span class='{'failed' if n_failed else 'ok'}'>{n_failed} failed</span>"
        + (f"; {num(cache.get('hits'))} from the cache" if cache else "") + ".</p>")
    systems = results.get("systems") or {}
    if not systems:
        parts.append("<p class='note'>No system was summarised.</p>")
    if systems:
        parts.append(_glance(doc, systems))
    parts += [_headline(doc, s, entry or {}) for s, entry in systems.items()]
    parts += [_evidence(doc, s, entry or {}) for s, entry in systems.items()]
    parts.append("</section>")
    return "".join(parts)


def _lead(experiment, system, summary, entry) -> str:
    """One sentence of what the experiment's runs concluded for a system (read from the
    system's summary; an empty string when it holds nothing for this experiment)."""
    s = summary
    if experiment == "daq_validation" and s.get("largest_clean_daq_rate_hz") is not None:
        return f"largest clean DAQ rate {with_unit(s['largest_clean_daq_rate_hz'], 'Hz')}"
    if experiment == "displacement_validation" and isinstance(s.get("displacement_bands"),
                                                              Mapping):
        b = s["displacement_bands"]
        bits = []
        if b.get("perfect_below_rad_s") is not None:
            bits.append("displacement perfect up to "
                        f"{with_unit(b['perfect_below_rad_s'], 'rad/s')}")
        if is_range(b.get("unreliable_rad_s")):
            bits.append(f"unreliable {ranges([b['unreliable_rad_s']], 'rad/s')}")
        if b.get("fails_above_rad_s") is not None:
            bits.append(f"fails from {with_unit(b['fails_above_rad_s'], 'rad/s')}")
        return ", ".join(bits)
    if experiment == "velocity_validation" and isinstance(s.get("velocity_fit"), Mapping):
        f = s["velocity_fit"]
        coef = f.get("coefficients") if isinstance(f.get("coefficients"), list) else []
        terms = " + ".join(f"{num(c)} v{'' if k == 1 else f'<sup>{k}</sup>'}"
                           for k, c in enumerate(coef, 1))
        return (f"shortfall [rad/s] = {terms} (v in rad/s; degree {num(f.get('degree'))}, "
                f"R² {num(f.get('r_squared'))})" if terms else "")
    if experiment == "max_velocity" and entry.get("stall_velocity_rad_s") is not None:
        text = f"stall at {with_unit(entry['stall_velocity_rad_s'], 'rad/s')}"
        if isinstance(s.get("stall_velocities_rad_s"), list):
            text += f" (runs: {value_html(s['stall_velocities_rad_s'])} rad/s"
            if s.get("stall_velocity_spread_rad_s") is not None:
                text += f"; spread {with_unit(s['stall_velocity_spread_rad_s'], 'rad/s')}"
            text += ")"
        if entry.get("practical_max_velocity_rad_s") is not None:
            text += (f"; practical maximum "
                     f"{with_unit(entry['practical_max_velocity_rad_s'], 'rad/s')}")
        return text
    if experiment == "single_step" and isinstance(s.get("rotor"), Mapping):
        r = s["rotor"]
        return ", ".join(f"{e(unit_of(k)[0])} {with_unit(r.get(k), unit_of(k)[1])}" for k in
                         ("natural_frequency_hz", "damping_ratio", "rotor_inertia_kg_m2",
                          "viscous_damping_nm_s_per_rad") if r.get(k) is not None)
    if experiment == "step_response" and isinstance(entry.get("best_controller"), Mapping):
        return f"best: {_controller_sentence(entry['best_controller'])}"
    if experiment == "vibration_sweep" and s.get("resonant_velocities_rad_s"):
        text = f"resonant velocities {value_html(s['resonant_velocities_rad_s'])} rad/s"
        if entry.get("avoid_bands_rad_s"):
            text += f"; avoid {ranges(entry['avoid_bands_rad_s'], 'rad/s')}"
        return text
    if experiment == "max_acceleration" and entry.get("acceleration_rad_s2") is not None:
        text = f"safe acceleration {with_unit(entry['acceleration_rad_s2'], 'rad/s²')}"
        if s.get("acceleration_rad_s_per_step") is not None:
            text += f" ({with_unit(s['acceleration_rad_s_per_step'], 'rad/s per step')})"
        return text
    return ""


#: The system figure that summarises an experiment's runs.
_EXPERIMENT_FIGURE = {"max_velocity": "stall", "velocity_validation": "velocity",
                      "displacement_validation": "displacement",
                      "max_acceleration": "max_jump"}


def _experiment_summary(doc, experiment, members) -> str:
    out = doc["out"]
    systems = doc["results"].get("systems") or {}
    dsys = doc["details"].get("systems") or {}
    in_runs = []
    for r, _ in members:
        if r.get("system") not in in_runs:
            in_runs.append(r.get("system"))
    lines, figs = [], []
    for system in in_runs:
        entry = systems.get(system) if isinstance(systems.get(system), Mapping) else {}
        summary = _summary_of(doc, system)
        lead = _lead(experiment, system, summary, entry or {})
        if lead:
            lines.append(f"<li><strong>{e(system)}</strong>: {lead}.</li>")
        if experiment == "ppf_tuning" and isinstance(summary.get("ppf_runs"), list):
            lines.append(f"<li><strong>{e(system)}</strong>: the ppf_tuning runs"
                         f"{records_table(summary['ppf_runs'])}</li>")
        if experiment == "step_response" and isinstance(summary.get("controller_table"),
                                                        list):
            table_ = summary["controller_table"]
            best = (entry or {}).get("best_controller") or {}
            marked = next((i for i, row in enumerate(table_) if isinstance(row, Mapping)
                           and best and row.get("file") == best.get("file")
                           and row.get("kp") == best.get("kp")), None)
            lines.append(f"<li><strong>{e(system)}</strong>: the controllers (best marked)"
                         f"{records_table(table_, marked=marked)}</li>")
        name = _EXPERIMENT_FIGURE.get(experiment)
        rel = ((dsys.get(system) or {}).get("figures") or {}).get(name) if name else None
        if rel:
            figs.append(_figure(out, rel, f"{system}: {name}"))
    n_ok = sum(r.get("status") == "ok" for r, _ in members)
    head = (f"<p class='lead'>{len(members)} runs, {n_ok} ok"
            + (f", <span class='failed'>{len(members) - n_ok} failed</span>"
               if n_ok < len(members) else "") + ".</p>")
    body = f"<ul>{''.join(lines)}</ul>" if lines else ""
    grid = f"<div class='grid'>{''.join(figs)}</div>" if figs else ""
    return head + body + grid


#: Result keys shown as columns of an experiment's run table; the rest as a sentence.
_RUN_COLUMNS = 6


def _run_table(members) -> str:
    """One row per run: the file (system, warnings under it), status, the first result
    keys as columns (units in the header), the other values as one sentence."""
    keys: list[str] = []
    for r, _ in members:
        keys += [k for k in (r.get("result") or {}) if k not in keys]
    shown, others = keys[:_RUN_COLUMNS], keys[_RUN_COLUMNS:]
    rows = []
    for r, d in members:
        res = r.get("result") or {}
        warn = "".join(f"<div class='warn-text'>{e(w)}</div>" for w in d.get("warnings") or [])
        first = (f"<code>{e(r.get('file'))}</code> <span class='note'>"
                 f"{e(r.get('system'))}</span>{warn}")
        if not res and r.get("error"):
            cells = [f"<span class='failed'>{e(r.get('error'))}</span>"]
            cells += [""] * (len(shown) + bool(others) - 1)
        else:
            cells = [value_html(res.get(k), 1, k) if k in res else "" for k in shown]
            if others:
                cells.append(params_sentence({k: res[k] for k in others if k in res}))
        rows.append([first, _status(r.get("status")), *cells])
    header = ["file", "status", *(label(k) for k in shown)] + (["other values"] if others
                                                                else [])
    if not keys:
        header = ["file", "status", "error"]
    n = len(header) - 2
    rest = 100 - 24 - 8 - (22 if others else 0)
    widths = ["24%", "8%"] + [f"{rest / max(1, n - bool(others)):.1f}%"] * (n - bool(others))
    widths += ["22%"] if others else []
    return table(header, rows, widths, cls="records runs")


def _experiments(doc) -> str:
    results, details, out = doc["results"], doc["details"], doc["out"]
    runs = results.get("runs") or []
    druns = list(details.get("runs") or [])
    druns += [{}] * (len(runs) - len(druns))
    order = list(details.get("experiments") or [])
    order += [r.get("experiment") for r in runs if r.get("experiment") not in order]
    parts = ["<section id='experiments'><h2>Experiments</h2>"]
    present = [x for x in order if any(r.get("experiment") == x for r in runs)]
    parts.append("<nav><ul>" + "".join(f"<li><a href='#exp-{e(x)}'>{e(x)}</a></li>"
                                       for x in present) + "</ul></nav></section>")
    for experiment in present:
        members = [(r, d) for r, d in zip(runs, druns, strict=False)
                   if r.get("experiment") == experiment]
        parts.append(f"<section id='exp-{e(experiment)}' class='experiment'>"
                     f"<h2>{e(experiment)}</h2>")
        parts.append(_experiment_summary(doc, experiment, members))
        figs = [_figure(out, d.get("figure"), f"{r.get('file')} ({r.get('system')})",
                        thumb=True) for r, d in members if d.get("figure")]
        n_figs = sum(1 for f in figs if f.startswith("<figure"))
        parts.append(f"<details class='runs'><summary>The {len(members)} runs: their "
                     f"table{f' and {n_figs} evidence figures' if n_figs else ''}"
                     "</summary>")
        parts.append(_run_table(members))
        if figs:
            parts.append("<div class='grid thumbs'>" + "".join(figs) + "</div>")
        parts.append("</details></section>")
    return "".join(parts)


def _thesis(doc) -> str:
    """The identification beside the thesis's published values (Tables 5-2 to 5-9,
    section 5.2, Fig. 5-4), on the thesis bench only."""
    rig = doc["results"].get("rig") or {}
    try:
        bench = thesis_rig().name
    except VibelabError:  # pragma: no cover - the packaged rig is checked by its tests
        return ""
    if rig.get("name") != bench:
        return ""
    systems = doc["results"].get("systems") or {}
    parts = ["<section id='thesis'><h2>Beside the thesis</h2>",
             f"<p class='lead'>The rig is the thesis bench ({e(bench)}): the values below "
             "stand next to Cloutier (2014), chapter 5. Why the simulated bench differs "
             "from the thesis is explained, value by value, in the repository's "
             "<code>docs/simulator.md</code> §7 (7.1 stall velocity, 7.6 max-jump "
             "curve).</p>"]
    rows = []
    for system in SYSTEMS:
        entry = systems.get(system) if isinstance(systems.get(system), Mapping) else None
        if entry is None:
            continue
        ref = thesis_data.STALL_VELOCITY.get(system) or {}
        rows.append([f"{e(system)}: stall velocity", with_unit(entry.get(
            "stall_velocity_rad_s"), "rad/s"), with_unit(ref.get("stall_rad_s"), "rad/s"),
            "§5.2.1", "docs/simulator.md §7.1"])
        rows.append([f"{e(system)}: practical maximum", with_unit(entry.get(
            "practical_max_velocity_rad_s"), "rad/s"), with_unit(ref.get("practical_rad_s"),
                                                                 "rad/s"), "§5.2.1", ""])
        summary = _summary_of(doc, system)
        rows.append([f"{e(system)}: chosen jump", with_unit(summary.get(
            "acceleration_rad_s_per_step"), "rad/s per step"), with_unit(
            thesis_data.CHOSEN_JUMP.get(system), "rad/s per step"), "§5.2.2",
            "docs/simulator.md §7.6"])
        ppf = doc["ppf"].get(system)
        section = (ppf.get("ppf", ppf) if isinstance(ppf, Mapping) else None) or {}
        used = thesis_data.PPF_PARAMETERS.get(system) or {}
        table_no = "Table 5-4" if system == "motor" else "Table 5-5"
        rows.append([f"{e(system)}: PPF full-scale velocity ω_max", with_unit(section.get(
            "omega_max_rad_s"), "rad/s"), f"{with_unit(used.get('omega_max_rad_s'), 'rad/s')}"
            f" (measured {with_unit(used.get('measured_velocity_rad_s'), 'rad/s')})",
            table_no, ""])
        rows.append([f"{e(system)}: PPF ramp divisor α", num(section.get("alpha_rate")),
                     f"{num(used.get('alpha_rate'))} (measured "
                     f"{with_unit(used.get('measured_acceleration_rad_s2'), 'rad/s²')})",
                     table_no, ""])
        chosen = (thesis_data.CONTROLLERS.get(system) or {}).get("chosen") or {}
        rows.append([f"{e(system)}: best controller", _controller_sentence(
            entry.get("best_controller")), _controller_sentence(chosen),
            "Table 5-6" if system == "motor" else "Table 5-7", ""])
        bands = summary.get("displacement_bands")
        if isinstance(bands, Mapping):
            rows.append([f"{e(system)}: displacement perfect below / fails above",
                         f"{with_unit(bands.get('perfect_below_rad_s'), 'rad/s')} / "
                         f"{with_unit(bands.get('fails_above_rad_s'), 'rad/s')}",
                         f"{with_unit(thesis_data.FIG_5_4_BANDS['perfect_below_rad_s'], 'rad/s')}"
                         f" / {with_unit(thesis_data.FIG_5_4_BANDS['fails_above_rad_s'], 'rad/s')}",
                         "Fig. 5-4", ""])
    parts.append(table(["quantity", "this identification", "thesis", "thesis source",
                        "why they differ"], rows, ["30%", "20%", "18%", "12%", "20%"]))
    for system, ref, name in (("motor", thesis_data.TABLE_5_2, "Table 5-2 (motor alone)"),
                              ("drive", thesis_data.TABLE_5_3, "Table 5-3 (feed drive)")):
        entry = systems.get(system) if isinstance(systems.get(system), Mapping) else None
        curve = (entry or {}).get("max_jump_curve") or []
        if not curve:
            continue
        found = {p.get("initial_velocity_rad_s"): p.get("max_survived_jump_rad_s")
                 for p in curve}
        v0s = list(ref["initial_velocity_rad_s"])
        v0s += [v for v in found if v not in v0s]
        thesis = dict(zip(ref["initial_velocity_rad_s"], ref["difference_rad_s"],
                          strict=True))
        parts.append(f"<h4>{e(system)}: max jump against {e(name)}</h4>")
        parts.append(series_table([
            ("initial velocity [rad/s]", [num(v) for v in v0s]),
            ("largest survived jump, here [rad/s]", [num(found.get(v)) for v in v0s]),
            ("max jump, thesis [rad/s]", [num(thesis.get(v)) for v in v0s])]))
    cols = thesis_data.CONTROLLERS["columns"]
    for system in SYSTEMS:
        ref = thesis_data.CONTROLLERS.get(system) or {}
        if system not in systems:
            continue
        tables = "".join(
            f"<h4>{e(system)}: {kind.upper()} ({e(name)})</h4>"
            + records_table([dict(zip(cols, row, strict=True)) for row in ref.get(kind, ())])
            for kind, name in (("p", "Table 5-6" if system == "motor" else "Table 5-7"),
                               ("pd", "Table 5-8" if system == "motor" else "Table 5-9")))
        parts.append(f"<details><summary>The thesis's controller tables for {e(system)} "
                     f"(compare with the step_response section)</summary>{tables}</details>")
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
        parts.append(table(["file", "experiment", "system", "error"],
                           [[f"<code>{e(r.get('file'))}</code>", e(r.get("experiment")),
                             e(r.get("system")), e(r.get("error"))] for r in bad],
                           ["22%", "14%", "8%", "56%"]))
    for system, err in errors.items():
        parts.append(f"<p class='failed'>Summary of {e(system)} failed: {e(err)}</p>")
    parts.append("</section>")
    return "".join(parts)


def _execution(execution) -> str:
    if not execution:
        return "&ndash;"
    text = e(execution.get("scheduler") or "")
    if execution.get("jobs") is not None:
        text += f", {num(execution['jobs'])} jobs"
    if execution.get("analyser"):
        text += f", analyser <code>{e(execution['analyser'])}</code>"
    rest = {k: v for k, v in execution.items() if k not in ("scheduler", "jobs", "analyser")}
    return text + (value_html(rest, 1) if rest else "")


def _provenance(doc) -> str:
    results, details = doc["results"], doc["details"]
    prov = details.get("provenance") or {}
    rig = results.get("rig") or {}
    manifest = prov.get("manifest") or {}
    cache = details.get("cache") or {}
    rows = [("vibelab version", num(results.get("vibelab_version"))),
            ("created (UTC)", num(results.get("created"))),
            ("rig", num(rig.get("name")) + (f" (<code>{e(rig.get('path'))}</code>)"
                                            if rig.get("path") else "")),
            ("rig SHA-256", f"<code>{e(rig.get('sha256'))}</code>"),
            ("manifest", f"<code>{e(manifest.get('path'))}</code>"),
            ("manifest SHA-256", f"<code>{e(manifest.get('sha256'))}</code>"),
            ("Python, numpy, scipy", e(", ".join(str(prov.get(k)) for k in
                                                 ("python", "numpy", "scipy")))),
            ("execution", _execution(details.get("execution"))),
            ("cache", f"{num(cache.get('hits'))} from the cache, "
                      f"{num(cache.get('analysed'))} analysed" if cache else "&ndash;")]
    parts = ["<section id='provenance'><h2>Provenance</h2>", kv_table(rows, ("item", "value"))]
    files = prov.get("files") or [{"file": r.get("file")} for r in results.get("runs") or []]
    parts.append("<details><summary>The files analysed, with their SHA-256</summary>")
    parts.append(table(["file", "SHA-256", "bytes"],
                       [[f"<code>{e(f.get('file'))}</code>",
                         f"<code>{e(f.get('sha256'))}</code>", num(f.get("size_bytes"))]
                        for f in files], ["30%", "58%", "12%"]))
    parts.append("</details></section>")
    return "".join(parts)


def _history(doc) -> str:
    runs = doc["results"].get("runs") or []
    druns = doc["details"].get("runs") or []
    parts = ["<section id='history'><h2>Processing history</h2>"]
    if not druns:
        parts.append("<p class='note'>No details.json: the history was not recorded.</p>")
    for r, d in zip(runs, druns, strict=False):
        steps = "".join(f"<li>{e(h)}</li>" for h in d.get("history") or [])
        parts.append(f"<details><summary><code>{e(r.get('file'))}</code> "
                     f"{_status(r.get('status'))}</summary><ol>{steps}</ol></details>")
    parts.append("</section>")
    return "".join(parts)


# --------------------------------------------------------------------------- the page
def render_report(out, *, expanded: bool = False) -> str:
    """The report of the identification written into ``out``, as one HTML page.

    Parameters
    ----------
    out : str or os.PathLike
        The output folder of ``vibelab identify`` (see :func:`load_output`).
    expanded : bool, optional
        Every collapsed section open (the form printed to PDF).

    Returns
    -------
    str
        A self-contained HTML document (inline CSS, figures as data URIs, no scripts,
        no network access): per system the configuration to flash, its verification and
        the limits first, then the evidence, the thesis's values (on the thesis bench),
        each experiment's summary with its runs collapsed, failed runs, provenance and
        history.
    """
    doc = load_output(out)
    manifest = ((doc["details"].get("provenance") or {}).get("manifest") or {}).get("path")
    title = "vibelab identification" + (f": {manifest}" if manifest else "")
    toc = "".join(f"<li><a href='#{s}'>{e(s.capitalize())}</a></li>" for s in SECTION_IDS)
    body = "".join([_summary(doc), _thesis(doc), _experiments(doc), _failed(doc),
                    _provenance(doc), _history(doc)])
    if expanded:
        body = body.replace("<details>", "<details open>").replace(
            "<details class='runs'>", "<details class='runs' open>")
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        "<meta http-equiv='Content-Security-Policy' content=\"default-src 'none'; "
        "img-src data:; style-src 'unsafe-inline'\">"
        f"<title>{e(title)}</title><style>{_CSS}</style></head><body>"
        f"<h1>{e(title)}</h1><p class='note'>vibelab "
        f"{e(doc['results'].get('vibelab_version'))}, {e(doc['results'].get('created'))}"
        f"</p><nav><ul>{toc}</ul></nav>{body}</body></html>\n"
    )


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
    if not out.is_dir() or not (results_path.exists() or results_path.is_symlink()):
        raise ParameterError(
            "holds no results.json", path=out,
            hint="give the --out folder of a `vibelab identify` run",
        )
    results = _json(out, "results.json")
    check_document(results, RESULTS_SCHEMA, results_path)
    details_path = out / "details.json"
    details = (_json(out, "details.json")
               if details_path.exists() or details_path.is_symlink() else {})
    check_document(details, DETAILS_SCHEMA, details_path)
    ppf = {}
    for system, entry in (results.get("systems") or {}).items():
        name = (entry or {}).get("ppf_file")
        if name:
            path = out / name
            if not path.exists() and not path.is_symlink():
                ppf[system] = None
                continue
            try:
                text = read_inside(out, name, max_bytes=MAX_TEXT_BYTES).decode("utf-8",
                                                                                "replace")
            except VibelabError as exc:
                warnings.warn(f"{exc}; the report leaves it out", FileFormatWarning,
                              stacklevel=2)
                ppf[system] = None
                continue
            try:
                ppf[system] = tomllib.loads(text)
            except tomllib.TOMLDecodeError as exc:
                raise FileFormatError(f"not valid TOML: {exc}", path=path,
                                      hint="rerun vibelab identify to rewrite it") from None
            if not isinstance(ppf[system].get("ppf", {}), Mapping):
                raise FileFormatError("key ppf: expected a table", path=path,
                                      hint="rerun vibelab identify to rewrite it")
    return {"results": results, "details": details, "ppf": ppf, "out": out}


#: Largest results.json, details.json or PPF file the report reads. [bytes]
MAX_TEXT_BYTES = 256 * 1024 * 1024


def _json(out: Path, name: str):
    path = out / name
    text = read_inside(out, name, max_bytes=MAX_TEXT_BYTES)
    try:
        return json.loads(text.decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"not valid JSON: {exc}", path=path,
                              hint="rerun vibelab identify to rewrite it") from None
    except RecursionError:
        raise FileFormatError("not valid JSON: nested too deeply", path=path,
                              hint="rerun vibelab identify to rewrite it") from None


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
