"""Edge definitions of a model deposit, and the grid convergence of x_d under each.

A model deposit ends in a film that thins without limit, so where its "edge" lies is a
choice.  Five definitions are studied, each located inside the edge cell from the
reconstructed depth (:func:`validation.metrics.field_metrics`):

* ``one_grain``: the contour ``h = d`` (where a lab observer sees the last grains);
* ``three_grains``: ``h = 3 d``;
* ``1mm``: ``h = 1 mm``, the default (:func:`validation.metrics.default_edge_threshold`):
  the outermost contour the paper draws for its model deposits (Fig. 16);
* ``h0/100``: ``h = 10^-2 h0``, a fraction of the release height;
* ``volume_99``: the smallest contour enclosing 99 % of the material
  (:func:`volume_edge_threshold`).

:func:`edge_study` runs the three-grid study of :mod:`validation.uncertainty.gci` on ``x_d`` for every
definition; every validation case of ``slumplab validate --uncertainty numerical|full``
carries it (``edge_study`` in results.json), and ``python -m slumplab.validation.studies.edges
[--order N] DX ...`` prints x_d of the paper's release under each definition at each cell
size.  What converges on fine ladders: see :data:`FINDING` (its figures are in
docs/performance.md, "The deposit edge").
"""

from __future__ import annotations

import math

import numpy as np

from slumplab.validation.uncertainty import gci as gcimod
from slumplab.validation.metrics import default_edge_threshold, edge_sensitivity

#: Volume fraction enclosed by the volume-defined edge.
VOLUME_FRACTION = 0.99


def volume_edge_threshold(h, fraction: float = VOLUME_FRACTION) -> float:
    """The depth of the smallest contour enclosing ``fraction`` of the volume [m].

    Parameters
    ----------
    h : array_like
        Depth field [m] (uniform cells, so volume is proportional to the sum of depths).
    fraction : float
        In (0, 1].

    Returns
    -------
    float
        [m]; NaN for an empty field.
    """
    if not 0 < fraction <= 1:
        raise ValueError(f"fraction must lie in (0, 1], got {fraction}")
    d = np.sort(np.asarray(h, dtype=float).ravel())[::-1]
    d = d[d > 0]
    if d.size == 0:
        return math.nan
    cum = np.cumsum(d)
    k = int(np.searchsorted(cum, fraction * cum[-1] * (1 - 1e-12)))
    return float(d[min(k, d.size - 1)])


#: The edge definitions: name -> depth of the contour [m] from (grain diameter [m], release
#: height [m], depth field [m]).
DEFINITIONS = {
    "one_grain": lambda d, h0, h: d,
    "three_grains": lambda d, h0, h: 3.0 * d,
    "1mm": lambda d, h0, h: default_edge_threshold(d),
    "h0/100": lambda d, h0, h: 1e-2 * h0,
    "volume_99": lambda d, h0, h: volume_edge_threshold(h),
}


def edge_x_d(rec, grain_diameter: float, h0: float = math.nan) -> dict:
    """x_d of one run under each edge definition of :data:`DEFINITIONS` [m].

    Parameters
    ----------
    rec : RunRecord or None
    grain_diameter : float
        [m]
    h0 : float
        Release height [m] (NaN: the ``h0/100`` edge is NaN).
    """
    out = {name: math.nan for name in DEFINITIONS}
    if rec is None or rec.status == "failed":
        return out
    depths = {name: depth(grain_diameter, h0, rec.h) for name, depth in DEFINITIONS.items()}
    ok = [n for n, t in depths.items() if math.isfinite(t) and t > 0]
    for name, m in zip(ok, edge_sensitivity(rec.h, rec.x, rec.y, [depths[n] for n in ok])):
        out[name] = float(m.x_d)
    return out


def edge_study(recs, dx: float, grain_diameter: float, h0: float = math.nan, *,
               formal_order: float = 1.0, coverage: float = 2.0) -> dict:
    """The grid study of x_d under each edge definition.

    Parameters
    ----------
    recs : sequence of RunRecord
        The runs at dx, 2 dx, 4 dx (fine to coarse).
    dx : float
        The finest cell size [m].
    grain_diameter, h0 : float
        [m]
    formal_order, coverage : float
        As for :func:`validation.uncertainty.gci.grid_study`.

    Returns
    -------
    dict
        ``{definition: GridStudy.as_dict()}``.
    """
    vals = [edge_x_d(r, grain_diameter, h0) for r in recs]
    h = gcimod.three_grids(dx)
    return {name: gcimod.grid_study(*(v[name] for v in vals), *h, formal_order=formal_order,
                                    coverage=coverage).as_dict()
            for name in DEFINITIONS}


FINDING = """\
x_d under each edge definition, on ladders of fine grids of eight releases of both laws
(tools/converged_refs.py, tools/refs_table.py; the figures, with their commands, are in
docs/performance.md, "The deposit edge").

The one-grain and the 99 %-volume edges keep moving down slope with every halving at
either order: the model's deposit ends in a film that thins without limit (nothing in the
Coulomb or mu(I) law stops a layer a few grains thick), and every finer grid resolves more
of it.  At order 2 the 1 mm edge converges in every case, so it is the default; the
one-grain runout is still reported beside it, as it is.  The Pouliquen-Forterre law, whose
friction grows as a layer thins, does not change this on the paper's slopes, all below its
delta_1 (`slumplab study runout-convergence`, :mod:`validation.studies.runout`)."""


def main(argv=None) -> int:
    """Print x_d of the paper's release (0.5 kg, 10 deg, Coulomb 30 deg) under each edge
    definition at each cell size given (default 5mm 2.5mm), at ``--order`` (default 2)."""
    import argparse

    from slumplab.model import paper
    from slumplab.model import Coulomb, cylinder_height, paper_scene, simulate

    from slumplab.validation.cases import Resolution, parse_resolution

    ap = argparse.ArgumentParser(prog="python -m slumplab.validation.studies.edges",
                                 description=main.__doc__)
    ap.add_argument("dx", nargs="*", default=["5mm", "2.5mm"])
    ap.add_argument("--order", type=int, choices=(1, 2), default=2)
    args = ap.parse_args(argv)
    h0 = cylinder_height(0.5, paper.BULK_DENSITY, paper.R0)
    print("dx [mm]  " + "  ".join(f"{n:>12s}" for n in DEFINITIONS) + "   (x_d [cm])")
    for text in args.dx:
        dx = parse_resolution(text).dx
        nx, ny = Resolution("", dx).grid
        sc = paper_scene(h0, math.radians(10), Coulomb(math.radians(30)), r0=paper.R0,
                         grain_diameter=paper.GRAIN_DIAMETER, dx=dx, nx=nx, ny=ny,
                         order=args.order)
        v = edge_x_d(simulate(sc), paper.GRAIN_DIAMETER, h0)
        print(f"{dx * 1e3:7.3f}  " + "  ".join(f"{v[n] * 100:12.2f}" for n in DEFINITIONS))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = ["VOLUME_FRACTION", "DEFINITIONS", "FINDING", "volume_edge_threshold", "edge_x_d",
           "edge_study"]
