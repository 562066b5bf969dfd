"""chain4 benchmark: accuracy and speed of one 2 s simulation of ``inversim.models.chain4``.

Run ``python benchmarks/chain4.py`` (a table) or ``python benchmarks/chain4.py --json``.

For each setting of a ladder (adaptive dopri5 with ``rtol`` = 10^(-k/2), ``atol`` =
``rtol`` x 1e-2; fixed-step rk4, srk46 -- the stabilized six-stage fourth-order method -- and
dopri5 with steps 2 s / n) it measures

* the tip error: Euclidean distance (m) of the free end of bar 4 at t = 2 s from the
  reference (an independent minimal-coordinate solution);
* the max-reaction error: ``|max |F_joint0| - 20.8805855456 N|``, the maximum taken on a
  1e-5 s grid over 0.96-0.976 s (the peak is at 0.96827 s) in a separate run with the same
  settings (the grid is served by dense output, so it does not change the steps);
* the wall time of ``simulate(compiled, 2.0, ..., t_eval=[2.0])``: the median of
  ``--repeats`` runs after one warm-up run.  ``compiled = build().compile()`` is done once and
  reused, so the time is that of ``simulate`` alone (assembly of the initial state, the
  numba-compiled stepping loop, the outputs at t = 2 s);
* the right-hand-side evaluations (``result.counters["rhs_evaluations"]``).

It then picks (a) the cheapest setting (lowest median time) with tip error <= 1e-6 m and
(b) the cheapest with tip error <= 1e-10 m, and times fresh processes that import inversim,
build and compile chain4 and finish one run with setting (a), the numba cache warm (one
untimed process first), as the median of ``--fresh-runs`` processes (time.perf_counter around
subprocess.run).

Everything runs single-threaded (thread variables set to 1); ``--cpu N`` pins to CPU N.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import _common

_common.single_threaded()  # before numpy / numba are imported

import numpy as np  # noqa: E402

from inversim.engine import simulate  # noqa: E402
from inversim.models.chain4 import build, tip  # noqa: E402

T_END = 2.0
TIP_REFERENCE = (-0.039247693279803, -0.151827136838600)  # m, bar 4's free end at t = 2 s
REACTION_REFERENCE = 20.8805855456  # N, max |joint-0 reaction|
REACTION_PEAK_TIME = 0.96827  # s
PEAK_GRID = np.round(np.arange(0.96, 0.976 + 5e-6, 1e-5), 10)  # s, 1601 points

BOUND_CHEAP = 1e-6  # m
BOUND_TIGHT = 1e-10  # m
TARGETS = {"cheapest_1e-6_s": 1.5e-3, "tight_1e-10_s": 10e-3, "fresh_process_s": 1.0}
COMPARISON = {  # same machine and problem, tip error <= 1e-6 m (from the issue)
    "mujoco_rk4_s": 1.7e-3,
    "exudyn_implicit_s": 37e-3,
}

ATOL_FACTOR = 1e-2  # atol = rtol * ATOL_FACTOR for the adaptive runs
RTOLS = tuple(10.0 ** (-k / 2) for k in range(2, 17))  # 1e-1 ... 1e-8
STEP_DIVISIONS = (80, 90, 100, 125, 160, 200, 250, 320, 400, 500, 640, 800, 1000)  # 2 s / n
FIXED_METHODS = ("rk4", "srk46", "dopri5")
QUICK_RTOLS = (1e-3, 1e-5)
QUICK_DIVISIONS = {"rk4": (250, 500), "srk46": (100,), "dopri5": (400,)}


def settings(quick: bool) -> list[dict]:
    """The ladder of simulate() keyword sets, adaptive first."""
    rtols = QUICK_RTOLS if quick else RTOLS
    out = [{"method": "dopri5", "rtol": float(f"{r:.3g}"),
            "atol": float(f"{r * ATOL_FACTOR:.3g}")} for r in rtols]
    for method in FIXED_METHODS:
        divisions = QUICK_DIVISIONS[method] if quick else STEP_DIVISIONS
        out += [{"method": method, "step": T_END / n} for n in divisions]
    return out


def label(kw: dict) -> str:
    if not kw:
        return "simulate() defaults"
    if "step" in kw:
        return f"{kw['method']} fixed h={kw['step'] * 1e3:.4g} ms"
    return f"{kw['method']} rtol={kw['rtol']:.3g} atol={kw['atol']:.3g}"


def measure(compiled, kw: dict, repeats: int) -> dict:
    """Errors, counters and (for successful runs) the timing of one setting."""
    entry = {"label": label(kw), "method": kw["method"], "adaptive": "step" not in kw,
             "rtol": kw.get("rtol"), "atol": kw.get("atol"), "step_s": kw.get("step")}
    r = simulate(compiled, T_END, t_eval=[T_END], **kw)
    entry.update(status=r.status, message=r.message,
                 rhs_evaluations=int(r.counters["rhs_evaluations"]),
                 steps=int(r.counters["steps"]),
                 rejected_steps=int(r.counters["rejected_steps"]))
    if not r.success or r.t.size == 0:
        entry.update(tip_error_m=None, max_reaction_error_N=None, time=None)
        return entry
    entry["tip_error_m"] = float(np.hypot(*(tip(r)[-1] - TIP_REFERENCE)))

    g = simulate(compiled, T_END, t_eval=PEAK_GRID, **kw)
    if g.success and g.t.size == PEAK_GRID.size:
        mag = g.reaction("joint0")["magnitude"].to_numpy()
        i = int(np.argmax(mag))
        entry["max_reaction_N"] = float(mag[i])
        entry["max_reaction_time_s"] = float(PEAK_GRID[i])
        entry["max_reaction_error_N"] = float(abs(mag[i] - REACTION_REFERENCE))
    else:
        entry["max_reaction_error_N"] = None

    entry["time"] = _common.repeat(
        lambda: simulate(compiled, T_END, t_eval=[T_END], **kw), repeats=repeats, warmup=1)
    return entry


def cheapest(entries: list[dict], bound: float) -> dict | None:
    ok = [e for e in entries if e["time"] is not None and e["tip_error_m"] is not None
          and e["tip_error_m"] <= bound]
    if not ok:
        return None
    best = min(ok, key=lambda e: e["time"]["median_s"])
    return {"bound_m": bound, **best}


FRESH_CHILD = """\
import json, time
t0 = time.perf_counter()
import inversim
from inversim.engine import simulate
from inversim.models.chain4 import build
t1 = time.perf_counter()
compiled = build().compile()
t2 = time.perf_counter()
r = simulate(compiled, 2.0, t_eval=[2.0], **{kw})
t3 = time.perf_counter()
assert r.success, r.message
print(json.dumps({{"import_s": t1 - t0, "build_compile_s": t2 - t1, "simulate_s": t3 - t2}}))
"""


def fresh_process(kw: dict, runs: int) -> dict:
    """Median wall time of whole processes: import, build, compile, first chain4 run."""
    code = FRESH_CHILD.format(kw=repr(kw))
    env = _common.single_threaded(dict(os.environ))
    stats, outputs = _common.time_subprocess([sys.executable, "-c", code], repeats=runs,
                                             warmup=1, env=env)
    inner = [json.loads(o.strip().splitlines()[-1]) for o in outputs]
    stats["setting"] = label(kw)
    stats["inside_child_median_s"] = {
        k: float(np.median([d[k] for d in inner])) for k in inner[0]}
    stats["measures"] = ("time.perf_counter around subprocess.run of `python -c` that imports "
                         "inversim, builds and compiles chain4 and simulates 2 s with the "
                         "setting; one untimed process first so the numba cache is warm")
    return stats


def verdicts(cheap, tight, fresh) -> dict:
    def ok(x, target):
        return None if x is None else bool(x <= target)

    return {
        **TARGETS,
        "comparison_at_1e-6": COMPARISON,
        "met": {
            "cheapest_1e-6": ok(cheap and cheap["time"]["median_s"], TARGETS["cheapest_1e-6_s"]),
            "tight_1e-10": ok(tight and tight["time"]["median_s"], TARGETS["tight_1e-10_s"]),
            "fresh_process": ok(fresh and fresh["median_s"], TARGETS["fresh_process_s"]),
        },
    }


def _e(x) -> str:
    return "-" if x is None else f"{x:.2e}"


def report_text(out: dict) -> str:
    lines = [f"chain4 benchmark, {out['machine']['date']}",
             f"machine: {out['machine']['summary']}",
             f"load average (1/5/15 min): start {out['load_average']['start']}, "
             f"end {out['load_average']['end']}",
             f"timed: {out['timed']}", ""]
    rows = []
    for e in out["settings_tried"]:
        t = e["time"]
        rows.append([e["label"], e["status"], _e(e["tip_error_m"]),
                     _e(e["max_reaction_error_N"]), e["rhs_evaluations"],
                     _common.fmt_seconds(t and t["median_s"]),
                     f"{_common.fmt_seconds(t['min_s'])}-{_common.fmt_seconds(t['max_s'])}"
                     if t else "-"])
    lines.append(_common.table(rows, ["setting", "status", "tip err m", "Fmax err N", "rhs",
                                      "median", "min-max"]))
    lines.append("")
    for key, target in (("cheapest_1e-6", "cheapest_1e-6_s"), ("tight_1e-10", "tight_1e-10_s")):
        e = out[key]
        if e is None:
            lines.append(f"{key}: no setting reached the bound")
            continue
        lines.append(f"{key}: {e['label']}: {_common.fmt_seconds(e['time']['median_s'])} "
                     f"median of {e['time']['runs']} (target "
                     f"{_common.fmt_seconds(TARGETS[target])}), tip error "
                     f"{e['tip_error_m']:.2e} m, max-reaction error "
                     f"{_e(e['max_reaction_error_N'])} N, {e['rhs_evaluations']} rhs evaluations")
    f = out["fresh_process_s"]
    if f is not None:
        inner = ", ".join(f"{k} {_common.fmt_seconds(v)}"
                          for k, v in f["inside_child_median_s"].items())
        lines.append(f"fresh process ({f['setting']}): {_common.fmt_seconds(f['median_s'])} "
                     f"median of {f['runs']} (target {_common.fmt_seconds(1.0)}); "
                     f"inside: {inner}")
    lines.append(f"for scale (issue, same machine, <= 1e-6 m): MuJoCo RK4 "
                 f"{_common.fmt_seconds(COMPARISON['mujoco_rk4_s'])}, Exudyn implicit "
                 f"{_common.fmt_seconds(COMPARISON['exudyn_implicit_s'])}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ap.add_argument("--repeats", type=int, default=21,
                    help="timed runs per setting after one warm-up (default 21)")
    ap.add_argument("--fresh-runs", type=int, default=None,
                    help="timed fresh processes after one warm-up (default 7, --quick 2)")
    ap.add_argument("--quick", action="store_true", help="a few settings only (smoke test)")
    ap.add_argument("--cpu", type=int, default=None, help="pin to this CPU (and children)")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    fresh_runs = args.fresh_runs if args.fresh_runs is not None else (2 if args.quick else 7)
    if fresh_runs < 1:
        ap.error("--fresh-runs must be >= 1")
    pinned = _common.pin_to_cpu(args.cpu)
    load_start = _common.load_average()
    started = time.perf_counter()

    compiled = build().compile()
    entries = []
    for kw in settings(args.quick):
        entries.append(measure(compiled, kw, args.repeats))
        if not args.json:
            e = entries[-1]
            print(f"  {e['label']}: {e['status']}, tip error {_e(e['tip_error_m'])}, "
                  f"{_common.fmt_seconds(e['time'] and e['time']['median_s'])}",
                  file=sys.stderr)
    cheap = cheapest(entries, BOUND_CHEAP)
    tight = cheapest(entries, BOUND_TIGHT)
    fresh_kw = ({k: v for k, v in (("method", cheap["method"]), ("rtol", cheap["rtol"]),
                                   ("atol", cheap["atol"]), ("step", cheap["step_s"]))
                 if v is not None} if cheap else {})
    fresh = fresh_process(fresh_kw, fresh_runs)

    machine = _common.machine()
    machine["pinned_cpus"] = pinned
    out = {
        "benchmark": "chain4",
        "machine": machine,
        "load_average": {"start": load_start, "end": _common.load_average()},
        "timed": ("simulate(compiled, 2.0, t_eval=[2.0], **setting) only; compiled = "
                  "build().compile() once and reused; median of repeats after 1 warm-up, "
                  "gc disabled during each call"),
        "reference": {"tip_m": TIP_REFERENCE, "max_reaction_N": REACTION_REFERENCE,
                      "max_reaction_time_s": REACTION_PEAK_TIME,
                      "tip_error": "Euclidean distance of bar 4's free end at t = 2 s",
                      "max_reaction_error": "|max over 0.96-0.976 s (1e-5 s grid) of "
                                            "|joint-0 reaction| - reference|"},
        "repeats": args.repeats,
        "quick": args.quick,
        "atol_rule": f"adaptive: atol = rtol * {ATOL_FACTOR:g}",
        "settings_tried": entries,
        "cheapest_1e-6": cheap,
        "tight_1e-10": tight,
        "fresh_process_s": fresh,
        "targets": verdicts(cheap, tight, fresh),
        "benchmark_wall_s": time.perf_counter() - started,
    }
    if args.json:
        _common.print_json(out)
    else:
        print(report_text(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
