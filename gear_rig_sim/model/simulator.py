"""The simulator: parameters in, sample blocks out.

:class:`Simulator` validates once, packs the parameters into the kernel's constants vector,
holds the state, and advances it through :func:`gear_rig_sim.model.dynamics.advance` (numba, nogil)
in whole output samples. Every sink (ROS transport, MCAP recorder, Rerun viewer, CSV/NPZ
export) consumes the same :class:`SampleBlock`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from fractions import Fraction

import numpy as np

from gear_rig_sim.errors import ConfigError, SimulationError
from gear_rig_sim.model import dynamics as dyn
from gear_rig_sim.model.faults import fault_terms
from gear_rig_sim.model.geometry import MODEL_CODES, TORSIONAL, mesh_geometry, path_of_addenda
from gear_rig_sim.model.params import MODELS, Parameters
from gear_rig_sim.model.profiles import TorqueProfile
from gear_rig_sim.model.sensors import SensorChain
from gear_rig_sim.model.signals import N_CHANNELS, SampleBlock

ProgressCallback = Callable[[int, int], None]

_STATUS_TEXT = {
    dyn.NOT_CONVERGED: "the Newmark iteration did not converge (reduce integrator.dt or raise "
    "integrator.max_iterations)",
    dyn.BAD_GEOMETRY: "the centre distance fell to the sum of the base radii (the bearings are "
    "too soft for the load: the pressure angle of eq. 3 no longer exists)",
    dyn.NOT_FINITE: "the state became non-finite (the integration diverged)",
}


def pack_constants(params: Parameters, model: str) -> np.ndarray:
    """The kernel's constants vector (SI) for ``params`` and ``model``."""
    p, g, mesh = params.pinion, params.gear, params.mesh
    rb = p.base_radius + g.base_radius
    cos_a0 = rb / mesh.center_distance  # eq. 29
    sin_a0 = math.sqrt(1.0 - cos_a0 * cos_a0)
    # The torsional model of Umezawa et al. (eqs. 37-38) has no eccentricity.
    e1 = 0.0 if model == "torsional" else p.eccentricity
    e2 = 0.0 if model == "torsional" else g.eccentricity
    c = np.zeros(dyn.N_CONSTANTS)
    c[[dyn.C_M1, dyn.C_I1, dyn.C_E1, dyn.C_K1, dyn.C_C1, dyn.C_CT1, dyn.C_R1, dyn.C_PHASE]] = (
        p.mass, p.inertia, e1, p.bearing_stiffness, p.radial_damping, p.torsional_damping,
        p.base_radius, p.teeth / (2.0 * math.pi),
    )
    c[[dyn.C_M2, dyn.C_I2, dyn.C_E2, dyn.C_K2, dyn.C_C2, dyn.C_CT2, dyn.C_R2, dyn.C_TEETH2]] = (
        g.mass, g.inertia, e2, g.bearing_stiffness, g.radial_damping, g.torsional_damping,
        g.base_radius, g.teeth,
    )
    c[dyn.C_D] = mesh.center_distance
    c[dyn.C_RB] = rb
    c[dyn.C_INV_PB] = 1.0 / mesh.base_pitch
    c[dyn.C_PATH] = path_of_addenda(p.addendum_radius, p.base_radius, g.addendum_radius, g.base_radius)
    c[dyn.C_KL] = mesh.stiffness_one_pair
    c[dyn.C_KU] = mesh.stiffness_two_pair
    c[dyn.C_CM] = mesh.damping
    c[dyn.C_RS] = params.sensor.radius
    c[dyn.C_DT] = params.integrator.dt
    c[dyn.C_BETA] = params.integrator.beta
    c[dyn.C_GAMMA] = params.integrator.gamma
    c[dyn.C_TOL] = params.integrator.tolerance
    c[dyn.C_MAXIT] = params.integrator.max_iterations
    c[dyn.C_COSA0] = cos_a0
    c[dyn.C_SINA0] = sin_a0
    active, tooth, teeth, reduction, error = fault_terms(params)
    if active:
        c[[dyn.C_FAULT, dyn.C_F_TOOTH, dyn.C_F_TEETH, dyn.C_F_REDUCTION, dyn.C_F_ERROR]] = (
            1.0, tooth, teeth, reduction, error,
        )
    if params.backlash.enabled:
        c[dyn.C_BACKLASH] = 1.0
        c[dyn.C_BL_WIDTH] = params.backlash.width
    return c


def steady_speed(params: Parameters, torque: float) -> float:
    """Pinion speed (rad/s) at which constant ``torque`` (N m) balances torsional damping.

    At steady state the mean mesh force F satisfies ct2 θ̇2 + R2 F = 0 (eq. 18) and
    ct1 θ̇1 + R1 F = M (eq. 15) with θ̇2 = -(R1/R2) θ̇1, so θ̇1 = M / (ct1 + ct2 (R1/R2)²).
    """
    ratio = params.pinion.base_radius / params.gear.base_radius
    damping = params.pinion.torsional_damping + params.gear.torsional_damping * ratio**2
    if damping <= 0.0:
        raise ConfigError(
            "initial.state",
            "a steady state needs torsional damping (with ct1 = ct2 = 0 the speed grows without bound)",
        )
    return torque / damping


class Simulator:
    """One gear rig model, advanced in output samples.

    Args:
        params: a validated parameter set (:func:`gear_rig_sim.model.params.load_params`).
        model: ``new``, ``previous`` or ``torsional``; defaults to ``params.model``.
    """

    def __init__(self, params: Parameters, model: str | None = None) -> None:
        model = params.model if model is None else model
        if model not in MODELS:
            raise ConfigError("model", f"must be one of {', '.join(MODELS)} (got {model!r})")
        self.params = params
        self.model = model
        self._code = MODEL_CODES[model]
        self._constants = pack_constants(params, model)
        self._decimation = params.decimation
        self._sensors = SensorChain(params.sensor, params.output.sample_rate)
        self.sample_period = params.sample_period
        self.dt = params.integrator.dt
        self._torque = params.load.drive_torque
        self._torque_changed = False
        self._profile = TorqueProfile.from_params(params)
        self._state = np.zeros(dyn.N_STATE)
        self._index = 0
        if params.initial.state == "steady":
            self._set_steady_state()
        self._refresh_acceleration()

    # --- state --------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Time of the next sample :meth:`advance` will emit, s."""
        return self._index * self.sample_period

    @property
    def sample_index(self) -> int:
        """Index of the next sample (time / sample period)."""
        return self._index

    @property
    def torque(self) -> float:
        """Drive torque on the pinion, N m."""
        return self._torque

    def set_torque(self, torque: float) -> None:
        """Change the drive torque (N m) from the next step on; ends a running torque profile."""
        value = float(torque)
        limit = self.params.load.max_torque
        if not math.isfinite(value):
            raise ConfigError("load.drive_torque", f"torque command must be finite (got {value})")
        if abs(value) > limit:
            raise ConfigError(
                "load.drive_torque", f"|{value:g}| N m exceeds load.max_torque = {limit:g} N m"
            )
        self._profile = None
        if value != self._torque:
            self._torque = value
            self._torque_changed = True  # q̈ is re-solved before the next step (never mid-kernel)

    def start_torque_profile(self, kind: str, torque: float, start: float, duration: float) -> None:
        """Begin a ``step`` or ``ramp`` (gear_rig_sim.model.profiles) from the present torque to
        ``torque`` (N m), ``start`` s from now, ramps lasting ``duration`` s; ``none`` ends a
        running profile."""
        if kind == "none":
            self._profile = None
            return
        limit = self.params.load.max_torque
        if not math.isfinite(torque) or abs(torque) > limit:
            raise ConfigError("profile.torque", f"{torque!r} N m must be finite and within +/-{limit:g} N m")
        if kind not in ("step", "ramp") or not (start >= 0.0 and (kind == "step" or duration > 0.0)):
            raise ConfigError("profile.type", f"no such profile: {kind!r} from {start!r} s lasting {duration!r} s")
        length = duration if kind == "ramp" else 0.0
        self._profile = TorqueProfile(kind, self._torque, float(torque), self.time + start, length)

    @property
    def iterations(self) -> int:
        """Newton iterations spent since the start (a measure of the kernel's work)."""
        return int(self._state[dyn.S_ITERS])

    def positions(self) -> np.ndarray:
        """q = (x1, y1, θ1, x2, y2, θ2), m and rad."""
        q = self._state[dyn.S_Q : dyn.S_Q + 6].copy()
        q[2] += self._state[dyn.S_TH1_LO]
        q[5] += self._state[dyn.S_TH2_LO]
        return q

    def velocities(self) -> np.ndarray:
        """q̇, m/s and rad/s."""
        return self._state[dyn.S_V : dyn.S_V + 6].copy()

    def set_state(self, q: Sequence[float], v: Sequence[float] | None = None) -> None:
        """Put the rig in configuration ``q`` (m, rad) with velocities ``v`` (m/s, rad/s).

        The rotational part of δ, R1 θ1 + R2 θ2, is formed exactly from the given floats, so a
        state far from zero rotation keeps its mesh deformation to full precision.
        """
        q_arr = np.asarray(q, dtype=float)
        v_arr = np.zeros(6) if v is None else np.asarray(v, dtype=float)
        if q_arr.shape != (6,) or v_arr.shape != (6,) or not (
            np.isfinite(q_arr).all() and np.isfinite(v_arr).all()
        ):
            raise ValueError("q and v must be six finite numbers each")
        if self._code == TORSIONAL:
            q_arr[[0, 1, 3, 4]] = 0.0
            v_arr[[0, 1, 3, 4]] = 0.0
        st = self._state
        st[:] = 0.0
        st[dyn.S_Q : dyn.S_Q + 6] = q_arr
        st[dyn.S_V : dyn.S_V + 6] = v_arr
        r1, r2 = self.params.pinion.base_radius, self.params.gear.base_radius
        st[dyn.S_U] = float(Fraction(r1) * Fraction(q_arr[2]) + Fraction(r2) * Fraction(q_arr[5]))
        self._refresh_acceleration()

    def _refresh_acceleration(self) -> None:
        status = dyn.newmark_steps(self._state, self._constants, self._code, self._torque, 0.0, 1)
        self._check(status)

    def _set_steady_state(self) -> None:
        """The loaded steady state: constant speed, bearings deflected by the mean mesh force.

        Fixed-point iteration of the static balance k1 (x1, y1) = -F ∇δ, k2 (x2, y2) = F ∇δ
        (eqs. 13-14, 16-17 without inertia and damping) with δ = F / k̄, k̄ the cycle-mean
        stiffness at the current contact ratio.
        """
        p = self.params
        omega1 = steady_speed(p, self._torque)
        r1, r2 = p.pinion.base_radius, p.gear.base_radius
        omega2 = -r1 / r2 * omega1
        force = -p.gear.torsional_damping * omega2 / r2  # eq. 18 at steady state
        c = self._constants
        k1, k2 = p.pinion.bearing_stiffness, p.gear.bearing_stiffness
        kl, ku = p.mesh.stiffness_one_pair, p.mesh.stiffness_two_pair
        x1 = y1 = x2 = y2 = 0.0
        u = 0.0
        for _ in range(200):
            delta0, gx, gy, _, _, ell = mesh_geometry(
                self._code, x1, y1, x2, y2, 0.0, c[dyn.C_D], c[dyn.C_RB], c[dyn.C_COSA0], c[dyn.C_SINA0]
            )
            if not math.isfinite(ell):
                raise ConfigError(
                    "initial.state", "no steady state: the bearings are too soft for the load"
                )
            two_pair = min(max((c[dyn.C_PATH] - ell) * c[dyn.C_INV_PB] - 1.0, 0.0), 1.0)
            k_mean = ku * two_pair + kl * (1.0 - two_pair)
            u = force / k_mean - delta0  # δ(q, u) = δ0(q) + u
            if self._code == TORSIONAL:
                break
            new = (force * gx / k1, force * gy / k1, -force * gx / k2, -force * gy / k2)
            change = max(abs(a - b) for a, b in zip(new, (x1, y1, x2, y2)))
            x1, y1, x2, y2 = new
            if change < 1e-16:
                break
        st = self._state
        st[:] = 0.0
        st[[dyn.S_Q, dyn.S_Q + 1, dyn.S_Q + 3, dyn.S_Q + 4]] = (x1, y1, x2, y2)
        st[dyn.S_Q + 5] = u / r2  # θ1 = 0, so u = R2 θ2
        st[dyn.S_U] = u
        st[dyn.S_V + 2] = omega1
        st[dyn.S_V + 5] = omega2

    # --- advancing ----------------------------------------------------------------------
    def advance(self, n_samples: int) -> SampleBlock:
        """Emit the next ``n_samples`` output samples (one kernel call, GIL released; one per
        torque value while a torque profile changes the torque)."""
        if n_samples < 0:
            raise ValueError("n_samples must not be negative")
        first = self._index
        if self._profile is None:
            raw = self._advance_raw(n_samples)
        else:
            parts = []
            for count, torque in self._profile.segments(first, n_samples, self.sample_period):
                if torque != self._torque:
                    self._torque = torque
                    self._torque_changed = True
                parts.append(self._advance_raw(count))
            raw = np.concatenate(parts, axis=1) if parts else self._advance_raw(0)
            if n_samples and self._torque == self._profile.final and self.time > self._profile.end:
                self._profile = None  # done: the torque stays at its final value
        out = self._sensors.process(raw)
        if self._sensors.oversampling > 1:
            out[0] = (first + np.arange(n_samples)) * self.sample_period
        return SampleBlock(out, self.sample_period)

    def _advance_raw(self, n_samples: int) -> np.ndarray:
        """The kernel's rows for the next ``n_samples`` output samples (``oversampling`` each)."""
        if self._torque_changed:
            self._torque_changed = False
            self._refresh_acceleration()
        over = self._sensors.oversampling
        raw = np.empty((N_CHANNELS, n_samples * over))
        status, done = dyn.advance(
            self._state, self._constants, self._code, self._torque, n_samples * over,
            self._decimation // over, raw, self._index * over, self.sample_period / over,
        )
        self._index += done // over
        self._check(status)
        return raw

    def run(
        self,
        duration: float,
        progress: ProgressCallback | None = None,
        chunk_samples: int | None = None,
        on_block: Callable[[SampleBlock], None] | None = None,
    ) -> SampleBlock:
        """Advance by ``duration`` seconds and return every sample as one block.

        The run goes in chunks (default: about 5e5 steps each); after each, ``on_block(chunk)``
        (a sink, e.g. the viewer) and ``progress(done, total)`` are called.
        """
        total = samples_in(duration, self.sample_period)
        chunk = chunk_samples or max(1, int(5e5 / self._decimation))
        blocks = []
        done = 0
        while done < total:
            n = min(chunk, total - done)
            block = self.advance(n)
            blocks.append(block)
            if on_block is not None:
                on_block(block)
            done += n
            if progress is not None:
                progress(done, total)
        if not blocks:
            return SampleBlock(np.empty((N_CHANNELS, 0)), self.sample_period)
        return SampleBlock.concatenate(blocks)

    def _check(self, status: int) -> None:
        if status != dyn.OK:
            raise SimulationError(
                f"{self.model} model at t = {self.time:.9g} s: {_STATUS_TEXT.get(status, status)}"
            )


def samples_in(duration: float, sample_period: float) -> int:
    """Number of output samples in ``duration`` s (rounded to the nearest whole sample)."""
    if not (math.isfinite(duration) and duration >= 0.0):
        raise ConfigError("duration", f"must be a finite, non-negative number of seconds (got {duration})")
    return int(round(duration / sample_period))
