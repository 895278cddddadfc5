"""Summary of benchmarks/auto_stop.sh (docs/results/auto-stop.md): per beta, where the
default-tolerance run stopped, Delta E / E_ref and the Mdot peak there and at 2.5 d (from the
tight run; pytdek.analysis, docs/decisions/analysis-definitions.md), the engine's freeze-test
changes logged by the tight run, and the cost of stopping against running to 2.5 d.

usage: ./tdek python benchmarks/auto_stop_summary.py OUT"""
import json
import re
import sys
from pathlib import Path

import numpy as np

from pytdek import analysis, snapshot
from pytdek.constants import DAY_S

BETAS = (1, 2, 6)
root = Path(sys.argv[1])


def last_snapshot(run):
    return sorted(run.glob("snap_[0-9]*.h5"))[-1]


def measure(path):
    s = snapshot.load(path)
    fb = analysis.fallback(s)
    ip = int(np.argmax(fb.mdot_msun_per_yr))
    return (s.time_since_pericentre * s.unit("UnitTime_in_s") / DAY_S, analysis.energy_spread(s),
            fb.mdot_msun_per_yr[ip], fb.t_days[ip])


def timing(run):
    t = json.loads((run / "timing.json").read_text())
    return t["total"], t["particle_updates"]


def cpu_seconds(log):
    m = re.search(r"cpu_user_s=([\d.]+) cpu_sys_s=([\d.]+) wall_s=([\d.]+)", log.read_text())
    return (float(m.group(1)) + float(m.group(2)), float(m.group(3))) if m else (np.nan, np.nan)


def logged_changes(log):
    pat = re.compile(r"freeze test at t = +([-\d.E+]+) day: Delta E/E_ref = +([\d.]+), changed by +([\d.E+-]+) "
                     r"\(relative\) and dM/dE by +([\d.E+-]+)")
    return [tuple(float(g) for g in m.groups()) for m in pat.finditer(log.read_text())]


print("| β | stops at (d) | ΔE/E_ref there / at 2.5 d | Ṁ peak there / at 2.5 d (M☉/yr at d) "
      "| particle updates, stopped / to 2.5 d |")
print("|---|---|---|---|---|")
for beta in BETAS:
    stop, full = root / f"b{beta}_def", root / f"b{beta}_tight"
    a, b = measure(last_snapshot(stop)), measure(last_snapshot(full))
    ua, ub = timing(stop)[1], timing(full)[1]
    print(f"| {beta} | {a[0]:.3f} | {a[1]:.4f} / {b[1]:.4f} | {a[2]:.3f} at {a[3]:.1f} / {b[2]:.3f} at {b[3]:.1f} "
          f"| {ua} / {ub} = {ua / ub:.3f} |")

print("\nEngine log of the tight runs: t (d), ΔE/E_ref, its relative change and the histogram's change "
      "over the last 0.5 d")
for beta in BETAS:
    rows = logged_changes(root / f"b{beta}_tight.log")
    print(f"\nβ = {beta}:\n\n| t (d) | ΔE/E_ref | ΔE change | dM/dE change |\n|---|---|---|---|")
    for t, s, ds, dh in rows:
        print(f"| {t:.3f} | {s:.4f} | {ds:.2e} | {dh:.2e} |")

print("\nCost, the default test against no test (interleaved, one at a time):\n")
print("| β | CPU s stopped / to 2.5 d | wall s stopped / to 2.5 d | updates stopped / to 2.5 d |")
print("|---|---|---|---|")
for beta in BETAS:
    cs, ws = cpu_seconds(root / f"cpu_b{beta}_stop.log")
    co, wo = cpu_seconds(root / f"cpu_b{beta}_off.log")
    us, uo = timing(root / f"cpu_b{beta}_stop")[1], timing(root / f"cpu_b{beta}_off")[1]
    print(f"| {beta} | {cs:.1f} / {co:.1f} = {cs / co:.2f} | {ws:.1f} / {wo:.1f} = {ws / wo:.2f} "
          f"| {us} / {uo} = {us / uo:.3f} |")
