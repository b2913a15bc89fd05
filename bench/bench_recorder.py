"""Benchmark of the MCAP recorder on batch runs.

Figures, at the default 50 kHz output with every channel:

1. samples per second the recorder writes on its own (pre-computed blocks, file finished);
2. file size per simulated second (all topics, zstd chunks);
3. the slowdown recording adds to a batch run: wall time of ``record_simulation`` over the
   wall time of the same simulation without recording (same parameters, same duration,
   alternated, best of N to damp the noise of a shared machine). Target: under 20 %.

Also printed: process CPU time of both (on a machine with a free core the writer thread
overlaps the kernel; CPU time shows the total work), the figures per zstd level, and the file
size per simulated second for each ``output.channels`` choice of ``--channels`` (the ratio to
all channels in the same run).

Run: ``python bench/bench_recorder.py [--seconds S] [--repeats N] [--levels 1,-1,3]
[--channels "all;contract;t,accel_t,tachometer"]``
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gear_rig_sim.model.channels import samples_in
from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.recording.batch import BLOCK_SAMPLES, record_simulation
from gear_rig_sim.recording.mcapfile import ZSTD_LEVEL
from gear_rig_sim.recording.sink import RecorderSink


def _cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _plain_run(seconds: float) -> tuple[float, float]:
    """The batch run without recording: (wall s, CPU s)."""
    params = default_params()
    wall, cpu = time.perf_counter(), _cpu()
    sim = Simulator(params)
    total = samples_in(seconds, sim.sample_period)
    done = 0
    while done < total:
        n = min(BLOCK_SAMPLES, total - done)
        sim.advance(n)
        done += n
    return time.perf_counter() - wall, _cpu() - cpu


def _recorded_run(seconds: float, folder: Path, level: int) -> tuple[float, float, int]:
    """The same run, recorded: (wall s, CPU s, file bytes)."""
    path = folder / f"run_{time.monotonic_ns()}.mcap"
    params = default_params()
    wall, cpu = time.perf_counter(), _cpu()
    if level == ZSTD_LEVEL:
        record_simulation(params, path, seconds, catch_signals=False)
    else:
        sim = Simulator(params)
        total = samples_in(seconds, sim.sample_period)
        with RecorderSink(path, params, zstd_level=level) as sink:
            done = 0
            while done < total:
                n = min(BLOCK_SAMPLES, total - done)
                sink.write(sim.advance(n))
                done += n
    result = time.perf_counter() - wall, _cpu() - cpu, path.stat().st_size
    path.unlink()
    return result


def _writer_throughput(seconds: float, folder: Path, level: int) -> float:
    """Samples per second the recorder alone writes (blocks computed beforehand)."""
    params = default_params()
    sim = Simulator(params)
    total = samples_in(seconds, sim.sample_period)
    blocks = [sim.advance(min(BLOCK_SAMPLES, total - k)) for k in range(0, total, BLOCK_SAMPLES)]
    path = folder / "throughput.mcap"
    start = time.perf_counter()
    with RecorderSink(path, params, zstd_level=level) as sink:
        for block in blocks:
            sink.write(block)
    elapsed = time.perf_counter() - start
    path.unlink()
    return total / elapsed


def _size_with(channels: str, seconds: float, folder: Path) -> int:
    """Bytes of a recorded run with ``output.channels = channels``."""
    path = folder / f"channels_{time.monotonic_ns()}.mcap"
    record_simulation(default_params().with_overrides({"output.channels": channels}), path, seconds,
                      catch_signals=False)
    size = path.stat().st_size
    path.unlink()
    return size


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=3.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=5, help="alternated runs of each kind")
    parser.add_argument("--levels", default=f"{ZSTD_LEVEL}", help="zstd levels to measure, e.g. 1,-1,3")
    parser.add_argument("--channels", default="all;contract;t,accel_t,tachometer",
                        help="output.channels choices to size, separated by ';'")
    args = parser.parse_args(argv)
    levels = [int(x) for x in args.levels.split(",")]
    params = default_params()
    print(f"recorder benchmark: {params.output.sample_rate:g} Hz, all channels, "
          f"{args.seconds:g} s simulated per run, best of {args.repeats}, {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        _recorded_run(0.02, folder, ZSTD_LEVEL)  # warm: numba cache, serializers
        for level in levels:
            plain, recorded = [], []
            for _ in range(args.repeats):
                plain.append(_plain_run(args.seconds))
                recorded.append(_recorded_run(args.seconds, folder, level))
            wall0 = min(p[0] for p in plain)
            cpu0 = min(p[1] for p in plain)
            wall1 = min(r[0] for r in recorded)
            cpu1 = min(r[1] for r in recorded)
            size = recorded[0][2]
            rate = _writer_throughput(args.seconds, folder, level)
            default = " (default)" if level == ZSTD_LEVEL else ""
            print(f"\nzstd level {level}{default}")
            print(f"  recorder alone:        {rate / 1e6:.2f} M samples/s "
                  f"({rate / params.output.sample_rate:.1f}x real time at 50 kHz)")
            print(f"  file size:             {size / args.seconds / 1e6:.2f} MB per simulated second")
            print(f"  batch run, no record:  {wall0:.3f} s wall, {cpu0:.3f} s CPU")
            print(f"  batch run, recorded:   {wall1:.3f} s wall, {cpu1:.3f} s CPU")
            verdict = "OK" if wall1 / wall0 < 1.2 else "ABOVE TARGET"
            print(f"  slowdown (wall):       {wall1 / wall0:.3f}x  (+{(wall1 / wall0 - 1) * 100:.0f} %, "
                  f"target < +20 %: {verdict})")
            print(f"  extra CPU:             {cpu1 / cpu0:.3f}x")
        choices = args.channels.split(";")
        sizes = {choice: _size_with(choice, args.seconds, folder) for choice in choices}
        print(f"\nfile size per output.channels choice (zstd level {ZSTD_LEVEL}):")
        for choice, size in sizes.items():
            print(f"  {choice:28s} {size / args.seconds / 1e6:6.2f} MB per simulated second "
                  f"({size / sizes[choices[0]]:.3f} of {choices[0]})")
        smallest = min(sizes.values()) / sizes[choices[0]]
        print(f"target: a chosen subset writes a fraction of {choices[0]}: smallest {smallest:.3f} -> "
              f"{'met' if smallest < 0.5 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
