"""Several runs of one shape advanced in lock step: the Newmark step in SIMD lanes.

One run's step is a chain of dependent operations, and two scalar runs in one loop gain nothing
on this core (docs/performance.md). What gains is the step computed for up to :data:`LANES`
runs at once in the lanes of the vector unit (AVX2: four doubles per instruction).
:func:`advance_lanes` is :func:`gear_rig_sim.model.dynamics.advance` for K runs of one shape
(model, Δt, decimation, oversampling): each output sample is its run's own (the single-run
helpers, :func:`~gear_rig_sim.model.dynamics.write_sample`), and each Newmark step is taken in
two stages,

1. a lane loop that numba's LLVM vectorizes, in two passes (:func:`_first_residuals`, then
   :func:`_second_residuals` or, where no lane needs a second residual, :func:`_first_accepted`):
   every lane takes the *usual* step, one part (no change of contact crossed, ``_choose_part``)
   and one or two residuals of ``_newton``, through the single-run kernel's own helpers in the
   same order, so that where it applies its result is that kernel's bit for bit; and it says
   whether it applied (``ok``);
2. for each lane where it did not (a change of contact crossed, a third residual, an eccentric
   wheel, a bearing defect, the potential-energy stiffness, the back flank or no contact, a
   brake below :data:`BRAKE_SATURATION` rad/s: a few steps in a thousand on Table 1's rig and
   config/realistic.yaml), the single-run kernel's step of that lane
   (:func:`~gear_rig_sim.model.dynamics.newmark_steps`) from the same state.

So every run's samples are :class:`~gear_rig_sim.model.simulator.Simulator`'s bit for bit
(``test/test_lockstep.py``), whatever the run holds. What lets LLVM vectorize the loop: the
lanes of a quantity at a fixed stride (:data:`LANES`, a compile-time constant: the rows of an
array then lie at constant offsets, so no run-time alias checks between them), the new state
written to another array, every branch a select (:func:`_select`; a conditional expression is
a branch, which the vectorizer turns into masked loads and stores, microcoded on this core),
no call but ``sqrt``.

The brake's Q2 = T_b tanh(-θ̇2/BRAKE_SPEED) (eq. 11) is ±T_b exactly once |θ̇2| ≥
:data:`BRAKE_SATURATION`: the C library's tanh rounds to ±1 there (checked at import); below it
the lane takes the single-run step, which calls tanh.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import cast

import numpy as np
from numba.extending import intrinsic

from gear_rig_sim.model import dynamics as dyn
from gear_rig_sim.model._jit import inline_kernel, kernel
from gear_rig_sim.model.drive import speed_control
from gear_rig_sim.model.faults import contact_force, faulty_mesh_stiffness
from gear_rig_sim.model.geometry import contact_ratio, mesh_geometry
from gear_rig_sim.model.mesh import crossing_fraction, mesh_cycle, mesh_stiffness, phase_at

#: The stride of the lane arrays: at most this many runs are advanced together.
LANES = 8
#: |θ̇2| / BRAKE_SPEED from which tanh is ±1 to the last bit (the C library's tanh returns
#: ±(1 - tiny) from 22 on).
BRAKE_SATURATION = 22.0

# --- rows of the lane constants (each LANES wide): the constants as the step reads them ------
(
    L_M1, L_J1, L_K1, L_C1, L_CT1, L_R1, L_M2, L_J2, L_K2, L_C2, L_CT2, L_R2,
    L_D, L_RB, L_COS_A0, L_SIN_A0, L_SIGN, L_CM, L_PATH, L_INV_PB, L_KL, L_KU, L_PHASE, L_TOL,
    L_FAULTY, L_TOOTH, L_TEETH, L_REDUCTION, L_ERROR, L_BACKLASH, L_BRAKE, L_SPEED_MODE, L_KP, L_KI,
    L_TMAX, L_SET, L_TORQUE, L_INV_A1, L_INV_S1, L_INV_A2, L_INV_S2, L_SCALAR, L_MAX_IT,
) = range(43)
N_LANE_ROWS = 43


@intrinsic
def _select_intrinsic(typingctx, condition, if_true, if_false):  # type: ignore[no-untyped-def]
    """``if_true if condition else if_false`` as one LLVM select: numba's conditional
    expression is a branch, which the vectorizer turns into masked stores (microcoded, slow)."""
    signature = if_true(condition, if_true, if_false)

    def codegen(context, builder, sig, args):  # type: ignore[no-untyped-def]
        return builder.select(args[0], args[1], args[2])

    return signature, codegen


#: The intrinsic as the kernels call it (typing's view: a function of three arguments).
_select = cast(Callable[[bool, float, float], float], _select_intrinsic)


@kernel
def _tanh_saturates(x):  # type: ignore[no-untyped-def]
    return math.tanh(x) == 1.0 and math.tanh(-x) == -1.0 and math.tanh(1e300) == 1.0


if not _tanh_saturates(BRAKE_SATURATION):  # pragma: no cover - a C library that rounds otherwise
    BRAKE_SATURATION = math.inf  # every braked step then takes the single-run kernel


@kernel
def _set_lane_drive(lc, c, k, torque, scale):  # type: ignore[no-untyped-def]
    """The rows of lane ``k`` that change from sample to sample: the drive's torque and speed
    set-point times ``scale`` (the speed fluctuation), a growing fault's constants."""
    lc[L_SET * LANES + k] = scale * c[dyn.C_SPEED_SET]
    lc[L_TORQUE * LANES + k] = scale * torque
    lc[L_REDUCTION * LANES + k] = c[dyn.C_F_REDUCTION]
    lc[L_ERROR * LANES + k] = c[dyn.C_F_ERROR]


@kernel
def _set_lane_constants(lc, c, k):  # type: ignore[no-untyped-def]
    """Lane ``k``'s column of the lane constants ``lc`` from its constants vector ``c``, as
    :func:`~gear_rig_sim.model.dynamics.newmark_steps` reads them, but for the rows that change
    from sample to sample (:func:`_set_lane_drive`)."""
    dt, beta, gamma = c[dyn.C_DT], c[dyn.C_BETA], c[dyn.C_GAMMA]
    wheel1, wheel2, mesh, fault, solver = dyn._mesh_constants(c)
    lc[L_M1 * LANES + k] = wheel1.mass
    lc[L_J1 * LANES + k] = wheel1.inertia
    lc[L_K1 * LANES + k] = wheel1.stiffness
    lc[L_C1 * LANES + k] = wheel1.damping
    lc[L_CT1 * LANES + k] = wheel1.torsional_damping
    lc[L_R1 * LANES + k] = wheel1.radius
    lc[L_M2 * LANES + k] = wheel2.mass
    lc[L_J2 * LANES + k] = wheel2.inertia
    lc[L_K2 * LANES + k] = wheel2.stiffness
    lc[L_C2 * LANES + k] = wheel2.damping
    lc[L_CT2 * LANES + k] = wheel2.torsional_damping
    lc[L_R2 * LANES + k] = wheel2.radius
    lc[L_D * LANES + k] = mesh.centre_distance
    lc[L_RB * LANES + k] = mesh.base_radii
    lc[L_COS_A0 * LANES + k] = mesh.cos_a0
    lc[L_SIN_A0 * LANES + k] = mesh.sin_a0
    lc[L_SIGN * LANES + k] = mesh.sign
    lc[L_CM * LANES + k] = mesh.damping
    lc[L_PATH * LANES + k] = mesh.path_of_addenda
    lc[L_INV_PB * LANES + k] = mesh.inv_base_pitch
    lc[L_KL * LANES + k] = mesh.k_one
    lc[L_KU * LANES + k] = mesh.k_two
    lc[L_PHASE * LANES + k] = mesh.cycles_per_rad
    lc[L_TOL * LANES + k] = solver.tolerance
    lc[L_MAX_IT * LANES + k] = solver.max_iterations
    lc[L_FAULTY * LANES + k] = 1.0 if fault.faulty else 0.0
    lc[L_TOOTH * LANES + k] = fault.tooth
    lc[L_TEETH * LANES + k] = fault.teeth
    lc[L_BACKLASH * LANES + k] = 1.0 if fault.backlash else 0.0
    lc[L_BRAKE * LANES + k] = c[dyn.C_BRAKE]
    lc[L_SPEED_MODE * LANES + k] = c[dyn.C_SPEED_MODE]
    lc[L_KP * LANES + k] = c[dyn.C_KP]
    lc[L_KI * LANES + k] = c[dyn.C_KI]
    lc[L_TMAX * LANES + k] = c[dyn.C_TMAX]
    inv_a1, inv_s1, inv_a2, inv_s2 = dyn._whole_step_factors(wheel1, wheel2, dt, beta, gamma)
    lc[L_INV_A1 * LANES + k], lc[L_INV_S1 * LANES + k] = inv_a1, inv_s1
    lc[L_INV_A2 * LANES + k], lc[L_INV_S2 * LANES + k] = inv_a2, inv_s2
    # The steps the lane loop does not take: eccentric wheels (sin θ, cos θ each step), a bearing
    # defect, the potential-energy stiffness (tables), equal stiffnesses (no split, a part's m_p
    # from the predicted motion).
    scalar = (wheel1.eccentricity != 0.0 or wheel2.eccentricity != 0.0 or c[dyn.C_BEARING_DEFECT] != 0.0
              or mesh.potential_energy or mesh.k_one == mesh.k_two)
    lc[L_SCALAR * LANES + k] = 1.0 if scalar else 0.0


@inline_kernel
def _six(rows, row, k):  # type: ignore[no-untyped-def]
    """Lane ``k`` of the six rows of ``rows`` from ``row`` on, as a tuple."""
    return (rows[row * LANES + k], rows[(row + 1) * LANES + k], rows[(row + 2) * LANES + k],
            rows[(row + 3) * LANES + k], rows[(row + 4) * LANES + k], rows[(row + 5) * LANES + k])


@inline_kernel
def _put_six(rows, row, k, values):  # type: ignore[no-untyped-def]
    """Lane ``k`` of the six rows of ``rows`` from ``row`` on set to the tuple ``values``."""
    rows[row * LANES + k] = values[0]
    rows[(row + 1) * LANES + k] = values[1]
    rows[(row + 2) * LANES + k] = values[2]
    rows[(row + 3) * LANES + k] = values[3]
    rows[(row + 4) * LANES + k] = values[4]
    rows[(row + 5) * LANES + k] = values[5]


@inline_kernel
def _choose_six(condition, if_true, if_false):  # type: ignore[no-untyped-def]
    """The tuple ``if_true`` where ``condition``, else ``if_false``, element by element (selects)."""
    return (_select(condition, if_true[0], if_false[0]), _select(condition, if_true[1], if_false[1]),
            _select(condition, if_true[2], if_false[2]), _select(condition, if_true[3], if_false[3]),
            _select(condition, if_true[4], if_false[4]), _select(condition, if_true[5], if_false[5]))


@inline_kernel
def _lane_state(st, k):  # type: ignore[no-untyped-def]
    """Lane ``k`` of the state rows ``st``: q, q̇, q̈ and the scalars the step reads."""
    q, v, a = _six(st, dyn.S_Q, k), _six(st, dyn.S_V, k), _six(st, dyn.S_A, k)
    rest = (st[dyn.S_TH1_LO * LANES + k], st[dyn.S_TH2_LO * LANES + k], st[dyn.S_U * LANES + k],
            st[dyn.S_KM * LANES + k], st[dyn.S_KE * LANES + k], st[dyn.S_MP * LANES + k],
            st[dyn.S_ITERS * LANES + k], st[dyn.S_STEPS * LANES + k], st[dyn.S_ACCEPT * LANES + k],
            st[dyn.S_TORQUE * LANES + k], st[dyn.S_INTEGRAL * LANES + k])
    return q, v, a, rest


@inline_kernel
def _lane_wheels(lc, k):  # type: ignore[no-untyped-def]
    """Lane ``k``'s wheels and mesh as dynamics' named tuples (no eccentricity: a constant, so
    the eccentric branches and their sin, cos fold away) and its whole-step tangent factors."""
    wheel1 = dyn.Wheel(lc[L_M1 * LANES + k], 0.0, lc[L_J1 * LANES + k], lc[L_K1 * LANES + k],
                       lc[L_C1 * LANES + k], lc[L_CT1 * LANES + k], lc[L_R1 * LANES + k])
    wheel2 = dyn.Wheel(lc[L_M2 * LANES + k], 0.0, lc[L_J2 * LANES + k], lc[L_K2 * LANES + k],
                       lc[L_C2 * LANES + k], lc[L_CT2 * LANES + k], lc[L_R2 * LANES + k])
    mesh = dyn.MeshConstants(
        lc[L_D * LANES + k], lc[L_RB * LANES + k], lc[L_COS_A0 * LANES + k], lc[L_SIN_A0 * LANES + k],
        lc[L_CM * LANES + k], lc[L_PATH * LANES + k], lc[L_INV_PB * LANES + k], lc[L_KL * LANES + k],
        lc[L_KU * LANES + k], lc[L_PHASE * LANES + k], lc[L_SIGN * LANES + k], False,
    )
    whole = (lc[L_INV_A1 * LANES + k], lc[L_INV_S1 * LANES + k], lc[L_INV_A2 * LANES + k],
             lc[L_INV_S2 * LANES + k])
    return wheel1, wheel2, mesh, whole


@inline_kernel
def _residual(model, wheel1, wheel2, mesh, backlash, brake, torque, km, ke, q, u0, disp, vel, a, bdt2, gdt):  # type: ignore[no-untyped-def]
    """_newton's residual (eqs. 13-18) at the accelerations ``a``: (res, (∂δ/∂x2, ∂δ/∂y2), ℓ (m),
    the elastic force k_m δ - k_e (N), -θ̇2/BRAKE_SPEED), the contact taken on the drive flank
    and the brake's tanh as ±1 (the caller checks both)."""
    r1, r2 = wheel1.radius, wheel2.radius
    qx1, qy1, qx2, qy2, dth1, dth2 = dyn._newmark_positions(q, disp, a, bdt2)
    delta, gx, gy, _, _, ell = mesh_geometry(
        model, qx1, qy1, qx2, qy2, u0 + r1 * dth1 + r2 * dth2, mesh.centre_distance, mesh.base_radii,
        mesh.cos_a0, mesh.sin_a0, mesh.sign,
    )
    vx1, vy1, vt1, vx2, vy2, vt2 = dyn._newmark_velocities(vel, a, gdt)
    ddelta = gx * (vx2 - vx1) + gy * (vy2 - vy1) + r1 * vt1 + r2 * vt2
    elastic = km * delta - ke
    force = _select(backlash, contact_force(delta, ddelta, ddelta, km, ke, mesh.damping, 0.0)[0],
                    elastic + mesh.damping * ddelta)  # k_e = 0: k_m δ - 0 + c_m δ̇ is k_m δ + c_m δ̇
    res0, res1, res2, res3, res4, res5 = dyn._residuals(
        wheel1, wheel2, (0.0, 0.0, 0.0, 0.0), torque, force, gx, gy, a, (qx1, qy1, qx2, qy2),
        (vx1, vy1, vt1, vx2, vy2, vt2),
    )
    brake_rate = -vt2 / dyn.BRAKE_SPEED
    res5 = _select(brake != 0.0, res5 - brake * _select(brake_rate > 0.0, 1.0, -1.0), res5)
    return (res0, res1, res2, res3, res4, res5), (gx, gy), ell, elastic, brake_rate


@inline_kernel
def _contact_kept(backlash, elastic, brake, brake_rate):  # type: ignore[no-untyped-def]
    """Whether a residual's simplifications hold: the drive flank in contact (with backlash),
    the brake's tanh at ±1 to the bit."""
    return ((not backlash) | (elastic > 0.0)) & ((brake == 0.0) | (abs(brake_rate) >= BRAKE_SATURATION))


@inline_kernel
def _write_lane(new, k, good, start, disp, vel, a_new, bdt2, gdt, r1, r2, mesh, km, ke, ell,  # type: ignore[no-untyped-def]
                iterations, accept, torque, integral):
    """newmark_steps' acceptance of the step from ``start`` (q, q̇, q̈ and the rest of
    :func:`_lane_state`) with the end accelerations ``a_new`` into lane ``k`` of ``new`` where
    ``good``, else the start again: translations, θ as Kahan sums, u from the increments. The
    sensor's and the defect's rows are not written (no step changes them)."""
    q, v, a, rest = start
    lo1, lo2, u0, iters, steps = rest[0], rest[1], rest[2], rest[6], rest[7]
    x1n, y1n, x2n, y2n, dth1, dth2 = dyn._newmark_positions(q, disp, a_new, bdt2)
    hi1, lo1n = dyn._kahan_add(q[2], lo1, dth1)
    hi2, lo2n = dyn._kahan_add(q[5], lo2, dth2)
    velocity = dyn._newmark_velocities(vel, a_new, gdt)
    _put_six(new, dyn.S_Q, k, _choose_six(good, (x1n, y1n, hi1, x2n, y2n, hi2), q))
    _put_six(new, dyn.S_V, k, _choose_six(good, velocity, v))
    _put_six(new, dyn.S_A, k, _choose_six(good, a_new, a))
    new[dyn.S_TH1_LO * LANES + k] = _select(good, lo1n, rest[0])
    new[dyn.S_TH2_LO * LANES + k] = _select(good, lo2n, rest[1])
    new[dyn.S_U * LANES + k] = _select(good, u0 + r1 * dth1 + r2 * dth2, rest[2])
    new[dyn.S_KM * LANES + k] = _select(good, km, rest[3])
    new[dyn.S_KE * LANES + k] = _select(good, ke, rest[4])
    new[dyn.S_MP * LANES + k] = _select(good, contact_ratio(ell, mesh.path_of_addenda, mesh.inv_base_pitch), rest[5])
    new[dyn.S_ITERS * LANES + k] = _select(good, iters + iterations, rest[6])
    new[dyn.S_STEPS * LANES + k] = _select(good, steps + 1.0, rest[7])
    new[dyn.S_ACCEPT * LANES + k] = _select(good, accept, rest[8])
    new[dyn.S_TORQUE * LANES + k] = _select(good, torque, rest[9])
    new[dyn.S_INTEGRAL * LANES + k] = _select(good, integral, rest[10])


# --- rows of the mid-step values (each LANES wide) the first pass leaves for the second -------
(M_A, M_Z, M_KM, M_KE, M_TORQUE, M_INTEGRAL, M_GAIN, M_ELL, M_ERR_T, M_ERR_R, M_REF_T, M_REF_R,
 M_USUAL, M_FIRST) = (0, 6, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23)
N_MID_ROWS = 24


@kernel
def _first_residuals(st, mid, lc, n_lanes, model, dt, beta, gamma):  # type: ignore[no-untyped-def]
    """The lane loop's first pass: for every lane of ``st`` the step of
    :func:`~gear_rig_sim.model.dynamics.newmark_steps` where one part covers it (no change of
    contact crossed) up to ``_newton``'s first correction, into the rows of ``mid``: the
    corrected accelerations, the tangent's z = D⁻¹g and gain, the stiffness, the motor's
    torque, the correction's sizes, whether the step is usual and the first residual accepted.
    Returns whether a lane needs a second residual (usual, the first not accepted)."""
    h = dt
    for k in range(n_lanes):
        q, v, a, rest = _lane_state(st, k)
        lo1, m_p, steps, accept, integral = rest[0], rest[5], rest[7], rest[8], rest[10]
        u0 = rest[2]
        wheel1, wheel2, mesh, whole = _lane_wheels(lc, k)
        faulty, backlash = lc[L_FAULTY * LANES + k] != 0.0, lc[L_BACKLASH * LANES + k] != 0.0
        tooth, teeth = lc[L_TOOTH * LANES + k], lc[L_TEETH * LANES + k]
        reduction, error, tol = lc[L_REDUCTION * LANES + k], lc[L_ERROR * LANES + k], lc[L_TOL * LANES + k]
        max_it = lc[L_MAX_IT * LANES + k]
        brake, torque, scalar = lc[L_BRAKE * LANES + k], lc[L_TORQUE * LANES + k], lc[L_SCALAR * LANES + k]
        # newmark_steps: the motor's torque in speed mode
        pi_torque, pi_integral = speed_control(lc[L_SET * LANES + k], lc[L_KP * LANES + k], lc[L_KI * LANES + k],
                                               lc[L_TMAX * LANES + k], v[2], integral, dt)
        speed_mode = lc[L_SPEED_MODE * LANES + k] != 0.0
        torque = _select(speed_mode, pi_torque, torque)
        integral = _select(speed_mode, pi_integral, integral)
        # _choose_part, a whole step: near a change of contact its predicted end's contact ratio
        cycle0, phase0 = mesh_cycle(q[2], lo1, mesh.cycles_per_rad)
        dphase = (h * v[2] + 0.5 * h * h * a[2]) * mesh.cycles_per_rad
        margin = 2.0 * abs(dphase) + dyn.CONTACT_RATIO_DRIFT
        near = (m_p <= 0.0) | (abs(phase0 - (m_p - 1.0)) < margin) | (min(phase0, 1.0 - phase0) < margin)
        m_end = _select(near, dyn._contact_ratio_at(model, mesh, q, v, a, u0, h), m_p)
        frac = crossing_fraction(phase0, dphase, m_p - 1.0, m_end - 1.0)[0]
        split = (frac > dyn.SPLIT_MARGIN) & (frac < 1.0 - dyn.SPLIT_MARGIN)
        at = 0.5 * dphase
        m_at = 0.5 * (m_p + m_end)
        km_f, ke_f = faulty_mesh_stiffness(phase0 + at, cycle0, m_at, mesh.k_one, mesh.k_two, tooth, teeth,
                                           reduction, error)
        km = _select(faulty, km_f, mesh_stiffness(phase_at(phase0, at), m_at, mesh.k_one, mesh.k_two))
        ke = _select(faulty, ke_f, 0.0)
        # newmark_steps: the predictor a' = a, the tangent frozen there, _newton's first residual
        bdt2, gdt, disp, vel = dyn._newmark_terms(h, beta, gamma, v, a)
        res, grad, ell, elastic, brake_rate = _residual(
            model, wheel1, wheel2, mesh, backlash, brake, torque, km, ke, q, u0, disp, vel, a, bdt2, gdt
        )
        tangent = dyn._tangent(wheel1, wheel2, 0.0, 0.0, gdt, bdt2, grad[0], grad[1], True, whole)
        mesh_s = gdt * mesh.damping + bdt2 * km
        mesh_gain = mesh_s / (1.0 + mesh_s * tangent[3])
        a_new, sizes = dyn._correction(tangent, False, False, mesh_gain, grad[0], grad[1], wheel1.radius,
                                       wheel2.radius, a, res)
        err_t, err_r, ref_t, ref_r = sizes
        verify = steps - dyn.RATE_CHECK_INTERVAL * np.floor(steps / dyn.RATE_CHECK_INTERVAL) == 0.0
        limit = _select(verify, tol, accept)
        usual = ((scalar == 0.0) & (m_p > 0.0) & math.isfinite(m_p) & (not split) & math.isfinite(m_end)
                 & math.isfinite(ell) & _contact_kept(backlash, elastic, brake, brake_rate))
        first = ((max_it >= 1.0) & math.isfinite(err_t) & math.isfinite(err_r)  # else _newton: NOT_FINITE
                 & (err_t <= limit * ref_t) & (err_r <= limit * ref_r))
        _put_six(mid, M_A, k, a_new)
        _put_six(mid, M_Z, k, tangent[2])
        mid[M_KM * LANES + k] = km
        mid[M_KE * LANES + k] = ke
        mid[M_TORQUE * LANES + k] = torque
        mid[M_INTEGRAL * LANES + k] = integral
        mid[M_GAIN * LANES + k] = mesh_gain
        mid[M_ELL * LANES + k] = ell
        mid[M_ERR_T * LANES + k] = err_t
        mid[M_ERR_R * LANES + k] = err_r
        mid[M_REF_T * LANES + k] = ref_t
        mid[M_REF_R * LANES + k] = ref_r
        mid[M_USUAL * LANES + k] = _select(usual, 1.0, 0.0)
        mid[M_FIRST * LANES + k] = _select(first, 1.0, 0.0)
    need = False
    for k in range(n_lanes):
        need |= (mid[M_USUAL * LANES + k] != 0.0) & (mid[M_FIRST * LANES + k] == 0.0)
    return need


@inline_kernel
def _finish(st, new, mid, lc, n_lanes, model, dt, beta, gamma, ok, second_residual):  # type: ignore[no-untyped-def]
    """The lane loop's second pass: _newton's second residual in every lane (taken where the
    first was not accepted) if ``second_residual`` (a constant: no lane needs it, and the
    lanes' steps are the first residual's, bit for bit), then the step's acceptance into
    ``new``; ``ok[k]`` whether lane k's step was the usual one (else ``new`` holds its start)."""
    h = dt
    for k in range(n_lanes):
        q, v, a, rest = _lane_state(st, k)
        accept, u0 = rest[8], rest[2]
        wheel1, wheel2, mesh, whole = _lane_wheels(lc, k)
        tol = lc[L_TOL * LANES + k]
        a_new = _six(mid, M_A, k)
        km, ke, torque = mid[M_KM * LANES + k], mid[M_KE * LANES + k], mid[M_TORQUE * LANES + k]
        ell, integral = mid[M_ELL * LANES + k], mid[M_INTEGRAL * LANES + k]
        usual, first = mid[M_USUAL * LANES + k] != 0.0, mid[M_FIRST * LANES + k] != 0.0
        bdt2, gdt, disp, vel = dyn._newmark_terms(h, beta, gamma, v, a)
        if second_residual:
            backlash, brake = lc[L_BACKLASH * LANES + k] != 0.0, lc[L_BRAKE * LANES + k]
            max_it = lc[L_MAX_IT * LANES + k]
            err_t, err_r = mid[M_ERR_T * LANES + k], mid[M_ERR_R * LANES + k]
            ref_t, ref_r = mid[M_REF_T * LANES + k], mid[M_REF_R * LANES + k]
            z = _six(mid, M_Z, k)
            tangent = ((whole[0], whole[1], 0.0, 0.0, whole[2], whole[3], 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), z, 0.0)
            # _newton, it = 2 (kept where the first was not accepted): the geometry at the
            # corrected accelerations, Hairer's estimate θ/(1-θ)·size, S_ACCEPT
            res, grad, ell_2, elastic, brake_rate = _residual(
                model, wheel1, wheel2, mesh, backlash, brake, torque, km, ke, q, u0, disp, vel, a_new, bdt2, gdt
            )
            a_2, sizes = dyn._correction(tangent, False, False, mid[M_GAIN * LANES + k], grad[0], grad[1],
                                         wheel1.radius, wheel2.radius, a_new, res)
            err_t2, err_r2, ref_t2, ref_r2 = sizes
            last = max(err_t / ref_t, err_r / ref_r)
            size = max(err_t2 / ref_t2, err_r2 / ref_r2)
            rate = size / last
            factor = rate / (1.0 - rate)
            contracting = rate < 1.0
            accept_2 = _select(contracting, _select(factor > 0.0, min(dyn.ACCEPT_CAP, tol / factor), dyn.ACCEPT_CAP),
                               0.0)
            second = ((not first) & (max_it >= 2.0) & math.isfinite(err_t) & math.isfinite(err_r)
                      & ((contracting & (factor * size <= tol)) | (size <= tol))
                      & math.isfinite(err_t2) & math.isfinite(err_r2) & math.isfinite(ell_2)
                      & _contact_kept(backlash, elastic, brake, brake_rate))
            good = usual & (first | second)
            a_end = _choose_six(first, a_new, a_2)
            ell_end, iterations, accept_end = _select(first, ell, ell_2), _select(first, 1.0, 2.0), \
                _select(first, accept, accept_2)
        else:
            good = usual & first
            a_end, ell_end, iterations, accept_end = a_new, ell, 1.0, accept
        ok[k] = good
        _write_lane(new, k, good, (q, v, a, rest), disp, vel, a_end, bdt2, gdt, wheel1.radius, wheel2.radius,
                    mesh, km, ke, ell_end, iterations, accept_end, torque, integral)
        for i in range(dyn.S_SENSOR_VX, dyn.S_TORQUE):  # the rows no step changes
            new[i * LANES + k] = st[i * LANES + k]
        for i in range(dyn.S_DEFECT_INDEX, dyn.N_STATE):
            new[i * LANES + k] = st[i * LANES + k]


@kernel
def _second_residuals(st, new, mid, lc, n_lanes, model, dt, beta, gamma, ok):  # type: ignore[no-untyped-def]
    _finish(st, new, mid, lc, n_lanes, model, dt, beta, gamma, ok, True)


@kernel
def _first_accepted(st, new, mid, lc, n_lanes, model, dt, beta, gamma, ok):  # type: ignore[no-untyped-def]
    _finish(st, new, mid, lc, n_lanes, model, dt, beta, gamma, ok, False)


@kernel
def _unusual_steps(st, lc, constants, torques, scales, n_lanes, model, dt, ok, work):  # type: ignore[no-untyped-def]
    """The single-run kernel's step for each lane of ``st`` whose usual step did not apply
    (``ok``): the lane's state is at the step's start. Returns (status, lane, lanes stepped)."""
    alone = 0
    for k in range(n_lanes):
        if ok[k]:
            continue
        for i in range(dyn.N_STATE):
            work[i] = st[i * LANES + k]
        alone += 1
        status = dyn.newmark_steps(work, constants[k], model, torques[k], dt, 1, scales[k])
        for i in range(dyn.N_STATE):
            st[i * LANES + k] = work[i]
        if status != dyn.OK:
            return status, k, alone
    return dyn.OK, 0, alone


@kernel
def _lane_steps(st, new, mid, lc, constants, torques, scales, n_lanes, model, dt, n_steps, ok, work):  # type: ignore[no-untyped-def]
    """``n_steps`` Newmark steps of every lane: the usual step in the lane loop (from ``st``
    into ``new``; the two buffers then change roles), then the single-run kernel's step for
    each lane where it did not apply. Returns (status, lane, the state's buffer, the other, the
    lane steps taken by the single-run kernel).

    The usual step is the step of :func:`~gear_rig_sim.model.dynamics.newmark_steps` as it goes
    where one part covers the step (no change of contact crossed) and ``_newton`` converges in
    one or two residuals: the same helpers, in the same order, every branch a select, in two
    passes over the lanes (each pass's values fit the registers better than one loop's: about
    half of that loop's vector instructions were spills to the stack), the second residual
    only in the steps where a lane needs it."""
    beta, gamma = constants[0, dyn.C_BETA], constants[0, dyn.C_GAMMA]
    alone = 0
    for _ in range(n_steps):
        if _first_residuals(st, mid, lc, n_lanes, model, dt, beta, gamma):
            _second_residuals(st, new, mid, lc, n_lanes, model, dt, beta, gamma, ok)
        else:
            _first_accepted(st, new, mid, lc, n_lanes, model, dt, beta, gamma, ok)
        st, new = new, st
        every = True
        for k in range(n_lanes):
            every &= ok[k]
        if every:
            continue
        status, lane, count = _unusual_steps(st, lc, constants, torques, scales, n_lanes, model, dt, ok, work)
        alone += count
        if status != dyn.OK:
            return status, lane, st, new, alone
    return dyn.OK, 0, st, new, alone


@kernel
def advance_lanes(states, constants, model, torques, n_samples, decimation, outs, first_index, sample_period,  # type: ignore[no-untyped-def]
                  scales, fault_values, fault_slots, full_every, defect_values):
    """:func:`gear_rig_sim.model.dynamics.advance` for the K = ``states.shape[0]`` ≤ LANES runs
    whose states (K, N_STATE) and constants (K, ...) are the rows of ``states`` and
    ``constants``, with the torques ``torques`` (K,), into ``outs`` (K, rows, ``n_samples``).
    The runs share Δt and Newmark's β and γ (those of the first are used for the lane loop's
    Newmark terms; gear_rig_sim.model.batched.shape_of groups by them).

    ``scales``, ``fault_values`` and ``defect_values`` are (K, ``n_samples``) or (K, 0): a row
    of ``scales`` of length 0 means no speed fluctuation for every run (as an empty ``scale``
    for one run), and likewise for the others; a growing fault's constant is
    ``constants[k, fault_slots[k]]``. Returns (status, the lane that failed, samples done, the
    lane steps the single-run kernel took: the others were the lane loop's).
    """
    n_lanes = states.shape[0]
    dt = constants[0, dyn.C_DT]
    st = np.zeros(dyn.N_STATE * LANES)
    new = np.zeros(dyn.N_STATE * LANES)
    lc = np.zeros(N_LANE_ROWS * LANES)
    mid = np.zeros(N_MID_ROWS * LANES)
    ok = np.zeros(LANES, dtype=np.bool_)
    work = np.zeros(dyn.N_STATE)
    lane_scales = np.ones(n_lanes)
    modulated = scales.shape[1] > 0
    growing = fault_values.shape[1] > 0
    defect_growing = defect_values.shape[1] > 0
    for k in range(n_lanes):
        for i in range(dyn.N_STATE):
            st[i * LANES + k] = states[k, i]
        _set_lane_constants(lc, constants[k], k)
    status, lane, done, alone = dyn.OK, 0, n_samples, 0
    for s in range(n_samples):
        t = (first_index + s) * sample_period
        for k in range(n_lanes):
            lane_state = st[k::LANES]  # a view: the sample's own rows written in place
            if s % full_every == 0:
                dyn.write_sample(lane_state, constants[k], model, outs[k], s, t, decimation * dt)
            else:
                dyn.write_motion(lane_state, constants[k], outs[k], s, t, decimation * dt)
            if growing:
                constants[k, fault_slots[k]] = fault_values[k, s]
            if defect_growing:
                constants[k, dyn.C_DEFECT_DUTY] = defect_values[k, s]
            lane_scales[k] = scales[k, s] if modulated else 1.0
            _set_lane_drive(lc, constants[k], k, torques[k], lane_scales[k])
        status, lane, st, new, count = _lane_steps(st, new, mid, lc, constants, torques, lane_scales, n_lanes, model,
                                                   dt, decimation, ok, work)
        alone += count
        if status != dyn.OK:
            done = s
            break
    for k in range(n_lanes):
        for i in range(dyn.N_STATE):
            states[k, i] = st[i * LANES + k]
    return status, lane, done, alone
