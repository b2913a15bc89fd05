"""Benchmark of the fault options: prints figures, asserts nothing.

    .venv/bin/python bench/bench_faults.py [--baseline SRC] [--rounds N] [--seconds S]

ns per Newmark step (CPU time, best of ``rounds`` interleaved fresh processes, each the best
of 5 runs of S simulated seconds after a 0.05 s warm-up) of the ``new`` model with every
fault off and with each fault option on. ``--baseline SRC`` also times the paper's case with
the package found in the source tree SRC (e.g. ``git archive`` of an earlier commit), in the
same rounds, so that the faults-off speed can be compared on a noisy machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES: dict[str, dict[str, object]] = {
    "paper (faults off)": {},
    "crack 0.5": {"fault.type": "crack", "fault.severity": 0.5},
    "pitting 5 um": {"fault.type": "pitting", "fault.profile_error": 5e-6},
    "backlash": {"backlash.enabled": True},
    "noise + AA x4": {"sensor.noise_density": 0.05, "sensor.oversampling": 4},
}
TIMER = r"""
import json, sys, time
from gear_rig_sim.ros.params_file import load_params
from gear_rig_sim.model.simulator import Simulator
params = load_params(None, {"initial.state": "steady", **json.loads(sys.argv[1])})
sim = Simulator(params)
sim.run(0.05)
best = float("inf")
for _ in range(5):
    start = time.process_time()
    block = sim.run(float(sys.argv[2]))
    best = min(best, (time.process_time() - start) / (len(block) * params.decimation))
print(best * 1e9)
"""


def time_case(src: Path, overrides: dict[str, object], seconds: float) -> float:
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run(
        [sys.executable, "-c", TIMER, json.dumps(overrides), str(seconds)],
        env=env, capture_output=True, text=True, check=True,
    )
    return float(out.stdout.split()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="source tree of the model to compare with")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=0.1)
    args = parser.parse_args()
    best: dict[str, float] = {}
    for _ in range(args.rounds):
        if args.baseline is not None:
            value = time_case(args.baseline, {}, args.seconds)
            best["baseline: paper"] = min(best.get("baseline: paper", value), value)
        for name, overrides in CASES.items():
            value = time_case(ROOT, overrides, args.seconds)
            best[name] = min(best.get(name, value), value)
    for name, value in best.items():
        print(f"{name:24s} {value:7.1f} ns/step")


if __name__ == "__main__":
    main()
