"""The perimeter self-intersection test against a brute-force reference in exact integers.

The test names one crossing (the first GEOS finds), not all of them: it must find one exactly
when the reference finds any, and the pair it names must be one of the reference's.
"""

from __future__ import annotations

import numpy as np
import pytest

from slumplab.labdata.geometry import find_self_intersection, polygon_self_intersections


def _reference(x, y):
    """All pairs of non-adjacent edges that touch or cross, plus adjacent fold-backs (O(n^2),
    Python integers: exact)."""
    pts = [(int(a), int(b)) for a, b in zip(x, y)]
    keep = [0] + [i for i in range(1, len(pts)) if pts[i] != pts[i - 1]]
    p = [pts[i] for i in keep]
    n = len(p) - 1

    def orient(a, b, c):
        v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        return (v > 0) - (v < 0)

    def on(a, b, c):
        return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])

    hits = set()
    for i in range(n):
        j = (i + 1) % n
        u = (p[i + 1][0] - p[i][0], p[i + 1][1] - p[i][1])
        v = (p[j + 1][0] - p[j][0], p[j + 1][1] - p[j][1])
        if u[0] * v[1] - u[1] * v[0] == 0 and u[0] * v[0] + u[1] * v[1] < 0:
            hits.add((keep[i], keep[j]))
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            a, b, c, d = p[i], p[i + 1], p[j], p[j + 1]
            o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
            if (o1 != o2 and o3 != o4 and o1 * o2 <= 0 and o3 * o4 <= 0) or \
                    (o1 == 0 and on(a, b, c)) or (o2 == 0 and on(a, b, d)) or \
                    (o3 == 0 and on(c, d, a)) or (o4 == 0 and on(c, d, b)):
                hits.add((keep[i], keep[j]))
    return sorted(hits)


@pytest.mark.parametrize("seed", range(40))
def test_same_pairs_as_the_brute_force_reference(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 40))
    span = int(rng.choice([3, 10, 1000]))      # small spans: many touching and collinear cases
    x = rng.integers(-span, span + 1, n).astype(float)
    y = rng.integers(-span, span + 1, n).astype(float)
    x, y = np.append(x, x[0]), np.append(y, y[0])
    _agrees(x, y)


def _agrees(x, y):
    """One pair of the reference's, exactly when it has any, meeting at the reported point."""
    ref = _reference(x, y)
    got = polygon_self_intersections(x, y)
    assert (got == []) == (ref == [])
    assert {tuple(sorted(pair)) for pair in got} <= {tuple(sorted(pair)) for pair in ref}
    c = find_self_intersection(x, y)
    assert (c is None) == (ref == [])
    if c is not None:
        px, py = c.point
        for a, b in c.edges:   # the point lies on both edges (round-off of the crossing)
            ax, ay, bx, by = x[a], y[a], x[b], y[b]
            t = np.clip(((px - ax) * (bx - ax) + (py - ay) * (by - ay))
                        / ((bx - ax) ** 2 + (by - ay) ** 2), 0.0, 1.0)
            assert np.hypot(ax + t * (bx - ax) - px, ay + t * (by - ay) - py) < 1e-9
            assert (x[a], y[a]) != (x[b], y[b])  # end is the next distinct vertex


def test_simple_polygon_at_any_scale():
    th = np.linspace(0, 2 * np.pi, 500, endpoint=False)
    x, y = np.cos(th), np.sin(th)
    for scale in (1e-300, 1.0, 1e300):          # no overflow in the cross products
        assert polygon_self_intersections(np.append(x, x[0]) * scale,
                                          np.append(y, y[0]) * scale) == []


def test_long_edges_and_dense_vertices_together():
    # a thin comb: many short teeth and two long edges that every cell sees
    xs = [0.0]
    ys = [0.0]
    for k in range(200):
        xs += [4 * k + 1, 4 * k + 2, 4 * k + 3]
        ys += [0.0, 4.0, 0.0]
    xs += [800.0, 800.0, 0.0, 0.0]
    ys += [0.0, -20.0, -20.0, 0.0]
    x, y = np.array(xs), np.array(ys)
    assert polygon_self_intersections(x, y) == []
    y2 = y.copy()
    y2[-2] = 2.0                                  # the closing edge now cuts the first tooth
    assert _reference(x, y2) != []
    _agrees(x, y2)
