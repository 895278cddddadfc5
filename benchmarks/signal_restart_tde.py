"""A disruption stopped by SIGTERM and restarted, against the same run uninterrupted.

A stop request far from an output synchronises the particles at the current substep
(docs/decisions/stop-on-signal.md), so the restarted run is not bit for bit the
uninterrupted one; it must still give the same physics. This runs the case in which the
0.5.0 engine did not: beta = 0.5 (just below the cutoff of partial disruptions), a* = -0.99,
KS, N = 5000, the star of the survey cache, stopped shortly before pericentre. It prints,
for each stop, the time the engine synchronised at, the largest and the median particle
offset from the uninterrupted run at pericentre (snap 1), and at the last snapshot
(0.25 d after pericentre) the 99th percentile of the particles' distance from the core
and the fraction farther than 1.5 R*: the tidal tail that a spurious energy injection
makes, and that the uninterrupted run does not have.

    ./tdek python benchmarks/signal_restart_tde.py [--engine PATH] [--kill-after 20 40 60]
        [--stop-after-substeps 300 400] [--star FILE.h5] [--workdir DIR]

--kill-after sends SIGTERM after so many wall seconds: the stop times depend on the
machine's speed. --stop-after-substeps places the stop on a substep instead (the engine's
test hook TDEK_STOP_AFTER_SUBSTEPS, fortran/base/signals.f90), the same in every run and
on every machine: substep 400 is t = 1893 M, in the last few hundred M before pericentre
(t = 2429 M) where engines up to 0.6.2 failed: they carried the levels of the stopped
interval unchanged into the 7.7x longer one after pericentre
(docs/decisions/levels-across-intervals.md). With 0.6.3: r_99 0.513 uninterrupted, 0.515
after stops in substeps 390 and 400, nothing beyond 1.5 R*.
"""
from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import cached_relaxed_star  # noqa: E402

from pytdek.engine import engine_path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "inputs" / "paper" / "solar_star.nml"
N = 5000
TAIL_RADIUS = 1.5   # R*: beyond the intact star's surface (r_99 of the intact star ~ 0.52)


def sets(out: Path, star: Path) -> list[str]:
    pairs = {"orbit.beta": "0.5", "blackhole.spin": "-0.99", "run.t_end": "0.26",
             "star.ic_file": f"'{star}'", "run.output_dir": f"'{out}'"}
    args = []
    for key, value in pairs.items():
        args += ["--set", f"{key}={value}"]
    return args


def run(engine: str, out: Path, star: Path, *extra: str, kill_after: float | None = None,
        stop_substep: int | None = None) -> str:
    cmd = [engine, str(BASE), *sets(out, star), *extra]
    env = dict(os.environ)
    env.pop("TDEK_STOP_AFTER_SUBSTEPS", None)
    if stop_substep is not None:
        env["TDEK_STOP_AFTER_SUBSTEPS"] = str(stop_substep)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    if kill_after is not None:
        time.sleep(kill_after)
        proc.send_signal(signal.SIGTERM)
    text, _ = proc.communicate()
    return text


def positions(path: Path) -> tuple[np.ndarray, np.ndarray]:
    with h5py.File(path) as f:
        ids = f["PartType0/ParticleIDs"][:]
        return f["PartType0/Coordinates"][:][np.argsort(ids)], np.sort(ids)


def tail(path: Path) -> tuple[float, float]:
    x, _ = positions(path)
    r = np.linalg.norm(x - np.median(x, axis=0), axis=1)
    return float(np.percentile(r, 99)), float(np.mean(r > TAIL_RADIUS))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--engine", default=str(engine_path()))
    ap.add_argument("--kill-after", type=float, nargs="+", default=[])
    ap.add_argument("--stop-after-substeps", type=int, nargs="+", default=[])
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument("--star", type=Path, default=None,
                    help="relaxed star file (default: the pipeline's cached N = 5000 star)")
    args = ap.parse_args()
    work = args.workdir or Path(tempfile.mkdtemp(prefix="tdek-signal-restart-"))
    star = args.star or cached_relaxed_star(N)
    ref = work / "uninterrupted"
    run(args.engine, ref, star, "--set", "run.overwrite=.true.")
    snaps = sorted(ref.glob("snap_*.h5"))
    r99, frac = tail(snaps[-1])
    print(f"engine {args.engine}; work {work}")
    print("| run | synchronised at (M) | max / median offset at pericentre (R*) | r_99 at 0.25 d (R*) "
          f"| fraction beyond {TAIL_RADIUS} R* |")
    print("|---|---|---|---|---|")
    print(f"| uninterrupted | — | — | {r99:.3f} | {frac:.4f} |")
    if not (args.kill_after or args.stop_after_substeps):
        args.stop_after_substeps = [300, 400]
    stops = [("s", d) for d in args.kill_after] + [("substep", n) for n in args.stop_after_substeps]
    for kind, value in stops:
        label = f"SIGTERM after {value:g} s" if kind == "s" else f"stop in substep {value}"
        out = work / (f"stopped_{value:g}s" if kind == "s" else f"stopped_substep{value}")
        text = run(args.engine, out, star, "--set", "run.overwrite=.true.",
                   kill_after=value if kind == "s" else None, stop_substep=value if kind == "substep" else None)
        stop = re.search(r"stopped by signal \d+ at t =\s*([0-9.Ee+-]+)", text)
        if stop is None:
            print(f"| {label} | not stopped (the run ended first) | | | |")
            continue
        run(args.engine, out, star, "--set", "run.restart=.true.")
        a, _ = positions(snaps[1])
        b, _ = positions(out / snaps[1].name)
        d = np.linalg.norm(a - b, axis=1)
        r99, frac = tail(out / snaps[-1].name)
        print(f"| {label}, restart | {float(stop.group(1)):.0f} | {d.max():.3g} / "
              f"{np.median(d):.3g} | {r99:.3f} | {frac:.4f} |")


if __name__ == "__main__":
    main()
