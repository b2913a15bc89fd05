"""What the figures measure on a run: wheel radii and radial accelerations, the centres'
approach, the contact zones, dominant frequencies, peak-to-peak and RMS fluctuations (SI
unless a name says otherwise)."""

from __future__ import annotations

import itertools
import math

import numpy as np

from gear_rig_sim.model.params import Parameters
from gear_rig_sim.model.reference import ReferenceModel
from gear_rig_sim.model.simulator import SampleBlock


def radius(block: SampleBlock, wheel: int) -> np.ndarray:
    """Radial displacement r = √(x² + y²) of the pinion (1) or gear (2) centre, m (section 4)."""
    return np.asarray(np.hypot(block.column(f"x{wheel}"), block.column(f"y{wheel}")))


def radial_acceleration(block: SampleBlock, params: Parameters, model: str, wheel: int) -> np.ndarray:
    """Acceleration of a wheel centre along its radial displacement, (x ẍ + y ÿ)/r, m/s².

    q̈ is solved from the equations of motion (eqs. 27-28) at each sample with the sample's
    mesh stiffness, through :class:`~gear_rig_sim.model.reference.ReferenceModel`; the paper's cases
    have no tooth fault, so the profile-error force k_e is zero.
    """
    ref = ReferenceModel(params, model)
    q, v = block.data[1:7], block.data[7:13]
    k_mesh = block.column("mesh_stiffness")
    torque = params.load.drive_torque
    zero = np.zeros(6)
    acc = np.empty((6, len(block)))
    for i in range(len(block)):
        rhs = -ref.residual(q[:, i], v[:, i], zero, (float(k_mesh[i]), 0.0), torque)
        acc[:, i] = np.linalg.solve(ref.mass_matrix(q[:, i]), rhs)
    ix, iy = 3 * (wheel - 1), 3 * (wheel - 1) + 1
    r = np.hypot(q[ix], q[iy])
    with np.errstate(invalid="ignore", divide="ignore"):
        a_r = (q[ix] * acc[ix] + q[iy] * acc[iy]) / r
    return np.where(r > 0.0, a_r, 0.0)


def center_approach(block: SampleBlock, params: Parameters) -> np.ndarray:
    """d - d' (m): how far the centres have come together (eq. 2); eq. 3 fails at d - (R1+R2)."""
    d = params.mesh.center_distance
    gap = np.hypot(block.column("x2") - block.column("x1") + d, block.column("y2") - block.column("y1"))
    return np.asarray(d - gap)


def contact_zones(block: SampleBlock, teeth: int, mask: np.ndarray) -> tuple[float, float, float]:
    """Mean T1, T2 and T_m (s) of the whole mesh cycles inside ``mask`` (Fig. 7).

    The mesh phase is N1 θ1 / 2π (cycle n starts at phase n); two pairs carry the load until
    the phase reaches n + m_p - 1 (Fig. 4), with m_p the sample's contact ratio (eq. 6). The
    crossing times are interpolated linearly between samples: T1 = (m_p - 1) T_m and
    T2 = (2 - m_p) T_m as the model runs them.
    """
    t = block.t[mask]
    phase = teeth * block.column("theta1")[mask] / (2.0 * math.pi)
    width = block.column("contact_ratio")[mask] - 1.0
    starts = _crossings(t, phase - np.floor(phase[0]), np.arange(1.0, np.floor(phase[-1] - phase[0]) + 1.0))
    changes = _crossings(t, phase - np.floor(phase[0]) - width, np.arange(0.0, np.floor(phase[-1] - phase[0]) + 1.0))
    t1, t2 = [], []
    for a, b in itertools.pairwise(starts):
        inside = changes[(changes > a) & (changes < b)]
        if len(inside) == 1:
            t1.append(inside[0] - a)
            t2.append(b - inside[0])
    return float(np.mean(t1)), float(np.mean(t2)), float(np.mean(np.diff(starts)))


def _crossings(t: np.ndarray, f: np.ndarray, levels: np.ndarray) -> np.ndarray:
    """Times at which the increasing function ``f`` sampled at ``t`` reaches each level."""
    idx = np.searchsorted(f, levels)
    ok = (idx > 0) & (idx < len(f))
    idx, lev = idx[ok], levels[ok]
    frac = (lev - f[idx - 1]) / (f[idx] - f[idx - 1])
    return np.asarray(t[idx - 1] + frac * (t[idx] - t[idx - 1]))


def dominant_frequency(x: np.ndarray, sample_period: float, low: float = 0.0, high: float = math.inf) -> float:
    """Frequency (Hz) of the largest spectral peak of ``x`` (mean removed) between low and high Hz."""
    n = len(x)
    spectrum = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(n), 8 * n))
    freq = np.fft.rfftfreq(8 * n, sample_period)
    band = (freq >= low) & (freq <= high)
    return float(freq[band][np.argmax(spectrum[band])])


def peak_to_peak(x: np.ndarray) -> float:
    return float(np.max(x) - np.min(x))


def rms_fluctuation(x: np.ndarray) -> float:
    """RMS of x about its mean."""
    return float(np.std(x))


__all__ = [
    "center_approach", "contact_zones", "dominant_frequency", "peak_to_peak", "radial_acceleration", "radius",
    "rms_fluctuation",
]
