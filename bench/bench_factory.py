"""Benchmark of the dataset factory: labelled 1 s runs written as MCAP by ``gear-rig-sim sweep``.

Usage: ``python bench/bench_factory.py [--runs 100] [--workers 2] [--channels all] [--config FILE]``

1. Where one run's time goes, in process and warm (CPU seconds of one 1 s run at 50 kHz): the
   kernel, the sensor chain (noise, anti-alias filter, housing, tachometer), building and
   serializing the messages (CDR), zstd compression of their bytes, and the rest of a recorded
   run (``record_simulation``'s CPU time minus those: MCAP framing, file writes, threads);
2. end to end: ``gear-rig-sim sweep`` of a scaled grid of the diagnosis scenario's kind
   (healthy, crack 25/50/75 %, chip 30 %; loads 15-45 N m; seeds) with ``--workers``
   processes; runs per minute, and the time 1000 such runs would take at that rate;
3. against the plain C anchor (bench/anchor.py): the anchor's time for one healthy 1 s run of
   the same parameters (45 N m, from their steady state; steps x its ns/step) spread over the
   workers, against the sweep's wall time per run (goal <= 0.7), the anchor run right after
   each of ``--anchor-pairs`` sweeps and the ratio taken pair by pair (the machine's speed
   drifts by up to 1.5x between minutes). The anchor has no speed
   controller and no brake: with a file that drives in speed mode the line says so instead.

``--config FILE`` (e.g. ``config/realistic.yaml``) makes the runs on that parameter file (the
scenario's ``base:``) with its own sensor chain; the loads are then the brake's torque where the
file drives in speed mode. Without it, the paper's Table 1 with noise and the 4x anti-alias chain.

``--baseline REV`` runs the same sweep with the package of git revision REV too (unpacked by
``git archive``, its own numba cache), the two trees alternating ``--rounds`` times, and prints
the runs per minute of each and their ratio: the before/after under the same machine drift.

Target: 1000 runs in at most 3 minutes on 2 cores (333 runs per minute).
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from anchor import AnchorUnavailable, run_anchor

from gear_rig_sim.messages.schedule import MessageSchedule
from gear_rig_sim.model.channels import samples_in
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.recording.batch import BLOCK_SAMPLES, record_simulation
from gear_rig_sim.recording.mcapfile import ZSTD_LEVEL
from gear_rig_sim.ros.params_file import load_params

FAULTS = {
    "healthy": {},
    "crack25": {"fault.type": "crack", "fault.tooth": 3, "fault.severity": 0.25},
    "crack50": {"fault.type": "crack", "fault.tooth": 3, "fault.severity": 0.5},
    "crack75": {"fault.type": "crack", "fault.tooth": 3, "fault.severity": 0.75},
    "chip30": {"fault.type": "chip", "fault.tooth": 3, "fault.severity": 0.3},
}
LOADS = (15.0, 25.0, 35.0, 45.0)
SHARED = {"initial.state": "steady", "sensor.noise_density": 0.05, "sensor.oversampling": 4}


def _cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def shared(config: Path | None) -> dict[str, object]:
    """The settings common to every run: Table 1's noise and 4x chain, or the file's own."""
    return {"initial.state": "steady"} if config is not None else dict(SHARED)


def load_key(config: Path | None) -> str:
    """The grid's load: the drive torque, or the brake's in speed mode."""
    speed = config is not None and load_params(config, {}).drive.mode == "speed"
    return "load.brake_torque" if speed else "load.drive_torque"


def breakdown(channels: str, folder: Path, config: Path | None = None) -> dict[str, float]:
    """CPU seconds per stage of one 1 s run (crack 50 %, 45 N m)."""
    import zstandard

    overrides = {**shared(config), **FAULTS["crack50"], "output.channels": channels, load_key(config): LOADS[-1]}
    params = load_params(config, overrides)
    record_simulation(params, folder / "warm.mcap", 0.02, catch_signals=False)  # numba cache, serializers
    sim = Simulator(params, kept=MessageSchedule(params).kept_rows())  # as record_simulation makes it
    sensors = sim._sensors
    process, spent = sensors.process, [0.0]

    def timed(raw, first):  # type: ignore[no-untyped-def]
        start = time.process_time()
        try:
            return process(raw, first)
        finally:
            spent[0] += time.process_time() - start

    sensors.process = timed  # type: ignore[method-assign]
    total = samples_in(1.0, sim.sample_period)
    start = time.process_time()
    blocks = [sim.advance(min(BLOCK_SAMPLES, total - k)) for k in range(0, total, BLOCK_SAMPLES)]
    simulate = time.process_time() - start
    schedule = MessageSchedule(params)
    tick = params.samples_per_tick
    start = time.process_time()
    payload = []
    index = 0
    for block in blocks:
        for a in range(0, block.data.shape[1], tick):
            for item in schedule.messages(block.data[:, a : a + tick], index + a):
                payload.append(item.cdr)
        index += block.data.shape[1]
    serialize = time.process_time() - start
    joined = b"".join(payload)
    start = time.process_time()
    zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress(joined)
    compress = time.process_time() - start
    start = _cpu()
    record_simulation(params, folder / "run.mcap", 1.0, catch_signals=False)
    recorded = _cpu() - start
    size = (folder / "run.mcap").stat().st_size
    kernel = simulate - spent[0]
    rest = recorded - simulate - serialize - compress
    return {"kernel": kernel, "sensor chain": spent[0], "serialize": serialize, "compress": compress,
            "rest of the recorded run": rest, "recorded run (CPU)": recorded, "file MB": size / 1e6}


def scenario(runs: int, channels: str, folder: Path, config: Path | None = None) -> Path:
    seeds = max(1, round(runs / (len(FAULTS) * len(LOADS))))
    lines = ["name: factory", "description: dataset factory benchmark", "duration: 1.0"]
    lines += [f"base: {config.resolve()}"] if config is not None else []
    lines += ["set:"] + [f"  {k}: {v}" for k, v in {**shared(config), "output.channels": channels}.items()]
    lines += ["grid:", f"  {load_key(config)}: {list(LOADS)}", f"  sensor.seed: {list(range(1, seeds + 1))}", "runs:"]
    for name, overrides in FAULTS.items():
        body = ", ".join(f"{k}: {v}" for k, v in overrides.items())
        lines.append(f"  - {{name: {name}, labels: {{fault: {name}}}" + (f", set: {{{body}}}}}" if body else "}"))
    path = folder / "factory.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def anchor_seconds_per_run(config: Path | None) -> float | None:
    """Seconds the C anchor takes for one healthy 1 s run of the factory's parameters at 45 N m
    from their steady state (steps x ns per step); ``None`` where the file drives in speed mode."""
    params = load_params(config, {**shared(config), "load.drive_torque": LOADS[-1]})
    if params.drive.mode == "speed":
        return None
    sim = Simulator(params)  # its steady start state, passed to the anchor as numbers
    run = run_anchor(params, 1.0, 0.0, params.decimation, [*sim.positions(), *sim.velocities()])
    return run.steps * run.ns_per_step * 1e-9


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def sweep_rate(tree: Path, path: Path, out: Path, workers: int) -> tuple[float, float]:
    """Runs per minute of ``gear-rig-sim sweep`` of ``path`` with the package in ``tree``, and
    the CPU seconds per run of the sweep's processes (pool start-up included): on a machine that
    others share, the CPU time is the steadier figure."""
    start, cpu = time.perf_counter(), _children_cpu()
    done = subprocess.run(
        [sys.executable, "-m", "gear_rig_sim.cli", "sweep", str(path), "--out", str(out), "--workers", str(workers)],
        cwd=tree, capture_output=True, text=True, check=False,
    )
    wall, cpu = time.perf_counter() - start, _children_cpu() - cpu
    if done.returncode != 0:
        raise RuntimeError(f"the sweep of {tree} failed:\n{done.stderr}")
    runs = len(list(out.glob("*.mcap")))
    return runs / wall * 60.0, cpu / runs


def compare_with(revision: str, path: Path, folder: Path, workers: int, rounds: int) -> None:
    """The sweep's runs per minute here and at ``revision``, alternating."""
    base = folder / "baseline"
    base.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", revision, "gear_rig_sim"],
                             capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
    trees = {f"baseline {revision}": base, "this tree": ROOT}
    warm = folder / "warm.yaml"
    warm.write_text(path.read_text().replace("duration: 1.0", "duration: 0.02"))
    for name, tree in trees.items():  # compile (or load) each tree's kernels outside the timing
        sweep_rate(tree, warm, folder / f"warm-{name.split()[0]}", workers)
    rates: dict[str, list[float]] = {name: [] for name in trees}
    cpus: dict[str, list[float]] = {name: [] for name in trees}
    for k in range(rounds):
        for name, tree in trees.items():
            rate, cpu = sweep_rate(tree, path, folder / f"{name.split()[0]}-{k}", workers)
            rates[name].append(rate)
            cpus[name].append(cpu)
    print(f"same sweep, {rounds} alternating rounds, runs per minute (wall) and CPU seconds per run:")
    for name in trees:
        rate, cpu = statistics.median(rates[name]), statistics.median(cpus[name])
        print(f"  {name:<24} median {rate:6.1f}  ({', '.join(f'{v:.0f}' for v in rates[name])});"
              f"  CPU median {cpu:.3f} s per run ({', '.join(f'{v:.3f}' for v in cpus[name])})"
              f" = {120.0 / cpu:.0f} runs per minute on 2 free cores")
    base = f"baseline {revision}"
    ratio = statistics.median(rates["this tree"]) / statistics.median(rates[base])
    print(f"  this tree / baseline: {ratio:.2f}x the runs per minute (wall), "
          f"{statistics.median(cpus[base]) / statistics.median(cpus['this tree']):.2f}x by CPU per run")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100, help="about this many runs (a whole grid)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--channels", default="all", help="output.channels of the runs (all, contract, names)")
    parser.add_argument("--config", type=Path, help="the runs' parameter file (default: the paper's Table 1)")
    parser.add_argument("--baseline", metavar="REV", help="also run the sweep with the package of git revision REV")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds of --baseline")
    parser.add_argument("--anchor-pairs", type=int, default=3,
                        help="sweeps of this tree, each followed by the C anchor's run (the ratio pair by pair)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        stages = breakdown(args.channels, folder, args.config)
        where = args.config or "Table 1, noise, 4x FIR"
        print(f"one 1 s run ({where}; crack 50 %, 45 N m, output.channels={args.channels}), CPU seconds, warm:")
        for name, value in stages.items():
            print(f"  {name:26s} {value:7.3f}")
        path = scenario(args.runs, args.channels, folder, args.config)
        if args.baseline:
            compare_with(args.baseline, path, folder, args.workers, args.rounds)
        rates, cpus, ratios, anchors = [], [], [], []
        for k in range(args.anchor_pairs):
            out = folder / f"out-{k}"
            rate, cpu = sweep_rate(ROOT, path, out, args.workers)
            rates.append(rate)
            cpus.append(cpu)
            try:
                anchor_s = anchor_seconds_per_run(args.config)
            except AnchorUnavailable as error:
                print(f"C anchor: not measured ({error})")
                break
            if anchor_s is None:
                print("C anchor: not comparable (the file drives in speed mode; the anchor has no speed controller)")
                break
            anchors.append(anchor_s)
            ratios.append(60.0 / rate / (anchor_s / args.workers))
        count = len(list(out.glob("*.mcap")))
        rate, cpu = statistics.median(rates), statistics.median(cpus)
        print(f"gear-rig-sim sweep: {count} runs with {args.workers} workers: {rate:.0f} runs per minute "
              f"(start-up of the pool included; median of {len(rates)}: {', '.join(f'{v:.0f}' for v in rates)}); "
              f"{cpu:.3f} CPU s per run: {120.0 / cpu:.0f} runs per minute on 2 free cores")
        print(f"1000 runs at that rate: {1000 / rate:.1f} min; target <= 3 min (333 runs per minute): "
              f"{'met' if rate >= 1000 / 3 else 'NOT met'}")
        if ratios:
            ratio = statistics.median(ratios)
            print(f"C anchor (cc -O3), measured right after each sweep: {statistics.median(anchors):.3f} s per 1 s run "
                  f"({', '.join(f'{v:.3f}' for v in anchors)}); sweep wall per run / (C anchor per run / workers), "
                  f"pair by pair: median {ratio:.2f} ({', '.join(f'{v:.2f}' for v in ratios)}); goal <= 0.7: "
                  f"{'met' if ratio <= 0.7 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
