"""Scene tde: weak-field encounters follow the geodesic; BL, KS and Newtonian agree far
from the hole; mass is conserved through accretion; bad input is rejected."""

from pathlib import Path

import h5py
import numpy as np
import pytest

from conftest import namelist, run_engine_nml
from pytdek import geodesic_ref, snapshot, star
from pytdek.constants import C_CGS, G_CGS, HOUR_S, MSUN_G
from pytdek.kerr import bl_to_ks

N_STAR = 500


@pytest.fixture(scope="module")
def relaxed_star(tmp_path_factory):
    d = tmp_path_factory.mktemp("star")
    ic = star.polytrope_particles(N_STAR, seed=7)
    snapshot.write_snapshot(d / "placed.h5", {}, star.snapshot_fields(ic))
    t_dyn = 1593.3
    groups = {"run": {"scene": "relax", "output_dir": str(d / "out"), "t_end": 6 * t_dyn, "t_unit": "s",
                      "dt_output": t_dyn, "dt_checkpoint": 10 * t_dyn},
              "star": {"ic_file": str(d / "placed.h5")}, "relax": {"method": "damped", "damping": 1.0, "ekin_stop": 0.0}}
    result = run_engine_nml(d, namelist(**groups))
    assert result.returncode == 0, result.stderr
    return d / "out" / "relaxed_star.h5"


def run_tde(tmp_path, star_file, coords, spin, beta, r0_rt, t_end_hr, dt_hr, **extra):
    groups = {"run": {"scene": "tde", "output_dir": str(tmp_path / f"out_{coords}"), "t_end": t_end_hr,
                      "t_unit": "hr", "dt_output": dt_hr, "dt_checkpoint": 100.0},
              "blackhole": {"mass_msun": 1e6, "spin": spin, "coords": coords},
              "star": {"ic_file": str(star_file), "n_particles": N_STAR},
              "orbit": {"beta": beta, "r0_rt": r0_rt}}
    for key, value in extra.items():
        group, name = key.split("__")
        groups.setdefault(group, {})[name] = value
    result = run_engine_nml(tmp_path, namelist(**groups))
    assert result.returncode == 0, result.stderr
    return tmp_path / f"out_{coords}"


def restart_tde(tmp_path, out, star_file, coords, spin, t_end_hr):
    """run_tde's run in out (beta = 1 from 1.5 r_t, outputs every 0.1 hr) restarted to t_end_hr"""
    groups = {"run": {"scene": "tde", "output_dir": str(out), "t_end": t_end_hr, "t_unit": "hr",
                      "dt_output": 0.1, "dt_checkpoint": 100.0, "restart": True},
              "blackhole": {"mass_msun": 1e6, "spin": spin, "coords": coords},
              "star": {"ic_file": str(star_file), "n_particles": N_STAR},
              "orbit": {"beta": 1.0, "r0_rt": 1.5}}
    return run_engine_nml(tmp_path, namelist(**groups), name="restart.nml")


def cm_track(out):
    e = np.genfromtxt(Path(out) / "evolution.csv", delimiter=",", names=True)
    with h5py.File(Path(out) / "snap_0000.h5") as f:
        h = dict(f["Header"].attrs)
    return e, h


@pytest.fixture(scope="module")
def weak_field_runs(relaxed_star, tmp_path_factory):
    d = tmp_path_factory.mktemp("weak")
    # beta = 0.2: r_p = 5 r_t = 236 M (tidal coupling O((R*/r_p)^2) ~ 4e-6); from 1.25 r_p to 3 hr after
    return {c: run_tde(d, relaxed_star, c, 0.0, 0.2, 6.25, 3.0, 0.25) for c in ("KS", "BL", "newtonian")}


@pytest.mark.parametrize("coords", ["KS", "BL"])
def test_weak_field_centre_of_mass_follows_geodesic(weak_field_runs, coords):
    e, h = cm_track(weak_field_runs[coords])
    cm = np.c_[e["cm_x"], e["cm_y"], e["cm_z"]]
    ref = geodesic_ref.integrate(h["InitialCMPosition"], h["InitialCMVelocity"], 0.0, coords, e["t"])
    r = np.linalg.norm(ref.pos, axis=1)
    deviation = np.linalg.norm(cm - ref.pos, axis=1) / r
    assert r.min() < 1.05 * 235.6 and e["t"][-1] > h["PericentreTime"]  # through pericentre
    assert deviation.max() < 1e-4, deviation.max()


def test_weak_field_star_stays_in_equilibrium_in_every_mode(weak_field_runs):
    final = {}
    for coords, out in weak_field_runs.items():
        snaps = sorted(Path(out).glob("snap_[0-9]*.h5"))
        _, f0 = snapshot.read_snapshot(snaps[0])
        _, f1 = snapshot.read_snapshot(snaps[-1])
        m = f1["Masses"]
        cm = (f1["Coordinates"] * m[:, None]).sum(0) / m.sum()
        r = np.linalg.norm(f1["Coordinates"] - cm, axis=1)
        r_star = 0.4742  # R_sun in r_g of 1e6 M_sun
        assert m[r < 1.2 * r_star].sum() / m.sum() > 0.99, coords
        rho0 = np.sort(f0["Density"])[-20:].mean()
        rho1 = np.sort(f1["Density"])[-20:].mean()
        assert abs(rho1 / rho0 - 1) < 0.05, (coords, rho1 / rho0)
        final[coords] = (rho1 / rho0, (m * f1["InternalEnergy"]).sum())
    # far from the hole the three modes give the same star
    for coords in ("BL", "newtonian"):
        assert abs(final[coords][0] - final["KS"][0]) < 0.02
        assert abs(final[coords][1] / final["KS"][1] - 1) < 0.01


def test_times_count_from_pericentre(weak_field_runs):
    out = weak_field_runs["KS"]
    times = []
    for snap in sorted(Path(out).glob("snap_[0-9]*.h5")):
        with h5py.File(snap) as f:
            times.append(f["Header"].attrs["TimeSincePericentre"])
    hr = HOUR_S / (G_CGS * 1e6 * MSUN_G / C_CGS**3)
    times = np.array(times[1:]) / hr
    assert np.allclose(times, np.round(times / 0.25) * 0.25, atol=1e-9)  # multiples of dt_output
    assert times[-1] == pytest.approx(3.0)


def test_deep_encounter_conserves_mass_through_accretion(relaxed_star, tmp_path):
    """beta = 11: r_p = 4.3 M, just outside the marginally bound orbit; much of the star is swallowed."""
    out = run_tde(tmp_path, relaxed_star, "KS", 0.0, 11.0, 1.5, 0.15, 0.05)
    with h5py.File(out / "accreted.h5") as f:
        accreted = f["Masses"][()].sum()
        ids_acc = f["ParticleIDs"][()]
    _, last = snapshot.read_snapshot(sorted(out.glob("snap_[0-9]*.h5"))[-1])
    _, first = snapshot.read_snapshot(out / "snap_0000.h5")
    assert accreted > 0
    assert last["Masses"].sum() + accreted == pytest.approx(first["Masses"].sum(), rel=1e-14)
    assert np.all(np.isfinite(last["Coordinates"])) and np.all(np.isfinite(last["InternalEnergy"]))
    assert set(ids_acc).isdisjoint(set(last["ParticleIDs"]))
    assert len(ids_acc) + len(last["ParticleIDs"]) == N_STAR


def test_pericentre_inside_accretion_radius_rejected(relaxed_star, tmp_path):
    groups = {"run": {"scene": "tde", "output_dir": str(tmp_path / "out"), "t_end": 1.0, "t_unit": "hr"},
              "blackhole": {"spin": 0.0, "coords": "KS"},
              "star": {"ic_file": str(relaxed_star)}, "orbit": {"beta": 30.0}}
    result = run_engine_nml(tmp_path, namelist(**groups))
    assert result.returncode == 2 and "orbit" in result.stderr
    assert not (tmp_path / "out").exists()


def test_tde_restart_reproduces_uninterrupted_run(relaxed_star, tmp_path):
    full, part = tmp_path / "full", tmp_path / "part"
    full.mkdir(), part.mkdir()
    out_full = run_tde(full, relaxed_star, "BL", 0.5, 1.0, 1.5, -0.2, 0.1)
    out_part = run_tde(part, relaxed_star, "BL", 0.5, 1.0, 1.5, -0.4, 0.1)
    result = restart_tde(part, out_part, relaxed_star, "BL", 0.5, -0.2)
    assert result.returncode == 0, result.stderr
    a = snapshot.read_snapshot(sorted(out_full.glob("snap_[0-9]*.h5"))[-1])[1]
    b = snapshot.read_snapshot(sorted(out_part.glob("snap_[0-9]*.h5"))[-1])[1]
    for key in ("Coordinates", "Velocities", "InternalEnergy", "Density", "LorentzFactor"):
        assert np.array_equal(a[key], b[key]), key


def test_a_checkpoint_of_the_two_part_layout_restarts_a_newtonian_run_bit_for_bit(relaxed_star, tmp_path):
    """Before 0.6.5 every SPH checkpoint held the SPH and self-gravity accelerations apart
    (SPH_AccSPH, SPH_AccGrav), the auxiliaries in double precision, and SPH_Balsara. A
    scene that is not relativistic now stores one sum (SPH_AccForce, particle_fields.f90
    need_newtonian). It still accepts an older checkpoint, whose two parts it reads as
    their sum; the restart's first force evaluation then recomputes every particle's
    forces. The checkpoint of a Newtonian-hole run, rewritten in the old layout (the
    single-precision datasets widened to double, which reads back exactly), restarts to
    the uninterrupted run's state bit for bit."""
    full, part = tmp_path / "full", tmp_path / "part"
    full.mkdir(), part.mkdir()
    out_full = run_tde(full, relaxed_star, "newtonian", 0.0, 1.0, 1.5, -0.2, 0.1)
    out_part = run_tde(part, relaxed_star, "newtonian", 0.0, 1.0, 1.5, -0.4, 0.1)
    latest = out_part / (out_part / "checkpoint_latest").read_text().strip()
    with h5py.File(latest, "r+") as f:
        group = f["Checkpoint"]
        assert "SPH_AccSPH" not in group and "SPH_AccGrav" not in group and "SPH_Balsara" not in group
        total = group["SPH_AccForce"][()]
        for name, values in (("SPH_AccSPH", total), ("SPH_AccGrav", np.zeros_like(total))):
            group.create_dataset(name, data=values)
        del group["SPH_AccForce"]
        widened = [k for k, ds in group.items() if ds.dtype == np.float32]
        assert "SPH_Omega" in widened and "SPH_Alpha" in widened
        for name in widened:
            values = group[name][()].astype(np.float64)
            del group[name]
            group.create_dataset(name, data=values)
        group.create_dataset("SPH_Balsara", data=np.ones(len(total)))
    result = restart_tde(part, out_part, relaxed_star, "newtonian", 0.0, -0.2)
    assert result.returncode == 0, result.stderr
    assert "trying the older checkpoints" not in result.stdout
    a = snapshot.read_snapshot(sorted(out_full.glob("snap_[0-9]*.h5"))[-1])[1]
    b = snapshot.read_snapshot(sorted(out_part.glob("snap_[0-9]*.h5"))[-1])[1]
    for key in ("Coordinates", "Velocities", "InternalEnergy", "Density", "Potential"):
        assert np.array_equal(a[key], b[key]), key


def test_relaxed_star_takes_the_mass_and_radius_of_star_group(relaxed_star, tmp_path):
    """A relaxed star (Scene 'relax', written in its own units) given to a white-dwarf run is
    scaled homologously to &star mass_msun, radius_rsun, not left at the M* and R* it was
    relaxed with (the star cache keeps one solar-unit star per N): extent and mass against
    the file's, scaled by hand."""
    from pytdek.constants import RSUN_CM
    mass, radius = 0.6, 0.014
    out = run_tde(tmp_path, relaxed_star, "newtonian", 0.0, 0.1, 11.0, 0.0, 0.001,
                  star__mass_msun=mass, star__radius_rsun=radius)
    hdr, f = snapshot.read_snapshot(relaxed_star)
    first = snapshot.load(snapshot.snapshot_paths(out)[0])
    r_g = G_CGS * 1e6 * MSUN_G / C_CGS**2
    scale = radius * RSUN_CM / r_g / (float(hdr["UnitLength_in_cm"]) / RSUN_CM)  # file length unit -> r_g
    def extent(pos, m):
        cm = (m[:, None] * pos).sum(axis=0) / m.sum()
        return np.linalg.norm(pos - cm, axis=1).max()
    np.testing.assert_allclose(extent(first.pos, first.mass), extent(f["Coordinates"], f["Masses"]) * scale,
                               rtol=1e-6)
    np.testing.assert_allclose(first.mass.sum(), mass / 1e6, rtol=1e-12)
