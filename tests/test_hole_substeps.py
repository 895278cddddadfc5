"""&numerics hole_substeps (fortran/evolve/sph_evolve.f90, integrator.f90 hole_flow and
implicit_kick with force_part; docs/decisions/hole-substeps.md): each SPH step is split into half kicks of the
star's own forces around the hole's geodesic flow on fourth-order substeps.

Checked against conservation laws, not against the engine: a star's passage of pericentre
conserves the Newtonian total energy sum m (v^2/2 - 1/r + u) + E_self exactly in Newtonian
coordinates, and in Kerr-Schild the fluid's Killing energy sum m [(1 + gamma u) E - (gamma - 1)
u / Gamma] + E_self (E = -u_t, from pytdek's own metric) to first order beyond the Newtonian
limit; the split steps must conserve both far better than the unsplit KDK, whose error is the
leapfrog's phase error of the orbit on the star's Courant steps."""

import numpy as np
import pytest

from conftest import namelist, run_engine_nml
from pytdek import kerr, snapshot, star

N_STAR = 500
GAMMA = 5.0 / 3.0


@pytest.fixture(scope="module")
def placed_star(tmp_path_factory):
    d = tmp_path_factory.mktemp("star")
    ic = star.polytrope_particles(N_STAR, gamma=GAMMA, seed=11)
    snapshot.write_snapshot(d / "placed.h5", {"Scene": "placed"}, star.snapshot_fields(ic))
    return d / "placed.h5"


def passage(tmp_path, star_file, coords, split, name, beta=2.0):
    """beta = 2 from 2 r_t to 2 h after pericentre; the snapshots' paths"""
    out = tmp_path / name
    groups = {"run": {"scene": "tde", "output_dir": str(out), "t_end": 2.0, "t_unit": "hr", "dt_output": 1.0},
              "blackhole": {"mass_msun": 1e6, "spin": 0.0, "coords": coords},
              "star": {"ic_file": str(star_file), "n_particles": N_STAR},
              "orbit": {"beta": beta, "r0_rt": 2.0},
              "numerics": {"hole_substeps": split}}
    result = run_engine_nml(tmp_path, namelist(**groups), name=f"{name}.nml")
    assert result.returncode == 0, result.stdout + result.stderr
    return sorted(out.glob("snap_[0-9]*.h5"))


def energy(path):
    """(conserved energy, |E_star|) of a snapshot (see the module docstring)"""
    s = snapshot.load(path)
    m, u, pot, v = s.mass, s.fields["InternalEnergy"], s.fields["Potential"], s.vel
    e_self = 0.5 * np.sum(m * pot)
    if s.coords == "newtonian":
        e = np.sum(m * (0.5 * np.sum(v * v, axis=1) - 1.0 / np.linalg.norm(s.pos, axis=1) + u)) + e_self
    else:
        e_geo, _, _ = kerr.constants_of_motion(s.pos, v, s.spin, s.coords)
        lorentz = s.fields["LorentzFactor"]
        e = np.sum(m * ((1.0 + GAMMA * u) * e_geo - (GAMMA - 1.0) * u / lorentz - 1.0)) + e_self
    vcm = np.sum(m[:, None] * v, axis=0) / np.sum(m)
    e_star = 0.5 * np.sum(m * np.sum((v - vcm) ** 2, axis=1)) + np.sum(m * u) + e_self
    return e, abs(e_star)


def energy_error(snaps):
    e0, e_star = energy(snaps[0])
    return max(abs(energy(s)[0] - e0) for s in snaps[1:]) / e_star


@pytest.mark.parametrize("coords", ["newtonian", "KS"])
def test_split_steps_conserve_the_passage_energy_far_better(tmp_path, placed_star, coords):
    split = energy_error(passage(tmp_path, placed_star, coords, True, f"split_{coords}"))
    unsplit = energy_error(passage(tmp_path, placed_star, coords, False, f"unsplit_{coords}"))
    # measured (N = 500, 2 h after a beta = 2 pericentre from 2 r_t): split 0.05, unsplit 1.9
    # (Newtonian) in units of the star's binding energy; the unsplit error is the KDK orbit's
    assert split < 0.1 * unsplit, (split, unsplit)
    assert split < 0.1, split

