"""The Pouliquen-Forterre friction law: its h_stop, its steady flow, its limits.

Every expected value is written from the law itself (Pouliquen & Forterre 2002): the depth
``h_stop(theta) = L (tan d2 - tan theta) / (tan theta - tan d1)`` that solves
``mu_stop(h) = tan(theta)``, the steady Froude number ``Fr = beta h / h_stop(theta)`` and
the Coulomb and mu(I) laws it reduces to.  None is computed by the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from slumplab.model import (Box, Coulomb, Cylinder, MuI, PouliquenForterre, Scene,
                            simulate)
from slumplab.model.kernels import stepper as ks
from slumplab.model.scene import PF2002_GLASS_BEADS
from slumplab.model.solver import kernel_flags, kernel_parameters

G = 9.81
D1, D2, D3 = math.radians(21.0), math.radians(30.7), math.radians(22.2)
L = 0.65e-3
BETA = 0.136
THETA = math.radians(25.0)  # between delta_1 and delta_2: a finite h_stop


def _h_stop(theta, d1=D1, d2=D2, length=L):
    t = math.tan(theta)
    return length * (math.tan(d2) - t) / (t - math.tan(d1))


def _h_start(theta, d1=D1, d2=D2, d3=D3, length=L):
    t = math.tan(theta)
    return length * (math.tan(d3) + math.tan(d2) - math.tan(d1) - t) / (t - math.tan(d3))


def _layer(depth, friction, *, u=0.0, n=8, dx=1e-3, order=1, **kw):
    """A uniform layer of ``depth`` covering a bounded n x n grid on the slope THETA."""
    return Scene(dx=dx, nx=n, ny=n, slope=THETA, friction=friction, plane="bounded",
                 releases=(Box(0.0, n * dx, 0.0, n * dx, depth, u=u),), order=order,
                 stop_on_outflow=False, **kw)


# ------------------------------------------------------------------ the scene's law
def test_sourced_defaults_are_the_glass_beads_of_pouliquen_and_forterre_2002():
    assert PF2002_GLASS_BEADS == {"delta_1": math.radians(21.0), "delta_2": math.radians(30.7),
                                  "delta_3": math.radians(22.2), "beta": 0.136, "L": 0.65e-3,
                                  "gamma": 1e-3}


@pytest.mark.parametrize("kw, match", [
    ({"delta_1": 0.6, "delta_2": 0.5, "L": 1e-3}, "must not exceed delta_2"),
    ({"delta_1": 0.4, "delta_2": 0.5, "L": 1e-3, "delta_3": 0.3}, "must not be below"),
    ({"delta_1": 0.4, "delta_2": 0.5, "L": 0.0}, "L"),
    ({"delta_1": 0.4, "delta_2": 0.5, "L": 1e-3, "beta": -1.0}, "beta"),
    ({"delta_1": 0.4, "delta_2": 0.5, "L": 1e-3, "gamma": 2.0}, "gamma"),
    ({"delta_1": 2.0, "delta_2": 2.1, "L": 1e-3}, "below 90 degrees"),
    ({"delta_1": "21 deg", "delta_2": 0.5, "L": 1e-3}, "delta_1"),
])
def test_bad_parameters_are_refused_naming_them(kw, match):
    with pytest.raises(ValueError, match=match):
        PouliquenForterre(**kw)


def test_delta_3_defaults_to_delta_1_no_hysteresis():
    pf = PouliquenForterre(D1, D2, L)
    assert pf.delta_3 == D1
    assert pf.mu_start(0.003) == pf.mu_stop(0.003)


def test_h_stop_and_h_start_solve_the_branches():
    pf = PouliquenForterre(D1, D2, L, delta_3=D3)
    assert pf.h_stop(THETA) == pytest.approx(_h_stop(THETA), rel=1e-14)
    assert pf.h_start(THETA) == pytest.approx(_h_start(THETA), rel=1e-14)
    assert pf.mu_stop(_h_stop(THETA)) == pytest.approx(math.tan(THETA), rel=1e-14)
    assert pf.h_start(THETA) > pf.h_stop(THETA)  # the hysteresis
    assert pf.h_stop(math.radians(20.0)) == math.inf and pf.h_stop(math.radians(31.0)) == 0.0


def test_the_branches_meet_at_fr_beta():
    pf = PouliquenForterre(D1, D2, L, delta_3=D3)
    h = 2e-3
    assert pf.mu(h, BETA) == pytest.approx(pf.mu_stop(h), rel=1e-14)
    assert pf.mu(h, BETA * (1 - 1e-12)) == pytest.approx(pf.mu_stop(h), rel=1e-9)
    # the intermediate branch lies between mu_stop and mu_start, approaching mu_start at rest
    assert pf.mu_stop(h) < pf.mu(h, 1e-300) < pf.mu_start(h)


# ------------------------------------------------------------------ limits
def test_l_to_zero_leaves_coulomb_tan_delta_1_in_the_static_branch():
    """With L -> 0 the kernel stops a cell exactly where Coulomb friction tan(delta_1) does."""
    pf = PouliquenForterre(D1, D2, 1e-300)
    assert pf.mu_start(1e-3) == math.tan(D1)
    sc = _layer(1e-3, pf)
    p = kernel_parameters(sc)
    relax = ks.kernel_namespace(ks.POULIQUEN, False, True, 1).relax
    coulomb = ks.kernel_namespace(ks.COULOMB, False, True, 1).relax
    pc = kernel_parameters(_layer(1e-3, Coulomb(D1)))
    h, dt = 1e-3, 1e-3
    edge = dt * math.tan(D1) * G * math.cos(THETA) * h - dt * G * math.sin(THETA) * h
    for m0 in (0.0, 0.5 * edge, 0.99 * edge, 1.01 * edge):
        stopped = relax(h, m0, 0.0, dt, p) == (0.0, 0.0)
        assert stopped == (coulomb(h, m0, 0.0, dt, pc) == (0.0, 0.0)) == (m0 < edge)


@pytest.mark.parametrize("d, i0", [(100e-6, 0.3), (400e-6, 0.3), (5e-4, 0.5)])
def test_flowing_branch_is_mu_i_under_the_mapping(d, i0):
    """With L = 2.5 beta d / I0 the flowing branch (Fr >= beta) is the mu(I) law with
    I = 2.5 Fr d / h (the depth-averaged inertial number of the mu(I) kernel)."""
    length = 2.5 * BETA * d / i0
    pf = PouliquenForterre(D1, D2, length)
    mui = MuI(D1, D2, i0)
    sc_pf = Scene(slope=0.1, friction=pf, grain_diameter=d, releases=(Cylinder(0.5, 0.6, 0.05, 0.05),))
    sc_mi = sc_pf.with_(friction=mui)
    p_pf, p_mi = kernel_parameters(sc_pf), kernel_parameters(sc_mi)
    assert p_pf.length == length
    r_pf = ks.kernel_namespace(ks.POULIQUEN, False, True, 1).relax
    r_mi = ks.kernel_namespace(ks.MU_I, False, True, 1).relax
    gp = G * math.cos(0.1)
    for h in (2e-4, 1e-3, 1e-2):
        for fr in (BETA, 0.3, 1.0, 3.0):
            inertial = 2.5 * fr * d / h
            want = math.tan(D1) + (math.tan(D2) - math.tan(D1)) / (i0 / inertial + 1.0)
            assert pf.mu(h, fr) == pytest.approx(want, rel=1e-13)
            # the kernel takes friction at the new state: its momentum m solves
            # m + dt g' h mu(I(m)) = m*, with the mu(I) law's I = 2.5 Fr d / h
            m = fr * math.sqrt(gp * h) * h
            dt = 1e-4
            ms = m + dt * gp * h * want  # the m* whose step ends at m
            out = r_pf(h, ms - dt * G * math.sin(0.1) * h, 0.0, dt, p_pf)
            assert out[0] == pytest.approx(m, rel=1e-12) and out[1] == 0.0
            # ... and the mu(I) kernel, which takes friction at m*, gives the same for dt -> 0
            mi = r_mi(h, ms - dt * G * math.sin(0.1) * h, 0.0, dt, p_mi)[0]
            assert mi == pytest.approx(m, rel=2e-3)


# ------------------------------------------------------------------ h_stop on an incline
@pytest.mark.parametrize("order", [1, 2])
def test_a_layer_thinner_than_h_stop_stays_at_rest_bit_for_bit(order):
    pf = PouliquenForterre(D1, D2, L)
    depth = 0.9 * _h_stop(THETA)
    res = simulate(_layer(depth, pf, order=order, stop_on_arrest=False, max_steps=200))
    assert res.steps == 200
    assert np.all(res.h == depth) and not res.hu.any() and not res.hv.any()
    assert res.volume_outflow == 0.0


@pytest.mark.parametrize("order", [1, 2])
def test_a_layer_thicker_than_h_stop_flows(order):
    pf = PouliquenForterre(D1, D2, L)
    res = simulate(_layer(1.1 * _h_stop(THETA), pf, order=order, stop_on_arrest=False,
                          max_steps=20))
    assert (res.hu > 0).all() and not res.hv.any()


def test_hysteresis_a_layer_between_h_stop_and_h_start_stays_at_rest():
    """With delta_3 > delta_1 a layer at rest starts only above h_start(theta) > h_stop."""
    pf = PouliquenForterre(D1, D2, L, delta_3=D3)
    hs, ha = _h_stop(THETA), _h_start(THETA)
    for depth, flows in ((1.2 * hs, False), (0.5 * (hs + ha), False), (0.95 * ha, False),
                         (1.05 * ha, True)):
        res = simulate(_layer(depth, pf, stop_on_arrest=False, max_steps=20))
        assert bool(res.hu.any()) == flows, depth
        if not flows:
            assert np.all(res.h == depth)


def test_the_rest_test_can_fail():
    """Coulomb friction below the slope (tan 24 deg < tan 25 deg) moves the same thin layer."""
    res = simulate(_layer(0.9 * _h_stop(THETA), Coulomb(math.radians(24.0)),
                          stop_on_arrest=False, max_steps=5))
    assert res.hu.any()


def test_a_layer_arrests_at_once_below_h_stop():
    res = simulate(_layer(0.5 * _h_stop(THETA), PouliquenForterre(D1, D2, L)))
    assert res.status == "arrested" and res.steps == 1


# ------------------------------------------------------------------ steady uniform flow
def test_relax_balances_gravity_at_the_steady_froude_number():
    """Fr = beta h / h_stop(theta) gives mu = tan(theta): the step's friction takes exactly
    what the slope gives, for any dt."""
    pf = PouliquenForterre(D1, D2, L)
    p = kernel_parameters(_layer(1e-3, pf))
    relax = ks.kernel_namespace(ks.POULIQUEN, False, True, 1).relax
    gp = G * math.cos(THETA)
    for ratio in (1.0 + 1e-9, 1.5, 3.0, 10.0):
        h = ratio * _h_stop(THETA)
        ms = BETA * h / _h_stop(THETA) * math.sqrt(gp * h) * h  # the steady momentum
        for dt in (1e-5, 1e-4, 1e-3, 1e-2):
            out = relax(h, ms, 0.0, dt, p)
            assert out[0] == pytest.approx(ms, rel=1e-12) and out[1] == 0.0


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("ratio", [1.5, 4.0])
def test_a_uniform_layer_at_the_steady_velocity_stays_there(order, ratio):
    """A uniform layer of depth h > h_stop started at the steady Froude number
    Fr = beta h / h_stop(theta) keeps its depth bit for bit and its velocity to round-off
    (the friction of the new state balances the slope exactly)."""
    pf = PouliquenForterre(D1, D2, L)
    hs = _h_stop(THETA)
    depth = ratio * hs
    us = BETA * depth / hs * math.sqrt(G * math.cos(THETA) * depth)
    res = simulate(_layer(depth, pf, u=us, order=order, stop_on_arrest=False, max_steps=400))
    assert res.steps == 400
    assert np.all(res.h == depth)
    u = res.hu / res.h
    assert np.all(u == u[0, 0]) and not res.hv.any()
    assert u[0, 0] == pytest.approx(us, rel=1e-12)


@pytest.mark.parametrize("start", [0.8, 1.2])
def test_a_wrong_froude_number_would_be_seen(start):
    """The same layer started 20 % off the steady velocity moves towards it, by far more
    than round-off: the test above tells the steady velocity from a nearby one."""
    pf = PouliquenForterre(D1, D2, L)
    hs = _h_stop(THETA)
    depth = 2.0 * hs
    us = BETA * depth / hs * math.sqrt(G * math.cos(THETA) * depth)
    res = simulate(_layer(depth, pf, u=start * us, stop_on_arrest=False, max_steps=5))
    u = res.hu[0, 0] / res.h[0, 0]
    assert abs(u - us) < abs(start - 1.0) * us * (1 - 1e-3)


# ------------------------------------------------------------------ solver properties
def _paper(slope_deg, friction, **kw):
    from slumplab.model import paper_scene

    return paper_scene(0.0649, math.radians(slope_deg), friction, dx=5e-3, nx=200, ny=120, **kw)


PAPER_PF = PouliquenForterre(math.radians(24.0), math.radians(30.0), 2.5 * BETA * 100e-6 / 0.3)


@pytest.mark.parametrize("order", [1, 2])
def test_paper_release_arrests_conserves_mass_and_is_mirror_symmetric(order):
    res = simulate(_paper(10, PAPER_PF, order=order))
    assert res.status == "arrested", res.reason
    assert abs(res.mass_relative_error) < 1e-12
    np.testing.assert_array_equal(res.h, res.h[:, ::-1])
    np.testing.assert_array_equal(res.hu, res.hu[:, ::-1])
    again = simulate(_paper(10, PAPER_PF, order=order))
    np.testing.assert_array_equal(res.h, again.h)  # deterministic
    # the arrested deposit stays at rest bit for bit
    sc = res.scene.with_(nx=res.h.shape[0], ny=res.h.shape[1], plane="bounded",
                         stop_on_arrest=False, max_steps=50)
    on = simulate(sc, initial=(res.h, res.hu, res.hv))
    np.testing.assert_array_equal(on.h, res.h)
    assert not on.hu.any() and not on.hv.any()


def test_the_variant_is_its_own():
    assert kernel_flags(_paper(10, PAPER_PF)) == (ks.POULIQUEN, False, True, 1, False)
    assert kernel_flags(_paper(10, PAPER_PF, gamma=(1.25, 1.0, 1.25), order=2)) == (
        ks.POULIQUEN, True, True, 2, False)


def test_no_arrest_only_above_the_most_friction_the_law_gives():
    from slumplab.model import no_arrest_reason

    pf = PouliquenForterre(D1, D2, L)                      # no hysteresis: the limit is delta_2
    assert no_arrest_reason(math.radians(30.0), pf) is None
    assert "will not stop" in no_arrest_reason(math.radians(31.0), pf)
    hyst = PouliquenForterre(D1, D2, L, delta_3=D3)        # tan d3 + tan d2 - tan d1
    top = math.degrees(math.atan(math.tan(D3) + math.tan(D2) - math.tan(D1)))
    assert no_arrest_reason(math.radians(top - 0.1), hyst) is None
    assert no_arrest_reason(math.radians(top + 0.1), hyst) is not None


def test_a_vanishing_length_scale_is_coulomb_in_the_kernel_too():
    """L = 5e-324 m (the smallest double) overflows the flowing branch's K: the kernel takes
    the L -> 0 limit, Coulomb tan(delta_1), not a NaN."""
    pf = PouliquenForterre(D1, D2, 5e-324)
    p = kernel_parameters(_layer(1e-3, pf))
    relax = ks.kernel_namespace(ks.POULIQUEN, False, True, 1).relax
    h, dt, m = 1e-3, 1e-3, 0.05
    got = relax(h, m, 0.0, dt, p)[0]
    source = m + dt * G * math.sin(THETA) * h
    assert got == pytest.approx(source - dt * math.tan(D1) * G * math.cos(THETA) * h, rel=1e-12)
