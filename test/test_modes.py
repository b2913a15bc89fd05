"""The linearized modes against closed forms, and the mesh mode's damping measured by free decay."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gear_rig_sim.model.modes import linearize, mesh_damping_for, mesh_mode, modes, settling_time
from gear_rig_sim.model.params import Parameters
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.ros.params_file import load_params

REALISTIC = Path(__file__).resolve().parents[1] / "config" / "realistic.yaml"
#: The mesh mode's total damping ratio that config/realistic.yaml and docs/datasets.md state.
STATED_ZETA = 0.05


def free_decay_damping_ratio(params: Parameters, seconds: float = 0.004) -> tuple[float, float]:
    """(ζ, damped frequency Hz) of the mesh mode, measured: the rig at its steady state with the
    mesh stiffness held at its cycle mean (so that the system is the linear one the modes
    describe), released along the mesh mode's shape with 1 µm of mesh deformation, sampled at
    every step; the logarithmic decrement of the peaks of δ over the first half of the decay."""
    lin = linearize(params)
    mode = mesh_mode(params)
    quiet = params.with_overrides({
        "mesh.stiffness_one_pair": lin.mesh_stiffness, "mesh.stiffness_two_pair": lin.mesh_stiffness,
        "output.sample_rate": 1.0 / params.integrator.dt, "sensor.oversampling": 1, "sensor.noise_density": 0.0,
        "background.enabled": False, "backlash.enabled": False, "initial.state": "steady",
    })
    sim = Simulator(quiet)
    scale = 1e-6 / abs(lin.gradient @ mode.shape)
    sim.set_state(sim.positions() + scale * np.real(mode.shape),
                  sim.velocities() + scale * np.real(mode.eigenvalue * mode.shape))
    block = sim.run(seconds)
    delta = block.column("mesh_deformation")
    x = delta - np.mean(delta[-delta.size // 10 :])
    t = block.t
    peaks = [i for i in range(1, x.size - 1) if x[i - 1] < x[i] >= x[i + 1] and x[i] > 0.0]
    times, heights = [], []
    for i in peaks:  # the parabola through each peak and its neighbours
        a, b, c = x[i - 1], x[i], x[i + 1]
        shift = 0.5 * (a - c) / (a - 2 * b + c)
        heights.append(b - 0.25 * (a - c) * shift)
        times.append(t[i] + shift * (t[1] - t[0]))
    half = len(peaks) // 2
    sigma = -np.polyfit(times[:half], np.log(heights[:half]), 1)[0]  # 1/s
    omega_d = 2.0 * math.pi / float(np.mean(np.diff(times[:half])))
    return sigma / math.hypot(sigma, omega_d), omega_d / (2.0 * math.pi)


def test_the_realistic_mesh_mode_decays_with_the_stated_damping_ratio() -> None:
    params = load_params(REALISTIC, {})
    mode = mesh_mode(params)
    assert mode.damping_ratio == pytest.approx(STATED_ZETA, rel=1e-3)
    assert mode.mesh_energy > 0.8
    measured, frequency = free_decay_damping_ratio(params)
    assert measured == pytest.approx(STATED_ZETA, rel=0.05)
    assert frequency == pytest.approx(mode.frequency * math.sqrt(1 - mode.damping_ratio**2), rel=0.01)
    assert params.mesh.damping == pytest.approx(mesh_damping_for(params, STATED_ZETA), rel=1e-3)


def test_table_1s_mesh_mode_by_free_decay_counts_the_torsional_damping() -> None:
    """Table 1's c_m alone is ζ = 0.05 %; its torsional damping to ground gives the mesh mode
    most of its 2.6 %, and the free decay measures the total, not the c_m part."""
    params = load_params(None, {})
    mode = mesh_mode(params)
    measured, _ = free_decay_damping_ratio(params, seconds=0.002)
    assert measured == pytest.approx(mode.damping_ratio, rel=0.05)
    without = mesh_mode(params.with_overrides({"pinion.torsional_damping": 0.0, "gear.torsional_damping": 0.0}))
    assert without.damping_ratio < 0.1 * mode.damping_ratio


def test_the_torsional_model_has_the_closed_form_mesh_mode() -> None:
    """Two inertias on the mesh spring: ω² = k̄ (R1²/I1 + R2²/I2), and without torsional damping
    ζ = c_m / (2 √(k̄ m_e)) with m_e = 1 / (R1²/I1 + R2²/I2)."""
    params = load_params(None, {"pinion.torsional_damping": 0.0, "gear.torsional_damping": 0.0})
    p, g = params.pinion, params.gear
    found = modes(params, "torsional")
    assert len(found) == 1
    k = linearize(params, "torsional").mesh_stiffness
    inverse_mass = p.base_radius**2 / p.inertia + g.base_radius**2 / g.inertia
    assert found[0].frequency == pytest.approx(math.sqrt(k * inverse_mass) / (2 * math.pi), rel=1e-9)
    assert found[0].damping_ratio == pytest.approx(params.mesh.damping / (2 * math.sqrt(k / inverse_mass)), rel=1e-9)


def test_settling_time_follows_the_slowest_mode() -> None:
    params = load_params(None, {})
    slowest = min(m.damping_ratio * 2 * math.pi * m.frequency for m in modes(params))
    assert settling_time(params) == pytest.approx(math.log(100) / slowest)
    assert settling_time(load_params(REALISTIC, {})) < 0.2 * settling_time(params)  # stiff, damped supports
    with pytest.raises(ValueError, match="above"):
        mesh_damping_for(params, 1e-4)  # the torsional damping alone gives more


def test_a_state_set_in_speed_mode_keeps_the_drive_torque() -> None:
    params = load_params(REALISTIC, {"background.enabled": False, "initial.state": "steady"})
    sim = Simulator(params)
    torque = sim.torque
    sim.set_state(sim.positions(), sim.velocities())
    block = sim.run(0.002)
    assert np.mean(block.column("drive_torque")) == pytest.approx(torque, rel=0.01)
