"""Polygon geometry of perimeter tables: does a closed polygon touch or cross itself, and where.

The test is GEOS's, through shapely: a ring is simple when no two of its edges meet except
adjacent ones at their shared vertex (``LinearRing.is_simple``, robust predicates).  GEOS
nodes the ring with monotone chains in a spatial index, so a perimeter that is a curve
(a deposit outline, however fine, or a comb of long thin teeth) costs about ``n log n`` for
``n`` edges; the cost grows towards ``n^2`` only when many long edges have overlapping
bounding boxes (a star of long spikes reaching close to its centre).  When the ring is not
simple, GEOS's validity check of the polygon (``shapely.is_valid_reason``) names one point
where it touches or crosses itself, and the edges through that point are found with a
spatial index: one crossing is reported, found in the same bounded time, never the list of
all of them (which for a scribble can hold ``n^2`` pairs).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
import shapely

#: Edges within this distance of the reported point (relative to the largest coordinate,
#: after scaling it into [0.5, 1)) are the candidates tested for touching, tried in turn;
#: GEOS computes a crossing point to within a few units of round-off of the exact one.
_NEAR = (1e-13, 1e-10, 1e-7)
#: At most this many candidate edges (closest first) are tested pairwise at one point.
_MAX_CANDIDATES = 64

_LOCATION = re.compile(r"\[\s*(\S+)\s+(\S+)\s*\]")


@dataclass(frozen=True)
class Crossing:
    """Where a closed polygon touches or crosses itself.

    Attributes
    ----------
    edges : tuple of (int, int) pairs, or None
        The two edges that meet, each as the indices ``(start, end)`` of its vertices in the
        arrays given to :func:`find_self_intersection` (``end`` is the next vertex that
        differs from ``start``); the first edge starts before the second.  None in the
        unexpected case that no pair of edges at ``point`` could be confirmed.
    point : tuple of float
        A point where they meet [the unit of the vertices].
    """

    edges: tuple[tuple[int, int], tuple[int, int]] | None
    point: tuple[float, float]


def _prepared(x, y):
    """Vertices without consecutive repeats, scaled by a power of two; their indices."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    keep = np.ones(len(x), bool)
    keep[1:] = (np.diff(x) != 0) | (np.diff(y) != 0)  # repeated vertices are not crossings
    idx = np.flatnonzero(keep)
    x, y = x[idx], y[idx]
    scale = 1.0
    big = float(max(np.abs(x).max(), np.abs(y).max())) if len(x) else 0.0
    if big > 0:  # a power of two: exact, and no product in a predicate can overflow
        scale = math.ldexp(1.0, -math.frexp(big)[1])
    return np.column_stack([x * scale, y * scale]), idx, scale


def _meet(segs, i: int, j: int, n: int) -> bool:
    """Whether edges ``i < j`` of a ring of ``n`` edges meet other than at a shared vertex."""
    adjacent = j == i + 1 or (i == 0 and j == n - 1)
    if not adjacent:
        return bool(shapely.intersects(segs[i], segs[j]))
    # adjacent edges share a vertex; they meet when they also share a piece (a fold-back)
    return bool(shapely.relate_pattern(segs[i], segs[j], "1********"))


def find_self_intersection(x: np.ndarray, y: np.ndarray) -> Crossing | None:
    """One place where a closed polygon touches or crosses itself, or None if it is simple.

    Parameters
    ----------
    x, y : numpy.ndarray
        Vertices [any length unit, the same for both], first == last (closed), finite.

    Returns
    -------
    Crossing or None
        None for a simple polygon (and for fewer than three edges once consecutive repeated
        vertices are dropped).  Two non-adjacent edges that touch or cross, or two adjacent
        edges that fold back onto each other, make the polygon not simple.
    """
    pts, idx, scale = _prepared(x, y)
    n = len(pts) - 1  # number of edges
    if n < 3:
        return None
    ring = shapely.linearrings(pts)
    if shapely.is_simple(ring):
        return None
    reason = shapely.is_valid_reason(shapely.polygons(ring))
    found = _LOCATION.search(reason or "")
    if found is None:  # not expected: GEOS locates every invalid ring; report the start
        return Crossing(None, (float(x[0]), float(y[0])))
    px, py = float(found.group(1)), float(found.group(2))
    segs = shapely.linestrings(np.stack([pts[:-1], pts[1:]], axis=1))
    tree = shapely.STRtree(segs)
    here = shapely.points(px, py)
    edges = None
    for near in _NEAR:
        cand = tree.query(here, predicate="dwithin", distance=near)
        if len(cand) < 2:
            continue
        cand = cand[np.argsort(shapely.distance(segs[cand], here), kind="stable")]
        cand = np.sort(cand[:_MAX_CANDIDATES])
        pair = next(((int(i), int(j)) for a, i in enumerate(cand) for j in cand[a + 1:]
                     if _meet(segs, int(i), int(j), n)), None)
        if pair is not None:
            i, j = pair
            edges = ((int(idx[i]), int(idx[i + 1])), (int(idx[j]), int(idx[j + 1])))
            break
    return Crossing(edges, (px / scale, py / scale))


def polygon_self_intersections(x: np.ndarray, y: np.ndarray) -> list[tuple[int, int]]:
    """Edges of a closed polygon that touch or cross: one pair, or none if it is simple.

    Parameters
    ----------
    x, y : numpy.ndarray
        Vertices [any length unit, the same for both], first == last (closed).

    Returns
    -------
    list of (int, int)
        Empty for a simple polygon; otherwise the one pair of :func:`find_self_intersection`
        as edge indices (edge ``k`` starts at vertex ``k``), smaller first, or ``(-1, -1)``
        where the edges could not be named.  Adjacent edges that fold back onto each other
        count as touching.
    """
    c = find_self_intersection(x, y)
    if c is None:
        return []
    if c.edges is None:
        return [(-1, -1)]
    return [(c.edges[0][0], c.edges[1][0])]


__all__ = ["Crossing", "find_self_intersection", "polygon_self_intersections"]
