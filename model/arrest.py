"""Whether friction can stop a mass on a slope at all (paper Sec. II, eqs 11-12).

A layer at rest on a plane inclined at theta stays at rest, and a moving one decelerates,
only while the basal friction coefficient exceeds tan(theta).  Coulomb friction is tan(delta)
whatever the flow, so a mass stops only on a slope below delta.  The mu(I) law (paper eq. 9)
lies between tan(delta_s) and tan(delta_2) and approaches tan(delta_2) in fast flow, so on a
slope at or above delta_2 no flow rate gives enough friction: the mass accelerates down the
plane.  Either way the run ends at the scene's time limit (or off a bounded plane), never
in a deposit.  The Pouliquen-Forterre law's friction grows as the layer thins, up to
``tan delta_3 + tan delta_2 - tan delta_1`` for a vanishing layer at rest (``tan delta_2``
without hysteresis): on a slope below that some material can stop (a layer thinner than
``h_stop``), on one at or above it none can.
"""

from __future__ import annotations

import math
import warnings

from .scene import Coulomb, MuI, PouliquenForterre


class NoArrestWarning(UserWarning):
    """The slope is at or above the friction angle: the mass will not stop."""


def no_arrest_reason(slope: float, friction) -> str | None:
    """Why a mass released on ``slope`` with ``friction`` cannot stop, or None if it can.

    Parameters
    ----------
    slope : float
        Plane inclination theta [rad].
    friction : Coulomb, MuI, PouliquenForterre or Frictionless
        The basal friction law; a frictionless scene (verification only) is not judged.

    Returns
    -------
    str or None
        One sentence naming the slope, the friction angle and the limit that applies, in
        degrees.
    """
    deg = math.degrees
    if isinstance(friction, Coulomb) and slope >= friction.delta:
        return (f"slope {deg(slope):.4g} deg is at or above the Coulomb friction angle delta = "
                f"{deg(friction.delta):.4g} deg: friction (tan delta) cannot balance gravity "
                "along the slope (tan theta), so the mass will not stop; a deposit needs "
                "slope < delta, and the run ends at its time limit (status time_limit)")
    if isinstance(friction, MuI) and slope >= friction.delta_2:
        return (f"slope {deg(slope):.4g} deg is at or above the mu(I) limiting angle delta_2 = "
                f"{deg(friction.delta_2):.4g} deg: mu(I) friction never exceeds tan delta_2, "
                "so the mass will not stop; a deposit needs slope < delta_2, and the run ends "
                "at its time limit (status time_limit)")
    if isinstance(friction, PouliquenForterre):
        top = friction.mu_3 + friction.mu_2 - friction.mu_1
        if math.tan(slope) >= top:
            return (f"slope {deg(slope):.4g} deg is at or above atan(tan delta_3 + tan delta_2 "
                    f"- tan delta_1) = {deg(math.atan(top)):.4g} deg, the most friction the "
                    "Pouliquen-Forterre law gives a layer of any depth, moving or at rest: "
                    "the mass will not stop, and the run ends at its time limit (status "
                    "time_limit)")
    return None


def warn_if_no_arrest(slope: float, friction, what: str = "", stacklevel: int = 2) -> str | None:
    """Warn (:class:`NoArrestWarning`) when :func:`no_arrest_reason` finds the mass cannot
    stop; return that reason, or None.

    Parameters
    ----------
    slope : float
        Plane inclination [rad].
    friction : Coulomb, MuI or Frictionless
    what : str
        What the warning is about (an experiment and parameter set), put before the reason.
    stacklevel : int
        As :func:`warnings.warn`'s, counted from the caller of this function.
    """
    why = no_arrest_reason(slope, friction)
    if why is not None:
        warnings.warn(f"{what}: {why}" if what else why, NoArrestWarning,
                      stacklevel=stacklevel + 1)
    return why


__all__ = ["NoArrestWarning", "no_arrest_reason", "warn_if_no_arrest"]
