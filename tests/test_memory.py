"""The engine's memory per particle: the estimate that --check prints (fortran/base/memory.f90,
the stored fields of the particle table plus the tree and hydro's transient factors)
against the peak resident set of whole runs, measured as benchmarks/engine_memory.py does
(relaxation scene at two N; the difference of the peaks over the difference of N removes
the fixed part: libraries, HDF5, buffers)."""

import shutil
import subprocess

import pytest

from conftest import namelist, run_engine_nml
from pytdek import snapshot, star
from pytdek.constants import G_CGS, MSUN_G, RSUN_CM
from pytdek.engine import engine_path

T_DYN_S = (RSUN_CM**3 / (G_CGS * MSUN_G)) ** 0.5  # solar star
TIME = "/usr/bin/time"
# the two particle numbers: large enough that every particle array is a block of its own
# (glibc maps blocks from 128 kB), as in runs of interest
N_PAIR = (10000, 40000)
# the measured figure may differ from the estimate by this fraction of it (tree nodes hold
# 8 to 16 particles, and page granularity; measured 399-404 B against 405 B)
TOLERANCE = 0.05


def estimate_bytes_per_particle(tmp_path):
    (tmp_path / "star.h5").write_bytes(b"")   # --check only needs the file to exist
    text = namelist(run={"scene": "relax", "output_dir": str(tmp_path / "check")},
                    star={"ic_file": str(tmp_path / "star.h5"), "n_particles": 1000})
    result = run_engine_nml(tmp_path, text, name="check.nml", check=True)
    assert result.returncode == 0, result.stderr
    line = next(l for l in result.stdout.splitlines() if "(memory estimate)" in l)
    return int(line.split("(")[-1].split()[0])


def peak_rss_bytes(tmp_path, n):
    ic = star.polytrope_particles(n, gamma=5.0 / 3.0, seed=11)
    snapshot.write_snapshot(tmp_path / f"placed_{n}.h5", {"Scene": "placed"}, star.snapshot_fields(ic))
    t_end = 0.02 * T_DYN_S
    text = namelist(run={"scene": "relax", "output_dir": str(tmp_path / f"out_{n}"), "t_end": t_end, "t_unit": "s",
                         "dt_output": t_end, "dt_checkpoint": t_end},
                    star={"ic_file": str(tmp_path / f"placed_{n}.h5"), "n_particles": n},
                    relax={"damping": 1.0, "ekin_stop": 0.0})
    nml = tmp_path / f"run_{n}.nml"
    nml.write_text(text)
    result = subprocess.run([TIME, "-f", "%M", str(engine_path()), str(nml)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return int(result.stderr.strip().splitlines()[-1]) * 1024


@pytest.mark.skipif(shutil.which(TIME) is None, reason="needs GNU time for the peak resident set")
def test_the_memory_estimate_matches_the_measured_peak_per_particle(tmp_path):
    estimate = estimate_bytes_per_particle(tmp_path)
    n0, n1 = N_PAIR
    measured = (peak_rss_bytes(tmp_path, n1) - peak_rss_bytes(tmp_path, n0)) / (n1 - n0)
    assert abs(measured - estimate) <= TOLERANCE * estimate, (measured, estimate)
