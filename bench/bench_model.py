"""Benchmark of the gear model kernel: prints figures, asserts nothing.

    .venv/bin/python bench/bench_model.py [--seconds S] [--repeats N] [--baseline REV]

For each model at the default dt = 1e-6 s: ns per Newmark step (best of N repeats of S
simulated seconds, steady running after a 0.05 s warm-up) and the real-time factor; then the
JIT start-up in fresh processes (cold: empty numba cache; warm: the cache just written); then
the slow NumPy reference of the same step (gear_rig_sim.paper.reference) as the in-run baseline.

``--baseline REV`` also compares the kernel with the one of git revision REV (any layout of the
package since the first release): the two trees run in alternating fresh processes, each with a
numba cache of its own, and the median ns/step of each is printed with their ratio.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.paper.reference import ReferenceModel, reference_initial, reference_step

STARTUP = """
import time
from pathlib import Path
t0 = time.perf_counter()
from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.simulator import Simulator
sim = Simulator(default_params())
sim.advance(10)
print(time.perf_counter() - t0)
"""


def kernel_ns_per_step(model: str, seconds: float, repeats: int) -> tuple[float, float]:
    params = default_params()
    sim = Simulator(params, model)
    sim.run(0.05)
    best = float("inf")
    iters0 = sim.iterations
    steps_total = 0
    for _ in range(repeats):
        start = time.perf_counter()
        block = sim.run(seconds)
        elapsed = time.perf_counter() - start
        steps = len(block) * params.decimation
        steps_total += steps
        best = min(best, elapsed / steps)
    return best * 1e9, (sim.iterations - iters0) / steps_total


def startup_seconds(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", STARTUP], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


#: Run in a fresh process with one tree on sys.path: ns per step of each repeat, one per line.
TREE_PROBE = """
import sys, time
sys.path.insert(0, sys.argv[1])
try:
    from gear_rig_sim.model.params import default_params
    from gear_rig_sim.model.simulator import Simulator
except ImportError:  # the flat layout of the first releases
    from gear_rig_sim.params import default_params
    from gear_rig_sim.simulator import Simulator
seconds, repeats = float(sys.argv[2]), int(sys.argv[3])
params = default_params()
sim = Simulator(params, "new")
sim.run(0.05)
for _ in range(repeats):
    start = time.perf_counter()
    n = len(sim.run(seconds))
    print((time.perf_counter() - start) / (n * params.decimation) * 1e9)
"""


def tree_ns_per_step(tree: str, cache: str, seconds: float, repeats: int) -> list[float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    out = subprocess.run(
        [sys.executable, "-c", TREE_PROBE, tree, str(seconds), str(repeats)],
        env=env, capture_output=True, text=True, check=True,
    )
    return [float(line) for line in out.stdout.split()]


#: Repeats per process of ``--baseline``: many short ones, so some fall between other jobs' bursts.
REPEATS_PER_ROUND = 8


def compare_with(revision: str, seconds: float, rounds: int) -> None:
    """Median ns/step of the ``new`` model here and at ``revision``, alternating processes."""
    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as scratch:
        base = Path(scratch) / "baseline"
        base.mkdir()
        archive = subprocess.run(["git", "-C", str(root), "archive", revision, "gear_rig_sim"],
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
        trees = {
            f"baseline {revision}": (str(base), f"{scratch}/cache-base"),
            "this tree": (str(root), f"{scratch}/cache"),
        }
        times: dict[str, list[float]] = {name: [] for name in trees}
        for tree, cache in trees.values():
            tree_ns_per_step(tree, cache, 0.01, 1)  # compile once, outside the timing
        for _ in range(rounds):
            for name, (tree, cache) in trees.items():
                times[name] += tree_ns_per_step(tree, cache, seconds, REPEATS_PER_ROUND)
    print(f"new model, {rounds} alternating rounds x {REPEATS_PER_ROUND} repeats of {seconds} s simulated, ns/step:")
    medians = {name: statistics.median(values) for name, values in times.items()}
    for name, values in times.items():
        print(f"  {name:<24} median {medians[name]:7.1f}  (min {min(values):.1f}, max {max(values):.1f})")
    before, after = medians[f"baseline {revision}"], medians["this tree"]
    lowest = min(times["this tree"]) / min(times[f"baseline {revision}"])
    print(f"  this tree / baseline: {after / before:.3f} of the median, {lowest:.3f} of the minimum "
          f"({'faster' if after < before else 'slower'}; the minimum is the least disturbed by other jobs)")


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
    parser.add_argument("--rounds", type=int, default=5, help="alternating rounds of --baseline")
    args = parser.parse_args()
    if args.baseline:
        compare_with(args.baseline, args.seconds, args.rounds)
    dt = default_params().integrator.dt
    print(f"dt = {dt:g} s, {args.repeats} x {args.seconds} s simulated per model, best repeat")
    print(f"{'model':<10} {'ns/step':>9} {'real-time factor':>17} {'Newton it/step':>15} "
          f"{'reference ns/step':>18} {'speed-up':>9}")
    for model in ("new", "previous", "torsional"):
        ns, iters = kernel_ns_per_step(model, args.seconds, args.repeats)
        ref_ns = reference_ns_per_step(model, args.reference_steps)
        print(f"{model:<10} {ns:9.1f} {dt * 1e9 / ns:17.1f} {iters:15.3f} {ref_ns:18.0f} {ref_ns / ns:9.0f}")
    with tempfile.TemporaryDirectory() as cache:
        cold = startup_seconds(cache)
        warm = startup_seconds(cache)
    print(f"start-up to the first samples: cold (compiling) {cold:.2f} s, warm (numba cache hot) {warm:.2f} s")


if __name__ == "__main__":
    main()
