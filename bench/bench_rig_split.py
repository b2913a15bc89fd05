"""Where the live rig's main thread spends its CPU: a rig run in this process with timers
(``time.thread_time``) around its parts.

Usage: ``python bench/bench_rig_split.py --backend dds --set initial.state=steady
--set output.sample_rate=50000 --duration 8`` (the arguments of ``gear-rig-sim run``; run it with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID`` of its own).

``--client rclpy`` (or ``dds``, first) starts a client node in a process of its own that watches
the rig as ``bench_node.py``'s does (``~/signals``, ``/clock``, ``~/joint_states``,
``/diagnostics``), in the rig's ``ROS_DOMAIN_ID``: the middleware's work for a subscriber counts.

Prints, as shares of one core over the ticks from 2 s after the first to the last (start-up and
discovery left out): the process's CPU and its other threads', the main thread's CPU,
``Simulator.advance`` (the kernel and the sensor chain: what ``kernel_cpu_share`` counts),
``Rig._publish_block`` and within it the messages' building (``MessageSchedule.messages``: the
per-quantity topics, ``~/signals`` and ``/clock`` are packed as CDR there), the CDR of the
messages made from values (``cdr.serialize``: ``~/events``, ``/diagnostics``) and the publish
calls, the rest of the ticks, and the main thread outside the ticks (the spin loop, the
middleware's waits, ``/diagnostics``).
"""

from __future__ import annotations

import os
import runpy
import subprocess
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

#: s of ticks before the window opens (start-up and discovery left out, as bench_node.py does)
WARM_UP = 2.0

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


def watch(kind: str, seconds: float) -> None:
    """A client node of ``kind`` watching the rig for ``seconds`` s (the ``--watch`` process)."""
    sys.path.insert(0, str(ROOT / "test"))
    from rig_helpers import make_client

    client = make_client(kind, int(os.environ.get("ROS_DOMAIN_ID") or 0))  # the rig's domain
    time.sleep(seconds)
    client.close()


def main(argv: Sequence[str]) -> None:
    argv = list(argv)
    watcher = None
    if argv[:1] == ["--client"]:
        kind, argv = argv[1], argv[2:]
        watcher = subprocess.Popen([sys.executable, __file__, "--watch", kind, "3600"])
        time.sleep(1.0)  # the client node exists before the rig starts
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
    timed_tick = rig.Rig.tick
    window: dict[str, float] = {}

    def windowed_tick(self: rig.Rig, final: bool = False) -> None:
        """The tick, and the window's ends: from WARM_UP s after the first tick to the last."""
        now = time.monotonic()
        if "first" not in window:
            window["first"] = now
        elif "wall" not in window and now - window["first"] >= WARM_UP:
            window.update(wall=now, cpu=time.thread_time(), process=time.process_time())
            SPENT.update(dict.fromkeys(SPENT, 0.0))
        timed_tick(self, final)
        window.update(end_wall=time.monotonic(), end_cpu=time.thread_time(), end_process=time.process_time())

    rig.Rig.tick = windowed_tick  # type: ignore[method-assign]
    run = rig.Rig.run

    def measured(self: rig.Rig, *args: Any, **kwargs: Any) -> Any:
        try:
            return run(self, *args, **kwargs)
        finally:
            if "wall" not in window:
                sys.stderr.write(f"no split: the run was shorter than the {WARM_UP:g} s warm-up\n")
            else:
                wall = window["end_wall"] - window["wall"]
                cpu = window["end_cpu"] - window["cpu"]
                process = window["end_process"] - window["process"]
                share = {key: 100.0 * value / wall for key, value in SPENT.items()}
                sys.stderr.write(
                    f"split over {wall:.2f} s of ticks, % of one core: process {100.0 * process / wall:.1f} "
                    f"(outside advance {100.0 * process / wall - share['advance']:.1f}; other threads "
                    f"{100.0 * (process - cpu) / wall:.2f}), main thread {100.0 * cpu / wall:.1f}, "
                    f"advance {share['advance']:.1f}, publish {share['publish']:.1f} (messages "
                    f"{share['messages']:.2f}, CDR {share['serialize']:.2f}, publish calls {share['write']:.2f}), "
                    f"rest of the ticks {share['tick'] - share['advance'] - share['publish']:.1f}, "
                    f"outside the ticks {100.0 * cpu / wall - share['tick']:.1f} "
                    f"(/diagnostics {share['diagnostics']:.2f})\n"
                )

    rig.Rig.run = measured  # type: ignore[method-assign]
    sys.argv = ["gear-rig-sim", *argv]
    try:
        runpy.run_module("gear_rig_sim.cli.run", run_name="__main__")
    finally:
        if watcher is not None:
            watcher.terminate()
            watcher.wait(30.0)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--watch"]:
        watch(sys.argv[2], float(sys.argv[3]))
    else:
        main(sys.argv[1:])
