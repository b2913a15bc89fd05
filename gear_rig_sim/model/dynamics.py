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
    gear x, y, θ (eqs. 16-18): the same with index 2 and no torque,

and δ, ∂δ/∂q come from :mod:`gear_rig_sim.model.geometry` (new: eq. 5; previous: eq. 30;
torsional: eqs. 37-38, where only the θ rows remain).

Newmark's method (β, γ; average acceleration β = 1/4, γ = 1/2 by default) makes each step an
implicit equation for a_{n+1}, solved by a modified Newton iteration: the tangent is M + γΔt C +
βΔt² K with C, K the bearing and mesh terms (block diagonal plus the rank-one mesh term,
inverted by Sherman-Morrison), frozen at the predictor. The mesh stiffness of a step is the
square wave's value in the phase the step sweeps (contact ratio at the predicted state); a step
that would cross a change of contact is split at the predicted crossing, where the acceleration
is re-solved with the new stiffness (q and q̇ are continuous, q̈ jumps), so the switch is
neither moved to a step boundary nor smeared over a step (that first-order error alone gave
about 1 % RMS in δ at Δt = 1e-6 s against Δt = 1e-8 s). The stiffness is held through the
iteration, so the square wave cannot make it chatter. The iteration stops when Hairer's estimate
of the remaining error, θ/(1-θ)·|Δa| with θ the contraction rate, is below the tolerance; as in
Hairer & Wanner's RADAU5, a first correction is accepted on the rate measured earlier
(re-measured at least every RATE_CHECK_INTERVAL steps), so a step usually costs one residual
evaluation (relative to the accelerations, translations and rotations apart, with a floor of 1
m/s² or 1 rad/s²).

Long runs: θ1 and θ2 are kept as compensated (Kahan) sums hi + lo, and the rotational part of
δ, u = R1 θ1 + R2 θ2, is integrated from the increments, so δ keeps full precision however
large θ grows.

Faults (docs/faults.md, gear_rig_sim.model.faults), behind constants that are 0 for the paper's
model: with C_FAULT the stiffness of a part comes from the pairs in contact, one of them
perhaps the faulty tooth's (its changes fall on the changes of contact, where the step is
split anyway), and the mesh force is k_m δ - k_e + c_m δ̇ with the profile-error force k_e;
with C_BACKLASH the force is compressive only (drive flank, or back flank beyond the
backlash) and the tangent drops the mesh term while the teeth are apart.

Kernels never raise: they return a status (:data:`OK`, :data:`NOT_CONVERGED`,
:data:`BAD_GEOMETRY`, :data:`NOT_FINITE`) and the simulator turns it into an exception.
"""

from __future__ import annotations

import math

from gear_rig_sim.model._jit import inline_kernel, kernel
from gear_rig_sim.model.faults import DRIVE_FLANK, SEPARATED, contact_force, faulty_mesh_stiffness
from gear_rig_sim.model.geometry import contact_ratio, mesh_geometry
from gear_rig_sim.model.mesh import crossing_fraction, mesh_cycle, mesh_phase, mesh_stiffness, phase_at

# --- constants vector (SI; C_PHASE = N1/2π cycles per rad, C_INV_PB = 1/p_b) ----------------------
(
    C_M1, C_I1, C_E1, C_K1, C_C1, C_CT1, C_R1, C_PHASE,
    C_M2, C_I2, C_E2, C_K2, C_C2, C_CT2, C_R2, C_TEETH2,
    C_D, C_RB, C_INV_PB, C_PATH, C_KL, C_KU, C_CM, C_RS,
    C_DT, C_BETA, C_GAMMA, C_TOL, C_MAXIT, C_COSA0, C_SINA0,
    C_FAULT, C_F_TOOTH, C_F_TEETH, C_F_REDUCTION, C_F_ERROR, C_BACKLASH, C_BL_WIDTH,
) = range(38)
N_CONSTANTS = 38
#: C_FAULT, C_BACKLASH: 1.0 switches on a tooth fault / contact loss (gear_rig_sim.model.faults),
#: 0.0 (the default) keeps the paper's model on its own code path.

# --- state vector ------------------------------------------------------------------------
#: q = (x1, y1, θ1, x2, y2, θ2) at S_Q (θ as the hi part of a compensated sum), q̇ at S_V,
#: q̈ at S_A; then the lo parts of θ1, θ2, u = R1 θ1 + R2 θ2 (m), the mesh stiffness of the
#: last step (N/m), the running counts of Newton iterations and of steps, the largest
#: relative first correction that the last measured contraction rate lets a step accept, and
#: the contact ratio at the end of the last step (0: not known yet), and the profile-error
#: force k_e of the last step (N; zero without a fault, gear_rig_sim.model.faults).
S_Q, S_V, S_A = 0, 6, 12
S_TH1_LO, S_TH2_LO, S_U, S_KM, S_ITERS, S_STEPS, S_ACCEPT, S_MP = 18, 19, 20, 21, 22, 23, 24, 25
S_KE = 26
N_STATE = 27
#: Every this many steps the iteration is run at least twice to re-measure its contraction rate.
RATE_CHECK_INTERVAL = 32
#: A first correction larger than this (relative) is always verified by a second residual.
ACCEPT_CAP = 1.0
#: Largest change of the contact ratio within one step that the crossing test allows for.
CONTACT_RATIO_DRIFT = 0.02
#: A contact change closer than this fraction to either end of a step does not split it.
SPLIT_MARGIN = 1e-6

OK, NOT_CONVERGED, BAD_GEOMETRY, NOT_FINITE = 0, 1, 2, 3

# --- rows of an output sample (must match signals.CHANNELS) ------------------------------
OUT_T, OUT_Q, OUT_V = 0, 1, 7
OUT_ACC_X, OUT_ACC_Y, OUT_ACC_T, OUT_ACC_R = 13, 14, 15, 16
OUT_ALPHA, OUT_MP, OUT_DELTA, OUT_KM, OUT_FORCE = 17, 18, 19, 20, 21
OUT_CONTACT = 22
#: Rows the kernel writes; the rows after them (signals.CHANNELS) are the sensor stage's.
N_OUT = 23


@inline_kernel
def _block_inverse(a, b, c, e):  # type: ignore[no-untyped-def]
    """Factors of one wheel's tangent block [[a, 0, b], [0, a, c], [b, c, e]] (eqs. 27-28)."""
    inv_a = 1.0 / a
    return inv_a, 1.0 / (e - (b * b + c * c) * inv_a)


@inline_kernel
def _solve_block(inv_a, inv_s, b, c, r0, r1, r2):  # type: ignore[no-untyped-def]
    """Solve [[a, 0, b], [0, a, c], [b, c, e]] x = r with the factors of :func:`_block_inverse`."""
    x2 = (r2 - (b * r0 + c * r1) * inv_a) * inv_s
    return (r0 - b * x2) * inv_a, (r1 - c * x2) * inv_a, x2


@kernel
def newmark_steps(st, c, model, torque, dt, n_steps):  # type: ignore[no-untyped-def]
    """Advance the state ``st`` by ``n_steps`` Newmark steps of ``dt`` s under torque ``torque`` N m.

    A step in which the mesh phase crosses a change of contact (Fig. 4) is split at the
    predicted crossing, so each part sees one stiffness. The steps run in one loop of one
    compiled function: no per-step call, hence no per-step reference counting of the arrays.
    With ``dt = 0`` one pass solves the equations of motion for the acceleration of the current
    state (the consistent initial acceleration) and sets the mesh stiffness.
    """
    beta = c[C_BETA]
    gamma = c[C_GAMMA]
    m1, i1, e1, k1, c1, ct1, r1 = c[C_M1], c[C_I1], c[C_E1], c[C_K1], c[C_C1], c[C_CT1], c[C_R1]
    m2, i2, e2, k2, c2, ct2, r2 = c[C_M2], c[C_I2], c[C_E2], c[C_K2], c[C_C2], c[C_CT2], c[C_R2]
    d, rb, cm = c[C_D], c[C_RB], c[C_CM]
    cos_a0, sin_a0 = c[C_COSA0], c[C_SINA0]
    kl, ku, cycles_per_rad = c[C_KL], c[C_KU], c[C_PHASE]
    j1 = i1 + m1 * e1 * e1
    j2 = i2 + m2 * e2 * e2
    tol = c[C_TOL]
    max_it = int(c[C_MAXIT])
    # Tangent factors of a whole step without eccentricity (the usual case), computed once.
    no_ecc = e1 == 0.0 and e2 == 0.0
    ia1_dt, is1_dt = _block_inverse(m1 + gamma * dt * c1 + beta * dt * dt * k1, 0.0, 0.0, j1 + gamma * dt * ct1)
    ia2_dt, is2_dt = _block_inverse(m2 + gamma * dt * c2 + beta * dt * dt * k2, 0.0, 0.0, j2 + gamma * dt * ct2)
    faulty = c[C_FAULT] != 0.0
    backlash = c[C_BACKLASH] != 0.0
    f_tooth, f_teeth, f_red, f_err, bl = c[C_F_TOOTH], c[C_F_TEETH], c[C_F_REDUCTION], c[C_F_ERROR], c[C_BL_WIDTH]
    split = kl != ku or faulty
    ke = cycle0 = 0.0
    for _ in range(n_steps):
        left = dt  # time still to cover in this step, s
        first = True
        restart = False
        while first or left > 0.0:
            first = False
            x1, y1, t1, x2, y2, t2 = st[0], st[1], st[2], st[3], st[4], st[5]
            u0 = st[S_U]
            v0, v1, v2, v3, v4, v5 = st[6], st[7], st[8], st[9], st[10], st[11]
            a0, a1_, a2_, a3, a4, a5 = st[12], st[13], st[14], st[15], st[16], st[17]
            if faulty:
                cycle0, phase0 = mesh_cycle(t1, st[S_TH1_LO], cycles_per_rad)
            else:
                phase0 = mesh_phase(t1, st[S_TH1_LO], cycles_per_rad)
            hs = left
            # Predicted rotation (a' = a) and the contact change it may cross. Far from a
            # change (by more than the phase a step sweeps plus CONTACT_RATIO_DRIFT) the last
            # step's contact ratio decides; near one, the predicted configuration's does.
            dth1 = hs * v2 + 0.5 * hs * hs * a2_
            dphase = dth1 * cycles_per_rad
            m_p = st[S_MP]
            margin = 2.0 * abs(dphase) + CONTACT_RATIO_DRIFT
            width = m_p - 1.0
            if m_p <= 0.0 or abs(phase0 - width) < margin or min(phase0, 1.0 - phase0) < margin:
                ell_p = mesh_geometry(
                    model, x1 + hs * v0, y1 + hs * v1, x2 + hs * v3, y2 + hs * v4, u0, d, rb, cos_a0, sin_a0
                )[5]
                if not math.isfinite(ell_p):
                    return BAD_GEOMETRY
                m_p = contact_ratio(ell_p, c[C_PATH], c[C_INV_PB])
            frac = crossing_fraction(phase0, dphase, m_p) if split else 1.0
            # The stiffness of this part: at its mid-phase, or (a part ending at a crossing)
            # at its start; a faulty tooth changes it only at the changes of contact.
            at = 0.5 * dphase
            if restart:
                # At a change of contact the acceleration jumps (q and q̇ do not): re-solve it
                # with the new stiffness by a pass of zero length before going on.
                hs = 0.0
                km = mesh_stiffness(phase_at(phase0, 0.5 * dphase), m_p, kl, ku)
                restart = False
            elif SPLIT_MARGIN < frac < 1.0 - SPLIT_MARGIN:
                hs = left * frac  # end this part at the crossing ...
                km = mesh_stiffness(phase0, m_p, kl, ku)  # ... with the stiffness before it
                restart = True
                at = 0.0
            else:
                km = mesh_stiffness(phase_at(phase0, 0.5 * dphase), m_p, kl, ku)
            if faulty:
                km, ke = faulty_mesh_stiffness(phase0 + at, cycle0, m_p, kl, ku, f_tooth, f_teeth, f_red, f_err)
            left -= hs

            # Newmark: q' = q + h + βΔt² a',  v' = w + γΔt a'  with
            # h = Δt v + (1/2-β)Δt² a and w = v + (1-γ)Δt a from the start of the step.
            bdt2 = beta * hs * hs
            gdt = gamma * hs
            hdt2 = hs * hs * (0.5 - beta)
            ldt = hs * (1.0 - gamma)
            h0, h1, h2 = hs * v0 + hdt2 * a0, hs * v1 + hdt2 * a1_, hs * v2 + hdt2 * a2_
            h3, h4, h5 = hs * v3 + hdt2 * a3, hs * v4 + hdt2 * a4, hs * v5 + hdt2 * a5
            w0, w1, w2 = v0 + ldt * a0, v1 + ldt * a1_, v2 + ldt * a2_
            w3, w4, w5 = v3 + ldt * a3, v4 + ldt * a4, v5 + ldt * a5
            b0, b1, b2, b3, b4, b5 = a0, a1_, a2_, a3, a4, a5  # predictor a' = a
            qx1, qy1 = x1 + h0 + bdt2 * b0, y1 + h1 + bdt2 * b1
            qx2, qy2 = x2 + h3 + bdt2 * b3, y2 + h4 + bdt2 * b4
            dth1, dth2 = h2 + bdt2 * b2, h5 + bdt2 * b5
            delta, gx, gy, _cos_a, _sin_a, ell = mesh_geometry(
                model, qx1, qy1, qx2, qy2, u0 + r1 * dth1 + r2 * dth2, d, rb, cos_a0, sin_a0
            )
            if not math.isfinite(ell):
                return BAD_GEOMETRY
            # Tangent, frozen at the predictor: mass matrix of eq. 27 + γΔt C + βΔt² K per
            # wheel, plus the mesh's rank-one s g gᵀ (Sherman-Morrison).
            s1 = co1 = s2 = co2 = 0.0
            if e1 != 0.0:
                s1, co1 = math.sin(t1 + dth1), math.cos(t1 + dth1)
            if e2 != 0.0:
                s2, co2 = math.sin(t2 + dth2), math.cos(t2 + dth2)
            bb1, cc1 = -m1 * e1 * s1, m1 * e1 * co1
            bb2, cc2 = -m2 * e2 * s2, m2 * e2 * co2
            if no_ecc and hs == dt:
                ia1, is1, ia2, is2 = ia1_dt, is1_dt, ia2_dt, is2_dt
            else:
                ia1, is1 = _block_inverse(m1 + gdt * c1 + bdt2 * k1, bb1, cc1, j1 + gdt * ct1)
                ia2, is2 = _block_inverse(m2 + gdt * c2 + bdt2 * k2, bb2, cc2, j2 + gdt * ct2)
            smesh = gdt * cm + bdt2 * km
            g0, g1, g2, g3, g4, g5 = -gx, -gy, r1, gx, gy, r2
            z0, z1, z2 = _solve_block(ia1, is1, bb1, cc1, g0, g1, g2)
            z3, z4, z5 = _solve_block(ia2, is2, bb2, cc2, g3, g4, g5)
            gz = g0 * z0 + g1 * z1 + g2 * z2 + g3 * z3 + g4 * z4 + g5 * z5
            touching = True  # the tangent's contact: with the mesh term or (separated) without
            if backlash and contact_force(delta, 0.0, km, ke, cm, bl)[1] == SEPARATED:
                touching = False
                smesh = 0.0
            sm_denom = smesh / (1.0 + smesh * gz)

            check = int(st[S_STEPS]) % RATE_CHECK_INTERVAL != 0  # False: verify with a 2nd residual
            last = 1.0
            it = 0
            converged = False
            while it < max_it:
                it += 1
                if it > 1:
                    qx1, qy1 = x1 + h0 + bdt2 * b0, y1 + h1 + bdt2 * b1
                    qx2, qy2 = x2 + h3 + bdt2 * b3, y2 + h4 + bdt2 * b4
                    dth1, dth2 = h2 + bdt2 * b2, h5 + bdt2 * b5
                    delta, gx, gy, _cos_a, _sin_a, ell = mesh_geometry(
                        model, qx1, qy1, qx2, qy2, u0 + r1 * dth1 + r2 * dth2, d, rb, cos_a0, sin_a0
                    )
                    if not math.isfinite(ell):
                        return BAD_GEOMETRY
                vx1, vy1, vt1 = w0 + gdt * b0, w1 + gdt * b1, w2 + gdt * b2
                vx2, vy2, vt2 = w3 + gdt * b3, w4 + gdt * b4, w5 + gdt * b5
                ddelta = gx * (vx2 - vx1) + gy * (vy2 - vy1) + r1 * vt1 + r2 * vt2
                if backlash:
                    force, state = contact_force(delta, ddelta, km, ke, cm, bl)
                    if (state != SEPARATED) != touching:  # the contact changed: so does the tangent
                        touching = not touching
                        smesh = gdt * cm + bdt2 * km if touching else 0.0
                        sm_denom = smesh / (1.0 + smesh * gz)
                elif faulty:
                    force = km * delta - ke + cm * ddelta  # Σ k_i (δ - e_i) + c_m δ̇, N
                else:
                    force = km * delta + cm * ddelta  # mesh force k_m δ + c_m δ̇, N
                # Residuals of eqs. 13-18 (typos corrected, see the module docstring); δ,x1 = -gx.
                res0 = m1 * (b0 - e1 * (b2 * s1 + vt1 * vt1 * co1)) + c1 * vx1 + k1 * qx1 - force * gx
                res1 = m1 * (b1 + e1 * (b2 * co1 - vt1 * vt1 * s1)) + c1 * vy1 + k1 * qy1 - force * gy
                res2 = j1 * b2 - m1 * e1 * (b0 * s1 - b1 * co1) + ct1 * vt1 + force * r1 - torque
                res3 = m2 * (b3 - e2 * (b5 * s2 + vt2 * vt2 * co2)) + c2 * vx2 + k2 * qx2 + force * gx
                res4 = m2 * (b4 + e2 * (b5 * co2 - vt2 * vt2 * s2)) + c2 * vy2 + k2 * qy2 + force * gy
                res5 = j2 * b5 - m2 * e2 * (b3 * s2 - b4 * co2) + ct2 * vt2 + force * r2
                # Newton correction Δa = -J⁻¹ res with J = D + s g gᵀ.
                y0, y1_, y2_ = _solve_block(ia1, is1, bb1, cc1, res0, res1, res2)
                y3, y4, y5 = _solve_block(ia2, is2, bb2, cc2, res3, res4, res5)
                corr = sm_denom * (g0 * y0 + g1 * y1_ + g2 * y2_ + g3 * y3 + g4 * y4 + g5 * y5)
                d0, d1, d2 = corr * z0 - y0, corr * z1 - y1_, corr * z2 - y2_
                d3, d4, d5 = corr * z3 - y3, corr * z4 - y4, corr * z5 - y5
                b0, b1, b2, b3, b4, b5 = b0 + d0, b1 + d1, b2 + d2, b3 + d3, b4 + d4, b5 + d5
                # Size of the correction relative to the accelerations, translations and
                # rotations apart (floor 1 m/s² or 1 rad/s²).
                err_t = max(abs(d0), abs(d1), abs(d3), abs(d4))
                err_r = max(abs(d2), abs(d5))
                ref_t = max(abs(b0), abs(b1), abs(b3), abs(b4)) + 1.0
                ref_r = max(abs(b2), abs(b5)) + 1.0
                if not (math.isfinite(err_t) and math.isfinite(err_r)):
                    return NOT_FINITE
                if it == 1:
                    # Remaining error ≈ θ/(1-θ)·size, θ measured earlier: accept up to S_ACCEPT.
                    limit = st[S_ACCEPT] if check else tol
                    if err_t <= limit * ref_t and err_r <= limit * ref_r:
                        converged = True
                        break
                    last = max(err_t / ref_t, err_r / ref_r)
                else:
                    size = max(err_t / ref_t, err_r / ref_r)
                    rate = size / last
                    if rate < 1.0:
                        factor = rate / (1.0 - rate)
                        st[S_ACCEPT] = min(ACCEPT_CAP, tol / factor) if factor > 0.0 else ACCEPT_CAP
                        if factor * size <= tol:
                            converged = True
                            break
                    else:
                        st[S_ACCEPT] = 0.0
                    if size <= tol:
                        converged = True
                        break
                    last = size
            if not converged:
                return NOT_CONVERGED

            # Accept: translations directly, θ1 and θ2 as Kahan sums, u from the increments
            # (never from R1 θ1 + R2 θ2, which loses δ to cancellation once θ is large).
            dth1, dth2 = h2 + bdt2 * b2, h5 + bdt2 * b5
            st[0] = x1 + h0 + bdt2 * b0
            st[1] = y1 + h1 + bdt2 * b1
            st[3] = x2 + h3 + bdt2 * b3
            st[4] = y2 + h4 + bdt2 * b4
            yk = dth1 + st[S_TH1_LO]
            tk = t1 + yk
            st[S_TH1_LO] = yk - (tk - t1)
            st[2] = tk
            yk = dth2 + st[S_TH2_LO]
            tk = t2 + yk
            st[S_TH2_LO] = yk - (tk - t2)
            st[5] = tk
            st[S_U] = u0 + r1 * dth1 + r2 * dth2
            st[6], st[7], st[8] = w0 + gdt * b0, w1 + gdt * b1, w2 + gdt * b2
            st[9], st[10], st[11] = w3 + gdt * b3, w4 + gdt * b4, w5 + gdt * b5
            st[12], st[13], st[14], st[15], st[16], st[17] = b0, b1, b2, b3, b4, b5
            st[S_KM] = km
            if faulty:
                st[S_KE] = ke
            st[S_MP] = contact_ratio(ell, c[C_PATH], c[C_INV_PB])
            st[S_ITERS] += it
            st[S_STEPS] += 1
            if restart and left <= 0.0:
                restart = False  # the crossing fell on the step's end: the next step re-solves
    return OK


@inline_kernel
def write_sample(st, c, model, out, col, t):  # type: ignore[no-untyped-def]
    """Write the output channels of the current state into column ``col`` of ``out``."""
    out[OUT_T, col] = t
    for i in range(6):
        out[OUT_Q + i, col] = st[S_Q + i]
        out[OUT_V + i, col] = st[S_V + i]
    out[OUT_Q + 2, col] = st[2] + st[S_TH1_LO]
    out[OUT_Q + 5, col] = st[5] + st[S_TH2_LO]
    delta, gx, gy, cos_a, sin_a, ell = mesh_geometry(
        model, st[0], st[1], st[3], st[4], st[S_U], c[C_D], c[C_RB], c[C_COSA0], c[C_SINA0]
    )
    ddelta = (gx * (st[S_V + 3] - st[S_V]) + gy * (st[S_V + 4] - st[S_V + 1])
              + c[C_R1] * st[S_V + 2] + c[C_R2] * st[S_V + 5])
    km = st[S_KM]
    # Sensor point fixed to the pinion at radius r_s from its centre, at angle θ1.
    rs = c[C_RS]
    th = st[2] + st[S_TH1_LO]
    sn, cs = math.sin(th), math.cos(th)
    ax, ay, at, om = st[S_A], st[S_A + 1], st[S_A + 2], st[S_V + 2]
    out[OUT_ACC_X, col] = ax - rs * (at * sn + om * om * cs)
    out[OUT_ACC_Y, col] = ay + rs * (at * cs - om * om * sn)
    out[OUT_ACC_T, col] = -ax * sn + ay * cs + rs * at
    out[OUT_ACC_R, col] = ax * cs + ay * sn - rs * om * om
    out[OUT_ALPHA, col] = math.atan2(sin_a, cos_a)
    out[OUT_MP, col] = contact_ratio(ell, c[C_PATH], c[C_INV_PB])
    out[OUT_DELTA, col] = delta
    out[OUT_KM, col] = km
    if c[C_BACKLASH] != 0.0:
        force, state = contact_force(delta, ddelta, km, st[S_KE], c[C_CM], c[C_BL_WIDTH])
        out[OUT_FORCE, col] = force
        out[OUT_CONTACT, col] = state
    elif c[C_FAULT] != 0.0:
        out[OUT_FORCE, col] = km * delta - st[S_KE] + c[C_CM] * ddelta
        out[OUT_CONTACT, col] = DRIVE_FLANK
    else:
        out[OUT_FORCE, col] = km * delta + c[C_CM] * ddelta
        out[OUT_CONTACT, col] = DRIVE_FLANK


@kernel
def advance(st, c, model, torque, n_samples, decimation, out, first_index, sample_period):  # type: ignore[no-untyped-def]
    """Emit ``n_samples`` output samples, ``decimation`` Newmark steps apart.

    Sample k holds the state at time (first_index + k) · sample_period, taken before the steps
    that follow it, so consecutive calls give contiguous blocks. Returns (status, samples done).
    """
    dt = c[C_DT]
    for k in range(n_samples):
        write_sample(st, c, model, out, k, (first_index + k) * sample_period)
        status = newmark_steps(st, c, model, torque, dt, decimation)
        if status != OK:
            return status, k
    return OK, n_samples
