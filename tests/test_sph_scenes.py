"""The SPH scenes end to end: relaxation, equilibrium, conservation, restart, timesteps."""

from pathlib import Path

import h5py
import numpy as np
import pytest

from conftest import namelist, run_engine_nml
from pytdek import snapshot, star
from pytdek.constants import G_CGS, MSUN_G, RSUN_CM

N_STAR = 1000


def placed_star(path, n=N_STAR):
    ic = star.polytrope_particles(n, gamma=5.0 / 3.0, seed=3)
    snapshot.write_snapshot(path, {"Scene": "placed"}, star.snapshot_fields(ic))
    return path


def relax_groups(out, ic_file, t_end_tdyn, damping, **numerics):
    t_dyn_s = (RSUN_CM**3 / (G_CGS * MSUN_G)) ** 0.5  # solar star
    groups = {
        "run": {"scene": "relax", "output_dir": str(out), "t_end": t_end_tdyn * t_dyn_s, "t_unit": "s",
                "dt_output": t_dyn_s, "dt_checkpoint": 2 * t_dyn_s},
        "star": {"ic_file": str(ic_file)},
        "relax": {"method": "damped", "damping": damping, "ekin_stop": 0.0},
    }
    if numerics:
        groups["numerics"] = numerics
    return groups


@pytest.fixture(scope="module")
def relaxed(tmp_path_factory):
    d = tmp_path_factory.mktemp("relaxed")
    placed_star(d / "placed.h5")
    result = run_engine_nml(d, namelist(**relax_groups(d / "out", d / "placed.h5", 8.0, 1.0)))
    assert result.returncode == 0, result.stderr
    return d / "out"


def energies(out):
    e = np.genfromtxt(Path(out) / "evolution.csv", delimiter=",", names=True)
    return e, e["e_kin"] + e["e_therm"] + e["e_grav"]


def test_relax_writes_a_star_in_equilibrium(relaxed):
    header, f = snapshot.read_snapshot(relaxed / "relaxed_star.h5")
    m = f["Masses"]
    cm = (f["Coordinates"] * m[:, None]).sum(0) / m.sum()
    assert np.abs(cm).max() < 1e-12 and np.all(f["Velocities"] == 0.0)
    assert header["UnitMass_in_g"] == pytest.approx(MSUN_G)
    e, _ = energies(relaxed)
    # virial equilibrium of a gamma = 5/3 gas: 2 U + W = 0; kinetic energy damped away
    virial = (2 * e["e_therm"][-1] + e["e_grav"][-1]) / abs(e["e_grav"][-1])
    assert abs(virial) < 0.03
    assert e["e_kin"][-1] / abs(e["e_grav"][-1]) < 1e-3
    assert np.isfinite(f["Density"]).all() and (f["Density"] > 0).all()
    # relaxed at fixed entropy: one K = (gamma - 1) u / rho^(gamma - 1) for every particle,
    # also for those placed at the surface with u = 0 (which once switched the constraint off)
    k_poly = (2.0 / 3.0) * f["InternalEnergy"] / f["Density"] ** (2.0 / 3.0)
    assert np.ptp(k_poly) < 1e-12 * k_poly.max()


def test_isolated_star_conserves_energy_and_momentum(relaxed, tmp_path):
    groups = relax_groups(tmp_path / "out", relaxed / "relaxed_star.h5", 5.0, 0.0)
    result = run_engine_nml(tmp_path, namelist(**groups))
    assert result.returncode == 0, result.stderr
    e, total = energies(tmp_path / "out")
    drift = np.abs(total - total[0]).max() / abs(total[0])
    assert drift < 5e-3, drift
    # linear momentum: the centre of mass stays at rest (tree gravity is not exactly antisymmetric)
    speed_scale = np.sqrt(2 * np.abs(e["e_grav"][0]))
    assert np.abs(np.c_[e["cm_vx"], e["cm_vy"], e["cm_vz"]]).max() < 1e-3 * speed_scale


def test_restart_reproduces_uninterrupted_sph_run(relaxed, tmp_path):
    full = tmp_path / "full"
    part = tmp_path / "part"
    full.mkdir(), part.mkdir()
    groups = relax_groups(full / "out", relaxed / "relaxed_star.h5", 4.0, 0.0)
    assert run_engine_nml(full, namelist(**groups)).returncode == 0
    groups = relax_groups(part / "out", relaxed / "relaxed_star.h5", 2.0, 0.0)
    assert run_engine_nml(part, namelist(**groups)).returncode == 0
    groups["run"]["t_end"] *= 2
    groups["run"]["restart"] = True
    result = run_engine_nml(part, namelist(**groups))
    assert result.returncode == 0, result.stderr
    a = snapshot.read_snapshot(sorted((full / "out").glob("snap_[0-9]*.h5"))[-1])[1]
    b = snapshot.read_snapshot(sorted((part / "out").glob("snap_[0-9]*.h5"))[-1])[1]
    # the engine holds its particles in tree order; files list them by ParticleID
    assert np.all(np.diff(a["ParticleIDs"]) > 0)
    for key in ("ParticleIDs", "Coordinates", "Velocities", "InternalEnergy", "Density", "SmoothingLength"):
        assert np.array_equal(a[key], b[key]), key


def test_individual_and_global_timesteps_agree(relaxed, tmp_path):
    """A perturbed star (10 % expansion) evolved 2 dynamical times both ways."""
    header, f = snapshot.read_snapshot(relaxed / "relaxed_star.h5")
    f = dict(f)
    f["Coordinates"] = f["Coordinates"] * 1.1
    snapshot.write_snapshot(tmp_path / "perturbed.h5", header, f)
    outs = {}
    for flag in (False, True):
        d = tmp_path / f"global_{flag}"
        d.mkdir()
        groups = relax_groups(d / "out", tmp_path / "perturbed.h5", 2.0, 0.0, global_timestep=flag)
        result = run_engine_nml(d, namelist(**groups))
        assert result.returncode == 0, result.stderr
        outs[flag] = d / "out"
    ei, ti = energies(outs[False])
    eg, tg = energies(outs[True])
    # the global run advances every particle on every substep, the individual run fewer,
    # yet the macroscopic evolution (collapse and bounce of the expanded star) is the same
    import json
    updates = {flag: json.loads((outs[flag] / "timing.json").read_text())["particle_updates"] for flag in outs}
    assert updates[True] > 1.2 * updates[False], updates
    scale = np.abs(eg["e_grav"]).max()
    assert np.abs(ei["e_kin"] - eg["e_kin"]).max() < 0.01 * scale
    assert np.abs(ei["e_grav"] - eg["e_grav"]).max() < 0.01 * scale
    assert np.abs(ti - tg).max() < 1e-3 * abs(tg[0])


def test_rows_per_output_adds_rows_at_equal_spacing_and_restarts_exactly(relaxed, tmp_path):
    """run.rows_per_output = 3: evolution.csv has a row every dt_output / 3, snapshots stay
    at the outputs, and a restart from the mid-run checkpoint repeats the run bit for bit."""
    full, part = tmp_path / "full", tmp_path / "part"
    full.mkdir(), part.mkdir()
    groups = relax_groups(full / "out", relaxed / "relaxed_star.h5", 2.0, 0.0)
    groups["run"]["rows_per_output"] = 3
    assert run_engine_nml(full, namelist(**groups)).returncode == 0
    e = np.genfromtxt(full / "out" / "evolution.csv", delimiter=",", names=True)
    assert len(e["t"]) == 1 + 3 * 2
    assert np.allclose(np.diff(e["t"]), 1.0 / 3.0, rtol=1e-12)  # code time: t_dyn = 1
    assert len(sorted((full / "out").glob("snap_[0-9]*.h5"))) == 3
    groups = relax_groups(part / "out", relaxed / "relaxed_star.h5", 1.0, 0.0)
    groups["run"]["rows_per_output"] = 3
    assert run_engine_nml(part, namelist(**groups)).returncode == 0
    groups["run"]["t_end"] *= 2
    groups["run"]["restart"] = True
    assert run_engine_nml(part, namelist(**groups)).returncode == 0
    a = snapshot.read_snapshot(sorted((full / "out").glob("snap_[0-9]*.h5"))[-1])[1]
    b = snapshot.read_snapshot(sorted((part / "out").glob("snap_[0-9]*.h5"))[-1])[1]
    for key in ("Coordinates", "Velocities", "InternalEnergy"):
        assert np.array_equal(a[key], b[key]), key
    e2 = np.genfromtxt(part / "out" / "evolution.csv", delimiter=",", names=True)
    assert np.array_equal(e["t"], e2["t"])


def test_relaxation_is_isentropic_with_a_surface_particle_at_u_zero(tmp_path):
    """A placement whose outermost particle sits on the surface (Lane-Emden u = 0 there, as
    the N = 1e4 set-up produces) must still be relaxed at one fixed entropy K."""
    ic = star.polytrope_particles(N_STAR, gamma=5.0 / 3.0, seed=3)
    fields = dict(star.snapshot_fields(ic))
    r = np.linalg.norm(fields["Coordinates"], axis=1)
    fields["InternalEnergy"] = fields["InternalEnergy"].copy()
    fields["InternalEnergy"][np.argmax(r)] = 0.0
    snapshot.write_snapshot(tmp_path / "placed.h5", {"Scene": "placed"}, fields)
    groups = relax_groups(tmp_path / "out", tmp_path / "placed.h5", 0.5, 2.0)
    result = run_engine_nml(tmp_path, namelist(**groups))
    assert result.returncode == 0, result.stderr
    _, f = snapshot.read_snapshot(tmp_path / "out" / "relaxed_star.h5")
    k_poly = (2.0 / 3.0) * f["InternalEnergy"] / f["Density"] ** (2.0 / 3.0)
    assert np.ptp(k_poly) < 1e-12 * k_poly.max()
