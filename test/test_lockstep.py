"""Runs advanced in lock step (model/lockstep.py, model/batched.py): each run's blocks and state
are those of the run on its own, bit for bit, for every model, healthy and faulty, and for the
paths the lane loop leaves to the single-run kernel."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from gear_rig_sim.errors import SimulationError
from gear_rig_sim.model.batched import SimulatorBatch
from gear_rig_sim.model.lockstep import LANES
from gear_rig_sim.model.params import Parameters
from gear_rig_sim.model.simulator import SampleBlock, Simulator
from gear_rig_sim.ros.params_file import load_params

pytestmark = pytest.mark.slow  # the lane kernels' first compilation takes about 40 s

CRACK = {"fault.type": "crack", "fault.tooth": 3, "fault.severity": 0.5}
REALISTIC = "config/realistic.yaml"


def runs(base: Parameters, count: int, every_second: dict[str, Any] | None = None) -> list[Parameters]:
    """``count`` runs of ``base`` with loads (or speeds) 10 % apart and seeds of their own, every
    second one with ``every_second`` (default: a cracked tooth)."""
    out = []
    for r in range(count):
        key = "drive.speed" if base.drive.mode == "speed" else "load.drive_torque"
        value = base.drive.speed if key == "drive.speed" else base.load.drive_torque
        overrides: dict[str, Any] = {key: value * (1.0 + 0.1 * r), "sensor.seed": r}
        if r % 2:
            overrides.update(CRACK if every_second is None else every_second)
        out.append(base.with_overrides(overrides))
    return out


def assert_as_alone(params: list[Parameters], chunks: list[float], model: str | None = None) -> list[float]:
    """Each run of ``params`` advanced in lock step gives, chunk by chunk (s), the blocks and
    the final state of the same run advanced on its own. Returns, per chunk, the share of the
    runs' Newmark steps that the single-run kernel took (the rest: the lane loop)."""
    alone = [Simulator(p, model) for p in params]
    together = [Simulator(p, model) for p in params]
    batch = SimulatorBatch(together)
    shares = []
    for seconds in chunks:
        n = round(seconds / alone[0].sample_period)
        expected = [sim.advance(n) for sim in alone]
        steps = batch.steps_alone, batch.steps_in_lanes
        got = batch.advance(n)
        by_kernel, in_lanes = batch.steps_alone - steps[0], batch.steps_in_lanes - steps[1]
        shares.append(by_kernel / (by_kernel + in_lanes))
        for i, (a, b) in enumerate(zip(expected, got, strict=True)):
            assert isinstance(b, SampleBlock), f"run {i}: {b}"
            assert np.array_equal(a.data, b.data, equal_nan=True), f"run {i}: blocks differ"
    for i, (a, b) in enumerate(zip(alone, together, strict=True)):
        assert np.array_equal(a._state, b._state), f"run {i}: states differ"
        assert np.array_equal(a._constants, b._constants), f"run {i}: constants differ"
        assert a.sample_index == b.sample_index
    return shares


@pytest.mark.parametrize("model", ["new", "previous", "torsional"])
def test_every_model_healthy_and_cracked_runs_as_alone(model: str) -> None:
    shares = assert_as_alone(runs(load_params(None, {}), 4), [0.01, 0.02], model)
    assert shares[1] < 0.01  # the lane loop takes nearly every step


@pytest.mark.parametrize(
    "fault",
    [
        {"fault.type": "chip", "fault.tooth": 5, "fault.severity": 0.3},
        {"fault.type": "pitting", "fault.tooth": 2, "fault.profile_error": 5e-6},
        {"fault.type": "crack", "fault.wheel": "gear", "fault.tooth": 7, "fault.severity": 0.4},
    ],
    ids=["chip", "pitting", "gear crack"],
)
def test_tooth_faults_run_as_alone(fault: dict[str, Any]) -> None:
    assert_as_alone(runs(load_params(None, {}), 5, fault), [0.015])


def test_the_realistic_rig_runs_as_alone() -> None:
    """Speed control, the brake, backlash, the speed fluctuation, 4× oversampling, background,
    housing: from rest (at first the brake below its tanh's saturation and the teeth apart,
    steps the single-run kernel takes) and from the steady state."""
    base = load_params(REALISTIC, {})
    assert assert_as_alone(runs(base, 3), [0.004, 0.008])[1] < 0.01  # after the start from rest
    assert assert_as_alone(runs(base.with_overrides({"initial.state": "steady"}), 4), [0.01])[0] < 0.01


def test_separation_and_the_back_flank_run_as_alone() -> None:
    """Backlash with a negative drive torque from rest: the teeth part, then the back flanks
    carry the load (95 % of the samples), beside runs on the drive flank."""
    base = load_params(None, {"backlash.enabled": True, "backlash.width": 5e-5})
    params = runs(base, 4, {"load.drive_torque": -20.0})
    assert_as_alone(params, [0.012])
    assert np.mean(Simulator(params[1]).run(0.012).column("contact_state") == -1.0) > 0.5


def test_the_paths_the_lane_loop_leaves_to_the_single_run_kernel_run_as_alone() -> None:
    """An eccentric wheel, a bearing defect, the potential-energy stiffness, a growing crack,
    a tight iteration limit, each beside a plain run."""
    base = load_params(None, {})
    plain = base.with_overrides({})
    shares = assert_as_alone(
        [
            plain,
            base.with_overrides({"pinion.eccentricity": 1e-4, "initial.state": "steady"}),
            base.with_overrides({"bearing_defect.type": "outer", "bearing_defect.size": 1e-3}),
            base.with_overrides({"mesh.stiffness_model": "potential_energy"}),
            base.with_overrides({**CRACK, "fault.growth": "linear", "fault.growth_duration": 0.01,
                                 "fault.final_severity": 0.8}),
            base.with_overrides({"integrator.max_iterations": 2}),
        ],
        [0.008, 0.004],
    )
    assert 3 / 6 < shares[1] < 4 / 6  # the eccentric, defective and potential-energy runs


@pytest.mark.parametrize("count", [1, 3, LANES])
def test_any_number_of_runs_up_to_the_lanes(count: int) -> None:
    assert_as_alone(runs(load_params(None, {}), count), [0.006])


def test_a_failing_run_gets_its_error_and_the_others_their_blocks() -> None:
    """One iteration per step does not converge (integrator.max_iterations 1): that run's
    SimulationError, then and at the next advance; the others as alone."""
    base = load_params(None, {})
    params = [base, base.with_overrides({"integrator.max_iterations": 1}), base.with_overrides(CRACK)]
    with pytest.raises(SimulationError) as alone_error:
        Simulator(params[1]).run(0.005)
    batch = SimulatorBatch([Simulator(p) for p in params])
    n = round(0.005 / batch.simulators[0].sample_period)
    first = batch.advance(n)
    assert isinstance(first[1], SimulationError)
    assert str(first[1]) == str(alone_error.value)
    for i in (0, 2):
        expected = Simulator(params[i]).advance(n)
        assert isinstance(first[i], SampleBlock)
        assert np.array_equal(first[i].data, expected.data, equal_nan=True)
    assert batch.advance(n)[1] is first[1]


def test_a_batch_takes_one_shape_and_at_most_the_lanes() -> None:
    base = load_params(None, {})
    for other in ({"integrator.dt": 5e-7}, {"integrator.beta": 0.3}, {"integrator.gamma": 0.6}, {"model": "previous"}):
        with pytest.raises(ValueError, match="one shape"):
            SimulatorBatch([Simulator(base), Simulator(base.with_overrides(other))])
    with pytest.raises(ValueError, match=f"1 to {LANES}"):
        SimulatorBatch([Simulator(base) for _ in range(LANES + 1)])
    with pytest.raises(ValueError, match="1 to"):
        SimulatorBatch([])
    moved = Simulator(base)
    moved.advance(3)
    with pytest.raises(ValueError, match="same sample index"):
        SimulatorBatch([Simulator(base), moved])
