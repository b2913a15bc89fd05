"""Benchmark of the gear model kernel: prints figures, asserts nothing.

    .venv/bin/python bench/bench_model.py [--seconds S] [--repeats N] [--baseline REV]

For each model at the default dt = 1e-6 s: ns per Newmark step (best and median of N repeats
of S simulated seconds, steady running after a 0.05 s warm-up, the output samples included)
against the performance target (60 ns/step for ``new``, median) and the real-time factor; the
plain C anchor of the ``new`` model (bench/anchor.py: ``cc -O3``, fixed-point Newmark corrector,
the same parameters, warm-up and repeats) and the new model's ns/step over the anchor's; then the
JIT start-up in fresh processes (cold: empty numba cache; warm: the cache just written); then
the slow NumPy reference of the same step (gear_rig_sim.model.reference) as the in-run baseline.

``--batch K[,K...]`` measures the lock-step kernel (issue 31, gear_rig_sim.model.lockstep): K
runs of Table 1 and of config/realistic.yaml (loads or speeds apart, every second one cracked)
in one call of ``advance_lanes`` against the same kernel calls of the single-run kernel one
after another; the states are compared bit for bit, the throughput ratio is the median of
alternating pairs. Then the same for the Newmark steps alone (no output samples in either
kernel), and the bound this sets: the single-run kernel's time with its samples over the lock
step's steps alone (what the lock step would reach if its samples cost nothing).

``--baseline REV`` also compares the kernel with the one of git revision REV (the package
layout of model/ since the architecture sweep): both trees are loaded in one process (the
baseline renamed), bursts of each alternate, and the median of the pair-by-pair ratios is
printed (the drift of this shared machine cancels within a pair).
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from anchor import AnchorUnavailable, anchor_ns_per_step

from gear_rig_sim.model import dynamics as dyn
from gear_rig_sim.model import lockstep
from gear_rig_sim.model.channels import N_CHANNELS
from gear_rig_sim.model.lockstep import advance_lanes
from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.reference import ReferenceModel, reference_initial, reference_step
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.ros.params_file import load_params

STARTUP = """
import time
from pathlib import Path
t0 = time.perf_counter()
from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.channels import N_CHANNELS
from gear_rig_sim.model.lockstep import advance_lanes
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.ros.params_file import load_params
sim = Simulator(default_params())
sim.advance(10)
print(time.perf_counter() - t0)
"""


def kernel_ns_per_step(model: str, seconds: float, repeats: int) -> tuple[float, float, float]:
    """(best, median) ns per step of ``repeats`` runs of ``seconds`` s, and Newton iterations per step."""
    params = default_params()
    sim = Simulator(params, model)
    sim.run(0.05)
    times = []
    iters0 = sim.iterations
    steps_total = 0
    for _ in range(repeats):
        start = time.perf_counter()
        block = sim.run(seconds)
        elapsed = time.perf_counter() - start
        steps = len(block) * params.decimation
        steps_total += steps
        times.append(elapsed / steps * 1e9)
    return min(times), statistics.median(times), (sim.iterations - iters0) / steps_total


def startup_seconds(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", STARTUP], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


#: The performance target for the ``new`` model at the defaults, ns per Newmark step (median).
TARGET_NS = 60.0

#: Run in one fresh process holding both trees (the baseline renamed gear_rig_sim_baseline): for
#: each pair, ns per step of a burst of each, the order alternating; one pair per line.
PAIRED_PROBE = """
import importlib, sys, time
sys.path[:0] = [sys.argv[1], sys.argv[2]]
sims = []
for package in ("gear_rig_sim_baseline", "gear_rig_sim"):
    overrides = dict(item.split("=", 1) for item in sys.argv[5:])
    params = importlib.import_module(package + ".model.params").from_flat(overrides)
    sim = importlib.import_module(package + ".model.simulator").Simulator(params, "new")
    sim.run(0.05)
    sims.append((sim, params.decimation))
seconds, pairs = float(sys.argv[3]), int(sys.argv[4])
for k in range(pairs):
    row = [0.0, 0.0]
    for i in ((0, 1) if k % 2 == 0 else (1, 0)):
        sim, decimation = sims[i]
        start = time.perf_counter()
        n = len(sim.run(seconds))
        row[i] = (time.perf_counter() - start) / (n * decimation) * 1e9
    print(*row)
"""


def compare_with(revision: str, seconds: float, pairs: int, overrides: list[str]) -> None:
    """The ``new`` model's ns/step here and at ``revision`` in one process, burst against burst.

    The machine's speed drifts by up to 2x within a minute (other jobs, CPU steal); two bursts
    a few milliseconds apart see the same speed, so the ratio of each pair cancels the drift and
    its median is the before/after figure.
    """
    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as scratch:
        archive = subprocess.run(["git", "-C", str(root), "archive", revision, "gear_rig_sim"],
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", scratch], input=archive, check=True)
        base = Path(scratch) / "gear_rig_sim_baseline"
        (Path(scratch) / "gear_rig_sim").rename(base)
        for source in base.rglob("*.py"):
            source.write_text(re.sub(r"\bgear_rig_sim\b", "gear_rig_sim_baseline", source.read_text()))
        out = subprocess.run(
            [sys.executable, "-c", PAIRED_PROBE, scratch, str(root), str(seconds), str(pairs), *overrides],
            capture_output=True, text=True, check=True,
        )
    rows = [tuple(float(x) for x in line.split()) for line in out.stdout.splitlines()]
    before, after = [r[0] for r in rows], [r[1] for r in rows]
    ratios = sorted(b / a for a, b in rows)
    quartiles = statistics.quantiles(ratios, n=4)
    setting = " ".join(overrides) or "the defaults"
    print(f"new model at {setting}, {pairs} pairs of {seconds} s bursts in one process, ns/step (median, min):")
    print(f"  baseline {revision:<15} {statistics.median(before):7.1f} {min(before):7.1f}")
    print(f"  this tree {'':<14} {statistics.median(after):7.1f} {min(after):7.1f}")
    print(f"  this tree / baseline, pair by pair: median {statistics.median(ratios):.3f} "
          f"(quartiles {quartiles[0]:.3f}-{quartiles[2]:.3f})")


def batch_runs(config: str | None, k: int) -> list[Any]:
    """``k`` runs of ``config`` (None: Table 1) with loads (or speeds) 10 % apart and seeds of
    their own, every second one with a 50 % crack, each advanced 0.01 s past its start."""
    base = load_params(config, {})
    key = "drive.speed" if base.drive.mode == "speed" else "load.drive_torque"
    value = base.drive.speed if key == "drive.speed" else base.load.drive_torque
    sims = []
    for r in range(k):
        overrides: dict[str, Any] = {key: value * (1.0 + 0.1 * r), "sensor.seed": r}
        if r % 2:
            overrides.update({"fault.type": "crack", "fault.tooth": 3, "fault.severity": 0.5})
        sim = Simulator(base.with_overrides(overrides))
        sim.run(0.01)
        sims.append(sim)
    return sims


def lockstep_ratio(config: str | None, k: int, seconds: float, pairs: int) -> tuple[float, float, float, float, bool]:
    """The lock-step kernel (gear_rig_sim.model.lockstep.advance_lanes) against the single-run
    kernel (dynamics.advance) on the same ``k`` runs and the same inputs (the drive's factors
    and the schedules of one kernel call of ``seconds`` s): bursts of each alternating,
    ``pairs`` pairs. Returns (median and best ratio of the single-run kernels' time over the
    lock step's, ns per run-step of each (median), the share of the lane steps the single-run
    kernel took inside the lock step, whether every state came out bit-identical)."""
    sims = batch_runs(config, k)
    n = round(seconds / sims[0].sample_period)
    calls = [sim._kernel_call(n) for sim in sims]
    over, samples = calls[0].over, calls[0].samples
    decimation, period, code = sims[0]._decimation // over, sims[0].sample_period / over, sims[0]._code
    scales = np.array([call.scale for call in calls]) if calls[0].scale.size else np.empty((k, 0))
    none, slots = np.empty((k, 0)), np.zeros(k, dtype=np.int64)
    raw = np.empty((N_CHANNELS, samples))
    raws = np.empty((k, N_CHANNELS, samples))

    def single() -> list[np.ndarray]:
        states = [sim._state.copy() for sim in sims]
        for state, sim, call in zip(states, sims, calls, strict=True):
            dyn.advance(state, sim._constants.copy(), code, sim._torque, samples, decimation, raw, 0, period,
                        call.scale, dyn_empty, 0, over, dyn_empty)
        return states

    def together() -> tuple[np.ndarray, int]:
        states = np.array([sim._state for sim in sims])
        constants = np.array([sim._constants for sim in sims])
        torques = np.array([sim._torque for sim in sims])
        alone = advance_lanes(states, constants, code, torques, samples, decimation, raws, 0, period, scales, none,
                              slots, over, none)[3]
        return states, alone

    dyn_empty = np.empty(0)
    steps = samples * decimation * k
    median, best, single_ns, lockstep_ns, expected, (got, alone) = alternating(single, together, pairs, steps)
    same = all(np.array_equal(a, b) for a, b in zip(expected, got, strict=True))
    return median, best, single_ns, lockstep_ns, alone / steps, same


def alternating(single: Callable[[], Any], together: Callable[[], Any], pairs: int,
                steps: int) -> tuple[float, float, float, float, Any, Any]:
    """``single()`` against ``together()``, each first in turn, ``pairs`` times after a call of
    each (compile or load). Returns (median and best ratio of the single time over the together
    time, pair by pair, the median ns per run-step of each over ``steps`` run-steps a call, the
    last result of each)."""
    single(), together()
    ratios, single_ns, together_ns = [], [], []
    results: dict[str, Any] = {}
    for pair in range(pairs):
        times = {}
        for name, call in ((("single", single), ("together", together)) if pair % 2 == 0
                           else (("together", together), ("single", single))):
            start = time.perf_counter()
            results[name] = call()
            times[name] = time.perf_counter() - start
        ratios.append(times["single"] / times["together"])
        single_ns.append(times["single"] / steps * 1e9)
        together_ns.append(times["together"] / steps * 1e9)
    return (statistics.median(ratios), max(ratios), statistics.median(single_ns), statistics.median(together_ns),
            results["single"], results["together"])


def steps_alone_ratio(config: str | None, k: int, steps: int, pairs: int) -> tuple[float, float, float, float, bool]:
    """The Newmark steps alone, without output samples, in both kernels: ``steps`` steps of
    each of the ``k`` runs of :func:`batch_runs` by the single-run kernel's step loop
    (``dynamics.newmark_steps``) one run after another, against the lock step's
    (``lockstep._lane_steps``, its lanes set up as ``advance_lanes`` sets them). Returns (median
    and best ratio of alternating pairs, ns per run-step of each (median), whether every state
    came out bit-identical). The lock step's steps alone bound its throughput: with output
    samples that cost it nothing, it could not beat the single-run kernel by more than the
    single-run kernel's time with its samples over this."""
    sims = batch_runs(config, k)
    code, dt, lanes = sims[0]._code, sims[0]._constants[dyn.C_DT], lockstep.LANES
    constants = np.array([sim._constants for sim in sims])
    torques = np.array([sim._torque for sim in sims])

    def single() -> list[np.ndarray]:
        states = [sim._state.copy() for sim in sims]
        for state, sim in zip(states, sims, strict=True):
            dyn.newmark_steps(state, sim._constants.copy(), code, sim._torque, dt, steps, 1.0)
        return states

    def together() -> np.ndarray:
        st, new = np.zeros(dyn.N_STATE * lanes), np.zeros(dyn.N_STATE * lanes)
        lc = np.zeros(lockstep.N_LANE_ROWS * lanes)
        for j, sim in enumerate(sims):
            st[j::lanes] = sim._state
            lockstep._set_lane_constants(lc, constants[j], j)
            lockstep._set_lane_drive(lc, constants[j], j, torques[j], 1.0)
        mid, ok, work = np.zeros(lockstep.N_MID_ROWS * lanes), np.zeros(lanes, dtype=np.bool_), np.zeros(dyn.N_STATE)
        st = lockstep._lane_steps(st, new, mid, lc, constants.copy(), torques, np.ones(k), k, code, dt, steps, ok,
                                  work)[2]
        return np.array([st[j::lanes] for j in range(k)])

    median, best, single_ns, lockstep_ns, expected, got = alternating(single, together, pairs, steps * k)
    same = all(np.array_equal(a, b) for a, b in zip(expected, got, strict=True))
    return median, best, single_ns, lockstep_ns, same


def reference_ns_per_step(model: str, steps: int) -> float:
    params = default_params()
    ref = ReferenceModel(params, model)
    state = reference_initial(ref, np.zeros(6), np.zeros(6), params.load.drive_torque)
    start = time.perf_counter()
    for _ in range(steps):
        state = reference_step(ref, state, params.load.drive_torque, params.integrator.dt)
    return (time.perf_counter() - start) / steps * 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=0.1, help="simulated seconds per repeat")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--reference-steps", type=int, default=300)
    parser.add_argument("--baseline", metavar="REV", help="also compare with the kernel of git revision REV")
    parser.add_argument("--pairs", type=int, default=60, help="burst pairs of --baseline")
    parser.add_argument("--batch", metavar="K[,K...]", help="also measure K runs advanced in lock step")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="parameter overrides of the --baseline comparison (e.g. fault.type=crack)")
    args = parser.parse_args()
    if args.baseline:
        compare_with(args.baseline, args.seconds, args.pairs, args.set)
    for k in (int(x) for x in args.batch.split(",")) if args.batch else ():
        for config in (None, str(Path(__file__).resolve().parents[1] / "config" / "realistic.yaml")):
            median, best, single_ns, lockstep_ns, alone, same = lockstep_ratio(config, k, 0.02, 15)
            name = Path(config).name if config else "Table 1"
            print(f"{k} runs of {name} in lock step: {lockstep_ns:.1f} ns per run-step against "
                  f"the single-run kernel's {single_ns:.1f}: throughput {median:.2f}x (median of 15 alternating "
                  f"pairs of 0.02 s calls; best {best:.2f}x; goal >= 2x); steps the single-run kernel took "
                  f"inside: {alone:.2%}; states bit-identical: {same}")
            s_median, s_best, s_single, s_lockstep, s_same = steps_alone_ratio(config, k, 20000, 15)
            print(f"  the steps alone (no output samples in either kernel): {s_lockstep:.1f} ns per run-step "
                  f"against {s_single:.1f}: {s_median:.2f}x (best {s_best:.2f}x; states bit-identical: {s_same}); "
                  f"bound with output samples free in lock step: {single_ns / s_lockstep:.2f}x")
    dt = default_params().integrator.dt
    print(f"dt = {dt:g} s, {args.repeats} x {args.seconds} s simulated per model, best repeat")
    print(f"{'model':<10} {'ns/step':>9} {'median':>8} {'real-time factor':>17} {'Newton it/step':>15} "
          f"{'reference ns/step':>18} {'speed-up':>9}")
    medians, bests = {}, {}
    for model in ("new", "previous", "torsional"):
        bests[model], medians[model], iters = kernel_ns_per_step(model, args.seconds, args.repeats)
        ns = bests[model]
        ref_ns = reference_ns_per_step(model, args.reference_steps)
        print(f"{model:<10} {ns:9.1f} {medians[model]:8.1f} {dt * 1e9 / ns:17.1f} {iters:15.3f} {ref_ns:18.0f} "
              f"{ref_ns / ns:9.0f}")
    print(f"target: new model <= {TARGET_NS:g} ns/step (median): {medians['new']:.1f} -> "
          f"{'met' if medians['new'] <= TARGET_NS else 'NOT met'}")
    try:
        c_best, c_median = anchor_ns_per_step(default_params(), args.seconds, args.repeats)
        print(f"C anchor (cc -O3, new model, fixed-point Newmark; bench/anchor.py): {c_best:.1f} ns/step best, "
              f"{c_median:.1f} median; new model / C anchor: {medians['new'] / c_median:.2f}x (median), "
              f"{bests['new'] / c_best:.2f}x (best)")
    except AnchorUnavailable as error:
        print(f"C anchor: not measured ({error})")
    with tempfile.TemporaryDirectory() as cache:
        cold = startup_seconds(cache)
        warm = startup_seconds(cache)
    print(f"start-up to the first samples: cold (compiling) {cold:.2f} s, warm (numba cache hot) {warm:.2f} s")


if __name__ == "__main__":
    main()
