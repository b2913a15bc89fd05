"""Time-varying mesh stiffness: the square wave of the paper's Fig. 4.

Within each mesh cycle two tooth pairs carry the load (k_u) for the first (m_p - 1) of the
cycle and one pair (k_l) for the rest (section 2: two-pair zone from (n-1)T_m to
(m_p+n-2)T_m). The mesh phase follows the pinion's rotation, N1 θ1 / 2π, which equals the
paper's t/T_m (eq. 7) at constant speed and stays right when the speed varies.

The stiffness is a prescribed, parametric function of the phase: like the paper (k_m(t) in
eq. 9) the equations of motion carry no ∂k_m/∂θ1 term.

The integrator splits a time step at a change of contact (:func:`crossing_fraction`, refined
against the moving two-pair boundary), so each part sees one value of the square wave.
"""

from __future__ import annotations

import math

import numpy as np

from gear_rig_sim.model._jit import inline_kernel

TWO_PI = 2.0 * math.pi


@inline_kernel
def mesh_phase(theta1_hi, theta1_lo, cycles_per_rad):  # type: ignore[no-untyped-def]
    """Fractional position in the mesh cycle, in [0, 1), of a pinion rotation θ1 = hi + lo (rad).

    ``cycles_per_rad`` is N1 / 2π.
    """
    scale = cycles_per_rad
    p = theta1_hi * scale
    p -= np.floor(p)
    p += theta1_lo * scale
    return p - np.floor(p)


@inline_kernel
def mesh_cycle(theta1_hi, theta1_lo, cycles_per_rad):  # type: ignore[no-untyped-def]
    """(n, phase): the index n = ⌊N1 θ1 / 2π⌋ of the mesh cycle (a whole float) and the phase
    in it, in [0, 1), of θ1 = hi + lo (rad); the phase equals :func:`mesh_phase`'s."""
    scale = cycles_per_rad
    p = theta1_hi * scale
    n = np.floor(p)
    p -= n
    p += theta1_lo * scale
    whole = np.floor(p)
    return n + whole, p - whole


@inline_kernel
def mesh_stiffness(phase, m_p, k_one, k_two):  # type: ignore[no-untyped-def]
    """Square-wave mesh stiffness (N/m) at a mesh phase in [0, 1) for contact ratio m_p.

    m_p ≥ 2 keeps two pairs in contact all the time and m_p ≤ 1 one pair (Fig. 4 has
    1 < m_p < 2; the limits are clamped rather than extrapolated).
    """
    if phase < m_p - 1.0:
        return k_two
    return k_one


@inline_kernel
def phase_at(phase0, dphase):  # type: ignore[no-untyped-def]
    """The phase (in [0, 1)) reached from ``phase0`` after ``dphase`` cycles."""
    p = phase0 + dphase
    return p - np.floor(p)


@inline_kernel
def crossing_fraction(phase0, dphase, width0, width1):  # type: ignore[no-untyped-def]
    """Fraction of a step before its first change of contact, as the linear estimate of
    :func:`gear_rig_sim.model.dynamics` refines it; 1.0 when the step crosses none.

    The phase moves from ``phase0`` by ``dphase`` cycles. The changes of contact are at the
    cycle start (one pair → two pairs, fixed) and at the two-pair width m_p - 1 into the cycle
    (two pairs → one), which moves with the centre distance (eq. 6): from ``width0`` at the
    step's start to ``width1`` at its end, taken as linear in between. With the width outside
    (0, 1) there are no changes.

    Returns:
        (fraction, moving): the fraction, and whether the change is the moving one.
    """
    if dphase == 0.0 or not (0.0 < width0 < 1.0 and 0.0 < width1 < 1.0):
        return 1.0, False
    g0 = phase0 - width0  # < 0: in the two-pair zone
    g1 = phase0 + dphase - width1
    if dphase > 0.0:
        if g0 < 0.0:
            return (-g0 / (g1 - g0), True) if g1 >= 0.0 else (1.0, False)
        return min((1.0 - phase0) / dphase, 1.0), False
    if g0 > 0.0:
        return (g0 / (g0 - g1), True) if g1 <= 0.0 else (1.0, False)
    return min(phase0 / -dphase, 1.0), False
