"""Mesh geometry: centre distance, pressure and position angles, contact ratio, and the mesh
deformation δ with its gradient ∂δ/∂q (paper eqs. 2-6, 19-26 and 29-30).

Coordinates q = (x1, y1, θ1, x2, y2, θ2): the pinion centre is displaced by (x1, y1) from the
origin, the gear centre by (x2, y2) from (d, 0); θ is the total rotation (rad), the pinion
driven positive. The rotational part of δ, ``u = R1 θ1 + R2 θ2`` (m), is carried by the
integrator as a state of its own so that δ stays exact after any number of revolutions.

Sign of the translational part (``mesh.sign_convention``): the paper's eq. 5, δ = (x2-x1)
sin(α-ψ) + (y2-y1) cos(α-ψ) + u, decreases as the pinion moves toward the gear, so its mesh
force -F ∂δ/∂x1 pulls the centres together: under load d' < d and the pressure angle falls
(section 4: 18.38° at k_b = 1e6 N/m). A contact force on involute teeth pushes the wheels
apart, so the ``physical`` convention (the default) negates the translational part of δ and of
its gradient: δ = -[(x2-x1) sin(α-ψ) + (y2-y1) cos(α-ψ)] + u, and under load d' > d, the
pressure angle rises. ``paper`` keeps eq. 5 as printed. The torsional model has no translation.

No inverse trigonometry in the hot path: cos α = (R1+R2)/d', sin α = √(d'²-(R1+R2)²)/d',
cos ψ = (x2-x1+d)/d', sin ψ = (y2-y1)/d'.

Backlash from the centre distance (:func:`backlash_geometry`, docs/faults.md). With the
operating pitch radii r_i' = R_i/cos α', a tooth's thickness on its operating pitch circle is
s_i' = 2 r_i' (s_i/(2 r_i) + inv α0 - inv α'), inv α = tan α - α (r_i, s_i on the circle of
α0); the circumferential backlash there is p' - s1' - s2', p' = p_b/cos α', and along the line
of action (times cos α')

    j(d') = p_b - cos α0 (s1 + s2) + 2 (R1 + R2) inv α' = b0 + 2 (R1 + R2) (inv α' - inv α0),

b0 the backlash at the nominal d; dj/dd' = 2 sin α' (d inv α'/dd' = sin α'/(R1+R2)). The
exact involute approaches of the two flank pairs (each along its own line of action, the
drive flanks' and its mirror about the line of centres, the other common internal tangent of
the base circles) add up to -j(d'). So the back flanks' approach is g = -δ - j(d') with δ of
eq. 5 (which agrees with the involute approach to first order): the back flanks touch at
δ = -j(d'), and ∂g/∂q = -∂δ/∂q - 2 sin α' ∂d'/∂q is, to the order of eq. 5, the mirrored line
of action (exactly so in the nominal configuration): the back-flank force pushes the wheels
apart along it. The ``paper`` sign negates the translational part of g too (the back flanks'
translational coupling of eq. 5's sign): there the backlash is b0 - 2 (R1+R2) (inv α' - inv
α0). Where the centres are too close for any play (b < 0) b is 0. The previous and torsional
models hold α' = α0: the backlash is b0 and the back flank acts along the drive flank's line
(their geometry has no d').
"""

from __future__ import annotations

import math

from gear_rig_sim.model._jit import inline_kernel

#: Model codes used by the kernels.
NEW, PREVIOUS, TORSIONAL = 0, 1, 2
MODEL_CODES = {"new": NEW, "previous": PREVIOUS, "torsional": TORSIONAL}

#: ``mesh.sign_convention`` → the ``sign`` of :func:`mesh_geometry`.
SIGNS = {"physical": -1.0, "paper": 1.0}


@inline_kernel
def mesh_geometry(model, x1, y1, x2, y2, u, d, rb, cos_a0, sin_a0, sign):  # type: ignore[no-untyped-def]
    """Mesh deformation and its translational gradient for one configuration.

    Args:
        model: NEW, PREVIOUS or TORSIONAL.
        x1, y1, x2, y2: centre displacements, m.
        u: rotational part of δ, R1 θ1 + R2 θ2, m.
        d: nominal centre distance, m. rb: R1 + R2, m.
        cos_a0, sin_a0: the nominal pressure angle (eq. 29).
        sign: +1 for the paper's eq. 5, -1 for the physical convention (see the module docstring).

    Returns:
        (δ, gx, gy, cos α, sin α, ℓ): δ in m; gx = ∂δ/∂x2 = -∂δ/∂x1 and gy = ∂δ/∂y2 = -∂δ/∂y1
        (∂δ/∂θ1 = R1, ∂δ/∂θ2 = R2, eq. 23); the pressure angle α; ℓ = d' sin α, the length of
        the line of action between the base circles (m). ℓ is NaN when d' ≤ R1 + R2.
    """
    if model == TORSIONAL:
        # eqs. 37-38: δ = R1 θ1 + R2 θ2, no translation.
        return u, 0.0, 0.0, cos_a0, sin_a0, d * sin_a0
    if model == PREVIOUS:
        # eqs. 29-30: α constant, ψ = 0.
        delta = sign * ((x2 - x1) * sin_a0 + (y2 - y1) * cos_a0) + u
        return delta, sign * sin_a0, sign * cos_a0, cos_a0, sin_a0, d * sin_a0
    cx = x2 - x1 + d
    cy = y2 - y1
    dd2 = cx * cx + cy * cy  # d'², eq. 2
    ll2 = dd2 - rb * rb
    if not ll2 > 0.0:
        nan = math.nan
        return nan, nan, nan, nan, nan, nan
    ell = math.sqrt(ll2)
    inv_dd = 1.0 / math.sqrt(dd2)
    cos_a = rb * inv_dd  # eq. 3
    sin_a = ell * inv_dd
    cos_p = cx * inv_dd  # eq. 4
    sin_p = cy * inv_dd
    sin_phi = sin_a * cos_p - cos_a * sin_p  # sin(α - ψ)
    cos_phi = cos_a * cos_p + sin_a * sin_p  # cos(α - ψ)
    delta = sign * ((x2 - x1) * sin_phi + (y2 - y1) * cos_phi) + u  # eq. 5 (sign: the convention)
    # eqs. 21-22 with 24-26 (eq. 24-25 printed without the bracket around d'² - (R1+R2)²):
    # since (x2-x1+d) sin φ + (y2-y1) cos φ = ℓ, δ = ℓ - d sin φ + u, whence
    # ∂δ/∂x2 = cx/ℓ - d cos φ (rb cx/ℓ + cy)/d'² and ∂δ/∂y2 = cy/ℓ - d cos φ (rb cy/ℓ - cx)/d'².
    inv_ell = 1.0 / ell
    k = d * cos_phi * inv_dd * inv_dd
    gx = sign * (cx * inv_ell - k * (rb * cx * inv_ell + cy))
    gy = sign * (cy * inv_ell - k * (rb * cy * inv_ell - cx))
    return delta, gx, gy, cos_a, sin_a, ell


@inline_kernel
def backlash_geometry(model, x1, y1, x2, y2, d, rb, cos_a, sin_a, ell, involute0, width, sign, gx, gy):  # type: ignore[no-untyped-def]
    """The backlash at the present centre distance and the back flank's gradient.

    Args:
        model, x1, y1, x2, y2, d, rb, sign: as for :func:`mesh_geometry`.
        cos_a, sin_a, ell: the pressure angle α' and ℓ of :func:`mesh_geometry` here.
        involute0: inv α0 = tan α0 - α0 of the nominal pressure angle (eq. 29).
        width: the backlash b0 at the nominal centre distance d, m.
        gx, gy: ∂δ/∂x2 and ∂δ/∂y2 of :func:`mesh_geometry` here.

    Returns:
        (b, bx, by): the backlash b = b0 - sign · 2 (R1+R2) (inv α' - inv α0) (m; the
        physical sign: j(d') of the module docstring), and the back flank's gradient G =
        ∂(-g)/∂q = ∂δ/∂q + ∂b/∂q in the form of δ's, (-bx, -by, R1, bx, by, R2); the back
        flanks touch at δ = -b, their approach is -(δ + b) and their force acts along G.
        Where the formula gives b < 0 (centres too close for any play: both flanks would be
        compressed at once, which one mesh force cannot represent) b is 0 and G = ∂δ/∂q, so
        the force stays continuous where the contact passes from one flank to the other.
    """
    if model != NEW:
        return width, gx, gy
    growth = 2.0 * (ell - rb * (math.atan2(sin_a, cos_a) + involute0))  # 2 (R1+R2)(inv α' - inv α0), tan α' = ℓ/rb
    backlash = width - sign * growth
    if backlash < 0.0:
        return 0.0, gx, gy
    slope = 2.0 * sin_a * cos_a / rb  # dj/dd' / d' = 2 sin α' / d', d' = rb/cos α'
    return backlash, gx - sign * slope * (x2 - x1 + d), gy - sign * slope * (y2 - y1)


def involute(alpha: float) -> float:
    """inv α = tan α - α."""
    return math.tan(alpha) - alpha


@inline_kernel
def contact_ratio(ell, path_addenda, inv_base_pitch):  # type: ignore[no-untyped-def]
    """Contact ratio m_p of eq. 6: (√(A1²-R1²) + √(A2²-R2²) - ℓ) / p_b.

    ``path_addenda`` is √(A1²-R1²) + √(A2²-R2²) (m), ``inv_base_pitch`` is 1/p_b (1/m);
    ℓ = d' sin α with the current centre distance and pressure angle (new model) or d sin α0
    (previous and torsional models).
    """
    return (path_addenda - ell) * inv_base_pitch


def path_of_addenda(a1: float, r1: float, a2: float, r2: float) -> float:
    """√(A1²-R1²) + √(A2²-R2²), m: the first two terms of eq. 6."""
    return math.sqrt(a1 * a1 - r1 * r1) + math.sqrt(a2 * a2 - r2 * r2)
