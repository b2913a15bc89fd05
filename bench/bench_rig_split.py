"""Where the live rig's main thread spends its CPU: a rig run in this process with timers
(``time.thread_time``) around its parts.

Usage: ``python bench/bench_rig_split.py --backend dds --set initial.state=steady
--set output.sample_rate=50000 --duration 8`` (the arguments of ``gear-rig-sim run``; run it with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID`` of its own).

Prints, as shares of one core over ``Rig.run``'s wall time: the main thread's CPU,
``Simulator.advance`` (the kernel and the sensor chain: what ``kernel_cpu_share`` counts),
``Rig._publish_block`` and within it the messages' building (``MessageSchedule.messages``: the
per-quantity topics, ``~/signals`` and ``/clock`` are packed as CDR there), the CDR of the
messages made from values (``cdr.serialize``: ``~/events``, ``/diagnostics``) and the publish
calls, the rest of the ticks, and the main thread outside the ticks (the spin loop, the
middleware's waits, ``/diagnostics``).
"""

from __future__ import annotations

import runpy
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gear_rig_sim.messages import schedule
from gear_rig_sim.model import simulator
from gear_rig_sim.ros import rig

SPENT = dict.fromkeys(("advance", "publish", "tick", "messages", "serialize", "write", "diagnostics"), 0.0)


def timed(function: Callable[..., Any], key: str) -> Callable[..., Any]:
    """``function`` with its main-thread CPU time added to ``SPENT[key]``."""

    def call(*args: Any, **kwargs: Any) -> Any:
        start = time.thread_time()
        try:
            return function(*args, **kwargs)
        finally:
            if threading.current_thread() is threading.main_thread():
                SPENT[key] += time.thread_time() - start

    return call


def main(argv: Sequence[str]) -> None:
    simulator.Simulator.advance = timed(simulator.Simulator.advance, "advance")  # type: ignore[method-assign]
    rig.Rig._publish_block = timed(rig.Rig._publish_block, "publish")  # type: ignore[method-assign]
    rig.Rig.tick = timed(rig.Rig.tick, "tick")  # type: ignore[method-assign]
    rig.Rig.publish_diagnostics = timed(rig.Rig.publish_diagnostics, "diagnostics")  # type: ignore[method-assign]
    schedule.MessageSchedule.messages = timed(schedule.MessageSchedule.messages, "messages")  # type: ignore[method-assign]
    schedule.cdr.serialize = timed(schedule.cdr.serialize, "serialize")  # type: ignore[attr-defined]
    publish = rig.Rig._publish

    def serialized_first(self: rig.Rig, outgoing: Sequence[schedule.Outgoing]) -> None:
        for item in outgoing:  # the CDR before the publish calls, so that they are timed apart
            item.cdr  # noqa: B018
        timed(publish, "write")(self, outgoing)

    rig.Rig._publish = serialized_first  # type: ignore[method-assign]
    run = rig.Rig.run

    def measured(self: rig.Rig, *args: Any, **kwargs: Any) -> Any:
        wall, cpu = time.monotonic(), time.thread_time()
        try:
            return run(self, *args, **kwargs)
        finally:
            wall, cpu = time.monotonic() - wall, time.thread_time() - cpu
            share = {key: 100.0 * value / wall for key, value in SPENT.items()}
            sys.stderr.write(
                f"split over {wall:.2f} s, % of one core: main thread {100.0 * cpu / wall:.1f}, "
                f"advance {share['advance']:.1f}, publish {share['publish']:.1f} (messages "
                f"{share['messages']:.2f}, CDR {share['serialize']:.2f}, publish calls {share['write']:.2f}), "
                f"rest of the ticks {share['tick'] - share['advance'] - share['publish']:.1f}, "
                f"outside the ticks {100.0 * cpu / wall - share['tick']:.1f} "
                f"(/diagnostics {share['diagnostics']:.2f})\n"
            )

    rig.Rig.run = measured  # type: ignore[method-assign]
    sys.argv = ["gear-rig-sim", *argv]
    runpy.run_module("gear_rig_sim.cli.run", run_name="__main__")


if __name__ == "__main__":
    main(sys.argv[1:])
