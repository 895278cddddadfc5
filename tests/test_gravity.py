"""Tree gravity against direct summation with the same softening, and the softening
itself against its definition."""

import numpy as np
import pytest

from pytdek import gravity, sph
from _particle_sets import polytrope_n15


@pytest.fixture(scope="module")
def polytrope():
    pos, m = polytrope_n15(12000)
    _, h = sph.density(pos, m)
    acc, pot = gravity.direct_gravity(pos, m, h)
    return pos, m, h, acc, pot


def test_tree_matches_direct_at_default_opening(polytrope):
    pos, m, h, acc_d, pot_d = polytrope
    acc, pot = gravity.tree_gravity(pos, m, h)
    err = np.linalg.norm(acc - acc_d, axis=1) / np.linalg.norm(acc_d, axis=1)
    assert np.median(err) < 1e-3
    assert np.percentile(err, 99) < 1e-2
    perr = np.abs(pot - pot_d) / np.abs(pot_d)
    assert np.median(perr) < 1e-3
    assert np.percentile(perr, 99) < 1e-2


def test_theta_zero_is_direct_sum(polytrope):
    pos, m, h, acc_d, pot_d = polytrope
    acc, pot = gravity.tree_gravity(pos, m, h, theta=0.0)
    scale = np.linalg.norm(acc_d, axis=1).max()
    assert np.abs(acc - acc_d).max() < 1e-12 * scale
    np.testing.assert_allclose(pot, pot_d, rtol=1e-12)


def test_active_subset_equals_full(polytrope):
    pos, m, h, _, _ = polytrope
    acc, pot = gravity.tree_gravity(pos, m, h)
    active = np.zeros(len(m), bool)
    active[::5] = True
    acc_a, pot_a = gravity.tree_gravity(pos, m, h, active=active)
    np.testing.assert_array_equal(acc_a[active], acc[active])
    np.testing.assert_array_equal(pot_a[active], pot[active])
    assert np.all(acc_a[~active] == 0.0)


def test_direct_sum_conserves_momentum_and_is_newtonian_far_away(polytrope):
    pos, m, h, acc_d, pot_d = polytrope
    total = (m[:, None] * acc_d).sum(0)
    assert np.abs(total).max() < 1e-12 * np.abs(m[:, None] * acc_d).sum()
    # two particles farther apart than 2 max(h): exactly Newtonian
    p = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    a, phi = gravity.direct_gravity(p, np.array([2.0, 1.0]), np.array([1.0, 1.4]))
    np.testing.assert_allclose(a[0], [1.0 / 9.0, 0.0, 0.0], rtol=1e-15)
    np.testing.assert_allclose(phi, [-1.0 / 3.0, -2.0 / 3.0], rtol=1e-15)


def test_softening_is_the_potential_of_the_kernel():
    """phi(r,h) of a unit point: -dphi/dr = -M(<r)/r^2 with M the kernel mass inside r,
    and phi(0) = -7/(5h) (Price & Monaghan 2007)."""
    h = 0.7
    r = np.linspace(0.02, 2.5, 60) * h
    pos = np.zeros((2, 3))
    acc = []
    phis = []
    for x in r:
        pos[1, 0] = x
        a, p = gravity.direct_gravity(pos, np.array([1.0, 0.0]), np.array([h, h]))
        acc.append(a[1, 0])
        phis.append(p[1])
    q = np.linspace(0.0, 2.0, 200001)
    f = np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, 0.25 * (2 - q) ** 3)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] * q[1:] ** 2 + f[:-1] * q[:-1] ** 2) * np.diff(q))])
    menc = 4.0 * cum / 1.0  # 4 pi / pi
    m_r = np.interp(r / h, q, menc, right=1.0)
    np.testing.assert_allclose(acc, -m_r / r**2, rtol=1e-6)
    # near the centre phi = (2/3 q^2 - 7/5)/h + O(q^4); continuous -1/r beyond 2h
    q0 = r[0] / h
    np.testing.assert_allclose(phis[0], (2.0 / 3.0 * q0**2 - 1.4) / h, rtol=1e-6)
    far = r >= 2.0 * h
    np.testing.assert_allclose(np.array(phis)[far], -1.0 / r[far], rtol=1e-15)


def test_softening_gradient_term_makes_gravity_conservative():
    """d/dt of E_grav = 1/2 sum m phi along x + t v (h re-solved from the density at every
    position) equals -sum m v.(a_grav + a_gradh); without the Price & Monaghan (2007)
    term the balance fails."""
    rng = np.random.default_rng(5)
    n = 400
    pos = rng.normal(size=(n, 3)) * np.array([1.0, 0.8, 0.6])
    vel = rng.normal(size=(n, 3))
    m = rng.uniform(0.5, 1.5, n) / n

    def energy(p):
        d = sph.density_full(p, m, tol=1e-13)
        _, pot = gravity.direct_gravity(p, m, d["h"])
        return 0.5 * np.sum(m * pot)

    eps = 1e-5
    dedt = (energy(pos + eps * vel) - energy(pos - eps * vel)) / (2 * eps)
    d = sph.density_full(pos, m, vel=vel, tol=1e-13)
    acc, _ = gravity.direct_gravity(pos, m, d["h"])
    corr = sph.hydro_forces(pos, vel, m, d["h"], d["rho"], 0.0, d["omega"], alpha=0.0,
                            zeta=d["zeta"])["acc_gravity_gradh"]
    work = np.sum(m * np.einsum("ak,ak->a", vel, acc + corr))
    work_plain = np.sum(m * np.einsum("ak,ak->a", vel, acc))
    assert abs(dedt + work) < 1e-7 * abs(dedt)
    assert abs(dedt + work_plain) > 1e-2 * abs(dedt)


@pytest.mark.parametrize("theta", [0.0, 0.5])
def test_engine_softening_in_the_hydro_loop_equals_the_softened_sum(theta):
    """The engine's tree sums the near pairs as point masses and its hydro pair loop adds
    the softening (gravity.f90 near_newtonian, kernel.f90 soft_pair_correction). Its
    acc_grav and pot (sph_step_eval) against the softened sums (direct summation at
    theta = 0, the softened tree walk at 0.5) plus hydro's softening-gradient term, per
    particle to round-off, with pairs at 1e-2 to 1e-6 of the spacing and a coincident one."""
    from pytdek import _tdek

    rng = np.random.default_rng(3)
    n = 3000
    pos = rng.normal(size=(n, 3))
    for j, eps in enumerate([1e-2, 1e-3, 1e-4, 1e-6, 0.0]):
        pos[10 + j] = pos[100 + j] + eps * rng.normal(size=3)
    vel = rng.normal(size=(n, 3)) * 0.2
    m = np.full(n, 1.0 / n)
    u = rng.uniform(0.1, 0.3, n)
    alpha = np.full(n, 0.5)
    gamma = 5.0 / 3.0
    ps, vs, ms, us, als = (np.array(a.T if a.ndim == 2 else a, order="F")
                           for a in (pos, vel, m, u, alpha))
    hs = np.zeros(n)
    _, _, _, ag, pot, *_, order, _, _, ierr = _tdek.bind_sph.sph_step_eval(ps, vs, ms, us, als, gamma, theta, hs)
    assert ierr == 0
    k = order - 1
    d = sph.density_full(pos, m, vel=vel, tol=sph.TOL)
    hy = sph.hydro_forces(pos, vel, m, d["h"], d["rho"], u, d["omega"], alpha,
                          sph.balsara(d["h"], u, d["divv"], d["curlv"]), zeta=d["zeta"], gamma=gamma)
    g, p = gravity.direct_gravity(pos, m, d["h"]) if theta == 0 else gravity.tree_gravity(pos, m, d["h"], theta)
    ref = (g + hy["acc_gravity_gradh"])[k]
    rel = np.linalg.norm(ag.T - ref, axis=1) / np.linalg.norm(ref, axis=1)
    assert rel.max() < 1e-13
    np.testing.assert_allclose(pot, p[k], rtol=1e-13)
