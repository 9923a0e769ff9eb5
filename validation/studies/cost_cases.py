"""The cases and scheme options of the accuracy-against-cost study.

* exact-solution cases (:class:`ExactCase`: 1D dam breaks of Ritter and of Mangeney et al.
  2000, a full-width :class:`model.Box` with ``ny = 1``);
* the paper's releases (:class:`DepositCase`: 2 m x 1.2 m plane, release 0.5 m from the
  up-slope edge, run to arrest);
* every (scheme, order) the solver offers (:func:`scheme_options`), and :func:`timed_run`.

The study itself is :mod:`validation.studies.cost`.  Lengths are metres, times seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slumplab.model import paper
from slumplab.model import Box, Coulomb, Frictionless, MuI, Scene, cylinder_height, paper_scene, \
    simulate
from slumplab.model import scene as model_scene

from slumplab.validation.tiers.analytic import mangeney, mangeney_depth_contour, mangeney_front
from ..metrics import default_edge_threshold, field_metrics
from ..numerics import downward_crossing

#: Metrics of the exact-solution cases and of the paper's releases.
EXACT_METRICS = ("l1_depth", "front")
DEPOSIT_METRICS = ("x_d", "x_up", "y_inf", "aspect_ratio", "h_inf")
METRICS = EXACT_METRICS + DEPOSIT_METRICS


# --------------------------------------------------------------------------- scheme options
def scheme_options() -> list[tuple[str, int]]:
    """Every (scheme, order) the solver offers now: ``SCHEMES x ORDERS``."""
    return [(s, o) for s in model_scene.SCHEMES for o in model_scene.ORDERS]


def scheme_label(scheme: str, order: int) -> str:
    """``("hllc", 1)`` -> ``"hllc-o1"``."""
    return f"{scheme}-o{order}"


def parse_scheme_label(label: str) -> tuple[str, int]:
    """``"hllc-o1"`` (or ``"hllc"``, order 1) -> ``("hllc", 1)``; ValueError if not offered."""
    text = label.strip().lower()
    if "-o" in text:
        s, _, o = text.rpartition("-o")
        try:
            order = int(o)
        except ValueError:
            raise ValueError(f"scheme option {label!r}: give e.g. 'hllc-o1'") from None
    else:
        s, order = text, 1
    if (s, order) not in scheme_options():
        offered = ", ".join(scheme_label(*so) for so in scheme_options())
        raise ValueError(f"scheme option {label!r} is not offered (offered: {offered})")
    return s, order


# --------------------------------------------------------------------------- cases
@dataclass(frozen=True)
class ExactCase:
    """A 1D dam break with an exact answer (Ritter: ``theta = delta = 0``; else Mangeney 2000).

    Attributes
    ----------
    name : str
    h0, x_dam, length, t : float
        Reservoir depth [m], dam position [m], domain length [m], final time [s].
    theta, delta : float
        Slope and Coulomb friction angle [rad].
    """

    name: str
    h0: float
    x_dam: float
    length: float
    t: float
    theta: float = 0.0
    delta: float = 0.0
    kind = "exact"
    metrics = EXACT_METRICS

    def describe(self) -> str:
        if self.theta == 0 and self.delta == 0:
            return (f"Ritter dam break, h0 = {self.h0 * 100:g} cm, t = {self.t:g} s, "
                    f"{self.length:g} m (1D)")
        return (f"Mangeney et al. 2000 dam break, h0 = {self.h0 * 100:g} cm, theta = "
                f"{math.degrees(self.theta):g} deg, delta = {math.degrees(self.delta):g} deg, "
                f"t = {self.t:g} s, {self.length:g} m (1D)")

    def scene(self, dx: float, scheme: str, order: int) -> Scene:
        friction = Frictionless() if self.delta == 0 else Coulomb(self.delta)
        nx = int(round(self.length / dx))
        return Scene(dx=dx, nx=nx, ny=1, slope=self.theta, friction=friction,
                     releases=(Box(0.0, self.x_dam, 0.0, dx, self.h0),), t_max=self.t,
                     stop_on_arrest=False, scheme=scheme, order=order, plane="bounded")

    def measure(self, res) -> tuple[dict, dict]:
        """(values, errors) of a finished run: errors are exact here; values are the raw ones."""
        sc = res.scene
        dx = sc.dx
        xc = (np.arange(sc.nx) + 0.5) * dx
        he, _ = mangeney(xc, res.time, self.h0, self.x_dam, self.theta, self.delta)
        c0 = math.sqrt(paper.G * math.cos(self.theta) * self.h0)
        h = res.h[:, 0]
        l1 = float(np.abs(h - he).sum() * dx / (self.h0 * 3.0 * c0 * res.time))
        level = 0.01 * self.h0
        exact = float(mangeney_depth_contour(level, res.time, self.h0, self.x_dam, self.theta,
                                             self.delta))
        travel = float(mangeney_front(res.time, self.h0, self.x_dam, self.theta, self.delta)) \
            - self.x_dam
        num = downward_crossing(xc, h, level)
        front = abs(num - exact) / travel
        return ({"l1_depth": l1, "front": num}, {"l1_depth": l1, "front": front})


@dataclass(frozen=True)
class DepositCase:
    """One of the paper's releases on the 2 m x 1.2 m plane, run to arrest.

    Attributes
    ----------
    name : str
    mass : float
        Released mass [kg] (h0 = M / (rho_bulk pi r0^2), rho_bulk = 1400 kg m^-3, r0 = 5 cm).
    slope_deg : float
        Plane inclination [deg].
    friction : str
        ``"coulomb"`` (delta = 30 deg) or ``"mui"`` (delta_s = 24 deg, delta_2 = 30 deg).
    """

    name: str
    mass: float
    slope_deg: float
    friction: str
    grain_diameter: float = 100e-6
    kind = "deposit"
    metrics = DEPOSIT_METRICS

    def describe(self) -> str:
        fr = "Coulomb 30 deg" if self.friction == "coulomb" else "mu(I) 24/30 deg"
        return (f"paper release M = {self.mass:g} kg, theta = {self.slope_deg:g} deg, {fr}, "
                f"2 m x 1.2 m plane")

    def friction_law(self):
        if self.friction == "coulomb":
            return Coulomb(math.radians(30.0))
        return MuI(math.radians(24.0), math.radians(30.0))

    def scene(self, dx: float, scheme: str, order: int) -> Scene:
        h0 = cylinder_height(self.mass, paper.BULK_DENSITY, paper.R0)
        nx, ny = int(round(paper.PLANE_LENGTH / dx)), int(round(paper.PLANE_WIDTH / dx))
        # run to arrest even where a large release reaches the plate's edge (edge contact
        # and lost mass are reported per row; the deposit is then that of the open plate)
        return paper_scene(h0, math.radians(self.slope_deg), self.friction_law(), r0=paper.R0,
                           grain_diameter=self.grain_diameter, dx=dx, nx=nx, ny=ny,
                           scheme=scheme, order=order, stop_on_outflow=False)

    def measure(self, res) -> tuple[dict, None]:
        m = field_metrics(res.h, res.x, res.y, default_edge_threshold(self.grain_diameter))
        return ({k: getattr(m, k) for k in DEPOSIT_METRICS}, None)


RITTER = ExactCase("ritter", h0=0.1, x_dam=0.5, length=1.2, t=0.3)
MANGENEY = ExactCase("mangeney", h0=0.1, x_dam=0.6, length=1.8, t=0.4,
                     theta=math.radians(30.0), delta=math.radians(20.0))


def paper_cases() -> list[DepositCase]:
    """M = 0.5 and 2.5 kg at 0, 10, 15 deg, Coulomb 30 and mu(I) 24/30: 12 cases."""
    out = []
    for fr in ("coulomb", "mui"):
        for M in (0.5, 2.5):
            for th in (0.0, 10.0, 15.0):
                tag = "C30" if fr == "coulomb" else "muI24-30"
                out.append(DepositCase(f"M{M:g}-th{th:g}-{tag}", M, th, fr))
    return out


def all_cases() -> dict:
    """Every case of the study by name."""
    cases = {c.name: c for c in (RITTER, MANGENEY)}
    cases.update({c.name: c for c in paper_cases()})
    return cases


def select_cases(spec: str | None) -> list:
    """Cases from a comma-separated list of names or groups (``exact``, ``paper``, ``all``).

    Names may use ``*`` as a wildcard (``M0.5-*``).  Raises ValueError for an unknown name.
    """
    import fnmatch

    cases = all_cases()
    if not spec:
        return list(cases.values())
    out = []
    for token in (t.strip() for t in spec.split(",")):
        if not token:
            continue
        if token == "all":
            picked = list(cases.values())
        elif token == "exact":
            picked = [RITTER, MANGENEY]
        elif token == "paper":
            picked = paper_cases()
        else:
            picked = [c for n, c in cases.items() if fnmatch.fnmatchcase(n, token)]
            if not picked:
                raise ValueError(f"unknown case {token!r} (known: exact, paper, "
                                 + ", ".join(cases) + ")")
        out += [c for c in picked if c not in out]
    return out


# --------------------------------------------------------------------------- timing
def timed_run(scene: Scene, *, min_total: float = 0.3, max_repeat: int = 5):
    """Run a scene; repeat short runs and keep the fastest loop time.

    Returns
    -------
    (SimulationResult, float, int)
        The result, the smallest loop wall time [s] and the number of runs.  Runs are
        repeated until they add up to ``min_total`` seconds (at most ``max_repeat``), so the
        short runs of coarse grids are not dominated by noise from a shared machine.
    """
    res = simulate(scene)
    walls = [res.wall_time]
    while sum(walls) < min_total and len(walls) < max_repeat:
        walls.append(simulate(scene).wall_time)
    return res, min(walls), len(walls)


__all__ = ["EXACT_METRICS", "DEPOSIT_METRICS", "METRICS", "ExactCase", "DepositCase", "RITTER",
           "MANGENEY", "paper_cases", "all_cases", "select_cases", "scheme_options",
           "scheme_label", "parse_scheme_label", "timed_run"]
