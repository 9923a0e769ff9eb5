"""A :class:`model.SimulationResult` as an :class:`xarray.Dataset` (and so as NetCDF).

The one module of :mod:`slumplab.model` that uses a library beyond numpy and numba: xarray,
imported only when :func:`to_xarray` is called, so running the solver never needs it.

Layout of the Dataset (CF-style ``units`` and ``long_name`` on every variable and
coordinate):

* coordinates ``x`` (down-slope) and ``y`` (across), cell centres in metres with the origin
  on the release axis (the centre of the first release);
* ``h`` the final depth normal to the plane [m], ``hu`` and ``hv`` the final momenta
  [m2 s-1], ``u`` and ``v`` the depth-averaged velocities [m s-1] (0 where dry), each with
  dims (``y``, ``x``);
* ``h_snapshot`` (``time``, ``y``, ``x``) the depth at the scene's snapshot times [s], when
  the scene asked for snapshots;
* ``front_position`` along ``front_time`` [s], when the scene asked for the front series;
* attributes: the scene as JSON (``scene``), ``solver_version``, ``status``, ``reason``,
  the volume budget and the run's counters.
"""

from __future__ import annotations

import json
import math

import numpy as np

#: Units as UDUNITS strings (what CF-aware tools read).
UNITS = {"x": "m", "y": "m", "h": "m", "hu": "m2 s-1", "hv": "m2 s-1", "u": "m s-1",
         "v": "m s-1", "time": "s", "h_snapshot": "m", "front_time": "s",
         "front_position": "m"}

LONG_NAMES = {
    "x": "down-slope distance from the release axis",
    "y": "cross-slope distance from the release axis",
    "h": "final depth, normal to the plane",
    "hu": "final down-slope momentum (depth times velocity)",
    "hv": "final cross-slope momentum (depth times velocity)",
    "u": "final depth-averaged down-slope velocity",
    "v": "final depth-averaged cross-slope velocity",
    "time": "time since release",
    "h_snapshot": "depth, normal to the plane, at the snapshot times",
    "front_time": "time since release (front series)",
    "front_position": "down-slope front position on the centre line from the release axis",
}


def _attrs(name: str) -> dict:
    return {"units": UNITS[name], "long_name": LONG_NAMES[name]}


def _plain(value):
    """An attribute value NetCDF3 can store: str, int or float (None and bools as text)."""
    if value is None:
        return "none"
    if isinstance(value, (bool, np.bool_)):
        return int(bool(value))
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    return str(value)


def _velocity(h: np.ndarray, q: np.ndarray, h_dry: float) -> np.ndarray:
    out = np.zeros_like(q)
    wet = h > max(h_dry, 0.0)
    out[wet] = q[wet] / h[wet]
    return out


def to_xarray(result, *, snapshots: bool = True, front: bool = True):
    """The result as an :class:`xarray.Dataset` (see the module docstring for the layout).

    Parameters
    ----------
    result : model.SimulationResult
    snapshots : bool
        Include the depth snapshots along ``time`` (when the scene recorded any).
    front : bool
        Include the front series (when the scene recorded one).

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr

    s = result.scene
    coords = {"x": ("x", np.asarray(result.x, dtype=np.float64), _attrs("x")),
              "y": ("y", np.asarray(result.y, dtype=np.float64), _attrs("y"))}
    h = np.asarray(result.h, dtype=np.float64)
    hu = np.asarray(result.hu, dtype=np.float64)
    hv = np.asarray(result.hv, dtype=np.float64)
    # dims (y, x) as CF and xarray expect (the last dim is the plot's horizontal axis), so
    # ds.h.plot() draws x down-slope to the right; the solver's arrays are (x, y)
    yx = ("y", "x")
    data = {
        "h": (yx, h.T, _attrs("h")),
        "hu": (yx, hu.T, _attrs("hu")),
        "hv": (yx, hv.T, _attrs("hv")),
        "u": (yx, _velocity(h, hu, s.h_dry).T, _attrs("u")),
        "v": (yx, _velocity(h, hv, s.h_dry).T, _attrs("v")),
    }
    if snapshots and result.snapshots:
        times = np.array([t for t, _ in result.snapshots], dtype=np.float64)
        coords["time"] = ("time", times, _attrs("time"))
        data["h_snapshot"] = (("time", "y", "x"),
                              np.stack([np.asarray(a, dtype=np.float64).T
                                        for _, a in result.snapshots]),
                              _attrs("h_snapshot"))
    if front and result.front is not None:
        fr = np.asarray(result.front, dtype=np.float64).reshape(-1, 2)
        coords["front_time"] = ("front_time", fr[:, 0], _attrs("front_time"))
        data["front_position"] = (("front_time",), fr[:, 1], _attrs("front_position"))
    attrs = {
        "title": "slumplab shallow-layer granular run",
        "Conventions": "CF-1.8",
        "coordinates_note": "x down-slope, y across; origin on the release axis",
        "scene": json.dumps(s.to_dict(), sort_keys=True, allow_nan=True),
        "solver_version": result.solver_version,
        "status": result.status,
        "reason": result.reason,
        "time_end_s": float(result.time),
        "arrest_time_s": math.nan if result.arrest_time is None else float(result.arrest_time),
        "steps": int(result.steps),
        "volume_initial_m3": float(result.volume_initial),
        "volume_final_m3": float(result.volume_final),
        "volume_outflow_m3": float(result.volume_outflow),
        "mass_relative_error": float(result.mass_relative_error)
        if result.volume_initial else math.nan,
        "edge_contact": result.edge_contact,
    }
    ds = xr.Dataset(data_vars=data, coords=coords,
                    attrs={k: _plain(v) for k, v in attrs.items()})
    return ds


__all__ = ["to_xarray", "UNITS", "LONG_NAMES"]
