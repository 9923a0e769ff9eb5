"""Compile-time specialisation of the kernel templates (model.kernels.variants)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slumplab.model.kernels import stepper as ks
from slumplab.model.kernels.records import Params
from slumplab.model.kernels.variants import specialise, template

_T: dict = {}
ORDER = 1  # placeholder, as in the kernel modules


@template(_T)
def _inner(x):
    if ORDER == 1:
        return x + 1.0
    return x * 2.0


@template(_T)
def _outer(x):
    return _inner(x) + _inner(-x)


def test_each_clone_reads_its_own_switches():
    """Two variants of the same templates, compiled in one process, keep their own switch."""
    one = specialise(_T, {"ORDER": 1}, "t1", jit_options={"_outer": {}})
    two = specialise(_T, {"ORDER": 2}, "t2", jit_options={"_outer": {}})
    assert one._outer(3.0) == (3.0 + 1.0) + (-3.0 + 1.0)
    assert two._outer(3.0) == 3.0 * 2.0 + (-3.0) * 2.0
    assert one._outer.py_func.__name__ != two._outer.py_func.__name__


def test_unknown_switch_is_refused():
    with pytest.raises(ValueError, match="unknown kernel switches"):
        specialise(_T, {"ODER": 1}, "typo")


def test_templates_that_bind_one_name_differently_are_refused():
    g = {"math": np}  # 'math' bound to another object than in this module

    def other(x):
        return math.sqrt(x)

    import types
    clash = types.FunctionType(other.__code__, g, "other")
    with pytest.raises(ValueError, match="'math'"):
        specialise({**_T, "other": clash}, {"ORDER": 1}, "clash")


def test_the_friction_switch_selects_the_law():
    """The relax clones of the two laws differ as the laws do (same inputs); the Coulomb
    clone with mu = 0 (a frictionless scene) leaves the momentum as it is."""
    p = Params(dx=1e-3, gp=9.81, gsin=0.0, tan_slope=0.0, mu=math.tan(math.radians(20.0)),
                  mu2=math.tan(math.radians(35.0)), i0=0.3, d=5e-4, h_dry=0.0, g1=1.0,
                  g2=1.0, g3=1.0, cfl=0.45, h_thin=0.0, out_tol=0.0)
    h, mx, my, dt = 0.01, 0.02, 0.0, 1e-3
    got = {kind: ks.kernel_namespace(kind, False, True, 1).relax(h, mx, my, dt, p)[0]
           for kind in (ks.COULOMB, ks.MU_I)}
    coulomb = mx * (1.0 - dt * p.mu * 9.81 * h / mx)
    assert got[ks.COULOMB] == pytest.approx(coulomb, rel=1e-15)
    assert got[ks.MU_I] < got[ks.COULOMB]  # mu(I) >= mu_s: more friction
    p = p._replace(mu=0.0)
    assert ks.kernel_namespace(ks.COULOMB, False, True, 1).relax(h, mx, my, dt, p) == (mx, my)


def test_the_coulomb_kernel_is_one_variant_with_or_without_shape_factors():
    assert ks.kernel_namespace(ks.COULOMB, False, True, 1) is ks.kernel_namespace(
        ks.COULOMB, True, True, 1)
    assert ks.kernel_namespace(ks.MU_I, False, True, 1) is not ks.kernel_namespace(
        ks.MU_I, True, True, 1)


def test_a_variant_outside_the_set_is_refused():
    with pytest.raises(ValueError, match="no kernel variant"):
        ks.kernel_namespace(7, False, True, 1)
    with pytest.raises(ValueError, match="no kernel variant"):
        ks.kernel_namespace(0, False, True, 1)  # no frictionless kernel: Coulomb, mu = 0
    with pytest.raises(ValueError, match="no kernel variant"):
        ks.kernel_namespace(ks.COULOMB, False, True, 3)
