"""The debris' thickness at the last snapshot of runs on equatorial orbits (paper Fig. 10:
"the relativistic debris is thicker than the Newtonian stream").

For each run directory: time since pericentre, the stream's width and length in the orbital
plane (the mass-weighted standard deviations along the minor and major axes of the x-y
distribution), the mass-weighted rms height above the plane (z; the orbit is equatorial, so
the plane is z = 0), the rms height of the 90 % of the mass nearest the plane, and the radial
extent (5-95 % of the mass in r), in units of the star's radius.

Usage: ./tdek python benchmarks/debris_shape.py RUN_DIR [RUN_DIR ...] [--figure FILE.png]
(--figure: the debris in the orbital plane, one panel per run, as Fig. 10 of the paper)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from pytdek.constants import HOUR_S, RSUN_CM
from pytdek.snapshot import load, snapshot_paths


def shape(run_dir: Path) -> dict:
    snap = load(snapshot_paths(run_dir)[-1])
    h = snap.header
    r_star = h["StarRadius_Rsun"] * RSUN_CM / h["UnitLength_in_cm"]
    m = snap.mass
    z = snap.pos[:, 2] / r_star
    r = np.linalg.norm(snap.pos, axis=1) / r_star
    core = np.argsort(np.abs(z))[: int(0.9 * len(z))]
    by_r = np.sort(r)
    xy = snap.pos[:, :2] / r_star
    centre = np.sum(m[:, None] * xy, axis=0) / np.sum(m)
    d = xy - centre
    cov = (m[:, None, None] * d[:, :, None] * d[:, None, :]).sum(0) / np.sum(m)
    minor, major = np.sqrt(np.linalg.eigvalsh(cov))
    return {"t_hr": h["TimeSincePericentre"] * h["UnitTime_in_s"] / HOUR_S,
            "width": float(minor), "length": float(major),
            "z_rms": float(np.sqrt(np.sum(m * z * z) / np.sum(m))),
            "z_rms_90": float(np.sqrt(np.sum(m[core] * z[core] ** 2) / np.sum(m[core]))),
            "r_5": float(by_r[int(0.05 * len(r))]), "r_95": float(by_r[int(0.95 * len(r)) - 1])}


def figure(run_dirs: list[Path], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cols = min(6, len(run_dirs))
    rows = -(-len(run_dirs) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.6 * rows), squeeze=False)
    for ax, d in zip(axes.flat, run_dirs):
        snap = load(snapshot_paths(d)[-1])
        h = snap.header
        r_star = h["StarRadius_Rsun"] * RSUN_CM / h["UnitLength_in_cm"]
        ax.plot(snap.pos[:, 0] / r_star, snap.pos[:, 1] / r_star, ",", color="k", alpha=0.5)
        ax.set_aspect("equal")
        ax.set_title(d.name.replace("blackhole.", "").replace("orbit.", "").replace("__", ", "), fontsize=6)
        ax.tick_params(labelsize=5)
    for ax in list(axes.flat)[len(run_dirs):]:
        ax.axis("off")
    fig.supxlabel("x / R*", fontsize=7)
    fig.supylabel("y / R*", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=150)


def main() -> None:
    args = sys.argv[1:]
    out = None
    if "--figure" in args:
        i = args.index("--figure")
        out = Path(args[i + 1])
        del args[i:i + 2]
    dirs = [Path(d) for d in args if snapshot_paths(Path(d))]
    for d in dirs:
        s = shape(d)
        print(f"{d.name}: t = {s['t_hr']:.1f} h, width = {s['width']:.4g} R*, length = {s['length']:.4g} R*, "
              f"z_rms = {s['z_rms']:.3g} R*, z_rms (90 %) = "
              f"{s['z_rms_90']:.3g} R*, r 5-95 % = {s['r_5']:.4g}-{s['r_95']:.4g} R*")
    if out:
        figure(dirs, out)


if __name__ == "__main__":
    main()
