"""The accretion path of the SPH evolution (sph_evolve.f90, docs/decisions/accretion-path.md):
the orbital step in the Kerr r, failed steps retried on finer levels, captures only of
plunging particles, no non-finite state left in the sums, and the force covector F_0."""

import numpy as np
import pytest

from pytdek import kerr, sph
from pytdek._tdek import bind_accretion as ba
from _particle_sets import lattice

BL, KS = 2, 3           # spacetime.f90 coords_names, 1-based
SPIN = 0.98             # the white-dwarf stress case: 1.5 r_acc = 1.82 M > r_mb = 1.30 M


def _kerr_cartesian(r, theta, phi, a):
    """Cartesian-like position of (r, theta, phi): |x|^2 = r^2 + a^2 sin^2 theta (both forms)."""
    rho = np.sqrt(r * r + a * a) * np.sin(theta)
    return np.array([rho * np.cos(phi), rho * np.sin(phi), r * np.cos(theta)])


@pytest.mark.parametrize("coords", [BL, KS])
def test_orbital_step_uses_the_kerr_radius(coords):
    a, eta, r = 0.9, 0.05, 2.0
    thetas = [0.05, np.pi / 4, np.pi / 2]
    x = np.array([_kerr_cartesian(r, th, 0.3, a) for th in thetas])
    assert np.allclose(kerr.radius(x, a), r, rtol=1e-14)
    assert np.ptp(np.linalg.norm(x, axis=1)) > 0.1        # the same r, different |x|
    dt, ierr = ba.accretion_wanted_dt(coords, a, eta, np.asfortranarray(x.T))
    assert ierr == 0
    # eta (r^3 / M)^(1/2) with the Kerr r for every one (|x| would give up to 14 % more)
    assert np.allclose(dt, eta * r**1.5, rtol=1e-14, atol=0.0)


def _bl_clump(r0, spacing, vr, a, nside=3):
    """a lattice of gas centred on the equator at Kerr r ~ r0, falling in with KS velocity
    vr along x, given in BL"""
    pos = lattice(nside, spacing)
    pos -= pos.mean(axis=0)
    pos[:, 0] += np.sqrt(r0**2 + a**2)
    vel = np.zeros_like(pos)
    vel[:, 0] = vr
    return kerr.ks_to_bl(pos, vel, a)


def _interval(pos, vel, dt_sync, max_level, a=SPIN, coords=BL, u0=1e-6, m=1e-12, spacing=0.2, alpha_min=0.1,
              hole_substeps=True):
    n = len(pos)
    p = np.asfortranarray(pos.T.copy())
    v = np.asfortranarray(vel.T.copy())
    mass = np.full(n, m)
    u = np.full(n, u0)
    h = np.full(n, 1.2 * spacing)
    rho, lorentz, acc, n_out, n_dep, dep_ids, dep_mass, counters, ierr = ba.accretion_interval(
        coords, a, 10.0, max_level, 0, int(hole_substeps), alpha_min, dt_sync, p, v, mass, u, h)
    return dict(pos=p[:, :n_out].T, vel=v[:, :n_out].T, u=u[:n_out], rho=rho[:n_out],
                lorentz=lorentz[:n_out], acc=acc[:, :n_out].T, mass=mass[:n_out],
                departed=dep_ids[:n_dep], departed_mass=dep_mass, ierr=ierr,
                light_cone=counters[0], kick_failures=counters[1], retries=counters[2],
                captures=counters[3])


def test_unconverged_kick_is_retried_on_a_finer_level():
    # gas at r ~ 1.9 M with one coarse level: some closing kicks cannot converge; they are
    # redone on a finer level (no explicit fallback) and the interval completes
    pos, vel = _bl_clump(1.9, 0.2, -0.5, SPIN)
    out = _interval(pos, vel, 1.0, 1)
    assert out["ierr"] == 0
    assert out["kick_failures"] > 0
    assert out["retries"] == out["kick_failures"] + out["light_cone"]
    assert out["captures"] == 0 and len(out["departed"]) == 0
    for key in ("pos", "vel", "u", "rho", "acc"):
        assert np.all(np.isfinite(out[key])), key
    assert np.all(out["lorentz"] >= 1.0)


def test_a_retried_step_is_the_step_on_the_finer_level():
    # with u = 0 and alpha = 0 the first steps carry no SPH force: a retried step must then
    # be the same two KDK steps that a run forced onto the finer level takes (two intervals
    # of dt/2 on level 0); the old explicit fallback kick would differ at O(dt^2). A retry
    # redoes the step as unsplit KDK steps (hole substeps or not), so the comparison is made
    # with unsplit steps
    a, spacing, dt = SPIN, 0.5, 1.0
    pos, vel = _bl_clump(2.2, spacing, -0.3, a, nside=2)
    kw = dict(u0=0.0, spacing=spacing, alpha_min=0.0, hole_substeps=False)
    coarse = _interval(pos, vel, dt, 1, **kw)
    half = _interval(pos, vel, 0.5 * dt, 0, **kw)
    fine = _interval(half["pos"], half["vel"], 0.5 * dt, 0, **kw)
    assert coarse["ierr"] == half["ierr"] == fine["ierr"] == 0
    assert half["retries"] == fine["retries"] == 0 and half["kick_failures"] == fine["kick_failures"] == 0
    assert coarse["kick_failures"] > 0 and coarse["retries"] == coarse["kick_failures"]
    dx = np.max(np.abs(coarse["pos"] - fine["pos"]), axis=1)
    dv = np.max(np.abs(coarse["vel"] - fine["vel"]), axis=1)
    same = (dx < 1e-12) & (dv < 1e-12)
    # exactly the retried particles took the fine steps; the others one coarse step
    assert same.sum() == coarse["retries"]
    assert np.all(dx[~same] > 1e-6)


def test_captured_particles_leave_no_infinities_in_their_neighbours():
    # a forced light-cone failure: gas at r ~ 1.85 M with dt_sync = 1.5 M on at most two
    # levels; the particles that fail on every level are captured (plunging), their
    # neighbours keep finite states and the mass is all accounted for
    pos, vel = _bl_clump(1.85, 0.2, -0.5, SPIN)
    n = len(pos)
    out = _interval(pos, vel, 1.5, 1)
    assert out["ierr"] == 0
    assert out["light_cone"] > 0
    assert out["captures"] > 0
    assert len(out["departed"]) == out["captures"]
    assert len(out["pos"]) == n - out["captures"] > 0
    for key in ("pos", "vel", "u", "rho", "acc"):
        assert np.all(np.isfinite(out[key])), key
    assert np.all(out["lorentz"] >= 1.0) and np.all(out["rho"] > 0.0)
    assert out["mass"].sum() + out["departed_mass"] == pytest.approx(n * 1e-12, rel=1e-14)


def _radial_roots_plunging(energy, lz, carter, r, a):
    """independent plunge test: no real root of the quartic R(r) (eq. A.12) in (r+, r)"""
    # R = [E (r^2 + a^2) - a lz]^2 - (r^2 - 2 r + a^2) [r^2 + Q + (lz - a E)^2]
    k = carter + (lz - a * energy) ** 2
    p1 = np.polynomial.Polynomial([energy * a * a - a * lz, 0.0, energy]) ** 2
    p2 = np.polynomial.Polynomial([a * a, -2.0, 1.0]) * np.polynomial.Polynomial([k, 0.0, 1.0])
    roots = (p1 - p2).roots()
    r_plus = kerr.horizon_radius(a)
    real = roots[np.abs(roots.imag) < 1e-9].real
    return not np.any((real > r_plus) & (real < r))


def _bl_equatorial(r, rdot, omega, a):
    """BL Cartesian state on the equator at phi = 0 with dr/dt and dphi/dt"""
    s = np.sqrt(r * r + a * a)
    return np.array([s, 0.0, 0.0]), np.array([r / s * rdot, s * omega, 0.0])


def test_plunge_test_on_circular_and_infalling_states():
    a, r = SPIN, 1.75    # inside 1.5 r_acc = 1.82 M, outside the prograde ISCO (1.61 M)
    omega = 1.0 / (r**1.5 + a)   # prograde circular (Bardeen et al. 1972)
    x, v = _bl_equatorial(r, 0.0, omega, a)
    energy, lz, carter = kerr.constants_of_motion(x[None], v[None], a, "BL")
    e_circ = (r**1.5 - 2.0 * r**0.5 + a) / (r**0.75 * np.sqrt(r**1.5 - 3.0 * r**0.5 + 2.0 * a))
    assert energy[0] == pytest.approx(e_circ, rel=1e-12)     # the state is the one meant
    states = []
    # nearly circular, moving inwards: bound between two turning points, not plunging
    states.append(_bl_equatorial(r, -1e-3, omega, a))
    # falling in with zero angular momentum (co-rotating with the frame, dphi/dt = omega_ZAMO:
    # r = 1.75 M lies in the ergosphere) and with 80 % of the circular rate: plunging
    delta = r * r - 2.0 * r + a * a
    omega_zamo = 2.0 * a * r / ((r * r + a * a) ** 2 - a * a * delta)
    states.append(_bl_equatorial(r, -0.01, omega_zamo, a))
    states.append(_bl_equatorial(r, -0.02, 0.8 * omega, a))
    # the same circular orbit moving outwards: not a capture
    states.append(_bl_equatorial(r, 1e-3, omega, a))
    x = np.array([s[0] for s in states])
    v = np.array([s[1] for s in states])
    plunging, ierr = ba.accretion_plunging(BL, a, np.asfortranarray(x.T), np.asfortranarray(v.T))
    assert ierr == 0
    assert list(plunging) == [0, 1, 1, 0]
    energy, lz, carter = kerr.constants_of_motion(x, v, a, "BL")
    assert [_radial_roots_plunging(energy[j], lz[j], carter[j], r, a) for j in range(3)] == [False, True, True]
    # and in KS, the same events
    xk, vk = kerr.bl_to_ks(x, v, a)
    plunging_ks, ierr = ba.accretion_plunging(KS, a, np.asfortranarray(xk.T), np.asfortranarray(vk.T))
    assert list(plunging_ks) == [0, 1, 1, 0]


def test_plunge_test_agrees_with_the_roots_of_the_quartic():
    a = SPIN
    rng = np.random.default_rng(7)
    xs, vs = [], []
    while len(xs) < 200:
        r = rng.uniform(1.25, 1.82)
        theta = rng.uniform(0.3, np.pi - 0.3)
        x = _kerr_cartesian(r, theta, rng.uniform(0, 2 * np.pi), a)
        v = rng.normal(size=3) * rng.uniform(0.02, 0.3)
        try:
            kerr.constants_of_motion(x[None], v[None], a, "BL")
        except ValueError:
            continue     # not timelike there
        xs.append(x)
        vs.append(v)
    x, v = np.array(xs), np.array(vs)
    plunging, ierr = ba.accretion_plunging(BL, a, np.asfortranarray(x.T), np.asfortranarray(v.T))
    assert ierr == 0
    energy, lz, carter = kerr.constants_of_motion(x, v, a, "BL")
    r = kerr.radius(x, a)
    inwards = kerr.radius(x + 1e-7 * v, a) < r
    expected = [bool(inwards[j]) and _radial_roots_plunging(energy[j], lz[j], carter[j], r[j], a)
                for j in range(len(x))]
    assert 20 < sum(expected) < 180          # both kinds are present
    assert list(plunging.astype(bool)) == expected


def _star_state(vel_of, n_side=8, gamma=5.0 / 3.0):
    """a uniform lattice 'star' (P = K rho^gamma) with the velocity field vel_of(x): the SPH
    density, div v, pressure acceleration and du/dt of every particle"""
    pos = lattice(n_side, 1.0 / n_side)
    pos -= pos.mean(axis=0)
    mass = np.full(len(pos), 1.0 / len(pos))
    vel = vel_of(pos)
    d = sph.density_full(pos, mass, vel=vel)
    u = 0.3 * d["rho"] ** (gamma - 1.0) / (gamma - 1.0)
    f = sph.hydro_forces(pos, vel, mass, d["h"], d["rho"], u, d["omega"], alpha=0.0, gamma=gamma)
    return pos, vel, u, d, f


def _covector(vel, u, d, f, gamma, acc_grav, dpot_dt, coords=KS):
    m = len(u)
    force, ierr = ba.accretion_force_covector(
        coords, 0.5, gamma, np.asfortranarray(vel.T), u, np.ones(m), f["dudt"], d["divv"],
        np.zeros(m), np.asfortranarray((f["acc_pressure"] + f["acc_visc"]).T),
        np.asfortranarray(acc_grav.T), dpot_dt)
    assert ierr == 0
    return force.T


def test_force_covector_of_a_translating_star():
    # uniform translation: du/dt = 0, div v = 0, Phi moves with the star (dPhi/dt = 0 along
    # the particle), so d_t P / rho = -v . grad P / rho and d_t Phi = -v . grad Phi:
    # F_0 = -v . F exactly
    gamma = 5.0 / 3.0
    v0 = np.array([0.3, -0.1, 0.2])
    pos, vel, u, d, f = _star_state(lambda x: np.tile(v0, (len(x), 1)), gamma=gamma)
    assert np.max(np.abs(f["dudt"])) < 1e-13 and np.max(np.abs(d["divv"])) < 1e-13
    acc_grav = -pos / (np.linalg.norm(pos, axis=1)[:, None] ** 3 + 1.0)   # any field carried along
    force = _covector(vel, u, d, f, gamma, acc_grav, np.zeros(len(u)))
    scale = np.max(np.abs(force))
    assert np.allclose(force[:, 0], -np.einsum("ij,ij->i", vel, force[:, 1:]), rtol=0.0, atol=1e-14 * scale)


def test_force_covector_of_a_homologous_compression():
    # v = -H x: the adiabatic part of d_t P / rho is gamma (P / rho) dln rho / dt with
    # dln rho / dt = -div v (SPH's own div v), P / rho = (gamma - 1) u
    gamma, hubble = 5.0 / 3.0, 0.1
    pos, vel, u, d, f = _star_state(lambda x: -hubble * x, gamma=gamma)
    zero = np.zeros((len(u), 3))
    force = _covector(vel, u, d, f, gamma, zero, np.zeros(len(u)))
    omega_enthalpy = 1.0 + gamma * u
    adiabatic = force[:, 0] * omega_enthalpy - np.einsum("ij,ij->i", vel, f["acc_pressure"] + f["acc_visc"])
    expected = gamma * (gamma - 1.0) * u * (-d["divv"])
    assert np.all(expected > 0.0)
    # div v and hydro's factor A = P/(Omega rho^2) are held in single precision (kinds.f90
    # sp, docs/decisions/memory.md): the identity du/dt = -(P/rho) div v holds to their rounding
    assert np.allclose(adiabatic, expected, rtol=3e-7, atol=0.0)
