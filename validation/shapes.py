"""Checked array forms of the geometry that metrics and agreement measures take.

One definition each of a polygon ``(n >= 3, 2)`` of x, y [m] (closed on return) and of pins
``(n, 3)`` of x, y [m] and depth [m] (rows with a non-finite depth dropped), so that
:mod:`validation.metrics`, :mod:`validation.agreement` and :mod:`validation.profiles`
reject the same malformed input with the same message.
"""

from __future__ import annotations

import numpy as np

#: the value of a measure that is not defined for the input (no deposit, no pins)
NAN = float("nan")


def close_polygon(poly: np.ndarray) -> np.ndarray:
    """The polygon with its first vertex repeated at the end, if it is not already.

    Parameters
    ----------
    poly : ndarray, shape (n, 2)
        Vertices x, y [m].

    Returns
    -------
    ndarray, shape (n or n + 1, 2)
    """
    if poly.shape[0] and not np.array_equal(poly[0], poly[-1]):
        poly = np.vstack([poly, poly[:1]])
    return poly


def as_polygon(polygon) -> np.ndarray:
    """A closed polygon of finite vertices, or ``ValueError``.

    Parameters
    ----------
    polygon : array_like, shape (n >= 3, 2)
        Vertices x, y [m].

    Returns
    -------
    ndarray, shape (m, 2)
        The vertices as floats, closed.
    """
    p = np.asarray(polygon, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3:
        raise ValueError(f"a polygon is an (n >= 3, 2) array of x, y [m], got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("polygon contains non-finite coordinates")
    return close_polygon(p)


def as_pins(pins) -> np.ndarray:
    """Pins with finite positions, keeping only those with a finite depth, or ``ValueError``.

    Parameters
    ----------
    pins : array_like, shape (n, 3)
        x, y [m] and depth [m] per pin; a non-finite depth is a pin not read.

    Returns
    -------
    ndarray, shape (k, 3)
    """
    a = np.asarray(pins, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"pins are an (n, 3) array of x, y [m], depth [m], got shape {a.shape}")
    if not np.all(np.isfinite(a[:, :2])):
        raise ValueError("pin positions must be finite")
    return a[np.isfinite(a[:, 2])]
