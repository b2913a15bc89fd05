"""The paper's Figs. 5-15 and the convergence check: every figure group is one function
``figure_*(runs, out)`` that simulates what it needs through the shared
:class:`~gear_rig_sim.paper.cases.RunCache`, measures the numbers the paper states or implies,
draws the PNG when ``out`` is a folder (matplotlib only then, Agg backend) and returns the
numbers as a flat ``{name: value}`` dict (SI unless the name says otherwise: ``_deg``, ``_ms``,
``_mm``, ``_um``, ``_hz``, ``_rpm``)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gear_rig_sim.model.params import Parameters
from gear_rig_sim.model.physics_checks import nominal_contact_ratio
from gear_rig_sim.model.simulator import SampleBlock
from gear_rig_sim.model.steady_state import steady_speed
from gear_rig_sim.paper.cases import (
    BEARING_STIFFNESSES,
    DAMPING_CASES,
    MESH_CASES,
    TRANSIENT,
    UMEZAWA_DAMPING,
    UMEZAWA_RPM,
    Numbers,
    Overrides,
    RunCache,
    bearing_name,
    bearing_overrides,
)
from gear_rig_sim.paper.measures import (
    center_approach,
    contact_zones,
    dominant_frequency,
    peak_to_peak,
    radial_acceleration,
    radius,
    rms_fluctuation,
)
from gear_rig_sim.plotting import pyplot, save


def _ms(block: SampleBlock, mask: np.ndarray | None = None) -> np.ndarray:
    return 1e3 * (block.t if mask is None else block.t[mask])


def _stacked(panels: Sequence[tuple[str, np.ndarray, np.ndarray]], ylabel: str, title: str,
             height: float, sharey: bool = False) -> Any:
    """One trace per panel, stacked on a shared time axis: (panel title, time in ms, values)."""
    fig, axes = pyplot().subplots(len(panels), 1, figsize=(7, height), sharex=True, sharey=sharey)
    for ax, (name, t_ms, values) in zip(axes, panels):
        ax.plot(t_ms, values, lw=0.5)
        ax.set_title(name, fontsize=9)
        ax.set_ylabel(ylabel)
    axes[-1].set_xlabel("time (ms)")
    fig.suptitle(title, fontsize=10)
    return fig


def umezawa_torque(params: Parameters) -> float:
    """Drive torque (N m) whose steady speed is 1700 rev/min: M = ω (ct1 + ct2 (R1/R2)²)."""
    torque = params.load.drive_torque
    return UMEZAWA_RPM * 2.0 * math.pi / 60.0 * torque / steady_speed(params, torque)


def figure_5(runs: RunCache, out: Path | None) -> Numbers:
    """Fig. 5: tangential acceleration of the point 7 cm from the pinion centre, torsional model
    (eqs. 37-38) and new model at k_b = 1e7 and 1e6 N/m, Umezawa's speed and damping."""
    torque = umezawa_torque(runs.params())
    common = (*UMEZAWA_DAMPING, ("load.drive_torque", torque))
    cases = {"torsional": ("torsional", common), "new_kb_1e7": ("new", (*common, *bearing_overrides(1e7))),
             "new_kb_1e6": ("new", (*common, *bearing_overrides(1e6)))}
    numbers: Numbers = {"fig5.torque_nm": torque}
    blocks = {}
    for name, (model, over) in cases.items():
        block = blocks[name] = runs.get(model, over)
        mask = runs.steady(block)
        numbers[f"fig5.{name}.speed_rpm"] = float(block.column("dtheta1")[mask].mean() * 60.0 / (2.0 * math.pi))
        numbers[f"fig5.{name}.accel_t_rms"] = rms_fluctuation(block.column("accel_t")[mask])
    if out is not None:
        titles = ("(a) torsional model (Umezawa et al., eqs. 37-38)", "(b) new model, $k_b = 10^7$ N/m",
                  "(c) new model, $k_b = 10^6$ N/m")
        last = [(title, block, block.t >= block.t[-1] - 0.01) for title, block in zip(titles, blocks.values())]
        fig = _stacked([(title, _ms(block, m), block.column("accel_t")[m]) for title, block, m in last],
                       "tangential acc. (m/s$^2$)",
                       f"Fig. 5: acceleration 7 cm from the pinion centre, {UMEZAWA_RPM:.0f} rev/min", 7)
        save(fig, out, "fig05_acceleration.png")
    return numbers


def figures_6_7(runs: RunCache, out: Path | None) -> Numbers:
    """Figs. 6-7: mesh deformation of the new and previous models; T1, T2 and T_m measured."""
    p = runs.params()
    numbers: Numbers = {}
    blocks = {model: runs.get(model) for model in ("new", "previous")}
    for model, block in blocks.items():
        mask = runs.steady(block)
        t1, t2, tm = contact_zones(block, p.pinion.teeth, mask)
        numbers[f"fig7.{model}.T1_ms"] = 1e3 * t1
        numbers[f"fig7.{model}.T2_ms"] = 1e3 * t2
        numbers[f"fig7.{model}.Tm_ms"] = 1e3 * tm
        numbers[f"fig7.{model}.contact_ratio"] = float(block.column("contact_ratio")[mask].mean())
        numbers[f"fig6.{model}.delta_mean_um"] = 1e6 * float(block.column("mesh_deformation")[mask].mean())
        numbers[f"fig6.{model}.delta_pp_um"] = 1e6 * peak_to_peak(block.column("mesh_deformation")[mask])
    if out is not None:
        plt = pyplot()
        fig = _stacked([(f"({tag}) {model} model", _ms(block), 1e6 * block.column("mesh_deformation"))
                        for (model, block), tag in zip(blocks.items(), "ab")],
                       r"mesh deformation $\delta$ ($\mu$m)", "Fig. 6: gear mesh deformation", 5)
        save(fig, out, "fig06_mesh_deformation.png")

        fig, axes = plt.subplots(2, 1, figsize=(7, 5))
        for ax, (model, block), tag in zip(axes, blocks.items(), "ab"):
            t_end = block.t[-1]
            tm = numbers[f"fig7.{model}.Tm_ms"] * 1e-3
            mask = block.t >= t_end - 3.0 * tm
            k = block.column("mesh_stiffness")[mask]
            ax.plot(_ms(block, mask), 1e6 * block.column("mesh_deformation")[mask], lw=0.9)
            two = k > 0.5 * (p.mesh.stiffness_one_pair + p.mesh.stiffness_two_pair)
            ax.fill_between(_ms(block, mask), 0, 1, where=two, transform=ax.get_xaxis_transform(),
                            color="tab:orange", alpha=0.15, step="mid", label="two pairs in contact ($k_u$)")
            t1, t2 = numbers[f"fig7.{model}.T1_ms"], numbers[f"fig7.{model}.T2_ms"]
            ax.set_title(f"({tag}) {model} model: $T_1$ = {t1:.3f} ms, $T_2$ = {t2:.3f} ms, "
                         f"$m_p$ = {numbers[f'fig7.{model}.contact_ratio']:.3f}", fontsize=9)
            ax.set_ylabel(r"$\delta$ ($\mu$m)")
            ax.set_xlabel("time (ms)")
            ax.legend(loc="upper right", fontsize=8)
        fig.suptitle("Fig. 7: magnified mesh deformation; $T_1 = (m_p-1)T_m$, $T_2 = (2-m_p)T_m$", fontsize=10)
        save(fig, out, "fig07_mesh_deformation_zoom.png")
    return numbers


def figures_8_9(runs: RunCache, out: Path | None) -> Numbers:
    """Figs. 8-9: Δr1, Δr2 (new minus previous) and the centres' radial accelerations."""
    p = runs.params()
    new, prev = runs.get("new"), runs.get("previous")
    numbers: Numbers = {}
    dr = {w: radius(new, w) - radius(prev, w) for w in (1, 2)}
    acc = {(m, w): radial_acceleration(b, p, m, w) for m, b in (("new", new), ("previous", prev)) for w in (1, 2)}
    for w in (1, 2):
        numbers[f"fig8.dr{w}_max_um"] = 1e6 * float(np.max(np.abs(dr[w])))
        numbers[f"fig8.dr{w}_rms_um"] = 1e6 * float(np.sqrt(np.mean(dr[w] ** 2)))
        for m in ("new", "previous"):
            numbers[f"fig9.{m}.ar{w}_rms"] = rms_fluctuation(acc[(m, w)][runs.steady(new)])
    if out is not None:
        plt = pyplot()
        fig = _stacked([(r"(a) pinion, $\Delta r_1$", _ms(new), 1e6 * dr[1]),
                        (r"(b) gear, $\Delta r_2$", _ms(new), 1e6 * dr[2])],
                       r"$\Delta r$ ($\mu$m)", "Fig. 8: radial displacement difference, new minus previous model", 5)
        save(fig, out, "fig08_radial_difference.png")

        fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True, sharey=True)
        for ax, m, tag in zip(axes, ("new", "previous"), "ab"):
            for w in (1, 2):
                ax.plot(_ms(new), acc[(m, w)], lw=0.5, label=f"$a_{{r{w}}}$ ({'pinion' if w == 1 else 'gear'})")
            ax.set_title(f"({tag}) {m} model", fontsize=9)
            ax.set_ylabel("radial acc. (m/s$^2$)")
            ax.legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("time (ms)")
        fig.suptitle("Fig. 9: radial accelerations of the centres", fontsize=10)
        save(fig, out, "fig09_radial_acceleration.png")
    return numbers


def _damping(case: int) -> Overrides:
    c1, c2, cm, ct = DAMPING_CASES[case]
    return (("pinion.radial_damping", c1), ("gear.radial_damping", c2), ("mesh.damping", cm),
            ("pinion.torsional_damping", ct), ("gear.torsional_damping", ct))


def figure_10(runs: RunCache, out: Path | None) -> Numbers:
    """Fig. 10: pinion radial displacement for the four damping cases."""
    numbers: Numbers = {}
    blocks = {case: runs.get("new", _damping(case)) for case in DAMPING_CASES}
    for case, block in blocks.items():
        r1 = radius(block, 1)
        mask = runs.steady(block)
        numbers[f"fig10.case{case}.r1_mean_mm"] = 1e3 * float(r1[mask].mean())
        numbers[f"fig10.case{case}.r1_max_mm"] = 1e3 * float(r1.max())
        numbers[f"fig10.case{case}.r1_pp_steady_um"] = 1e6 * peak_to_peak(r1[mask])
        numbers[f"fig10.case{case}.speed_end"] = float(block.column("dtheta1")[-1])
        numbers[f"fig10.case{case}.approach_max_mm"] = 1e3 * float(np.max(center_approach(block, runs.params())))
    p = runs.params()
    end_speed = numbers["fig10.case4.speed_end"]
    numbers["fig10.case4.mesh_cycles_per_step_end"] = end_speed * p.pinion.teeth * runs.settings.dt / (2.0 * math.pi)
    if out is not None:
        plt = pyplot()
        fig, axes = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True)
        for case, block in blocks.items():
            c1, c2, cm, ct = DAMPING_CASES[case]
            label = f"Case {case} ($c_1$={c1:g}, $c_2$={c2:g}, $c_m$={cm:g} N s/m, $c_{{t1}}$=$c_{{t2}}$={ct:g} N m s)"
            axes[0].plot(_ms(block), 1e3 * radius(block, 1), lw=0.6, label=label)
            axes[1].plot(_ms(block), block.column("dtheta1"), lw=0.8, label=label)
        axes[0].set_ylabel("$r_1$ (mm)")
        axes[0].set_title("(a) pinion radial displacement", fontsize=9)
        axes[1].set_yscale("log")
        axes[1].set_ylabel(r"$\dot\theta_1$ (rad/s)")
        axes[1].set_title("(b) pinion speed (case 4: no torsional damping, the speed grows without bound)", fontsize=9)
        axes[1].set_xlabel("time (ms)")
        axes[1].legend(fontsize=7, loc="lower right")
        fig.suptitle("Fig. 10: the damping cases", fontsize=10)
        save(fig, out, "fig10_damping.png")
    return numbers


def figures_11_13(runs: RunCache, out: Path | None) -> Numbers:
    """Figs. 11-13: bearing stiffness 1e6, 5e6, 1e7 N/m: r1, δ, α and m_p."""
    numbers: Numbers = {}
    blocks = {kb: runs.get("new", bearing_overrides(kb)) for kb in BEARING_STIFFNESSES}
    for kb, block in blocks.items():
        tag = f"{bearing_name(kb)}"
        mask = runs.steady(block)
        r1 = radius(block, 1)
        alpha = np.degrees(block.column("pressure_angle"))
        m_p = block.column("contact_ratio")
        delta = block.column("mesh_deformation")
        transient = block.t <= TRANSIENT
        numbers[f"fig11.{tag}.r1_max_mm"] = 1e3 * float(r1.max())
        numbers[f"fig11.{tag}.r1_mean_mm"] = 1e3 * float(r1[mask].mean())
        numbers[f"fig11.{tag}.radial_hz"] = dominant_frequency(r1[transient], block.sample_period, 50.0, 5e3)
        numbers[f"fig12.{tag}.delta_mean_um"] = 1e6 * float(delta[mask].mean())
        numbers[f"fig12.{tag}.delta_pp_um"] = 1e6 * peak_to_peak(delta[mask])
        numbers[f"fig13.{tag}.alpha_deg"] = float(alpha[mask].mean())
        numbers[f"fig13.{tag}.alpha_range_deg"] = peak_to_peak(alpha[block.t > 0.002])
        numbers[f"fig13.{tag}.alpha_pp_steady_deg"] = peak_to_peak(alpha[mask])
        numbers[f"fig13.{tag}.contact_ratio"] = float(m_p[mask].mean())
        numbers[f"fig13.{tag}.contact_ratio_range"] = peak_to_peak(m_p[block.t > 0.002])
        numbers[f"fig13.{tag}.contact_ratio_pp_steady"] = peak_to_peak(m_p[mask])
    numbers["fig13.nominal_contact_ratio"] = nominal_contact_ratio(runs.params())
    if out is not None:
        plt = pyplot()
        labels = {1e6: "$k_b = 10^6$ N/m", 5e6: r"$k_b = 5\times10^6$ N/m", 1e7: "$k_b = 10^7$ N/m"}
        fig = _radial_figure({labels[kb]: block for kb, block in blocks.items()},
                             "Fig. 11: pinion radial displacement for the bearing stiffnesses")
        save(fig, out, "fig11_bearing_radial.png")

        fig = _stacked([(f"({tag}) {labels[kb]}", _ms(block), 1e6 * block.column("mesh_deformation"))
                        for (kb, block), tag in zip(blocks.items(), "abc")],
                       r"$\delta$ ($\mu$m)", "Fig. 12: gear mesh deformation for the bearing stiffnesses", 6.5,
                       sharey=True)
        save(fig, out, "fig12_bearing_mesh_deformation.png")

        fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
        for kb, block in blocks.items():
            axes[0].plot(_ms(block), np.degrees(block.column("pressure_angle")), lw=0.6, label=labels[kb])
            axes[1].plot(_ms(block), block.column("contact_ratio"), lw=0.6, label=labels[kb])
        axes[0].set_ylabel(r"pressure angle $\alpha$ (°)")
        axes[1].set_ylabel("contact ratio $m_p$")
        axes[0].set_title("(a) pressure angle", fontsize=9)
        axes[1].set_title("(b) contact ratio", fontsize=9)
        axes[1].set_xlabel("time (ms)")
        for ax in axes:
            ax.legend(fontsize=8)
        fig.suptitle("Fig. 13: pressure angle and contact ratio for the bearing stiffnesses", fontsize=10)
        save(fig, out, "fig13_bearing_angle_ratio.png")
    return numbers


def _radial_figure(blocks: Mapping[str, SampleBlock], title: str) -> Any:
    """r1 (mm) of each labelled run: (a) the whole run, (b) its first 2·TRANSIENT s."""
    fig, axes = pyplot().subplots(2, 1, figsize=(7, 6))
    for label, block in blocks.items():
        early = block.t <= 2.0 * TRANSIENT
        axes[0].plot(_ms(block), 1e3 * radius(block, 1), lw=0.6, label=label)
        axes[1].plot(_ms(block, early), 1e3 * radius(block, 1)[early], lw=0.7, label=label)
    axes[0].set_title("(a) from rest", fontsize=9)
    axes[1].set_title(f"(b) the first {2e3 * TRANSIENT:g} ms", fontsize=9)
    for ax in axes:
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("$r_1$ (mm)")
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(title, fontsize=10)
    return fig


def _mesh(case: int) -> Overrides:
    kl, ku = MESH_CASES[case]
    return (("mesh.stiffness_one_pair", kl), ("mesh.stiffness_two_pair", ku))


def figures_14_15(runs: RunCache, out: Path | None) -> Numbers:
    """Figs. 14-15: the three mesh stiffness cases: r1 and δ."""
    numbers: Numbers = {}
    blocks = {case: runs.get("new", _mesh(case)) for case in MESH_CASES}
    for case, block in blocks.items():
        mask = runs.steady(block)
        r1 = radius(block, 1)
        delta = block.column("mesh_deformation")
        f_mesh = block.column("dtheta1")[mask].mean() * runs.params().pinion.teeth / (2.0 * math.pi)
        numbers[f"fig14.case{case}.r1_mean_mm"] = 1e3 * float(r1[mask].mean())
        numbers[f"fig14.case{case}.r1_max_mm"] = 1e3 * float(r1.max())
        numbers[f"fig14.case{case}.r1_pp_steady_um"] = 1e6 * peak_to_peak(r1[mask])
        numbers[f"fig15.case{case}.delta_mean_um"] = 1e6 * float(delta[mask].mean())
        numbers[f"fig15.case{case}.delta_pp_um"] = 1e6 * peak_to_peak(delta[mask])
        numbers[f"fig15.case{case}.delta_ringing_hz"] = dominant_frequency(
            delta[mask], block.sample_period, 1.5 * f_mesh, 0.45 / block.sample_period
        )
    if out is not None:
        plt = pyplot()
        labels = {c: f"Case {c} ($k_l$ = {kl / 1e8:g}, $k_u$ = {ku / 1e8:g} $\\times 10^8$ N/m)"
                  for c, (kl, ku) in MESH_CASES.items()}
        fig = _radial_figure({labels[case]: block for case, block in blocks.items()},
                             "Fig. 14: pinion radial displacement for the mesh stiffnesses")
        save(fig, out, "fig14_mesh_stiffness_radial.png")

        fig, axes = plt.subplots(2, 1, figsize=(7, 6))
        for case, block in blocks.items():
            axes[0].plot(_ms(block), 1e6 * block.column("mesh_deformation"), lw=0.5, label=labels[case])
            tm = 1.0 / (block.column("dtheta1")[-1] * runs.params().pinion.teeth / (2.0 * math.pi))
            zoom = block.t >= block.t[-1] - 3.0 * tm
            axes[1].plot(_ms(block, zoom), 1e6 * block.column("mesh_deformation")[zoom], lw=0.8, label=labels[case])
        axes[0].set_title("(a) from rest", fontsize=9)
        axes[1].set_title("(b) the last three mesh periods", fontsize=9)
        for ax in axes:
            ax.set_xlabel("time (ms)")
            ax.set_ylabel(r"$\delta$ ($\mu$m)")
            ax.legend(fontsize=7, loc="upper right")
        fig.suptitle("Fig. 15: gear mesh deformation for the mesh stiffnesses", fontsize=10)
        save(fig, out, "fig15_mesh_stiffness_deformation.png")
    return numbers


#: Figure number → the function that makes it (groups share one function).
FIGURE_FUNCTIONS: dict[int, Callable[[RunCache, Path | None], Numbers]] = {
    5: figure_5, 6: figures_6_7, 7: figures_6_7, 8: figures_8_9, 9: figures_8_9, 10: figure_10,
    11: figures_11_13, 12: figures_11_13, 13: figures_11_13, 14: figures_14_15, 15: figures_14_15,
}


def convergence(fine: RunCache, coarse: RunCache, out: Path | None) -> Numbers:
    """The default step against a finer one: RMS difference of δ and r1 (new model, Table 1)
    relative to their RMS, over the whole run from rest; drawn as ``convergence.png``."""
    a, b = fine.get("new"), coarse.get("new")
    numbers: Numbers = {}
    for name, fa, fb in (("delta", a.column("mesh_deformation"), b.column("mesh_deformation")),
                         ("r1", radius(a, 1), radius(b, 1))):
        numbers[f"convergence.{name}_rms_rel"] = float(np.sqrt(np.mean((fb - fa) ** 2) / np.mean(fa**2)))
    if out is not None:
        plt = pyplot()
        fig, axes = plt.subplots(2, 1, figsize=(7, 5.5))
        mesh_period = 2.0 * math.pi / (fine.params().pinion.teeth * float(a.column("dtheta1")[fine.steady(a)].mean()))
        zoom = a.t >= a.t[-1] - 3.0 * mesh_period
        early = a.t <= 2.0 * TRANSIENT
        for runs, block, style in ((fine, a, "-"), (coarse, b, "--")):
            label = f"dt = {runs.settings.dt:g} s"
            axes[0].plot(_ms(block, zoom), 1e6 * block.column("mesh_deformation")[zoom], style, lw=0.9, label=label)
            axes[1].plot(_ms(block, early), 1e3 * radius(block, 1)[early], style, lw=0.7, label=label)
        axes[0].set_ylabel(r"$\delta$ ($\mu$m)")
        axes[1].set_ylabel("$r_1$ (mm)")
        axes[0].set_title(f"(a) mesh deformation, last 3 mesh periods; RMS difference over the run "
                          f"{100 * numbers['convergence.delta_rms_rel']:.2f} %", fontsize=9)
        axes[1].set_title(f"(b) pinion radial displacement from rest; RMS difference "
                          f"{100 * numbers['convergence.r1_rms_rel']:.3f} %", fontsize=9)
        for ax in axes:
            ax.set_xlabel("time (ms)")
            ax.legend(fontsize=8, loc="upper right")
        fig.suptitle("Convergence: the paper's time step against the default one (new model, Table 1)", fontsize=10)
        save(fig, out, "convergence.png")
    return numbers


__all__ = [
    "FIGURE_FUNCTIONS", "convergence", "figure_5", "figure_10", "figures_6_7", "figures_8_9", "figures_11_13",
    "figures_14_15", "umezawa_torque",
]
