"""The cases of the paper's section 4 as this project runs them: the figure list, the step, the
sample rate and the transient, Fig. 10's damping cases, Figs. 11-13's bearings and Figs.
14-15's mesh stiffnesses, the Table 1 sets in either sign convention, and :class:`RunCache`
(one :class:`~gear_rig_sim.model.simulator.Simulator` run per distinct case, shared between
figures)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gear_rig_sim.model.params import Parameters, default_params
from gear_rig_sim.model.simulator import SampleBlock, Simulator
from gear_rig_sim.progress import ProgressBar

Numbers = dict[str, float]
Overrides = tuple[tuple[str, float], ...]

#: Output sample rate of every run, Hz (100 samples per mesh period at the paper's speed).
SAMPLE_RATE = 1.0e5
DEFAULT_DT = 1.0e-6  #: s, the project's default step
#: The free radial vibration from rest has died out after about this long, s (Fig. 11).
TRANSIENT = 0.02
FIGURES = (5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15)

#: Section 4's Umezawa comparison (Fig. 5): 1700 rev/min, c_m = 10 and "c_r1 = c_r2 = 10"
#: (read as radial bearing damping, N s/m); the rest of Umezawa et al.'s data is not given,
#: so Table 1 is kept and the torque is the one whose steady speed is 1700 rev/min.
UMEZAWA_RPM = 1700.0
UMEZAWA_DAMPING: Overrides = (("mesh.damping", 10.0), ("pinion.radial_damping", 10.0), ("gear.radial_damping", 10.0))
#: Fig. 10's damping cases (c1, c2, c_m in N s/m; ct1 = ct2 in N m s), and a fifth that the
#: paper does not have: c_m alone at a damping ratio of 5 % of Table 1's mesh mode (c_m = 169 N s/m;
#: Table 1's 1.8 N s/m is 0.05 %), for conclusion 2.
DAMPING_CASES: dict[int, tuple[float, float, float, float]] = {
    1: (5.6, 8.4, 1.8, 0.1), 2: (0.0, 0.0, 1.8, 0.1), 3: (5.6, 8.4, 0.0, 0.1), 4: (5.6, 8.4, 1.8, 0.0),
    5: (5.6, 8.4, 169.0, 0.1),
}
BEARING_STIFFNESSES = (1.0e6, 5.0e6, 1.0e7)  #: N/m, Figs. 11-13
#: Figs. 14-15's mesh stiffness cases (k_l, k_u), N/m.
MESH_CASES: dict[int, tuple[float, float]] = {1: (0.55e8, 0.77e8), 2: (1.07e8, 1.53e8), 3: (5.05e8, 7.31e8)}
#: The values the paper states (section 4), for the tables.
PAPER: Numbers = {"fig13.kb_1e6.alpha_deg": 18.38, "fig13.kb_1e6.contact_ratio": 1.67}


@dataclass(frozen=True)
class Settings:
    """How long and how finely to simulate: every case runs ``duration`` s from rest with
    step ``dt`` s; steady-state values are means over the last ``window`` s."""

    dt: float = DEFAULT_DT
    duration: float = 0.2
    window: float = 0.05
    show_progress: bool = True

    @staticmethod
    def quick(dt: float = DEFAULT_DT, show_progress: bool = False) -> Settings:
        """A short reproduction (80 ms runs, 30 ms window) for tests."""
        return Settings(dt=dt, duration=0.08, window=0.03, show_progress=show_progress)


def paper_params() -> Parameters:
    """Table 1 with eq. 5 as printed (``mesh.sign_convention: paper``): the figures are drawn in
    the paper's sign so that they compare with its plots (docs/model.md explains the physical one)."""
    return default_params().with_overrides({"mesh.sign_convention": "paper"})


def physical_params() -> Parameters:
    """Table 1 with the mesh force that separates the wheels (``mesh.sign_convention:
    physical``, the product's default), for the side-by-side numbers."""
    return default_params().with_overrides({"mesh.sign_convention": "physical"})


@dataclass
class RunCache:
    """Simulates each distinct (model, overrides) case once, at the settings' step."""

    settings: Settings
    base: Parameters = field(default_factory=paper_params)
    _runs: dict[tuple[str, Overrides], SampleBlock] = field(default_factory=dict)

    def params(self, overrides: Overrides = ()) -> Parameters:
        """Table 1 with ``overrides``, at the settings' step and :data:`SAMPLE_RATE`."""
        extra = {"integrator.dt": self.settings.dt, "output.sample_rate": SAMPLE_RATE, "load.max_torque": 1e3}
        return self.base.with_overrides({**extra, **dict(overrides)})

    def get(self, model: str, overrides: Overrides = ()) -> SampleBlock:
        """The run of ``model`` with ``overrides`` from rest over ``settings.duration`` s.

        Overrides equal to the base values are dropped first, so that one case named in
        different ways (Fig. 10's case 1, Fig. 11's 1e6 N/m, Table 1) runs once.
        """
        base = self.base.to_flat()
        key = (model, tuple(sorted((k, v) for k, v in overrides if base[k] != v)))
        if key not in self._runs:
            label = f"{model} " + " ".join(f"{k}={v:g}" for k, v in key[1])
            bar = ProgressBar(label.strip(), enabled=self.settings.show_progress)
            self._runs[key] = Simulator(self.params(key[1]), model).run(self.settings.duration, progress=bar)
        return self._runs[key]

    def steady(self, block: SampleBlock) -> np.ndarray:
        """Mask of the samples in the steady-state window (the last ``settings.window`` s)."""
        return np.asarray(block.t >= block.t[-1] - self.settings.window)


def bearing_overrides(stiffness: float) -> Overrides:
    """Both bearings at ``stiffness`` N/m (Figs. 11-13's cases)."""
    return (("pinion.bearing_stiffness", stiffness), ("gear.bearing_stiffness", stiffness))


def bearing_name(stiffness: float) -> str:
    """The numbers' tag of a bearing case: ``kb_1e6``."""
    return f"kb_{stiffness:.0e}".replace("e+0", "e")


__all__ = [
    "BEARING_STIFFNESSES", "DAMPING_CASES", "DEFAULT_DT", "FIGURES", "MESH_CASES", "PAPER", "SAMPLE_RATE",
    "TRANSIENT", "UMEZAWA_DAMPING", "UMEZAWA_RPM", "Numbers", "Overrides", "RunCache", "Settings",
    "bearing_name", "bearing_overrides", "paper_params", "physical_params",
]
