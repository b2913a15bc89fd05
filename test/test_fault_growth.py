"""Faults that appear and grow (gear_rig_sim.model.fault_growth): the severity channel against
the profile's closed form, the stiffness against the static model at each severity, events,
and a change of the fault while the model runs against a run that starts faulty."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.model.channels import INDEX
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.model.tooth_stiffness import cracked_pair_reduction
from gear_rig_sim.ros.params_file import load_params

CRACK = {"initial.state": "steady", "fault.type": "crack", "fault.tooth": 3}
ONSET, DURATION = 0.0203, 0.05


def closed_form(kind: str, t: np.ndarray, initial: float, final: float) -> np.ndarray:
    tau = np.clip((t - ONSET) / DURATION, 0.0, 1.0)
    if kind == "step":
        return np.where(t >= ONSET, final, initial)
    if kind == "exponential":
        tau = (np.exp(5.0 * tau) - 1.0) / (math.exp(5.0) - 1.0)
    return initial + (final - initial) * tau


def growth(kind: str, initial: float = 0.1, final: float = 0.75, **more: object) -> dict[str, object]:
    return {**CRACK, "fault.severity": initial, "fault.growth": kind, "fault.onset": ONSET,
            "fault.growth_duration": DURATION, "fault.final_severity": final, **more}


@pytest.mark.parametrize("kind", ["step", "linear", "exponential"])
def test_the_severity_channel_is_the_profile_at_every_sample(kind: str) -> None:
    sim = Simulator(load_params(None, growth(kind)))
    data = sim.run(0.08).data
    t = data[INDEX["t"]]
    assert np.allclose(data[INDEX["fault_severity"]], closed_form(kind, t, 0.1, 0.75), rtol=0, atol=1e-12)
    events = sim.take_events()
    ends = [] if kind == "step" else [f"growth end ({kind})"]
    assert [e.cause for e in events] == [f"growth onset ({kind})", *ends]
    assert events[0].time == ONSET and events[0].parameter == "fault.severity"
    assert (events[0].before, events[0].after) == ("0.1", "0.75")


def test_the_stiffness_reduction_at_each_time_is_the_static_models_for_that_severity() -> None:
    params = load_params(None, growth("linear", initial=0.0))
    data = Simulator(params).run(0.08).data
    k_one = params.mesh.stiffness_one_pair
    stiffness, severity = data[INDEX["mesh_stiffness"]], data[INDEX["fault_severity"]]
    # the cracked tooth alone in mesh: k_m = k_l (1 - r(s)); healthy one-pair samples read k_l
    alone = (stiffness < k_one * (1 - 1e-9)) & (stiffness > 0.5 * k_one)
    assert alone.sum() > 50 and (severity[alone] > 0.0).all()
    measured = 1.0 - stiffness[alone] / k_one
    static = np.array([cracked_pair_reduction(params, "pinion", s) for s in severity[alone]])
    assert np.max(np.abs(measured - static)) < 1e-6
    assert severity[alone].max() > 0.6 and measured.max() > 0.1  # the pair softened as the crack grew


def test_a_fault_set_while_running_matches_a_run_that_starts_faulty_from_the_same_state() -> None:
    healthy = load_params(None, {"initial.state": "steady"})
    fault = {"fault.type": "crack", "fault.tooth": 3, "fault.severity": 0.5}
    faulty = healthy.with_overrides(fault)
    live = Simulator(healthy)
    live.run(0.0125)
    batch = Simulator(faulty)
    batch._state[:] = live._state  # the very state (its compensated sums included)
    batch._index = live._index
    events = live.set_structure(fault)
    assert [(e.parameter, e.before, e.after) for e in events] == [
        ("fault.type", "none", "crack"), ("fault.tooth", "0", "3"), ("fault.severity", "0.0", "0.5")]
    assert events[0].time == pytest.approx(0.0125)
    after, reference = live.run(0.02).data, batch.run(0.02).data
    assert np.array_equal(after[INDEX["mesh_stiffness"]], reference[INDEX["mesh_stiffness"]])
    assert np.allclose(after[INDEX["accel_t"]], reference[INDEX["accel_t"]], rtol=0, atol=1e-9)
    assert (after[INDEX["mesh_stiffness"]] < 0.99 * healthy.mesh.stiffness_one_pair).any()


def test_what_cannot_change_while_running_is_refused_and_growth_needs_a_fault() -> None:
    sim = Simulator(load_params(None, {}))
    with pytest.raises(ConfigError, match="pinion.mass.*cannot change while the model runs"):
        sim.set_structure({"pinion.mass": 0.1})
    with pytest.raises(ConfigError, match="fault.growth.*needs a fault"):
        load_params(None, {"fault.growth": "linear"})
    with pytest.raises(ConfigError, match="fault.final_severity.*\\[0, 1\\)"):
        load_params(None, {"fault.type": "chip", "fault.growth": "step", "fault.final_severity": 1.0})


@pytest.mark.parametrize("change_at", [0.03, 0.075])  # while the crack grows, and after it has grown
def test_a_change_of_another_structure_parameter_leaves_the_growth_alone(change_at: float) -> None:
    params = load_params(None, growth("linear"))
    reference = Simulator(params).run(0.1).data
    sim = Simulator(params)
    first = sim.run(change_at).data
    events = sim.set_structure({"gear.bearing_stiffness": 9.0e5})
    assert [e.parameter for e in events] == ["gear.bearing_stiffness"]
    after = sim.run(0.1 - change_at).data
    severity = np.concatenate([first[INDEX["fault_severity"]], after[INDEX["fault_severity"]]])
    assert np.array_equal(severity, reference[INDEX["fault_severity"]])
    k_one = params.mesh.stiffness_one_pair
    stiffness = after[INDEX["mesh_stiffness"]]
    alone = (stiffness < k_one * (1 - 1e-9)) & (stiffness > 0.5 * k_one)
    measured = 1.0 - stiffness[alone] / k_one
    static = np.array([cracked_pair_reduction(params, "pinion", s) for s in after[INDEX["fault_severity"]][alone]])
    assert alone.any() and np.max(np.abs(measured - static)) < 1e-6  # the crack's stiffness as the profile says
