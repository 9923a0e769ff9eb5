"""Verification of the solver against exact solutions (the verification tier).

Every comparison asserts an error against a tolerance whose reason is written beside it.
The scheme is first-order Godunov (HLLC): errors fall roughly like dx^p with p between
about 0.6 and 1 on these problems (a dry front and the kink at a rarefaction's tail are
smeared over a width that shrinks more slowly than dx).
"""

import math

import numpy as np
import pytest

from slumplab.model import Box, Cone, Coulomb, Frictionless, Outputs, Scene, cylinder_height, paper_scene, simulate
from slumplab.model.initial import initial_state
from slumplab.validation.tiers.analytic import (block_stop_time, block_velocity, mangeney,
    mangeney_acceleration, mangeney_depth_contour, mangeney_front, mangeney_tail, ritter)

G = 9.81
MASS_TOL = 1e-12  # mass conserved to round-off (relative 1e-12)


def dam_break(dx, length, x_dam, h0, t, *, slope=0.0, friction=Frictionless(), ny=1,
              front_threshold=None, **kw):
    """A 1D dam break: a Box of depth h0 from x = 0 to the dam, across the full width."""
    nx = int(round(length / dx))
    outputs = Outputs(front=front_threshold is not None, front_threshold=front_threshold)
    scene = Scene(dx=dx, nx=nx, ny=ny, slope=slope, friction=friction,
                  releases=(Box(0.0, x_dam, 0.0, ny * dx, h0),), t_max=t,
                  stop_on_arrest=False, outputs=outputs, plane="bounded", **kw)
    res = simulate(scene)
    xd = (np.arange(nx) + 0.5) * dx  # cell centres in domain coordinates (dam at x_dam)
    return res, xd


def downward_crossing(xd, h, level):
    """Last down-slope position where h falls through `level` (linear between centres)."""
    k = np.flatnonzero((h[:-1] >= level) & (h[1:] < level))[-1]
    return xd[k] + (h[k] - level) / (h[k] - h[k + 1]) * (xd[k + 1] - xd[k])


def orders(errors, ratio=2.0):
    e = np.asarray(errors)
    return np.log(e[:-1] / e[1:]) / math.log(ratio)


# ----------------------------------------------------------------------------- Ritter
RITTER = dict(h0=0.1, x_dam=0.5, length=1.2, t=0.3)  # lab scale; front at 1.09 m < 1.2 m
RITTER_DX = (4e-3, 2e-3, 1e-3, 5e-4)


@pytest.fixture(scope="module")
def ritter_runs():
    p = RITTER
    out = []
    for dx in RITTER_DX:
        res, xd = dam_break(dx, p["length"], p["x_dam"], p["h0"], p["t"],
                            front_threshold=0.01 * p["h0"])
        out.append((dx, res, xd))
    return out


def test_ritter_depth_l1_error_and_order(ritter_runs):
    h0, x0, t = RITTER["h0"], RITTER["x_dam"], RITTER["t"]
    c0 = math.sqrt(G * h0)
    errors = []
    for dx, res, xd in ritter_runs:
        assert res.status == "time_limit" and res.time == t
        assert abs(res.mass_relative_error) < MASS_TOL
        he, _ = ritter(xd, t, h0, x0)
        # L1 depth error relative to h0 times the width of the wave (3 c0 t)
        errors.append(np.sum(np.abs(res.h[:, 0] - he)) * dx / (h0 * 3 * c0 * t))
    p = orders(errors)
    print("Ritter relative L1 depth errors", errors, "orders", p)
    # measured 7.7e-3, 4.7e-3, 2.8e-3, 1.6e-3 (orders 0.72, 0.75, 0.77): a first-order scheme smears the dry
    # front and the tail kink over a few cells; 3e-3 at dx = 0.5 mm (dx/3c0t = 5.6e-4)
    # is about twice the measured error, so a lost order of accuracy would fail
    assert errors[-1] < 3e-3
    assert all(e1 < e0 for e0, e1 in zip(errors[:-1], errors[1:]))
    # first-order Godunov on a dry dam break converges at p ~ 0.6-1 (measured ~0.75);
    # p > 0.5 rejects a scheme that has stopped converging, p < 1.2 one whose error
    # measure is broken (a first-order method cannot do better on this problem)
    assert np.all(p > 0.5) and np.all(p < 1.2)


def test_ritter_front_position(ritter_runs):
    h0, x0, t = RITTER["h0"], RITTER["x_dam"], RITTER["t"]
    level = 0.01 * h0
    # the exact solution's depth is 0.01 h0 at x0 + (2 c0 - 3 sqrt(g 0.01 h0)) t; the
    # front where h -> 0 is a thin tip no first-order scheme resolves, so the solver's
    # front series (threshold 0.01 h0) is compared with the exact contour of that depth
    exact = mangeney_depth_contour(level, t, h0, x0, 0.0, 0.0)
    errors = []
    for dx, res, xd in ritter_runs:
        t_last, front = res.front[-1]
        assert t_last == res.time
        front_domain = front + res.scene.origin[0]  # the series is from the release axis
        # the series agrees with the contour read off the final field (same interpolation)
        assert abs(front_domain - downward_crossing(xd, res.h[:, 0], level)) < 1e-12
        errors.append(abs(front_domain - exact))
    p = orders(errors)
    print("Ritter front errors [m]", errors, "orders", p)
    # measured 41, 25, 12, 5.4 mm (the numerical front lags): 1 cm at dx = 0.5 mm is
    # 1.7 % of the 0.59 m run, twice the measured error
    assert errors[-1] < 0.01
    assert all(e1 < e0 for e0, e1 in zip(errors[:-1], errors[1:]))
    assert np.all(p > 0.5)  # first order (measured 0.69, 1.04, 1.17), see the depth test


# ----------------------------------------------------------------------------- Mangeney
MANG = dict(h0=0.1, x_dam=0.6, length=1.8, t=0.4, theta=math.radians(30), delta=math.radians(20))
MANG_DX = (2e-3, 1e-3, 5e-4)


@pytest.fixture(scope="module")
def mangeney_runs():
    p = MANG
    out = []
    for dx in MANG_DX:
        res, xd = dam_break(dx, p["length"], p["x_dam"], p["h0"], p["t"], slope=p["theta"],
                            friction=Coulomb(p["delta"]), front_threshold=0.01 * p["h0"])
        out.append((dx, res, xd))
    return out


def _mang_exact(xd):
    p = MANG
    return mangeney(xd, p["t"], p["h0"], p["x_dam"], p["theta"], p["delta"])


def test_mangeney_reservoir_slides_exactly(mangeney_runs):
    # Behind the rarefaction the layer is uniform and slides at u = m t: the hyperbolic
    # fluxes cancel and the Coulomb update is exact, so only round-off may remain
    p = MANG
    m = mangeney_acceleration(p["theta"], p["delta"])
    tail = mangeney_tail(p["t"], p["h0"], p["x_dam"], p["theta"], p["delta"])
    for dx, res, xd in mangeney_runs:
        assert res.status == "time_limit"
        # the transmissive up-slope boundary feeds the reservoir (u > 0 there), so the
        # volume budget counts an inflow; the budget must still close to round-off
        assert res.volume_outflow < 0 and abs(res.mass_relative_error) < MASS_TOL
        # 20 cm behind the tail: the first-order scheme smears the kink over sqrt(nu t)
        # ~ 1-2 cm (nu ~ c0 dx / 2), so >10 such widths back its erfc-like tail is below
        # round-off (measured: 5e-8 at 10 cm, 3e-16 at 20 cm on the 2 mm grid)
        behind = xd < tail - 0.2
        assert behind.sum() >= 50
        h = res.h[behind, 0]
        u = res.hu[behind, 0] / h
        # round-off accumulated over <= 3600 steps (measured <= 4e-15 relative)
        assert np.max(np.abs(h - p["h0"])) < 1e-13 * p["h0"]
        assert np.max(np.abs(u - m * p["t"])) < 1e-13 * m * p["t"]


def test_mangeney_depth_and_velocity_profiles(mangeney_runs):
    p = MANG
    h0, t = p["h0"], p["t"]
    c0 = math.sqrt(G * math.cos(p["theta"]) * h0)
    m = mangeney_acceleration(p["theta"], p["delta"])
    width = 3 * c0 * t  # length of the rarefaction fan [m]
    u_scale = 2 * c0 + m * t  # front speed [m/s]
    eh, eu = [], []
    for dx, res, xd in mangeney_runs:
        he, ue = _mang_exact(xd)
        h = res.h[:, 0]
        eh.append(np.sum(np.abs(h - he)) * dx / (h0 * width))
        # velocity where the exact depth exceeds 5 % of h0 (the tip's velocity is
        # ill-conditioned, hu / h with h -> 0), mean error relative to the front speed
        sel = he > 0.05 * h0
        u = res.hu[sel, 0] / h[sel]
        eu.append(np.mean(np.abs(u - ue[sel])) / u_scale)
    print("Mangeney relative L1 depth", eh, "orders", orders(eh))
    print("Mangeney relative mean |du|", eu, "orders", orders(eu))
    # measured 3.3e-3, 2.0e-3, 1.2e-3: bound 2.5e-3 at dx = 0.5 mm, twice the measured
    # value, as for Ritter (same first-order smearing of the front and tail kink)
    assert eh[-1] < 2.5e-3
    # measured 2.0e-3, 1.1e-3, 6.2e-4 of the front speed: bound 1.3e-3 (twice)
    assert eu[-1] < 1.3e-3
    for e in (eh, eu):
        assert all(e1 < e0 for e0, e1 in zip(e[:-1], e[1:]))
        assert np.all(orders(e) > 0.5)  # first order (measured 0.74-0.84)


def test_mangeney_both_edges_of_the_rarefaction(mangeney_runs):
    p = MANG
    h0, x0, t, th, de = p["h0"], p["x_dam"], p["t"], p["theta"], p["delta"]
    tail = float(mangeney_tail(t, h0, x0, th, de))
    front = float(mangeney_front(t, h0, x0, th, de))
    fan = front - tail
    err_95, err_05, err_front = [], [], []
    for dx, res, xd in mangeney_runs:
        h = res.h[:, 0]
        # (1) the fan is a straight line in sqrt(h): fit it where it is well resolved
        # (0.2 h0 < h < 0.8 h0) and extrapolate to sqrt(h0) and to 0, the two edges
        sel = (h > 0.2 * h0) & (h < 0.8 * h0) & (xd > tail - 0.05)
        a, b = np.polyfit(xd[sel], np.sqrt(h[sel]), 1)
        tail_fit = (math.sqrt(h0) - b) / a
        front_fit = -b / a
        # measured |error| 1.3-2.8 mm at the tail, 1.2-1.5 mm at the front: 4 mm is
        # 0.36 % of the 1.1 m fan and two cells of the coarsest grid
        assert abs(tail_fit - tail) < 4e-3
        assert abs(front_fit - front) < 4e-3
        # (2) contours near each edge, against the exact contours of the same depth
        err_95.append(abs(downward_crossing(xd, h, 0.95 * h0)
                          - mangeney_depth_contour(0.95 * h0, t, h0, x0, th, de)))
        err_05.append(abs(downward_crossing(xd, h, 0.05 * h0)
                          - mangeney_depth_contour(0.05 * h0, t, h0, x0, th, de)))
        # (3) the solver's own front series at 0.01 h0
        err_front.append(abs(res.front[-1, 1] + res.scene.origin[0]
                             - mangeney_depth_contour(0.01 * h0, t, h0, x0, th, de)))
    print("Mangeney contour errors [m] 0.95h0", err_95, "0.05h0", err_05, "front", err_front)
    # measured 8.3/4.6/2.5 mm (0.95 h0), 4.2/2.7/1.6 mm (0.05 h0), 27/12/5.5 mm (front):
    # twice the finest measured value (first-order smearing of the kink and the tip)
    assert err_95[-1] < 5e-3 and err_05[-1] < 3.5e-3 and err_front[-1] < 0.011
    for e in (err_95, err_05, err_front):
        assert all(e1 < e0 for e0, e1 in zip(e[:-1], e[1:]))
    assert fan > 1.0  # the edges are far apart: the test is not comparing one point


# ----------------------------------------------------------------------------- sliding blocks
BLOCK_DX, BLOCK_N, BLOCK_H = 0.01, 4, 0.01


def block_scene(slope, u0, v0, delta=math.radians(30), **kw):
    L = BLOCK_N * BLOCK_DX
    return Scene(dx=BLOCK_DX, nx=BLOCK_N, ny=BLOCK_N, slope=slope, friction=Coulomb(delta),
                 releases=(Box(0.0, L, 0.0, L, BLOCK_H, u0, v0),), t_max=5.0,
                 stop_on_outflow=False, plane="bounded", **kw)


@pytest.mark.parametrize("slope, u0, v0", [(math.radians(10), 1.0, 0.0), (0.0, 0.5, 0.5)],
                         ids=["down-slope", "diagonal-flat"])
def test_block_stops_at_exact_time(slope, u0, v0):
    delta = math.radians(30)
    speed = math.hypot(u0, v0)
    T = block_stop_time(speed, slope, delta)
    res = simulate(block_scene(slope, u0, v0, delta))
    assert res.status == "arrested"
    dt_last = res.time - res.arrest_time
    # the step that stops the block is the one containing T: the friction impulse of a
    # step exceeds the remaining momentum only then (eqs 11-12), so T is bracketed by
    # the start and end of the last step, i.e. the stop is exact to within one time step
    assert res.arrest_time < T <= res.time + 1e-12  # 1e-12 s: round-off of the summed dt
    assert 0 < dt_last < 0.5 * BLOCK_DX / math.sqrt(G * BLOCK_H)  # one CFL step at most
    assert not res.hu.any() and not res.hv.any()
    # uniform fields: the fluxes cancel to round-off (HLL's F(q,q) = f(q) is not bitwise)
    assert np.max(np.abs(res.h - BLOCK_H)) < 1e-12 * BLOCK_H
    assert abs(res.mass_relative_error) < MASS_TOL


@pytest.mark.parametrize("slope, u0, v0", [(math.radians(10), 1.0, 0.0), (0.0, 0.5, 0.5)],
                         ids=["down-slope", "diagonal-flat"])
def test_block_decelerates_uniformly(slope, u0, v0):
    delta = math.radians(30)
    speed = math.hypot(u0, v0)
    T = block_stop_time(speed, slope, delta)
    res = simulate(block_scene(slope, u0, v0, delta).with_(t_max=0.5 * T))
    assert res.status == "time_limit"
    u = res.hu / res.h
    v = res.hv / res.h
    expect = float(block_velocity(res.time, speed, slope, delta))
    # each step removes exactly dt (mu g cos - g sin) of speed: linear in t to round-off
    # (~steps * eps relative)
    assert np.max(np.abs(np.hypot(u, v) - expect)) < 1e-12 * speed
    # and the direction is the initial one (to round-off)
    assert np.max(np.abs(u * v0 - v * u0)) < 1e-12 * speed * speed


def test_diagonal_block_keeps_its_direction_and_stops_in_both_components_at_once():
    # step by step on a flat plane with u0 = v0: friction acts along -u/|u|, so the two
    # components shrink by the same factor and vanish in the same step
    delta = math.radians(30)
    speed = math.hypot(0.5, 0.5)
    T = block_stop_time(speed, 0.0, delta)
    scene = block_scene(0.0, 0.5, 0.5, delta, max_steps=1)
    state = initial_state(scene)
    t = 0.0
    stopped_at = None
    prev = 0.5 * BLOCK_H
    for k in range(1, 1000):
        res = simulate(scene, initial=state)
        t_before, t = t, t + res.time
        hu, hv = res.hu, res.hv
        # x <-> y symmetry of the scene is exact: hu(i, j) == hv(j, i)
        assert np.array_equal(hu, hv.T) and np.array_equal(res.h, res.h.T)
        if not hu.any() or not hv.any():
            assert not hu.any() and not hv.any()  # both components in the same step
            stopped_at = (t_before, t)
            break
        # same direction (45 deg) to round-off: the uniform state carries ~1e-16 noise
        assert np.max(np.abs(hu - hv)) <= 1e-12 * np.max(np.abs(hu))
        assert hu.min() > 0 and hv.min() > 0  # never reversed
        assert hu.max() < prev  # decelerating
        prev = hu.max()
        state = (res.h, hu, hv)
    assert stopped_at is not None
    # exact stop time inside the stopping step (1e-12 s: round-off of the summed steps)
    assert stopped_at[0] < T <= stopped_at[1] + 1e-12


# ----------------------------------------------------------------------------- rest stays rest
HEAP_THETA, HEAP_DELTA = math.radians(10), math.radians(30)


def heap_scene(surface_slope, **kw):
    R = 0.08
    return Scene(dx=2e-3, nx=100, ny=100, slope=HEAP_THETA, friction=Coulomb(HEAP_DELTA),
                 releases=(Cone(0.1, 0.1, R, surface_slope * R),), **kw)


def test_heap_below_friction_angle_stays_exactly_static():
    slope = 0.3  # tan(10 deg) + 0.3 = 0.476 < tan(30 deg) = 0.577: friction holds everywhere
    assert math.tan(HEAP_THETA) + slope < math.tan(HEAP_DELTA)
    scene = heap_scene(slope, stop_on_arrest=False, max_steps=200)
    h0, _, _ = initial_state(scene)
    res = simulate(scene)
    assert res.status == "max_steps" and res.steps == 200 and res.time > 0
    assert np.array_equal(res.h, h0)  # bit for bit
    assert not res.hu.any() and not res.hv.any()
    # and the solver recognises it: arrest is declared at the first step, at t = 0
    res = simulate(heap_scene(slope))
    assert res.status == "arrested" and res.steps == 1 and res.arrest_time == 0.0


def test_heap_above_friction_angle_moves():
    # control for the test above (so it cannot pass vacuously): a steeper heap,
    # tan(10 deg) + 0.5 = 0.676 > tan(30 deg), must slump
    scene = heap_scene(0.5, stop_on_arrest=False, max_steps=20, plane="bounded")
    h0, _, _ = initial_state(scene)
    res = simulate(scene)
    assert res.hu.any()
    assert np.max(np.abs(res.h - h0)) > 1e-6 * h0.max()


@pytest.fixture(scope="module")
def arrested_deposit():
    h0 = cylinder_height(0.5, 1400.0, 0.05)  # the paper's M = 0.5 kg in a 5 cm tube
    scene = paper_scene(h0, math.radians(10), Coulomb(math.radians(30)), dx=5e-3, nx=200, ny=120)
    return simulate(scene)


def test_arrested_deposit_stays_bit_for_bit(arrested_deposit):
    res = arrested_deposit
    assert res.status == "arrested" and not res.edge_contact
    assert abs(res.mass_relative_error) < MASS_TOL
    cont = simulate(res.scene.with_(stop_on_arrest=False, max_steps=200),
                    initial=(res.h, res.hu, res.hv))
    assert cont.status == "max_steps" and cont.steps == 200
    assert np.array_equal(cont.h, res.h)  # bit for bit after 200 more steps
    assert not cont.hu.any() and not cont.hv.any()


# ----------------------------------------------------------------------------- 2D vs 1D
@pytest.mark.parametrize("case", ["ritter", "mangeney"])
def test_y_invariant_2d_equals_1d(case):
    dx, h0, x0, L, t = 2e-3, 0.1, 0.5, 1.2, 0.25
    if case == "ritter":
        kw = dict(slope=0.0, friction=Frictionless())
    else:
        kw = dict(slope=math.radians(30), friction=Coulomb(math.radians(20)))
    one, _ = dam_break(dx, L, x0, h0, t, ny=1, **kw)
    # ny = 8 needs stop_on_outflow=False: see test_y_invariant_run_is_not_stopped_by_roundoff
    two, _ = dam_break(dx, L, x0, h0, t, ny=8, stop_on_outflow=False, **kw)
    assert one.status == two.status == "time_limit" and one.steps == two.steps
    c0 = math.sqrt(G * h0)
    # round-off only: interior y-faces of identical states give HLL's F(q,q), the side
    # boundaries the exact f(q); they differ by ~eps, and ~600 steps accumulate it
    # (measured 3e-16 h0); 1e-13 allows that growth with a wide margin, while any real
    # 2D effect (a y-flux of O(h0 c0)) would be ~1e13 times larger
    assert np.max(np.abs(two.h - one.h[:, :1])) < 1e-13 * h0
    assert np.max(np.abs(two.hu - one.hu[:, :1])) < 1e-13 * h0 * c0
    assert np.max(np.abs(two.hv)) < 1e-13 * h0 * c0
    assert not one.hv.any()


def test_y_invariant_run_is_not_stopped_by_roundoff():
    """Boundary faces use the interior solver (ghost = cell): no round-off hv, no false outflow."""
    res, _ = dam_break(2e-3, 1.2, 0.5, 0.1, 0.25, ny=8)  # default stop_on_outflow=True
    # the front (at 1.0 m by t = 0.25 s) never reaches the end of the 1.2 m domain
    assert res.status == "time_limit"
