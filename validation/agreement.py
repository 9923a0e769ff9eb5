"""Agreement between two deposit outlines: intersection over union and Hausdorff distance.

Both take polygons ``(n, 2)`` in metres in the frame of :mod:`validation.metrics` (origin on
the release axis, ``x`` down-slope, ``y`` across).
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict

import numpy as np
import shapely

from .shapes import NAN, as_polygon

#: Arrays of at least this many points have what is built from them kept (:func:`_kept`).
KEEP_FROM_POINTS = 1000

#: How many built geometries are kept, the least recently used dropped first.
KEEP_AT_MOST = 8

_kept_lock = threading.Lock()
_kept_items: OrderedDict = OrderedDict()


def _kept(kind: str, arr: np.ndarray, build, *extra):
    """``build()`` for a large array, kept by the array's content (and ``extra``).

    A validation compares one measured outline of many vertices with the model outline of
    every case: the measured side (its polygon and validity check, its tree of edges, its
    points, its samples) is then built once, not once per case.  Geometry is immutable, so
    a kept value is shared as it is; small arrays are built every time.
    """
    if arr.shape[0] < KEEP_FROM_POINTS:
        return build()
    key = (kind, arr.shape, hashlib.blake2b(np.ascontiguousarray(arr).tobytes(),
                                            digest_size=16).digest(), *extra)
    with _kept_lock:
        if key in _kept_items:
            _kept_items.move_to_end(key)
            return _kept_items[key]
    value = build()
    with _kept_lock:
        _kept_items[key] = value
        while len(_kept_items) > KEEP_AT_MOST:
            _kept_items.popitem(last=False)
    return value


def _polygon(p: np.ndarray):
    """A closed (n, 2) array as a shapely (multi)polygon, made valid if it is not.

    GEOS's ``make_valid`` (the "linework" method) keeps every area the outline encloses an
    odd number of times: the even-odd rule, for an outline that touches or crosses itself.
    Of its result only the polygons count (collapsed parts have no area).
    """
    if p.shape[0] < 4:  # three vertices, already closed: a segment, no area
        return shapely.MultiPolygon()
    return _kept("polygon", p, lambda: _valid_polygon(p))


def _valid_polygon(p: np.ndarray):
    g = shapely.polygons(p)
    if shapely.is_valid(g):
        return g
    parts = shapely.get_parts(shapely.make_valid(g))
    parts = shapely.get_parts(parts[np.isin(shapely.get_type_id(parts), (3, 6))])
    return shapely.multipolygons(parts)


def polygon_iou(a, b, max_strip: float | None = None) -> float:
    """Area intersection over union of two polygons [-].

    The areas come from GEOS's polygon overlay (through shapely): the intersection's area
    and ``area(a) + area(b) - area(a & b)`` for the union, exact to round-off for any two
    simple polygons (convex or not, either orientation), in about ``n log n`` for ``n``
    vertices.  A polygon that is not valid (its outline touches or crosses itself, or it
    has no area) is first made valid with ``shapely.make_valid``, which defines its inside
    by the even-odd rule; a valid polygon is used as given.

    Parameters
    ----------
    a, b : array_like
        Polygons (n, 2) of x, y [m], closed or not.
    max_strip : float, optional
        Ignored [m].  The former scan-line integration capped its strips at this height; the
        overlay has no strips, and the argument stays so that callers keep working.

    Returns
    -------
    float
        IoU in [0, 1]; 1 for identical outlines, 0 for disjoint ones or ones that only
        touch; NaN when the union has no area.
    """
    del max_strip  # kept for the callers; see above
    ga = _polygon(as_polygon(a))
    gb = _polygon(as_polygon(b))
    area_a, area_b = float(shapely.area(ga)), float(shapely.area(gb))
    area_i = float(shapely.area(shapely.intersection(ga, gb)))
    area_u = area_a + area_b - area_i
    if not area_u > 0:
        return NAN
    return min(1.0, max(0.0, area_i / area_u))


def _samples(p: np.ndarray, spacing: float) -> np.ndarray:
    """Points on a closed polyline, at most ``spacing`` apart along it [m].

    Where vertices are farther apart than ``spacing``, points are added along the edge;
    where they are closer, only the first and the last vertex of each ``spacing`` of arc
    length are kept (the arc between two kept vertices is then shorter than ``spacing``).
    Every point of the polyline is thus within ``spacing / 2`` of a sample, along it and
    so in the plane, and every sample lies on the polyline (no chord is ever sampled).
    """
    seg = np.diff(p, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    arc = np.concatenate([[0.0], np.cumsum(length)])
    bucket = np.floor(arc / spacing)
    keep = np.ones(p.shape[0], bool)
    keep[1:-1] = (bucket[1:-1] != bucket[:-2]) | (bucket[1:-1] != bucket[2:])
    kept = np.flatnonzero(keep)
    q = p[kept]
    step = np.diff(q, axis=0)
    # only a real edge (consecutive vertices) is subdivided; a shortcut is sampled at its ends
    edge = np.diff(kept) == 1
    n = np.where(edge, np.maximum(1, np.ceil(length[kept[:-1]] / spacing)), 1).astype(np.int64)
    k = np.repeat(np.arange(step.shape[0]), n)
    t = (np.arange(k.size) - np.repeat(np.cumsum(n) - n, n)) / n[k]
    return np.vstack([q[k] + step[k] * t[:, None], q[-1:]])


def distance_to_outline(pts: np.ndarray, poly: np.ndarray, points=None) -> np.ndarray:
    """Distance of each point to the closest edge of a closed polygon [m].

    An STRtree (GEOS, through shapely) over the polygon's edges gives each point its
    nearest edge and the exact point-to-segment distance, in about ``log n`` per point for
    ``n`` edges when the nearest edge is much closer than most others (the cost grows
    towards ``n`` per point for a point about equally far from all of them, such as the
    centre of a circle).

    Parameters
    ----------
    pts : numpy.ndarray
        Points (m, 2) of x, y [m].
    poly : numpy.ndarray
        Closed polygon (n, 2) of x, y [m] (first vertex repeated last), n >= 2.
    points : numpy.ndarray of shapely.Point, optional
        ``shapely.points(pts)``, where the caller measures the same points against many
        outlines (a calibration, against the model's at every evaluation) and builds them
        once.

    Returns
    -------
    numpy.ndarray
        Distances (m,) [m].
    """
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    poly = np.asarray(poly, dtype=float)
    out = np.full(pts.shape[0], np.inf)
    if pts.shape[0] == 0:
        return out
    if points is None:
        points = _kept("points", pts, lambda: shapely.points(pts))
    elif len(points) != pts.shape[0]:
        raise ValueError(f"{len(points)} shapely points for {pts.shape[0]} points")
    tree = _kept("edges", poly, lambda: shapely.STRtree(
        shapely.linestrings(np.stack([poly[:-1], poly[1:]], axis=1))))
    (i, _), d = tree.query_nearest(points, return_distance=True, all_matches=False)
    out[i] = d
    return out


def hausdorff(a, b, spacing: float | None = None) -> float:
    """Symmetric Hausdorff distance between two polygon boundaries [m].

    Each boundary is sampled at points at most ``spacing`` apart along it (added along
    edges longer than that, a subset of the vertices where they are closer; see
    :func:`_samples`) and each sample's exact distance to the other boundary is taken
    from an STRtree of that boundary's edges (:func:`distance_to_outline`).  That
    distance is 1-Lipschitz along a boundary and every boundary point is within
    ``spacing / 2`` of a sample, so the result lies in ``[H - spacing / 2, H]`` for the
    exact distance ``H``; it is ``H`` itself (to round-off) when ``H`` is attained at
    a sample, e.g. at a vertex of a polygon whose edges are all longer than ``spacing``.

    ``shapely.hausdorff_distance`` is not used: GEOS computes it by measuring every
    (densified) point of one geometry against every edge of the other, a cost of
    ``n_a n_b`` that grows with its densification on top.

    Parameters
    ----------
    a, b : array_like
        Polygons (n, 2) of x, y [m].
    spacing : float, optional
        Densification step [m]; default 1/2000 of the larger perimeter length
        (so the error is below 1/4000 of it).

    Returns
    -------
    float
        ``max(sup_{p in da} d(p, db), sup_{q in db} d(q, da))`` [m].
    """
    pa = as_polygon(a)
    pb = as_polygon(b)
    if spacing is None:
        per = max(float(np.sum(np.hypot(*np.diff(p, axis=0).T))) for p in (pa, pb))
        spacing = per / 2000.0
    if not spacing > 0:
        raise ValueError("spacing must be positive")
    sa = _kept("samples", pa, lambda: _samples(pa, spacing), float(spacing))
    sb = _kept("samples", pb, lambda: _samples(pb, spacing), float(spacing))
    da = distance_to_outline(sa, pb).max()
    db = distance_to_outline(sb, pa).max()
    return float(max(da, db))


__all__ = ["polygon_iou", "hausdorff", "distance_to_outline"]
