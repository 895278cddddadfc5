"""Memory per particle of the whole engine: the peak resident set of ./tdek runs of the
SPH relaxation scene (self-gravity, density, hydro, block timesteps, outputs and a
checkpoint) at two particle numbers; the difference over the difference in N is the
memory each particle costs, free of the fixed part (libraries, HDF5, buffers).
--scene tde measures a disruption instead (the same placed star, 10^6 Msun, beta = 1
from 3 r_t, a short window; --coords KS, BL or newtonian): a scene stores the fields
its features need (particle_fields.f90 need_*), so a relativistic disruption with hole
substeps takes more than a relaxation.

    ./tdek python benchmarks/engine_memory.py [--n 20000 100000] [--scene tde --coords KS]

Peak RSS from /usr/bin/time -f %M (kB). Prints a table and the per-particle figure.
"""

import argparse
import math
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import markdown_table, placed_star  # noqa: E402

from pytdek.constants import G_CGS, MSUN_G, RSUN_CM  # noqa: E402
from pytdek import orbits  # noqa: E402
from pytdek.engine import engine_path  # noqa: E402

T_DYN_S = (RSUN_CM**3 / (G_CGS * MSUN_G)) ** 0.5  # solar star
TDE_R0_RT = 3.0
BH_MASS_MSUN = 1.0e6


def newtonian_fall_time_m(r0_rt: float, beta: float = 1.0) -> float:
    """Newtonian parabolic time from r0 to pericentre (GM/c^3) for a solar star"""
    r_t = orbits.tidal_radius(BH_MASS_MSUN, 1.0, 1.0)
    r_p = r_t / beta
    xi = math.sqrt(r0_rt * r_t / r_p - 1.0)
    return math.sqrt(2.0 * r_p**3) * (xi + xi**3 / 3.0)


def peak_rss_kb(workdir: Path, n: int, scene: str = "relax", coords: str = "KS") -> tuple[int, float]:
    star_file = placed_star(workdir / f"placed_{n}.h5", n)
    out = workdir / f"out_{n}"
    t_end = 0.02 * T_DYN_S
    nml = workdir / f"run_{n}.nml"
    if scene == "relax":
        nml.write_text(f"&run scene = 'relax' output_dir = '{out}' t_end = {t_end} t_unit = 's'\n"
                       f"     dt_output = {t_end} dt_checkpoint = {t_end} overwrite = .true. /\n"
                       f"&star ic_file = '{star_file}' /\n&relax method = 'damped' damping = 1.0 ekin_stop = 0.0 /\n")
    else:
        # a few GM/c^3 from the start (times count from pericentre; the Newtonian fall
        # time from r0 is shorter than the relativistic one, so the window is at least this)
        t_end = -newtonian_fall_time_m(TDE_R0_RT) + 5.0
        nml.write_text(f"&run scene = 'tde' output_dir = '{out}' t_end = {t_end} t_unit = 'M'\n"
                       f"     dt_output = 2.5 dt_checkpoint = 2.5 overwrite = .true. /\n"
                       f"&blackhole mass_msun = 1.0e6 spin = 0.0 coords = '{coords}' /\n"
                       f"&star ic_file = '{star_file}' /\n&orbit beta = 1.0 r0_rt = {TDE_R0_RT} /\n")
    p = subprocess.run(["/usr/bin/time", "-f", "%M %e", str(engine_path()), str(nml)],
                       capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(p.stderr)
    kb, wall = p.stderr.strip().splitlines()[-1].split()
    return int(kb), float(wall)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs=2, default=[20000, 100000])
    ap.add_argument("--scene", choices=["relax", "tde"], default="relax")
    ap.add_argument("--coords", choices=["KS", "BL", "newtonian"], default="KS")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for n in args.n:
            kb, wall = peak_rss_kb(Path(tmp), n, args.scene, args.coords)
            rows.append([n, kb, f"{kb * 1024 / n:.0f}", f"{wall:.1f}"])
    (n0, kb0), (n1, kb1) = [(r[0], r[1]) for r in rows]
    print(markdown_table(["N", "peak RSS (kB)", "RSS / N (B)", "wall (s)"], rows))
    print(f"memory per particle (peak RSS difference / N difference): "
          f"{(kb1 - kb0) * 1024 / (n1 - n0):.0f} B")


if __name__ == "__main__":
    main()
