"""Time the solver on 1 and 2 threads with every core already busy, per OpenMP wait policy.

usage: python tools/contention_bench.py [--busy N] [--reps N] [--policies P,Q,...]
                                        [--cases a,b,...]

A developer's benchmark, not part of the package or of the tests.  It starts ``--busy``
busy-loop processes (default: one per core), then, for each OpenMP wait policy named
(``PASSIVE``, ``ACTIVE``, or ``unset`` for the runtime's default), runs a fresh Python
process that times the bench's scenes (``slumplab bench``'s paper cases and a 60-step wet
grid) on 1 and 2 numba threads, alternating the two thread counts repetition by
repetition.  It prints the minimum and the median of each, and the ratio of 2 threads to
1 thread (below 1: two threads are faster).  The busy loops are ended when it finishes.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

WORKER = r"""
import json, sys, time
import numba
from slumplab.model import simulate
from slumplab.reports.commands.bench import bench_cases, wet_scene
reps, names = int(sys.argv[1]), sys.argv[2].split(",")
scenes = dict(bench_cases())
scenes["wet"] = wet_scene().with_(max_steps=60)
scenes = {k: v for k, v in scenes.items() if k in names}
times = {n: {t: [] for t in (1, 2)} for n in scenes}
for sc in scenes.values():
    simulate(sc)  # compile or load, warm up
for rep in range(reps):
    for t in ((1, 2) if rep % 2 == 0 else (2, 1)):
        numba.set_num_threads(t)
        for name, sc in scenes.items():
            t0 = time.perf_counter()
            simulate(sc)
            times[name][t].append(time.perf_counter() - t0)
print(json.dumps({"layer": numba.threading_layer(), "times": times}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--busy", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--policies", default="unset,PASSIVE")
    ap.add_argument("--cases", default="coulomb_30,mui_24_30,wet")
    args = ap.parse_args(argv)
    busy = [subprocess.Popen([sys.executable, "-c", "while 1: pass"])
            for _ in range(args.busy)]
    results = {}
    try:
        for policy in args.policies.split(","):
            env = dict(os.environ)
            env.pop("OMP_WAIT_POLICY", None)
            if policy != "unset":
                env["OMP_WAIT_POLICY"] = policy
            load_before = os.getloadavg()
            proc = subprocess.run([sys.executable, "-c", WORKER, str(args.reps), args.cases],
                                  env=env, capture_output=True, text=True, check=True)
            out = json.loads(proc.stdout.strip().splitlines()[-1])
            out["load_before"] = load_before
            out["load_after"] = os.getloadavg()
            results[policy] = out
    finally:
        for p in busy:
            p.kill()
            p.wait()
    print(f"{args.busy} busy-loop process(es) beside the solver; {args.reps} alternating "
          f"repetitions; times in ms (min / median)")
    for policy, out in results.items():
        print(f"OMP_WAIT_POLICY={policy} (layer {out['layer']}; load average "
              f"{out['load_before'][0]:.2f} -> {out['load_after'][0]:.2f})")
        for name, by_t in out["times"].items():
            one, two = by_t["1"], by_t["2"]
            print(f"  {name:11s} 1 thread {min(one) * 1e3:8.1f} / {statistics.median(one) * 1e3:8.1f}"
                  f"   2 threads {min(two) * 1e3:8.1f} / {statistics.median(two) * 1e3:8.1f}"
                  f"   2/1: min {min(two) / min(one):.2f}, median "
                  f"{statistics.median(two) / statistics.median(one):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
