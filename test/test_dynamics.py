"""The Newmark kernel against the slow NumPy reference, and closed forms of linear cases."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from gear_rig_sim.errors import ConfigError, SimulationError
from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.reference import ReferenceModel, reference_trajectory
from gear_rig_sim.model.simulator import Simulator

#: The NumPy reference is slow (about a second a case): the fast tier keeps the most general
#: case (the new model, eccentric wheels, the physical sign), the rest of the grid is ``slow``.
KERNEL_CASES = [
    pytest.param(eccentricity, model, sign, id=f"{eccentricity}-{model}-{sign}",
                 marks=() if (eccentricity, model, sign) == (1e-4, "new", "physical") else pytest.mark.slow)
    for sign in ("physical", "paper") for model in ("new", "previous", "torsional") for eccentricity in (0.0, 1e-4)
]


@pytest.mark.parametrize(("eccentricity", "model", "sign"), KERNEL_CASES)
def test_kernel_matches_reference(model: str, eccentricity: float, sign: str) -> None:
    """2200 steps from rest (changes of contact included) agree with Newton on full 6×6 matrices,
    in both sign conventions of eq. 5."""
    p = default_params().with_overrides(
        {"output.sample_rate": 1e6, "pinion.eccentricity": eccentricity,
         "gear.eccentricity": 2 * eccentricity, "integrator.tolerance": 1e-12, "mesh.sign_convention": sign}
    )
    n = 2200
    block = Simulator(p, model).advance(n)
    ref = ReferenceModel(p, model)
    expected = reference_trajectory(ref, n)
    scale = np.abs(expected).max(axis=1) + 1e-30
    # both solve each change of contact against the moving two-pair boundary (the kernel by
    # regula falsi, the reference by bisection): they agree to 1e-14 without eccentricity
    assert np.all(np.abs(block.data[1:7] - expected).max(axis=1) / scale < 1e-7)
    assert np.count_nonzero(np.diff(block.column("mesh_stiffness"))) >= 1
    delta = np.array([ref.delta(q) for q in expected.T])
    delta_limit = 1e-6  # δ, a small difference of large terms, shows a misplaced switch most
    np.testing.assert_allclose(block.column("mesh_deformation"), delta, rtol=0, atol=delta_limit * np.abs(delta).max())


@pytest.mark.slow
def test_both_signs_match_the_reference_without_changes_of_contact() -> None:
    for sign in ("physical", "paper"):
        p = default_params().with_overrides({"output.sample_rate": 1e6, "integrator.tolerance": 1e-12,
                                             "mesh.sign_convention": sign, "mesh.stiffness_two_pair": 0.75e8})
        block = Simulator(p, "new").advance(2200)
        expected = reference_trajectory(ReferenceModel(p, "new"), 2200)
        scale = np.abs(expected).max(axis=1) + 1e-30
        assert np.all(np.abs(block.data[1:7] - expected).max(axis=1) / scale < 1e-7), sign


@pytest.mark.parametrize("sign", ["physical", "paper"])
def test_second_order_through_moving_changes_of_contact(sign: str) -> None:
    """Self-convergence of the new model from rest over 3 ms (five changes of contact, two with
    the paper's sign; the
    two-pair boundary moving with the centre distance) down to Δt = 5e-9 s: each halving of
    Δt divides the difference to the next finer run by 4 (average acceleration is second
    order; a switch solved against m_p frozen at the step's end gave 2 here)."""
    steps = [4e-8, 2e-8, 1e-8, 5e-9]
    runs = []
    for dt in steps:
        p = default_params().with_overrides({"integrator.dt": dt, "output.sample_rate": 1e5,
                                             "integrator.tolerance": 1e-12, "mesh.sign_convention": sign})
        runs.append(Simulator(p, "new").run(3e-3))
    assert np.count_nonzero(np.diff(runs[-1].column("mesh_stiffness"))) >= 2
    for name in ("mesh_deformation", "theta1", "x1", "y1", "dtheta1"):
        gaps = [np.abs(a.column(name) - b.column(name)).max() for a, b in itertools.pairwise(runs)]
        ratios = [a / b for a, b in itertools.pairwise(gaps)]
        assert all(3.6 < r < 4.4 for r in ratios), (name, ratios)


def free_mesh_oscillation(dt: float, periods: float = 40.0) -> tuple[float, float]:
    """Torsional model, constant k, no damping, no torque, released from δ = 1 µm.

    Returns (measured ω, closed form ω = √(k (R1²/I1 + R2²/I2))) in rad/s.
    """
    k = 1.0e8
    p = default_params().with_overrides({
        "model": "torsional", "mesh.stiffness_one_pair": k, "mesh.stiffness_two_pair": k,
        "mesh.damping": 0.0, "pinion.torsional_damping": 0.0, "gear.torsional_damping": 0.0,
        "load.drive_torque": 0.0, "integrator.dt": dt, "output.sample_rate": 1.0 / dt,
    })
    r1, r2 = p.pinion.base_radius, p.gear.base_radius
    omega = math.sqrt(k * (r1**2 / p.pinion.inertia + r2**2 / p.gear.inertia))
    sim = Simulator(p)
    sim.set_state([0, 0, 1e-6 / r1, 0, 0, 0])
    block = sim.run(periods * 2 * math.pi / omega)
    t, delta = block.t, block.column("mesh_deformation")
    i = np.nonzero((delta[:-1] > 0) & (delta[1:] <= 0))[0]
    crossings = t[i] + (t[i + 1] - t[i]) * delta[i] / (delta[i] - delta[i + 1])
    period = (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    return 2 * math.pi / period, omega


def test_torsional_mesh_mode_frequency() -> None:
    measured, omega = free_mesh_oscillation(1e-7)
    assert measured == pytest.approx(omega, rel=1e-4)


def test_newmark_period_elongation_closed_form() -> None:
    """Average acceleration rotates by 2 atan(ωΔt/2) a step: its exact discrete frequency."""
    dt = 5e-6
    measured, omega = free_mesh_oscillation(dt)
    assert measured == pytest.approx(2 / dt * math.atan(omega * dt / 2), rel=2e-4)
    assert measured < omega * 0.995  # 0.76 % slower than the exact mode at ωΔt = 0.3


def test_previous_model_has_constant_pressure_angle() -> None:
    p = default_params()
    block = Simulator(p, "previous").run(0.02)
    alpha0 = math.acos((p.pinion.base_radius + p.gear.base_radius) / p.mesh.center_distance)
    np.testing.assert_allclose(block.column("pressure_angle"), alpha0, rtol=1e-14)
    assert np.ptp(block.column("contact_ratio")) == 0.0
    assert np.ptp(block.column("x1")) > 1e-5  # the bearings still move
    new = Simulator(p, "new").run(0.02)
    assert np.ptp(new.column("pressure_angle")) > 1e-3  # ... and in the new model α follows them


def test_torsional_model_has_no_translation() -> None:
    block = Simulator(default_params().with_overrides({"pinion.eccentricity": 1e-4}), "torsional").run(0.01)
    for name in ("x1", "y1", "x2", "y2", "dx1", "dy2"):
        assert not block.column(name).any()


def test_blocks_are_contiguous_and_deterministic() -> None:
    p = default_params()
    a = Simulator(p)
    parts = [a.advance(n) for n in (7, 300, 1, 692)]
    whole = Simulator(p).advance(1000)
    joined = np.concatenate([b.data for b in parts], axis=1)
    np.testing.assert_array_equal(joined, whole.data)
    np.testing.assert_allclose(np.diff(whole.t), p.sample_period, rtol=1e-9)
    assert whole.t[0] == 0.0


def test_torque_command_validation() -> None:
    sim = Simulator(default_params())
    for bad in (float("nan"), float("inf"), 1e4):
        with pytest.raises(ConfigError, match="load.drive_torque"):
            sim.set_torque(bad)
    sim.set_torque(-20.0)
    assert sim.torque == -20.0


def test_kernel_failure_becomes_an_exception() -> None:
    # eq. 5's sign pulls the centres together until d' reaches R1 + R2
    soft = default_params().with_overrides(
        {"pinion.bearing_stiffness": 1e3, "gear.bearing_stiffness": 1e3, "mesh.sign_convention": "paper"}
    )
    with pytest.raises(SimulationError, match="base radii"):
        Simulator(soft).run(0.05)
