"""Benchmark of the live rig on the ``dds`` side (loopback only).

Three figures, each from a real rig process watched by a separate client node:

1. the largest output sample rate (all channels on ``~/signals``) the rig sustains in real
   time: every sample received, real-time factor 1 within 1 %, no lag built up;
2. the rig's CPU share at the default settings (process CPU time / wall time, psutil);
3. the latency from publishing ``~/torque_cmd`` to receiving the first ``~/signals`` block
   that reflects it (the pinion speed leaves its old steady value), and the rig's own figure
   (``command_latency`` in ``/diagnostics``: command received -> its block published).

Targets (issue 3): 50 kHz in real time using under one core; latency under two ticks.

Run: ``python bench/bench_node.py [--seconds S] [--rates 50000,100000,...]``
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import psutil

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "test")]

from rig_helpers import Client, start_rig, stop_rig, unique_domain  # noqa: E402

from gear_rig_sim.signals import INDEX  # noqa: E402

TICK = 0.01  # s, the default rig.tick_rate of 100 Hz


def _session(rate: float, seconds: float, tmp: Path, extra: tuple[str, ...] = ()) -> dict[str, Any]:
    """Run a rig at ``rate`` Hz output for ``seconds`` s of steady watching."""
    domain, tag = unique_domain()
    args = ["--set", "initial.state=steady", "--set", f"output.sample_rate={rate}", "--duration", str(seconds + 60), *extra]
    proc = start_rig(domain, tag, args, tmp / f"rig_{int(rate)}.log")
    client = Client(domain, tag)
    try:
        if not client.wait_for(lambda r: len(r.diagnostics) >= 2, 90.0):
            raise RuntimeError(f"rig at {rate:g} Hz sent nothing: {(tmp / f'rig_{int(rate)}.log').read_text()}")
        ps = psutil.Process(proc.pid)
        with client.lock:
            n0 = len(client.received.signals)
            d0 = len(client.received.diagnostics)
        cpu0, wall0 = sum(ps.cpu_times()[:2]), time.monotonic()
        time.sleep(seconds)
        cpu1, wall1 = sum(ps.cpu_times()[:2]), time.monotonic()
        with client.lock:
            blocks = [b for _, b in client.received.signals[n0:]]
            diags = [d for _, d in client.received.diagnostics[d0:]]
        t = np.concatenate([b[INDEX["t"]] for b in blocks]) if blocks else np.zeros(0)
        contiguous = bool(len(t) > 1 and np.allclose(np.diff(t), 1.0 / rate, rtol=1e-6, atol=1e-12))
        rtf = [float(d["real_time_factor"]) for d in diags]
        overruns = int(diags[-1]["overruns"]) - int(diags[0]["overruns"]) if len(diags) > 1 else 0
        return {
            "rate": rate,
            "cpu_share": (cpu1 - cpu0) / (wall1 - wall0),
            "rtf": statistics.median(rtf) if rtf else 0.0,
            "rtf_min": min(rtf) if rtf else 0.0,
            "lag_max": max(float(d["lag_max"]) for d in diags) if diags else float("inf"),
            "lag_end": float(diags[-1]["lag"]) if diags else float("inf"),
            "overruns": overruns,
            "kernel_step": statistics.median(float(d["kernel_time_per_step"]) for d in diags) if diags else float("nan"),
            "contiguous": contiguous,
            "received_rate": (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 else 0.0,
            "client": client,
            "proc": proc,
        }
    except BaseException:
        client.close()
        stop_rig(proc, 5.0)
        raise


def _close(session: dict[str, Any]) -> None:
    session["client"].close()
    stop_rig(session["proc"], 10.0)


def _sustained(s: dict[str, Any]) -> bool:
    """Kept up: every sample received, real-time factor 1 within 1 % (2 % in the worst second),
    and no lag built up (a late tick on a busy machine is an overrun, not a failure)."""
    return s["contiguous"] and s["rtf"] >= 0.99 and s["rtf_min"] >= 0.98 and s["lag_end"] < 2 * TICK


def _latency(session: dict[str, Any], repeats: int) -> list[float]:
    """Seconds from sending a torque command to receiving the first ``~/signals`` block that
    reflects it: the pinion speed leaves the old steady value by more than 3 % (the mesh ripple
    is about 1.3 %; the torsional time constant is 0.3 ms, so a few samples show it)."""
    client = session["client"]
    damping = 0.1 + 0.1 * (0.0188 / 0.0282) ** 2  # ct1 + ct2 (R1/R2)^2, N m s
    old = 45.0
    out = []
    for i in range(repeats):
        value = 60.0 if i % 2 == 0 else 45.0
        steady = old / damping
        with client.lock:
            start = len(client.received.signals)
        sent = client.send_torque(value)

        def reflected(r: Any, start: int = start, steady: float = steady) -> bool:
            return any(abs(b[INDEX["dtheta1"]][-1] - steady) > 0.03 * steady for _, b in r.signals[start:])

        if not client.wait_for(reflected, 2.0):
            raise RuntimeError(f"command {value} N m had no effect within 2 s")
        with client.lock:
            first = next(
                t for t, b in client.received.signals[start:] if abs(b[INDEX["dtheta1"]][-1] - steady) > 0.03 * steady
            )
        out.append(first - sent)
        old = value
        time.sleep(0.137)  # settle, and decorrelate the send time from the tick phase
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="watching time per rate (default %(default)s s)")
    parser.add_argument("--rates", default="50000,100000,200000,500000,1000000", help="output sample rates to try, Hz")
    parser.add_argument("--latency-repeats", type=int, default=12)
    args = parser.parse_args(argv)
    rates = [float(r) for r in args.rates.split(",")]
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        print(f"machine: {psutil.cpu_count()} logical CPUs; dt = 1e-6 s (1e6 integrator steps per simulated second)")
        best = 0.0
        latencies: list[float] = []
        rig_latency = float("nan")
        default_cpu = float("nan")
        for rate in rates:
            s = _session(rate, args.seconds, tmp)
            try:
                ok = _sustained(s)
                print(
                    f"{rate:>9.0f} Hz: real-time factor {s['rtf']:.3f} (min {s['rtf_min']:.3f}), "
                    f"CPU {100 * s['cpu_share']:.0f} % of one core, lag max {1e3 * s['lag_max']:.1f} ms "
                    f"(end {1e3 * s['lag_end']:.1f} ms), "
                    f"overruns {s['overruns']}, kernel {1e9 * s['kernel_step']:.0f} ns/step, "
                    f"received {s['received_rate']:.0f} samples/s, contiguous {s['contiguous']} -> "
                    f"{'sustained' if ok else 'NOT sustained'}"
                )
                if ok:
                    best = max(best, rate)
                if rate == 50000.0:
                    default_cpu = s["cpu_share"]
                    latencies = _latency(s, args.latency_repeats)
                    time.sleep(1.2)
                    with s["client"].lock:
                        rig_latency = float(s["client"].received.diagnostics[-1][1]["command_latency"])
            finally:
                _close(s)
            if not ok:
                break
        print(f"largest output sample rate sustained in real time: {best:.0f} Hz")
        print(f"CPU share at the defaults (50 kHz, 100 Hz ticks): {100 * default_cpu:.1f} % of one core")
        if latencies:
            ms = sorted(1e3 * x for x in latencies)
            print(
                f"command -> first reflecting block: median {statistics.median(ms):.1f} ms, "
                f"max {ms[-1]:.1f} ms ({ms[-1] / (1e3 * TICK):.2f} ticks at 100 Hz); "
                f"rig-side (received -> published) last: {1e3 * rig_latency:.2f} ms"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
