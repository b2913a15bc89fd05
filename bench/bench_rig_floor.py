"""The live rig's floor: what any rig with this interface pays outside the kernel on this host.

``bench_node.py`` measures the rig's CPU share outside the kernel (the process's CPU less the
ticking thread's CPU in ``Simulator.advance``). This benchmark measures the same figure, watched
by the same client, for three loops that do less than the rig, each in a process of its own
named ``gear_rig`` and publishing on the rig's topics with their QoS, at the rig's defaults
(Table 1, 50 kHz output, 100 Hz ticks, 500 samples a tick):

1. ``kernel``: ``Simulator.advance`` each tick, then a sleep to the next tick;
2. ``middleware``: 1, then the tick's 8 messages (made once, before the loop) written through
   the side's publishers (:class:`~gear_rig_sim.ros.transport.rclpy_backend.RclpyPublisher`,
   :class:`~gear_rig_sim.ros.transport.dds.DdsPublisherHandle`): what the middleware costs a tick;
3. ``messages``: 2 with each tick's messages made from its block
   (:meth:`~gear_rig_sim.messages.schedule.MessageSchedule.messages`).

Loop 2 less loop 1 is the middleware's share: no Python of the rig can take it away at this
tick rate and these topics. The rig itself (``bench_node.py``) adds its commands, pacing,
statistics, ``/diagnostics`` and the executor. Last, in this process without a middleware, one
tick's messages made back to back and made right after a sleep to the next tick, as every tick
of the rig makes them: on a host whose idle CPUs lose their caches (a VM) the second costs
several times the first, and so does every line of Python a tick runs.

Run: ``python bench/bench_rig_floor.py [--sides rclpy,dds] [--seconds S] [--repeats N]`` (with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``; each loop gets a domain of its own).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "test")]

LOOPS = ("kernel", "middleware", "messages")
TICK = 0.01  # s, the default rig.tick_rate of 100 Hz
RATE = 50000.0  # Hz, the default output.sample_rate
WARM_UP = 2.0  # s of ticks before the measurement: the client matches the publishers


def _loop(side: str, loop: str, seconds: float) -> dict[str, float]:
    """Run ``loop`` on ``side`` for ``seconds`` s of ticks; its CPU shares of one core."""
    import psutil

    from gear_rig_sim.messages.interface import TOPICS
    from gear_rig_sim.messages.schedule import MessageSchedule
    from gear_rig_sim.model.simulator import Simulator
    from gear_rig_sim.ros.params_file import load_params
    from gear_rig_sim.ros.transport.base import make_transport

    params = load_params(None, {"initial.state": "steady", "output.sample_rate": RATE})
    sim = Simulator(params)
    schedule = MessageSchedule(params)
    n = round(TICK * RATE)
    transport = make_transport(side)
    first = sim.sample_index
    made = schedule.messages(sim.advance(n).data, first)
    publishers = {item.key: transport.create_publisher(TOPICS[item.key]) for item in made}
    ready = [(publishers[item.key], item.cdr) for item in made]
    print("ready", flush=True)
    sys.stdin.readline()  # the client node exists: the warm-up's ticks let it match
    process = psutil.Process()
    kernel = cpu0 = wall0 = 0.0
    measuring = False
    start_wall = due = time.monotonic()
    while time.monotonic() - start_wall < WARM_UP + seconds:
        if not measuring and time.monotonic() - start_wall >= WARM_UP:
            measuring, kernel = True, 0.0
            cpu0, wall0 = sum(process.cpu_times()[:2]), time.monotonic()
        due += TICK
        start, first = time.thread_time(), sim.sample_index
        block = sim.advance(n)
        kernel += time.thread_time() - start
        if loop == "middleware":
            for publisher, data in ready:
                publisher.publish_cdr(data)
        elif loop == "messages":
            for item in schedule.messages(block.data, first):
                publishers[item.key].publish_cdr(item.cdr)
        wait = due - time.monotonic()
        if wait > 0.0:
            time.sleep(wait)
    wall = time.monotonic() - wall0
    cpu = sum(process.cpu_times()[:2]) - cpu0
    transport.shutdown()
    return {"cpu": cpu / wall, "kernel": kernel / wall, "outside": (cpu - kernel) / wall}


def _wake_factor(repeats: int = 300) -> tuple[float, float]:
    """``MessageSchedule.messages`` of one tick's block, thread CPU time (µs, median): made
    back to back, and made right after a sleep to the next tick (as the rig makes them)."""
    from gear_rig_sim.messages.schedule import MessageSchedule
    from gear_rig_sim.model.simulator import Simulator
    from gear_rig_sim.ros.params_file import load_params

    params = load_params(None, {"initial.state": "steady", "output.sample_rate": RATE})
    sim = Simulator(params)
    schedule = MessageSchedule(params)
    first = sim.sample_index
    data = sim.advance(round(TICK * RATE)).data
    spent: dict[bool, list[float]] = {False: [], True: []}
    for asleep in (False, True, False, True):
        due = time.monotonic()
        for _ in range(repeats // 2):
            if asleep:
                due += TICK
                time.sleep(max(due - time.monotonic(), 0.0))
            start = time.thread_time()
            schedule.messages(data, first)
            spent[asleep].append(time.thread_time() - start)
    return 1e6 * statistics.median(spent[False]), 1e6 * statistics.median(spent[True])


def _measured(side: str, loop: str, client_kind: str, seconds: float) -> dict[str, float]:
    """``loop`` on ``side`` in a child process, watched by a ``client_kind`` client node."""
    from rig_helpers import make_client, rig_env, unique_domain

    domain = unique_domain()
    child = subprocess.Popen(
        [sys.executable, __file__, "--child", side, loop, str(seconds)],
        cwd=ROOT, env=rig_env(domain), stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )
    assert child.stdin is not None and child.stdout is not None
    try:
        if child.stdout.readline().strip() != "ready":
            raise RuntimeError(f"the {side} {loop} loop did not start")
        client = make_client(client_kind, domain)
        try:
            child.stdin.write("\n")
            child.stdin.flush()
            result: dict[str, float] = json.loads(child.stdout.readline())
            with client.lock:
                received = len(client.received.signals)
        finally:
            client.close()
    finally:
        child.wait(60.0)
    if loop != "kernel" and received < 0.9 * seconds / TICK:
        raise RuntimeError(f"the client received {received} ~/signals blocks of the {side} {loop} loop's "
                           f"{(WARM_UP + seconds) / TICK:.0f}: it was not watching")
    return result


def main(argv: list[str] | None = None) -> int:
    from rig_helpers import HAVE_RCLPY

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sides", default="rclpy,dds" if HAVE_RCLPY else "dds", help="sides to measure")
    parser.add_argument("--client", choices=("rclpy", "dds"), default="rclpy" if HAVE_RCLPY else "dds",
                        help="the watching client's side (default: %(default)s)")
    parser.add_argument("--seconds", type=float, default=6.0, help="ticking time per loop (default %(default)s s)")
    parser.add_argument("--repeats", type=int, default=3, help="rounds of every loop (default %(default)s)")
    args = parser.parse_args(argv)
    sides = args.sides.split(",")
    outside: dict[tuple[str, str], list[float]] = {(side, loop): [] for side in sides for loop in LOOPS}
    print(f"each loop {args.seconds:g} s at 100 Hz ticks, 500 samples a tick, watched by a {args.client} client; "
          "% of one core outside the kernel (process CPU less the kernel thread's):")
    for _ in range(args.repeats):
        for side in sides:
            for loop in LOOPS:
                result = _measured(side, loop, args.client, args.seconds)
                outside[side, loop].append(result["outside"])
                print(f"  {side:>5} {loop:<10}: {100 * result['outside']:5.2f} % "
                      f"(kernel {100 * result['kernel']:.1f} %)", flush=True)
    warm, woken = _wake_factor()
    print(f"one tick's messages (MessageSchedule.messages, 500 samples), thread CPU: {warm:.0f} µs back to back, "
          f"{woken:.0f} µs right after a sleep to the next tick ({woken / warm:.1f}x)")
    print("\nside   | kernel loop | + middleware | + messages | the middleware's share (medians)")
    for side in sides:
        k, m, s = (statistics.median(outside[side, loop]) for loop in LOOPS)
        print(f"{side:<6} | {100 * k:9.2f} % | {100 * m:10.2f} % | {100 * s:8.2f} % | {100 * (m - k):.2f} %")
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        side, loop, seconds = sys.argv[2], sys.argv[3], float(sys.argv[4])
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        print(json.dumps(_loop(side, loop, seconds)), flush=True)
    else:
        sys.exit(main())
