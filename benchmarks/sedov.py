"""Sedov–Taylor blast in a cold uniform medium (issue 3, acceptance item 3).

A ball of radius 0.5 cut from an FCC lattice (rho0 = 1, u0 = 1e-6 E/M, at rest) with
E = 1 deposited in the ~64 particles nearest the origin (pytdek.testproblems.sedov_ic,
geometry 'sphere': scene 'gas' is isolated, not periodic), gamma = 5/3, no self-gravity.
At each resolution the engine runs to t_end; the shock radius of each snapshot (outer
half-height of the binned SPH density, pytdek.validation) is compared with
R_s = xi0 (E t^2/rho0)^(1/5), and the density at t_end with the exact similarity
solution (L1 over r < 1.2 R_s). t_end = 0.04 puts R_s = 0.318 at 2.6 h (the coarsest h)
inside the free edge of the ball, whose SPH density deficit reaches 2h inwards.

Writes docs/results/sph_validation.md (section sedov) and docs/results/sedov_density.png.
Run: python benchmarks/sedov.py [--n-side 16 24 32] [--reuse] [--set alpha_min=1 ...]
     (about 8 minutes on 2 cores for 16, 24, 32; --reuse analyses existing runs)
"""

import argparse
from pathlib import Path

import numpy as np

from pytdek import snapshot
from pytdek import testproblems as tp
from pytdek import validation as val

import _record

GAMMA = 5.0 / 3.0
ENERGY = 1.0
RHO0 = 1.0
T_END = 0.04
DT_OUTPUT = 0.01
TARGET_SHOCK = 0.03
L1_RADIUS = 1.2
#: bin width of the shock-radius profile in units of the lattice spacing (m/rho0)^(1/3)
BIN_SPACING = 0.25


def parse_setting(item: str) -> tuple[str, object]:
    """'key=value' of --set: a number, a logical (.true./.false.) or a string."""
    key, _, text = item.partition("=")
    if not key or not text:
        raise SystemExit(f"--set {item!r}: expected KEY=VALUE")
    low = text.strip().lower()
    if low in (".true.", "true", "t"):
        return key.strip(), True
    if low in (".false.", "false", "f"):
        return key.strip(), False
    try:
        return key.strip(), float(text)
    except ValueError:
        return key.strip(), text.strip().strip("'\"")


def run_resolution(n_side: int, out_root: Path, reuse: bool, t_end: float,
                   numerics: dict) -> dict:
    work = out_root / f"n{n_side}"
    out = work / "out"
    work.mkdir(parents=True, exist_ok=True)
    ic = tp.sedov_ic(n_side=n_side, energy=ENERGY, rho0=RHO0, geometry="sphere")
    n = len(ic["pos"])
    wall = None
    if not (reuse and (out / "timing.json").exists()):
        snapshot.write_snapshot(work / "ic.h5", {"Scene": "sedov"}, val.gas_fields(ic))
        nml = val.write_namelist(work / "sedov.nml", {
            "run": {"scene": "gas", "output_dir": str(out), "t_end": t_end, "t_unit": "M",
                    "dt_output": DT_OUTPUT, "dt_checkpoint": 10.0, "overwrite": True},
            "star": {"gamma": GAMMA},
            "particles": {"ic_file": str(work / "ic.h5")},
            "numerics": {"self_gravity": False, **numerics},
        })
        wall = val.run_scene(nml)
    timing = val.read_timing(out)
    spacing = (ic["mass"][0] / RHO0) ** (1.0 / 3.0)
    rows = []
    final = None
    for path in val.snapshots(out):
        header, f = snapshot.read_snapshot(path)
        t = float(header["Time"])
        if t <= 0:
            continue
        r = np.linalg.norm(f["Coordinates"], axis=1)
        shock = val.sedov_shock_radius_sph(r, f["Density"], RHO0, 0.5, BIN_SPACING * spacing)
        r_exact = float(tp.sedov_shock_radius(t, ENERGY, RHO0, GAMMA))
        l1 = val.sedov_density_l1(r, f["Density"], t, ENERGY, RHO0, GAMMA, L1_RADIUS)
        rows.append(dict(t=t, r_exact=r_exact, **shock, l1=l1))
        final = dict(r=r, rho=f["Density"], t=t, h=float(np.median(f["SmoothingLength"])))
    e = val.read_evolution(out)
    e_tot = e["e_kin"] + e["e_therm"]
    kin_frac = {float(t): float(k / (k + u)) for t, k, u in zip(e["t"], e["e_kin"], e["e_therm"])}
    for row in rows:
        row["kin_frac"] = min(kin_frac.items(), key=lambda kv: abs(kv[0] - row["t"]))[1]
    return dict(n_side=n_side, n=n, rows=rows, final=final, wall=wall or timing["total"],
                timing=timing, energy_drift=float(np.abs(e_tot - e_tot[0]).max() / e_tot[0]),
                h_deposit=ic["h_deposit"])


def plot(results, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.5))
    t = results[-1]["final"]["t"]
    rr = np.linspace(0.0, 0.5, 2000)
    ax.plot(rr, tp.sedov_profile(rr, t, ENERGY, RHO0, GAMMA)["rho"], "k-", lw=1.5,
            label="exact (Sedov)")
    for res, colour in zip(results, ("C0", "C1", "C2", "C3")):
        fin = res["final"]
        pick = np.random.default_rng(0).permutation(len(fin["r"]))[:4000]
        ax.plot(fin["r"][pick], fin["rho"][pick], ".", ms=1, color=colour, alpha=0.3)
        c, m, _ = val.binned_profile(fin["r"], fin["rho"], 0.5, 100)
        ax.plot(c, m, "-", color=colour, label=f"SPH N = {res['n']} (binned mean)")
    ax.set_xlabel("r")
    ax.set_ylabel(r"$\rho$")
    ax.set_xlim(0, 0.5)
    ax.set_title(f"Sedov–Taylor, $\\gamma$ = 5/3, t = {t:g}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-side", type=int, nargs="+", default=[16, 24, 32])
    ap.add_argument("--t-end", type=float, default=T_END)
    ap.add_argument("--out", type=Path, default=_record.ROOT / "out" / "bench" / "sedov")
    ap.add_argument("--reuse", action="store_true", help="analyse existing runs")
    ap.add_argument("--section", default="sedov",
                    help="section of docs/results/sph_validation.md (and name of the PNG)")
    ap.add_argument("--note", default="", help="a sentence for the record (e.g. a modified engine)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a &numerics key for all runs, e.g. alpha_min=1 or viscosity_switch=morris_monaghan")
    args = ap.parse_args()
    numerics = dict(parse_setting(item) for item in args.set)

    results = [run_resolution(k, args.out, args.reuse, args.t_end, numerics) for k in args.n_side]

    shock_rows = []
    for res in results:
        for row in res["rows"]:
            shock_rows.append((res["n"], f"{row['t']:.2f}", f"{row['r_exact']:.4f}",
                               f"{row['r_half']:.4f}", f"{100 * (row['r_half'] / row['r_exact'] - 1):+.1f}",
                               f"{row['r_peak']:.4f}", f"{100 * (row['r_peak'] / row['r_exact'] - 1):+.1f}",
                               f"{row['rho_peak']:.2f}", f"{row['l1']:.4f}", f"{row['kin_frac']:.3f}"))
    shock_table = _record.md_table(
        ["N", "t", "R_s exact", "R_s SPH (half height)", "error %", "density peak at",
         "error %", "peak rho", "L1(rho)/rho0", "E_kin/E"], shock_rows)

    kin_exact = val.sedov_kinetic_fraction(GAMMA)
    conv_rows = []
    for i, res in enumerate(results):
        last = res["rows"][-1]
        err = last["r_half"] / last["r_exact"] - 1
        order = ""
        if i > 0:
            prev = results[i - 1]
            order = f"{np.log(prev['rows'][-1]['l1'] / last['l1']) / np.log((res['n'] / prev['n']) ** (1 / 3)):.2f}"
        conv_rows.append((res["n_side"], res["n"], f"{res['final']['h']:.4f}",
                          f"{100 * err:+.2f}", "met" if abs(err) < TARGET_SHOCK else "NOT met",
                          f"{last['l1']:.4f}", order, f"{last['kin_frac']:.3f}", f"{res['energy_drift']:.1e}",
                          res["timing"]["steps"], f"{res['wall']:.0f}"))
    conv_table = _record.md_table(
        ["FCC n_side", "N (ball)", "median h", "R_s error % (t_end)", "< 3 %",
         "L1(rho)/rho0", "order vs previous", f"E_kin/E (exact {kin_exact:.3f})", "max abs(dE/E)", "steps", "wall s"], conv_rows)

    png = _record.RESULTS / f"{args.section}_density.png"
    plot(results, png)
    print(conv_table)
    print()
    print(shock_table)

    t_end = results[-1]["rows"][-1]["t"]
    title = "Sedov–Taylor blast (issue 3, item 3)" if args.section == "sedov" else f"Sedov–Taylor: {args.section}"
    settings = ", ".join(f"{k} = {v}" for k, v in numerics.items())
    settings = f"&numerics set for these runs: {settings}." if settings else ""
    text = f"""## {title}

{_record.provenance()}

{args.note}

{settings}

Set-up: ball of radius 0.5 cut from an FCC lattice, rho0 = 1, E = 1 in the ~64 central
particles (cubic-spline weights), u0 = 1e-6 E/M, gamma = 5/3, no self-gravity, default
numerics unless set above (courant 0.3, cubic spline, eta = 1.2). Exact solution: R_s = xi0 (E t²/rho0)^(1/5),
xi0 = {tp.sedov_xi0(GAMMA):.5f}. The SPH shock radius is the outer half-height radius of
the radially binned SPH density (bins of {BIN_SPACING} lattice spacings; the smoothed jump
crosses half height at the jump); the radius of the density maximum, which sits about
one h behind the shock, is listed too. L1 = mean |rho_i − rho_exact(r_i)| / rho0 over
the particles with r < {L1_RADIUS} R_s. Order = d ln L1 / d ln(N^(−1/3)). E_kin/E is the kinetic share of the blast energy
(evolution.csv), {kin_exact:.3f} in the similarity solution at all times.
Target: shock radius within 3 %; L1 recorded at two or more resolutions.

At t_end = {t_end:g}:

{conv_table}

All snapshots:

{shock_table}

Figure: `docs/results/{args.section}_density.png` (particles and binned mean against the exact
profile at t = {t_end:g}).
"""
    _record.write_section(args.section, text)


if __name__ == "__main__":
    main()
