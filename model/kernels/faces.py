"""Face fluxes of the stepper: closed and held faces, MUSCL face states (compiled, pure).

:func:`face_of` is what the step kernel calls for every x- and y-face: at order 1 the
cells' own values meet at the face, at order 2 minmod-limited slopes of (h, u, v)
reconstruct them (first order next to a dry cell).  The flux itself is the Riemann
solver's (:func:`model.kernels.riemann.face_flux_c`).

The functions are templates (:mod:`model.kernels.variants`) reading the compile-time
switches as globals: ``HOLD`` (friction is certain, as under mu(I): every face may be
held; otherwise a face is held only where ``mus > 0``, so that the Coulomb kernel with
``mu = 0`` is frictionless), ``GAM`` (shape factors handled: a face where one differs
from 1 takes the Riemann solver's clone with shape factors, ``face_flux_gam``, every other
face the plug-flow clone ``face_flux_c``) and ``ORDER`` (1 or 2).
"""

from __future__ import annotations

import math

from .params import COULOMB, POULIQUEN
from .riemann import face_flux_c  # noqa: F401 - bound in every variant's namespace
from .variants import template

#: Placeholder: every variant binds its own clone of the Riemann solver with shape factors.
face_flux_gam = face_flux_c

#: Templates of this module, by name.
FACES_TEMPLATES: dict = {}

# Placeholders of the compile-time switches (see variants.specialise).
FRIC = COULOMB
HOLD = True
GAM = False
ORDER = 1


@template(FACES_TEMPLATES)
def face(hcL, ucL, vcL, hcR, ucR, vcR, hL, unL, utL, cL, hR, unR, utR, cR, gp, gam_n, gam_t,
         drive, mus, inv_dx, hdry, hthin, p):
    """Flux through a face: (F_h, F_n seen by L, F_n seen by R, F_t, signal speed).

    Closure, rest and hold are judged on the two cells (depth ``hc*``, normal and
    tangential velocity ``uc*``, ``vc*``); the flux is computed from the face states
    (``h*``, ``un*``, ``ut*`` and sound speed ``c*``): the cell values themselves at first
    order, the MUSCL reconstruction at second order, so a resting deposit is held the same
    way by both.  A face between two cells below the dry threshold is closed (they keep
    their mass).  With friction (``mus > 0``), a face between two cells at rest (velocity
    exactly 0; a dry cell is at rest) is held when friction can hold the force across it,
    ``|(h_L - h_R)/dx + n_x tan(theta)| <= mu_s``: no mass, no tangential momentum, only
    each side's own hydrostatic pressure.

    Under the Pouliquen-Forterre law (``FRIC == POULIQUEN``) the friction a layer at rest holds
    depends on its depth, ``mu_start(h)`` (read from the parameters ``p``), and
    decreases with it: the face is held with the smaller of the two cells' values, that of
    the deeper one, so a face is held only where the friction of both cells can hold it
    (never by friction neither side has).  An arrested deposit, in which every face
    between resting cells of unequal depth is held (a face that is not moves mass), stays
    exactly at rest: the step after arrest repeats it.
    """
    if hcL < hdry and hcR < hdry:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    if HOLD or mus > 0.0:
        if ucL == 0.0 and vcL == 0.0 and ucR == 0.0 and vcR == 0.0:
            if hcL == 0.0 and hcR == 0.0:
                return 0.0, 0.0, 0.0, 0.0, 0.0
            hold = mus
            if FRIC == POULIQUEN:
                hold = p.mu3 + p.dmu / (1.0 + max(hcL, hcR) / p.length)
            if abs((hcL - hcR) * inv_dx + drive) <= hold:
                return 0.0, 0.5 * gp * hcL * hcL, 0.5 * gp * hcR * hcR, 0.0, 0.0
    if GAM and (gam_n != 1.0 or gam_t != 1.0) and hcL >= hthin and hcR >= hthin:
        # Shape factors act only where the layer is thick: at a thin front the upwind
        # momentum flux gam h u^2 would hand each newly wetted cell gam times the velocity
        # of the one behind it (a runaway); plug flow (gam = 1) at the tip is also what
        # Hogg & Pritchard (2004) argue the front condition needs.  Every other face takes
        # the plug-flow clone, with no Gamma arithmetic compiled in.
        fh, fn, ft, s = face_flux_gam(hL, unL, utL, cL, hR, unR, utR, cR, gp, gam_n, gam_t)
    else:
        fh, fn, ft, s = face_flux_c(hL, unL, utL, cL, hR, unR, utR, cR, gp, 1.0, 1.0)
    return fh, fn, fn, ft, s


@template(FACES_TEMPLATES)
def minmod(a, b):
    """The smaller of two slopes of one sign, else 0 (odd: minmod(-b, -a) = -minmod(a, b))."""
    if a > 0.0 and b > 0.0:
        return min(a, b)
    if a < 0.0 and b < 0.0:
        return max(a, b)
    return 0.0


@template(FACES_TEMPLATES)
def half_slopes(hm, um, vm, h0, u0, v0, hp, up, vp, hdry):
    """Half of the minmod-limited slopes of (h, u, v) across a cell (MUSCL).

    Zero next to a cell below the dry threshold: the reconstruction is first order at a
    front, which keeps the front sharp and the reconstructed depths non-negative (minmod
    never leaves the range of the neighbours).
    """
    if hm < hdry or h0 < hdry or hp < hdry:
        return 0.0, 0.0, 0.0
    return (0.5 * minmod(h0 - hm, hp - h0), 0.5 * minmod(u0 - um, up - u0),
            0.5 * minmod(v0 - vm, vp - v0))


@template(FACES_TEMPLATES)
def face_of(hm, um, vm, hl, ul, vl, cl, hr, ur, vr, cr, hp, up, vp, gp, gam_n, gam_t, drive,
            mus, inv_dx, hdry, hthin, p):
    """:func:`face` between cells l and r, given in the face's frame (normal, tangential
    velocity, sound speed) with their outer neighbours m and p (read at second order);
    ``p`` holds the scene's floats (:class:`Params`; read by the Pouliquen-Forterre hold
    test only)."""
    if ORDER == 1:
        return face(hl, ul, vl, hr, ur, vr, hl, ul, vl, cl, hr, ur, vr, cr, gp, gam_n, gam_t,
                    drive, mus, inv_dx, hdry, hthin, p)
    dhl, dul, dvl = half_slopes(hm, um, vm, hl, ul, vl, hr, ur, vr, hdry)
    dhr, dur, dvr = half_slopes(hl, ul, vl, hr, ur, vr, hp, up, vp, hdry)
    fl = hl + dhl
    fr = hr - dhr
    return face(hl, ul, vl, hr, ur, vr, fl, ul + dul, vl + dvl, math.sqrt(gp * fl),
                fr, ur - dur, vr - dvr, math.sqrt(gp * fr), gp, gam_n, gam_t, drive, mus,
                inv_dx, hdry, hthin, p)
