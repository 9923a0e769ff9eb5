"""Consistency checks across derived quantities of the release records.

The released mass M, the bulk density rho, the tube radius r0 and the initial height h0
are tied by M = rho * pi * r0**2 * h0, i.e. the aspect ratio A = h0/r0 implied by the mass is

    A_mass = M / (rho * pi * r0**3).

Maeno et al. (2013) state A = 0.86, 1.7, 2.6, 3.4, 4.3 for M = 0.5 ... 2.5 kg with
rho = 1.4 g/cm**3 and r0 = 5 cm, whereas A_mass = 0.909, 1.819, 2.728, 3.638, 4.547: every
implied value is 4.9-7.0 % above the stated one.  Such disagreements are *reported* (as
:class:`ConsistencyWarning`), never silently resolved.

Which height a simulation uses
------------------------------
Each release record carries ``h0_source``:

``mass_volume`` (the default)
    h0 = M / (rho pi r0**2).  The mass is what the laboratory controls (it is weighed) and
    what the model must conserve; with this choice the simulated column holds exactly the
    released mass at the stated bulk density.
``stated_aspect_ratio``
    h0 = A r0, with the A the source states.
``measured``
    The measured h0 (only when one is recorded).

:func:`model_h0` gives that height as a pint Quantity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pint

from .heights import h0_from_mass, model_h0
from .records import Release
from .schema import echo

#: Relative difference above which two values of one quantity are reported.
DEFAULT_RTOL = 0.01


@dataclass(frozen=True)
class ConsistencyWarning:
    """Two values of one quantity that should agree but do not (or an integrity problem).

    Attributes
    ----------
    experiment_id : str
    quantity : str
        e.g. ``"aspect_ratio"``, ``"grain_diameter"``, ``"bulk_density"``, ``"sha256"``.
    value : float
        The derived value (e.g. A implied by M, rho, r0) in ``unit``; NaN if not numeric.
    reference : float
        The value it is compared with (e.g. the stated A) in ``unit``; NaN if not numeric.
    relative_difference : float
        (value - reference) / reference; NaN if not numeric.
    unit : str
    value_label, reference_label : str
        Where each value comes from.
    message : str
        One readable line.
    """

    experiment_id: str
    quantity: str
    value: float
    reference: float
    relative_difference: float
    unit: str
    value_label: str
    reference_label: str
    message: str

    def __str__(self) -> str:
        return f"{self.experiment_id}: {self.message}"


def aspect_ratio_from_mass(mass: pint.Quantity, bulk_density: pint.Quantity,
                           r0: pint.Quantity) -> pint.Quantity:
    """Aspect ratio implied by the released mass, A = M / (rho pi r0**3).

    Parameters
    ----------
    mass : pint.Quantity
        Released mass M [mass].
    bulk_density : pint.Quantity
        Bulk density rho [mass / length**3].
    r0 : pint.Quantity
        Tube radius [length].

    Returns
    -------
    pint.Quantity
        [dimensionless].
    """
    return (mass / (bulk_density * math.pi * r0 ** 3)).to("dimensionless")


def _compare(eid, quantity, value, vlabel, ref, rlabel, unit, rtol):
    rel = (value - ref) / ref
    if abs(rel) <= rtol:
        return None
    return ConsistencyWarning(
        eid, quantity, value, ref, rel, unit, vlabel, rlabel,
        f"{quantity}: {vlabel} = {value:.4g} vs {rlabel} = {ref:.4g} {unit} "
        f"({rel:+.2%} relative difference)".replace(" dimensionless", ""),
    )


def check_release(release: Release, material: dict | None = None,
                  rtol: float = DEFAULT_RTOL) -> list[ConsistencyWarning]:
    """Check one release record for internal consistency.

    Compares A implied by (M, rho, r0) with the stated A and with the measured h0/r0, the
    stated A with the measured h0/r0, the grain diameter with the material's mean
    diameter, and the bulk density with the grain density (bulk cannot exceed grain).

    Parameters
    ----------
    release : Release
    material : dict, optional
        ``{"grain_diameter": Quantity, "grain_density": Quantity}`` of the release's material.
    rtol : float
        Relative tolerance [dimensionless] below which two values count as equal.

    Returns
    -------
    list of ConsistencyWarning
    """
    eid = release.experiment_id
    out: list[ConsistencyWarning] = []
    a_mass = aspect_ratio_from_mass(release.mass, release.bulk_density, release.r0).m
    mass_label = "A implied by M/(rho pi r0^3)"
    if release.aspect_ratio is not None:
        w = _compare(eid, "aspect_ratio", a_mass, mass_label,
                     release.aspect_ratio.m_as("dimensionless"), "stated A", "dimensionless", rtol)
        out += [w] if w else []
    if release.h0 is not None:
        a_meas = (release.h0 / release.r0).m_as("dimensionless")
        w = _compare(eid, "aspect_ratio", a_mass, mass_label, a_meas, "measured h0/r0",
                     "dimensionless", rtol)
        out += [w] if w else []
        if release.aspect_ratio is not None:
            w = _compare(eid, "aspect_ratio", release.aspect_ratio.m_as("dimensionless"),
                         "stated A", a_meas, "measured h0/r0", "dimensionless", rtol)
            out += [w] if w else []
    if material:
        d = material.get("grain_diameter")
        if d is not None and not math.isnan(d.m):
            w = _compare(eid, "grain_diameter", release.grain_diameter.m_as("micrometer"),
                         "release grain diameter", d.m_as("micrometer"),
                         f"mean diameter of material {echo(release.material)}", "micrometer", rtol)
            out += [w] if w else []
        rho_g = material.get("grain_density")
        if rho_g is not None and not math.isnan(rho_g.m):
            bulk = release.bulk_density.m_as("g/cm**3")
            grain = rho_g.m_as("g/cm**3")
            if bulk > grain:
                out.append(ConsistencyWarning(
                    eid, "bulk_density", bulk, grain, (bulk - grain) / grain, "g/cm^3",
                    "bulk density", "grain density",
                    f"bulk_density: bulk density {bulk:.4g} exceeds the grain density "
                    f"{grain:.4g} g/cm^3 (solid fraction > 1)"))
    return out


__all__ = ["ConsistencyWarning", "aspect_ratio_from_mass", "h0_from_mass", "model_h0",
           "check_release", "DEFAULT_RTOL"]

