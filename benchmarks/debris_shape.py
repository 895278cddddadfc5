"""The debris' thickness at the last snapshot of runs on equatorial orbits (paper Fig. 10:
"the relativistic debris is thicker than the Newtonian stream").

For each run directory: time since pericentre, the mass-weighted rms height above the orbital
plane (z; the orbit is equatorial, so the plane is z = 0), the rms height of the 90 % of the
mass nearest the plane, and the radial extent (5-95 % of the mass in r), in units of the
star's radius.

Usage: ./tdek python benchmarks/debris_shape.py RUN_DIR [RUN_DIR ...]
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
    return {"t_hr": h["TimeSincePericentre"] * h["UnitTime_in_s"] / HOUR_S,
            "z_rms": float(np.sqrt(np.sum(m * z * z) / np.sum(m))),
            "z_rms_90": float(np.sqrt(np.sum(m[core] * z[core] ** 2) / np.sum(m[core]))),
            "r_5": float(by_r[int(0.05 * len(r))]), "r_95": float(by_r[int(0.95 * len(r)) - 1])}


def main() -> None:
    for d in sys.argv[1:]:
        s = shape(Path(d))
        print(f"{Path(d).name}: t = {s['t_hr']:.1f} h, z_rms = {s['z_rms']:.3g} R*, z_rms (90 %) = "
              f"{s['z_rms_90']:.3g} R*, r 5-95 % = {s['r_5']:.4g}-{s['r_95']:.4g} R*")


if __name__ == "__main__":
    main()
