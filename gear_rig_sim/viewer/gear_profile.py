"""Gear-pair drawing geometry: involute tooth outlines, circles and the line of action (NumPy).

Everything here is plain NumPy, in SI units (m, rad), in a frame with x along the nominal line
of centres (pinion centre at the origin, gear centre at ``(d, 0)``) and y up; angles are
counter-clockwise. Wheel outlines are given in the wheel's own body frame (centre at the origin,
unrotated); the viewer rotates them by θ1 and θ2 (the gear turns the other way because θ2 < 0
when the pinion drives with θ1 > 0: rigid rolling gives ``R1 θ1 + R2 θ2 = 0``).

Formulas used (the paper's notation: base radii R1, R2, addendum radii A1, A2, centre distance
d, base pitch p_b; standard involute-gear geometry for the rest):

* Involute function: ``inv φ = tan φ − φ``. A point of an involute of the base circle R_b at
  radius r has the profile angle ``φ = acos(R_b / r)`` and the polar angle ``inv φ`` from the
  involute's start on the base circle; its roll angle is ``tan φ = √(r² − R_b²) / R_b``.
* Pressure angle at a centre distance d' (paper eq. 3): ``cos α = (R1 + R2) / d'``; operating
  pitch radii ``r_i' = R_i d' / (R1 + R2)`` (the pitch point divides d' in the ratio R1 : R2).
* Tooth thickness (zero backlash at the nominal centre distance d, no profile shift): the tooth
  is half a circular pitch thick on the nominal pitch circle, so its angular half-thickness at
  radius r is ``β(r) = π / (2N) + inv α0 − inv φ(r)`` with ``cos α0 = (R1 + R2) / d``.
* Module ``m = 2d / (N1 + N2)``; root radius ``R_f = d − A_mate − c`` with the standard bottom
  clearance ``c = 0.25 m`` (the root circle clears the mating addendum circle by c). Below the
  base circle the flank is drawn as a radial line down to the root circle.
* Line of action: the common internal tangent of the base circles, through the pitch point,
  inclined at α to the normal of the line of centres (position angle ψ, paper eq. 4). Its
  tangent points are ``T1 = C1 + R1 (cos α u − sin α v)`` and ``T2 = C2 − R2 (cos α u − sin α v)``
  with u along the line of centres and v normal to it; length ``d' sin α``.
* Path of contact: the part of the line of action between the addendum circles, from
  ``|T1T2| − √(A2² − R2²)`` to ``√(A1² − R1²)`` measured from T1; its length divided by p_b is
  the contact ratio (paper eq. 6).

* Backlash b (``backlash.enabled``, measured along the line of action): each tooth is thinner
  by b/2, i.e. its half-angle by ``b / (4 R_b)``, and the gear is turned by ``b / (2 R2)``
  so that the drive flanks touch at δ = 0 and the back flanks are b apart.

Phasing at θ1 = θ2 = 0: tooth 0 of the pinion points along +x (at the gear) and a tooth space of
the gear faces it, so the two wheels mesh on the line of centres.

Tooth numbers of the model (:mod:`gear_rig_sim.model.faults`): in mesh cycle n (⌊N1 θ1 / 2π⌋) pinion
tooth n and gear tooth n come into contact. The drive flank of a pinion tooth whose centre line
is at angle φ meets the line of action at ``R1 (φ + θ1 + β_b + α)`` from T1, so it enters the
path of contact at ``θ1 = s_start / R1 − α − β_b − φ``; :func:`model_tooth_angles` gives the
body-frame angles of the drawn teeth that the model numbers n (to within a fraction of a
pitch: the model's mesh phase is not tied to the drawn involutes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gear_rig_sim.model.params import Parameters
from gear_rig_sim.model.sections import GearBody

FloatArray = NDArray[np.float64]

#: Standard bottom clearance as a fraction of the module (ISO 53 basic rack).
CLEARANCE_FACTOR = 0.25


def involute(phi: ArrayLike) -> FloatArray:
    """The involute function ``inv φ = tan φ − φ`` (φ in rad)."""
    phi = np.asarray(phi, dtype=np.float64)
    out: FloatArray = np.tan(phi) - phi
    return out


@dataclass(frozen=True)
class WheelGeometry:
    """Drawing geometry of one wheel (pinion or gear), SI units.

    Attributes:
        teeth: tooth number N.
        base_radius: base circle radius R_b, m.
        addendum_radius: addendum (tip) circle radius A, m.
        root_radius: root circle radius R_f, m.
        pitch_radius: nominal pitch circle radius (at the nominal centre distance), m.
        base_half_angle: angular half-thickness of a tooth on the base circle, rad.
        phase: angle of the centre line of tooth 0 in the body frame, rad.
    """

    teeth: int
    base_radius: float
    addendum_radius: float
    root_radius: float
    pitch_radius: float
    base_half_angle: float
    phase: float

    @property
    def angular_pitch(self) -> float:
        """Angle between neighbouring teeth, rad."""
        return 2.0 * math.pi / self.teeth

    def half_angle(self, radius: ArrayLike) -> FloatArray:
        """Angular half-thickness β(r) of a tooth at radius r ≥ R_b (m), rad."""
        r = np.maximum(np.asarray(radius, dtype=np.float64), self.base_radius)
        return self.base_half_angle - involute(np.arccos(self.base_radius / r))


@dataclass(frozen=True)
class PairGeometry:
    """Drawing geometry of the gear pair at its nominal centre distance, SI units."""

    pinion: WheelGeometry
    gear: WheelGeometry
    center_distance: float  #: nominal d, m
    base_pitch: float  #: p_b, m
    module: float  #: m = 2d / (N1 + N2), m
    pressure_angle: float  #: nominal α0 = acos((R1 + R2) / d), rad

    def pitch_radii(self, center_distance: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
        """Operating pitch radii ``R_i d' / (R1 + R2)`` at centre distance d' (default: nominal), m."""
        d = self.center_distance if center_distance is None else center_distance
        d_arr = np.asarray(d, dtype=np.float64)
        total = self.pinion.base_radius + self.gear.base_radius
        return d_arr * self.pinion.base_radius / total, d_arr * self.gear.base_radius / total

    def pressure_angle_at(self, center_distance: ArrayLike) -> FloatArray:
        """Pressure angle ``acos((R1 + R2) / d')`` at centre distance d' (paper eq. 3), rad."""
        d = np.asarray(center_distance, dtype=np.float64)
        return np.arccos((self.pinion.base_radius + self.gear.base_radius) / d)


def _wheel(
    body: GearBody, pitch_radius: float, root_radius: float, alpha0: float, phase: float, backlash: float
) -> WheelGeometry:
    return WheelGeometry(
        teeth=body.teeth,
        base_radius=body.base_radius,
        addendum_radius=body.addendum_radius,
        root_radius=root_radius,
        pitch_radius=pitch_radius,
        base_half_angle=math.pi / (2 * body.teeth) + float(involute(alpha0)) - backlash / (4.0 * body.base_radius),
        phase=phase,
    )


def pair_geometry(params: Parameters) -> PairGeometry:
    """The drawing geometry of the parameters' gear pair (see the module docstring)."""
    p, g, d = params.pinion, params.gear, params.mesh.center_distance
    backlash = params.backlash.width if params.backlash.enabled else 0.0
    alpha0 = math.acos((p.base_radius + g.base_radius) / d)
    module = 2.0 * d / (p.teeth + g.teeth)
    clearance = CLEARANCE_FACTOR * module
    total = p.base_radius + g.base_radius
    root_p = max(d - g.addendum_radius - clearance, 0.5 * p.base_radius)
    root_g = max(d - p.addendum_radius - clearance, 0.5 * g.base_radius)
    return PairGeometry(
        pinion=_wheel(p, d * p.base_radius / total, root_p, alpha0, 0.0, backlash),
        gear=_wheel(
            g, d * g.base_radius / total, root_g, alpha0,
            math.pi + math.pi / g.teeth + backlash / (2 * g.base_radius), backlash,
        ),
        center_distance=d,
        base_pitch=params.mesh.base_pitch,
        module=module,
        pressure_angle=alpha0,
    )


def _polar(radius: FloatArray, angle: FloatArray) -> FloatArray:
    return np.column_stack((radius * np.cos(angle), radius * np.sin(angle)))


def tooth_outline(wheel: WheelGeometry, flank_points: int = 10, tip_points: int = 4) -> FloatArray:
    """One tooth centred on angle 0 in polar form: rows (r, angle), from root to root, m and rad.

    Order: the flank at negative angles from the root up to the tip, the tip arc, and the flank
    at positive angles back down to the root (counter-clockwise around the wheel).
    """
    rb, ra, rf = wheel.base_radius, wheel.addendum_radius, wheel.root_radius
    start = max(rb, rf)
    # Sample the involute uniformly in roll angle (denser where it curves most, near R_b).
    roll = np.linspace(
        math.sqrt(max(start * start - rb * rb, 0.0)) / rb, math.sqrt(ra * ra - rb * rb) / rb, flank_points
    )
    r_flank = rb * np.sqrt(1.0 + roll * roll)
    beta = wheel.base_half_angle - (roll - np.arctan(roll))
    if rf < rb:
        r_flank = np.concatenate(([rf], r_flank))
        beta = np.concatenate(([wheel.base_half_angle], beta))
    tip = np.linspace(-beta[-1], beta[-1], tip_points + 2)[1:-1]
    radius = np.concatenate((r_flank, np.full(tip.size, ra), r_flank[::-1]))
    angle = np.concatenate((-beta, tip, beta[::-1]))
    return np.column_stack((radius, angle))


def wheel_outline(
    wheel: WheelGeometry, flank_points: int = 10, tip_points: int = 4, root_points: int = 4
) -> FloatArray:
    """Closed outline of the whole wheel (all teeth and root arcs) in the body frame, shape (n, 2), m."""
    tooth = tooth_outline(wheel, flank_points, tip_points)
    pitch = wheel.angular_pitch
    root_start = tooth[-1, 1]
    root_arc = np.linspace(root_start, pitch - root_start, root_points + 2)[1:-1]
    one_r = np.concatenate((tooth[:, 0], np.full(root_arc.size, wheel.root_radius)))
    one_a = np.concatenate((tooth[:, 1], root_arc))
    k = np.arange(wheel.teeth)[:, None]
    angles = (one_a[None, :] + wheel.phase + k * pitch).ravel()
    radii = np.tile(one_r, wheel.teeth)
    points = _polar(radii, angles)
    return np.vstack((points, points[:1]))


def circle(radius: float, points: int = 180, center: ArrayLike = (0.0, 0.0)) -> FloatArray:
    """Closed polyline of a circle, shape (points + 1, 2), m."""
    angle = np.linspace(0.0, 2.0 * math.pi, points + 1)
    c = np.asarray(center, dtype=np.float64)
    return c + _polar(np.full(angle.size, float(radius)), angle)


def place(points: ArrayLike, center: ArrayLike, angle: float) -> FloatArray:
    """Body-frame points rotated by ``angle`` (rad, counter-clockwise) and moved to ``center`` (m)."""
    pts = np.asarray(points, dtype=np.float64)
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    out: FloatArray = pts @ rot.T + np.asarray(center, dtype=np.float64)
    return out


def model_tooth_angles(geometry: PairGeometry, tooth: int) -> tuple[float, float]:
    """Body-frame centre-line angles (rad) of the drawn pinion and gear teeth that the model
    numbers ``tooth`` (both come into contact in mesh cycles tooth, tooth + N, ...)."""
    p, g = geometry.pinion, geometry.gear
    alpha = geometry.pressure_angle
    length = geometry.center_distance * math.sin(alpha)
    s_start = length - math.sqrt(g.addendum_radius**2 - g.base_radius**2)
    offset = s_start / p.base_radius - alpha - p.base_half_angle  # θ1 at which the tooth at φ = 0 enters
    k0 = round(-offset / p.angular_pitch)  # the tooth that enters nearest θ1 = 0 is at -k0 pitches
    j = tooth + k0
    pinion = p.phase - j * p.angular_pitch
    # The gear tooth driven by pinion tooth j sits just above it: a half pitch before the space.
    gear = g.phase - g.angular_pitch + j * g.angular_pitch
    return pinion, gear


@dataclass(frozen=True)
class MeshLines:
    """Line of action and path of contact for n configurations; arrays of shape (n, 2) in m, (n,) in rad."""

    pitch_point: FloatArray  #: P, on the line of centres at R1 d'/(R1+R2) from C1
    tangent_pinion: FloatArray  #: T1, tangent point on the pinion base circle
    tangent_gear: FloatArray  #: T2, tangent point on the gear base circle
    contact_start: FloatArray  #: where the gear addendum circle cuts the line of action
    contact_end: FloatArray  #: where the pinion addendum circle cuts the line of action
    center_distance: FloatArray  #: d', m
    position_angle: FloatArray  #: ψ, rad (paper eq. 4)
    pressure_angle: FloatArray  #: α used for the drawing, rad


def mesh_lines(
    geometry: PairGeometry,
    pinion_center: ArrayLike,
    gear_center: ArrayLike,
    pressure_angle: ArrayLike | None = None,
) -> MeshLines:
    """Line of action, pitch point and path of contact for centres C1, C2 (arrays (n, 2) or (2,), m).

    Args:
        geometry: the pair's geometry.
        pinion_center: pinion centre C1 = (x1, y1), m.
        gear_center: gear centre C2 = (d + x2, y2), m.
        pressure_angle: α, rad; default the geometric one of eq. 3 at d' = |C2 − C1| (give the
            simulator's channel to draw what the model uses, e.g. the previous model's constant α).
    """
    c1 = np.atleast_2d(np.asarray(pinion_center, dtype=np.float64))
    c2 = np.atleast_2d(np.asarray(gear_center, dtype=np.float64))
    rel = c2 - c1
    d_prime = np.hypot(rel[:, 0], rel[:, 1])
    u = rel / d_prime[:, None]
    v = np.column_stack((-u[:, 1], u[:, 0]))
    psi = np.arctan2(rel[:, 1], rel[:, 0])
    if pressure_angle is None:
        alpha = geometry.pressure_angle_at(d_prime)
    else:
        alpha = np.broadcast_to(np.asarray(pressure_angle, dtype=np.float64), d_prime.shape).copy()
    r1, r2 = geometry.pinion.base_radius, geometry.gear.base_radius
    a1, a2 = geometry.pinion.addendum_radius, geometry.gear.addendum_radius
    normal = np.cos(alpha)[:, None] * u - np.sin(alpha)[:, None] * v
    t1 = c1 + r1 * normal
    t2 = c2 - r2 * normal
    direction = t2 - t1
    length = np.hypot(direction[:, 0], direction[:, 1])
    direction = direction / length[:, None]
    s_start = np.clip(length - math.sqrt(a2 * a2 - r2 * r2), 0.0, length)
    s_end = np.clip(math.sqrt(a1 * a1 - r1 * r1), 0.0, length)
    pitch_point = c1 + (d_prime * r1 / (r1 + r2))[:, None] * u
    return MeshLines(
        pitch_point=pitch_point,
        tangent_pinion=t1,
        tangent_gear=t2,
        contact_start=t1 + s_start[:, None] * direction,
        contact_end=t1 + s_end[:, None] * direction,
        center_distance=d_prime,
        position_angle=psi,
        pressure_angle=alpha,
    )


__all__ = [
    "CLEARANCE_FACTOR",
    "MeshLines",
    "PairGeometry",
    "WheelGeometry",
    "circle",
    "involute",
    "mesh_lines",
    "model_tooth_angles",
    "pair_geometry",
    "place",
    "tooth_outline",
    "wheel_outline",
]
