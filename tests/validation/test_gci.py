"""Grid convergence index arithmetic.

The monotone case is the published worked example of Celik et al. (2008, J. Fluids Eng. 130,
078001, Table 1, first column: the dimensionless reattachment length on 18000, 8000 and 4500
cells of a 2D grid): phi = 6.063, 5.972, 5.863 with r21 = 1.5, r32 = 1.333 give p = 1.53,
phi_ext = 6.1685, e_a = 1.5 %, e_ext = 1.7 % and GCI_fine = 2.2 %, as printed (with
Celik's safety factor 1.25; the order-and-factor rule of Oberkampf & Roy 2010 used here
gives 3 for an observed order 1.53 against a formal 2, so 3 / 1.25 times that GCI).  The
published outputs of the oscillatory column could not be retrieved here, so the oscillatory
and diverging cases are checked against values derived by hand from the definitions.
"""

import math

import pytest

from slumplab.validation.uncertainty.gci import (FS_CONVERGED, FS_UNRELIABLE, cost_factor, gci_at,
    grid_study, observed_order, resolution_for, three_grids)


def _celik_h():
    # representative cell size h = (1/N)^(1/2) of a 2D grid (Celik et al. 2008, Eq. 1)
    return tuple((1.0 / n) ** 0.5 for n in (18000, 8000, 4500))


def test_celik_2008_table1_monotone():
    h1, h2, h3 = _celik_h()
    assert h2 / h1 == pytest.approx(1.5)
    assert h3 / h2 == pytest.approx(1.333, abs=1e-3)
    g = grid_study(6.063, 5.972, 5.863, h1, h2, h3, formal_order=2.0)
    assert g.kind == "monotone" and not g.converged and not g.asymptotic and g.estimable
    assert g.safety_factor == FS_UNRELIABLE
    assert g.observed_order == pytest.approx(1.53, abs=0.005)
    assert g.extrapolated == pytest.approx(6.1685, abs=5e-4)
    assert g.approx_relative_error == pytest.approx(0.015, abs=5e-4)
    assert g.extrapolated_relative_error == pytest.approx(0.017, abs=5e-4)
    # Celik's 2.2 % at Fs = 1.25, here at Fs = 3 with the same order 1.53
    assert g.gci_relative == pytest.approx(0.022 * FS_UNRELIABLE / FS_CONVERGED, abs=1.5e-3)


def test_observed_order_at_the_formal_one_is_asymptotic():
    # phi = 1 + h^2: e21 = 3, e32 = 12, r = 2 -> p = 2 = formal: Fs 1.25, GCI 1.25 * 3 / 3
    g = grid_study(2.0, 5.0, 17.0, 1.0, 2.0, 4.0, formal_order=2.0)
    assert g.asymptotic and g.converged and g.safety_factor == FS_CONVERGED
    assert g.gci == pytest.approx(1.25)
    assert g.extrapolated == pytest.approx(1.0)


def test_constant_ratio_first_order_by_hand():
    # phi = 1 + h: e21 = 1, e32 = 2, r = 2 -> p = 1, phi_ext = 1, GCI = 1.25 * 1 / (2 - 1)
    g = grid_study(2.0, 3.0, 5.0, 1.0, 2.0, 4.0, formal_order=1.0, coverage=2.0)
    assert g.observed_order == pytest.approx(1.0)
    assert g.extrapolated == pytest.approx(1.0)
    assert g.gci == pytest.approx(1.25)
    assert g.u_num == pytest.approx(0.625)
    assert g.asymptotic_ratio == pytest.approx(1.0)


def test_oscillatory_by_hand():
    # e21 = +1, e32 = -2: R = -0.5, oscillatory convergence -> Fs = 3 on the largest
    # difference with the formal order: 3 * 2 / (2^1 - 1) = 6
    g = grid_study(10.0, 11.0, 9.0, 1.0, 2.0, 4.0, formal_order=1.0)
    assert g.kind == "oscillatory"
    assert not g.converged
    assert g.safety_factor == FS_UNRELIABLE
    assert g.gci == pytest.approx(6.0)
    assert math.isnan(g.extrapolated)
    assert g.observed_order == pytest.approx(1.0)  # ln|e32/e21| / ln 2 = ln 2 / ln 2


def test_divergent_is_not_estimable():
    # e21 = 2, e32 = 1: the differences grow under refinement -> no numerical uncertainty
    g = grid_study(13.0, 11.0, 10.0, 1.0, 2.0, 4.0, formal_order=1.0)
    assert g.kind == "divergent" and not g.converged and not g.estimable
    assert g.observed_order == pytest.approx(-1.0)
    assert math.isnan(g.gci) and math.isnan(g.u_num)
    assert "no numerical uncertainty" in g.note


def test_slow_monotone_is_not_estimable():
    # e21 = 0.9, e32 = 1: p = ln(1/0.9) / ln 2 = 0.15 < P_MIN: the answer may not converge
    g = grid_study(10.0, 10.9, 11.9, 1.0, 2.0, 4.0, formal_order=2.0)
    assert g.kind == "monotone" and not g.estimable and not g.converged
    assert math.isnan(g.u_num)


def test_order_above_the_formal_uses_the_formal_with_factor_3():
    # e21 = 0.01, e32 = 1 -> p = ln 100 / ln 2 = 6.6: order min(p, 1) = 1, Fs = 3
    g = grid_study(1.0, 1.01, 2.01, 1.0, 2.0, 4.0, formal_order=1.0)
    assert g.kind == "monotone" and not g.converged and not g.asymptotic and g.estimable
    assert g.gci == pytest.approx(3.0 * 0.01 / (2.0 - 1.0))


def test_grid_independent_and_undefined():
    g = grid_study(4.0, 4.0, 4.0, 1.0, 2.0, 4.0)
    assert g.converged and 0.0 < g.gci <= 1e-8 and g.u_num == g.gci / 2
    # differences at round-off are grid independence, with a band of round-off size
    g = grid_study(1.0, 1.0 + 4e-15, 1.0 - 3e-15, 1.0, 2.0, 4.0, formal_order=2.0)
    assert g.kind == "grid independent" and g.gci >= 4e-15
    g = grid_study(4.0, math.nan, 4.0, 1.0, 2.0, 4.0)
    assert g.kind == "undefined" and not g.converged and math.isnan(g.u_num)


def test_observed_order_fixed_point_matches_constant_ratio():
    assert observed_order(1.0, 4.0, 2.0, 2.0) == pytest.approx(2.0)
    assert observed_order(1.0, 4.0, 2.0, 2.0 + 1e-9) == pytest.approx(2.0, abs=1e-6)


def test_refinement_helpers():
    assert three_grids(5e-3) == (5e-3, 10e-3, 20e-3)
    # GCI ~ dx^1: halving dx halves it; to reach a quarter, dx / 4
    assert gci_at(2.5e-3, 0.2, 5e-3, 1.0) == pytest.approx(0.1)
    assert resolution_for(0.05, 0.2, 5e-3, 1.0) == pytest.approx(1.25e-3)
    assert resolution_for(0.3, 0.2, 5e-3, 1.0) == 5e-3
    assert cost_factor(2.5e-3, 5e-3, 3.0) == pytest.approx(8.0)


def test_bad_grids_refused():
    with pytest.raises(ValueError):
        grid_study(1, 2, 3, 2.0, 1.0, 4.0)
