"""Kerr metrics in Cartesian-like BL and KS: inverse, analytic derivatives, limits.

Independent references: the identity g g^-1 = 1 element by element, 4th-order central
finite differences of the metric itself, the textbook spherical BL metric (eq. A.1)
transformed with the Jacobian of eq. (B.1), and the Newtonian limit -M x / r^3.
"""

import numpy as np
import pytest

from pytdek._tdek import bind_spacetime as bs

BL, KS = 2, 3
SPINS = [0.0, 0.5, 0.99, -0.9]


def random_points(spin, n, rng, r_min_factor=1.2, box=12.0):
    r_plus = 1 + np.sqrt(1 - spin**2)
    pts = []
    while len(pts) < n:
        x = rng.uniform(-box, box, 3)
        if bs.radius_at(spin, x[:, None])[0] > r_min_factor * r_plus:
            pts.append(x)
    return np.array(pts)


def metric(coords, spin, x):
    g, gi, dg, ierr = bs.metric_at(coords, spin, np.asfortranarray(np.atleast_2d(x).T))
    assert ierr == 0
    return np.moveaxis(g, -1, 0), np.moveaxis(gi, -1, 0), np.moveaxis(dg, -1, 0)


@pytest.mark.parametrize("coords", [BL, KS])
@pytest.mark.parametrize("spin", SPINS)
def test_inverse_elementwise(coords, spin):
    rng = np.random.default_rng(11)
    x = random_points(spin, 300, rng)
    g, gi, _ = metric(coords, spin, x)
    identity = np.einsum("kab,kbc->kac", g, gi)
    # each element separately, scaled by the size of the terms that sum to it
    scale = np.einsum("kab,kbc->kac", np.abs(g), np.abs(gi))
    err = np.abs(identity - np.eye(4)) / np.maximum(scale, 1.0)
    assert err.max() < 1e-13


@pytest.mark.parametrize("coords", [BL, KS])
@pytest.mark.parametrize("spin", SPINS)
def test_derivatives_match_finite_differences(coords, spin):
    rng = np.random.default_rng(12)
    x = random_points(spin, 60, rng, r_min_factor=1.5)
    _, _, dg = metric(coords, spin, x)
    step = 1e-3
    for i in range(3):
        e = np.zeros(3)
        e[i] = step
        gp2, gp1, gm1, gm2 = (metric(coords, spin, x + s * e)[0] for s in (2, 1, -1, -2))
        fd = (-gp2 + 8 * gp1 - 8 * gm1 + gm2) / (12 * step)
        scale = np.abs(dg[..., i]).max(axis=(1, 2), keepdims=True)
        rel = np.abs(fd - dg[..., i]) / scale
        assert rel.max() < 1e-8, (i, rel.max())


def spherical_bl_metric(spin, r, th):
    """Eq. (A.1), the textbook Boyer-Lindquist metric in (t, r, theta, phi)."""
    a = spin
    rho2 = r * r + a * a * np.cos(th) ** 2
    delta = r * r - 2 * r + a * a
    sigma = (r * r + a * a) ** 2 - a * a * delta * np.sin(th) ** 2
    g = np.zeros((4, 4))
    g[0, 0] = -(1 - 2 * r / rho2)
    g[0, 3] = g[3, 0] = -2 * a * r * np.sin(th) ** 2 / rho2
    g[1, 1] = rho2 / delta
    g[2, 2] = rho2
    g[3, 3] = sigma * np.sin(th) ** 2 / rho2
    return g


@pytest.mark.parametrize("spin", SPINS)
def test_cartesian_bl_is_the_textbook_metric(spin):
    """g_cart = J^-T g_sph J^-1 with the Jacobian of eq. (B.1)."""
    rng = np.random.default_rng(13)
    for _ in range(20):
        r = rng.uniform(2.5, 30.0)
        th = rng.uniform(0.2, np.pi - 0.2)
        ph = rng.uniform(0, 2 * np.pi)
        s = np.sqrt(r * r + spin * spin)
        x = np.array([s * np.sin(th) * np.cos(ph), s * np.sin(th) * np.sin(ph), r * np.cos(th)])
        jac = np.eye(4)  # d(t, x, y, z) / d(t, r, theta, phi)
        jac[1:, 1] = [r / s * np.sin(th) * np.cos(ph), r / s * np.sin(th) * np.sin(ph), np.cos(th)]
        jac[1:, 2] = [s * np.cos(th) * np.cos(ph), s * np.cos(th) * np.sin(ph), -r * np.sin(th)]
        jac[1:, 3] = [-s * np.sin(th) * np.sin(ph), s * np.sin(th) * np.cos(ph), 0.0]
        jinv = np.linalg.inv(jac)
        expected = jinv.T @ spherical_bl_metric(spin, r, th) @ jinv
        g, _, _ = metric(BL, spin, x)
        assert np.allclose(g[0], expected, rtol=1e-11, atol=1e-12)


@pytest.mark.parametrize("coords", [1, BL, KS])
@pytest.mark.parametrize("spin", [0.0, 0.9, -0.9])
def test_far_field_is_newtonian(coords, spin):
    """At r = 1e4 M a particle at rest feels -M x / r^3 up to O(M / r)."""
    rng = np.random.default_rng(14)
    x = rng.normal(size=(20, 3))
    x *= 1e4 / np.linalg.norm(x, axis=1, keepdims=True)
    v = np.zeros_like(x)
    force = np.zeros((20, 4))
    acc, lorentz, ierr = bs.acceleration_at(coords, spin, x.T, v.T, force.T)
    assert ierr == 0
    r = np.linalg.norm(x, axis=1)
    newton = -x / r[:, None] ** 3
    rel = np.linalg.norm(acc.T - newton, axis=1) / np.linalg.norm(newton, axis=1)
    assert rel.max() < 5.0 / 1e4
    if coords != 1:
        assert rel.max() > 0.0  # relativistic corrections are there, at O(M/r)


@pytest.mark.parametrize("coords", [BL, KS])
def test_pressure_terms_match_appendix_formulas(coords):
    """The pressure part of eq. (3.16) against the paper's explicit (B.16)-(B.18), (C.15)-(C.18).

    With the geodesic part removed (difference of two evaluations), Gamma^2 rho omega xddot
    must equal the appendix expressions for a random gradient (dP/dt, dP/dx, dP/dy, dP/dz).
    """
    rng = np.random.default_rng(15)
    for spin in SPINS:
        for _ in range(20):
            x = random_points(spin, 1, rng, r_min_factor=1.5)[0]
            v = rng.normal(scale=0.1, size=3)
            dp = rng.normal(size=4)  # (d_t P, d_x P, d_y P, d_z P) / (rho omega)
            a_geo, lor, _ = bs.acceleration_at(coords, spin, x[:, None], v[:, None], np.zeros((4, 1)))
            a_all, lor2, _ = bs.acceleration_at(coords, spin, x[:, None], v[:, None], dp[:, None])
            if lor[0] <= 0:
                continue
            lhs = (a_all[:, 0] - a_geo[:, 0]) * lor[0] ** 2
            rhs = appendix_pressure(coords, spin, x, v, dp)
            assert np.allclose(lhs, rhs, rtol=1e-10, atol=1e-12 * np.abs(dp).max())


def appendix_pressure(coords, a, x, v, dp):
    X, Y, Z = x
    vx, vy, vz = v
    Pt, Px, Py, Pz = dp
    b = X * X + Y * Y + Z * Z - a * a
    r = np.sqrt(0.5 * (b + np.sqrt(b * b + 4 * a * a * Z * Z)))
    rho2 = r * r + a * a * Z * Z / (r * r)
    f = 2 * r / rho2
    r2a2 = r * r + a * a
    if coords == KS:
        lx, ly, lz = (r * X + a * Y) / r2a2, (r * Y - a * X) / r2a2, Z / r
        # (C.18): A = dP/dt - (l . grad P); derived from g^{mu nu} = eta - f l l
        A = Pt - (lx * Px + ly * Py + lz * Pz)
        return -np.array([Px + vx * Pt + f * (vx + lx) * A,
                          Py + vy * Pt + f * (vy + ly) * A,
                          Pz + vz * Pt + f * (vz + lz) * A])
    delta = r * r - 2 * r + a * a
    common = 1 + 2 * r * r2a2 / (delta * rho2)
    ax = (-Px - Pt * (vx * common + 2 * a * r * Y / (delta * rho2))
          + Px * f * ((r * r * X * X / r2a2 + a * a * Y * Y / delta) / r2a2 + a * Y * vx / delta)
          + Py * f * (X * Y / r2a2 * (r * r / r2a2 - a * a / delta) - a * X * vx / delta)
          + Pz * f * X * Z / r2a2)
    ay = (-Py - Pt * (vy * common - 2 * a * r * X / (delta * rho2))
          + Px * f * (X * Y / r2a2 * (r * r / r2a2 - a * a / delta) + a * Y * vy / delta)
          + Py * f * ((r * r * Y * Y / r2a2 + a * a * X * X / delta) / r2a2 - a * X * vy / delta)
          + Pz * f * Y * Z / r2a2)
    az = (-Pz - Pt * vz * common
          + Px * f * (X * Z / r2a2 + a * Y * vz / delta)
          + Py * f * (Y * Z / r2a2 - a * X * vz / delta)
          + Pz * f * Z * Z / (r * r))
    return np.array([ax, ay, az])


def timelike_velocity(coords, spin, x, rng, fraction):
    """A random v with Gamma > 0 at x: a random direction scaled to `fraction` of the
    coordinate light-cone speed in that direction (bisection on -g u u > 0)."""
    g, _, _ = metric(coords, spin, x)
    g = g[0]
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)

    def norm(s):
        u = np.concatenate([[1.0], s * n])
        return -u @ g @ u

    if norm(0.0) <= 0:  # inside the ergoregion a particle at rest is not timelike
        return None
    lo, hi = 0.0, 1.0
    while norm(hi) > 0:
        hi *= 2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if norm(mid) > 0 else (lo, mid)
    return fraction * lo * n


@pytest.mark.parametrize("coords", [BL, KS])
@pytest.mark.parametrize("spin", SPINS)
def test_engine_acceleration_equals_full_metric_form(coords, spin):
    """The engine contracts the metric's outer-product terms directly
    (relativistic_acceleration.outer_product_acceleration); the general form of eq. (3.16)
    on the assembled g, g^-1, d_i g must give the same acceleration and Gamma, also
    close to the horizon and near the light cone, with a random force covector."""
    rng = np.random.default_rng(16)
    xs, vs = [], []
    for x in random_points(spin, 400, rng, r_min_factor=1.02, box=6.0):
        v = timelike_velocity(coords, spin, x, rng, rng.choice([0.1, 0.7, 0.99]))
        if v is not None:
            xs.append(x)
            vs.append(v)
    x, v = np.array(xs).T.copy(order="F"), np.array(vs).T.copy(order="F")
    force = np.asfortranarray(rng.normal(scale=1e-2, size=(4, x.shape[1])))
    acc, lorentz, ierr = bs.acceleration_at(coords, spin, x, v, force)
    acc_ref, lorentz_ref, ierr_ref = bs.acceleration_full_metric_at(coords, spin, x, v, force)
    assert ierr == 0 and ierr_ref == 0
    assert x.shape[1] > 200 and np.all(lorentz_ref > 0)
    assert np.allclose(lorentz, lorentz_ref, rtol=1e-10, atol=0)
    scale = np.linalg.norm(acc_ref, axis=0)
    assert (np.linalg.norm(acc - acc_ref, axis=0) / scale).max() < 1e-9
