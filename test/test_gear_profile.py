"""Tests of the gear-pair drawing geometry (gear_rig_sim.viewer.gear_profile)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.path import Path

from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.physics_checks import nominal_contact_ratio
from gear_rig_sim.viewer import gear_profile as gp


@pytest.fixture(scope="module")
def geometry() -> gp.PairGeometry:
    return gp.pair_geometry(default_params())


def test_involute_function() -> None:
    phi = np.array([0.0, 0.2, math.radians(20.0)])
    assert np.allclose(gp.involute(phi), np.tan(phi) - phi)
    assert gp.involute(math.radians(20.0)) == pytest.approx(0.014904, abs=1e-6)


def test_pair_geometry_matches_the_paper(geometry: gp.PairGeometry) -> None:
    # Table 1 / section 4: N = 20, 30; d = 50 mm; pitch radii 20 and 30 mm; module 2 mm.
    assert geometry.module == pytest.approx(0.002)
    assert geometry.pinion.pitch_radius == pytest.approx(0.020)
    assert geometry.gear.pitch_radius == pytest.approx(0.030)
    assert math.degrees(geometry.pressure_angle) == pytest.approx(19.95, abs=0.01)
    assert geometry.pinion.root_radius == pytest.approx(0.0175)
    assert geometry.gear.root_radius == pytest.approx(0.0275)


def test_tooth_is_half_a_pitch_thick_on_the_pitch_circle(geometry: gp.PairGeometry) -> None:
    for wheel in (geometry.pinion, geometry.gear):
        beta = float(wheel.half_angle(wheel.pitch_radius))
        assert 2.0 * beta == pytest.approx(wheel.angular_pitch / 2.0, rel=1e-12)
        assert float(wheel.half_angle(wheel.addendum_radius)) > 0.0  # not pointed


def test_outline_radii_stay_between_root_and_addendum(geometry: gp.PairGeometry) -> None:
    for wheel in (geometry.pinion, geometry.gear):
        outline = gp.wheel_outline(wheel)
        radius = np.hypot(outline[:, 0], outline[:, 1])
        assert np.all(radius >= wheel.root_radius - 1e-12)
        assert np.all(radius <= wheel.addendum_radius + 1e-12)
        assert np.allclose(outline[0], outline[-1])
        # The involute flank: polar angle = base half-angle - inv(acos(R_b / r)) on each point above R_b.
        tooth = gp.tooth_outline(wheel)
        flank = tooth[: int(np.argmax(tooth[:, 0])) + 1]
        flank = flank[flank[:, 0] > wheel.base_radius * (1 + 1e-12)]
        expected = wheel.base_half_angle - gp.involute(np.arccos(wheel.base_radius / flank[:, 0]))
        assert np.allclose(-flank[:, 1], expected, rtol=1e-12)


def _penetration(geometry: gp.PairGeometry, theta1: float, theta2: float) -> tuple[float, float]:
    """Deepest point of the pinion outline inside the gear body, and the smallest gap (m)."""
    d = geometry.center_distance
    pinion = gp.place(gp.wheel_outline(geometry.pinion, flank_points=40), (0.0, 0.0), theta1)
    gear = gp.place(gp.wheel_outline(geometry.gear, flank_points=40), (d, 0.0), theta2)
    inside = Path(gear).contains_points(pinion, radius=-1e-9)
    dist = np.min(np.hypot(pinion[:, None, 0] - gear[None, :, 0], pinion[:, None, 1] - gear[None, :, 1]), axis=1)
    deepest = float(dist[inside].max()) if inside.any() else 0.0
    return deepest, float(dist.min())


def test_teeth_mesh_when_the_gear_turns_the_other_way(geometry: gp.PairGeometry) -> None:
    ratio = geometry.pinion.teeth / geometry.gear.teeth
    for theta1 in np.linspace(0.0, geometry.pinion.angular_pitch, 7):
        deepest, gap = _penetration(geometry, theta1, -ratio * theta1)
        assert deepest < 2e-5  # polyline chords only, no interpenetration of teeth
        assert gap < 1e-4  # and the flanks touch (zero backlash)


def test_teeth_would_collide_if_the_gear_turned_with_the_pinion(geometry: gp.PairGeometry) -> None:
    ratio = geometry.pinion.teeth / geometry.gear.teeth
    theta1 = geometry.pinion.angular_pitch / 4
    deepest, _ = _penetration(geometry, theta1, ratio * theta1)
    assert deepest > 2e-4


def test_pitch_radii_and_pressure_angle_follow_the_centre_distance(geometry: gp.PairGeometry) -> None:
    r1, r2 = geometry.pitch_radii(0.0495)
    assert float(r1 + r2) == pytest.approx(0.0495)
    assert float(r1 / r2) == pytest.approx(0.0188 / 0.0282)
    assert float(geometry.pressure_angle_at(0.0495)) == pytest.approx(math.acos(0.047 / 0.0495))


def test_line_of_action_is_tangent_to_both_base_circles(geometry: gp.PairGeometry) -> None:
    c1 = np.array([[0.0, 0.0], [4e-4, -2e-3]])
    c2 = np.array([[0.05, 0.0], [0.05 - 3e-4, 1e-3]])
    lines = gp.mesh_lines(geometry, c1, c2)
    for c, t, r in ((c1, lines.tangent_pinion, 0.0188), (c2, lines.tangent_gear, 0.0282)):
        assert np.allclose(np.hypot(*(t - c).T), r)
        direction = lines.tangent_gear - lines.tangent_pinion
        assert np.allclose(np.einsum("ij,ij->i", t - c, direction), 0.0, atol=1e-15)
    d_prime = np.hypot(*(c2 - c1).T)
    assert np.allclose(lines.center_distance, d_prime)
    assert np.allclose(lines.pressure_angle, np.arccos(0.047 / d_prime))
    # The pitch point lies on the line of action.
    a = lines.pitch_point - lines.tangent_pinion
    b = lines.tangent_gear - lines.tangent_pinion
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    assert np.allclose(cross, 0.0, atol=1e-15)
    # Path of contact / base pitch is the contact ratio (eq. 6) at the nominal centres.
    path = np.hypot(*(lines.contact_end - lines.contact_start)[0])
    assert path / geometry.base_pitch == pytest.approx(nominal_contact_ratio(default_params()))


def test_circle_and_place() -> None:
    ring = gp.circle(0.01, points=64, center=(1.0, 2.0))
    assert ring.shape == (65, 2)
    assert np.allclose(np.hypot(ring[:, 0] - 1.0, ring[:, 1] - 2.0), 0.01)
    moved = gp.place([[1.0, 0.0]], (0.5, 0.0), math.pi / 2)
    assert np.allclose(moved, [[0.5, 1.0]])


def _drive_flank_on_line_of_action(geometry: gp.PairGeometry, centre_angle: float, theta1: float) -> float:
    """Where the drawn drive flank of the pinion tooth at ``centre_angle`` crosses the line of
    action at the nominal centres: distance from T1 (m), from the outline itself."""
    wheel = geometry.pinion
    tooth = gp.tooth_outline(wheel, flank_points=400)
    flank = tooth[tooth[:, 1] > 0]  # the flank at positive angles leads when the pinion turns CCW
    flank = flank[flank[:, 0] > wheel.base_radius * 1.0001]
    points = np.column_stack(
        (
            flank[:, 0] * np.cos(flank[:, 1] + centre_angle + theta1),
            flank[:, 0] * np.sin(flank[:, 1] + centre_angle + theta1),
        )
    )
    lines = gp.mesh_lines(geometry, (0.0, 0.0), (geometry.center_distance, 0.0))
    t1, t2 = lines.tangent_pinion[0], lines.tangent_gear[0]
    direction = (t2 - t1) / np.hypot(*(t2 - t1))
    rel = points - t1
    off_line = rel[:, 0] * direction[1] - rel[:, 1] * direction[0]
    k = int(np.argmin(np.abs(off_line)))
    assert abs(off_line[k]) < 2e-5
    return float(rel[k] @ direction)


def test_model_tooth_numbers_enter_contact_at_their_mesh_cycle(geometry: gp.PairGeometry) -> None:
    p = geometry.pinion
    alpha = geometry.pressure_angle
    gear = geometry.gear
    s_start = geometry.center_distance * math.sin(alpha) - math.sqrt(gear.addendum_radius**2 - gear.base_radius**2)
    for n in (0, 1, 7):
        pinion_angle, gear_angle = gp.model_tooth_angles(geometry, n)
        theta1 = n * p.angular_pitch  # start of mesh cycle n
        s = _drive_flank_on_line_of_action(geometry, pinion_angle, theta1)
        # The involute property the numbering relies on: s = R1 (phi + theta1 + beta_b + alpha).
        assert s == pytest.approx(p.base_radius * (pinion_angle + theta1 + p.base_half_angle + alpha), abs=2e-5)
        assert abs(s - s_start) <= geometry.base_pitch / 2  # tooth n is the one entering contact
        # Its mate is the gear tooth half a circular pitch ahead of it: arcs along the pitch
        # circles, counted in the direction the pitch point moves (up, +y, at theta = 0).
        arc_pinion = p.pitch_radius * pinion_angle
        arc_gear = geometry.gear.pitch_radius * (math.pi - gear_angle)
        assert arc_gear - arc_pinion == pytest.approx(math.pi * geometry.module / 2, rel=1e-9)


def test_backlash_thins_the_teeth_and_opens_the_back_flanks() -> None:
    params = default_params().with_overrides({"backlash.enabled": True, "backlash.width": 2e-4})
    loose = gp.pair_geometry(params)
    tight = gp.pair_geometry(default_params())
    for a, b in ((loose.pinion, tight.pinion), (loose.gear, tight.gear)):
        assert b.base_half_angle - a.base_half_angle == pytest.approx(2e-4 / (4 * a.base_radius))
    assert loose.gear.phase - tight.gear.phase == pytest.approx(2e-4 / (2 * loose.gear.base_radius))
    ratio = loose.pinion.teeth / loose.gear.teeth
    for theta1 in np.linspace(0.0, loose.pinion.angular_pitch, 4):
        deepest, gap = _penetration(loose, theta1, -ratio * theta1)
        assert deepest < 2e-5 and gap < 1e-4  # drive flanks still touch at delta = 0
