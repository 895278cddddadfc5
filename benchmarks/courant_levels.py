"""Courant-step levels of the same-window star (issue 13, section 1): how many particle
updates the block grid gives over the window from the star's initial Courant steps alone,
and how fast that count moves with the step.

The star is the same_window_tde.py star (the unrelaxed stretch-mapped fcc lattice polytrope of
pytdek.star, gamma = 5/3, at rest; seed 11). h and the density come from the engine's own SPH
density (pytdek.sph.density, f2py); the signal speed is the one-sided one of the engine's
Courant step at rest, v_sig,a = max(c_a, max_b c_b) over the neighbours within 2 h_a
(docs/decisions/timestep-criteria.md), c^2 = gamma (gamma - 1) u. The wanted step
courant h / v_sig (solar star, t_dyn = 1592.9 s, in GM/c^3 of a 1e6 Msun hole) is put on the
power-of-two grid window / 2^l (the smallest level whose step does not exceed it), the
limiter (neighbours within one level) is applied, and the mean of window / step is printed:
the updates per particle of a window in which nothing moves. Then the same with every step
scaled by s, which shows how the count depends on the step near the level boundaries.

Usage: ./tdek python benchmarks/courant_levels.py [--n 103806] [--courant 0.3] [--window 60]
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.spatial import cKDTree

from pytdek import sph, star
from pytdek.constants import C_CGS, GM_SUN_CGS, RSUN_CM

T_DYN_SUN_S = (RSUN_CM**3 / GM_SUN_CGS) ** 0.5      # the star's time unit, sqrt(R_sun^3 / (G M_sun))
GM_OVER_C3_1E6_S = 1.0e6 * GM_SUN_CGS / C_CGS**3   # GM/c^3 of a 1e6 Msun hole
GAMMA = 5.0 / 3.0
SCALES = (0.97, 0.98, 0.99, 1.0, 1.01, 1.02, 1.03, 1.05, 1.1, 1.2, 1.5, 2.0)


def grid_levels(dt, window, neighbours):
    """Block levels of the wanted steps dt on the grid window / 2^l, with the limiter."""
    level = np.maximum(0, np.ceil(np.log2(window / dt) - 1e-12)).astype(int)
    while True:
        limited = np.maximum(level, np.array([level[j].max() for j in neighbours]) - 1)
        if np.array_equal(limited, level):
            return level
        level = limited


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=103806)
    ap.add_argument("--courant", type=float, default=0.3)
    ap.add_argument("--window", type=float, default=60.0, help="window in GM/c^3")
    args = ap.parse_args()
    ic = star.polytrope_particles(args.n, gamma=GAMMA, seed=11)
    _, h = sph.density(ic["pos"], ic["mass"])
    c = np.sqrt(GAMMA * (GAMMA - 1.0) * ic["u"])
    neighbours = cKDTree(ic["pos"]).query_ball_point(ic["pos"], 2.0 * h)
    v_sig = np.array([max(c[i], c[j].max()) for i, j in enumerate(neighbours)])
    dt = args.courant * h / v_sig * (T_DYN_SUN_S / GM_OVER_C3_1E6_S)
    level = grid_levels(dt, args.window, neighbours)
    print(f"N = {args.n}, courant {args.courant}, window {args.window} M: wanted step "
          f"min {dt.min():.3f} M, median {np.median(dt):.3f} M")
    print("particles per level:", {int(k): int(v) for k, v in enumerate(np.bincount(level)) if v})
    print("| step scaled by | updates per particle |")
    print("|---|---|")
    for s in SCALES:
        lv = grid_levels(dt * s, args.window, neighbours)
        print(f"| {s:.2f} | {np.mean(2.0 ** lv):.2f} |")


if __name__ == "__main__":
    main()
