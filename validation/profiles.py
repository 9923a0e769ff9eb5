"""Down-slope profiles of a deposit: the centre line of a model field or of lab pins, and
the steepness of its front (Sec. IV.C, Fig. 15: "a steeply curved front").

Same conventions as :mod:`validation.metrics`: metres, origin on the release axis, ``x``
down-slope.
"""

from __future__ import annotations

import math

import numpy as np

from .shapes import NAN, as_pins
from .numerics import downward_crossing


__all__ = ["centreline_profile", "pin_centreline", "front_steepness"]


def centreline_profile(h, x, y) -> tuple[np.ndarray, np.ndarray]:
    """The down-slope depth profile on the release axis ``y = 0``.

    Parameters
    ----------
    h : array_like
        Depth field [m], shape ``(nx, ny)``.
    x, y : array_like
        Cell-centre coordinates relative to the release axis [m].

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``x`` [m] and the depth [m] of the column nearest ``y = 0``; where the axis lies on
        a cell face (two columns equally near), the mean of the two.
    """
    h = np.asarray(h, float)
    y = np.asarray(y, float)
    d = np.abs(y)
    near = np.flatnonzero(np.isclose(d, d.min(), rtol=0.0, atol=1e-9 * max(1.0, d.max())))
    return np.asarray(x, float), h[:, near].mean(axis=1)


def pin_centreline(pins, half_width: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """The pins on the release axis (``|y| <= half_width``), sorted by ``x``: (x [m], depth [m])."""
    p = as_pins(pins)
    p = p[np.abs(p[:, 1]) <= half_width]
    p = p[np.argsort(p[:, 0], kind="stable")]
    return p[:, 0], p[:, 2]


def front_steepness(x, h) -> float:
    """Mean depth gradient across the down-slope front of a profile [-].

    The front is the stretch between the last downward crossings of ``0.5 h_max`` and
    ``0.1 h_max`` (linear interpolation), ``h_max`` the largest depth of the profile; the
    steepness is ``0.4 h_max / (x_0.1 - x_0.5)``.  A blunt, steeply curved snout gives a large
    value, a thin tapering front a small one.

    Parameters
    ----------
    x : array_like
        Increasing positions [m].
    h : array_like
        Depths [m].

    Returns
    -------
    float
        The steepness [m/m]; NaN if the profile has no depth or does not come down.
    """
    h = np.asarray(h, float)
    if h.size < 2 or not np.nanmax(h) > 0:
        return NAN
    hm = float(np.nanmax(h))
    x50 = downward_crossing(x, h, 0.5 * hm)
    x10 = downward_crossing(x, h, 0.1 * hm)
    if not (math.isfinite(x50) and math.isfinite(x10) and x10 > x50):
        return NAN
    return 0.4 * hm / (x10 - x50)

