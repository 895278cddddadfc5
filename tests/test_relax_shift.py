"""Scene relax, method 'shift' (fortran/evolve/relax_shift.f90): a small placed polytrope
relaxed by displacement, checked against an independent Lane–Emden solution (scipy), by
its residual forces (the engine's force evaluation through the bindings, placed against
relaxed) and by its equilibrium once released with the full energy equation."""

import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import namelist, run_engine_nml
from pytdek import _tdek, gravity, snapshot, star
from pytdek.constants import G_CGS, MSUN_G, RSUN_CM
from pytdek.engine import engine_path

GAMMA = 5.0 / 3.0
N_INDEX = 1.5
N_STAR = 2000
T_DYN_S = (RSUN_CM**3 / (G_CGS * MSUN_G)) ** 0.5  # solar star
#: the relaxation may take at most this many t_dyn of its iteration clock (as the star cache)
RELAX_CAP_TDYN = 10.0
EQUILIBRIUM_TDYN = 2.0


def lane_emden_scipy(n):
    """(xi, theta, xi_1) of the Lane–Emden equation integrated by scipy's DOP853 to the
    surface, independent of fortran/stars/lane_emden.f90"""
    def rhs(xi, y):
        theta, dtheta = y
        return [dtheta, -max(theta, 0.0) ** n - 2.0 * dtheta / xi]

    def surface(xi, y):
        return y[0]
    surface.terminal = True
    xi0 = 1e-6
    y0 = [1.0 - xi0**2 / 6.0, -xi0 / 3.0]
    sol = solve_ivp(rhs, (xi0, 10.0), y0, method="DOP853", rtol=1e-11, atol=1e-13,
                    events=surface, dense_output=True)
    xi_1 = sol.t_events[0][0]
    xi = np.linspace(xi0, xi_1, 4000)
    return xi, np.clip(sol.sol(xi)[0], 0.0, None), xi_1, -sol.sol(xi_1)[1] * xi_1**2


def lane_emden_density(r):
    """rho(r) of the n = 1.5 polytrope with G = M = R = 1"""
    xi, theta, xi_1, mu_1 = lane_emden_scipy(N_INDEX)
    rho_c = xi_1**3 / (4.0 * np.pi * mu_1)   # M = 4 pi rho_c (R/xi_1)^3 mu_1
    return np.interp(r * xi_1, xi, rho_c * theta**N_INDEX)


def relax_namelist(out, ic_file, **relax):
    return namelist(run={"scene": "relax", "output_dir": str(out), "t_end": RELAX_CAP_TDYN * T_DYN_S,
                         "t_unit": "s", "dt_output": RELAX_CAP_TDYN * T_DYN_S,
                         "dt_checkpoint": RELAX_CAP_TDYN * T_DYN_S},
                    star={"ic_file": str(ic_file), "gamma": GAMMA},
                    relax={"method": "shift", **relax})


@pytest.fixture(scope="module")
def shifted(tmp_path_factory):
    d = tmp_path_factory.mktemp("shift")
    ic = star.polytrope_particles(N_STAR, gamma=GAMMA, seed=4)
    snapshot.write_snapshot(d / "placed.h5", {"Scene": "placed", "Gamma": GAMMA}, star.snapshot_fields(ic))
    result = run_engine_nml(d, relax_namelist(d / "out", d / "placed.h5"))
    assert result.returncode == 0, result.stderr
    return d, result.stdout


def radii(f):
    m = f["Masses"]
    cm = (f["Coordinates"] * m[:, None]).sum(0) / m.sum()
    return np.linalg.norm(f["Coordinates"] - cm, axis=1)


def test_shift_relaxation_stops_on_its_criterion_with_one_entropy(shifted):
    d, stdout = shifted
    assert "tdek: relaxed: rms shift" in stdout, stdout[-2000:]
    header, f = snapshot.read_snapshot(d / "out" / "relaxed_star.h5")
    m = f["Masses"]
    cm = (f["Coordinates"] * m[:, None]).sum(0) / m.sum()
    assert np.abs(cm).max() < 1e-12 and np.all(f["Velocities"] == 0.0)
    k_poly = (GAMMA - 1.0) * f["InternalEnergy"] / f["Density"] ** (GAMMA - 1.0)
    assert np.ptp(k_poly) < 1e-12 * k_poly.max()
    # the placed star's K (Lane–Emden u and rho of the set-up), not another one
    prof = star.polytrope_profile(GAMMA)
    assert k_poly.mean() == pytest.approx(prof["k_poly"], rel=1e-6)


def test_shifted_star_matches_an_independent_lane_emden_profile(shifted):
    d, _ = shifted
    _, f = snapshot.read_snapshot(d / "out" / "relaxed_star.h5")
    r, m, rho = radii(f), f["Masses"], f["Density"]
    inside = r < 0.9
    rho_le = lane_emden_density(r[inside])
    l1 = np.sum(m[inside] * np.abs(rho[inside] / rho_le - 1.0)) / m[inside].sum()
    core = r < 0.2
    central = rho[core].mean() / lane_emden_density(r[core]).mean() - 1.0
    e_grav = 0.5 * np.sum(m * f["Potential"])
    # N = 2000 (h ~ 0.1 R* at the centre, the kernel smooths the core): measured L1 5.6 %,
    # central -4.9 %, E_grav -1.3 % (18 iterations)
    assert l1 < 0.06, l1
    assert abs(central) < 0.06, central
    assert e_grav == pytest.approx(-3.0 / (5.0 - N_INDEX), rel=0.02)


def residual_force(f):
    """mass-weighted rms |a_pressure + a_gravity| / |a_gravity| of the star at rest, from the
    engine's force evaluation, with u = K rho^(gamma-1)/(gamma-1) at the SPH density"""
    n = len(f["Masses"])
    k_poly = star.polytrope_profile(GAMMA)["k_poly"]
    pos = np.asfortranarray(f["Coordinates"].T.copy())
    vel = np.zeros((3, n), order="F")
    m, h = f["Masses"].copy(), f["SmoothingLength"].copy()
    u = f["InternalEnergy"].copy()
    for _ in range(2):   # the second pass with u at the first pass's SPH density
        hh = h.copy()
        rho, _, acc_sph, acc_grav, *_, order, _, _, ierr = _tdek.bind_sph.sph_step_eval(
            pos, vel, m, u, np.zeros(n), GAMMA, gravity.THETA, hh)
        assert ierr == 0
        u = k_poly * rho ** (GAMMA - 1.0) / (GAMMA - 1.0)
        h = hh
    net = np.linalg.norm(acc_sph + acc_grav, axis=0) / np.linalg.norm(acc_grav, axis=0)
    return float(np.sqrt(np.sum(m * net**2) / m.sum()))


def test_shifting_removes_most_of_the_placed_stars_force_imbalance(shifted):
    d, _ = shifted
    placed = snapshot.read_snapshot(d / "placed.h5")[1]
    relaxed = snapshot.read_snapshot(d / "out" / "relaxed_star.h5")[1]
    before, after = residual_force(placed), residual_force(relaxed)
    # measured at N = 2000: 0.123 placed, 0.014 relaxed
    assert after < 0.25 * before, (before, after)


def central_density_track(out):
    values = []
    for path in sorted(Path(out).glob("snap_[0-9][0-9][0-9][0-9].h5")):
        f = snapshot.read_snapshot(path)[1]
        values.append(f["Density"][radii(f) < 0.2].mean())
    return np.array(values)


def test_shifted_star_stays_in_equilibrium_with_the_full_energy_equation(shifted, tmp_path):
    d, _ = shifted
    text = namelist(run={"scene": "gas", "output_dir": str(tmp_path / "eq"), "t_end": EQUILIBRIUM_TDYN,
                         "t_unit": "M", "dt_output": 0.25, "dt_checkpoint": 100.0},
                    star={"gamma": GAMMA}, particles={"ic_file": str(d / "out" / "relaxed_star.h5")})
    result = run_engine_nml(tmp_path, text)
    assert result.returncode == 0, result.stderr
    rho_c = central_density_track(tmp_path / "eq")
    e = np.genfromtxt(tmp_path / "eq" / "evolution.csv", delimiter=",", names=True)
    total = e["e_kin"] + e["e_therm"] + e["e_grav"]
    # measured at N = 2000 over 2 t_dyn: central density within 0.35 %, energy 7e-6 (the
    # placed star released unrelaxed: 14 %); the benchmark's targets (N = 1e4, 20 t_dyn)
    # are 2 % and 0.5 %
    assert np.abs(rho_c / rho_c[0] - 1.0).max() < 0.02, rho_c / rho_c[0]
    assert np.abs(total / total[0] - 1.0).max() < 0.005
    # the kinetic energy the released star picks up stays small against its binding:
    # measured 3.7e-4 (the placed star unrelaxed: 1.7e-3)
    assert e["e_kin"].max() < 1e-3 * abs(e["e_grav"][0]), e["e_kin"].max()


def test_an_unknown_relaxation_method_is_refused(tmp_path):
    ic = star.polytrope_particles(200, gamma=GAMMA, seed=1)
    snapshot.write_snapshot(tmp_path / "placed.h5", {"Scene": "placed"}, star.snapshot_fields(ic))
    result = run_engine_nml(tmp_path, relax_namelist(tmp_path / "out", tmp_path / "placed.h5").replace(
        "method = 'shift'", "method = 'glass'"))
    assert result.returncode == 2 and "relax.method" in result.stderr, result.stderr


def test_sigterm_stops_a_shift_relaxation_and_the_restart_finishes_it(tmp_path):
    """shift_stop = 0: the relaxation would run to t_end (its only output); SIGTERM ends it
    after the current iteration with a checkpoint, and the restart writes the star"""
    ic = star.polytrope_particles(1000, gamma=GAMMA, seed=2)
    snapshot.write_snapshot(tmp_path / "placed.h5", {"Scene": "placed"}, star.snapshot_fields(ic))
    (tmp_path / "run.nml").write_text(relax_namelist(tmp_path / "out", tmp_path / "placed.h5", shift_stop=0.0))
    run = subprocess.Popen([str(engine_path()), str(tmp_path / "run.nml")], stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60.0
    while not (tmp_path / "out" / "snap_0000.h5").exists():
        assert time.monotonic() < deadline and run.poll() is None, "the run did not start"
        time.sleep(0.05)
    time.sleep(0.5)
    sent = time.monotonic()
    run.send_signal(signal.SIGTERM)
    _, err = run.communicate(timeout=120)
    assert time.monotonic() - sent < 10.0, "the stop must not wait for the end of the relaxation"
    assert run.returncode == 128 + signal.SIGTERM, err
    assert (tmp_path / "out" / "checkpoint_latest").exists()
    assert not (tmp_path / "out" / "relaxed_star.h5").exists()
    done = subprocess.run([str(engine_path()), str(tmp_path / "run.nml"), "--set", "run.restart=.true."],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / "relaxed_star.h5").exists()
