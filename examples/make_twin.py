"""Write one twin experiment folder: a synthetic deposit made by slumplab's own solver.

Usage::

    python examples/make_twin.py OUT_FOLDER [--dx 1.25mm] [--delta 29] [--seed 0]
    slumplab ingest OUT_FOLDER --store MY_STORE

The folder is an ordinary experiment folder (experiment.toml + perimeter, profile and front
tables) whose measurements are the solver's deposit at a fine grid with known, seeded
Gaussian noise.  It is NOT a lab measurement: its experiment.toml and README.md say so.
The generator is :mod:`slumplab.twins`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from slumplab.twins import SYNTHETIC_NOTE, Twin, write_folder
from slumplab.validation.units import parse_length


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", help="folder to write (created)")
    p.add_argument("--dx", default="1.25mm", help="cell size of the twin's run (default 1.25mm)")
    p.add_argument("--friction", choices=("coulomb", "mu_i"), default="coulomb")
    p.add_argument("--delta", type=float, default=29.0, help="Coulomb angle [deg]")
    p.add_argument("--delta-s", type=float, default=25.0, help="mu(I) delta_s [deg]")
    p.add_argument("--delta-2", type=float, default=31.0, help="mu(I) delta_2 [deg]")
    p.add_argument("--slope", type=float, default=10.0, help="slope [deg]")
    p.add_argument("--order", type=int, choices=(1, 2), default=2,
                   help="spatial order of the twin's run (default 2)")
    p.add_argument("--seed", type=int, default=0, help="noise seed")
    p.add_argument("--id", default="synthetic-twin-example", help="experiment id")
    a = p.parse_args(argv)
    twin = Twin(exp_id=a.id, friction=a.friction, delta=a.delta, delta_s=a.delta_s,
                delta_2=a.delta_2, slope=a.slope, dx=parse_length(a.dx), order=a.order,
                seed=a.seed)
    folder = write_folder(twin, Path(a.out))
    (folder / "README.md").write_text(
        f"{SYNTHETIC_NOTE}. {twin.params_text()}, slope {twin.slope:g} deg, dx "
        f"{twin.dx * 1e3:g} mm, order {twin.order}, seed {twin.seed}. Never use it as data about real grains.\n",
        encoding="utf-8")
    print(f"wrote twin experiment {twin.exp_id} into {folder} (synthetic)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
