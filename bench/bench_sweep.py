"""Benchmark of sweeps on the ``local`` and ``dask`` executors.

Figures, for a standard small scenario (``--runs`` runs of 1 s simulated each, the paper's
Table 1 at the default 50 kHz output, different drive torques), two workers:

1. what one run costs on a worker: importing the package, compiling the kernels (empty numba
   cache) or loading them (warm cache), simulating 1 s, and writing it (the recording's wall
   time minus the bare simulation's); each in a fresh process, as a worker sees it;
2. runs per minute with ``--executor local`` and with ``--executor dask`` on an already
   running two-worker ``LocalCluster`` on 127.0.0.1, overall (start-up included) and in
   steady state;
3. the scheduling overhead per run in steady state (between the first and the last finished
   run): time per run and worker slot minus the mean run wall time (task shipping, result
   return, manifest writes: everything but recording), the start-up before the first run
   (local: spawning and warming the pool; dask: connecting, registering the warm-up plugin),
   and dask's bare round trip per task (no-op tasks). Target: dask overhead under 10 % of a
   1 s simulated run.

The local and dask sweeps alternate, best of ``--repeats``, to damp a shared machine's noise.

Run: ``python bench/bench_sweep.py [--runs 12] [--repeats 2] [--seconds 1.0]``
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gear_rig_sim.sweeps.sweep import run_sweep

WORKERS = 2

_COSTS = """
import json, sys, tempfile, time
t0 = time.perf_counter()
from gear_rig_sim.model.params import default_params
from gear_rig_sim.recording.batch import record_simulation
from gear_rig_sim.model.channels import samples_in
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.sweeps.runs import warm_up
t1 = time.perf_counter()
warm = warm_up()
seconds = float(sys.argv[1])
params = default_params()
sim = Simulator(params)
t2 = time.perf_counter()
total = samples_in(seconds, sim.sample_period)
done = 0
while done < total:
    n = min(10000, total - done)
    sim.advance(n)
    done += n
t3 = time.perf_counter()
with tempfile.TemporaryDirectory() as scratch:
    record_simulation(params, scratch + "/run.mcap", seconds, catch_signals=False)
    t4 = time.perf_counter()
    import os
    size = os.path.getsize(scratch + "/run.mcap")
print(json.dumps({"import": t1 - t0, "warm_up": warm, "simulate": t3 - t2, "record": t4 - t3, "bytes": size}))
"""


def worker_costs(seconds: float, cold: bool) -> dict[str, float]:
    """One run's costs in a fresh process; ``cold``: with an empty numba cache."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    scratch = tempfile.mkdtemp(prefix="bench-numba-")
    if cold:
        env["NUMBA_CACHE_DIR"] = scratch
    try:
        out = subprocess.run(
            [sys.executable, "-c", _COSTS, str(seconds)], env=env, check=True, capture_output=True, text=True
        ).stdout
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return json.loads(out.strip().splitlines()[-1])


def scenario_file(folder: Path, runs: int, seconds: float) -> Path:
    """The standard small scenario: ``runs`` drive torques, ``seconds`` simulated each."""
    torques = ", ".join(f"{20.0 + i:.1f}" for i in range(runs))
    path = folder / "bench.yaml"
    path.write_text(
        f"name: bench\nduration: {seconds}\nruns: [{{name: r}}]\ngrid: {{load.drive_torque: [{torques}]}}\n"
    )
    return path


class _Stamps:
    """A progress stream that notes when each line arrives (one per finished run)."""

    def __init__(self) -> None:
        self.times: list[float] = []

    def write(self, text: str) -> int:
        self.times.append(time.perf_counter())
        return len(text)

    def flush(self) -> None:
        """Nothing buffered."""

    def isatty(self) -> bool:
        return False


def timed_sweep(scenario: Path, out: Path, **options: Any) -> dict[str, float]:
    """One sweep into a fresh folder: overall and steady-state runs/minute, start-up, overhead.

    Steady state is between the first and the last finished run; its time per run and worker
    slot, minus the mean run wall time, is the overhead per run.
    """
    shutil.rmtree(out, ignore_errors=True)
    stamps = _Stamps()
    started = time.perf_counter()
    result = run_sweep(scenario, out, workers=WORKERS, progress=stamps, **options)  # type: ignore[arg-type]
    elapsed = time.perf_counter() - started
    assert result.ok, [r["message"] for r in result.rows if r["status"] != "done"]
    walls = [float(r["wall_time"]) for r in result.rows]
    runs = len(walls)
    mean = sum(walls) / runs
    finished = stamps.times[1:]  # the first line is written before any run
    slot = WORKERS * (finished[-1] - finished[0]) / (runs - WORKERS)
    shutil.rmtree(out, ignore_errors=True)
    return {
        "elapsed": elapsed,
        "per_minute": 60.0 * runs / elapsed,
        "steady_per_minute": 60.0 * WORKERS / slot,
        "startup": max(0.0, finished[0] - started - mean),
        "mean_run": mean,
        "overhead": slot - mean,
    }


def round_trip(client: Any, tasks: int = 200) -> float:
    """Seconds per no-op task through the scheduler (submit → result on the client)."""
    from distributed import as_completed

    started = time.perf_counter()
    futures = [client.submit(int, i, pure=False) for i in range(tasks)]
    for _ in as_completed(futures):
        pass
    return (time.perf_counter() - started) / tasks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=12, help="runs in the scenario (default 12)")
    parser.add_argument("--seconds", type=float, default=1.0, help="simulated seconds per run (default 1)")
    parser.add_argument("--repeats", type=int, default=2, help="alternated repeats, best kept (default 2)")
    args = parser.parse_args()

    import dask
    from distributed import Client, LocalCluster

    from gear_rig_sim.sweeps.dask_executor import LOOPBACK

    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; {WORKERS} workers, 1 thread each")
    cold, warm = worker_costs(args.seconds, cold=True), worker_costs(args.seconds, cold=False)
    print("\none run on a worker (fresh process):")
    print(f"  import gear_rig_sim               {warm['import']:6.2f} s")
    print(f"  warm-up, empty numba cache        {cold['warm_up']:6.2f} s   (compile; once per worker)")
    print(f"  warm-up, warm numba cache         {warm['warm_up']:6.2f} s   (load; once per worker)")
    print(f"  simulate {args.seconds:g} s                     {warm['simulate']:6.2f} s")
    print(f"  write (record - simulate)         {warm['record'] - warm['simulate']:6.2f} s   "
          f"({warm['bytes'] / 1e6:.1f} MB MCAP)")
    print(f"  record {args.seconds:g} s (the run)             {warm['record']:6.2f} s")

    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        folder = Path(tmp)
        scenario = scenario_file(folder, args.runs, args.seconds)
        (folder / "w").mkdir()
        warmup = scenario_file(folder / "w", 2, 0.01)
        with dask.config.set({"distributed.scheduler.allowed-failures": 0}), LocalCluster(
            n_workers=WORKERS, threads_per_worker=1, silence_logs=logging.ERROR, **LOOPBACK
        ) as cluster, Client(cluster) as client:
            address = cluster.scheduler_address
            run_sweep(warmup, folder / "w-out", executor="dask", scheduler=address, progress=None)
            trip = min(round_trip(client) for _ in range(2))
            local: list[dict[str, float]] = []
            remote: list[dict[str, float]] = []
            for _ in range(args.repeats):
                local.append(timed_sweep(scenario, folder / "local"))
                remote.append(timed_sweep(scenario, folder / "dask", executor="dask", scheduler=address))
    best_local = min(local, key=lambda r: r["elapsed"])
    best_dask = min(remote, key=lambda r: r["elapsed"])
    print(f"\nsweep of {args.runs} runs x {args.seconds:g} s simulated (best of {args.repeats}):")
    for name, r in (("local", best_local), ("dask", best_dask)):
        print(f"  {name:5s}  {r['per_minute']:6.1f} runs/min overall ({r['elapsed']:.2f} s, "
              f"start-up {r['startup']:.2f} s), "
              f"{r['steady_per_minute']:6.1f} runs/min steady; mean run {r['mean_run']:.3f} s; "
              f"overhead {1e3 * r['overhead']:.0f} ms/run = {100 * r['overhead'] / r['mean_run']:.1f} % of a run")
    print(f"  dask round trip per no-op task: {1e3 * trip:.1f} ms")
    target = 0.1 * best_dask["mean_run"]
    verdict = "meets" if best_dask["overhead"] < target else "misses"
    print(f"\ndask overhead {1e3 * best_dask['overhead']:.0f} ms/run {verdict} the target "
          f"(< 10 % of a {args.seconds:g} s simulated run = {1e3 * target:.0f} ms)")


if __name__ == "__main__":
    main()
