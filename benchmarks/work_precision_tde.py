"""Work against precision of whole disruptions: the cost of a run (wall time, particle
updates per particle) against its errors, over a grid of the timestep and tree settings.

A solar-type star (the pipeline's relaxed star of N particles), a 1e6 Msun hole, parabolic
orbits from r0 = 5 r_t to the time at which the Newtonian orbit is back at r0 (t_back after
pericentre), beta = 1 and 5, Kerr-Schild a* = 0 and Newtonian. Each setting changes one key
of &numerics from the defaults (courant, eta_force, limiter_levels, theta_open,
kick_tolerance, eta_orbit, hole_substeps); `reference` is the tightest setting of all of them at once.

Errors of a run:
- energy: |E(t_back) - E(0)| / |E_star(0)| (and its largest value over the snapshots, which
  in leapfrog is the bounded excursion at pericentre), with
  E = sum m (eps + u) + E_self (eps: the specific orbital energy of pytdek's analysis, E - 1
  in KS, v^2/2 - 1/r Newtonian; E_self = sum m pot / 2) and E_star = the star's own binding
  energy (internal kinetic + thermal + self-gravity). Exactly conserved by the Newtonian
  equations. In KS and BL, E adds the fluid's terms of the Killing energy
  -int T^t_t sqrt(-g) d^3x = sum m [(1 + gamma u)(1 + eps) - (gamma - 1) u / Gamma] beyond
  sum m (eps + u): sum m [gamma u eps + (gamma - 1) u (1 - 1/Gamma)] (the pressure's work
  against the star's Gamma; the Newtonian self-gravity keeps its Newtonian energy, so E is
  still not an exact constant of the method). Without them (`newtonian_limit=True`) the
  measure itself drifts by about 1e-4 |E_star| over the first 60 M of a beta = 1 fall
  (docs/results/same-window-tde.md);
- the centre of mass against the geodesic (Kepler orbit) of the initial state, at
  pericentre and at t_back, in r_p;
- Delta E / E_ref and the self-bound fraction at t_back against the reference run's.

Usage:
    ./tdek python benchmarks/work_precision_tde.py [--n 2000] [--betas 1 5] [--coords KS newtonian]
        [--settings default courant=0.45 ...] [--engine PATH --label NAME] [--jobs 2]
        [--csv FILE] [--figure FILE] [--out FILE.md]

Rows are appended to --csv (one line per run, so several invocations - other N, another
engine - build one table); --figure and --out redraw from the whole CSV.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import cached_relaxed_star, markdown_table  # noqa: E402

from pytdek import analysis, boundness, orbits  # noqa: E402
from pytdek.constants import C_CGS, DAY_S, G_CGS, MSUN_G  # noqa: E402
from pytdek.engine import engine_path  # noqa: E402
from pytdek.snapshot import load, snapshot_paths  # noqa: E402

BH_MASS_MSUN = 1.0e6
R0_RT = 5.0
#: the star's adiabatic index (every star of these benchmarks), for the energy's fluid terms
GAMMA = 5.0 / 3.0
#: snapshots over the window (the energy error is also given as the largest over them); every
#: output is a synchronisation point of all particles, so they must be rarer than the longest
#: steps (about 70 GM/c^3 at r0 here) not to shorten them: 24 give 150-180 GM/c^3
N_OUTPUTS = 24
#: evolution.csv rows per output: each row is a synchronisation point too, so 1
ROWS_PER_OUTPUT = 1

#: one &numerics change per setting; 'reference' is every tightest value together
SETTINGS = {
    "default": {},
    "courant=0.15": {"courant": 0.15},
    "courant=0.2": {"courant": 0.2},
    "courant=0.4": {"courant": 0.4},
    "courant=0.5": {"courant": 0.5},
    "eta_force=0.15": {"eta_force": 0.15},
    "eta_force=0.5": {"eta_force": 0.5},
    "limiter_levels=2": {"limiter_levels": 2},
    "theta_open=0.3": {"theta_open": 0.3},
    "theta_open=0.6": {"theta_open": 0.6},
    "theta_open=0.7": {"theta_open": 0.7},
    "kick_tolerance=1e-8": {"kick_tolerance": 1.0e-8},
    "eta_orbit=0.01": {"eta_orbit": 0.01},
    "eta_orbit=0.014": {"eta_orbit": 0.014},
    "courant=0.4,eta_orbit=0.01": {"courant": 0.4, "eta_orbit": 0.01},
    "eta_orbit=0.04": {"eta_orbit": 0.04},
    "courant=0.4,eta_force=0.4": {"courant": 0.4, "eta_force": 0.4},
    "hole_substeps=off": {"hole_substeps": False},
    "hole_substeps=off,eta_orbit=0.01": {"hole_substeps": False, "eta_orbit": 0.01},
    "reference": {"courant": 0.15, "eta_force": 0.15, "theta_open": 0.3, "kick_tolerance": 1.0e-13,
                  "eta_orbit": 0.01},
}

COLUMNS = ["engine", "n", "beta", "coords", "setting", "wall_s", "updates_per_particle", "energy_error",
           "energy_error_max",
           "cm_peri_rp", "cm_back_rp", "delta_e", "self_bound", "t_back_days"]


def t_back_days(beta: float) -> float:
    """Time from pericentre to r0 on the Newtonian parabola: sqrt(2 r_p^3/GM) (xi + xi^3/3),
    xi = tan(nu/2) = sqrt(r0/r_p - 1)."""
    r_t = orbits.tidal_radius(BH_MASS_MSUN, 1.0, 1.0)
    r_p = r_t / beta
    xi = math.sqrt(R0_RT * r_t / r_p - 1.0)
    t_code = math.sqrt(2.0 * r_p**3) * (xi + xi**3 / 3.0)
    gm_c3 = G_CGS * BH_MASS_MSUN * MSUN_G / C_CGS**3
    return t_code * gm_c3 / DAY_S


def namelist(out: Path, star_file: Path, beta: float, coords: str, numerics: dict) -> str:
    t_end = t_back_days(beta)
    def text(v):
        return (".true." if v else ".false.") if isinstance(v, bool) else f"'{v}'" if isinstance(v, str) else repr(v)
    extra = " ".join(f"{k} = {text(v)}" for k, v in numerics.items())
    return (f"&run scene = 'tde' output_dir = '{out}' t_end = {t_end:.10g} t_unit = 'day'\n"
            f"     dt_output = {t_end * 1.02 / N_OUTPUTS:.10g} dt_checkpoint = 100.0 overwrite = .true.\n"
            f"     rows_per_output = {ROWS_PER_OUTPUT} /\n"
            f"&blackhole mass_msun = {BH_MASS_MSUN} spin = 0.0 coords = '{coords}' /\n"
            f"&star mass_msun = 1.0 radius_rsun = 1.0 ic_file = '{star_file}' /\n"
            f"&orbit beta = {beta} r0_rt = {R0_RT} /\n"
            + (f"&numerics {extra} /\n" if extra else ""))


def total_energy(snap_path, newtonian_limit: bool = False) -> tuple[float, float]:
    """(E, E_star) of the module docstring."""
    snap = load(snap_path)
    m, u, pot = snap.mass, snap.fields["InternalEnergy"], snap.fields["Potential"]
    eps, _, _ = boundness.specific_constants(snap)
    e_self = 0.5 * float(np.sum(m * pot))
    e_fluid = 0.0
    if snap.coords in ("BL", "KS") and not newtonian_limit:
        lorentz = snap.fields["LorentzFactor"]
        e_fluid = float(np.sum(m * (GAMMA * u * eps + (GAMMA - 1.0) * u * (1.0 - 1.0 / lorentz))))
    vel = snap.fields["Velocities"]
    vcm = np.sum(m[:, None] * vel, axis=0) / np.sum(m)
    e_int = 0.5 * float(np.sum(m * np.sum((vel - vcm) ** 2, axis=1)))
    return float(np.sum(m * (eps + u))) + e_fluid + e_self, e_int + float(np.sum(m * u)) + e_self


def measure(out: Path) -> dict:
    snaps = snapshot_paths(out)
    e0, e_star = total_energy(snaps[0])
    errors = [abs(total_energy(s)[0] - e0) / abs(e_star) for s in snaps[1:]]
    tr = analysis.trajectories(out)
    r_p = np.linalg.norm(tr["geodesic_fine"], axis=1).min()
    i_peri = int(np.argmin(np.abs(tr["t_days_since_pericentre"])))
    timing = json.loads((out / "timing.json").read_text())
    n = load(snaps[0]).mass.size
    return {"updates_per_particle": timing["particle_updates"] / n, "energy_error": errors[-1],
            "energy_error_max": max(errors),
            "cm_peri_rp": tr["deviation_cm"][i_peri] / r_p, "cm_back_rp": tr["deviation_cm"][-1] / r_p,
            "delta_e": boundness.energy_spread(snaps[-1]),
            "self_bound": boundness.self_bound_fraction(snaps[-1])}


def one_run(engine: str, label: str, n: int, star_file: Path, beta: float, coords: str, setting: str,
            workdir: Path) -> dict:
    out = workdir / f"{label}_n{n}_b{beta:g}_{coords}_{setting}".replace("=", "-").replace(",", "_")
    nml = out.parent / (out.name + ".nml")   # not with_suffix: a label such as 0.6.3 holds dots
    nml.write_text(namelist(out, star_file, beta, coords, SETTINGS[setting]))
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    t0 = time.perf_counter()
    p = subprocess.run([engine, str(nml)], capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"{nml}: engine failed ({p.returncode}): {p.stderr[-2000:]}")
    row = {"engine": label, "n": n, "beta": beta, "coords": coords, "setting": setting, "wall_s": wall,
           "t_back_days": t_back_days(beta)}
    row.update(measure(out))
    print(" ".join(f"{k}={row[k]:.4g}" if isinstance(row[k], float) else f"{k}={row[k]}" for k in COLUMNS),
          flush=True)
    return row


def read_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open() as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k in COLUMNS:
            if k not in ("engine", "coords", "setting"):
                r[k] = float(r[k])
    return rows


def with_reference_errors(rows: list[dict]) -> list[dict]:
    """Adds delta_e_error (relative) and self_bound_error (absolute) against the reference run of
    the same engine, N, beta and coords (rows without one get NaN)."""
    refs = {(r["engine"], r["n"], r["beta"], r["coords"]): r for r in rows if r["setting"] == "reference"}
    for r in rows:
        ref = refs.get((r["engine"], r["n"], r["beta"], r["coords"]))
        if ref is None:     # another engine's run: against this N's reference of any engine
            ref = next((v for k, v in refs.items() if k[1:] == (r["n"], r["beta"], r["coords"])), None)
        r["delta_e_error"] = abs(r["delta_e"] / ref["delta_e"] - 1.0) if ref else math.nan
        r["self_bound_error"] = abs(r["self_bound"] - ref["self_bound"]) if ref else math.nan
    return rows


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cases = sorted({(r["n"], r["beta"], r["coords"]) for r in rows})
    measures = [("energy_error", "energy error |ΔE_tot/E_star| at t_back (Newtonian)"), ("cm_peri_rp", "CM − geodesic at pericentre / r_p"),
                ("delta_e_error", "|ΔE/E_ref − reference| / reference")]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    markers = "osD^v<>p"
    for (ax, (key, title)) in zip(axes, measures):
        for ic, case in enumerate(cases):
            if key == "energy_error" and case[2] != "newtonian":
                continue    # not a constant of the KS equations (module docstring)
            sel = [r for r in rows if (r["n"], r["beta"], r["coords"]) == case and r["setting"] != "reference"
                   and np.isfinite(r[key]) and r[key] > 0]
            if not sel:
                continue
            for r in sel:
                colour = "C3" if r["setting"] == "default" and r["engine"] == "tdek" else (
                    "k" if r["engine"] != "tdek" else f"C{ic % 3}")
                ax.loglog(r["updates_per_particle"], r[key], markers[ic % len(markers)], color=colour,
                          ms=8 if r["setting"] == "default" else 5, alpha=0.85)
                if r["engine"] == "tdek" and r["setting"] != "default":
                    ax.annotate(r["setting"], (r["updates_per_particle"], r[key]), fontsize=5, alpha=0.7)
            ax.plot([], [], markers[ic % len(markers)], color=f"C{ic % 3}",
                    label=f"N = {case[0]:g}, β = {case[1]:g}, {case[2]}")
        ax.set_xlabel("particle updates per particle")
        ax.set_title(title, fontsize=10)
    for ax in axes:
        ax.plot([], [], "o", color="C3", ms=8, label="default (red)")
        ax.plot([], [], "o", color="k", label="previous engine's default (black)")
        ax.legend(fontsize=6)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def table(rows: list[dict]) -> str:
    out = []
    for r in sorted(rows, key=lambda r: (r["n"], r["beta"], r["coords"], r["engine"] != "tdek", r["setting"])):
        out.append([r["engine"], f"{r['n']:g}", f"{r['beta']:g}", r["coords"], r["setting"],
                    f"{r['wall_s']:.0f}", f"{r['updates_per_particle']:.1f}", f"{r['energy_error']:.1e}",
                    f"{r['cm_peri_rp']:.1e}", f"{r['cm_back_rp']:.1e}", f"{r['delta_e']:.3f}",
                    f"{r['delta_e_error']:.1e}", f"{r['self_bound']:.3f}", f"{r['self_bound_error']:.3f}"])
    return markdown_table(["engine", "N", "β", "coords", "setting", "wall s", "updates/particle", "energy err",
                           "CM−geo peri / r_p", "CM−geo back / r_p", "ΔE/E_ref", "vs ref", "f_bound",
                           "vs ref"], out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[2000])
    ap.add_argument("--betas", type=float, nargs="+", default=[1.0, 5.0])
    ap.add_argument("--coords", nargs="+", default=["KS", "newtonian"])
    ap.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    ap.add_argument("--engine", default=None, help="engine binary (default: this checkout's)")
    ap.add_argument("--label", default="tdek", help="engine label in the table (default: tdek)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once (each OMP_NUM_THREADS threads)")
    ap.add_argument("--workdir", default=None, help="keep the runs here (default: a temporary folder)")
    ap.add_argument("--csv", default="work_precision_tde.csv")
    ap.add_argument("--figure", default=None)
    ap.add_argument("--out", default=None, help="markdown table of the whole CSV")
    args = ap.parse_args()
    engine = args.engine or str(engine_path())
    csv_path = Path(args.csv)
    with tempfile.TemporaryDirectory() as tmp:
        if args.workdir:
            tmp = args.workdir
            Path(tmp).mkdir(parents=True, exist_ok=True)
        jobs = [(n, cached_relaxed_star(n), b, c, s) for n in args.n for b in args.betas for c in args.coords
                for s in args.settings]
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            futures = [pool.submit(one_run, engine, args.label, n, star, b, c, s, Path(tmp)) for n, star, b, c, s in jobs]
            for fut in futures:
                row = fut.result()
                new = not csv_path.exists()
                with csv_path.open("a", newline="") as f:
                    w = csv.DictWriter(f, fieldnames=COLUMNS)
                    if new:
                        w.writeheader()
                    w.writerow({k: row[k] for k in COLUMNS})
    rows = with_reference_errors(read_rows(csv_path))
    text = table(rows)
    print(text)
    if args.figure:
        plot(rows, Path(args.figure))
    if args.out:
        Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
