"""Benchmark of a sweep as ML users load it: export throughput and the memory of windows.

Figures, for a sweep of ``--runs`` runs of ``--seconds`` simulated each (the paper's Table 1
at the default 50 kHz output, every channel, healthy and cracked runs at several loads):

1. the baseline, same run: reading the whole sweep with ``dataset.load`` (every sample
   decoded), samples/s;
2. ``gear-rig-sim export`` throughput, samples/s (all channels), Parquet (zstd) and HDF5
   (uncompressed, and gzip 1), and each as a fraction of the baseline read;
3. the peak Python heap (tracemalloc: NumPy's buffers included) of iterating every window of
   two channels over the sweep, against the peak of loading the whole sweep into memory (the
   baseline a user without windows has), over the sweep and over one of its runs, and the
   peak of opening the catalogue. Windows read one chunk of a file at a time (the recorder
   closes a chunk every second recorded), so their peak is that of a chunk whatever the
   sweep's size (the same over one run as over all); the whole load's grows with the sweep.

Run: ``python bench/bench_catalogue.py [--runs 4] [--seconds 0.5] [--sweep DIR]`` (``--sweep``
reuses a finished sweep folder instead of recording one).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gear_rig_sim.recording import dataset, tabular
from gear_rig_sim.recording.catalogue import open_sweep
from gear_rig_sim.sweeps.sweep import run_sweep

MIB = 2**20


def scenario_file(folder: Path, runs: int, seconds: float) -> Path:
    """Healthy and cracked runs at ``runs // 2`` brake torques (at least one of each)."""
    loads = ", ".join(f"{5.0 + i:.1f}" for i in range(max(1, runs // 2)))
    path = folder / "bench.yaml"
    path.write_text(
        f"name: bench_catalogue\nduration: {seconds}\nruns:\n"
        "  - {name: healthy, labels: {fault: none}}\n"
        "  - {name: cracked, labels: {fault: crack}, set: {fault.type: crack, fault.tooth: 3, fault.severity: 0.5}}\n"
        f"grid: {{load.brake_torque: [{loads}]}}\n"
    )
    return path


def peak(action: Callable[[], Any]) -> tuple[float, Any]:
    """(peak traced heap while ``action`` runs, MiB; its result)."""
    tracemalloc.start()
    try:
        result = action()
        return tracemalloc.get_traced_memory()[1] / MIB, result
    finally:
        tracemalloc.stop()


def timed(action: Callable[[], Any]) -> tuple[float, Any]:
    started = time.perf_counter()
    result = action()
    return time.perf_counter() - started, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--runs", type=int, default=4)
    parser.add_argument("--seconds", type=float, default=0.5)
    parser.add_argument("--sweep", type=Path, help="a finished sweep folder to use instead of recording one")
    parser.add_argument("--length", type=int, default=4096, help="window length, samples")
    parser.add_argument("--hop", type=int, default=2048, help="window hop, samples")
    args = parser.parse_args()
    import h5py  # noqa: F401 - imported before the clocks start
    import pandas  # noqa: F401
    import pyarrow.parquet  # noqa: F401

    scratch = Path(tempfile.mkdtemp(prefix="bench-catalogue-"))
    try:
        folder = args.sweep
        if folder is None:
            folder = scratch / "sweep"
            made, result = timed(lambda: run_sweep(scenario_file(scratch, args.runs, args.seconds), folder,
                                                   workers=2, progress=None))
            assert result.ok
            print(f"sweep: {len(result.rows)} runs of {args.seconds} s recorded in {made:.1f} s")
        open_s, (open_peak, sweep) = timed(lambda: peak(lambda: open_sweep(folder)))
        with sweep:
            samples = tabular.total_samples(sweep)
            channels = tabular.channels_of(sweep, None)
            size = samples * len(channels) * 8 / MIB
            print(f"sweep: {len(sweep.runs)} runs, {samples} samples x {len(channels)} channels "
                  f"({size:.0f} MiB as float64); catalogue opened (every file verified) in {open_s:.1f} s, "
                  f"peak heap {open_peak:.1f} MiB")

            def load_all() -> int:
                kept = [dataset.load(run.dataset.path) for run in sweep.runs.values()]  # as a user would keep them
                return sum(len(ds) for ds in kept)

            read_s, read_n = timed(load_all)
            baseline = read_n / read_s
            print(f"baseline: dataset.load of the whole sweep: {baseline:,.0f} samples/s ({read_s:.2f} s)")
            for name, write in (
                ("parquet", lambda out: tabular.write_parquet(sweep, out, channels)),
                ("hdf5", lambda out: tabular.write_hdf5(sweep, out, channels)),
                ("hdf5 gzip 1", lambda out: tabular.write_hdf5(sweep, out, channels, gzip=1)),
            ):
                out = scratch / f"sweep.{'parquet' if name == 'parquet' else 'h5'}"
                seconds, _ = timed(lambda write=write, out=out: write(out))
                rate = samples / seconds
                print(f"export {name}: {rate:,.0f} samples/s ({seconds:.2f} s, {out.stat().st_size / MIB:.1f} MiB, "
                      f"{len(channels)} channels): {rate / baseline:.2f} x the baseline read")
            whole_peak, _ = peak(load_all)
            first = next(iter(sweep.runs))

            def every_window(runs: list[str] | None) -> int:
                return sum(1 for _ in sweep.windows(["accel_x", "accel_y"], args.length, args.hop, runs=runs))

            one_peak, _ = peak(lambda: every_window([first]))
            window_peak, count = peak(lambda: every_window(None))
            assert count == sweep.count_windows(args.length, args.hop)
            print(f"windows: {count} of {args.length} samples, hop {args.hop}, 2 channels: peak heap "
                  f"{window_peak:.1f} MiB over the sweep, {one_peak:.1f} MiB over one run; loading the whole sweep: "
                  f"{whole_peak:.1f} MiB ({whole_peak / window_peak:.1f} x the windows')")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
