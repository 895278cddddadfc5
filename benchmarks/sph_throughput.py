"""SPH core throughput: microseconds per particle for one full force evaluation
(tree build, density + h, hydro forces, tree gravity) on a self-gravitating n = 1.5
(gamma = 5/3) polytrope, on 1 and 2 OpenMP threads, and the memory per particle.

    ./tdek python benchmarks/sph_throughput.py [--n 100000] [--reps 8]

Each thread count runs in its own process (OMP_NUM_THREADS is read at start-up). The
evaluation is pytdek._tdek.bind_sph.sph_step_eval, which calls the engine's own force
evaluation (fortran/evolve/sph_evolve.f90 evaluate_forces, what every substep of a run
executes) with a tree rebuild and all particles active, without black hole (Gamma = 1).
Like the engine, it leaves the particle arrays in tree order (the first, untimed call
brings the random-order polytrope into tree order; each timed call rebuilds the tree and
permutes every particle field, as the engine does after a rebuild). h enters from the
previous evaluation perturbed by 0.5 % (as after a time step). The parts are the
engine's own timers (timing.json's tree, density, hydro, gravity; tree includes the
permutation of all particle fields), total is the whole call; the table gives the best
and the median over the repetitions.
"""

import argparse
import json
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
# hydro_forces' transient per-particle factors: P/(Omega rho^2), c, alpha f, zeta/(2 Omega)
HYDRO_SCRATCH_DOUBLES = 4
# the permutation after a tree build goes through one scratch row, 1 double
# (transient, released before the density solve)
PERMUTE_SCRATCH_DOUBLES = 1


def engine_state_bytes(needs=("always", "relativistic", "split")):
    """the engine's persistent particle state per particle (SPH scenes): every stored
    row of the particle field table (fortran/base/particle_fields.f90; divv_start is one)
    that a scene with these needs stores (default: a relativistic disruption with hole
    substeps, the largest)"""
    from pytdek import snapshot
    return sum(row["bytes"] for row in snapshot.engine_field_table() if row["need"] in needs)


def worker(n, reps):
    sys.path.insert(0, os.path.join(HERE, "..", "tests"))
    from _particle_sets import polytrope_n15
    from pytdek import _tdek, gravity, sph

    pos, m = polytrope_n15(n)
    rng = np.random.default_rng(0)
    omega_rot = 0.1
    vel = rng.normal(size=(n, 3)) * 0.05 + omega_rot * np.column_stack(
        [-pos[:, 1], pos[:, 0], np.zeros(n)])
    rho, h = sph.density(pos, m)
    u = 0.4 * (rho / rho.max()) ** (2.0 / 3.0)  # P = K rho^gamma
    alpha = np.full(n, 0.1)
    # Fortran-ordered arrays, sorted in place by each call (as the engine keeps its own)
    pos_f, vel_f = np.asfortranarray(pos.T), np.asfortranarray(vel.T)

    def evaluate(hh):
        out = _tdek.bind_sph.sph_step_eval(pos_f, vel_f, m, u, alpha, 5.0 / 3.0, gravity.THETA, hh)
        *_, order, seconds, tree_bytes, ierr = out
        if ierr != 0:
            raise RuntimeError(f"sph_step_eval ierr={ierr}")
        return order - 1, seconds, tree_bytes

    # untimed: into tree order (h follows the particles, through the returned order)
    hh = h.copy()
    evaluate(hh)
    h = hh.copy()
    rows = []
    for k in range(reps):
        hh = h * (1.0 + 0.005 * rng.standard_normal(n))
        order, seconds, tree_bytes = evaluate(hh)
        h = h[order]
        rows.append(np.asarray(seconds) / n * 1e6)
    rows = np.array(rows)
    return dict(threads=os.environ.get("OMP_NUM_THREADS"), best=rows.min(0).tolist(),
                median=np.median(rows, 0).tolist(), tree_bytes=tree_bytes / n,
                state_bytes=engine_state_bytes())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100000)
    ap.add_argument("--reps", type=int, default=8)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(worker(args.n, args.reps)))
        return
    load0 = os.getloadavg()[0]
    results = {}
    for threads in (1, 2):
        env = dict(os.environ, OMP_NUM_THREADS=str(threads))
        p = subprocess.run([sys.executable, __file__, "--worker", "--n", str(args.n),
                            "--reps", str(args.reps)], env=env, capture_output=True, text=True,
                           check=True)
        results[threads] = json.loads(p.stdout.strip().splitlines()[-1])
    parts = ["tree", "density", "hydro", "gravity", "total"]
    print(f"N = {args.n} polytrope, us per particle (best / median of {args.reps}); "
          f"1-min load average {load0:.2f} before, {os.getloadavg()[0]:.2f} after "
          f"({os.cpu_count()} CPUs; a load above the thread count means shared cores)")
    print(f"{'threads':>7} " + " ".join(f"{p:>15}" for p in parts))
    for threads, r in results.items():
        print(f"{threads:>7} " + " ".join(f"{b:7.3f} /{md:6.3f}" for b, md in zip(r["best"], r["median"])))
    s_best = results[1]["best"][4] / results[2]["best"][4]
    s_med = results[1]["median"][4] / results[2]["median"][4]
    print(f"2-thread speed-up (total): {s_best:.2f} (best), {s_med:.2f} (median)")
    tree_b = results[1]["tree_bytes"]
    scratch_b = max(HYDRO_SCRATCH_DOUBLES, PERMUTE_SCRATCH_DOUBLES) * 8
    print(f"memory per particle (engine, SPH scenes with block steps and the black hole): "
          f"state {results[1]['state_bytes']} B + tree {tree_b:.0f} B + scratch {scratch_b} B "
          f"= {results[1]['state_bytes'] + tree_b + scratch_b:.0f} B by count (scratch, transient: hydro factors, or the permutation after a build; measured from the "
          f"engine's peak RSS: benchmarks/engine_memory.py)")


if __name__ == "__main__":
    main()
