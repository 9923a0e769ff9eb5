"""Time to a conclusive verdict for one ingested experiment, cold and warm.

usage: python tools/verdict_time.py [--dx 2.5mm] [--resolution standard] [--keep DIR]

A developer's benchmark, printed and never asserted.  It writes a Coulomb twin
(``examples/make_twin.py``: 0.5 kg, 10 deg, delta = 30 deg, made at ``--dx``, finer than the
validate grids), ingests it into a fresh store, and times the default ``slumplab validate
--experiments ID --tiers validation`` of it (the best fit and every Table II set: both laws)
three times, each a separate process on this machine's cores:

* ``cold``: empty numba and run caches (a fresh install);
* ``kernels warm``: the numba cache of the first run, an empty run cache (a new experiment
  on a used install);
* ``warm``: both caches of the runs before.

For each it prints the wall time and the verdict counts of the comparisons with a
measurement (pass and fail are conclusive).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXP = "synthetic-twin-timing"


def run(cmd, env) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    return time.perf_counter() - t0, proc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dx", default="2.5mm")
    ap.add_argument("--resolution", default="standard")
    ap.add_argument("--keep", help="work folder to keep (default: a temporary one)")
    args = ap.parse_args(argv)
    work = Path(args.keep or tempfile.mkdtemp(prefix="verdict-time-"))
    work.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, MPLBACKEND="Agg")
    t, p = run([sys.executable, str(ROOT / "examples" / "make_twin.py"), str(work / "twin"),
                "--dx", args.dx, "--delta", "30", "--id", EXP, "--seed", "7"], env)
    print(f"twin made in {t:.1f} s: {p.stdout.strip() or p.stderr.strip()}")
    t, p = run(["slumplab", "ingest", str(work / "twin"), "--store", str(work / "store")], env)
    print(f"ingest: {t:.1f} s, exit {p.returncode}")
    numba_dir, runs_dir = work / "numba", work / "runs"
    for label, fresh_numba, fresh_runs in (("cold", True, True), ("kernels warm", False, True),
                                           ("warm", False, False)):
        if fresh_runs:
            runs_dir = work / f"runs-{label.replace(' ', '-')}"
        e = dict(env, NUMBA_CACHE_DIR=str(numba_dir), SLUMPLAB_CACHE=str(runs_dir))
        out = work / f"out-{label.replace(' ', '-')}"
        t, p = run(["slumplab", "validate", "--store", str(work / "store"), "--experiments",
                    EXP, "--tiers", "validation", "--resolution", args.resolution,
                    "--out", str(out), "--quiet", "--json"], e)
        try:
            summ = json.loads(p.stdout)
        except json.JSONDecodeError:
            print(f"{label}: exit {p.returncode}\n{p.stderr[-2000:]}")
            return 1
        v = summ["summary"]["validation"]
        print(f"{label:13s} {t:7.1f} s  exit {p.returncode}  pass {v['pass']}  fail "
              f"{v['fail']}  inconclusive {v['inconclusive']}  not measured "
              f"{v['not measured']}  (runs {summ['cache']['runs']}, cache hits "
              f"{summ['cache']['hits']})")
    print(f"work folder: {work}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
