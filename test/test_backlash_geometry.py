"""Backlash from the centre distance: the back flanks touch where the involute geometry says
(closed form from the tooth thicknesses on the operating pitch circles), the backlash grows at
2 sin α' per unit of d', the back-flank force acts along the mirrored line of action, and the
kernel agrees with the NumPy reference through back-flank contact (docs/faults.md)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from gear_rig_sim.model import dynamics as dyn
from gear_rig_sim.model.params import Parameters, default_params
from gear_rig_sim.model.reference import ReferenceModel, reference_initial, reference_step
from gear_rig_sim.model.simulator import Simulator

B0 = 1e-4  # the nominal backlash, m
STATIC = {"backlash.enabled": True, "backlash.width": B0, "pinion.eccentricity": 0.0, "gear.eccentricity": 0.0}


def involute(alpha: float) -> float:
    return math.tan(alpha) - alpha


def closed_form_backlash(p: Parameters, dist: float) -> float:
    """Backlash along the line of action at the centre distance ``dist`` (m): the teeth, cut to
    leave B0 at the nominal d (on the circles of α0, s1 + s2 = p0 - B0/cos α0), thinned on the
    operating pitch circles r_i' = R_i/cos α' to s_i' = 2 r_i' (s_i/(2 r_i) + inv α0 - inv α');
    the circumferential backlash p' - s1' - s2' there, times cos α'."""
    r1, r2, n1 = p.pinion.base_radius, p.gear.base_radius, p.pinion.teeth
    a0 = math.acos((r1 + r2) / p.mesh.center_distance)
    a = math.acos((r1 + r2) / dist)
    pitch0 = 2 * math.pi * r1 / (n1 * math.cos(a0))
    s1 = s2 = 0.5 * (pitch0 - B0 / math.cos(a0))  # the split between the wheels does not matter
    thick = [2 * (rb / math.cos(a)) * (s / (2 * rb / math.cos(a0)) + involute(a0) - involute(a))
             for rb, s in ((r1, s1), (r2, s2))]
    return (2 * math.pi * r1 / (n1 * math.cos(a)) - sum(thick)) * math.cos(a)


def sample(sim: Simulator, q: list[float]) -> dict[str, float]:
    """The first output sample with the rig at rest in configuration ``q``."""
    sim.set_state(q)
    block = sim.advance(1)
    return {name: float(block.column(name)[0]) for name in
            ("mesh_deformation", "mesh_force", "mesh_stiffness", "contact_state", "pressure_angle")}


def back_contact_threshold(sim: Simulator, x1: float, y1: float, x2: float, y2: float) -> float:
    """The backlash b the kernel applies at these centre positions: on the back flank at rest
    F = k_m (δ + b), so b = F/k_m - δ, from a configuration 10 µm beyond contact."""
    r1 = sim.params.pinion.base_radius
    apart = sample(sim, [x1, y1, 0.0, x2, y2, 0.0])["mesh_deformation"]  # δ at θ = 0
    guess = 2 * B0 + 4e-3  # more than any backlash used here
    s = sample(sim, [x1, y1, (-guess - apart) / r1, x2, y2, 0.0])
    assert s["contact_state"] == -1.0
    return s["mesh_force"] / s["mesh_stiffness"] - s["mesh_deformation"]


#: Centre positions (x1, y1, x2, y2) in m: the nominal d, d' = d + 0.52 mm (the loaded distance
#: of the physical sign at 1e6 N/m), a closer, tilted pair of centres (d' ≈ d - 0.1 mm) and
#: d - 0.2 mm, too close for any play with the physical sign.
POSITIONS = [(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 5.2e-4, 0.0), (5e-5, -1e-4, -5e-5, 5e-5), (0.0, 0.0, -2e-4, 0.0)]


@pytest.mark.parametrize("sign", ["physical", "paper"])
def test_the_back_flanks_touch_at_the_involute_backlash_of_the_centre_distance(sign: str) -> None:
    p = default_params().with_overrides({**STATIC, "mesh.sign_convention": sign})
    sim = Simulator(p)
    r1, d = p.pinion.base_radius, p.mesh.center_distance
    for x1, y1, x2, y2 in POSITIONS:
        dist = math.hypot(d + x2 - x1, y2 - y1)
        change = closed_form_backlash(p, dist) - B0
        # the paper's sign negates the translational part of both flanks' deformation, and so the change
        expected = max(B0 + change if sign == "physical" else B0 - change, 0.0)  # 0: no play left
        assert back_contact_threshold(sim, x1, y1, x2, y2) == pytest.approx(expected, rel=0, abs=1e-9), (x1, x2)
        if expected <= 0.0:
            continue  # no play (physical: d - 0.2 mm; paper: d + 0.52 mm): the drive flank keeps the contact
        # and the contact starts there: 2 nm either side of δ = -b
        apart = sample(sim, [x1, y1, 0.0, x2, y2, 0.0])["mesh_deformation"]
        for offset, state in ((2e-9, 0.0), (-2e-9, -1.0)):
            s = sample(sim, [x1, y1, (-expected + offset - apart) / r1, x2, y2, 0.0])
            assert s["contact_state"] == state, (x1, x2, offset)
    # the loaded distance opens the backlash from 0.1 mm to about 0.47 mm (physical sign)
    assert closed_form_backlash(p, d + 5.2e-4) == pytest.approx(4.683e-4, rel=1e-3)
    # the previous model holds the pressure angle at α0: its backlash stays b0
    previous = Simulator(p, "previous")
    for x1, y1, x2, y2 in POSITIONS:
        assert back_contact_threshold(previous, x1, y1, x2, y2) == pytest.approx(B0, rel=0, abs=1e-12)


def test_the_backlash_grows_at_twice_the_sine_of_the_pressure_angle() -> None:
    """db/dd' = 2 sin α' by central differences of the kernel's backlash, at d and d + 0.52 mm."""
    p = default_params().with_overrides(STATIC)
    sim = Simulator(p)
    rb, d = p.pinion.base_radius + p.gear.base_radius, p.mesh.center_distance
    h = 1e-6
    for x2 in (0.0, 5.2e-4):
        slope = (back_contact_threshold(sim, 0.0, 0.0, x2 + h, 0.0)
                 - back_contact_threshold(sim, 0.0, 0.0, x2 - h, 0.0)) / (2 * h)
        assert slope == pytest.approx(2 * math.sin(math.acos(rb / (d + x2))), rel=1e-6), x2


def rest_acceleration(sim: Simulator, q: list[float]) -> np.ndarray:
    """q̈ of the rig at rest in ``q`` (the kernel's consistent acceleration; zero drive torque)."""
    sim.set_state(q)
    sim.advance(0)
    return sim._state[dyn.S_A : dyn.S_A + 6].copy()


def test_back_flank_contact_pushes_the_wheels_apart_along_the_mirrored_line_of_action() -> None:
    """At the nominal centres, 10 µm of drive-flank and of back-flank compression: the drive
    force on the gear is F (sin α0, cos α0), the back flank's F (sin α0, -cos α0) (the other
    common internal tangent of the base circles): both push the centres apart, the y
    components are opposite; the pinion gets the reactions, the torques R1 F and R2 F."""
    p = default_params().with_overrides({**STATIC, "load.drive_torque": 0.0})
    sim = Simulator(p)
    pin, gear = p.pinion, p.gear
    a0 = math.acos((pin.base_radius + gear.base_radius) / p.mesh.center_distance)
    e = 1e-5
    for u, direction, torque in ((e, math.cos(a0), -1.0), (-B0 - e, -math.cos(a0), 1.0)):
        acc = rest_acceleration(sim, [0.0, 0.0, u / pin.base_radius, 0.0, 0.0, 0.0])
        force = sample(sim, [0.0, 0.0, u / pin.base_radius, 0.0, 0.0, 0.0])["mesh_stiffness"] * e
        expected = np.array([
            -force * math.sin(a0) / pin.mass, -force * direction / pin.mass,
            torque * force * pin.base_radius / pin.inertia,
            force * math.sin(a0) / gear.mass, force * direction / gear.mass,
            torque * force * gear.base_radius / gear.inertia,
        ])
        np.testing.assert_allclose(acc, expected, rtol=1e-12)


def test_the_back_flank_force_is_the_gradient_of_its_deformation_away_from_the_nominal_centres() -> None:
    """At displaced centres the back-flank force on each centre is -F ∂(δ + b)/∂q (the
    Lagrangian's, V = k_m (δ + b)²/2), ∂ by central differences of the kernel's own δ and b, and
    close to the mirrored line of action at the present pressure and position angles."""
    p = default_params().with_overrides({**STATIC, "load.drive_torque": 0.0})
    sim = Simulator(p)
    pin, gear, d = p.pinion, p.gear, p.mesh.center_distance
    x1, y1, x2, y2 = 1e-4, -2e-4, 3e-4, 1e-4
    apart = sample(sim, [x1, y1, 0.0, x2, y2, 0.0])["mesh_deformation"]
    theta1 = (-back_contact_threshold(sim, x1, y1, x2, y2) - 1e-5 - apart) / pin.base_radius
    q = [x1, y1, theta1, x2, y2, 0.0]
    s = sample(sim, q)
    acc = rest_acceleration(sim, q)
    # generalized mesh force on x1, y1, x2, y2: m a + k x (at rest, ε = 0)
    k1, k2 = pin.bearing_stiffness, gear.bearing_stiffness
    mesh = np.array([pin.mass * acc[0] + k1 * x1, pin.mass * acc[1] + k1 * y1,
                     gear.mass * acc[3] + k2 * x2, gear.mass * acc[4] + k2 * y2])

    def approach(dq: np.ndarray) -> float:  # δ + b, from the kernel's outputs
        c = np.array(q) + dq
        return (sample(sim, list(c))["mesh_deformation"]
                + back_contact_threshold(sim, c[0], c[1], c[3], c[4]))

    h = 1e-7
    grad = []
    for i in (0, 1, 3, 4):
        step = np.zeros(6)
        step[i] = h
        grad.append((approach(step) - approach(-step)) / (2 * h))
    np.testing.assert_allclose(mesh, -s["mesh_force"] * np.array(grad), rtol=1e-5)
    # the line: the other internal tangent at α' and ψ of these centres
    cx, cy = d + x2 - x1, y2 - y1
    alpha, psi = math.acos((pin.base_radius + gear.base_radius) / math.hypot(cx, cy)), math.atan2(cy, cx)
    mirrored = np.array([math.sin(alpha + psi), -math.cos(alpha + psi)])
    on_gear = mesh[2:] / np.linalg.norm(mesh[2:])
    # 0.004 rad: eq. 5 is first order (its drive-flank gradient is 0.005 rad off its own line here)
    assert float(on_gear @ mirrored) > math.cos(0.01)
    np.testing.assert_allclose(mesh[:2], -mesh[2:], rtol=1e-12)


def test_kernel_matches_the_reference_through_back_flank_contact() -> None:
    """2000 steps from rest on the back flank at displaced centres (b(d') ≈ 0.29 mm there)
    against the NumPy reference: all three contact states occur, each where the closed form
    puts it at the sample's centre distance, and the forces agree. One mesh
    stiffness (k_u = k_l): the changes of contact are test_dynamics.py's, and a split step
    right after an impact, whose solved end falls short of the change, is placed differently
    by the two (the kernel re-splits the sliver, the reference does not)."""
    overrides: dict[str, Any] = {**STATIC, "output.sample_rate": 1e6, "integrator.tolerance": 1e-12,
                                 "load.drive_torque": 5.0, "mesh.stiffness_two_pair": 0.75e8}
    p = default_params().with_overrides(overrides)
    sim = Simulator(p)
    x1, y1, x2, y2 = -1e-4, 5e-5, 2e-4, -5e-5
    apart = sample(sim, [x1, y1, 0.0, x2, y2, 0.0])["mesh_deformation"]
    width = back_contact_threshold(sim, x1, y1, x2, y2)
    q0 = np.array([x1, y1, (-width - 2e-6 - apart) / p.pinion.base_radius, x2, y2, 0.0])
    sim.set_state(q0)
    n = 2000
    block = sim.advance(n)
    ref = ReferenceModel(p)
    state = reference_initial(ref, q0, np.zeros(6), p.load.drive_torque)
    expected = [state.q]
    for _ in range(n - 1):
        state = reference_step(ref, state, p.load.drive_torque, p.integrator.dt)
        expected.append(state.q)
    qs = np.array(expected).T
    scale = np.abs(qs).max(axis=1) + 1e-30
    assert np.all(np.abs(block.data[1:7] - qs).max(axis=1) / scale < 1e-6)  # as test_faults.py (about 6e-8)
    states = block.column("contact_state")
    assert set(np.unique(states)) == {-1.0, 0.0, 1.0}
    # every sample's state as the closed form has it at its own centre distance
    x1s, y1s, x2s, y2s = block.column("x1"), block.column("y1"), block.column("x2"), block.column("y2")
    dists = np.hypot(p.mesh.center_distance + x2s - x1s, y2s - y1s)
    delta = block.column("mesh_deformation")
    widths = np.array([closed_form_backlash(p, dist) for dist in dists])
    np.testing.assert_array_equal(states, np.where(delta > 0.0, 1.0, np.where(delta < -widths, -1.0, 0.0)))
    terms = [ref.stiffness(q) for q in qs.T]
    forces = np.array([ref.mesh_force(q, v, m) for q, v, m in zip(qs.T, block.data[7:13].T, terms)])
    same = block.column("mesh_stiffness") == np.array([k for k, _ in terms])
    assert np.abs(block.column("mesh_force") - forces)[same].max() < 1e-3 * np.abs(forces).max()
