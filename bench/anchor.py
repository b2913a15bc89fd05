"""The plain C anchor of the gear model (``bench/anchor/gear_anchor.c``): built, run, read.

    python bench/anchor.py [--config FILE] [--seconds S] [--repeats N] [--dt DT]

The anchor integrates the paper's ``new`` model with the physical sign of eq. 5, the square-wave
mesh stiffness and Newmark's average acceleration with a fixed-point corrector, in C99 compiled
with ``cc -O3`` (no -march, no -ffast-math). It is the speed baseline the benchmarks state the
kernel's ns/step against (a ratio in the same run), and an implementation written from the
paper alone that ``test/test_c_anchor.py`` checks the package's physics against.

It takes the values of a :class:`~gear_rig_sim.model.params.Parameters` (Table 1 by default)
that its model has: masses, inertias, bearings, torsional damping, radii, teeth, centre distance,
base pitch, mesh stiffness and damping, the drive torque (``load.drive_torque``), dt, the
tolerance and iteration limit. Eccentricity, faults, backlash, the brake and the speed
controller are not in it and are ignored.
"""

from __future__ import annotations

import argparse
import atexit
import functools
import shutil
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.model.params import Parameters
from gear_rig_sim.ros.params_file import load_params

SOURCE = Path(__file__).resolve().parent / "anchor" / "gear_anchor.c"
COMPILERS = ("cc", "gcc", "clang")
STATE_KEYS = ("x1", "y1", "th1", "x2", "y2", "th2", "dx1", "dy1", "dth1", "dx2", "dy2", "dth2")


class AnchorUnavailable(RuntimeError):
    """No C compiler on PATH, or the anchor did not build."""


@dataclass(frozen=True)
class AnchorRun:
    """What one run of the anchor prints: its speed, and means over the samples of the timed
    run's second half (SI units, radians)."""

    ns_per_step: float  #: ns per Newmark step, clock_gettime over the timed integration
    steps: int
    iterations_per_step: float  #: fixed-point iterations (residual evaluations) per step
    unconverged_steps: int  #: steps that hit max_iterations
    samples: int
    delta_mean: float  #: mesh deformation δ, m
    delta_rms: float  #: √(mean δ²), m
    delta_std: float  #: standard deviation of δ, m
    force_mean: float  #: mesh force k_m δ + c_m δ̇, N
    contact_ratio_mean: float
    pressure_angle_mean: float  #: rad
    dtheta1_mean: float  #: pinion speed, rad/s


@functools.lru_cache(maxsize=1)
def executable() -> Path:
    """The anchor compiled with ``cc -O3`` into a temporary folder (once per process, removed at its exit)."""
    compiler = next((found for name in COMPILERS if (found := shutil.which(name))), None)
    if compiler is None:
        raise AnchorUnavailable(f"no C compiler ({', '.join(COMPILERS)}) on PATH: the C anchor cannot be built")
    folder = Path(tempfile.mkdtemp(prefix="gear-anchor-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    binary = folder / "gear_anchor"
    done = subprocess.run([compiler, "-std=c99", "-O3", "-o", str(binary), str(SOURCE), "-lm"],
                          capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise AnchorUnavailable(f"{compiler} could not build {SOURCE.name}: {done.stderr.strip()}")
    return binary


def arguments(params: Parameters, duration: float, settle: float = 0.0, every: int = 1,
              start: Sequence[float] | None = None) -> list[str]:
    """The anchor's KEY=VALUE arguments for ``params`` (values only); ``start``: the 12 numbers
    q, q̇ of the start state (default: at rest, q = 0)."""
    p, g, mesh = params.pinion, params.gear, params.mesh
    values: dict[str, float] = {
        "m1": p.mass, "I1": p.inertia, "k1": p.bearing_stiffness, "c1": p.radial_damping,
        "ct1": p.torsional_damping, "R1": p.base_radius, "A1": p.addendum_radius, "N1": p.teeth,
        "m2": g.mass, "I2": g.inertia, "k2": g.bearing_stiffness, "c2": g.radial_damping,
        "ct2": g.torsional_damping, "R2": g.base_radius, "A2": g.addendum_radius,
        "d": mesh.center_distance, "pb": mesh.base_pitch, "k_one": mesh.stiffness_one_pair,
        "k_two": mesh.stiffness_two_pair, "c_m": mesh.damping, "M": params.load.drive_torque,
        "dt": params.integrator.dt, "tol": params.integrator.tolerance,
        "max_iterations": params.integrator.max_iterations, "settle": settle, "duration": duration, "every": every,
    }
    state = [0.0] * 12 if start is None else [float(x) for x in start]
    if len(state) != 12:
        raise ValueError("the start state is 12 numbers: q and q̇")
    values.update(zip(STATE_KEYS, state, strict=True))
    return [f"{key}={float(value)!r}" for key, value in values.items()]


def run_anchor(params: Parameters, duration: float, settle: float = 0.0, every: int = 1,
               start: Sequence[float] | None = None) -> AnchorRun:
    """Run the anchor: ``settle`` s untimed, then ``duration`` s timed; the statistics over
    every ``every``-th step of the timed run's second half."""
    done = subprocess.run([str(executable()), *arguments(params, duration, settle, every, start)],
                          capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"the C anchor failed: {done.stderr.strip()}")
    printed = dict(line.split("=", 1) for line in done.stdout.split())
    return AnchorRun(**{f.name: (int if f.type == "int" else float)(printed[f.name]) for f in fields(AnchorRun)})


def anchor_ns_per_step(params: Parameters, seconds: float, repeats: int, settle: float = 0.05) -> tuple[float, float]:
    """(best, median) ns per step of ``repeats`` anchor runs of ``seconds`` s after ``settle`` s
    from rest (bench_model.py's warm-up)."""
    times = [run_anchor(params, seconds, settle).ns_per_step for _ in range(repeats)]
    return min(times), statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, help="parameter file (default: the paper's Table 1)")
    parser.add_argument("--seconds", type=float, default=0.1, help="timed simulated seconds per repeat")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--dt", type=float, help="time step, s (default: the parameters')")
    args = parser.parse_args()
    try:
        params = load_params(args.config, {} if args.dt is None else {"integrator.dt": args.dt})
        if params.drive.mode == "speed":
            raise ConfigError("drive.mode", "the C anchor has no speed controller (drive.mode must be torque)")
        best, median = anchor_ns_per_step(params, args.seconds, args.repeats)
        run = run_anchor(params, args.seconds, 0.05)
    except (AnchorUnavailable, ConfigError, RuntimeError) as error:
        print(f"anchor: {error}", file=sys.stderr)
        return 2
    print(f"C anchor (cc -O3), dt = {params.integrator.dt:g} s, {args.repeats} x {args.seconds} s after 0.05 s: "
          f"{best:.1f} ns/step best, {median:.1f} median, {run.iterations_per_step:.2f} iterations/step")
    for f in fields(AnchorRun):
        print(f"  {f.name} = {getattr(run, f.name)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
