"""The second-order option (order=2: MUSCL with minmod slopes, first order at dry fronts,
stepped by Heun's method or by MUSCL-Hancock): more accurate than first order, second-order
accurate on a smooth exact solution, and just as conservative, positive, symmetric and at
rest when the deposit is."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from slumplab.model import Box, Cone, Coulomb, Cylinder, Frictionless, MuI, Scene, simulate
from slumplab.validation.tiers.analytic import ritter, simple_wave, simple_wave_profile

G = 9.81
STEPPINGS = ("heun", "hancock")


def _ritter_error(dx, order, stepping="heun", h0=0.1, length=1.2, x0=0.5, t=0.25):
    nx = int(round(length / dx))
    sc = Scene(dx=dx, nx=nx, ny=1, friction=Frictionless(), releases=(Box(0, x0, 0, dx, h0),),
               t_max=t, stop_on_outflow=False, order=order, stepping=stepping,
               plane="bounded")
    res = simulate(sc)
    assert res.status == "time_limit"
    xc = (np.arange(nx) + 0.5) * dx
    exact, _ = ritter(xc, res.time, h0, x0, G)
    # L1 error relative to the disturbed region's size h0 * 3 c0 t
    return np.abs(res.h[:, 0] - exact).sum() * dx / (h0 * 3 * math.sqrt(G * h0) * t)


# slow: the frictionless second-order variant is compiled by no other test (a minute or
# more from a cold cache); the Coulomb second-order variant stays in the default run.
@pytest.mark.slow
@pytest.mark.parametrize("stepping", STEPPINGS)
def test_ritter_second_order_beats_first_order_and_converges(stepping):
    e2 = [_ritter_error(dx, 2, stepping) for dx in (4e-3, 2e-3, 1e-3)]
    e1 = _ritter_error(1e-3, 1)
    orders = [math.log2(e2[k] / e2[k + 1]) for k in range(2)]
    # measured here: 2.7e-3, 1.4e-3, 6.8e-4 (order 1.0); first order 3.2e-3 at 1 mm.  The
    # dry front (first order by design) and the rarefaction's corners cap the order near 1.
    assert e2[0] > e2[1] > e2[2]
    assert min(orders) > 0.9
    assert e2[2] < 0.5 * e1  # at least twice as accurate as first order on the same grid


@pytest.mark.parametrize("stepping", STEPPINGS)
def test_second_order_conserves_mass_and_symmetry_with_friction(stepping):
    rel = (Cylinder(0.3, 0.3 - 0.06, 0.04, 0.03), Cylinder(0.3, 0.3 + 0.06, 0.04, 0.03))
    sc = Scene(dx=0.01, nx=60, ny=60, slope=math.radians(10), friction=Coulomb(math.radians(28)),
               releases=rel, order=2, stepping=stepping, t_max=3.0)
    res = simulate(sc)
    assert res.status == "arrested"
    assert (res.h >= 0).all() and np.isfinite(res.h).all()
    assert abs(res.mass_relative_error) < 1e-12
    np.testing.assert_array_equal(res.h, res.h[:, ::-1])


# slow for Hancock: the mu(I) Hancock variant is compiled by no other default test (about
# 30 s from a cold cache); the Coulomb Hancock variant's properties stay in the default run
@pytest.mark.parametrize("stepping", ["heun", pytest.param("hancock", marks=pytest.mark.slow)])
def test_second_order_mu_i_conserves_mass_symmetry_and_rest(stepping):
    sc = Scene(dx=0.01, nx=60, ny=50, slope=math.radians(10),
               friction=MuI(math.radians(24), math.radians(30)),
               releases=(Cylinder(0.2, 0.25, 0.05, 0.05),), order=2, stepping=stepping,
               plane="bounded", t_max=5.0)
    res = simulate(sc)
    assert res.status == "arrested"
    assert abs(res.mass_relative_error) < 1e-12
    np.testing.assert_array_equal(res.h, res.h[:, ::-1])
    more = simulate(replace(sc, stop_on_arrest=False, max_steps=100),
                    initial=(res.h, res.hu, res.hv))
    np.testing.assert_array_equal(more.h, res.h)
    assert not more.hu.any() and not more.hv.any()


@pytest.mark.parametrize("stepping", STEPPINGS)
def test_second_order_flat_plane_x_y_symmetry(stepping):
    sc = Scene(dx=0.01, nx=40, ny=40, slope=0.0, friction=Coulomb(math.radians(30)),
               releases=(Cylinder(0.2, 0.2, 0.06, 0.04),), order=2, stepping=stepping)
    res = simulate(sc)
    assert res.status == "arrested"
    np.testing.assert_array_equal(res.h, res.h.T)


@pytest.mark.parametrize("stepping", STEPPINGS)
def test_second_order_heap_below_friction_angle_stays_exactly_at_rest(stepping):
    slope = math.radians(5)
    heap = Cone(0.3, 0.3, 0.15, 0.02)  # surface slope 0.13, + tan 5 deg = 0.22 < tan 30 deg
    sc = Scene(dx=0.01, nx=60, ny=60, slope=slope, friction=Coulomb(math.radians(30)),
               releases=(heap,), order=2, stepping=stepping, stop_on_arrest=False,
               max_steps=100)
    from slumplab.model.initial import initial_state

    h0, _, _ = initial_state(sc)
    res = simulate(sc)
    assert res.steps == 100
    np.testing.assert_array_equal(res.h, h0)
    assert not res.hu.any() and not res.hv.any()


def test_order_outside_the_offered_set_is_refused():
    with pytest.raises(ValueError, match="order"):
        Scene(releases=(Cylinder(0.5, 0.6, 0.05, 0.04),), order=3)


def test_hancock_stepping_needs_order_2_and_a_known_name():
    rel = (Cylinder(0.5, 0.6, 0.05, 0.04),)
    with pytest.raises(ValueError, match="needs order=2"):
        Scene(releases=rel, order=1, stepping="hancock")
    with pytest.raises(ValueError, match="stepping must be one of"):
        Scene(releases=rel, order=2, stepping="rk4")
    with pytest.raises(ValueError, match="shape factors other than 1"):
        Scene(releases=rel, order=2, stepping="hancock", gamma=(1.25, 1.0, 1.25))


# A hump of 2 mm on a 1 cm layer, 10 cm wide, run for 0.5 s: about 40 % of its breaking time.
_WAVE = {"h_inf": 0.01, "amplitude": 0.002, "width": 0.1, "x0": 0.4}


def _simple_wave_error(dx, order, stepping="heun", t=0.5, length=1.2):
    """L1 error of a run of :func:`simple_wave` against the exact solution, relative to the
    hump's area (amplitude x width)."""
    nx = int(round(length / dx))
    xc = (np.arange(nx) + 0.5) * dx
    h, u = simple_wave(xc, 0.0, g=G, **_WAVE)
    sc = Scene(dx=dx, nx=nx, ny=1, friction=Frictionless(), t_max=t, g=G,
               releases=(Box(0, _WAVE["x0"], 0, dx, _WAVE["h_inf"]),), order=order,
               stepping=stepping, plane="bounded", stop_on_outflow=False,
               stop_on_arrest=False)
    res = simulate(sc, initial=(h[:, None].copy(), (h * u)[:, None], np.zeros((nx, 1))))
    assert res.status == "time_limit" and res.time == pytest.approx(t, abs=1e-12)
    exact, _ = simple_wave(xc, t, g=G, **_WAVE)
    return np.abs(res.h[:, 0] - exact).sum() * dx / (_WAVE["amplitude"] * _WAVE["width"])


def test_simple_wave_exact_solution_keeps_its_invariants():
    # independent of the solver: each depth moves at 3c - 2 c_inf, and u - 2c is uniform
    x = np.linspace(0.0, 1.2, 2001)
    h, u = simple_wave(x, 0.5, g=G, **_WAVE)
    c = np.sqrt(G * h)
    np.testing.assert_allclose(u - 2 * c, -2 * math.sqrt(G * _WAVE["h_inf"]), rtol=0, atol=1e-14)
    peak = x[np.argmax(h)]
    c_peak = math.sqrt(G * (_WAVE["h_inf"] + _WAVE["amplitude"]))
    speed = 3 * c_peak - 2 * math.sqrt(G * _WAVE["h_inf"])
    assert peak == pytest.approx(_WAVE["x0"] + speed * 0.5, abs=1e-3)
    assert h.max() == pytest.approx(_WAVE["h_inf"] + _WAVE["amplitude"], rel=1e-5)  # sampled
    np.testing.assert_allclose(simple_wave(x, 0.0, g=G, **_WAVE)[0],
                               simple_wave_profile(x, **_WAVE), rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="breaking"):
        simple_wave(x, 5.0, g=G, **_WAVE)


@pytest.mark.parametrize("stepping", STEPPINGS)
def test_second_order_converges_at_second_order_on_a_smooth_wave(stepping):
    # measured here: Heun 3.4e-2, 9.8e-3, 2.7e-3, 7.2e-4 (orders 1.78, 1.86, 1.91), Hancock
    # 1.8e-2, 5.3e-3, 1.5e-3, 4.0e-4 (1.79, 1.87, 1.88); first order 1.9e-2 at 1 mm (0.98)
    errors = [_simple_wave_error(dx, 2, stepping) for dx in (8e-3, 4e-3, 2e-3, 1e-3)]
    orders = [math.log2(errors[k] / errors[k + 1]) for k in range(3)]
    assert min(orders) > 1.7
    assert orders[-1] > 1.8
    assert errors[-1] < 0.1 * _simple_wave_error(1e-3, 1)


def test_first_order_converges_at_first_order_on_a_smooth_wave():
    errors = [_simple_wave_error(dx, 1) for dx in (4e-3, 2e-3, 1e-3)]
    orders = [math.log2(errors[k] / errors[k + 1]) for k in range(2)]
    assert 0.85 < min(orders) and max(orders) < 1.15


@pytest.mark.parametrize("stepping", STEPPINGS)
def test_second_order_arrested_flow_stays_bit_for_bit_at_rest(stepping):
    # a release that flows and arrests at order 2, continued from its arrested state: the
    # held faces keep every depth and momentum exactly as they were
    sc = Scene(dx=0.01, nx=60, ny=50, slope=math.radians(10), friction=Coulomb(math.radians(28)),
               releases=(Cylinder(0.2, 0.25, 0.05, 0.05),), order=2, stepping=stepping,
               plane="bounded", t_max=5.0)
    res = simulate(sc)
    assert res.status == "arrested" and res.h.shape == (60, 50)
    more = simulate(replace(sc, stop_on_arrest=False, max_steps=200),
                    initial=(res.h, res.hu, res.hv))
    assert more.steps == 200
    np.testing.assert_array_equal(more.h, res.h)
    assert not more.hu.any() and not more.hv.any()
