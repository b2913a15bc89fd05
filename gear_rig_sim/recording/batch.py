"""Batch recording: the simulator run as fast as it goes, its blocks into the sinks.

:func:`record_simulation` is ``simulate --out FILE.mcap``: the kernel steps one block while the
recorder's writer thread serializes and compresses the previous one. :func:`record_simulations`
records several runs at once, those of one shape advanced in lock step
(:class:`~gear_rig_sim.model.batched.SimulatorBatch`): each sweep worker's group of runs.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gear_rig_sim.errors import GearRigError
from gear_rig_sim.interrupts import StopRequest, stop_on_signals
from gear_rig_sim.messages.schedule import MessageSchedule
from gear_rig_sim.model.params import Parameters
from gear_rig_sim.recording.recorder import ChunkPolicy
from gear_rig_sim.recording.sink import RecorderSink


@dataclass(frozen=True)
class Recording:
    """One run for :func:`record_simulations`: the arguments of :func:`record_simulation`."""

    params: Parameters
    out_path: Path
    duration: float  #: simulated time, s
    labels: Mapping[str, Any] | None = None
    overrides: Mapping[str, Any] | None = None
    config_path: str | Path | None = None


@dataclass(frozen=True)
class RecordResult:
    """What :func:`record_simulation` did."""

    path: Path
    samples: int  #: output samples recorded
    simulated: float  #: simulated time recorded, s
    wall_time: float  #: s
    interrupted: bool  #: SIGINT/SIGTERM ended the run early (the file is still complete)


#: Samples per kernel call in :func:`record_simulation` (50 ms at 50 kHz): small enough that
#: the writer thread, which overlaps the next kernel call, has little left at the end.
BLOCK_SAMPLES = 2500


def _block_step(sink: RecorderSink) -> int:
    """Samples per kernel call for ``sink``: about BLOCK_SAMPLES, in whole messages."""
    per_message = sink.samples_per_message
    return max(per_message, BLOCK_SAMPLES // per_message * per_message)


def record_simulation(
    params: Parameters,
    out_path: str | Path,
    duration: float,
    *,
    labels: Mapping[str, Any] | None = None,
    overrides: Mapping[str, Any] | None = None,
    config_path: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    atomic: bool = False,
    chunks: ChunkPolicy | None = None,
    catch_signals: bool = True,
    extra_sinks: Sequence[Any] = (),
) -> RecordResult:
    """Run the simulator as fast as it goes and record the run (``simulate --out FILE.mcap``).

    Args:
        params: the resolved parameters.
        out_path: the ``.mcap`` file to create (never overwritten).
        duration: simulated time to run, s.
        labels, overrides, config_path: stored in the file (see
            :class:`~gear_rig_sim.recording.sink.RecorderSink`).
        progress: ``progress(done, total)`` in samples, after each block.
        atomic: write under a temporary name, rename when complete.
        chunks: when the recorder closes a chunk (default: 1 s of simulated or wall time).
        catch_signals: SIGINT/SIGTERM stop the run and finish the file (main thread only);
            the result then says ``interrupted``.
        extra_sinks: objects with ``write(block)`` and ``close()`` (e.g. the Rerun viewer) fed
            the same blocks; closed at the end.

    Raises:
        RecorderError: the file cannot be written (unless ``atomic``, what was written is then
            kept as ``<out_path>.incomplete``: see :class:`~gear_rig_sim.recording.recorder.Recorder`).
        SimulationError: the integration failed (the file keeps what was computed, unless
            ``atomic``).
    """
    from gear_rig_sim.model.channels import samples_in
    from gear_rig_sim.model.simulator import Simulator

    # the sensor chain computes only what the recording's messages read (unless a sink reads more)
    sim = Simulator(params, kept=None if extra_sinks else MessageSchedule(params).kept_rows())
    total = samples_in(duration, sim.sample_period)
    sink = RecorderSink(
        out_path, params, labels=labels, overrides=overrides, config_path=config_path, atomic=atomic, chunks=chunks
    )
    step = _block_step(sink)
    started = time.perf_counter()
    done = 0
    try:
        stop = StopRequest()
        with stop_on_signals(stop.set) if catch_signals else contextlib.nullcontext(), sink:
            while done < total and not stop.is_set():
                n = min(step, total - done)
                block = sim.advance(n)
                sink.write(block, sim.take_events())
                for extra in extra_sinks:
                    extra.write(block)
                done += n
                if progress is not None:
                    progress(done, total)
    finally:
        for extra in extra_sinks:
            extra.close()
    return RecordResult(
        sink.path, done, done * sim.sample_period, time.perf_counter() - started, stop.is_set()
    )


def record_simulations(recordings: Sequence[Recording], *, atomic: bool = True) -> list[RecordResult | GearRigError]:
    """Record each run of ``recordings`` as :func:`record_simulation` does (``atomic``, no
    signals caught), the runs of one shape and length advanced together in lock step, up to
    LANES at a time: each file holds the messages its run recorded on its own, bit for bit.

    Returns, per run, its result or the error that ended it (a bad file, a failed integration:
    the other runs go on; an ``atomic`` run that failed leaves no file).
    """
    from gear_rig_sim.model.batched import shape_of
    from gear_rig_sim.model.channels import samples_in
    from gear_rig_sim.model.lockstep import LANES
    from gear_rig_sim.model.simulator import Simulator

    results: dict[int, RecordResult | GearRigError] = {}
    groups: dict[tuple[Any, ...], list[tuple[int, Simulator, RecorderSink, int]]] = {}
    for i, run in enumerate(recordings):
        try:
            sim = Simulator(run.params, kept=MessageSchedule(run.params).kept_rows())
            sink = RecorderSink(run.out_path, run.params, labels=run.labels, overrides=run.overrides,
                                config_path=run.config_path, atomic=atomic)
        except GearRigError as error:
            results[i] = error
            continue
        step = _block_step(sink)
        total = samples_in(run.duration, sim.sample_period)
        groups.setdefault((shape_of(sim), total, step), []).append((i, sim, sink, total))
    for (_, total, step), members in groups.items():
        for start in range(0, len(members), LANES):
            together = members[start : start + LANES]
            if len(together) > 1:
                results.update(_record_together(together, total, step))
                continue
            i = together[0][0]  # a run of its own shape: the single-run kernel (no lanes to fill)
            run = recordings[i]
            try:
                results[i] = record_simulation(run.params, run.out_path, run.duration, labels=run.labels,
                                               overrides=run.overrides, config_path=run.config_path, atomic=atomic,
                                               catch_signals=False)
            except GearRigError as error:
                results[i] = error
    return [results[i] for i in range(len(recordings))]


def _record_together(
    members: list[tuple[int, Any, RecorderSink, int]], total: int, step: int
) -> dict[int, RecordResult | GearRigError]:
    """The runs ``members`` (index, simulator, sink, samples), one shape and ``total`` samples,
    through one :class:`~gear_rig_sim.model.batched.SimulatorBatch` in blocks of ``step``."""
    from gear_rig_sim.model.batched import SimulatorBatch

    results: dict[int, RecordResult | GearRigError] = {}
    started = time.perf_counter()
    open_sinks: dict[int, RecorderSink] = {}
    for i, _, sink, _ in members:
        try:
            sink.open()
            open_sinks[i] = sink
        except GearRigError as error:
            results[i] = error
    lanes = [i for i, _, _, _ in members if i in open_sinks]
    if not lanes:
        return results
    batch = SimulatorBatch([sim for i, sim, _, _ in members if i in open_sinks])
    done = 0
    try:
        while done < total and open_sinks:
            n = min(step, total - done)
            for i, sim, block in zip(lanes, batch.simulators, batch.advance(n), strict=True):
                if i not in open_sinks:
                    continue
                try:
                    if isinstance(block, GearRigError):
                        raise block
                    open_sinks[i].write(block, sim.take_events())
                except GearRigError as error:
                    open_sinks.pop(i).__exit__(type(error), error, error.__traceback__)
                    results[i] = error
            done += n
    finally:  # an exception leaving (SIGTERM in a worker): no run is left half written
        leaving = sys.exc_info()
        for i in list(open_sinks):
            open_sinks.pop(i).__exit__(*leaving)
    wall = (time.perf_counter() - started) / max(1, len(lanes))  # each run's share of the group's
    sinks = {i: sink for i, _, sink, _ in members}
    for i, sim in zip(lanes, batch.simulators, strict=True):
        results.setdefault(i, RecordResult(sinks[i].path, done, done * sim.sample_period, wall, False))
    return results
