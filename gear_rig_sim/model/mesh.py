"""Time-varying mesh stiffness: the square wave of the paper's Fig. 4.

Within each mesh cycle two tooth pairs carry the load (k_u) for the first (m_p - 1) of the
cycle and one pair (k_l) for the rest (section 2: two-pair zone from (n-1)T_m to
(m_p+n-2)T_m). The mesh phase follows the pinion's rotation, N1 θ1 / 2π, which equals the
paper's t/T_m (eq. 7) at constant speed and stays right when the speed varies.

The stiffness is a prescribed, parametric function of the phase: like the paper (k_m(t) in
eq. 9) the equations of motion carry no ∂k_m/∂θ1 term.

The integrator splits a time step at a change of contact (:func:`crossing_fraction`), so each
part sees one value of the square wave.
"""

from __future__ import annotations

import math

from gear_rig_sim.model._jit import inline_kernel

TWO_PI = 2.0 * math.pi


@inline_kernel
def mesh_phase(theta1_hi, theta1_lo, cycles_per_rad):  # type: ignore[no-untyped-def]
    """Fractional position in the mesh cycle, in [0, 1), of a pinion rotation θ1 = hi + lo (rad).

    ``cycles_per_rad`` is N1 / 2π.
    """
    scale = cycles_per_rad
    p = theta1_hi * scale
    p -= math.floor(p)
    p += theta1_lo * scale
    return p - math.floor(p)


@inline_kernel
def mesh_cycle(theta1_hi, theta1_lo, cycles_per_rad):  # type: ignore[no-untyped-def]
    """(n, phase): the index n = ⌊N1 θ1 / 2π⌋ of the mesh cycle (a whole float) and the phase
    in it, in [0, 1), of θ1 = hi + lo (rad); the phase equals :func:`mesh_phase`'s."""
    scale = cycles_per_rad
    p = theta1_hi * scale
    n = math.floor(p)
    p -= n
    p += theta1_lo * scale
    whole = math.floor(p)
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
    return p - math.floor(p)


@inline_kernel
def crossing_fraction(phase0, dphase, m_p):  # type: ignore[no-untyped-def]
    """Fraction of a step, moving the phase from ``phase0`` by ``dphase`` cycles, before the next
    change of contact; 1.0 when the step crosses none.

    The changes of contact are at the cycle start (one pair → two pairs) and at m_p - 1 into
    the cycle (two pairs → one); with m_p ≤ 1 or m_p ≥ 2 there are none.
    """
    width = m_p - 1.0
    if dphase == 0.0 or width <= 0.0 or width >= 1.0:
        return 1.0
    if dphase > 0.0:
        boundary = width if phase0 < width else 1.0
        frac = (boundary - phase0) / dphase
    else:
        boundary = width if phase0 > width else 0.0
        frac = (phase0 - boundary) / -dphase
    return min(frac, 1.0)
