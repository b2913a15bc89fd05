"""The verdicts on the paper's six conclusions, from the numbers the figures measure."""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass

from gear_rig_sim.paper.cases import BEARING_STIFFNESSES, DAMPING_CASES, MESH_CASES, Numbers, bearing_name


@dataclass(frozen=True)
class Verdict:
    """One of the paper's six conclusions (section 5) checked against the measured numbers."""

    number: int
    claim: str
    holds: bool
    evidence: str


def _kbs(numbers: Numbers, name: str) -> list[float]:
    return [numbers[f"{name.split('.')[0]}.{bearing_name(kb)}.{name.split('.', 1)[1]}"] for kb in BEARING_STIFFNESSES]


def _spread(values: Iterable[float]) -> float:
    """(max - min) / max of positive values: their relative spread."""
    v = list(values)
    return (max(v) - min(v)) / max(v)


def _trend(values: Iterable[float]) -> str:
    """``rises``, ``falls`` or ``is not monotonic``: how ``values`` go in order."""
    values = list(values)
    return "rises" if _increasing(values) else "falls" if _decreasing(values) else "is not monotonic"


def _increasing(values: Iterable[float]) -> bool:
    v = list(values)
    return all(a < b for a, b in itertools.pairwise(v))


def _decreasing(values: Iterable[float]) -> bool:
    v = list(values)
    return all(a > b for a, b in itertools.pairwise(v))


def conclusions(n: Numbers) -> list[Verdict]:
    """The paper's conclusions 1-6, each with the orderings that decide it."""
    c = {case: n[f"fig10.case{case}.r1_mean_mm"] for case in DAMPING_CASES}
    amp = {case: n[f"fig10.case{case}.r1_max_mm"] for case in DAMPING_CASES}
    alpha, ratio = _kbs(n, "fig13.alpha_deg"), _kbs(n, "fig13.contact_ratio")
    r1max, freq = _kbs(n, "fig11.r1_max_mm"), _kbs(n, "fig11.radial_hz")
    dmean, r1mean = _kbs(n, "fig12.delta_mean_um"), _kbs(n, "fig11.r1_mean_mm")
    m_delta = [n[f"fig15.case{k}.delta_mean_um"] for k in MESH_CASES]
    m_ring = [n[f"fig15.case{k}.delta_ringing_hz"] for k in MESH_CASES]
    m_r1 = [n[f"fig14.case{k}.r1_mean_mm"] for k in MESH_CASES]
    m_ripple = [n[f"fig14.case{k}.r1_pp_steady_um"] for k in MESH_CASES]
    tm_new, tm_prev = n["fig7.new.Tm_ms"], n["fig7.previous.Tm_ms"]
    mp_new, mp_prev = n["fig7.new.contact_ratio"], n["fig7.previous.contact_ratio"]
    return [
        Verdict(1, "the new model has a time-dependent pressure angle and contact ratio, hence a different response",
                n["fig13.kb_1e6.alpha_range_deg"] > 0.0 and abs(mp_new - mp_prev) > 0.05,
                f"m_p {mp_new:.3f} (new) vs {mp_prev:.3f} (previous); T1 {n['fig7.new.T1_ms']:.3f} vs "
                f"{n['fig7.previous.T1_ms']:.3f} ms; T_m {tm_new:.4f} vs {tm_prev:.4f} ms; pinion radial "
                f"acceleration RMS {n['fig9.new.ar1_rms']:.0f} vs {n['fig9.previous.ar1_rms']:.0f} m/s² "
                "(whether it is more accurate needs measurements, not a model)"),
        Verdict(2, "mesh damping has little effect on the radial displacement",
                all(abs(c[k] - c[1]) < 0.01 * c[1] and abs(amp[k] - amp[1]) < 0.01 * amp[1] for k in (3, 5)),
                f"r1 steady {c[1]:.4f} (case 1, mesh damping ratio 0.05 %) vs {c[3]:.4f} (case 3, none) vs "
                f"{c[5]:.4f} mm (ζ = 5 %); peak {amp[1]:.4f} vs {amp[3]:.4f} vs {amp[5]:.4f} mm"),
        Verdict(3, "torsional damping affects the radial response more than radial damping",
                abs(c[4] - c[1]) > abs(c[2] - c[1]) and abs(amp[4] - amp[1]) > abs(amp[2] - amp[1]),
                f"steady r1 change: {c[4] - c[1]:+.4f} mm without torsional damping, {c[2] - c[1]:+.4f} mm "
                f"without radial damping; peak change {amp[4] - amp[1]:+.4f} vs {amp[2] - amp[1]:+.4f} mm"),
        Verdict(4, "bearing stiffness strongly affects the radial vibration amplitude and period, "
                   "little the mesh deformation",
                _decreasing(r1max) and _increasing(freq) and _spread(dmean) < 0.25 * _spread(r1mean),
                f"r1 peak {' > '.join(f'{v:.3f}' for v in r1max)} mm and radial frequency "
                f"{' < '.join(f'{v:.0f}' for v in freq)} Hz for k_b = 1e6, 5e6, 1e7 N/m; mean δ "
                f"{', '.join(f'{v:.3f}' for v in dmean)} µm (spread {100 * _spread(dmean):.0f} % against "
                f"{100 * _spread(r1mean):.0f} % for the mean r1)"),
        Verdict(5, "stiffer meshes give smaller, faster mesh deformation vibration; little effect on radial vibration",
                _decreasing(m_delta) and _increasing(m_ring) and (max(m_r1) - min(m_r1)) < 0.02 * max(m_r1),
                f"mean δ {' > '.join(f'{v:.2f}' for v in m_delta)} µm, ringing "
                f"{' < '.join(f'{v / 1e3:.1f}' for v in m_ring)} kHz, r1 steady "
                f"{', '.join(f'{v:.4f}' for v in m_r1)} mm (its mesh-frequency ripple "
                f"{', '.join(f'{v:.2f}' for v in m_ripple)} µm peak to peak) for cases 1-3"),
        Verdict(6, "the pressure angle decreases and the contact ratio increases as the bearing stiffness increases",
                _decreasing(alpha) and _increasing(ratio),
                f"α {', '.join(f'{v:.3f}' for v in alpha)}° and m_p {', '.join(f'{v:.4f}' for v in ratio)} "
                f"for k_b = 1e6, 5e6, 1e7 N/m: α {_trend(alpha)} and m_p {_trend(ratio)} with stiffness"),
    ]


__all__ = ["Verdict", "conclusions"]
