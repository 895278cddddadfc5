"""Same window, same star: the cost of the first W GM/c^3 of a beta = 1 disruption from
5 r_t (a solar-type star, 1e6 Msun, Kerr-Schild a* = 0), engine against engine.

The star is the unrelaxed stretch-mapped fcc lattice polytrope of pytdek.star (gamma = 5/3,
N particles, at rest), the same for every engine. For each engine, interleaved over
--repeats rounds on --threads OpenMP threads: wall time, particle updates per particle,
substeps (the window over the substeps is the finest step), and the energy error
|E(end) - E(0)| / |E_star| (E and E_star as in work_precision_tde.py: sum m (eps + u) + E_self
with the fluid's first relativistic terms of the Killing energy, against the star's binding
energy), and the same with the Newtonian-limit total sum m (eps + u) + E_self alone, the
measure of the records before 0.6.

Usage:
    ./tdek python benchmarks/same_window_tde.py [--n 103806] [--window 60] [--threads 2]
        [--repeats 2] [--engine LABEL=PATH[@NUMERICS] ...] [--star FILE.h5] [--out FILE.md]
NUMERICS, optional, is the body of a &numerics group for that engine's runs, e.g.
    --engine split=build/tdek unsplit="build/tdek@hole_substeps = .false."
Phantom is not run by this script. Its figures on this window, measured side by side with a
build outside the repository on Phantom's own N = 103,806 star (pass that star with --star),
are in docs/results/same-window-tde.md: 22.34 updates per particle, energy error 1.13e-4.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import markdown_table, placed_star  # noqa: E402
from work_precision_tde import BH_MASS_MSUN, R0_RT, total_energy  # noqa: E402

from pytdek import orbits  # noqa: E402
from pytdek.engine import engine_path  # noqa: E402
from pytdek.snapshot import load, snapshot_paths  # noqa: E402


def t_start_m(beta: float) -> float:
    """Newtonian time from r0 to pericentre, GM/c^3 (the window is measured from the start)."""
    r_t = orbits.tidal_radius(BH_MASS_MSUN, 1.0, 1.0)
    r_p = r_t / beta
    xi = math.sqrt(R0_RT * r_t / r_p - 1.0)
    return math.sqrt(2.0 * r_p**3) * (xi + xi**3 / 3.0)


def start_time_m(engine: str, workdir: Path) -> float:
    """The tde scene's start time relative to pericentre (GM/c^3), from the first snapshot of
    a short run of a small star (the orbit alone sets it; the relativistic fall from r0 is
    longer than the Newtonian t_start_m)."""
    star_file = placed_star(workdir / "probe_star.h5", 500)
    out = workdir / "probe"
    run(engine, star_file, out, 1.0, 1, t_end=-t_start_m(1.0) + 1.0)
    return load(snapshot_paths(out)[0]).time_since_pericentre


NO_OUTPUT_IN_WINDOW = 1.0e9   # M: the next output after the start is at pericentre


def run(engine: str, star_file: Path, out: Path, window: float, threads: int, t_end: float,
        numerics: str = "") -> dict:
    nml = out.parent / (out.name + ".nml")   # not with_suffix: a label such as 0.6.3 holds dots
    # outputs fall at pericentre + k dt_output: with dt_output = window one fell inside the window
    # (at -2160 M for beta = 1), a synchronisation of every particle that split the window into
    # 31.9 + 28.1 M and put the steps on those grids. With no output inside, the window's end is
    # its only synchronisation and the steps are window / 2^l, Phantom's dtmax grid.
    nml.write_text(f"&run scene = 'tde' output_dir = '{out}' t_end = {t_end:.12g} t_unit = 'M'\n"
                   f"     dt_output = {NO_OUTPUT_IN_WINDOW:.12g} dt_checkpoint = 1.0e9 overwrite = .true. /\n"
                   f"&blackhole mass_msun = {BH_MASS_MSUN} spin = 0.0 coords = 'KS' /\n"
                   f"&star mass_msun = 1.0 radius_rsun = 1.0 ic_file = '{star_file}' /\n"
                   f"&orbit beta = 1.0 r0_rt = {R0_RT} /\n"
                   + (f"&numerics {numerics} /\n" if numerics else ""))
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    t0 = time.perf_counter()
    p = subprocess.run([engine, str(nml)], capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"{engine}: {p.stderr[-2000:]}")
    snaps = snapshot_paths(out)
    e0, e_star = total_energy(snaps[0])
    e1, _ = total_energy(snaps[-1])
    n0, _ = total_energy(snaps[0], newtonian_limit=True)
    n1, _ = total_energy(snaps[-1], newtonian_limit=True)
    timing = json.loads((out / "timing.json").read_text())
    first, last = load(snaps[0]), load(snaps[-1])
    span = last.time_since_pericentre - first.time_since_pericentre
    return {"wall_s": wall, "updates_per_particle": timing["particle_updates"] / first.n,
            "substeps": timing["steps"], "window": span, "energy_error": abs(e1 - e0) / abs(e_star),
            "energy_error_newtonian_limit": abs(n1 - n0) / abs(e_star)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=103806)
    ap.add_argument("--window", type=float, default=60.0, help="GM/c^3")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--engine", nargs="+", default=None, help="LABEL=PATH (default: this checkout's)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--star", type=Path, default=None,
                    help="a tdek star file (ic_file, star units) to use instead of the lattice star; --n is then ignored")
    args = ap.parse_args()
    engines = [e.split("=", 1) for e in args.engine] if args.engine else [["tdek", str(engine_path())]]
    numerics = {}
    for pair in engines:
        pair[1], _, numerics[pair[0]] = pair[1].partition("@")
    results = {label: [] for label, _ in engines}
    with tempfile.TemporaryDirectory() as tmp:
        star_file = args.star.resolve() if args.star else placed_star(Path(tmp) / "lattice.h5", args.n)
        t_end = start_time_m(engines[0][1], Path(tmp)) + args.window
        for rep in range(args.repeats):
            for label, path in engines:
                r = run(path, star_file, Path(tmp) / f"{label.replace(' ', '_')}_{rep}", args.window, args.threads, t_end,
                        numerics[label])
                results[label].append(r)
                print(label, rep, r, flush=True)
    rows = []
    for label, _ in engines:
        rs = results[label]
        r = rs[0]
        rows.append([label, f"{r['updates_per_particle']:.1f}", f"{r['substeps']}",
                     f"{r['window'] / r['substeps']:.3f}", f"{r['energy_error']:.1e}",
                     f"{r['energy_error_newtonian_limit']:.1e}",
                     " / ".join(f"{x['wall_s']:.1f}" for x in rs)])
    base = min(x["wall_s"] for x in results[engines[0][0]])
    table = markdown_table(["engine", "updates / particle", "substeps", "finest step [M]", "energy error",
                            "energy error (Newtonian-limit measure)", "wall s (per round)"], rows)
    ratios = ", ".join(f"{label}: {min(x['wall_s'] for x in results[label]) / base:.2f}" for label, _ in engines)
    star_text = f"star {args.star}" if args.star else f"N = {args.n} (unrelaxed lattice polytrope)"
    text = (f"{star_text}, window {args.window:g} M from r0 = 5 r_t, beta = 1, KS a* = 0, "
            f"{args.threads} threads, {args.repeats} interleaved rounds.\n\n{table}\n\n"
            f"Best wall time relative to {engines[0][0]}: {ratios}.\n")
    print(text)
    if args.out:
        Path(args.out).write_text(text)


if __name__ == "__main__":
    main()
