"""Equations of motion and the Newmark integrator (numba kernels).

The equations are Lagrange's (eq. 12) applied to the kinetic energy (eq. 8), the potential
energy (eq. 9), Rayleigh's dissipation (eq. 10) and the generalized forces (eq. 11), written in
the matrix form M(q) q̈ + N(q, q̇) = f of eqs. 27-28. Derived afresh rather than copied from the
printed eqs. 13-18, which carry two typos: eq. 15 (and 18) has ẋ1 sin θ1 - ẏ1 cos θ1 where
the Lagrangian gives ẍ1 sin θ1 - ÿ1 cos θ1 (eq. 33 has it right), and eq. 17 has ẋ2 δ,x1
where δ̇ needs ẋ1 δ,x1. With F = k_m δ + c_m δ̇ the mesh force (N), the residuals are

    pinion x (eq. 13): m1 (ẍ1 - ε1 θ̈1 sin θ1 - ε1 θ̇1² cos θ1) + c1 ẋ1 + k1 x1 + F δ,x1
    pinion y (eq. 14): m1 (ÿ1 + ε1 θ̈1 cos θ1 - ε1 θ̇1² sin θ1) + c1 ẏ1 + k1 y1 + F δ,y1
    pinion θ (eq. 15): (I1 + m1 ε1²) θ̈1 - m1 ε1 (ẍ1 sin θ1 - ÿ1 cos θ1) + ct1 θ̇1 + F R1 - M
    gear x, y, θ (eqs. 16-18): the same with index 2 and, instead of M, the brake torque Q2,

and δ, ∂δ/∂q come from :mod:`gear_rig_sim.model.geometry` (new: eq. 5; previous: eq. 30;
torsional: eqs. 37-38, where only the θ rows remain).

Newmark's method (β, γ; average acceleration β = 1/4, γ = 1/2 by default) makes each step an
implicit equation for a_{n+1}, solved by a modified Newton iteration: the tangent is M + γΔt C
+ βΔt² K with C, K the bearing and mesh terms (block diagonal plus the rank-one mesh term,
inverted by Sherman-Morrison), frozen at the predictor. The mesh stiffness of a step is the
square wave's value in the phase the step sweeps (contact ratio at the predicted state); a step
that would cross a change of contact is split at the crossing, solved along the predicted
motion against the two-pair boundary m_p - 1 that moves with the centre distance
(:func:`_switch_point`); there the acceleration is re-solved with the new stiffness (q and q̇
are continuous, q̈ jumps), so the switch is neither moved to a step boundary nor smeared over a
step (that first-order error alone gave about 1 % RMS in δ at Δt = 1e-6 s against Δt = 1e-8 s).
The stiffness is held through the iteration, so the square wave cannot make it chatter. The
iteration stops when Hairer's estimate of the remaining error, θ/(1-θ)·|Δa| with θ the
contraction rate, is below the tolerance; as in Hairer & Wanner's RADAU5, a first correction is
accepted on the rate measured earlier (re-measured at least every RATE_CHECK_INTERVAL steps),
so a step usually costs one residual evaluation (relative to the accelerations, translations
and rotations apart, with a floor of 1 m/s² or 1 rad/s²).

Long runs: θ1 and θ2 are kept as compensated (Kahan) sums hi + lo, and the rotational part of
δ, u = R1 θ1 + R2 θ2, is integrated from the increments, so δ keeps full precision however
large θ grows.

Faults (docs/faults.md, gear_rig_sim.model.faults), behind constants that are 0 for the paper's
model: with C_FAULT the stiffness of a part comes from the pairs in contact, one of them
perhaps the faulty tooth's (its changes fall on the changes of contact, where the step is
split anyway), and the mesh force is k_m δ - k_e + c_m δ̇ with the profile-error force k_e;
with C_BACKLASH the force is compressive only (drive flank, or back flank beyond the backlash
b(d') of the present centre distance, along the back flank's own line of action,
geometry.backlash_geometry) and the tangent drops the mesh term while the teeth are apart.

Mesh stiffness models (``mesh.stiffness_model``): the square wave above, or with C_PEM the
potential-energy stiffness of the pairs in contact at the part's mid-phase and T1T2 of its
mid contact ratio (gear_rig_sim.model.tooth_tables, its tables in the constants' tail), a
faulty tooth's pair on its own curve; the parts and switches are the square wave's.

A bearing defect (C_BEARING_DEFECT, gear_rig_sim.model.bearing_defect) adds its force F_d to
the defective wheel's x and y residuals, taken at each step's start; the kernel writes the
pinion's F_d into the housing rows of its output for the housing stage.

Kernels never raise: they return a status (:data:`OK`, :data:`NOT_CONVERGED`,
:data:`BAD_GEOMETRY`, :data:`NOT_FINITE`) and the simulator turns it into an exception.
"""

from __future__ import annotations

import math
from collections import namedtuple

from gear_rig_sim.model._jit import inline_kernel, kernel
from gear_rig_sim.model.bearing_defect import Defect, defect_force
from gear_rig_sim.model.drive import speed_control
from gear_rig_sim.model.faults import BACK_FLANK, DRIVE_FLANK, SEPARATED, contact_force, faulty_mesh_stiffness
from gear_rig_sim.model.geometry import backlash_geometry, contact_ratio, mesh_geometry
from gear_rig_sim.model.mesh import crossing_fraction, mesh_cycle, mesh_phase, mesh_stiffness, phase_at
from gear_rig_sim.model.tooth_tables import pem_mesh_stiffness

# --- constants vector (SI; C_PHASE = N1/2π cycles per rad, C_INV_PB = 1/p_b) ----------------------
(
    C_M1, C_I1, C_E1, C_K1, C_C1, C_CT1, C_R1, C_PHASE,
    C_M2, C_I2, C_E2, C_K2, C_C2, C_CT2, C_R2, C_TEETH2,
    C_D, C_RB, C_INV_PB, C_PATH, C_KL, C_KU, C_CM, C_RS,
    C_DT, C_BETA, C_GAMMA, C_TOL, C_MAXIT, C_COSA0, C_SINA0,
    C_FAULT, C_F_TOOTH, C_F_TEETH, C_F_REDUCTION, C_F_ERROR, C_BACKLASH, C_BL_WIDTH, C_SIGN,
    C_BRAKE, C_SPEED_MODE, C_SPEED_SET, C_KP, C_KI, C_TMAX, C_INV_A0, C_PEM,
) = range(47)
#: C_BEARING_DEFECT…: a bearing defect's constants, the fields of bearing_defect.Defect in order
#: (C_BEARING_DEFECT 0.0: none, the paper's bearings).
C_BEARING_DEFECT = 47
N_CONSTANTS = C_BEARING_DEFECT + len(Defect._fields)
#: The defect's duty (its size over the element spacing), which a growing defect changes.
C_DEFECT_DUTY = C_BEARING_DEFECT + Defect._fields.index("duty")
#: C_FAULT, C_BACKLASH: 1.0 switches on a tooth fault / contact loss (gear_rig_sim.model.faults),
#: 0.0 (the default) keeps the paper's model on its own code path. C_SIGN: the sign of the
#: translational part of δ (geometry.SIGNS: -1 physical, +1 the paper's eq. 5). C_BRAKE: the
#: brake torque T_b on the gear (N m); C_SPEED_MODE 1.0: the PI speed controller sets M every
#: step (gear_rig_sim.model.drive) towards C_SPEED_SET (rad/s) with the gains C_KP, C_KI and
#: the limit C_TMAX; 0.0: M is the torque the kernel is called with. C_INV_A0: inv α0 = tan α0 - α0
#: of the nominal pressure angle (the backlash's reference, geometry.backlash_geometry). C_PEM
#: 1.0: the potential-energy mesh stiffness (gear_rig_sim.model.tooth_tables), its tables in
#: the vector's tail from N_CONSTANTS on; with a fault, C_F_REDUCTION holds the severity the
#: faulty tooth's curve is read at (crack, chip: fault.severity; pitting: the pit depth, m).

# --- state vector ------------------------------------------------------------------------
#: q = (x1, y1, θ1, x2, y2, θ2) at S_Q (θ as the hi part of a compensated sum), q̇ at S_V,
#: q̈ at S_A; then the lo parts of θ1, θ2, u = R1 θ1 + R2 θ2 (m), the mesh stiffness of the
#: last step (N/m), the running counts of Newton iterations and of steps, the largest
#: relative first correction that the last measured contraction rate lets a step accept, and
#: the contact ratio at the end of the last step (0: not known yet), and the profile-error
#: force k_e of the last step (N; zero without a fault, gear_rig_sim.model.faults); then, for
#: the interval-mean accelerometer, the sensor point's fixed-frame velocity (m/s) and the
#: pinion angle (rad) at the last output sample, and whether they are set (1.0; 0.0: no sample
#: yet since the state was set).
S_Q, S_V, S_A = 0, 6, 12
S_TH1_LO, S_TH2_LO, S_U, S_KM, S_ITERS, S_STEPS, S_ACCEPT, S_MP = 18, 19, 20, 21, 22, 23, 24, 25
S_KE = 26
S_SENSOR_VX, S_SENSOR_VY, S_SENSOR_TH, S_SENSOR_SET = 27, 28, 29, 30
#: The drive torque M applied in the last step (N m) and the speed controller's integral (N m).
S_TORQUE, S_INTEGRAL = 31, 32
#: The bearing defect's tracked impact: its index and its start (defect phase, cycles).
S_DEFECT_INDEX, S_DEFECT_START = 33, 34
N_STATE = 35
#: Every this many steps the iteration is run at least twice to re-measure its contraction rate.
RATE_CHECK_INTERVAL = 32
#: A first correction larger than this (relative) is always verified by a second residual.
ACCEPT_CAP = 1.0
#: Largest change of the contact ratio within one step that the crossing test allows for.
CONTACT_RATIO_DRIFT = 0.02
#: A contact change closer than this fraction to either end of a step does not split it.
SPLIT_MARGIN = 1e-6
#: The switch point against the moving two-pair boundary: at most this many regula falsi
#: iterations, to this residual (mesh cycles).
SWITCH_ITERATIONS = 8
SWITCH_TOLERANCE = 1e-14

OK, NOT_CONVERGED, BAD_GEOMETRY, NOT_FINITE = 0, 1, 2, 3

# --- the constants as the inlined helpers take them (:func:`_mesh_constants`) ------------------
#: One wheel: m (kg), ε (m), I + m ε² (kg m²), k (N/m), c (N s/m), c_t (N m s), R (m).
Wheel = namedtuple("Wheel", "mass eccentricity inertia stiffness damping torsional_damping radius")
#: The mesh: d (m), R1 + R2 (m), cos α0, sin α0, c_m (N s/m), √(A1²-R1²) + √(A2²-R2²) (m), 1/p_b
#: (1/m), k_l, k_u (N/m), N1/2π (cycles per rad), the sign of δ's translational part, whether
#: the potential-energy stiffness replaces the square wave (C_PEM).
MeshConstants = namedtuple(
    "MeshConstants",
    "centre_distance base_radii cos_a0 sin_a0 damping path_of_addenda inv_base_pitch k_one k_two cycles_per_rad sign "
    "potential_energy",
)
#: The tooth fault and contact loss: on, tooth, teeth, reduction, profile error (m), backlash on,
#: backlash b0 at the nominal centre distance (m), inv α0.
FaultConstants = namedtuple("FaultConstants", "faulty tooth teeth reduction error backlash backlash_width involute0")
#: The implicit step's iteration: relative tolerance, iteration limit.
Solver = namedtuple("Solver", "tolerance max_iterations")

# --- rows of an output sample (must match channels.CHANNELS) ------------------------------
OUT_T, OUT_Q, OUT_V = 0, 1, 7
OUT_ACC_X, OUT_ACC_Y, OUT_ACC_T, OUT_ACC_R = 13, 14, 15, 16
OUT_ALPHA, OUT_MP, OUT_DELTA, OUT_KM, OUT_FORCE = 17, 18, 19, 20, 21
OUT_CONTACT = 22
#: Row 23, the tachometer, is the sensor stage's (gear_rig_sim.model.sensors); then the drive
#: torque M applied in the last step and the brake's torque Q2 on the gear (N m).
OUT_TORQUE, OUT_BRAKE = 24, 25
#: The kernel writes every row below this one but the tachometer's; the rows from it on (the
#: housing accelerometer) are the sensor stage's too.
N_OUT = 26
#: The kernel writes the pinion bearing's defect force F_d (N, x and y) into the housing rows,
#: which the sensor stage reads (the housing's driving force) and then overwrites.
OUT_DEFECT_X, OUT_DEFECT_Y = 26, 27
#: Below about this gear speed (rad/s) the brake torque fades (Q2 = T_b tanh(-θ̇2 / BRAKE_SPEED)):
#: a brake resists motion and cannot drive the gear backwards at rest.
BRAKE_SPEED = 1.0


@inline_kernel
def _block_inverse(a, b, c, e):  # type: ignore[no-untyped-def]
    """Factors of one wheel's tangent block [[a, 0, b], [0, a, c], [b, c, e]] (eqs. 27-28)."""
    inv_a = 1.0 / a
    return inv_a, 1.0 / (e - (b * b + c * c) * inv_a)


@inline_kernel
def _whole_step_factors(wheel1, wheel2, dt, beta, gamma):  # type: ignore[no-untyped-def]
    """(1/a, 1/Schur) of each wheel's tangent block of a whole step without eccentricity
    (:func:`_block_inverse`): a = m + γΔt c + βΔt² k, e = I + γΔt c_t (eqs. 27-28's blocks)."""
    return (
        _block_inverse(wheel1.mass + gamma * dt * wheel1.damping + beta * dt * dt * wheel1.stiffness, 0.0, 0.0,
                       wheel1.inertia + gamma * dt * wheel1.torsional_damping)
        + _block_inverse(wheel2.mass + gamma * dt * wheel2.damping + beta * dt * dt * wheel2.stiffness, 0.0, 0.0,
                         wheel2.inertia + gamma * dt * wheel2.torsional_damping)
    )


@inline_kernel
def _solve_block(eccentric, inv_a, inv_s, b, c, r0, r1, r2):  # type: ignore[no-untyped-def]
    """Solve [[a, 0, b], [0, a, c], [b, c, e]] x = r with the factors of :func:`_block_inverse`;
    a wheel that is not ``eccentric`` (b = c = 0) skips the products with zero (same result)."""
    if not eccentric:
        return r0 * inv_a, r1 * inv_a, r2 * inv_s
    x2 = (r2 - (b * r0 + c * r1) * inv_a) * inv_s
    return (r0 - b * x2) * inv_a, (r1 - c * x2) * inv_a, x2


@inline_kernel
def _contact_ratio_at(model, mesh, q, v, a, u0, h):  # type: ignore[no-untyped-def]
    """m_p (eq. 6) of the configuration the predictor (a' = a) reaches after ``h`` s."""
    hh = 0.5 * h * h
    ell = mesh_geometry(
        model, q[0] + h * v[0] + hh * a[0], q[1] + h * v[1] + hh * a[1], q[3] + h * v[3] + hh * a[3],
        q[4] + h * v[4] + hh * a[4], u0, mesh.centre_distance, mesh.base_radii, mesh.cos_a0, mesh.sin_a0, mesh.sign,
    )[5]
    return contact_ratio(ell, mesh.path_of_addenda, mesh.inv_base_pitch)


@inline_kernel
def _switch_point(model, mesh, q, v, a, u0, h, phase0, frac, g0, g1, moving, boundary):  # type: ignore[no-untyped-def]
    """The fraction of a part of ``h`` s at which the phase meets the change of contact,
    g(f) = phase(f) - b(f) = 0, from the linear estimate ``frac`` (g(0) = ``g0``, g(1) =
    ``g1``): regula falsi (Illinois) with the phase (quadratic in time) and, for the moving
    two-pair boundary (``moving``), b = m_p - 1 of the predicted motion; else b =
    ``boundary``, a cycle's end. To SWITCH_TOLERANCE cycles. Solving against m_p frozen at one
    end misplaces the switch by a fraction of a step (the boundary moves at up to a fifth of
    the phase rate after a load change), which cost second order below Δt = 2.5e-7 s."""
    cycles_per_rad = mesh.cycles_per_rad
    lo, g_lo, hi, g_hi = 0.0, g0, 1.0, g1
    f = frac
    side = 0
    for _ in range(SWITCH_ITERATIONS):
        hf = f * h
        b = boundary
        if moving:
            b = _contact_ratio_at(model, mesh, q, v, a, u0, hf) - 1.0
            if not math.isfinite(b):
                return f
        g = phase0 + (hf * v[2] + 0.5 * hf * hf * a[2]) * cycles_per_rad - b
        if abs(g) < SWITCH_TOLERANCE:
            return f
        if (g < 0.0) == (g_lo < 0.0):
            lo, g_lo = f, g
            if side == -1:
                g_hi *= 0.5
            side = -1
        else:
            hi, g_hi = f, g
            if side == 1:
                g_lo *= 0.5
            side = 1
        f = lo - g_lo * (hi - lo) / (g_hi - g_lo)
    return f


@inline_kernel
def _choose_part(model, mesh, fault, c, left, restart, split, q, theta1_lo, u0, v, a, m_p):  # type: ignore[no-untyped-def]
    """The next part of a step: its length and mesh stiffness (the sub-step choice).

    A part runs to the end of the step unless the predicted rotation (a' = a) crosses a change
    of contact, where it ends (``restart``: the next part, of zero length, re-solves the
    acceleration with the new stiffness). Far from a change (by more than the phase a step
    sweeps plus CONTACT_RATIO_DRIFT) the last step's contact ratio decides; near one, the
    contact ratio at the part's start and at its predicted end bound the moving two-pair
    boundary, and a crossing of it is solved against m_p along the predicted motion
    (:func:`_switch_point`). The stiffness is the square wave's at the part's mid-phase and
    mid contact ratio, or (a part ending at a crossing) at its start; a faulty tooth changes
    it only at the changes of contact. With the potential-energy model (``mesh.potential_energy``)
    the stiffness is that of the pairs at the same mid-phase and T1T2 = (path of addenda -
    m_p p_b) of the same contact ratio, read from the tables in ``c`` (gear_rig_sim.model.tooth_tables).

    ``mesh`` and ``fault`` are the named tuples of :func:`_mesh_constants`; ``m_p`` is the contact
    ratio at the end of the last step, i.e. of the present configuration (0: not known yet).

    Returns:
        (status, h, k_m, k_e, restart): the part's length (s), its mesh stiffness (N/m) and
        profile-error force (N, zero without a fault), and whether a re-solve must follow.
    """
    kl, ku, cycles_per_rad = mesh.k_one, mesh.k_two, mesh.cycles_per_rad
    faulty = fault.faulty
    cycle0 = 0.0
    if faulty or mesh.potential_energy:
        cycle0, phase0 = mesh_cycle(q[2], theta1_lo, cycles_per_rad)
    else:
        phase0 = mesh_phase(q[2], theta1_lo, cycles_per_rad)
    h = left
    dphase = (h * v[2] + 0.5 * h * h * a[2]) * cycles_per_rad
    margin = 2.0 * abs(dphase) + CONTACT_RATIO_DRIFT
    m_start = m_end = m_p
    # Far from both changes of contact the part cannot cross one (crossing_fraction would say 1).
    near = m_p <= 0.0 or abs(phase0 - (m_p - 1.0)) < margin or min(phase0, 1.0 - phase0) < margin
    # the potential-energy stiffness follows T1T2, hence m_p, all the time: its mid-part value
    near = near or mesh.potential_energy
    if near:
        if m_p <= 0.0:
            m_start = _contact_ratio_at(model, mesh, q, v, a, u0, 0.0)
        m_end = _contact_ratio_at(model, mesh, q, v, a, u0, h)
        if not (math.isfinite(m_start) and math.isfinite(m_end)):
            return BAD_GEOMETRY, 0.0, 0.0, 0.0, False
    frac, moving = crossing_fraction(phase0, dphase, m_start - 1.0, m_end - 1.0) if split and near else (1.0, False)
    if SPLIT_MARGIN < frac < 1.0 - SPLIT_MARGIN:
        b0, b1 = (m_start - 1.0, m_end - 1.0) if moving else ((1.0, 1.0) if dphase > 0.0 else (0.0, 0.0))
        frac = _switch_point(
            model, mesh, q, v, a, u0, h, phase0, frac, phase0 - b0, phase0 + dphase - b1, moving, b0
        )
    at = 0.5 * dphase  # where in the part the stiffness is taken, cycles from its start
    m_at = 0.5 * (m_start + m_end)
    if restart:
        h = 0.0  # q and q̇ are continuous at a change of contact, q̈ jumps: re-solve it
        restart = False
    elif SPLIT_MARGIN < frac < 1.0 - SPLIT_MARGIN:
        h = left * frac  # end this part at the crossing, with the stiffness before it
        restart = True
        at = 0.0
        m_at = m_start
    if mesh.potential_energy:
        km = pem_mesh_stiffness(
            c, N_CONSTANTS, phase0 + at, cycle0, m_at, mesh.path_of_addenda - m_at / mesh.inv_base_pitch, faulty,
            fault.tooth, fault.teeth, fault.reduction,
        )
        return OK, h, km, 0.0, restart
    km = mesh_stiffness(phase_at(phase0, at), m_at, kl, ku)
    ke = 0.0
    if faulty:
        km, ke = faulty_mesh_stiffness(
            phase0 + at, cycle0, m_at, kl, ku, fault.tooth, fault.teeth, fault.reduction, fault.error
        )
    return OK, h, km, ke, restart


@inline_kernel
def _newmark_terms(h, beta, gamma, v, a):  # type: ignore[no-untyped-def]
    """A part of ``h`` s: (βh², γh, disp = h v + (1/2-β)h² a, vel = v + (1-γ)h a) from its start's
    velocities ``v`` and accelerations ``a``."""
    bdt2 = beta * h * h
    gdt = gamma * h
    half = h * h * (0.5 - beta)
    rest = h * (1.0 - gamma)
    disp = (
        h * v[0] + half * a[0], h * v[1] + half * a[1], h * v[2] + half * a[2],
        h * v[3] + half * a[3], h * v[4] + half * a[4], h * v[5] + half * a[5],
    )
    vel = (
        v[0] + rest * a[0], v[1] + rest * a[1], v[2] + rest * a[2],
        v[3] + rest * a[3], v[4] + rest * a[4], v[5] + rest * a[5],
    )
    return bdt2, gdt, disp, vel


@inline_kernel
def _newmark_positions(q, disp, a, bdt2):  # type: ignore[no-untyped-def]
    """x1, y1, x2, y2 (m) and the rotations dθ1, dθ2 (rad) of a step whose end acceleration is
    ``a``: q' = q + disp + βΔt² a' with disp = Δt v + (1/2-β)Δt² a from the step's start."""
    return (
        q[0] + disp[0] + bdt2 * a[0], q[1] + disp[1] + bdt2 * a[1],
        q[3] + disp[3] + bdt2 * a[3], q[4] + disp[4] + bdt2 * a[4],
        disp[2] + bdt2 * a[2], disp[5] + bdt2 * a[5],
    )


@inline_kernel
def _newmark_velocities(vel, a, gdt):  # type: ignore[no-untyped-def]
    """q̇' = vel + γΔt a', vel = v + (1-γ)Δt a from the step's start."""
    return (
        vel[0] + gdt * a[0], vel[1] + gdt * a[1], vel[2] + gdt * a[2],
        vel[3] + gdt * a[3], vel[4] + gdt * a[4], vel[5] + gdt * a[5],
    )


@inline_kernel
def _tangent(wheel1, wheel2, theta1, theta2, gdt, bdt2, gx, gy, whole_step, whole_step_factors):  # type: ignore[no-untyped-def]
    """The iteration matrix D + s g gᵀ, frozen at the predictor: per wheel the mass matrix of
    eq. 27 + γΔt C + βΔt² K (D, block diagonal), plus the mesh's rank-one term along the
    gradient g = ∂δ/∂q (eq. 23), inverted by Sherman-Morrison.

    Returns:
        (blocks, ecc, z, gz): each wheel's factors (1/a, 1/Schur, and the block's b, c: its
        eccentric couplings b = -m ε sin θ, c = m ε cos θ, here ``b1``, ``bc1``) of
        :func:`_block_inverse`; sin θ, cos θ of the eccentric wheels (0 without eccentricity);
        z = D⁻¹ g and gᵀ z.
    """
    m1, e1, j1, k1, c1, ct1, r1 = wheel1
    m2, e2, j2, k2, c2, ct2, r2 = wheel2
    s1 = co1 = s2 = co2 = 0.0
    if e1 != 0.0:
        s1, co1 = math.sin(theta1), math.cos(theta1)
    if e2 != 0.0:
        s2, co2 = math.sin(theta2), math.cos(theta2)
    b1, bc1 = -m1 * e1 * s1, m1 * e1 * co1
    b2, bc2 = -m2 * e2 * s2, m2 * e2 * co2
    if whole_step:
        inv_a1, inv_s1, inv_a2, inv_s2 = whole_step_factors
    else:
        inv_a1, inv_s1 = _block_inverse(m1 + gdt * c1 + bdt2 * k1, b1, bc1, j1 + gdt * ct1)
        inv_a2, inv_s2 = _block_inverse(m2 + gdt * c2 + bdt2 * k2, b2, bc2, j2 + gdt * ct2)
    z0, z1, z2 = _solve_block(e1 != 0.0, inv_a1, inv_s1, b1, bc1, -gx, -gy, r1)
    z3, z4, z5 = _solve_block(e2 != 0.0, inv_a2, inv_s2, b2, bc2, gx, gy, r2)
    gz = -gx * z0 - gy * z1 + r1 * z2 + gx * z3 + gy * z4 + r2 * z5
    return (inv_a1, inv_s1, b1, bc1, inv_a2, inv_s2, b2, bc2), (s1, co1, s2, co2), (z0, z1, z2, z3, z4, z5), gz


@inline_kernel
def _residuals(wheel1, wheel2, ecc, torque, force, gx, gy, a, positions, velocities):  # type: ignore[no-untyped-def]
    """The residuals of eqs. 13-18 (typos corrected, see the module docstring) without the
    brake's and the bearing defect's terms, for the mesh force ``force`` (N) along
    (gx, gy) (δ,x1 = -gx, δ,y1 = -gy), the accelerations ``a``, the centres ``positions``
    (x1, y1, x2, y2; m) and the ``velocities`` (ẋ1, ẏ1, θ̇1, ẋ2, ẏ2, θ̇2); ``ecc`` = (sin θ1,
    cos θ1, sin θ2, cos θ2) of :func:`_tangent`. A wheel without eccentricity, ε = 0, skips the
    products with zero (same result)."""
    m1, e1, j1, k1, c1, ct1, r1 = wheel1
    m2, e2, j2, k2, c2, ct2, r2 = wheel2
    s1, co1, s2, co2 = ecc
    a0, a1, a2, a3, a4, a5 = a
    qx1, qy1, qx2, qy2 = positions
    vx1, vy1, vt1, vx2, vy2, vt2 = velocities
    if e1 != 0.0:
        res0 = m1 * (a0 - e1 * (a2 * s1 + vt1 * vt1 * co1)) + c1 * vx1 + k1 * qx1 - force * gx
        res1 = m1 * (a1 + e1 * (a2 * co1 - vt1 * vt1 * s1)) + c1 * vy1 + k1 * qy1 - force * gy
        res2 = j1 * a2 - m1 * e1 * (a0 * s1 - a1 * co1) + ct1 * vt1 + force * r1 - torque
    else:
        res0 = m1 * a0 + c1 * vx1 + k1 * qx1 - force * gx
        res1 = m1 * a1 + c1 * vy1 + k1 * qy1 - force * gy
        res2 = j1 * a2 + ct1 * vt1 + force * r1 - torque
    if e2 != 0.0:
        res3 = m2 * (a3 - e2 * (a5 * s2 + vt2 * vt2 * co2)) + c2 * vx2 + k2 * qx2 + force * gx
        res4 = m2 * (a4 + e2 * (a5 * co2 - vt2 * vt2 * s2)) + c2 * vy2 + k2 * qy2 + force * gy
        res5 = j2 * a5 - m2 * e2 * (a3 * s2 - a4 * co2) + ct2 * vt2 + force * r2
    else:
        res3 = m2 * a3 + c2 * vx2 + k2 * qx2 + force * gx
        res4 = m2 * a4 + c2 * vy2 + k2 * qy2 + force * gy
        res5 = j2 * a5 + ct2 * vt2 + force * r2
    return res0, res1, res2, res3, res4, res5


@inline_kernel
def _correction(tangent, eccentric1, eccentric2, mesh_gain, gx, gy, r1, r2, a, res):  # type: ignore[no-untyped-def]
    """The Newton correction Δa = -J⁻¹ res = D⁻¹g (mesh_gain gᵀ D⁻¹res) - D⁻¹res with the
    factors ``tangent`` of :func:`_tangent` (``eccentric1``, ``eccentric2``: whether each wheel
    has an eccentricity), applied to ``a``.

    Returns:
        (a + Δa, (err_t, err_r, ref_t, ref_r)): the size of the correction, translations and
        rotations apart, and that of the accelerations with a floor of 1 m/s² or 1 rad/s².
    """
    blocks, _, z, _ = tangent
    inv_a1, inv_s1, b1, bc1, inv_a2, inv_s2, b2, bc2 = blocks
    z0, z1, z2, z3, z4, z5 = z
    a0, a1, a2, a3, a4, a5 = a
    res0, res1, res2, res3, res4, res5 = res
    y0, y1, y2 = _solve_block(eccentric1, inv_a1, inv_s1, b1, bc1, res0, res1, res2)
    y3, y4, y5 = _solve_block(eccentric2, inv_a2, inv_s2, b2, bc2, res3, res4, res5)
    along_g = mesh_gain * (-gx * y0 - gy * y1 + r1 * y2 + gx * y3 + gy * y4 + r2 * y5)
    da0, da1, da2 = along_g * z0 - y0, along_g * z1 - y1, along_g * z2 - y2
    da3, da4, da5 = along_g * z3 - y3, along_g * z4 - y4, along_g * z5 - y5
    a0, a1, a2, a3, a4, a5 = a0 + da0, a1 + da1, a2 + da2, a3 + da3, a4 + da4, a5 + da5
    err_t = max(abs(da0), abs(da1), abs(da3), abs(da4))
    err_r = max(abs(da2), abs(da5))
    ref_t = max(abs(a0), abs(a1), abs(a3), abs(a4)) + 1.0
    ref_r = max(abs(a2), abs(a5)) + 1.0
    return (a0, a1, a2, a3, a4, a5), (err_t, err_r, ref_t, ref_r)


@inline_kernel
def _newton(  # type: ignore[no-untyped-def]
    model, wheel1, wheel2, mesh, fault, solver, torque, brake, q, u0, disp, vel, a, gdt, bdt2, km, ke, geometry,
    tangent, verify, accept, defective, external,
):
    """Solve the step's residuals (eqs. 13-18, typos corrected, see the module docstring) for
    the end acceleration by the modified Newton iteration, from the predictor ``a``.

    ``geometry`` is (δ, ∂δ/∂x2, ∂δ/∂y2, cos α, sin α, ℓ) at the predictor. Stops on Hairer's
    estimate of the remaining error; a first correction is accepted up to ``accept`` (S_ACCEPT,
    from the contraction rate measured earlier) unless ``verify`` asks to re-measure the rate.
    With backlash the mesh force acts along the gradient of the flank in contact (the back
    flank's from :func:`~gear_rig_sim.model.geometry.backlash_geometry`); the tangent's
    rank-one term is dropped while the teeth are apart and taken back when they touch. It
    stays along ∂δ/∂q on the back flank too: the iteration's contraction rate with it is below
    1e-3 at Table 1's and config/realistic.yaml's masses and Δt = 1e-6 s (the mesh term is
    small beside the masses), while solving z along the back flank's gradient, in the loop or
    per part, slowed the step without backlash by 2-3 %. That rate differs from the one
    measured elsewhere, so on the back flank a first correction is never accepted on it.
    With a bearing defect (``defective``), ``external`` = (F_d,x1, F_d,y1, F_d,x2, F_d,y2) (N)
    is the defect's force on the wheel centres (gear_rig_sim.model.bearing_defect), held over the step.

    Returns:
        (status, iterations, a', ℓ at the solution, the new ``accept``).
    """
    e1, r1, e2, r2 = wheel1.eccentricity, wheel1.radius, wheel2.eccentricity, wheel2.radius
    d, rb, cos_a0, sin_a0, sign = mesh.centre_distance, mesh.base_radii, mesh.cos_a0, mesh.sin_a0, mesh.sign
    c_m = mesh.damping
    faulty, backlash, bl, inv0 = fault.faulty, fault.backlash, fault.backlash_width, fault.involute0
    tol, max_it = solver.tolerance, solver.max_iterations
    ecc, gz = tangent[1], tangent[3]
    delta, gx, gy, cos_a, sin_a, ell = geometry
    a0, a1, a2, a3, a4, a5 = a
    mesh_s = gdt * c_m + bdt2 * km  # s of the rank-one term
    mesh_gain = mesh_s / (1.0 + mesh_s * gz)  # Sherman-Morrison: J⁻¹ = D⁻¹ - D⁻¹g gᵀD⁻¹ s/(1+s gᵀz)
    tangent_state = DRIVE_FLANK  # with backlash: the contact of the tangent's mesh term (set at the first residual)

    last = 1.0
    it = 0
    while it < max_it:
        it += 1
        if it > 1:
            qx1, qy1, qx2, qy2, dth1, dth2 = _newmark_positions(q, disp, (a0, a1, a2, a3, a4, a5), bdt2)
            delta, gx, gy, cos_a, sin_a, ell = mesh_geometry(
                model, qx1, qy1, qx2, qy2, u0 + r1 * dth1 + r2 * dth2, d, rb, cos_a0, sin_a0, sign
            )
            if not math.isfinite(ell):
                return BAD_GEOMETRY, it, (a0, a1, a2, a3, a4, a5), ell, accept
        else:
            qx1, qy1, qx2, qy2, dth1, dth2 = _newmark_positions(q, disp, (a0, a1, a2, a3, a4, a5), bdt2)
        vx1, vy1, vt1, vx2, vy2, vt2 = _newmark_velocities(vel, (a0, a1, a2, a3, a4, a5), gdt)
        ddelta = gx * (vx2 - vx1) + gy * (vy2 - vy1) + r1 * vt1 + r2 * vt2
        if backlash:
            width, bx, by = bl, gx, gy
            if km * delta - ke <= 0.0:  # off the drive flank: the backlash here and the back flank's line
                width, bx, by = backlash_geometry(
                    model, qx1, qy1, qx2, qy2, d, rb, cos_a, sin_a, ell, inv0, bl, sign, gx, gy
                )
            back_rate = bx * (vx2 - vx1) + by * (vy2 - vy1) + r1 * vt1 + r2 * vt2
            force, state = contact_force(delta, ddelta, back_rate, km, ke, c_m, width)
            if state == BACK_FLANK:  # the force acts along the back flank's line of action
                gx, gy = bx, by
            if state != tangent_state or it == 1:  # the contact changed: so does the tangent
                tangent_state = state
                mesh_s = 0.0 if state == SEPARATED else gdt * c_m + bdt2 * km
                mesh_gain = mesh_s / (1.0 + mesh_s * gz)
        elif faulty:
            force = km * delta - ke + c_m * ddelta  # Σ k_i (δ - e_i) + c_m δ̇, N
        else:
            force = km * delta + c_m * ddelta  # mesh force k_m δ + c_m δ̇, N
        res0, res1, res2, res3, res4, res5 = _residuals(
            wheel1, wheel2, ecc, torque, force, gx, gy, (a0, a1, a2, a3, a4, a5), (qx1, qy1, qx2, qy2),
            (vx1, vy1, vt1, vx2, vy2, vt2),
        )
        if brake != 0.0:  # Q2 = T_b tanh(-θ̇2/BRAKE_SPEED): the brake's generalized force on θ2 (eq. 11)
            res5 -= brake * math.tanh(-vt2 / BRAKE_SPEED)
        if defective:  # the bearing defect's force, -k x + F_d (gear_rig_sim.model.bearing_defect)
            res0 -= external[0]
            res1 -= external[1]
            res3 -= external[2]
            res4 -= external[3]
        (a0, a1, a2, a3, a4, a5), (err_t, err_r, ref_t, ref_r) = _correction(
            tangent, e1 != 0.0, e2 != 0.0, mesh_gain, gx, gy, r1, r2, (a0, a1, a2, a3, a4, a5),
            (res0, res1, res2, res3, res4, res5),
        )
        if not (math.isfinite(err_t) and math.isfinite(err_r)):
            return NOT_FINITE, it, (a0, a1, a2, a3, a4, a5), ell, accept
        if it == 1:
            # Remaining error ≈ θ/(1-θ)·size with θ measured earlier: accept up to S_ACCEPT (not
            # on the back flank, whose tangent is the drive flank's: its own rate is measured).
            limit = tol if verify or tangent_state == BACK_FLANK else accept
            if err_t <= limit * ref_t and err_r <= limit * ref_r:
                return OK, it, (a0, a1, a2, a3, a4, a5), ell, accept
            last = max(err_t / ref_t, err_r / ref_r)
        else:
            size = max(err_t / ref_t, err_r / ref_r)
            rate = size / last  # contraction rate θ
            if rate < 1.0:
                factor = rate / (1.0 - rate)
                accept = min(ACCEPT_CAP, tol / factor) if factor > 0.0 else ACCEPT_CAP
                if factor * size <= tol:
                    return OK, it, (a0, a1, a2, a3, a4, a5), ell, accept
            else:
                accept = 0.0
            if size <= tol:
                return OK, it, (a0, a1, a2, a3, a4, a5), ell, accept
            last = size
    return NOT_CONVERGED, it, (a0, a1, a2, a3, a4, a5), ell, accept


@inline_kernel
def _kahan_add(hi, lo, increment):  # type: ignore[no-untyped-def]
    """(hi, lo) of the compensated (Kahan) sum hi + lo + increment."""
    inc = increment + lo
    total = hi + inc
    return total, inc - (total - hi)


@inline_kernel
def _mesh_constants(c):  # type: ignore[no-untyped-def]
    """The constants vector as the named tuples the inlined helpers take (:class:`Wheel` twice,
    :class:`MeshConstants`, :class:`FaultConstants`, :class:`Solver`; arrays passed to them
    would be reference-counted on every call)."""
    m1, e1, m2, e2 = c[C_M1], c[C_E1], c[C_M2], c[C_E2]
    return (
        Wheel(m1, e1, c[C_I1] + m1 * e1 * e1, c[C_K1], c[C_C1], c[C_CT1], c[C_R1]),
        Wheel(m2, e2, c[C_I2] + m2 * e2 * e2, c[C_K2], c[C_C2], c[C_CT2], c[C_R2]),
        MeshConstants(c[C_D], c[C_RB], c[C_COSA0], c[C_SINA0], c[C_CM], c[C_PATH], c[C_INV_PB], c[C_KL], c[C_KU],
                      c[C_PHASE], c[C_SIGN], c[C_PEM] != 0.0),
        FaultConstants(c[C_FAULT] != 0.0, c[C_F_TOOTH], c[C_F_TEETH], c[C_F_REDUCTION], c[C_F_ERROR],
                       c[C_BACKLASH] != 0.0, c[C_BL_WIDTH], c[C_INV_A0]),
        Solver(c[C_TOL], int(c[C_MAXIT])),
    )


@inline_kernel
def _defect_constants(c):  # type: ignore[no-untyped-def]
    """The bearing defect's constants as a :class:`~gear_rig_sim.model.bearing_defect.Defect`."""
    b = C_BEARING_DEFECT
    return Defect(c[b] != 0.0, c[b + 1], c[b + 2], c[b + 3], c[b + 4], c[b + 5], c[b + 6], c[b + 7], c[b + 8],
                  c[b + 9])


@inline_kernel
def _defect_forces(st, c, defect):  # type: ignore[no-untyped-def]
    """(F_d,x1, F_d,y1, F_d,x2, F_d,y2), N: the defect's force on its wheel at the present state
    (the tracked impact in st brought up to date)."""
    if defect.wheel == 0.0:
        theta, x, y, k = st[2] + st[S_TH1_LO], st[0], st[1], c[C_K1]
    else:
        theta, x, y, k = st[5] + st[S_TH2_LO], st[3], st[4], c[C_K2]
    fx, fy, st[S_DEFECT_INDEX], st[S_DEFECT_START] = defect_force(
        defect, theta, x, y, k, st[S_DEFECT_INDEX], st[S_DEFECT_START]
    )
    if defect.wheel == 0.0:
        return fx, fy, 0.0, 0.0
    return 0.0, 0.0, fx, fy


@kernel
def newmark_steps(st, c, model, torque, dt, n_steps, scale):  # type: ignore[no-untyped-def]
    """Advance the state ``st`` by ``n_steps`` Newmark steps of ``dt`` s under torque ``scale`` ·
    ``torque`` N m (in speed mode, C_SPEED_MODE, the PI controller's torque instead, set at each
    step's start towards the set-point ``scale`` · C_SPEED_SET; ``scale`` is the drive's speed
    fluctuation 1 + ε, gear_rig_sim.model.speed_fluctuation).

    Each step is one part, or several where it crosses a change of contact (Fig. 4): choose
    the part (:func:`_choose_part`), predict (a' = a), freeze the tangent (:func:`_tangent`),
    iterate (:func:`_newton`), accept. The steps run in one loop of one
    compiled function (the helpers are inlined): no per-step call, hence no per-step reference
    counting of the arrays. With ``dt = 0`` one pass solves the equations of motion for the
    acceleration of the current state (the consistent initial acceleration) and sets the mesh
    stiffness.
    """
    beta, gamma = c[C_BETA], c[C_GAMMA]
    wheel1, wheel2, mesh, fault, solver = _mesh_constants(c)
    defect = _defect_constants(c)
    external = (0.0, 0.0, 0.0, 0.0)
    r1, r2 = wheel1.radius, wheel2.radius
    d, rb, cos_a0, sin_a0, sign = mesh.centre_distance, mesh.base_radii, mesh.cos_a0, mesh.sin_a0, mesh.sign
    path, inv_pb = mesh.path_of_addenda, mesh.inv_base_pitch
    split = mesh.k_one != mesh.k_two or fault.faulty or mesh.potential_energy
    # Tangent factors of a whole step without eccentricity (the usual case), computed once:
    # per wheel a = m + γΔt c + βΔt² k, e = I + γΔt c_t (eqs. 27-28's blocks).
    no_ecc = wheel1.eccentricity == 0.0 and wheel2.eccentricity == 0.0
    whole = _whole_step_factors(wheel1, wheel2, dt, beta, gamma)
    brake = c[C_BRAKE]
    speed_mode = c[C_SPEED_MODE] != 0.0
    set_point = scale * c[C_SPEED_SET]
    torque = scale * torque
    for _ in range(n_steps):
        if speed_mode:  # the motor's torque for this step, from the speed at its start (zero-order hold)
            torque, st[S_INTEGRAL] = speed_control(
                set_point, c[C_KP], c[C_KI], c[C_TMAX], st[S_V + 2], st[S_INTEGRAL], dt
            )
        st[S_TORQUE] = torque
        if defect.on:  # the bearing defect's force, from the state at the step's start
            external = _defect_forces(st, c, defect)
        left = dt  # time still to cover in this step, s
        first = True
        restart = False
        while first or left > 0.0:
            first = False
            q = (st[0], st[1], st[2], st[3], st[4], st[5])
            v = (st[6], st[7], st[8], st[9], st[10], st[11])
            a = (st[12], st[13], st[14], st[15], st[16], st[17])
            u0 = st[S_U]
            status, h, km, ke, restart = _choose_part(
                model, mesh, fault, c, left, restart, split, q, st[S_TH1_LO], u0, v, a, st[S_MP]
            )
            if status != OK:
                return status
            left -= h
            # Newmark: q' = q + disp + βΔt² a', q̇' = vel + γΔt a' from the start of the part
            bdt2, gdt, disp, vel = _newmark_terms(h, beta, gamma, v, a)
            qx1, qy1, qx2, qy2, dth1, dth2 = _newmark_positions(q, disp, a, bdt2)  # predictor a' = a
            delta, gx, gy, cos_a, sin_a, ell = mesh_geometry(
                model, qx1, qy1, qx2, qy2, u0 + r1 * dth1 + r2 * dth2, d, rb, cos_a0, sin_a0, sign
            )
            if not math.isfinite(ell):
                return BAD_GEOMETRY
            whole_step = no_ecc and h == dt
            wheel2_t = wheel2
            if brake != 0.0:  # the brake's damping ∂Q2/∂θ̇2 at the predicted speed (zero above ~20 rad/s)
                slope = math.tanh((vel[5] + gdt * a[5]) / BRAKE_SPEED)
                c_brake = brake / BRAKE_SPEED * (1.0 - slope * slope)
                if c_brake > 0.0:
                    wheel2_t = Wheel(wheel2.mass, wheel2.eccentricity, wheel2.inertia, wheel2.stiffness, wheel2.damping,
                                     wheel2.torsional_damping + c_brake, wheel2.radius)
                    whole_step = False
            tangent = _tangent(wheel1, wheel2_t, q[2] + dth1, q[5] + dth2, gdt, bdt2, gx, gy, whole_step, whole)
            verify = int(st[S_STEPS]) % RATE_CHECK_INTERVAL == 0  # measure the contraction rate again
            status, iterations, a, ell, st[S_ACCEPT] = _newton(
                model, wheel1, wheel2, mesh, fault, solver, torque, brake, q, u0, disp, vel, a, gdt, bdt2, km, ke,
                (delta, gx, gy, cos_a, sin_a, ell), tangent, verify, st[S_ACCEPT], defect.on, external,
            )
            if status != OK:
                return status
            # Accept: translations directly, θ1 and θ2 as Kahan sums, u from the increments
            # (never from R1 θ1 + R2 θ2, which loses δ to cancellation once θ is large).
            st[0], st[1], st[3], st[4], dth1, dth2 = _newmark_positions(q, disp, a, bdt2)
            st[2], st[S_TH1_LO] = _kahan_add(q[2], st[S_TH1_LO], dth1)
            st[5], st[S_TH2_LO] = _kahan_add(q[5], st[S_TH2_LO], dth2)
            st[S_U] = u0 + r1 * dth1 + r2 * dth2
            st[6], st[7], st[8], st[9], st[10], st[11] = _newmark_velocities(vel, a, gdt)
            st[12], st[13], st[14], st[15], st[16], st[17] = a
            st[S_KM] = km
            st[S_KE] = ke
            st[S_MP] = contact_ratio(ell, path, inv_pb)
            st[S_ITERS] += iterations
            st[S_STEPS] += 1
            if restart and left <= 0.0:
                restart = False  # the crossing fell on the step's end: the next step re-solves
    return OK


@inline_kernel
def _sensor_acceleration(st, rs, out, col, interval):  # type: ignore[no-untyped-def]
    """The accelerometer channels: the sensor point's mean acceleration over the ``interval``
    (s) that ends now, Δv/Δt of its fixed-frame velocity.

    The point sits on the pinion at radius r_s from its centre, at angle θ1; its velocity is
    (ẋ1 - r_s θ̇1 sin θ1, ẏ1 + r_s θ̇1 cos θ1). Newmark's velocities are the integral of its
    accelerations, q̈ jumps included (a contact change falls inside its part of a step), so the
    difference of two samples' velocities is the exact mean of the acceleration between them,
    as an integrating (sample-and-average) sensor gives it: no alias of the jumps and the
    ringing between samples (a mean over one sample interval has zeros at every multiple of the
    sample rate). The rotating axes (t, r) take that mean at the interval's mid angle. The
    first sample after the state was set has no interval: it holds the instantaneous value.
    """
    th = st[2] + st[S_TH1_LO]
    sn, cs = math.sin(th), math.cos(th)
    om = st[S_V + 2]
    vx = st[S_V] - rs * om * sn
    vy = st[S_V + 1] + rs * om * cs
    if st[S_SENSOR_SET] != 0.0 and interval > 0.0:
        ax = (vx - st[S_SENSOR_VX]) / interval
        ay = (vy - st[S_SENSOR_VY]) / interval
        mid = 0.5 * (th + st[S_SENSOR_TH])
        sn_m, cs_m = math.sin(mid), math.cos(mid)
    else:
        a_x, a_y, a_t = st[S_A], st[S_A + 1], st[S_A + 2]
        ax = a_x - rs * (a_t * sn + om * om * cs)
        ay = a_y + rs * (a_t * cs - om * om * sn)
        sn_m, cs_m = sn, cs
    out[OUT_ACC_X, col] = ax
    out[OUT_ACC_Y, col] = ay
    out[OUT_ACC_T, col] = -ax * sn_m + ay * cs_m  # along the sensor's tangential axis
    out[OUT_ACC_R, col] = ax * cs_m + ay * sn_m  # along its radial axis (outward)
    st[S_SENSOR_VX], st[S_SENSOR_VY], st[S_SENSOR_TH], st[S_SENSOR_SET] = vx, vy, th, 1.0


@inline_kernel
def write_motion(st, c, out, col, t, interval):  # type: ignore[no-untyped-def]
    """Write the time, q, q̇ and the accelerometer rows of the current state into column
    ``col`` of ``out`` (the rows the sensor stage needs at every internal sample); the
    accelerometer's is the mean over the ``interval`` (s) since the last sample."""
    out[OUT_T, col] = t
    for i in range(6):
        out[OUT_Q + i, col] = st[S_Q + i]
        out[OUT_V + i, col] = st[S_V + i]
    out[OUT_Q + 2, col] = st[2] + st[S_TH1_LO]
    out[OUT_Q + 5, col] = st[5] + st[S_TH2_LO]
    _sensor_acceleration(st, c[C_RS], out, col, interval)
    fx = fy = 0.0
    if c[C_BEARING_DEFECT] != 0.0:
        fx, fy, _, _ = _defect_forces(st, c, _defect_constants(c))
    out[OUT_DEFECT_X, col] = fx
    out[OUT_DEFECT_Y, col] = fy


@inline_kernel
def write_sample(st, c, model, out, col, t, interval):  # type: ignore[no-untyped-def]
    """Write every kernel row of the current state into column ``col`` of ``out``: those of
    :func:`write_motion`, then the mesh's (pressure angle, contact ratio, δ, k_m, force,
    contact) and the drive's and brake's torques."""
    write_motion(st, c, out, col, t, interval)
    delta, gx, gy, cos_a, sin_a, ell = mesh_geometry(
        model, st[0], st[1], st[3], st[4], st[S_U], c[C_D], c[C_RB], c[C_COSA0], c[C_SINA0], c[C_SIGN]
    )
    ddelta = (gx * (st[S_V + 3] - st[S_V]) + gy * (st[S_V + 4] - st[S_V + 1])
              + c[C_R1] * st[S_V + 2] + c[C_R2] * st[S_V + 5])
    km = st[S_KM]
    out[OUT_ALPHA, col] = math.atan2(sin_a, cos_a)
    out[OUT_MP, col] = contact_ratio(ell, c[C_PATH], c[C_INV_PB])
    out[OUT_DELTA, col] = delta
    out[OUT_KM, col] = km
    out[OUT_TORQUE, col] = st[S_TORQUE]
    out[OUT_BRAKE, col] = c[C_BRAKE] * math.tanh(-st[S_V + 5] / BRAKE_SPEED)
    if c[C_BACKLASH] != 0.0:
        width, bx, by = backlash_geometry(
            model, st[0], st[1], st[3], st[4], c[C_D], c[C_RB], cos_a, sin_a, ell, c[C_INV_A0], c[C_BL_WIDTH],
            c[C_SIGN], gx, gy,
        )
        back_rate = (bx * (st[S_V + 3] - st[S_V]) + by * (st[S_V + 4] - st[S_V + 1])
                     + c[C_R1] * st[S_V + 2] + c[C_R2] * st[S_V + 5])
        force, state = contact_force(delta, ddelta, back_rate, km, st[S_KE], c[C_CM], width)
        out[OUT_FORCE, col] = force
        out[OUT_CONTACT, col] = state
    elif c[C_FAULT] != 0.0:
        out[OUT_FORCE, col] = km * delta - st[S_KE] + c[C_CM] * ddelta
        out[OUT_CONTACT, col] = DRIVE_FLANK
    else:
        out[OUT_FORCE, col] = km * delta + c[C_CM] * ddelta
        out[OUT_CONTACT, col] = DRIVE_FLANK


@kernel
def advance(st, c, model, torque, n_samples, decimation, out, first_index, sample_period, scale,  # type: ignore[no-untyped-def]
            fault_values, fault_slot, full_every, defect_values):
    """Emit ``n_samples`` output samples, ``decimation`` Newmark steps apart.

    Samples whose index k is a multiple of ``full_every`` get every kernel row
    (:func:`write_sample`); the others only those of :func:`write_motion` (with the sensor
    stage's oversampling R, ``full_every`` = R: the rows decimated without filtering are
    needed only at the samples it keeps; 1: every row everywhere).

    Sample k holds the state at time (first_index + k) · sample_period, taken before the steps
    that follow it, so consecutive calls give contiguous blocks. The drive's torque (or speed
    set-point) over the steps after sample k is ``scale[k]`` times its value (an empty ``scale``:
    1); a growing fault (gear_rig_sim.model.fault_growth) sets the constant ``c[fault_slot]`` to
    ``fault_values[k]`` for those steps (an empty ``fault_values``: unchanged), a growing
    bearing defect its duty C_DEFECT_DUTY to ``defect_values[k]``. Returns (status, samples done).
    """
    dt = c[C_DT]
    modulated = scale.size > 0
    growing = fault_values.size > 0
    defect_growing = defect_values.size > 0
    for k in range(n_samples):
        if k % full_every == 0:
            write_sample(st, c, model, out, k, (first_index + k) * sample_period, decimation * dt)
        else:
            write_motion(st, c, out, k, (first_index + k) * sample_period, decimation * dt)
        if growing:
            c[fault_slot] = fault_values[k]
        if defect_growing:
            c[C_DEFECT_DUTY] = defect_values[k]
        status = newmark_steps(st, c, model, torque, dt, decimation, scale[k] if modulated else 1.0)
        if status != OK:
            return status, k
    return OK, n_samples
