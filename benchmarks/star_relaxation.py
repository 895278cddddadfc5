"""Relaxed solar-type gamma = 5/3 stars and their equilibrium (issue 4, items 2, 3, 4).

For each N: place the polytrope (pytdek.star.polytrope_particles, stretched FCC lattice),
relax it with scene 'relax' as the star cache does (at most 10 t_dyn) with `--method`:
`shift` (the engine's default: displacement at rest, stop at the rms shift per iteration
< shift_stop) or `damped` (damping 2 per t_dyn, stop at E_kin/|E_grav| < 1e-4 after
3 t_dyn), then evolve the relaxed star for 20 t_dyn without damping. Measured against
Lane–Emden n = 1.5 (G = M* = R* = 1):

- relaxed star: mass-weighted L1 of the density inside 0.9 R* (< 5 %), central density
  (< 5 %), gravitational energy against -3/(5-n) = -6/7 (< 2 %), wall time to relax;
- 20 t_dyn undamped: central density drift (< 2 %), total energy drift (< 0.5 %),
  mass fraction inside 1.1 R* (>= 99.9 %).

Writes docs/results/sph_validation.md (section star; with `--method shift` the section
relaxation-fast-shift of docs/results/relaxation-fast.md) and
docs/results/star_profile.png; with `--compare` both methods, one after the other in one
sitting, into docs/results/relaxation-fast.md (and relaxation-fast_profile.png).
Run: python benchmarks/star_relaxation.py [--n 10000 100000] [--method shift|damped]
     [--compare] [--reuse]
"""

import argparse
import resource
from pathlib import Path

import numpy as np

from pytdek import snapshot, star
from pytdek import validation as val

import _record

GAMMA = 5.0 / 3.0
RELAX_TDYN = 10.0
EQUILIBRIUM_TDYN = 20.0
DAMPING = 2.0  # the engine default (docs/decisions/star-relaxation.md)
EKIN_STOP = 1e-4
SHIFT_STOP = None  # None: the engine's default
#: --isentropic: damped relaxation after the entropy reset, in t_dyn
RESET_RELAX_TDYN = 3.0
TARGETS = dict(profile=0.05, central=0.05, e_grav=0.02, central_drift=0.02,
               energy_drift=0.005, mass_inside=0.999)


def groups(out, ic_file, t_end_tdyn, damping, ekin_stop, numerics, method="damped"):
    t = val.SOLAR_TDYN_S
    g = {"run": {"scene": "relax", "output_dir": str(out), "t_end": t_end_tdyn * t,
                 "t_unit": "s", "dt_output": t, "dt_checkpoint": 100 * t, "overwrite": True},
         "star": {"mass_msun": 1.0, "radius_rsun": 1.0, "gamma": GAMMA, "ic_file": str(ic_file)},
         "relax": {"method": method, "damping": damping, "ekin_stop": ekin_stop}}
    if method == "shift" and SHIFT_STOP is not None:
        g["relax"]["shift_stop"] = SHIFT_STOP
    if numerics:
        g["numerics"] = numerics
    return g


def equilibrium_groups(out, ic_file, t_end_tdyn, numerics):
    """The relaxed star alone with the full energy equation (scene 'gas', what a tde run
    evolves; scene 'relax' would keep the entropy fixed), in its own units: t_dyn = 1."""
    g = {"run": {"scene": "gas", "output_dir": str(out), "t_end": t_end_tdyn, "t_unit": "M",
                 "dt_output": 1.0, "dt_checkpoint": 100.0, "overwrite": True},
         "star": {"gamma": GAMMA},
         "particles": {"ic_file": str(ic_file)}}
    if numerics:
        g["numerics"] = numerics
    return g


def isentropic_copy(relaxed: Path, path: Path, prof: dict) -> Path:
    """The relaxed star with u reset to the polytrope's entropy at the SPH density,
    u = K rho^(gamma-1)/(gamma-1), K = P/rho^gamma of Lane–Emden."""
    header, f = snapshot.read_snapshot(relaxed)
    f = dict(f)
    f["InternalEnergy"] = prof["k_poly"] * f["Density"] ** (GAMMA - 1.0) / (GAMMA - 1.0)
    return snapshot.write_snapshot(path, header, f)


def child_cpu_seconds() -> float:
    """user + system CPU seconds of the finished child processes (the engine runs)"""
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def run_star(n: int, out_root: Path, reuse: bool, numerics: dict, skip_equilibrium: bool,
             isentropic: bool = False, method: str = "damped") -> dict:
    base = out_root / f"n{n}"
    work = out_root / f"n{n}_isentropic" if isentropic else base
    if method == "shift":
        work = out_root / f"n{n}_shift"
    work.mkdir(parents=True, exist_ok=True)
    relax_out, eq_out = work / "relax", work / "equilibrium"
    walls = {}
    if isentropic and not (reuse and (relax_out / "relaxed_star.h5").exists()):
        if not (base / "relax" / "relaxed_star.h5").exists():
            run_star(n, out_root, reuse, numerics, True)
        isentropic_copy(base / "relax" / "relaxed_star.h5", work / "reset.h5",
                        star.polytrope_profile(GAMMA))
        walls["relax"] = val.run_scene(val.write_namelist(
            work / "relax.nml", groups(relax_out, work / "reset.h5", RESET_RELAX_TDYN, DAMPING,
                                       0.0, numerics)))
    elif not (reuse and (relax_out / "relaxed_star.h5").exists()):
        val.placed_star(work / "placed.h5", n)
        cpu0 = child_cpu_seconds()
        walls["relax"] = val.run_scene(val.write_namelist(
            work / "relax.nml", groups(relax_out, work / "placed.h5", RELAX_TDYN, DAMPING,
                                       EKIN_STOP, numerics, method)))
        (work / "relax_cpu_seconds.txt").write_text(f"{child_cpu_seconds() - cpu0:.1f}\n")
    if not skip_equilibrium and not (reuse and (eq_out / "timing.json").exists()):
        walls["equilibrium"] = val.run_scene(val.write_namelist(
            work / "equilibrium.nml", equilibrium_groups(eq_out, relax_out / "relaxed_star.h5",
                                                         EQUILIBRIUM_TDYN, numerics)))
    prof = star.polytrope_profile(GAMMA)
    _, relaxed = snapshot.read_snapshot(relax_out / "relaxed_star.h5")
    e_relax = val.read_evolution(relax_out)
    res = dict(n=n, method=method, prof=prof, relaxed=relaxed,
               relax_wall=walls.get("relax", val.read_timing(relax_out)["total"]),
               relax_tdyn=float(e_relax["t"][-1]),  # evolution.csv: code time, t_dyn = 1
               relax_steps=val.read_timing(relax_out)["steps"],
               relax_cpu=(float((work / "relax_cpu_seconds.txt").read_text())
                          if (work / "relax_cpu_seconds.txt").exists() else float("nan")),
               profile=val.star_profile_l1(relaxed, prof),
               central=val.central_density(relaxed, prof),
               e_grav=float(e_relax["e_grav"][-1]),
               e_grav_pot=float(0.5 * np.sum(relaxed["Masses"] * relaxed["Potential"])),
               ekin_ratio=float(e_relax["e_kin"][-1] / abs(e_relax["e_grav"][-1])))
    if (eq_out / "timing.json").exists() and not skip_equilibrium:
        snaps = val.snapshots(eq_out)
        rho_c, inside, t = [], [], []
        for path in snaps:
            header, f = snapshot.read_snapshot(path)
            t.append(float(header["Time"]))
            rho_c.append(val.central_density(f, prof)["sph"])
            inside.append(val.mass_fraction_inside(f, 1.1))
        rho_c = np.array(rho_c)
        res.update(eq_wall=walls.get("equilibrium", val.read_timing(eq_out)["total"]),
                   eq_t=np.array(t), eq_rho_c=rho_c,
                   central_drift=float(np.abs(rho_c / rho_c[0] - 1).max()),
                   # secular part: least-squares line through rho_c(t)/rho_c(0) - 1, its change
                   # over the run; and the scatter about that line (the oscillation)
                   central_trend=float(np.polyfit(t, rho_c / rho_c[0] - 1, 1)[0] * (t[-1] - t[0])),
                   central_scatter=float(np.std(rho_c / rho_c[0] - 1
                                                - np.polyval(np.polyfit(t, rho_c / rho_c[0] - 1, 1), t))),
                   central_final=float(rho_c[-1] / rho_c[0] - 1),
                   energy=val.star_energy_drift(eq_out),
                   mass_inside_min=float(min(inside)), mass_inside_final=float(inside[-1]),
                   eq_last=snapshot.read_snapshot(snaps[-1])[1],
                   eq_tdyn=float(val.read_evolution(eq_out)["t"][-1]))
    return res


def plot(results, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    prof = results[0]["prof"]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(prof["r"], prof["rho"], "k-", lw=1.5, label="Lane–Emden n = 1.5")
    for res, colour in zip(results, ("C0", "C1", "C2", "C3", "C4", "C5")):
        f = res["relaxed"]
        r = np.linalg.norm(f["Coordinates"], axis=1)
        pick = np.random.default_rng(0).permutation(len(r))[:5000]
        ax.plot(r[pick], f["Density"][pick], ".", ms=1.5, color=colour, alpha=0.4,
                label=f"relaxed ({res['method']}), N = {res['n']}")
        if "eq_last" in res:
            g = res["eq_last"]
            rr = np.linalg.norm(g["Coordinates"] - g["Coordinates"].mean(0), axis=1)
            c, m, _ = val.binned_profile(rr, g["Density"], 1.1, 44)
            ax.plot(c, m, "-", color=colour, lw=1,
                    label=f"N = {res['n']} ({res['method']}) after {res['eq_tdyn']:.0f} t_dyn undamped (binned)")
    ax.axvline(0.9, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("r / R*")
    ax.set_ylabel(r"$\rho$  [M*/R*³]")
    ax.set_xlim(0, 1.15)
    ax.set_title("Relaxed γ = 5/3 solar-type star: SPH density vs Lane–Emden")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def main():
    global EKIN_STOP, DAMPING, SHIFT_STOP
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[10_000])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a &numerics key for all runs, e.g. courant=0.2")
    ap.add_argument("--no-equilibrium", type=int, nargs="*", default=[], metavar="N",
                    help="relax these N only (no 20 t_dyn run)")
    ap.add_argument("--out", type=Path, default=_record.ROOT / "out" / "bench" / "star")
    ap.add_argument("--reuse", action="store_true", help="analyse existing runs")
    ap.add_argument("--damping", type=float, default=None,
                    help=f"relaxation damping per t_dyn (default {DAMPING:g}, the engine's)")
    ap.add_argument("--ekin-stop", type=float, default=None,
                    help=f"relaxation stop on E_kin/abs(E_grav) (default {EKIN_STOP:g}, the engine's)")
    ap.add_argument("--method", choices=("shift", "damped"), default="shift",
                    help="relaxation method (&relax method; default shift, the engine's)")
    ap.add_argument("--shift-stop", type=float, default=None,
                    help="method shift: &relax shift_stop (default: the engine's)")
    ap.add_argument("--compare", action="store_true",
                    help="both methods, damped then shift, for each N in one sitting; "
                         "writes docs/results/relaxation-fast.md")
    ap.add_argument("--isentropic", action="store_true",
                    help="experiment: reset u of the relaxed star to the polytrope's entropy at "
                         "the SPH density, relax 3 t_dyn more, then the equilibrium run")
    args = ap.parse_args()
    numerics = {k: float(v) for k, v in (s.split("=", 1) for s in args.set)}
    if args.damping is not None:
        DAMPING = args.damping
    if args.ekin_stop is not None:
        EKIN_STOP = args.ekin_stop
    SHIFT_STOP = args.shift_stop
    methods = ("damped", "shift") if args.compare else (args.method,)

    results = [run_star(n, args.out, args.reuse, numerics, n in args.no_equilibrium, args.isentropic, method)
               for n in args.n for method in methods]
    e_an = star.binding_energy_analytic(1.5)
    rows = []
    for r in results:
        c = r["central"]
        rows.append((r["n"], r["method"], f"{100 * r['profile']['sph']:.2f} ({verdict(r['profile']['sph'] < TARGETS['profile'])})",
                     f"{100 * r['profile']['shells']:.2f}",
                     f"{100 * (c['sph'] / c['le'] - 1):+.2f} ({verdict(abs(c['sph'] / c['le'] - 1) < TARGETS['central'])})",
                     f"{100 * (c['sph'] / c['rho_c'] - 1):+.2f}",
                     f"{r['e_grav']:.4f}, {100 * (r['e_grav'] / e_an - 1):+.2f} % ({verdict(abs(r['e_grav'] / e_an - 1) < TARGETS['e_grav'])})",
                     f"{r['e_grav_pot']:.4f}",
                     f"{r['relax_tdyn']:.1f}", f"{r['ekin_ratio']:.1e}", r["relax_steps"],
                     f"{r['relax_wall']:.0f}", f"{r['relax_cpu']:.0f}"))
    relax_table = _record.md_table(
        ["N", "method", "L1 SPH rho, r < 0.9 R* %", "L1 shell-counted %",
         "rho_c: SPH / LE at same r − 1, %", "SPH / rho_c(LE) − 1, %",
         f"E_grav (analytic {e_an:.4f})", "½ Σ m φ (snapshot)", "relaxed for t_dyn (shift: iteration clock)",
         "E_kin/abs(E_grav) at end", "steps (shift: iterations)", "wall s to relax",
         "CPU s to relax (user + system)"], rows)
    eq_rows = []
    for r in results:
        if "energy" not in r:
            eq_rows.append((r["n"], r["method"], "not run", "", "", "", "", ""))
            continue
        eq_rows.append((r["n"], r["method"], f"{r['eq_tdyn']:.1f}",
                        f"{100 * r['central_drift']:.2f} (final {100 * r['central_final']:+.2f}) ({verdict(r['central_drift'] < TARGETS['central_drift'])})",
                        f"{100 * r['central_trend']:+.2f} ({verdict(abs(r['central_trend']) < TARGETS['central_drift'])}), "
                        f"scatter {100 * r['central_scatter']:.2f}",
                        f"{100 * r['energy']['max']:.3f} (final {100 * r['energy']['final']:+.3f}) ({verdict(r['energy']['max'] < TARGETS['energy_drift'])})",
                        f"{100 * r['mass_inside_min']:.3f} (final {100 * r['mass_inside_final']:.3f}) ({verdict(r['mass_inside_min'] >= TARGETS['mass_inside'])})",
                        f"{r['eq_wall']:.0f}"))
    eq_table = _record.md_table(
        ["N", "relaxed by", "t_dyn run", "max central density excursion % (< 2)",
         "central density trend over the run % (< 2), and rms scatter about it %",
         "max total energy drift % (< 0.5)",
         "min mass inside 1.1 R* % (≥ 99.9)", "wall s"], eq_rows)
    section = ("star_isentropic" if args.isentropic else "relaxation-fast" if args.compare
               else "relaxation-fast-shift" if args.method == "shift" else "star")
    png = _record.RESULTS / f"{section}_profile.png"
    plot(results, png)
    print(relax_table)
    print()
    print(eq_table)

    numerics_text = ", ".join(f"{k} = {v:g}" for k, v in numerics.items()) or "default numerics"
    title = ("Relaxed stars, experiment: entropy reset after relaxation" if args.isentropic
             else "Relaxation by displacement against damped relaxation, in one sitting (issue 13, item 4)"
             if args.compare else "Relaxation by displacement (method shift)" if args.method == "shift"
             else "Relaxed solar-type stars, gamma = 5/3 (issue 4, items 2, 3, 4)")
    reset_text = (f"**Experiment (`--isentropic`)**: the relaxed star below is the standard one "
                  f"with u reset to u = K rho_SPH^(gamma−1)/(gamma−1) (K of Lane–Emden), then "
                  f"relaxed {RESET_RELAX_TDYN:g} t_dyn more with damping; the 'relaxed for' and wall "
                  f"columns count only that second relaxation.\n" if args.isentropic else "")
    shift_text = (f"method `shift` with shift_stop = {SHIFT_STOP:g}" if SHIFT_STOP is not None
                  else "method `shift` with the engine's shift_stop")
    damped_text = (f"method `damped` with damping = {DAMPING} per t_dyn, ekin_stop = {EKIN_STOP:g} "
                   f"(not before 3 t_dyn)")
    methods_text = " and, separately, ".join(shift_text if m == "shift" else damped_text for m in methods)
    text = f"""## {title}

{_record.provenance()}

{reset_text}
Set-up: `pytdek.star.polytrope_particles(N)` (stretched FCC lattice), scene `relax` with
{methods_text}, at most
{RELAX_TDYN:g} t_dyn (as the star cache does), {numerics_text}; then the relaxed star
for {EQUILIBRIUM_TDYN:g} t_dyn without damping and with the full energy equation (scene `gas`,
as a disruption run evolves it; scene `relax` would hold the entropy fixed). Solar star: t_dyn = {val.SOLAR_TDYN_S:.1f} s;
all figures in G = M* = R* = 1. Lane–Emden n = 1.5: rho_c = {results[0]['prof']['rho_c']:.4f},
E_grav = −6/7. Central density = mean SPH density of the particles inside 0.1 R*,
compared with the mean Lane–Emden density at the same radii (LE falls by ≈ 3 % from
r = 0 to 0.1 R*) and with rho_c itself. L1 = Σ m_i abs(rho_i/rho_LE(r_i) − 1) / Σ m_i over
r < 0.9 R* (SPH density), and the same for the shell-counted density (20 shells).
E_grav is the engine's tree energy (evolution.csv), also ½ Σ m φ from the snapshot.
The excursion and energy-drift figures are maxima over the snapshots (every t_dyn)
against the first; the trend is the change over the run of the least-squares line through
rho_c(t)/rho_c(0) − 1 (the secular part), the scatter the rms about that line (the
oscillation of the core).

Relaxed star:

{relax_table}

{EQUILIBRIUM_TDYN:g} t_dyn without damping:

{eq_table}

Figure: `docs/results/{section}_profile.png`.
"""
    _record.write_section(section, text,
                          _record.RESULTS / "relaxation-fast.md" if section.startswith("relaxation-fast")
                          else _record.RECORD)


if __name__ == "__main__":
    main()
