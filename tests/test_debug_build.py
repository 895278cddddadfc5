"""The engine built with `-Ddebug_checks=true` (bounds, array-shape and character-length
checks, traps on invalid, zero-division and overflow floating-point operations; README
"Meson options") runs the scenes of a user's day without a runtime error: a relaxation, a
KS disruption through pericentre with self-gravity and the hole's substeps, a Newtonian
one, and a restart of the KS run.

Up to 0.6.4 every debug build stopped in the namelist parser (an array constructor of
strings of unequal length, fortran/base/options.f90), so this configuration could not be
used at all. About 20 s: the build, then four runs of N = 300.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import namelist

ROOT = Path(__file__).resolve().parent.parent
N_STAR = 300


@pytest.fixture(scope="module")
def debug_engine(tmp_path_factory) -> Path:
    if shutil.which("gfortran") is None:
        pytest.skip("gfortran is needed to build the engine")
    build = tmp_path_factory.mktemp("debug_build")
    meson = [sys.executable, "-m", "mesonbuild.mesonmain"]
    setup = subprocess.run([*meson, "setup", str(build), "-Ddebug_checks=true"], cwd=ROOT,
                           capture_output=True, text=True, timeout=300)
    assert setup.returncode == 0, setup.stdout + setup.stderr
    made = subprocess.run([*meson, "compile", "-C", str(build), "tdek"], capture_output=True, text=True,
                          timeout=600)
    assert made.returncode == 0, made.stdout[-3000:] + made.stderr[-3000:]
    assert "-ffpe-trap=invalid,zero,overflow" in (build / "build.ninja").read_text()
    return build / "tdek"


def _run(engine: Path, nml: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(engine), str(nml), *extra], capture_output=True, text=True, timeout=600,
                          env={"OMP_NUM_THREADS": "2", "PATH": "/usr/bin:/bin"})


def test_debug_build_runs_relax_and_disruptions(debug_engine, tmp_path):
    from pytdek import snapshot, star
    ic = star.polytrope_particles(N_STAR, gamma=5.0 / 3.0, seed=5)
    placed = tmp_path / "placed.h5"
    snapshot.write_snapshot(placed, {"Scene": "placed"}, star.snapshot_fields(ic))

    relax = tmp_path / "relax.nml"
    relax.write_text(namelist(run={"scene": "relax", "output_dir": str(tmp_path / "relax"), "t_end": 2.0,
                                   "t_unit": "hr", "dt_output": 1.0},
                              star={"ic_file": str(placed), "n_particles": N_STAR}))
    done = _run(debug_engine, relax)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]

    for coords in ("KS", "newtonian"):
        nml = tmp_path / f"tde_{coords}.nml"
        nml.write_text(namelist(run={"scene": "tde", "output_dir": str(tmp_path / coords), "t_end": 0.3,
                                     "t_unit": "hr", "dt_output": 0.25, "dt_checkpoint": 0.25},
                                blackhole={"mass_msun": 1e6, "spin": 0.9 if coords == "KS" else 0.0,
                                           "coords": coords},
                                star={"ic_file": str(placed), "n_particles": N_STAR},
                                orbit={"beta": 2.0, "r0_rt": 3.0}))
        done = _run(debug_engine, nml)
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
        assert len(list((tmp_path / coords).glob("snap_[0-9]*.h5"))) >= 2

    # a restart from the KS run's checkpoint, to a later end
    again = _run(debug_engine, tmp_path / "tde_KS.nml", "--set", "run.restart=.true.", "--set", "run.t_end=0.35")
    assert again.returncode == 0, again.stdout[-2000:] + again.stderr[-2000:]
