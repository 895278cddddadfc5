"""Hydro forces: conservation by construction, uniform and linear pressure states, and an
independent numpy brute-force evaluation of the same equations."""

import numpy as np
import pytest

from pytdek import sph
from _particle_sets import lattice

GAMMA = 5.0 / 3.0


def dwdr(r, h):
    q = np.minimum(r / h, 2.0)
    df = np.where(q < 1.0, -3.0 * q + 2.25 * q**2, np.where(q < 2.0, -0.75 * (2.0 - q) ** 2, 0.0))
    return df / (np.pi * h**4)


def single(x):
    """x rounded to single precision (kinds.f90 sp), as the engine holds the per-particle
    factors of the pair terms and stores alpha and v_sig"""
    return np.asarray(x).astype(np.float32).astype(np.float64)


def brute_force(pos, vel, m, h, rho, u, omega, alpha, balsara):
    """The equations of fortran/sph/hydro.f90's header, over all pairs, with the
    per-particle factors A, c and alpha f held in single precision as the engine holds
    them (each is formed in double precision and rounded once)."""
    d = pos[:, None, :] - pos[None, :, :]
    r = np.linalg.norm(d, axis=2)
    np.fill_diagonal(r, 1e300)
    e = d / r[:, :, None]
    fa = dwdr(r, h[:, None])
    fb = dwdr(r, h[None, :])
    A = single((GAMMA - 1.0) * u / (single(omega) * rho))
    c = single(np.sqrt(GAMMA * (GAMMA - 1.0) * u))
    w = np.einsum("abk,abk->ab", vel[:, None, :] - vel[None, :, :], e)
    acc_p = -np.einsum("ab,abk->ak", m[None, :] * (A[:, None] * fa + A[None, :] * fb), e)
    dudt = A * np.sum(m[None, :] * w * fa, axis=1)
    vs = c[:, None] + c[None, :] - 3.0 * np.minimum(w, 0.0)
    af = single(single(alpha) * balsara)
    pi = np.where(w < 0.0, -0.25 * (af[:, None] + af[None, :]) * vs * w
                  / (0.5 * (rho[:, None] + rho[None, :])), 0.0)
    fbar = 0.5 * (fa + fb)
    acc_v = -np.einsum("ab,abk->ak", m[None, :] * pi * fbar, e)
    dudt = dudt + 0.5 * np.sum(m[None, :] * pi * w * fbar, axis=1)
    inside = r < 2.0 * np.maximum(h[:, None], h[None, :])
    vs_dt = np.maximum(c[:, None], c[None, :]) - 2.0 * np.minimum(w, 0.0)
    vsig = single(np.maximum(c, np.max(np.where(inside, vs_dt, 0.0), axis=1)))
    return acc_p, acc_v, dudt, vsig


@pytest.fixture(scope="module")
def state():
    rng = np.random.default_rng(21)
    n = 500
    pos = rng.normal(size=(n, 3)) * np.array([1.0, 0.7, 0.5])
    vel = rng.normal(size=(n, 3)) * 0.3 - 0.2 * pos
    m = rng.uniform(0.5, 1.5, n) / n
    dens = sph.density_full(pos, m, vel=vel)
    u = rng.uniform(0.2, 1.0, n)
    alpha = rng.uniform(0.1, 1.5, n)
    bal = sph.balsara(dens["h"], u, dens["divv"], dens["curlv"])
    return pos, vel, m, dens, u, alpha, bal


def evaluate(state, **kw):
    pos, vel, m, dens, u, alpha, bal = state
    kw.setdefault("alpha", alpha)
    return sph.hydro_forces(pos, vel, m, dens["h"], dens["rho"], u, dens["omega"], balsara=bal, **kw)


def test_matches_numpy_brute_force(state):
    pos, vel, m, dens, u, alpha, bal = state
    out = evaluate(state)
    ref = brute_force(pos, vel, m, dens["h"], dens["rho"], u, dens["omega"], alpha, bal)
    for name, r in zip(("acc_pressure", "acc_visc", "dudt", "vsig"), ref):
        scale = np.abs(r).max()
        np.testing.assert_allclose(out[name], r, rtol=1e-11, atol=1e-12 * scale, err_msg=name)
    assert np.abs(ref[1]).max() > 0.05 * np.abs(ref[0]).max()  # viscosity exercised


def test_momentum_and_energy_conserved_to_round_off(state):
    pos, vel, m, dens, u, alpha, bal = state
    out = evaluate(state)
    acc = out["acc_pressure"] + out["acc_visc"]
    eps = np.finfo(float).eps
    scale_p = np.abs(m[:, None] * acc).sum()
    assert np.abs((m[:, None] * acc).sum(0)).max() < 100 * eps * scale_p
    work = m * np.einsum("ak,ak->a", vel, acc)
    heat = m * out["dudt"]
    scale_e = np.abs(work).sum() + np.abs(heat).sum()
    assert abs(work.sum() + heat.sum()) < 100 * eps * scale_e
    # viscous heating alone is non-negative pair by pair, so in total
    no_visc = evaluate(state, alpha=0.0)
    assert np.sum(m * (out["dudt"] - no_visc["dudt"])) > 0.0


def test_active_subset(state):
    full = evaluate(state)
    active = np.zeros(500, bool)
    active[::3] = True
    part = evaluate(state, active=active)
    for key in full:
        np.testing.assert_array_equal(part[key][active], full[key][active])
        assert np.all(part[key][~active] == 0.0)


def rotated_lattice(nside, dx):
    pos = lattice(nside, dx)
    a, b = 0.3, 0.5
    rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    return pos @ (rx @ rz).T


def test_uniform_pressure_gives_no_force_and_linear_pressure_the_gradient():
    dx = 0.1
    pos = rotated_lattice(18, dx)
    n = len(pos)
    m = np.full(n, 1.0e-3)
    # a tight h tolerance makes h uniform over the lattice interior to round-off
    d = sph.density_full(pos, m, tol=1e-12)
    centre = pos.mean(0)
    inner = np.linalg.norm(pos - centre, axis=1) < 0.9 * (18 * dx / 2 - 2.5 * sph.ETA * dx)
    assert inner.sum() > 400
    # uniform P: zero force to round-off (the lattice is symmetric about every particle)
    u = np.full(n, 2.0)
    out = sph.hydro_forces(pos, np.zeros((n, 3)), m, d["h"], d["rho"], u, d["omega"], alpha=0.0)
    rho0 = 1.0e-3 / dx**3
    p0 = (GAMMA - 1) * rho0 * 2.0
    scale = p0 / (rho0 * dx)
    assert np.abs(out["acc_pressure"][inner]).max() < 1e-10 * scale
    assert np.abs(out["dudt"]).max() == 0.0
    # P = P0 (1 + eps x'): acceleration -grad P / rho = -P0 eps / rho along x'
    k = np.array([0.6, 0.0, 0.8])
    eps = 0.5
    u = 2.0 * (1.0 + eps * (pos - centre) @ k)
    out = sph.hydro_forces(pos, np.zeros((n, 3)), m, d["h"], d["rho"], u, d["omega"], alpha=0.0)
    expected = -(GAMMA - 1) * rho0 * 2.0 * eps / d["rho"][inner, None] * k
    np.testing.assert_allclose(out["acc_pressure"][inner], expected, atol=0.01 * np.abs(expected).max())


def test_viscosity_switch_and_balsara():
    h = np.array([0.1, 0.1, 0.1])
    u = np.array([1.0, 1.0, 1.0])
    c = np.sqrt(GAMMA * (GAMMA - 1))
    alpha = np.array([0.5, 0.1, 1.5])
    divv = np.array([0.0, -3.0, 2.0])
    rate = sph.viscosity_switch_rate(h, u, divv, alpha)
    expected = -(alpha - 0.1) * 0.1 * c / h + np.maximum(-divv, 0) * (1.5 - alpha)
    np.testing.assert_allclose(rate, expected, rtol=1e-14)
    f = sph.balsara(h, u, np.array([1.0, 0.0, -2.0]), np.array([0.0, 5.0, 2.0]))
    np.testing.assert_allclose(f, [1.0 / (1.0 + 1e-4 * c / 0.1), 0.0, 2.0 / (4.0 + 1e-4 * c / 0.1)])


def test_step_evaluation_equals_its_parts():
    """sph_step_eval (the engine's evaluate_forces: one tree, arrays sorted into tree order
    as the engine keeps them; density at the engine's tolerance, gravity, hydro) against
    the separate entry points in the caller's order"""
    from pytdek import _tdek, gravity

    rng = np.random.default_rng(8)
    n = 3000
    pos = rng.normal(size=(n, 3))
    vel = rng.normal(size=(n, 3)) * 0.2
    m = np.full(n, 1.0 / n)
    u = rng.uniform(0.1, 0.3, n)
    # alpha is stored in single precision (kinds.f90 sp): values it holds exactly
    alpha = single(rng.uniform(0.1, 1.0, n))
    # Fortran-ordered copies, sorted in place by the call
    ps, vs, ms, us, als = (np.array(a.T if a.ndim == 2 else a, order="F")
                           for a in (pos, vel, m, u, alpha))
    hs = np.zeros(n)
    rho, omega, acc, ag, pot, dudt, vsig, order, seconds, tree_bytes, ierr = \
        _tdek.bind_sph.sph_step_eval(ps, vs, ms, us, als, GAMMA, 0.5, hs)
    assert ierr == 0 and tree_bytes > 0 and np.all(seconds >= 0)
    k = order - 1
    np.testing.assert_array_equal(np.sort(k), np.arange(n))
    for sorted_, original in ((ps.T, pos), (vs.T, vel), (ms, m), (us, u), (als, alpha)):
        np.testing.assert_array_equal(sorted_, original[k])
    d = sph.density_full(pos, m, vel=vel, tol=sph.TOL)
    np.testing.assert_allclose(hs, d["h"][k], rtol=1e-12)
    np.testing.assert_allclose(rho, d["rho"][k], rtol=1e-12)
    bal = sph.balsara(d["h"], u, d["divv"], d["curlv"])
    hy = sph.hydro_forces(pos, vel, m, d["h"], d["rho"], u, d["omega"], alpha, bal, zeta=d["zeta"])
    g, p = gravity.tree_gravity(pos, m, d["h"], 0.5)
    expected = (hy["acc_pressure"] + hy["acc_visc"])[k]
    np.testing.assert_allclose(acc.T, expected, atol=1e-12 * np.abs(expected).max())
    gscale = np.abs(g).max()
    np.testing.assert_allclose(ag.T, (g + hy["acc_gravity_gradh"])[k], atol=1e-12 * gscale)
    np.testing.assert_allclose(pot, p[k], rtol=1e-12)
    np.testing.assert_allclose(dudt, hy["dudt"][k], atol=1e-12 * np.abs(hy["dudt"]).max())
    np.testing.assert_allclose(vsig, hy["vsig"][k], rtol=1e-12)


def test_the_summed_layout_stores_exactly_the_sum_of_the_parts():
    """A scene that is not relativistic stores SPH and self-gravity as one sum (acc_force,
    particle_fields.f90 need_newtonian): hydro adds the SPH acceleration to the tree's
    gravity. sph_step_force_sum (that layout) against sph_step_eval (the two parts, as a
    relativistic scene stores them) on the same particles: the same tree order, and the
    sum bit for bit equal to acc_sph + acc_grav, the sum the two-part layout forms."""
    from pytdek import _tdek

    rng = np.random.default_rng(12)
    n = 2000
    pos = rng.normal(size=(n, 3))
    vel = rng.normal(size=(n, 3)) * 0.2
    m = np.full(n, 1.0 / n)
    u = rng.uniform(0.1, 0.3, n)
    alpha = rng.uniform(0.1, 1.0, n)
    inputs = [np.array(a.T if a.ndim == 2 else a, order="F") for a in (pos, vel, m, u, alpha)]
    acc_force, order_sum, ierr = _tdek.bind_sph.sph_step_force_sum(*inputs, GAMMA, 0.5, np.zeros(n))
    assert ierr == 0
    ps, vs, ms, us, als = (a.copy(order="F") for a in inputs)
    _, _, acc, ag, *_, order, _, _, ierr = _tdek.bind_sph.sph_step_eval(ps, vs, ms, us, als, GAMMA, 0.5, np.zeros(n))
    assert ierr == 0
    np.testing.assert_array_equal(order_sum, order)
    assert np.abs(acc).max() > 0 and np.abs(ag).max() > 0
    assert np.array_equal(acc_force, acc + ag)


def test_coincident_particles_stay_finite():
    """Two particles at the same place (duplicated initial conditions) give finite
    densities, forces and potentials everywhere"""
    from pytdek import gravity

    rng = np.random.default_rng(9)
    pos = rng.random((600, 3))
    pos[1] = pos[0]
    pos[2] = pos[0]
    m = np.full(600, 1.0 / 600)
    vel = rng.normal(size=(600, 3))
    d = sph.density_full(pos, m, vel=vel)
    for key, val in d.items():
        assert np.all(np.isfinite(val)), key
    out = sph.hydro_forces(pos, vel, m, d["h"], d["rho"], 1.0, d["omega"], zeta=d["zeta"])
    for key, val in out.items():
        assert np.all(np.isfinite(val)), key
    for acc, pot in (gravity.tree_gravity(pos, m, d["h"]), gravity.direct_gravity(pos, m, d["h"])):
        assert np.all(np.isfinite(acc)) and np.all(np.isfinite(pot))


# --- the Cullen & Dehnen switch (fortran/sph/hydro.f90 cullen_dehnen_alpha) -------------------
CD_ALPHA_MIN, CD_ALPHA_MAX, CD_SIGMA = 0.1, 1.0, 0.1


def cullen_dehnen(alpha_old, dt, h, u, divv, curlv, ddivv_dt):
    from pytdek import _tdek
    arrs = [np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=np.float64), np.shape(h)))
            for x in (alpha_old, dt, h, u, divv, curlv, ddivv_dt)]
    return _tdek.bind_sph.cullen_dehnen_eval(*arrs, GAMMA, CD_ALPHA_MIN, CD_ALPHA_MAX, CD_SIGMA)


def test_cullen_dehnen_rises_at_once_at_a_compression():
    """alpha jumps to alpha_loc = min(10 h^2 xi max(-d(div v)/dt, 0) / c^2, alpha_max) within
    one step however short, where Morris & Monaghan would have risen by ~dt |div v|"""
    h = np.full(4, 0.1)
    u = 1.0
    c2 = GAMMA * (GAMMA - 1.0) * u
    dt = 1e-8
    # xi = 1 (no curl); xi = 1/2 (|curl v| = |div v|); a strong compression; expansion (xi = 0)
    divv = np.array([-1.0, -1.0, -1.0, 1.0])
    curlv = np.array([0.0, 1.0, 0.0, 1.0])
    ddivv_dt = np.array([-0.6, -0.6, -1e3, -0.6]) * c2 / (10.0 * 0.1**2)
    alpha = cullen_dehnen(CD_ALPHA_MIN, dt, h, u, divv, curlv, ddivv_dt)
    np.testing.assert_allclose(alpha, [0.6, 0.3, CD_ALPHA_MAX, CD_ALPHA_MIN], rtol=1e-13)
    mm = sph.viscosity_switch_rate(h, np.full(4, u), divv, np.full(4, CD_ALPHA_MIN)) * dt
    assert np.all(np.abs(mm) < 1e-7)
    # no rise where div v is constant (d(div v)/dt = 0), however strong the compression
    assert np.all(cullen_dehnen(CD_ALPHA_MIN, dt, h, u, divv, curlv, 0.0) == CD_ALPHA_MIN)


def test_cullen_dehnen_decays_on_tau_without_compression():
    """div v = 0: alpha - alpha_min shrinks by exp(-dt/tau), tau = h/(sigma c), exactly,
    in one step or many"""
    h, u = np.array([0.1, 0.02]), np.array([1.0, 0.3])
    c = np.sqrt(GAMMA * (GAMMA - 1.0) * u)
    tau = h / (CD_SIGMA * c)
    one = cullen_dehnen(CD_ALPHA_MAX, tau, h, u, 0.0, 0.0, 0.0)
    np.testing.assert_allclose((one - CD_ALPHA_MIN) / (CD_ALPHA_MAX - CD_ALPHA_MIN), np.exp(-1.0), rtol=1e-13)
    alpha = np.full(2, CD_ALPHA_MAX)
    for _ in range(64):
        alpha = cullen_dehnen(alpha, tau / 64, h, u, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(alpha, one, rtol=1e-12)
    # towards alpha_loc, not below it, when a weaker compression persists
    weak = cullen_dehnen(CD_ALPHA_MAX, 10 * tau, h, u, -1.0, 0.0, -0.3 * c**2 / (10.0 * h**2))
    np.testing.assert_allclose(weak, 0.3 + (CD_ALPHA_MAX - 0.3) * np.exp(-10.0), rtol=1e-12)


def test_lorentz_factor_scales_pressure_not_sound_speed():
    """With Gamma the pressure term uses u / Gamma and the sound speed u (fortran/sph/hydro.f90):
    forces and du/dt as for u / Gamma without Gamma, the signal velocity as for u"""
    from pytdek import _tdek
    rng = np.random.default_rng(2)
    pos = lattice(6) + rng.uniform(-0.1, 0.1, (216, 3))
    n = len(pos)
    m = np.full(n, 1.0)
    vel = rng.normal(size=(n, 3)) * 0.05
    d = sph.density_full(pos, m, vel)
    u = rng.uniform(0.5, 1.0, n)
    lorentz = rng.uniform(1.0, 1.5, n)
    arrs = [np.ascontiguousarray(x) for x in (m, d["h"], d["rho"], u, d["omega"], np.full(n, 0.0),
                                              np.ones(n), d["zeta"])]
    ap, av, agz, dudt, vsig, ierr = _tdek.bind_sph.hydro_lorentz_eval(
        pos.T, vel.T, *arrs, GAMMA, lorentz, np.ones(n, dtype=np.int32))
    assert ierr == 0
    plain = sph.hydro_forces(pos, vel, m, d["h"], d["rho"], u / lorentz, d["omega"], alpha=0.0,
                             zeta=d["zeta"])
    np.testing.assert_allclose(ap.T, plain["acc_pressure"], rtol=1e-12, atol=1e-14 * np.abs(ap).max())
    np.testing.assert_allclose(dudt, plain["dudt"], rtol=1e-12, atol=1e-14 * np.abs(dudt).max())
    with_u = sph.hydro_forces(pos, vel, m, d["h"], d["rho"], u, d["omega"], alpha=0.0)
    np.testing.assert_array_equal(vsig, with_u["vsig"])
    assert np.all(vsig > plain["vsig"])
