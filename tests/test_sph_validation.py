"""Small-N smoke versions of the SPH validation benchmarks (benchmarks/sedov.py,
evrard.py, star_relaxation.py; full figures in docs/results/sph_validation.md).

Each runs the engine once at a resolution that takes seconds, and asserts only what
that resolution can honestly reach; the bounds are the measured small-N values with a
margin, and each says why it is looser than the benchmark target.
"""

import numpy as np
import pytest

from pytdek import snapshot, star
from pytdek import testproblems as tp
from pytdek import validation as val

GAMMA = 5.0 / 3.0


@pytest.fixture(scope="module", autouse=True)
def passive_openmp_wait():
    """OMP_WAIT_POLICY=passive for the engine runs of this module: on a machine shared
    with other jobs, spinning OpenMP threads made these runs 9x slower (60 s against
    7 s at load 4; the results do not depend on it)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("OMP_WAIT_POLICY", "passive")
        yield


def run_sedov(d, n_side):
    ic = tp.sedov_ic(n_side=n_side, geometry="sphere")
    snapshot.write_snapshot(d / "ic.h5", {}, val.gas_fields(ic))
    nml = val.write_namelist(d / "run.nml", {
        "run": {"scene": "gas", "output_dir": str(d / "out"), "t_end": SEDOV_T, "t_unit": "M",
                "dt_output": SEDOV_T, "dt_checkpoint": 1.0},
        "star": {"gamma": GAMMA},
        "particles": {"ic_file": str(d / "ic.h5")},
        "numerics": {"self_gravity": False}})
    val.run_scene(nml)
    header, f = snapshot.read_snapshot(val.snapshots(d / "out")[-1])
    t = float(header["Time"])
    assert t == pytest.approx(SEDOV_T)
    r = np.linalg.norm(f["Coordinates"], axis=1)
    spacing = ic["mass"][0] ** (1 / 3)
    shock = val.sedov_shock_radius_sph(r, f["Density"], 1.0, 0.5, 0.25 * spacing)
    return dict(out=d / "out", shock_error=shock["r_half"] / float(tp.sedov_shock_radius(t)) - 1)


@pytest.fixture(scope="module")
def sedov_runs(tmp_path_factory):
    return {n: run_sedov(tmp_path_factory.mktemp(f"sedov{n}"), n) for n in SEDOV_N_SIDES}


#: 4 n_side^3 FCC sites in the cube, ~2.1e3 / ~5.8e3 in the ball; h ~ 0.07 / 0.05, so at
#: t = 0.03 (R_s = 0.283) the shock is only 4-6 h from the centre and 3-4 h from the edge
SEDOV_N_SIDES = (10, 14)
SEDOV_T = 0.03


def test_sedov_small_converges_with_energy_conserved(sedov_runs):
    coarse, fine = (sedov_runs[n] for n in SEDOV_N_SIDES)
    # the benchmark target is 3 % (met at N = 6.9e4, docs/results/sph_validation.md);
    # at these resolutions the jump is smeared over a large part of R_s (Cullen & Dehnen
    # switch: +15.1 % and +7.0 % measured), so the test asks for convergence: the error
    # falls by at least 1.5x from n_side 10 to 14 (2.2x measured, ~h^2), below 10 % at 14
    assert abs(fine["shock_error"]) < abs(coarse["shock_error"]) / 1.5
    assert abs(fine["shock_error"]) < 0.10
    # (the density L1 is not yet monotone at these resolutions, 0.40 then 0.46 measured;
    # it falls from n_side 16 on, benchmarks/sedov.py records it)
    for run in (coarse, fine):
        # hydro without gravity conserves kinetic + thermal energy (E = 1 deposited)
        e = val.read_evolution(run["out"])
        total = e["e_kin"] + e["e_therm"]
        assert np.abs(total - total[0]).max() < 5e-3 * total[0]
        # the blast has turned a sizeable part of E into kinetic energy (similarity
        # solution: 0.283 E; 0.31-0.33 E in the benchmark), so only the lower side is checked
        assert e["e_kin"][-1] > 0.2 * total[0]


@pytest.fixture(scope="module")
def evrard_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("evrard")
    ic = tp.evrard_ic(EVRARD_N)
    snapshot.write_snapshot(d / "ic.h5", {}, val.gas_fields(ic))
    nml = val.write_namelist(d / "run.nml", {
        "run": {"scene": "gas", "output_dir": str(d / "out"), "t_end": EVRARD_T, "t_unit": "M",
                "dt_output": 0.1, "dt_checkpoint": 10.0},
        "star": {"gamma": GAMMA},
        "particles": {"ic_file": str(d / "ic.h5")}})
    val.run_scene(nml)
    return d / "out"


EVRARD_N = 1000
EVRARD_T = 1.3


def test_evrard_small_energy_through_bounce(evrard_run):
    e = val.read_evolution(evrard_run)
    total = e["e_kin"] + e["e_therm"] + e["e_grav"]
    # the benchmark target is 1 % (0.67 % at N = 1e4); N = 1e3 (h ~ 0.1 at the centre,
    # few particles per kernel through the bounce) loses 3.5 %: 5 % asked
    drift = np.abs(total - total[0]).max() / abs(total[0])
    assert drift < EVRARD_ENERGY_BOUND, drift
    # the bounce happened: the thermal energy peaked well above its initial 0.05 and the
    # potential energy dropped below -1.5 (1D reference: E_th max 1.76, E_pot min -2.55;
    # N = 1e3 reaches 1.17 and -1.84, N = 1e4 1.46 and -2.19)
    assert e["e_therm"].max() > 0.8
    assert e["e_grav"].min() < -1.5
    # initial energies near the exact ones (softening and discreteness: 1.9 % at N = 1e3)
    exact = tp.evrard_initial_energies()
    assert e["e_therm"][0] == pytest.approx(exact["thermal"], rel=1e-6)
    assert e["e_grav"][0] == pytest.approx(exact["potential"], rel=0.03)


EVRARD_ENERGY_BOUND = 0.05


@pytest.fixture(scope="module")
def star_runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("star")
    val.placed_star(d / "placed.h5", STAR_N)
    t = val.SOLAR_TDYN_S

    def groups(out, ic, t_end, damping):
        return {"run": {"scene": "relax", "output_dir": str(out), "t_end": t_end * t, "t_unit": "s",
                        "dt_output": t, "dt_checkpoint": 100 * t},
                "star": {"ic_file": str(ic)},
                "relax": {"method": "damped", "damping": damping, "ekin_stop": 0.0}}

    val.run_scene(val.write_namelist(d / "relax.nml", groups(d / "relax", d / "placed.h5",
                                                             STAR_RELAX_TDYN, 0.5)))
    val.run_scene(val.write_namelist(d / "eq.nml", groups(d / "eq", d / "relax" / "relaxed_star.h5",
                                                          STAR_EQ_TDYN, 0.0)))
    return d


STAR_N = 1000
STAR_RELAX_TDYN = 4.0
STAR_EQ_TDYN = 2.0


def test_small_relaxed_star_against_lane_emden(star_runs):
    prof = star.polytrope_profile(GAMMA)
    _, f = snapshot.read_snapshot(star_runs / "relax" / "relaxed_star.h5")
    e = val.read_evolution(star_runs / "relax")
    l1 = val.star_profile_l1(f, prof)
    c = val.central_density(f, prof, STAR_CENTRAL_RADIUS)
    # benchmark targets (N = 1e4): L1 < 5 %, rho_c within 5 %, E_grav within 2 % (2.9 %,
    # +2.2 %, -0.5 % measured). At N = 1e3 after 4 t_dyn (h ~ 0.15 R* at the centre,
    # 0.3 R* at the surface) the kernel smooths the profile over much of the star;
    # measured: L1 10.5 %, central density -10.7 % (inside 0.2 R*: 0.1 R* holds only 2
    # particles), E_grav -3.6 %
    assert l1["sph"] < STAR_L1_BOUND, l1
    assert abs(c["sph"] / c["le"] - 1) < STAR_CENTRAL_BOUND, c
    e_an = star.binding_energy_analytic(1.5)
    assert abs(e["e_grav"][-1] / e_an - 1) < STAR_EGRAV_BOUND, e["e_grav"][-1]


STAR_L1_BOUND = 0.15
STAR_CENTRAL_BOUND = 0.15
STAR_CENTRAL_RADIUS = 0.2
STAR_EGRAV_BOUND = 0.05


def test_small_star_stays_in_equilibrium(star_runs):
    prof = star.polytrope_profile(GAMMA)
    snaps = val.snapshots(star_runs / "eq")
    rho_c = np.array([val.central_density(snapshot.read_snapshot(p)[1], prof, STAR_CENTRAL_RADIUS)["sph"]
                      for p in snaps])
    last = snapshot.read_snapshot(snaps[-1])[1]
    drift = val.star_energy_drift(star_runs / "eq")
    # benchmark targets over 20 t_dyn: central density < 2 % (NOT met at N = 1e4: +18 %,
    # the low-entropy surface particles of the placement sink to the centre), energy
    # < 0.5 %. Over 2 t_dyn at N = 1e3: 1.7 % and 0.06 % measured; 5 % and 0.5 % asked
    assert np.abs(rho_c / rho_c[0] - 1).max() < STAR_CENTRAL_DRIFT_BOUND, rho_c
    assert drift["max"] < STAR_ENERGY_DRIFT_BOUND, drift
    # 99.9 % of 1e3 particles is all but one: the bound asks for all but 2
    assert val.mass_fraction_inside(last, 1.1) >= 0.998


STAR_CENTRAL_DRIFT_BOUND = 0.05
STAR_ENERGY_DRIFT_BOUND = 0.005
