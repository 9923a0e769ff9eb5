"""One experiment's release conditions as a frozen record of pint Quantities."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd
import pint

from .heights import model_h0
from .schema import DEFAULT_H0_SOURCE, H0_SOURCES
from .units import Q_


@dataclass(frozen=True)
class Release:
    """Release conditions of one experiment.

    Attributes
    ----------
    experiment_id : str
    material : str
        Key of the materials table.
    grain_diameter : pint.Quantity
        Mean grain diameter d [length].
    mass : pint.Quantity
        Released mass M [mass].
    r0 : pint.Quantity
        Tube radius [length].
    slope : pint.Quantity
        Plane inclination theta [angle].
    bulk_density : pint.Quantity
        Bulk density rho [mass / length**3].
    h0 : pint.Quantity or None
        Measured initial height [length]; None when not measured or not published.
    aspect_ratio : pint.Quantity or None
        Stated aspect ratio A = h0/r0 [dimensionless]; None when not stated.
    h0_source : str
        Which height a simulation uses: ``measured``, ``stated_aspect_ratio`` or
        ``mass_volume`` (see :func:`labdata.heights.model_h0`).
    origin : str
        ``"bundled:<dataset>"`` or ``"user"``.
    source, notes : str
    """

    experiment_id: str
    material: str
    grain_diameter: pint.Quantity
    mass: pint.Quantity
    r0: pint.Quantity
    slope: pint.Quantity
    bulk_density: pint.Quantity
    h0: pint.Quantity | None = None
    aspect_ratio: pint.Quantity | None = None
    h0_source: str = DEFAULT_H0_SOURCE
    origin: str = "user"
    source: str = ""
    notes: str = ""

    def __post_init__(self):
        if self.h0_source not in H0_SOURCES:
            raise ValueError(f"h0_source must be one of {H0_SOURCES}, got {self.h0_source!r}")

    @property
    def h0_model(self) -> pint.Quantity:
        """The initial height a simulation should use [cm] (see :func:`labdata.heights.model_h0`)."""
        return model_h0(self)

    @classmethod
    def from_row(cls, row: pd.Series, origin: str = "user") -> "Release":
        """Build from one row of a releases frame (pint-pandas columns).

        Parameters
        ----------
        row : pandas.Series
            A row as given by ``frame.iloc[i]``; its values are Quantities and strings.
        origin : str

        Returns
        -------
        Release
        """
        def q(name):
            v = row.get(name)
            if v is None:
                return None
            if not isinstance(v, pint.Quantity):
                return None
            m = v.magnitude
            if m is pd.NA or pd.isna(m):  # pint-pandas may hold a missing value as NA
                return None
            return Q_(float(v.magnitude), v.units)

        def text(name, default=""):
            v = row.get(name, default)
            return default if v is None or (isinstance(v, float) and math.isnan(v)) else str(v)

        return cls(
            experiment_id=text("experiment_id"),
            material=text("material"),
            grain_diameter=q("grain_diameter"),
            mass=q("mass"),
            r0=q("r0"),
            slope=q("slope"),
            bulk_density=q("bulk_density"),
            h0=q("h0"),
            aspect_ratio=q("aspect_ratio"),
            h0_source=text("h0_source", DEFAULT_H0_SOURCE) or DEFAULT_H0_SOURCE,
            origin=origin,
            source=text("source"),
            notes=text("notes"),
        )


__all__ = ["Release"]
