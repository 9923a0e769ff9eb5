"""Time this tree's compiled kernels against those of another git revision, in one process.

usage: python tools/kernel_ab.py REV [--reps N] [--threads T] [--cases a,b,...] [--order N]
                                   [--stepping heun|hancock]

A developer's benchmark, not part of the package or of the tests.  The kernel modules
(``model/kernels/*.py``) of REV are read with ``git show`` into a temporary package and
compiled next to this tree's; both run the same scenes through this tree's solver, one
after the other in a shuffled order, ``N`` times each (after one warm-up round).  On a
machine whose speed drifts, interleaving in one process is what makes a difference of a
few per cent visible at all: the old kernels are also timed twice (``old`` and
``old-again``), and the spread between those two is the noise to read the ratios against.
It also says, per scene, whether the two trees' final states (h, hu, hv) are the same bits.

REV's run loop must take the arguments this tree's solver passes it (the named tuples of
``model/kernels/records.py``) or, for a revision from before those, the 23 positional
arguments of that time, which :func:`positional` adapts; ``max_speed`` must take the window
(true of every revision whose initial state is built on the cells the releases can reach).  REV's variant of a scene is chosen by its rule of
0.2.0: friction law (``FRICTIONLESS`` where REV has it), any shape factor other than 1,
scheme and order.
"""

from __future__ import annotations

import argparse
import importlib
import json
import random
import statistics
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

import numpy as np

import slumplab.model.scene as scene_mod
import slumplab.model.sources as sources_mod
from slumplab.model import simulate, solver
from slumplab.model.kernels import records
from slumplab.model.kernels import stepper as ks
from slumplab.model.scene import Coulomb, Frictionless
from slumplab.model.threads import set_numba_threads
from slumplab.reports.commands.bench import bench_cases, wet_scene

ROOT = Path(__file__).resolve().parent.parent


def old_kernels(rev: str):
    """REV's ``model.kernels.stepper``, imported as ``kernel_ab_old.kernels.stepper``."""
    folder = Path(tempfile.mkdtemp(prefix="kernel_ab_")) / "kernels"
    folder.mkdir()
    names = subprocess.run(["git", "ls-tree", "--name-only", f"{rev}:model/kernels"],
                           cwd=ROOT, check=True, capture_output=True, text=True).stdout.split()
    for name in names:
        if name.endswith(".py"):
            text = subprocess.run(["git", "show", f"{rev}:model/kernels/{name}"], cwd=ROOT,
                                  check=True, capture_output=True, text=True).stdout
            (folder / name).write_text(text)
    pkg = types.ModuleType("kernel_ab_old")
    pkg.__path__ = []
    sys.modules["kernel_ab_old"] = pkg
    sys.modules["kernel_ab_old.scene"] = scene_mod  # the stepper reads CFL_LIMIT from it
    # the stepper names its variants after a digest of its own folder (here: REV's files)
    src = types.ModuleType("kernel_ab_old.sources")
    src.KERNELS_DIR = folder
    src.source_digest = sources_mod.source_digest
    sys.modules["kernel_ab_old.sources"] = src
    sub = types.ModuleType("kernel_ab_old.kernels")
    sub.__path__ = [str(folder)]
    sys.modules["kernel_ab_old.kernels"] = sub
    return importlib.import_module("kernel_ab_old.kernels.stepper")


def positional(run):
    """A run loop of REV that takes 23 positional arguments and returns a 17-tuple, called
    the way this tree's solver calls its own (records in, a ``RunOutcome`` out)."""

    def call(cur, spare, win, p, prog, limits, front):
        """``p`` (Params) goes in as REV's parameter vector: the same floats, in order."""
        (code, h, hu, hv, hn, hun, hvn, t, amax, steps, cu, out, nfront, bad_i, bad_j, dt,
         redone) = run(*cur, *spare, win, limits.full_window, prog.t, limits.t_end, prog.amax,
                       prog.steps, limits.max_steps, np.array(p), limits.stop_on_arrest,
                       limits.stop_on_outflow, front.j, front.threshold, front.rows,
                       prog.nfront, limits.nthreads, limits.serial_below, limits.margin)
        return records.RunOutcome(code, records.Fields(h, hu, hv), records.Fields(hn, hun, hvn),
                             records.Progress(t, amax, steps, nfront), cu, out, bad_i, bad_j, dt,
                             redone)

    return call


def cases(order: int = 1, stepping: str = "heun") -> dict:
    """The scenes timed: the bench's two paper cases, its wet grid (60 steps) and a Coulomb
    case with shape factors (Gamma = 1.25, 1, 1.25), all at ``order`` and ``stepping``."""
    out = dict(bench_cases())
    out["wet"] = wet_scene().with_(max_steps=60)
    out["coulomb_gamma"] = out["coulomb_30"].with_(gamma=(1.25, 1.0, 1.25))
    if stepping == "hancock":  # plug flow only
        del out["coulomb_gamma"]
    return {name: sc.with_(order=order, stepping=stepping) for name, sc in out.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev")
    ap.add_argument("--reps", type=int, default=30)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--cases", default=None, help="comma-separated subset of the cases")
    ap.add_argument("--order", type=int, choices=(1, 2), default=1)
    ap.add_argument("--stepping", choices=("heun", "hancock"), default="heun",
                    help="order 2's time stepping (REV must have it for hancock)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    set_numba_threads(args.threads)
    old = old_kernels(args.rev)
    scenes = cases(args.order, args.stepping)
    if args.cases:
        scenes = {k: v for k, v in scenes.items() if k in args.cases.split(",")}

    def old_get(sc):
        fr = sc.friction
        if isinstance(fr, Frictionless) and hasattr(old, "FRICTIONLESS"):
            kind = old.FRICTIONLESS
        else:
            kind = old.COULOMB if isinstance(fr, (Coulomb, Frictionless)) else old.MU_I
        more = (True,) if sc.stepping == "hancock" else ()
        run, max_speed = old.get_kernels(kind, any(g != 1.0 for g in sc.gamma),
                                         sc.scheme == "hllc", sc.order, *more)
        if hasattr(old, "RunOutcome"):
            return run, max_speed
        return positional(run), lambda h, hu, hv, p, win: max_speed(h, hu, hv, np.array(p), win)

    new_get = ks.get_kernels
    versions = {"old": old_get, "new": lambda sc: new_get(*solver.kernel_flags(sc)),
                "old-again": old_get}
    times: dict = {}
    finals: dict = {}
    order = list(versions)
    try:
        for rep in range(args.reps + 1):
            random.shuffle(order)
            for v in order:
                for name, sc in scenes.items():
                    kernels = versions[v](sc)
                    ks.get_kernels = lambda *flags, k=kernels: k
                    t0 = time.perf_counter()
                    res = simulate(sc)
                    if rep == 0:
                        finals.setdefault(name, {})[v] = (res.h, res.hu, res.hv)
                    else:  # round 0 compiles and warms up
                        times.setdefault(v, {}).setdefault(name, []).append(
                            time.perf_counter() - t0)
    finally:
        ks.get_kernels = new_get
    med = {v: {n: statistics.median(t) for n, t in d.items()} for v, d in times.items()}
    same = {n: all(np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b))
                   for a, b in zip(f["old"], f["new"])) for n, f in finals.items()}
    out = {"rev": args.rev, "reps": args.reps, "threads": args.threads, "order": args.order,
           "stepping": args.stepping,
           "same_final_state": same,
           "median_s": med,
           "min_s": {v: {n: min(t) for n, t in d.items()} for v, d in times.items()},
           "median_ratio_to_old": {v: {n: med[v][n] / med["old"][n] for n in scenes}
                                   for v in ("new", "old-again")}}
    out["min_ratio_to_old"] = {v: {n: out["min_s"][v][n] / out["min_s"]["old"][n]
                                   for n in scenes} for v in ("new", "old-again")}
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    print(f"kernels of this tree against {args.rev}: median of {args.reps} interleaved runs "
          f"on {args.threads} thread(s), order {args.order} ({args.stepping}) [ms]")
    for v in versions:
        print(f"  {v:10s} " + "  ".join(f"{n} {med[v][n] * 1e3:7.1f}" for n in scenes))
    for v in ("new", "old-again"):
        print(f"  {v + '/old':14s} " + "  ".join(
            f"{n} {out['median_ratio_to_old'][v][n]:.3f}" for n in scenes))
    print("  fastest of the runs (a machine's noise only ever adds time):")
    for v in ("new", "old-again"):
        print(f"  {v + '/old':14s} " + "  ".join(
            f"{n} {out['min_ratio_to_old'][v][n]:.3f}" for n in scenes))
    print("  same final state (h, hu, hv bit for bit, signs of zero included): " + "  ".join(
        f"{n} {'yes' if same[n] else 'NO'}" for n in scenes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
