"""Fig. 3 (left) of Tejeda et al. (2017), Sec. 4.1.1: the centre of mass of a solar-type star
disrupted by a 1e6 Msun Schwarzschild hole against the geodesic of its initial state.

beta = 1, 5 and 10, KS coordinates, a* = 0, a relaxed star of N particles (the pipeline's
cache), from r0 = 5 r_t to t_end days after pericentre. Plotted: the x-y paths of the centre
of mass (solid), of the core (the N_c = 200 particles initially nearest the CM, dotted) and
the geodesic (dashed), with the tidal radius (dash-dotted circle); and the distance of the
CM and the core from the geodesic over time in units of r_p. Printed and written: that
distance at pericentre (issue 5, item 2: < 1 % of r_p for beta = 1 and 5).

Usage: ./tdek python benchmarks/fig3_trajectories.py [--n 10000] [--t-end 0.3]
       [--out ../docs/results/fig3_trajectories.md] [--figure ../docs/results/figures/fig3_trajectories.png]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from common import cached_relaxed_star, markdown_table, run, tde_namelist
from pytdek import analysis

BETAS = (1.0, 5.0, 10.0)
COLOURS = {1.0: "C0", 5.0: "C2", 10.0: "C1"}


def plot(results: dict, path: Path, n: int) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 6), constrained_layout=True)
    r_t = next(iter(results.values()))["r_t"]
    for beta, tr in results.items():
        c = COLOURS[beta]
        fine = tr["geodesic_fine"]
        ax.plot(tr["cm"][:, 0], tr["cm"][:, 1], "-", color=c, lw=2.4, alpha=0.8, label=f"β = {beta:g}: centre of mass")
        ax.plot(fine[:, 0], fine[:, 1], "k--", lw=1.0,
                label="geodesic of the initial CM" if beta == BETAS[0] else None)
        ax.plot(tr["core"][:, 0], tr["core"][:, 1], ":", color="C3", lw=1.6,
                label="core (200 innermost particles)" if beta == BETAS[-1] else None)
        t = tr["t_days_since_pericentre"]
        r_p = np.linalg.norm(tr["geodesic_fine"], axis=1).min()
        ax2.semilogy(t, np.maximum(tr["deviation_cm"] / r_p, 1e-9), "-", color=c, label=f"β = {beta:g}: CM")
        ax2.semilogy(t, np.maximum(tr["deviation_core"] / r_p, 1e-9), ":", color=c, label=f"β = {beta:g}: core")
    ax.add_patch(Circle((0, 0), r_t, fill=False, ls="-.", color="0.4", lw=1.0, label=f"tidal radius {r_t:.1f} $r_g$"))
    ax.add_patch(Circle((0, 0), 2.0, color="k", label="horizon (2 $r_g$)"))
    lim = 1.6 * r_t
    ax.set_xlim(-lim, 2.6 * r_t)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ [$r_g$]")
    ax.set_ylabel(r"$y$ [$r_g$]")
    ax.set_title(f"Solar-type star, $10^6 M_\\odot$ Schwarzschild hole, KS, N = {n}", fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    ax2.axvline(0.0, color="0.5", lw=0.8, ls="--")
    ax2.axhline(0.01, color="0.5", lw=0.8, ls=":")
    ax2.set_xlabel("time since pericentre [days]")
    ax2.set_ylabel(r"distance from the geodesic / $r_p$")
    ax2.set_title("deviation from the geodesic (dotted line: 1 % of $r_p$)", fontsize=10)
    ax2.legend(fontsize=8, ncol=2)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--t-end", type=float, default=0.3, help="days after pericentre")
    ap.add_argument("--dt-output", type=float, default=0.05, help="days between snapshots")
    ap.add_argument("--rows-per-output", type=int, default=500,
                    help="evolution.csv rows per snapshot interval (run.rows_per_output)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--figure", default=None)
    args = ap.parse_args()
    star_file = cached_relaxed_star(args.n)
    results, rows = {}, []
    with tempfile.TemporaryDirectory() as tmp:
        for beta in BETAS:
            out = Path(tmp) / f"beta{beta:g}"
            wall, _ = run(tde_namelist(out, star_file, "KS", 0.0, beta, args.t_end, dt_output=args.dt_output,
                                       rows_per_output=args.rows_per_output),
                          Path(tmp) / f"w{beta:g}")
            tr = analysis.trajectories(out)
            results[beta] = tr
            i_peri = int(np.argmin(np.abs(tr["t_days_since_pericentre"])))
            r_p = np.linalg.norm(tr["geodesic_fine"], axis=1).min()
            rows.append([f"{beta:g}", f"{r_p:.2f}", f"{tr['t_days_since_pericentre'][i_peri]:+.4f}",
                         f"{tr['deviation_cm'][i_peri] / r_p:.1e}", f"{tr['deviation_core'][i_peri] / r_p:.1e}",
                         f"{tr['deviation_cm'][-1] / r_p:.1e}", f"{tr['deviation_core'][-1] / r_p:.1e}",
                         f"{wall:.0f}"])
            print(rows[-1], flush=True)
        if args.figure:
            plot(results, Path(args.figure), args.n)
    table = markdown_table(["beta", "r_p [r_g]", "row nearest pericentre [d]", "CM − geodesic at pericentre / r_p",
                            "core − geodesic at pericentre / r_p", f"CM − geodesic at +{args.t_end:g} d / r_p",
                            f"core − geodesic at +{args.t_end:g} d / r_p", "wall s"], rows)
    print(table)
    if args.out:
        Path(args.out).write_text(
            f"# Centre of mass against the geodesic (Sec. 4.1.1, Fig. 3 left)\n\n"
            f"N = {args.n}, KS, a* = 0, 1e6 Msun, solar-type star from r0 = 5 r_t to {args.t_end:g} d after "
            f"pericentre, evolution.csv rows every {args.dt_output / args.rows_per_output:g} d.\n\n"
            f"Command: `./tdek python benchmarks/fig3_trajectories.py --n {args.n} --t-end {args.t_end:g} "
            f"--dt-output {args.dt_output:g} --rows-per-output {args.rows_per_output} "
            f"--out {args.out}" + (f" --figure {args.figure}" if args.figure else "") + "`\n\n"
            f"{table}\n\nFigure: `docs/results/figures/fig3_trajectories.png`.\n")


if __name__ == "__main__":
    main()
