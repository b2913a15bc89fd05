"""Benchmark of the gear model kernel: prints figures, asserts nothing.

    .venv/bin/python bench/bench_model.py [--seconds S] [--repeats N]

For each model at the default dt = 1e-6 s: ns per Newmark step (best of N repeats of S
simulated seconds, steady running after a 0.05 s warm-up) and the real-time factor; then the
JIT start-up in fresh processes (cold: empty numba cache; warm: the cache just written); then
the slow NumPy reference of the same step (gear_rig_sim.paper.reference) as the in-run baseline.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.paper.reference import ReferenceModel, reference_initial, reference_step

STARTUP = """
import time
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
    args = parser.parse_args()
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
