"""Do the recommended PPF configurations hold on the rigs they were identified from?

On the example campaign and on campaigns simulated from rigs varied from data/rig.toml
(rotor inertia, supply voltage, friction, lead, carriage), runs ``vibelab simulate
campaign`` and ``vibelab identify`` as a user would, reads each ``ppf_<system>.toml``
back and checks it again on the rig's twin (the motion suite of vibelab.twin.verify,
outside the pipeline's own check), and prints one row per system: the recommended
configuration, whether every motion held, the margins to the limits found, and the two
targets (omega_max within 10 % of the largest that holds; the ramp's acceleration within
a factor 1.5 of the largest that holds, i.e. alpha_rate within 1.5x of the smallest whole
divisor of the held set), and the closed loop's error at rest with the dead zone
(``rest_err``, full steps). The targets are relative to the stated margins: a verified
configuration still holds at omega_max x1.05 and acceleration x1.25, so the best it can
reach is 1/1.05 and 1/1.25 of the limits. Where a target is not met, the row says why
(``ppf_check.limits.targets``).

    .venv/bin/python benchmarks/ppf_margins.py [--rigs N] [--keep DIR]

Takes a few minutes per varied rig (the campaign is simulated, then identified).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VIBELAB = [sys.executable, "-m", "vibelab"]

#: name, and the rig.toml lines replaced: (key regex in its section, new value)
VARIANTS = [
    ("inertia+50%_36V", {"motor": {"rotor_inertia_kg_m2": "7.2e-5", "supply_voltage_v": "36.0"}}),
    ("friction_x3_18V", {"motor": {"coulomb_friction_nm": "3.6e-3", "supply_voltage_v": "18.0"}}),
    ("lead10mm_carriage3kg", {"screw": {"lead_m": "0.010", "carriage_mass_kg": "3.0"}}),
    ("lead40mm_inertia-50%_30V", {"screw": {"lead_m": "0.040"},
                                  "motor": {"rotor_inertia_kg_m2": "2.4e-5",
                                            "supply_voltage_v": "30.0"}}),
]


def varied_rig(text: str, changes: dict) -> str:
    """``data/rig.toml``'s text with the keys of ``changes`` replaced, section by section."""
    out, section = [], None
    for line in text.splitlines():
        m = re.match(r"\s*\[([^\]]+)\]", line)
        if m:
            section = m.group(1)
        key = re.match(r"\s*([A-Za-z_0-9]+)\s*=", line)
        if key and section in changes and key.group(1) in changes[section]:
            line = f"{key.group(1)} = {changes[section][key.group(1)]}"
        out.append(line)
    return "\n".join(out) + "\n"


def run(cmd) -> None:
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if p.returncode not in (0, 3):
        raise SystemExit(f"{' '.join(map(str, cmd))} failed ({p.returncode}):\n{p.stderr}")


def rows_of(name: str, out: Path, rig_path: Path) -> list:
    import json

    from vibelab.identify import load_ppf
    from vibelab.twin import Twin, check_config, controller_config, motion_suite

    res = json.loads((out / "results.json").read_text())
    details = json.loads((out / "details.json").read_text())
    rows = []
    for system, entry in res["systems"].items():
        chk = entry.get("ppf_check") or {}
        row = {"campaign": name, "system": system, "verified": chk.get("verified"),
               "reason": chk.get("reason")}
        if entry.get("ppf_file"):
            cfg = load_ppf(out / entry["ppf_file"])
            twin = Twin.of(rig_path, system)
            best = entry.get("best_controller") or {}
            verdicts = check_config(cfg, twin, motion_suite(cfg, controller_config(best or None)))
            lim = chk.get("limits") or {}
            held_w = lim.get("omega_max_held_rad_s")
            a_held = lim.get("alpha_rate_held")
            row.update(
                omega_max=cfg.omega_max_rad_s, alpha_rate=cfg.alpha_rate,
                accel=cfg.ramp_acceleration_rad_s2(), dead_zone=cfg.dead_zone,
                bands=len(cfg.avoid_bands_rad_s),
                all_held=all(v.held for v in verdicts),
                min_margin=min(v.min_margin_steps for v in verdicts),
                fails_omega=lim.get("omega_max_factor"), fails_alpha=lim.get("alpha_rate_factor"),
                omega_ok=(lim.get("omega_max_factor") is not None and held_w is not None
                          and cfg.omega_max_rad_s >= held_w / 1.10),
                accel_ok=(a_held is not None and cfg.alpha_rate <= 1.5 * a_held),
                accel_margin_ok=((lim.get("targets") or {}).get("acceleration") or {}).get(
                    "met_with_margins"),
                final_error=_settled_error(details, system),
                why=[t["why"] for t in (lim.get("targets") or {}).values() if t.get("why")])
        rows.append(row)
    return rows


def _settled_error(details, system):
    """The closed loop's error at rest with the PPF's dead zone (the twin's dead-zone
    check: a move, then 3 s at rest). [full step]"""
    summary = (details.get("systems", {}).get(system) or {}).get("summary") or {}
    checks = ((summary.get("ppf_check") or {}).get("evidence") or {}).get("dead_zone_checks")
    return checks[-1].get("final_error_steps") if checks else None


def fmt(v, f="{:.3g}"):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    return f.format(v)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigs", type=int, default=len(VARIANTS), help="varied rigs to simulate")
    ap.add_argument("--keep", type=Path, default=None, help="keep the campaigns here")
    args = ap.parse_args()
    base = args.keep or Path(tempfile.mkdtemp(prefix="ppf-margins-"))
    base.mkdir(parents=True, exist_ok=True)
    rows = []
    t0 = time.perf_counter()
    out = base / "example-out"
    run([*VIBELAB, "identify", "data/example-campaign", "--out", out, "--force"])
    rows += rows_of("example", out, ROOT / "data/example-campaign/rig.toml")
    text = (ROOT / "data/rig.toml").read_text()
    for name, changes in VARIANTS[:args.rigs]:
        rig = base / f"{name}.toml"
        rig.write_text(varied_rig(text, changes))
        camp = base / name
        if not (camp / "runs.toml").is_file():  # --keep DIR: a campaign simulated before
            run([*VIBELAB, "simulate", "campaign", "--rig", rig, "--out", camp])
        run([*VIBELAB, "identify", camp, "--out", base / f"{name}-out", "--force"])
        rows += rows_of(name, base / f"{name}-out", camp / "rig.toml"
                        if (camp / "rig.toml").exists() else rig)
    head = ("campaign", "system", "omega_max", "alpha_rate", "accel", "dead_zone", "bands",
            "verified", "all_held", "min_margin", "fails_omega", "fails_alpha", "omega<=10%",
            "accel<=1.5x", "with margins", "rest_err")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print("| " + " | ".join([
            r["campaign"], r["system"], fmt(r.get("omega_max"), "{:.2f}"),
            fmt(r.get("alpha_rate"), "{:g}"), fmt(r.get("accel"), "{:.0f}"),
            fmt(r.get("dead_zone"), "{:g}"), fmt(r.get("bands"), "{:d}"), fmt(r["verified"]),
            fmt(r.get("all_held")), fmt(r.get("min_margin"), "{:.2f}"),
            "x" + fmt(r.get("fails_omega"), "{:.2f}"),
            "x" + fmt(r.get("fails_alpha"), "{:.2f}"), fmt(r.get("omega_ok")),
            fmt(r.get("accel_ok")), fmt(r.get("accel_margin_ok")),
            fmt(r.get("final_error"), "{:.2f}")]) + " |")
        if r.get("reason"):
            print(f"|  | reason: {r['reason']} |")
        for why in r.get("why") or ():
            print(f"|  | target: {why} |")
    n = len(rows)
    print(f"\n{sum(bool(r.get('all_held')) for r in rows)}/{n} recommendations hold on their "
          f"twin; {sum(bool(r.get('verified')) for r in rows)}/{n} verified; omega target "
          f"{sum(bool(r.get('omega_ok')) for r in rows)}/{n}; acceleration target "
          f"{sum(bool(r.get('accel_ok')) for r in rows)}/{n} (relative to the steepest ramp "
          f"that holds with the margins: {sum(bool(r.get('accel_margin_ok')) for r in rows)}/{n}"
          f"); {time.perf_counter() - t0:.0f} s "
          f"(campaigns in {base})")


if __name__ == "__main__":
    main()
