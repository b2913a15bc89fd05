"""Geometry and mesh stiffness: eqs. 2-6 and 19-30 against direct evaluation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_rig_sim.model.geometry import NEW, PREVIOUS, TORSIONAL, contact_ratio, mesh_geometry, path_of_addenda
from gear_rig_sim.model.mesh import crossing_fraction, mesh_phase, mesh_stiffness
from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.reference import ReferenceModel

P = default_params().with_overrides({"mesh.sign_convention": "paper"})  # eq. 5 as printed: sign +1
R1, R2, D = P.pinion.base_radius, P.gear.base_radius, P.mesh.center_distance
RB = R1 + R2
COS0 = RB / D
SIN0 = math.sqrt(1 - COS0**2)


def kernel_delta(model: int, q: np.ndarray) -> tuple[float, np.ndarray]:
    x1, y1, t1, x2, y2, t2 = q
    delta, gx, gy, *_ = mesh_geometry(model, x1, y1, x2, y2, R1 * t1 + R2 * t2, D, RB, COS0, SIN0, 1.0)
    return delta, np.array([-gx, -gy, R1, gx, gy, R2])


def test_undeformed_configuration() -> None:
    delta, grad = kernel_delta(NEW, np.zeros(6))
    assert delta == 0.0
    np.testing.assert_allclose(grad, [-SIN0, -COS0, R1, SIN0, COS0, R2], rtol=1e-14)
    assert math.degrees(math.acos(COS0)) == pytest.approx(19.948, abs=1e-3)  # "20°" of section 4


@pytest.mark.parametrize("seed", range(5))
def test_gradient_matches_eqs_19_to_26_and_finite_differences(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = np.concatenate([rng.normal(0, 5e-4, 2), rng.normal(0, 1, 1), rng.normal(0, 5e-4, 2), rng.normal(0, 1, 1)])
    ref = ReferenceModel(P, "new")
    delta, grad = kernel_delta(NEW, q)
    assert delta == pytest.approx(ref.delta(q), rel=1e-9, abs=1e-15)
    np.testing.assert_allclose(grad, ref.gradient(q), rtol=1e-9, atol=1e-12)
    h = 1e-8
    fd = [(ref.delta(q + h * e) - ref.delta(q - h * e)) / (2 * h) for e in np.eye(6)]
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("model", [NEW, PREVIOUS])
def test_the_physical_sign_negates_the_translational_part(model: int) -> None:
    rng = np.random.default_rng(7)
    q = np.concatenate([rng.normal(0, 5e-4, 2), rng.normal(0, 1, 1), rng.normal(0, 5e-4, 2), rng.normal(0, 1, 1)])
    x1, y1, t1, x2, y2, t2 = q
    u = R1 * t1 + R2 * t2
    paper = mesh_geometry(model, x1, y1, x2, y2, u, D, RB, COS0, SIN0, 1.0)
    physical = mesh_geometry(model, x1, y1, x2, y2, u, D, RB, COS0, SIN0, -1.0)
    assert physical[0] - u == pytest.approx(-(paper[0] - u), rel=1e-12)
    assert (physical[1], physical[2]) == (-paper[1], -paper[2]) and physical[3:] == paper[3:]
    ref = ReferenceModel(default_params(), "new" if model == NEW else "previous")  # physical: the default
    assert ref.delta(q) == pytest.approx(physical[0], rel=1e-9)
    np.testing.assert_allclose(ref.gradient(q), [-physical[1], -physical[2], R1, physical[1], physical[2], R2],
                               rtol=1e-9)


def test_previous_and_torsional_models() -> None:
    q = np.array([1e-4, -2e-4, 0.3, -1e-4, 3e-4, -0.2])
    delta, grad = kernel_delta(PREVIOUS, q)
    assert delta == pytest.approx((q[3] - q[0]) * SIN0 + (q[4] - q[1]) * COS0 + R1 * q[2] + R2 * q[5])  # eq. 30
    np.testing.assert_allclose(grad, [-SIN0, -COS0, R1, SIN0, COS0, R2])
    delta, grad = kernel_delta(TORSIONAL, q)
    assert delta == pytest.approx(R1 * q[2] + R2 * q[5])  # eqs. 37-38
    np.testing.assert_allclose(grad, [0, 0, R1, 0, 0, R2])


def test_pressure_angle_and_contact_ratio_follow_centre_distance() -> None:
    path = path_of_addenda(P.pinion.addendum_radius, R1, P.gear.addendum_radius, R2)
    inv_pb = 1.0 / P.mesh.base_pitch
    nominal = mesh_geometry(NEW, 0.0, 0.0, 0.0, 0.0, 0.0, D, RB, COS0, SIN0, 1.0)
    closer = mesh_geometry(NEW, 2e-4, 0.0, -2e-4, 0.0, 0.0, D, RB, COS0, SIN0, 1.0)
    # Centres closer: cos α = (R1+R2)/d' grows, α falls, ℓ = d' sin α shrinks, m_p grows (eq. 6).
    assert closer[3] > nominal[3] and closer[5] < nominal[5]
    assert contact_ratio(closer[5], path, inv_pb) > contact_ratio(nominal[5], path, inv_pb)
    assert contact_ratio(nominal[5], path, inv_pb) == pytest.approx(1.6088775, rel=1e-6)
    dprime = D - 4e-4
    assert math.atan2(closer[4], closer[3]) == pytest.approx(math.acos(RB / dprime), rel=1e-12)  # eq. 3
    assert math.isnan(mesh_geometry(NEW, 2e-3, 0.0, -2e-3, 0.0, 0.0, D, RB, COS0, SIN0, 1.0)[5])


def test_square_wave_two_pair_fraction() -> None:
    m_p = 1.61
    phases = (np.arange(100000) + 0.5) / 100000
    k = np.array([mesh_stiffness(p, m_p, 1.0, 2.0) for p in phases])
    assert np.mean(k == 2.0) == pytest.approx(m_p - 1.0, abs=1e-4)  # Fig. 4
    assert k[0] == 2.0 and k[-1] == 1.0  # two pairs first in the cycle
    assert mesh_stiffness(0.99, 2.5, 1.0, 2.0) == 2.0 and mesh_stiffness(0.0, 0.9, 1.0, 2.0) == 1.0


def test_mesh_phase_and_crossings() -> None:
    assert mesh_phase(2 * math.pi / 20 * 3.25, 0.0, 20 / (2 * math.pi)) == pytest.approx(0.25)
    assert mesh_phase(-2 * math.pi / 20 * 0.25, 0.0, 20 / (2 * math.pi)) == pytest.approx(0.75)
    assert crossing_fraction(0.5, 0.2, 0.6, 0.6) == pytest.approx((0.5, True))  # up to m_p - 1 = 0.6
    assert crossing_fraction(0.9, 0.2, 0.6, 0.6) == pytest.approx((0.5, False))  # up to the cycle end
    assert crossing_fraction(0.1, 0.2, 0.6, 0.6) == (1.0, False)
    assert crossing_fraction(0.7, -0.2, 0.6, 0.6) == pytest.approx((0.5, True))  # reverse rotation
    assert crossing_fraction(0.5, 0.2, 1.3, 1.3) == (1.0, False)  # no changes of contact
    # the two-pair boundary moves back from 0.6 to 0.5 as the phase moves from 0.5 by 0.2:
    # they meet where 0.5 + 0.2 f = 0.6 - 0.1 f, f = 1/3 (with m_p frozen at the end: f = 0)
    assert crossing_fraction(0.5, 0.2, 0.6, 0.5) == pytest.approx((1 / 3, True))
    assert crossing_fraction(0.55, 0.2, 0.6, 0.45)[0] == pytest.approx(0.05 / 0.35)
