"""The initial column height a simulation of a release uses, by the record's ``h0_source``.

Kept apart from :mod:`labdata.records` and :mod:`labdata.checks` so that a release record
can compute its model height without importing the consistency checks (and they it).
"""

from __future__ import annotations

import math

import pint


def h0_from_mass(mass: pint.Quantity, bulk_density: pint.Quantity,
                 r0: pint.Quantity) -> pint.Quantity:
    """Column height holding the released mass, h0 = M / (rho pi r0**2) [cm].

    Parameters
    ----------
    mass : pint.Quantity
        [mass].
    bulk_density : pint.Quantity
        [mass / length**3].
    r0 : pint.Quantity
        [length].

    Returns
    -------
    pint.Quantity
        [cm].
    """
    return (mass / (bulk_density * math.pi * r0 ** 2)).to("cm")


def model_h0(release) -> pint.Quantity:
    """The initial column height a simulation of this release should use [cm].

    Follows ``release.h0_source``: ``mass_volume`` (default) gives M / (rho pi r0**2),
    ``stated_aspect_ratio`` gives A r0, ``measured`` gives the measured h0.

    Parameters
    ----------
    release : labdata.records.Release

    Returns
    -------
    pint.Quantity
        [cm].

    Raises
    ------
    ValueError
        If the chosen source has no value in the record.
    """
    src = release.h0_source
    if src == "mass_volume":
        return h0_from_mass(release.mass, release.bulk_density, release.r0)
    if src == "stated_aspect_ratio":
        if release.aspect_ratio is None:
            raise ValueError(f"{release.experiment_id}: h0_source is stated_aspect_ratio "
                             "but no aspect ratio is stated")
        return (release.aspect_ratio * release.r0).to("cm")
    if release.h0 is None:
        raise ValueError(f"{release.experiment_id}: h0_source is measured but h0 was not measured")
    return release.h0.to("cm")
