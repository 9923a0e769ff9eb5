"""The second-order option (order=2: MUSCL with minmod slopes, first order at dry fronts,
Heun's method): more accurate than first order, and just as conservative, positive,
symmetric and at rest when the deposit is."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from slumplab.model import Box, Cone, Coulomb, Cylinder, Frictionless, Scene, simulate
from slumplab.validation.tiers.analytic import ritter

G = 9.81


def _ritter_error(dx, order, h0=0.1, length=1.2, x0=0.5, t=0.25):
    nx = int(round(length / dx))
    sc = Scene(dx=dx, nx=nx, ny=1, friction=Frictionless(), releases=(Box(0, x0, 0, dx, h0),),
               t_max=t, stop_on_outflow=False, order=order, plane="bounded")
    res = simulate(sc)
    assert res.status == "time_limit"
    xc = (np.arange(nx) + 0.5) * dx
    exact, _ = ritter(xc, res.time, h0, x0, G)
    # L1 error relative to the disturbed region's size h0 * 3 c0 t
    return np.abs(res.h[:, 0] - exact).sum() * dx / (h0 * 3 * math.sqrt(G * h0) * t)


# slow: the frictionless second-order variant is compiled by no other test (a minute or
# more from a cold cache); the Coulomb second-order variant stays in the default run.
@pytest.mark.slow
def test_ritter_second_order_beats_first_order_and_converges():
    e2 = [_ritter_error(dx, 2) for dx in (4e-3, 2e-3, 1e-3)]
    e1 = _ritter_error(1e-3, 1)
    orders = [math.log2(e2[k] / e2[k + 1]) for k in range(2)]
    # measured here: 2.7e-3, 1.4e-3, 6.8e-4 (order 1.0); first order 3.2e-3 at 1 mm.  The
    # dry front (first order by design) and the rarefaction's corners cap the order near 1.
    assert e2[0] > e2[1] > e2[2]
    assert min(orders) > 0.9
    assert e2[2] < 0.5 * e1  # at least twice as accurate as first order on the same grid


def test_second_order_conserves_mass_and_symmetry_with_friction():
    rel = (Cylinder(0.3, 0.3 - 0.06, 0.04, 0.03), Cylinder(0.3, 0.3 + 0.06, 0.04, 0.03))
    sc = Scene(dx=0.01, nx=60, ny=60, slope=math.radians(10), friction=Coulomb(math.radians(28)),
               releases=rel, order=2, t_max=3.0)
    res = simulate(sc)
    assert res.status == "arrested"
    assert (res.h >= 0).all() and np.isfinite(res.h).all()
    assert abs(res.mass_relative_error) < 1e-12
    np.testing.assert_array_equal(res.h, res.h[:, ::-1])


def test_second_order_flat_plane_x_y_symmetry():
    sc = Scene(dx=0.01, nx=40, ny=40, slope=0.0, friction=Coulomb(math.radians(30)),
               releases=(Cylinder(0.2, 0.2, 0.06, 0.04),), order=2)
    res = simulate(sc)
    assert res.status == "arrested"
    np.testing.assert_array_equal(res.h, res.h.T)


def test_second_order_heap_below_friction_angle_stays_exactly_at_rest():
    slope = math.radians(5)
    heap = Cone(0.3, 0.3, 0.15, 0.02)  # surface slope 0.13, + tan 5 deg = 0.22 < tan 30 deg
    sc = Scene(dx=0.01, nx=60, ny=60, slope=slope, friction=Coulomb(math.radians(30)),
               releases=(heap,), order=2, stop_on_arrest=False, max_steps=100)
    from slumplab.model.initial import initial_state

    h0, _, _ = initial_state(sc)
    res = simulate(sc)
    assert res.steps == 100
    np.testing.assert_array_equal(res.h, h0)
    assert not res.hu.any() and not res.hv.any()


def test_order_outside_the_offered_set_is_refused():
    with pytest.raises(ValueError, match="order"):
        Scene(releases=(Cylinder(0.5, 0.6, 0.05, 0.04),), order=3)


def test_second_order_arrested_flow_stays_bit_for_bit_at_rest():
    # a release that flows and arrests at order 2, continued from its arrested state: the
    # held faces keep every depth and momentum exactly as they were
    sc = Scene(dx=0.01, nx=60, ny=50, slope=math.radians(10), friction=Coulomb(math.radians(28)),
               releases=(Cylinder(0.2, 0.25, 0.05, 0.05),), order=2, plane="bounded", t_max=5.0)
    res = simulate(sc)
    assert res.status == "arrested" and res.h.shape == (60, 50)
    more = simulate(replace(sc, stop_on_arrest=False, max_steps=200),
                    initial=(res.h, res.hu, res.hv))
    assert more.steps == 200
    np.testing.assert_array_equal(more.h, res.h)
    assert not more.hu.any() and not more.hv.any()
