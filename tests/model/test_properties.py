"""Property tests of the solver: positivity, conservation, symmetry, friction.

Random releases: one to three columns of random radii and heights, random slopes below the
friction angle, the three friction laws.  Grids are small (40 x 40 cells of 1 cm) so that each
example is cheap once the kernels are compiled.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from slumplab.model import Coulomb, Cylinder, MuI, PouliquenForterre, Scene, simulate

N = 40
DX = 0.01
L = N * DX
SETTINGS = settings(max_examples=20, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def frictions(draw):
    law = draw(st.integers(0, 2))
    if law == 0:
        return Coulomb(math.radians(draw(st.floats(22.0, 35.0))))
    ds = draw(st.floats(20.0, 28.0))
    d2 = ds + draw(st.floats(0.0, 8.0))
    if law == 1:
        return MuI(math.radians(ds), math.radians(d2))
    return PouliquenForterre(math.radians(ds), math.radians(d2), draw(st.floats(1e-4, 2e-3)),
                             delta_3=math.radians(ds + draw(st.floats(0.0, 2.0))))


@st.composite
def columns(draw, n_max=3):
    n = draw(st.integers(1, n_max))
    out = []
    for _ in range(n):
        r = draw(st.floats(0.025, 0.06))
        out.append(Cylinder(x=draw(st.floats(0.12, L - 0.12)), y=draw(st.floats(0.12, L - 0.12)),
                            radius=r, height=draw(st.floats(0.005, 0.05))))
    return tuple(out)


def _scene(releases, friction, slope_fraction, **kw):
    mu_s = friction.mu_static
    slope = math.atan(slope_fraction * mu_s)  # strictly below the friction angle
    return Scene(dx=DX, nx=N, ny=N, slope=slope, friction=friction, releases=releases,
                 t_max=3.0, max_steps=4000, stop_on_outflow=False, **kw)


@SETTINGS
@given(releases=columns(), friction=frictions(), slope_fraction=st.floats(0.0, 0.8))
def test_depth_non_negative_finite_and_mass_conserved(releases, friction, slope_fraction):
    res = simulate(_scene(releases, friction, slope_fraction))
    assert res.status != "failed", res.reason
    assert np.isfinite(res.h).all() and np.isfinite(res.hu).all() and np.isfinite(res.hv).all()
    assert (res.h >= 0.0).all()
    # closed budget: what is in the domain plus what left it is what was released
    budget = abs(res.mass_relative_error)
    assert budget < 1e-12, f"mass budget (inside + outflow - released) off by {budget:.3e}"
    # what left the domain is a non-negative part of what was released
    assert 0.0 <= res.volume_outflow <= res.volume_initial * (1.0 + 1e-12)
    if res.volume_outflow == 0.0:  # nothing left: the domain alone holds the release
        held = abs(res.volume_final - res.volume_initial) / res.volume_initial
        assert held < 1e-12, f"volume in the domain changed by {held:.3e} without outflow"


@SETTINGS
@given(cols=st.lists(st.tuples(st.floats(0.12, L - 0.12), st.floats(0.02, 0.15),
                               st.floats(0.025, 0.05), st.floats(0.005, 0.05)),
                     min_size=1, max_size=2),
       friction=frictions(), slope_fraction=st.floats(0.0, 0.8))
def test_y_mirror_symmetry_is_exact(cols, friction, slope_fraction):
    """Columns mirrored about the centre line (y -> L - y) give a mirrored deposit, bit for bit."""
    rel = []
    for x, off, r, h in cols:
        rel.append(Cylinder(x=x, y=0.5 * L - off, radius=r, height=h))
        rel.append(Cylinder(x=x, y=0.5 * L + off, radius=r, height=h))
    res = simulate(_scene(tuple(rel), friction, slope_fraction))
    assert res.status != "failed", res.reason
    assert res.h.any()
    np.testing.assert_array_equal(res.h, res.h[:, ::-1])
    np.testing.assert_array_equal(res.hu, res.hu[:, ::-1])
    np.testing.assert_array_equal(res.hv, -res.hv[:, ::-1])


@SETTINGS
@given(a=st.floats(0.12, L - 0.12), b=st.floats(0.12, L - 0.12), r=st.floats(0.025, 0.05),
       h=st.floats(0.005, 0.05), friction=frictions())
def test_x_y_exchange_symmetry_on_the_flat(a, b, r, h, friction):
    """At theta = 0 on a square grid, columns at (a, b) and (b, a) give a deposit with h = h^T."""
    rel = (Cylinder(a, b, r, h), Cylinder(b, a, r, h))
    res = simulate(_scene(rel, friction, 0.0))
    assert res.status != "failed", res.reason
    np.testing.assert_array_equal(res.h, res.h.T)
    np.testing.assert_array_equal(res.hu, res.hv.T)


def test_symmetry_tests_can_fail():
    """An off-centre column breaks the mirror (so the exact-equality checks above mean something)."""
    res = simulate(_scene((Cylinder(0.2, 0.5 * L + 0.013, 0.04, 0.03),), Coulomb(0.5), 0.3))
    assert not np.array_equal(res.h, res.h[:, ::-1])


@settings(max_examples=200, deadline=None)
@given(h=st.floats(1e-6, 0.1), mx=st.floats(-0.5, 0.5), my=st.floats(-0.5, 0.5),
       dt=st.floats(1e-5, 1e-2), slope=st.floats(0.0, 0.5), law=st.integers(0, 2))
def test_friction_never_reverses_a_velocity(h, mx, my, dt, slope, law):
    """After the source, friction only shortens the momentum vector m* (or zeroes it)."""
    from slumplab.model.kernels import stepper as ks
    from slumplab.model.solver import kernel_parameters

    friction = {0: Coulomb(0.5), 1: MuI(0.4, 0.5),
                2: PouliquenForterre(0.4, 0.5, 1e-3, delta_3=0.42)}[law]
    sc = Scene(slope=slope, friction=friction, releases=(Cylinder(0.5, 0.6, 0.05, 0.05),))
    p = kernel_parameters(sc)
    kind = (ks.COULOMB, ks.MU_I, ks.POULIQUEN)[law]
    relax = ks.kernel_namespace(kind, False, True, 1).relax
    ox, oy = relax(h, h * mx, h * my, dt, p)
    sx = h * mx + dt * 9.81 * math.sin(slope) * h
    sy = h * my
    assert ox * sx >= 0.0 and oy * sy >= 0.0  # no component changes sign
    assert math.hypot(ox, oy) <= math.hypot(sx, sy) * (1 + 1e-12)
    # the direction is kept (parallel to m*)
    assert abs(ox * sy - oy * sx) <= 1e-12 * max(math.hypot(sx, sy) ** 2, 1e-300)


@settings(max_examples=300, deadline=None)
@given(h=st.floats(1e-8, 1.0), un=st.floats(-5, 5), ut=st.floats(-5, 5),
       gp=st.floats(1.0, 9.81), hllc=st.booleans(),
       gam=st.sampled_from([(1.0, 1.0), (1.25, 1.25), (1.1, 1.0)]))
def test_numerical_flux_is_consistent(h, un, ut, gp, hllc, gam):
    """F(q, q) = f(q) for HLLC and HLL, with and without shape factors."""
    from slumplab.model.kernels.riemann import face_flux, physical_flux

    f = physical_flux(h, un, ut, gp, gam[0], gam[1])
    F = face_flux(h, un, ut, h, un, ut, gp, gam[0], gam[1], hllc)[:3]
    scale = h * (abs(un) + math.sqrt(gp * h)) ** 2 + 1e-300
    for a, b in zip(F, f):
        assert abs(a - b) <= 1e-12 * scale


@pytest.mark.parametrize("hllc", [True, False])
def test_flux_mirror_antisymmetry_is_exact(hllc):
    """Swapping the sides and negating normal velocities negates F_h, F_t and keeps F_n."""
    from slumplab.model.kernels.riemann import face_flux

    rng = np.random.default_rng(3)
    for _ in range(500):
        hL, hR = rng.uniform(0, 0.1, 2) * rng.integers(0, 2, 2)
        uL, uR, vL, vR = rng.normal(0, 1, 4)
        a = face_flux(hL, uL, vL, hR, uR, vR, 9.81, 1.0, 1.0, hllc)
        b = face_flux(hR, -uR, vR, hL, -uL, vL, 9.81, 1.0, 1.0, hllc)
        assert a[0] == -b[0] and a[1] == b[1] and a[2] == -b[2] and a[3] == b[3]
