"""Cost of the block-timestep substeps: two engines on the same windows, interleaved.

Windows (one OpenMP thread each, so that CPU time measures the work):
1. wd: the white dwarf of benchmarks/stress.py (case 3: 0.6 Msun, 0.014 Rsun, a* = 0.98,
   r_p ~ 1.5 M, inclined, BL), the whole run (to --wd-to, 0.02 hr as in stress.py), or
   with --wd-from T its part after T hr, restarted from a checkpoint that the first
   engine writes at T.
2. beta1: the solar star (N of the star cache), beta = 1, 10^6 Msun, KS, from pericentre
   (a checkpoint written by the first engine at t = 0) to --beta1-to days after it.
For each window and engine: user CPU seconds and wall seconds (the machine may be shared:
CPU time is the figure to compare), block steps, particle updates, the timing.json parts,
and whether the outputs of the two engines are bit for bit the same
(benchmarks/bitwise_compare.py, CodeVersion ignored).

Usage: ./tdek python benchmarks/substep_cost.py --engines OLD NEW [--windows wd beta1]
       [--wd-from 0.015] [--wd-to 0.02] [--beta1-to 0.05] [--repeats 1] [--workdir DIR] [--out FILE.md]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import cached_relaxed_star, markdown_table, tde_namelist, timing

HERE = Path(__file__).resolve().parent
PARTS = ("tree", "neighbours", "density", "hydro", "gravity", "metric", "timestep")


def wd_namelist(out: Path, t_end: float, dt_checkpoint: float, restart: bool) -> str:
    text = tde_namelist(out, cached_relaxed_star(2000), coords="BL", spin=0.98, beta=0.5, t_end=t_end,
                        star_mass=0.6, star_radius=0.014, theta_a=63.0, theta0=63.0, r0_rt=10.0,
                        t_unit="hr", dt_output=0.0025)
    return with_checkpoints(text, dt_checkpoint, restart)


def beta1_namelist(out: Path, n: int, t_end: float, restart: bool) -> str:
    text = tde_namelist(out, cached_relaxed_star(n), coords="KS", spin=0.0, beta=1.0, t_end=t_end,
                        dt_output=0.25)
    return with_checkpoints(text, 100.0, restart)


def with_checkpoints(text: str, dt_checkpoint: float, restart: bool) -> str:
    text = text.replace("dt_checkpoint = 100.0", f"dt_checkpoint = {dt_checkpoint}")
    if restart:
        text = text.replace("overwrite = .true.", "overwrite = .false. restart = .true.")
    return text


def run_engine(engine: str, nml: Path) -> tuple[float, float]:
    """(user CPU s, wall s) of one engine run on one thread"""
    env = dict(os.environ, OMP_NUM_THREADS="1")
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
    t0 = time.perf_counter()
    result = subprocess.run([engine, str(nml)], capture_output=True, text=True, env=env, cwd=nml.parent)
    wall = time.perf_counter() - t0
    if result.returncode != 0:
        raise RuntimeError(f"{engine} {nml}: status {result.returncode}: {result.stderr[-400:]}")
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - before, wall


def identical(a: Path, b: Path) -> str:
    result = subprocess.run([sys.executable, str(HERE / "bitwise_compare.py"), "--ignore-attribute", "CodeVersion",
                             str(a), str(b)], capture_output=True, text=True)
    return "yes" if "IDENTICAL" in result.stdout else "NO"


def window(name: str, engines: list[str], args, work: Path) -> list[list]:
    """run one window for every engine (repeats interleaved); rows of the table"""
    base = work / f"{name}_start"
    if name == "wd" and args.wd_from is None:
        start = None
    else:
        # the common starting checkpoint, written by the first engine
        start = base
        nml = work / f"{name}_start.nml"
        if name == "wd":
            nml.write_text(wd_namelist(base, args.wd_from, args.wd_from, False))
        else:
            nml.write_text(beta1_namelist(base, args.n, 0.0, False))
        if not (base / "checkpoint_latest").exists():
            run_engine(engines[0], nml)
    rows = []
    outs = {}
    for rep in range(args.repeats):
        for k, engine in enumerate(engines):
            out = work / f"{name}_e{k}_r{rep}"
            shutil.rmtree(out, ignore_errors=True)
            if start is not None:
                shutil.copytree(start, out)
            nml = work / f"{out.name}.nml"
            restart = start is not None
            if name == "wd":
                nml.write_text(wd_namelist(out, args.wd_to, 100.0 if not restart else args.wd_from, restart))
            else:
                nml.write_text(beta1_namelist(out, args.n, args.beta1_to, restart))
            cpu, wall = run_engine(engine, nml)
            t = timing(out)
            outs.setdefault(k, out)
            rows.append([name, f"e{k}", rep + 1, f"{cpu:.1f}", f"{wall:.1f}", t["steps"], t["particle_updates"],
                         *[f"{t[p]:.1f}" for p in PARTS]])
            print(rows[-1], flush=True)
    same = identical(outs[0], outs[1]) if len(outs) > 1 else "n/a"
    for row in rows:
        row.append(same)
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--engines", nargs=2, required=True, metavar=("OLD", "NEW"))
    ap.add_argument("--windows", nargs="+", default=["wd", "beta1"], choices=["wd", "beta1"])
    ap.add_argument("--wd-from", type=float, default=None, help="hr; default: the whole white-dwarf run")
    ap.add_argument("--wd-to", type=float, default=0.02, help="hr")
    ap.add_argument("--beta1-to", type=float, default=0.05, help="days after pericentre")
    ap.add_argument("--n", type=int, default=5000, help="particles of the beta = 1 star")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    engines = [str(Path(e).resolve()) for e in args.engines]
    work = args.workdir or Path(tempfile.mkdtemp(prefix="tdek-substeps-"))
    work.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in args.windows:
        rows += window(name, engines, args, work)
    table = markdown_table(["window", "engine", "repeat", "user CPU s", "wall s", "steps", "updates",
                            *[f"{p} s" for p in PARTS], "outputs identical"], rows)
    legend = "\n".join(f"- e{k}: `{e}`" for k, e in enumerate(args.engines))
    print(table)
    if args.out:
        Path(args.out).write_text(f"{legend}\n\n{table}\n")


if __name__ == "__main__":
    main()
