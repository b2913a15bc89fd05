"""Physics of the new model: steady state, static equilibrium, power balance, convergence in
the time step, and long runs."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import numpy as np
import pytest

from gear_rig_sim.model.channels import INDEX
from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.reference import ReferenceModel
from gear_rig_sim.model.simulator import SampleBlock, Simulator
from gear_rig_sim.model.steady_state import steady_speed

P = default_params()
R1, R2 = P.pinion.base_radius, P.gear.base_radius
OMEGA = P.load.drive_torque / (P.pinion.torsional_damping + P.gear.torsional_damping * (R1 / R2) ** 2)
MESH_PERIOD = 2 * math.pi / (P.pinion.teeth * OMEGA)  # eq. 7, s


@pytest.fixture(scope="module")
def steady() -> SampleBlock:
    """New model from rest; the last 49 mesh cycles after 0.1 s."""
    block = Simulator(P).run(0.1 + 49 * MESH_PERIOD)
    start = int(round(0.1 / P.sample_period))
    return SampleBlock(block.data[:, start:], P.sample_period)


def gradients(block: SampleBlock, model: str = "new") -> np.ndarray:
    ref = ReferenceModel(P, model)
    q = block.data[1:7]
    return np.array([ref.gradient(q[:, i]) for i in range(len(block))]).T


def test_steady_speed_is_torque_over_torsional_damping(steady: SampleBlock) -> None:
    assert pytest.approx(311.538, rel=1e-5) == OMEGA and steady_speed(P, 45.0) == OMEGA
    assert steady.column("dtheta1").mean() == pytest.approx(OMEGA, rel=5e-3)
    assert steady.column("dtheta2").mean() == pytest.approx(-OMEGA * R1 / R2, rel=5e-3)


def test_mean_mesh_force_and_deformation(steady: SampleBlock) -> None:
    force = P.gear.torsional_damping * OMEGA * R1 / R2**2  # gear balance, eq. 18: ct2 |θ̇2| = R2 F
    assert steady.column("mesh_force").mean() == pytest.approx(force, rel=5e-3)
    elastic = steady.column("mesh_stiffness") * steady.column("mesh_deformation")
    assert elastic.mean() == pytest.approx(force, rel=5e-3)
    # Quasi-static: δ = F / k_m in each contact zone; the mean over the cycle within 3 %.
    inv_k = np.mean(1.0 / steady.column("mesh_stiffness"))
    assert steady.column("mesh_deformation").mean() == pytest.approx(force * inv_k, rel=3e-2)


def test_bearings_in_static_equilibrium_with_the_mesh_force(steady: SampleBlock) -> None:
    grad = gradients(steady)
    force = steady.column("mesh_force")
    for name, row, k in (("x1", 0, P.pinion.bearing_stiffness), ("y1", 1, P.pinion.bearing_stiffness),
                         ("x2", 3, P.gear.bearing_stiffness), ("y2", 4, P.gear.bearing_stiffness)):
        # eqs. 13-14, 16-17 averaged over whole mesh cycles: k x̄ = -mean(F ∂δ/∂x)
        assert k * steady.column(name).mean() == pytest.approx(-np.mean(force * grad[row]), rel=5e-3)
    # The physical sign: the mesh force pushes the centres apart, α rises above its nominal
    # 19.95° (the static state at k_b = 1e6 N/m: 21.52°, m_p = 1.359, d' = 50.52 mm).
    assert steady.column("x1").mean() < 0 < steady.column("x2").mean()
    alpha = math.degrees(steady.column("pressure_angle").mean())
    assert 21.4 < alpha < 21.65


@pytest.mark.parametrize(
    ("sign", "kb", "alpha", "m_p"),
    [("physical", 1e6, 21.519, 1.359), ("physical", 5e6, 20.265, 1.559), ("physical", 1e7, 20.107, 1.584),
     ("paper", 1e6, 18.346, 1.859), ("paper", 5e6, 19.630, 1.659), ("paper", 1e7, 19.790, 1.634)],
)
def test_static_state_of_both_sign_conventions(sign: str, kb: float, alpha: float, m_p: float) -> None:
    """Pressure angle and contact ratio of the loaded state (as an independent integration of
    the paper's equations gave them), and the bearings' balance k x̄ = -mean(F ∂δ/∂x)."""
    p = P.with_overrides({"mesh.sign_convention": sign, "pinion.bearing_stiffness": kb,
                          "gear.bearing_stiffness": kb, "initial.state": "steady"})
    block = Simulator(p).run(0.03)
    tail = block.data[:, block.data.shape[1] // 3:]
    index = INDEX
    assert math.degrees(tail[index["pressure_angle"]].mean()) == pytest.approx(alpha, abs=0.02)
    assert tail[index["contact_ratio"]].mean() == pytest.approx(m_p, abs=0.003)
    ref = ReferenceModel(p)
    x1 = tail[index["x1"]].mean()
    grad = np.array([ref.gradient(q)[0] for q in tail[1:7].T])
    # eq. 13 averaged: k1 x̄1 = -mean(F ∂δ/∂x1), and the force pushes the pinion away from the
    # gear (x1 < 0) only with the physical sign
    assert kb * x1 == pytest.approx(-np.mean(tail[index["mesh_force"]] * grad), rel=5e-3)
    assert (x1 < 0) == (sign == "physical")


def test_power_balance(steady: SampleBlock) -> None:
    grad = gradients(steady)
    v = steady.data[7:13]
    ddelta = np.sum(grad * v, axis=0)
    p_in = P.load.drive_torque * v[2]
    p_out = (P.pinion.radial_damping * (v[0] ** 2 + v[1] ** 2) + P.gear.radial_damping * (v[3] ** 2 + v[4] ** 2)
             + P.pinion.torsional_damping * v[2] ** 2 + P.gear.torsional_damping * v[5] ** 2
             + P.mesh.damping * ddelta**2)
    assert p_out.mean() == pytest.approx(p_in.mean(), rel=1e-2)


def energy_terms(p, block: SampleBlock, model: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stored energy E (eqs. 8-9), net input power (M θ̇1 - 2F, eqs. 10-11) and δ² at each sample."""
    ref = ReferenceModel(p, model)
    q, v = block.data[1:7], block.data[7:13]
    delta = block.column("mesh_deformation")
    grad = np.array([ref.gradient(q[:, i]) for i in range(len(block))]).T
    kin = 0.5 * (p.pinion.mass * (v[0] ** 2 + v[1] ** 2) + p.pinion.inertia * v[2] ** 2
                 + p.gear.mass * (v[3] ** 2 + v[4] ** 2) + p.gear.inertia * v[5] ** 2)
    pot = 0.5 * (
        p.pinion.bearing_stiffness * (q[0] ** 2 + q[1] ** 2) + p.gear.bearing_stiffness * (q[3] ** 2 + q[4] ** 2)
                 + block.column("mesh_stiffness") * delta**2)
    diss = (p.pinion.radial_damping * (v[0] ** 2 + v[1] ** 2) + p.gear.radial_damping * (v[3] ** 2 + v[4] ** 2)
            + p.pinion.torsional_damping * v[2] ** 2 + p.gear.torsional_damping * v[5] ** 2
            + p.mesh.damping * np.sum(grad * v, axis=0) ** 2)
    return kin + pot, p.load.drive_torque * v[2] - diss, delta**2


@pytest.mark.parametrize("model", ["previous", "new"])
def test_energy_balance_through_the_transient(model: str) -> None:
    """E(t) - E(0) = ∫ (M θ̇1 - 2F) dt + Σ ½ Δk_m δ² (the parametric work of the square wave)."""
    p = P.with_overrides({"output.sample_rate": 1e6})
    block = Simulator(p, model).run(0.01)
    energy, power, delta2 = energy_terms(p, block, model)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * p.integrator.dt)])
    dk = np.diff(block.column("mesh_stiffness"))
    parametric = np.concatenate([[0.0], np.cumsum(0.5 * dk * delta2[1:])])
    assert np.count_nonzero(dk) >= 10
    input_work = np.sum(p.load.drive_torque * block.column("dtheta1")) * p.integrator.dt
    imbalance = energy - energy[0] - work - parametric
    assert np.abs(imbalance).max() < 2e-4 * input_work


def delta_trace(dt: float, duration: float, **overrides: float) -> np.ndarray:
    p = P.with_overrides({"integrator.dt": dt, **overrides})
    return Simulator(p).run(duration).column("mesh_deformation")


def test_second_order_convergence_with_smooth_stiffness() -> None:
    smooth = {"mesh.stiffness_one_pair": 1e8, "mesh.stiffness_two_pair": 1e8}
    traces = [delta_trace(dt, 0.005, **smooth) for dt in (4e-6, 2e-6, 1e-6, 5e-7)]
    errors = [np.abs(a - b).max() for a, b in itertools.pairwise(traces)]
    orders = [math.log2(e1 / e2) for e1, e2 in itertools.pairwise(errors)]
    assert all(1.9 < order < 2.1 for order in orders), orders


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2)))


def test_default_step_against_a_hundred_times_finer_one() -> None:
    """Square-wave stiffness, 20 ms from rest: δ at dt = 1e-6 s within 1 % RMS of dt = 1e-8 s."""
    fine = delta_trace(1e-8, 0.02)
    errors = [rms(delta_trace(dt, 0.02) - fine) / rms(fine) for dt in (1e-6, 5e-7, 2.5e-7)]
    assert errors[0] < 1e-2
    # Still second order: the changes of contact are resolved inside the steps.
    assert all(3.2 < e1 / e2 < 4.8 for e1, e2 in itertools.pairwise(errors)), errors


def test_mesh_deformation_exact_after_1e7_rad() -> None:
    """The same relative state at θ1 ≈ 1e7 rad and near zero gives the same δ(t)."""
    p = P.with_overrides({"initial.state": "steady"})
    base = Simulator(p)
    q0, v0 = base.positions(), base.velocities()
    cycles = round(1e7 * p.pinion.teeth / (2 * math.pi))
    turn1 = 2 * math.pi * cycles / p.pinion.teeth  # whole mesh cycles: the same mesh phase
    far = q0.copy()
    far[2] += turn1
    far[5] = q0[5] - turn1 * R1 / R2
    u_far = Fraction(R1) * Fraction(far[2]) + Fraction(R2) * Fraction(far[5])
    near = q0.copy()
    near[5] = float(u_far / Fraction(R2))  # R1 θ1 + R2 θ2 equal to the far state's
    a, b = Simulator(p), Simulator(p)
    a.set_state(near, v0)
    b.set_state(far, v0)
    da, db = a.run(0.01).column("mesh_deformation"), b.run(0.01).column("mesh_deformation")
    # θ1 ≈ 1e7 rad is a float good to 1e-9 rad, i.e. a mesh phase to 3e-9 cycles: the traces
    # agree to that (δ itself is carried exactly). R1 θ1 + R2 θ2 formed from the angles would
    # already be off by ~3e-11 m (2e-6 of δ) before the first step.
    assert np.abs(da - db).max() < 2e-7 * np.abs(da).max()
