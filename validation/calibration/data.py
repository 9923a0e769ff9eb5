"""What a calibration fits: the experiments' measurements and their uncertainties.

:func:`load_targets` reads the chosen experiments from the store (SI arrays, one standard
uncertainty per row: the table's own where it states one, else :data:`DEFAULT_SIGMA`);
:func:`group_ids` picks a group of experiments by a catalogue column.  Re-exported by
:mod:`validation.calibration.fit`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slumplab.validation.units import (column_matches, measurements_si, release_si,
    row_uncertainties_si)

#: Default standard uncertainties where a table states none [m].  Perimeter vertices:
#: 2 mm, a few grain layers at the edge plus the digitisation of a photograph of the
#: 2 m plane (about 1 mm a pixel); pin depths: 1 mm, the reading of a depth gauge on a
#: surface of 100 um grains; front positions: 5 mm, a video frame's blur at the front's
#: speed plus the edge's grain-scale raggedness.
DEFAULT_SIGMA = {"perimeter": 2e-3, "profile": 1e-3, "front": 5e-3}


class CalibrationError(ValueError):
    """Bad calibration input (unknown id or group, no measurements, a bound outside physics)."""


@dataclass
class Target:
    """One experiment to fit: its release, measurements [SI] and their sigmas [SI].

    ``sigma`` maps a kind to an array with one standard uncertainty per row; ``sigma_source``
    maps it to ``"stated"`` or ``"default"``.
    """

    release: object
    measured: dict
    sigma: dict
    sigma_source: dict

    @property
    def experiment_id(self) -> str:
        return self.release.experiment_id


def load_targets(store, experiment_ids) -> list[Target]:
    """The experiments to fit, with their measurement uncertainties.

    Raises
    ------
    CalibrationError
        For an unknown id, or when none of the experiments has measurements.
    """
    known = set(store.experiment_ids())
    ids = list(dict.fromkeys(experiment_ids))
    unknown = [e for e in ids if e not in known]
    if unknown:
        raise CalibrationError(f"unknown experiment id(s): {', '.join(unknown)}")
    if not ids:
        raise CalibrationError("no experiments given")
    out, empty = [], []
    for eid in ids:
        tables = store.measurements(eid)
        meas = measurements_si(tables)
        if not meas:
            empty.append(eid)
            continue
        stated = row_uncertainties_si(tables)
        sigma, source = {}, {}
        for kind, a in meas.items():
            s = stated.get(kind)
            if s is not None:
                s = np.asarray(s, dtype=float)
                bad = np.flatnonzero(~(s > 0))
                if bad.size:
                    raise CalibrationError(
                        f"{eid}: the {kind} table states an uncertainty of zero (or none) in "
                        f"row {int(bad[0]) + 1} of its data: a fit cannot weight an exact "
                        "value; state the measurement's real uncertainty")
                sigma[kind], source[kind] = s, "stated"
            else:
                sigma[kind] = np.full(a.shape[0], DEFAULT_SIGMA[kind])
                source[kind] = "default"
        out.append(Target(release_si(store.release(eid)), meas, sigma, source))
    if not out:
        raise CalibrationError("none of the chosen experiments has measurements "
                               f"({', '.join(empty)}): nothing to fit")
    return out


def group_ids(store, spec: str) -> list[str]:
    """Experiment ids whose catalogue column KEY equals VALUE (``"material=ballotini-100"``,
    ``"slope=10 deg"``)."""
    key, sep, value = spec.partition("=")
    key, value = key.strip(), value.strip()
    if not sep or not key or not value:
        raise CalibrationError(f"--group {spec!r}: expected KEY=VALUE, e.g. material=ballotini-100")
    cat = store.experiments()
    if key not in cat.columns:
        raise CalibrationError(f"--group: unknown key {key!r}; one of {', '.join(cat.columns)}")
    try:
        hit = column_matches(cat[key], value)
    except Exception as exc:  # a value that is no quantity of the column's dimension
        raise CalibrationError(f"--group {spec!r}: {exc}") from None
    ids = [str(i) for i in cat.index[hit]]
    if not ids:
        raise CalibrationError(f"--group {spec!r}: no experiment matches")
    return ids


__all__ = ["DEFAULT_SIGMA", "CalibrationError", "Target", "load_targets", "group_ids"]
