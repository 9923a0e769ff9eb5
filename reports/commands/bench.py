"""``slumplab bench``: solver speed on the paper's grid (measured, never asserted)."""

from __future__ import annotations

import json
import math
import platform
import statistics
import time

from slumplab.model import paper

from .options import REAL, Number, NumberList


def register(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="benchmark the solver (time to arrest, cell updates per second)",
        description="Paper grid (800 x 480, dx 2.5 mm), M = 0.5 kg, slope 10 deg, Coulomb 30 deg "
                    "and mu(I) 24/30 deg, each run to arrest on 1 and 2 threads; and the "
                    "kernel's throughput on a fully wet grid (1 mm film, frictionless, 200 steps).",
    )
    p.add_argument("--threads", type=NumberList(int, minimum=1), default="1,2", metavar="N,N",
                   help="thread counts, comma-separated (default 1,2)")
    p.add_argument("--repeat", type=Number(int, minimum=1), default=3, metavar="N",
                   help="timed repetitions (median reported; default 3)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--peer", choices=("pyclaw",), default=None,
                   help="instead, run the same frictionless radial dam break (800 x 480, "
                        "dx 2.5 mm, r0 5 cm, h0 4.3 cm, dry flat bed) in slumplab and in "
                        "PyClaw (the optional 'peer' extra: clawpack, needs gfortran) and "
                        "compare throughput, time to solution and the answers; slumplab "
                        "uses the largest of --threads, PyClaw runs serially")
    p.add_argument("--peer-time", type=REAL, default=None, metavar="SECONDS",
                   help="final time of the --peer workload (default 0.2 s)")
    p.set_defaults(func=run)


def bench_cases():
    """The benchmark scenes: {name: Scene}."""
    from slumplab.model import Coulomb, MuI, cylinder_height, paper_scene

    h0 = cylinder_height(0.5, paper.BULK_DENSITY, paper.R0)
    slope = math.radians(10.0)
    return {
        "coulomb_30": paper_scene(h0, slope, Coulomb(math.radians(30.0))),
        "mui_24_30": paper_scene(h0, slope, MuI(math.radians(24.0), math.radians(30.0))),
    }


def wet_scene():
    """Fully wet grid: the paper cylinder on a 1 mm film everywhere, frictionless, 200 steps."""
    from slumplab.model import Frictionless, cylinder_height, paper_scene

    return paper_scene(
        cylinder_height(0.5, paper.BULK_DENSITY, paper.R0), math.radians(10.0), Frictionless(),
        film_depth=1e-3, plane="bounded", max_steps=200, stop_on_outflow=False,
        stop_on_arrest=False,
        active_window=False,
    )


def run(args) -> int:
    if getattr(args, "peer", None):
        return run_peer(args)
    import numba

    from slumplab.model import compile_kernels, simulate
    from slumplab.model.solver import kernel_flags, variant_name

    threads = args.threads
    cases = bench_cases()
    wet = wet_scene()
    compile_s = {name: compile_kernels(sc) for name, sc in cases.items()}
    compile_s["wet"] = compile_kernels(wet)
    variants = {name: variant_name(kernel_flags(sc)) for name, sc in {**cases, "wet": wet}.items()}
    # compile (or load from numba's disk cache) per kernel variant [s]; a variant two cases
    # share (the wet scene is frictionless: the Coulomb kernel) keeps its first case's time
    per_variant: dict = {}
    for name, v in variants.items():
        per_variant.setdefault(v, compile_s[name])
    out = {
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "cpus": __import__("os").cpu_count(),
        "numba": numba.__version__,
        "compile_s": per_variant,
        "threads": {},
    }
    for n in threads:
        numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
        row = {"cases": {}}
        for name, sc in cases.items():
            times, loops, res = [], [], None
            for _ in range(max(args.repeat, 1)):
                t0 = time.perf_counter()
                res = simulate(sc)
                times.append(time.perf_counter() - t0)
                loops.append(res.wall_time)
            row["cases"][name] = {
                "compile_s": compile_s[name],
                "time_to_arrest_s": statistics.median(times),
                # the run loop alone, and the rest of simulate (initial state, buffers,
                # result), each the median over the repetitions
                "solver_loop_s": statistics.median(loops),
                "outside_loop_s": statistics.median(t - w for t, w in zip(times, loops)),
                "steps": res.steps,
                "status": res.status,
                "arrest_time_s": res.arrest_time,
                "cells_per_step": res.cells_per_step,
                "mcups": res.cell_updates / res.wall_time / 1e6,
            }
        rates = []
        for _ in range(max(args.repeat, 1)):
            res = simulate(wet)
            rates.append(res.cell_updates / res.wall_time / 1e6)
        row["wet_kernel_mcups"] = statistics.median(rates)
        row["wet_steps"] = res.steps
        out["threads"][str(n)] = row
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"slumplab bench on {out['machine']} ({out['cpus']} CPUs), numba {out['numba']}")
    print("compile or load per kernel variant: " + ", ".join(
        f"{v} {s:.2f} s" for v, s in out["compile_s"].items()))
    for n, row in out["threads"].items():
        print(f"\n{n} thread(s): fully wet kernel {row['wet_kernel_mcups']:.1f} M cell updates/s "
              f"({row['wet_steps']} steps, 800 x 480 cells)")
        for name, c in row["cases"].items():
            print(f"  {name:11s} {c['status']:9s} time to arrest {c['time_to_arrest_s'] * 1e3:7.1f} ms"
                  f" ({c['outside_loop_s'] * 1e3:.1f} ms outside the solver loop)"
                  f"  (compile/load {c['compile_s']:.2f} s, {c['steps']} steps, "
                  f"{c['cells_per_step']:.0f} cells/step, {c['mcups']:.1f} Mcups, "
                  f"t_arrest {c['arrest_time_s']:.3f} s)")
    return 0


def run_peer(args) -> int:
    """``slumplab bench --peer pyclaw``: the peer comparison of :mod:`validation.studies.peer`."""
    from ..cli import UsageError
    from slumplab.validation.studies.peer import PEER_T_FINAL, PeerUnavailable, compare

    threads = max(args.threads or [2])
    t_final = PEER_T_FINAL if args.peer_time is None else args.peer_time
    if not (t_final > 0 and math.isfinite(t_final)):
        raise UsageError(f"--peer-time must be a positive number of seconds, got {t_final!r}")
    try:
        out = compare(t_final=t_final, threads=threads, repeat=args.repeat)
    except PeerUnavailable as exc:
        raise UsageError(str(exc)) from None
    out["machine"] = f"{platform.machine()} {platform.processor() or ''}".strip()
    out["cpus"] = __import__("os").cpu_count()
    if args.json:
        print(json.dumps(out))
        return 0
    full, win, peer = out["full_grid"], out["windowed"], out["pyclaw"]
    print(f"slumplab bench --peer pyclaw on {out['machine']} ({out['cpus']} CPUs): "
          f"{out['workload']}")
    print(f"  grid {out['nx']} x {out['ny']} cells, dx {out['dx_m'] * 1e3:g} mm, to "
          f"t = {out['t_final_s']:g} s; wall times are medians of {out['repeat']} run(s)")
    matched = out["pyclaw_matched"]
    rows = (
        (f"slumplab, {out['slumplab_threads']} threads, whole grid", full, ""),
        (f"slumplab, {out['slumplab_threads']} threads, active window", win, ""),
        ("slumplab, 1 thread, active window", out["windowed_1_thread"], ""),
        (f"PyClaw {out['clawpack']}, split, CFL 0.9", peer,
         f", {peer['attempts'] - peer['steps']} rejected"),
        (f"PyClaw {out['clawpack']}, unsplit, CFL 0.45", matched,
         f", {matched['attempts'] - matched['steps']} rejected"),
    )
    for label, r, extra in rows:
        print(f"  {label:38s} {r['wall_s']:8.3f} s  {r['steps']:5d} steps{extra}  "
              f"{r['cups'] / 1e6:7.2f} M cell updates/s")
    print(f"  throughput, whole grid stepped (first order both): slumplab / PyClaw = "
          f"{out['throughput_ratio']:.2f}x  (target >= 3x; measured, not asserted)")
    print(f"  time to solution, slumplab active window: PyClaw (fastest: split, CFL 0.9) / "
          f"slumplab = {out['ratio']:.1f}x  (target >= 20x; measured, not asserted); on 1 "
          f"thread {out['ratio_1_thread']:.1f}x; PyClaw matched (unsplit, CFL 0.45) / slumplab "
          f"= {out['ratio_matched']:.1f}x")
    print(f"  depth difference (active-window answer vs PyClaw): mean |dh| over the plane "
          f"{out['depth_l1_difference_m']:.3e} m, {out['depth_l1_relative'] * 100:.2f} % of the "
          f"released volume, max {out['depth_max_difference_m']:.3e} m "
          f"(whole-grid answer: {out['depth_l1_difference_full_grid_m']:.3e} m; against "
          f"PyClaw matched: mean {out['depth_l1_difference_m_matched']:.3e} m, "
          f"{out['depth_l1_relative_matched'] * 100:.2f} %)")
    return 0
