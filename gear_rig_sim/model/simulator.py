"""The simulator: parameters in, sample blocks out.

:class:`Simulator` validates once, packs the parameters into the kernel's constants vector,
holds the state, and advances it through :func:`gear_rig_sim.model.dynamics.advance` (numba, nogil)
in whole output samples. The kernel compiles (or loads from numba's cache) on the first
:meth:`Simulator.advance`, so making a simulator is cheap. Every sink (ROS transport, MCAP
recorder, Rerun viewer, CSV/NPZ export) consumes the same :class:`SampleBlock`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Any

import numpy as np

from gear_rig_sim.errors import ConfigError, SimulationError
from gear_rig_sim.model import dynamics as dyn
from gear_rig_sim.model.background import BackgroundSource
from gear_rig_sim.model.bearing_defect import defect_duty
from gear_rig_sim.model.channels import CHANNELS, INDEX, N_CHANNELS, SampleBlock, samples_in
from gear_rig_sim.model.constants import pack_constants
from gear_rig_sim.model.events import Event, value_text
from gear_rig_sim.model.fault_growth import FaultConstant, SeverityProfile, base_severity
from gear_rig_sim.model.geometry import MODEL_CODES, TORSIONAL
from gear_rig_sim.model.housing import HousingSensor
from gear_rig_sim.model.params import STRUCTURE_PARAMETERS, Parameters
from gear_rig_sim.model.sections import BRAKE_LIMIT, MODELS, SPEED_LIMIT
from gear_rig_sim.model.sensors import ACCELEROMETER_ROWS, KeptRows, SensorChain
from gear_rig_sim.model.speed_fluctuation import SpeedFluctuation
from gear_rig_sim.model.steady_state import steady_state
from gear_rig_sim.model.torque_profile import TorqueProfile

ProgressCallback = Callable[[int, int], None]
_EMPTY = np.empty(0)  # the kernel's "no speed fluctuation" and "no growing fault"
#: Constants that are the drive's and brake's present state, not the parameters' (kept by a change).
_RUNTIME_CONSTANTS = (dyn.C_BRAKE, dyn.C_SPEED_MODE, dyn.C_SPEED_SET)
#: Constants that carry the fault in force (a growth changes them as it goes).
_FAULT_CONSTANTS = (dyn.C_FAULT, dyn.C_F_TOOTH, dyn.C_F_TEETH, dyn.C_F_REDUCTION, dyn.C_F_ERROR)
#: Constants that carry the bearing defect in force (a growth changes its duty).
_DEFECT_CONSTANTS = tuple(range(dyn.C_BEARING_DEFECT, dyn.N_CONSTANTS))

_STATUS_TEXT = {
    dyn.NOT_CONVERGED: "the Newmark iteration did not converge (reduce integrator.dt or raise "
    "integrator.max_iterations)",
    dyn.BAD_GEOMETRY: "the centre distance fell to the sum of the base radii (the bearings are "
    "too soft for the load: the pressure angle of eq. 3 no longer exists)",
    dyn.NOT_FINITE: "the state became non-finite (the integration diverged)",
}


@dataclass
class KernelCall:
    """One call of the kernel for ``n_samples`` output samples: ``over`` internal samples each
    (the sensor stage's oversampling) into ``raw``, with the drive's factors ``scale`` (empty:
    none), the fault's severity at each internal sample (or its constant value), the growing
    fault's constant values for the kernel's slot ``fault_slot`` and the bearing defect's duty
    (each empty: not growing)."""

    n_samples: int
    over: int
    raw: np.ndarray
    scale: np.ndarray
    severity: np.ndarray | float
    fault_values: np.ndarray
    fault_slot: int
    defect_values: np.ndarray

    @property
    def samples(self) -> int:
        """Internal samples of the call."""
        return self.n_samples * self.over


class Simulator:
    """One gear rig model, advanced in output samples.

    Args:
        params: a validated parameter set (:func:`gear_rig_sim.model.params.from_flat`; from a file:
            :func:`gear_rig_sim.ros.params_file.load_params`).
        model: ``new``, ``previous`` or ``torsional``; defaults to ``params.model``.
        kept: the rows the blocks' consumer reads (``None``: all); the accelerometer rows it
            does not read are not computed and are NaN in the blocks
            (:class:`~gear_rig_sim.model.sensors.KeptRows`).
    """

    def __init__(self, params: Parameters, model: str | None = None, kept: KeptRows | None = None) -> None:
        model = params.model if model is None else model
        if model not in MODELS:
            raise ConfigError("model", f"must be one of {', '.join(MODELS)} (got {model!r})")
        self.params = params
        self.model = model
        self._code = MODEL_CODES[model]
        self._constants = pack_constants(params, model)
        self._decimation = params.decimation
        housing = HousingSensor(
            params.housing, params.sample_period / params.sensor.oversampling,
            params.pinion.bearing_stiffness, params.pinion.radial_damping,
        )
        background = None
        if params.background.enabled:
            background = BackgroundSource(
                params.background, gear_signal_levels(params, model), ACCELEROMETER_ROWS, params.sensor.seed
            )
        self._housing = housing
        self._sensors = SensorChain(params.sensor, params.output.sample_rate, housing, background, kept)
        self._sensors.bearing_defect = self._constants[dyn.C_BEARING_DEFECT] != 0.0
        self._events: list[Event] = []
        self._severity = base_severity(params)  # the fault's severity in force
        self._growth: SeverityProfile | None = None
        self._fault_constant: FaultConstant | None = None
        self._start_growth(SeverityProfile.from_params(params))
        self._defect_size = 0.0  # the bearing defect's size in force, m
        self._defect_growth: SeverityProfile | None = None
        self._start_defect_growth(0.0)
        self._fluctuation = None
        self._scale = 1.0  # the drive's last factor 1 + ε (gear_rig_sim.model.speed_fluctuation)
        if params.background.enabled and params.background.speed_fluctuation > 0.0:
            self._fluctuation = SpeedFluctuation(
                params.background.speed_fluctuation, params.background.fluctuation_bandwidth,
                params.sample_period / params.sensor.oversampling, params.sensor.seed,
            )
        self.sample_period = params.sample_period
        self.dt = params.integrator.dt
        self._torque = params.load.drive_torque
        self._mode = params.drive.mode
        self._profile = TorqueProfile.from_params(params)
        self._index = 0
        if params.initial.state == "steady":
            self._state = steady_state(params, self._constants, self._code, self._torque)
        else:
            self._state = np.zeros(dyn.N_STATE)
        self._stale_acceleration = True  # q̈ is solved on the first advance (the kernel compiles then)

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
        """Drive torque on the pinion, N m: the commanded one in torque mode, the controller's
        last in speed mode."""
        if self._mode == "speed":
            return float(self._state[dyn.S_TORQUE])
        return self._torque

    @property
    def mode(self) -> str:
        """``torque`` or ``speed`` (drive.mode): what the motor on the pinion follows."""
        return self._mode

    @property
    def speed_set_point(self) -> float:
        """The speed controller's set-point, rad/s (used in speed mode)."""
        return float(self._constants[dyn.C_SPEED_SET])

    @property
    def brake_torque(self) -> float:
        """The brake torque T_b on the gear, N m (load.brake_torque)."""
        return float(self._constants[dyn.C_BRAKE])

    def set_torque(self, torque: float) -> None:
        """Drive with the torque ``torque`` (N m) from the next step on, in torque mode (a speed
        controller is switched off); ends a running profile."""
        value = float(torque)
        limit = self.params.load.max_torque
        if not math.isfinite(value):
            raise ConfigError("load.drive_torque", f"torque command must be finite (got {value})")
        if abs(value) > limit:
            raise ConfigError(
                "load.drive_torque", f"|{value:g}| N m exceeds load.max_torque = {limit:g} N m"
            )
        self._profile = None
        if self._mode == "speed":
            self._mode = "torque"
            self._constants[dyn.C_SPEED_MODE] = 0.0
            self._stale_acceleration = True
        if value != self._torque:
            self._torque = value
            self._stale_acceleration = True  # q̈ is re-solved before the next step (never mid-kernel)

    def set_speed(self, speed: float) -> None:
        """Hold the pinion at ``speed`` rad/s from the next step on, in speed mode (the PI
        controller of gear_rig_sim.model.drive sets the torque); ends a running profile. From
        torque mode the controller starts from the present torque (a bumpless transfer)."""
        value = float(speed)
        if not math.isfinite(value):
            raise ConfigError("drive.speed", f"speed command must be finite (got {value})")
        if abs(value) > SPEED_LIMIT:
            raise ConfigError("drive.speed", f"|{value:g}| rad/s exceeds the limit of {SPEED_LIMIT:g} rad/s")
        self._profile = None
        if self._mode != "speed":
            self._state[dyn.S_INTEGRAL] = self.torque
            self._mode = "speed"
            self._constants[dyn.C_SPEED_MODE] = 1.0
        self._constants[dyn.C_SPEED_SET] = value

    def set_brake(self, torque: float) -> None:
        """Brake the gear with ``torque`` N m (≥ 0, against its rotation) from the next step on."""
        value = float(torque)
        if not (math.isfinite(value) and 0.0 <= value <= BRAKE_LIMIT):
            raise ConfigError(
                "load.brake_torque", f"brake torque must be finite, in [0, {BRAKE_LIMIT:g}] N m (got {value})"
            )
        if value != self.brake_torque:
            self._constants[dyn.C_BRAKE] = value
            self._stale_acceleration = True

    def start_torque_profile(self, kind: str, torque: float, start: float, duration: float) -> None:
        """Begin a ``step`` or ``ramp`` (gear_rig_sim.model.torque_profile) from the present torque to
        ``torque`` (N m), ``start`` s from now, ramps lasting ``duration`` s; ``none`` ends a
        running profile. In speed mode use :meth:`start_speed_profile`."""
        limit = self.params.load.max_torque
        if kind != "none" and (not math.isfinite(torque) or abs(torque) > limit):
            raise ConfigError("profile.torque", f"{torque!r} N m must be finite and within +/-{limit:g} N m")
        self._start_profile(kind, self._torque, torque, start, duration)

    def start_speed_profile(self, kind: str, speed: float, start: float, duration: float) -> None:
        """Begin a ``step`` or ``ramp`` of the speed set-point (speed mode: a run-up or a
        coast-down) from the present set-point to ``speed`` rad/s, ``start`` s from now, ramps
        lasting ``duration`` s; ``none`` ends a running profile."""
        if kind != "none" and (not math.isfinite(speed) or abs(speed) > SPEED_LIMIT):
            raise ConfigError("profile.speed", f"{speed!r} rad/s must be finite and within +/-{SPEED_LIMIT:g} rad/s")
        self._start_profile(kind, self.speed_set_point, speed, start, duration)

    def start_profile(self, kind: str, torque: float, speed: float, start: float, duration: float) -> None:
        """The profile of the present mode: of the torque (to ``torque`` N m) or of the speed
        set-point (to ``speed`` rad/s)."""
        if self._mode == "speed":
            self.start_speed_profile(kind, speed, start, duration)
        else:
            self.start_torque_profile(kind, torque, start, duration)

    def _start_profile(self, kind: str, initial: float, final: float, start: float, duration: float) -> None:
        if kind == "none":
            self._profile = None
            return
        if kind not in ("step", "ramp") or not (start >= 0.0 and (kind == "step" or duration > 0.0)):
            raise ConfigError("profile.type", f"no such profile: {kind!r} from {start!r} s lasting {duration!r} s")
        length = duration if kind == "ramp" else 0.0
        self._profile = TorqueProfile(kind, initial, float(final), self.time + start, length)

    # --- faults that appear and grow ------------------------------------------------------
    @property
    def fault_severity(self) -> float:
        """The fault's severity in force (the ``fault_severity`` channel's latest value)."""
        return self._severity

    def take_events(self) -> list[Event]:
        """The events (gear_rig_sim.model.events) since the last call, in time order."""
        events, self._events = self._events, []
        return events

    def set_structure(self, changes: Mapping[str, Any]) -> list[Event]:
        """Change :data:`~gear_rig_sim.model.params.STRUCTURE_PARAMETERS` (faults, backlash,
        eccentricities, bearing stiffnesses; dotted names → values) from the next step on, the
        state kept. A change of ``fault.*`` sets the fault anew (a growth profile begins
        ``fault.onset`` s from now); other changes leave a fault, growing or grown, as it is.
        Returns the events of the change (also kept for :meth:`take_events`).

        Raises:
            ConfigError: a name that cannot change while running, or an invalid value.
        """
        fixed = sorted(set(changes) - set(STRUCTURE_PARAMETERS))
        if fixed:
            live = ", ".join(STRUCTURE_PARAMETERS)
            raise ConfigError(fixed[0], f"cannot change while the model runs (only {live})")
        params = self.params.with_overrides(dict(changes))
        old, new = self.params.to_flat(), params.to_flat()
        changed = [k for k in STRUCTURE_PARAMETERS if new[k] != old[k]]
        if not changed:
            return []
        fault_changed = any(k.startswith("fault.") for k in changed)
        defect_changed = any(k.startswith("bearing_defect.") for k in changed)
        constants = pack_constants(params, self.model)
        # the drive's state always, and a fault or bearing defect (growing or grown) that this change leaves alone
        kept = _RUNTIME_CONSTANTS + (() if fault_changed else _FAULT_CONSTANTS)
        kept += () if defect_changed else _DEFECT_CONSTANTS
        for slot in kept:
            constants[slot] = self._constants[slot]
        self._constants[:] = constants
        self.params = params
        self._housing.set_bearing(params.pinion.bearing_stiffness, params.pinion.radial_damping)
        self._sensors.bearing_defect = self._constants[dyn.C_BEARING_DEFECT] != 0.0
        if fault_changed:
            self._severity = base_severity(params)
            self._start_growth(SeverityProfile.from_params(params, self.time))
        if defect_changed:
            self._start_defect_growth(self.time)
        self._stale_acceleration = True
        events = [Event(self.time, k, value_text(old[k]), value_text(new[k]), "parameter") for k in changed]
        self._events.extend(events)
        return events

    def _start_growth(self, growth: SeverityProfile | None) -> None:
        self._growth = growth
        self._fault_constant = None
        if growth is not None:
            self._fault_constant = FaultConstant(self.params, (growth.initial, growth.final))

    @property
    def bearing_defect_size(self) -> float:
        """The bearing defect's size in force, m (0 without a defect)."""
        return self._defect_size

    def _start_defect_growth(self, now: float) -> None:
        """The bearing defect of the present parameters, its growth beginning ``onset`` s after ``now``."""
        d = self.params.bearing_defect
        active = self._constants[dyn.C_BEARING_DEFECT] != 0.0
        self._defect_size = d.size if active else 0.0
        self._defect_growth = None
        if active and d.growth != "none":
            self._defect_growth = SeverityProfile(d.growth, d.size, d.final_size, now + d.onset, d.growth_duration)

    def _defect_schedule(self, n: int, period: float) -> np.ndarray:
        """The defect's duty over the steps after each of the next ``n`` internal samples, set to
        its size at their end, while a growth runs (else empty)."""
        growth = self._defect_growth
        if growth is None or n == 0:
            return _EMPTY
        t = (self._index * self._sensors.oversampling + np.arange(n + 1)) * period
        if t[0] > growth.end:  # grown: the final size for good
            self._constants[dyn.C_DEFECT_DUTY] = defect_duty(self.params, growth.final)
            self._defect_size = growth.final
            self._defect_growth = None
            return _EMPTY
        size = growth.at(t)
        self._defect_size = float(size[n])
        return np.asarray(defect_duty(self.params, size[1:]), dtype=float)

    def _severity_name(self) -> str:
        return "fault.profile_error" if self.params.fault.type == "pitting" else "fault.severity"

    def _growth_events(self, start: float, stop: float) -> None:
        """The growths' onsets and ends (tooth fault, bearing defect) that fall in [start, stop) s
        (each saying from and to)."""
        for growth, name in ((self._growth, self._severity_name()), (self._defect_growth, "bearing_defect.size")):
            if growth is None:
                continue
            marks = [(growth.onset, "growth onset")] + ([(growth.end, "growth end")] if growth.kind != "step" else [])
            for time, cause in marks:
                if start <= time < stop:
                    self._events.append(Event(
                        time, name, value_text(growth.initial), value_text(growth.final), f"{cause} ({growth.kind})",
                    ))
        self._events.sort(key=lambda e: e.time)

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
        state far from zero rotation keeps its mesh deformation to full precision. The drive keeps
        its state (the speed controller's torque and integral), so a state set in speed mode
        does not also drop the motor's torque.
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
        drive = st[dyn.S_TORQUE], st[dyn.S_INTEGRAL]
        st[:] = 0.0
        st[dyn.S_TORQUE], st[dyn.S_INTEGRAL] = drive
        st[dyn.S_Q : dyn.S_Q + 6] = q_arr
        st[dyn.S_V : dyn.S_V + 6] = v_arr
        r1, r2 = self.params.pinion.base_radius, self.params.gear.base_radius
        st[dyn.S_U] = float(Fraction(r1) * Fraction(q_arr[2]) + Fraction(r2) * Fraction(q_arr[5]))
        self._stale_acceleration = True

    def _refresh_acceleration(self) -> None:
        """Solve q̈ for the present state and torque (a zero-length kernel call)."""
        self._stale_acceleration = False
        status = dyn.newmark_steps(self._state, self._constants, self._code, self._torque, 0.0, 1, self._scale)
        self._check(status)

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
            for count, value in self._profile.segments(first, n_samples, self.sample_period):
                self._apply_profile_value(value)
                parts.append(self._advance_raw(count))
            raw = np.concatenate(parts, axis=1) if parts else self._advance_raw(0)
            if n_samples and self._profile_value() == self._profile.final and self.time > self._profile.end:
                self._profile = None  # done: the torque or set-point stays at its final value
        return self._block(raw, first, n_samples)

    def _block(self, raw: np.ndarray, first: int, n_samples: int) -> SampleBlock:
        """The sample block of the kernel's rows ``raw`` of the ``n_samples`` from sample ``first``
        on: the sensor stage, then the check that every computed channel is finite."""
        out = self._sensors.process(raw, first)
        if self._sensors.oversampling > 1:
            out[0] = (first + np.arange(n_samples)) * self.sample_period
        bad = ~np.isfinite(out)
        if self._sensors.dropped or self._sensors.sparse:
            bad[list(self._sensors.dropped + self._sensors.sparse)] = False  # NaN on purpose where not computed
        if bad.any():
            row, col = (int(i) for i in np.argwhere(bad)[0])
            raise SimulationError(
                f"{self.model} model: the output channel {CHANNELS[row]} is {out[row, col]} at "
                f"t = {(first + col) * self.sample_period:.9g} s (a parameter out of any physical range?)"
            )
        return SampleBlock(out, self.sample_period)

    def _profile_value(self) -> float:
        return self.speed_set_point if self._mode == "speed" else self._torque

    def _apply_profile_value(self, value: float) -> None:
        """Set the profile's torque (re-solving q̈ at a change) or speed set-point."""
        if self._mode == "speed":
            self._constants[dyn.C_SPEED_SET] = value
        elif value != self._torque:
            self._torque = value
            self._stale_acceleration = True

    def _advance_raw(self, n_samples: int) -> np.ndarray:
        """The kernel's rows for the next ``n_samples`` output samples (``oversampling`` each)."""
        call = self._kernel_call(n_samples)
        status, done = dyn.advance(
            self._state, self._constants, self._code, self._torque, call.samples, self._decimation // call.over,
            call.raw, self._index * call.over, self.sample_period / call.over, call.scale, call.fault_values,
            call.fault_slot, call.over, call.defect_values,
        )
        return self._kernel_done(call, status, done)

    def _kernel_call(self, n_samples: int) -> KernelCall:
        """The inputs of the kernel call for the next ``n_samples`` output samples (the speed
        fluctuation's factors drawn, the fault's and defect's schedules), q̈ solved first where
        the torque changed."""
        if self._stale_acceleration:
            self._refresh_acceleration()
        over = self._sensors.oversampling
        raw = np.empty((N_CHANNELS, n_samples * over))
        scale = _EMPTY
        if self._fluctuation is not None and n_samples:
            scale = self._fluctuation.factors(n_samples * over)
            self._scale = float(scale[-1])
        period = self.sample_period / over
        severity, fault_values, slot = self._fault_schedule(n_samples * over, period)
        defect_values = self._defect_schedule(n_samples * over, period)
        return KernelCall(n_samples, over, raw, scale, severity, fault_values, slot, defect_values)

    def _kernel_done(self, call: KernelCall, status: int, done: int) -> np.ndarray:
        """After the kernel call ``call`` (``done`` internal samples, its ``status``): the
        severity row, the growth's events, the sample index; raises on a failed call."""
        call.raw[INDEX["fault_severity"]] = call.severity
        self._growth_events(self._index * self.sample_period, (self._index + call.n_samples) * self.sample_period)
        self._index += done // call.over
        self._check(status)
        return call.raw

    def _fault_schedule(self, n: int, period: float) -> tuple[np.ndarray | float, np.ndarray, int]:
        """(severity at each of the next ``n`` internal samples; the kernel constant over the
        steps after each, set to the severity at their end; its slot) while a growth runs."""
        growth, mapping = self._growth, self._fault_constant
        if growth is None or mapping is None or n == 0:
            return self._severity, _EMPTY, 0
        t = (self._index * self._sensors.oversampling + np.arange(n + 1)) * period
        if t[0] > growth.end:  # grown: the final value for good
            self._constants[mapping.slot] = float(mapping.values(np.array([growth.final]))[0])
            self._severity = growth.final
            self._growth = None
            return self._severity, _EMPTY, 0
        severity = growth.at(t)
        self._severity = float(severity[n])
        return severity[:n], mapping.values(severity[1:]), mapping.slot

    def run(
        self,
        duration: float,
        progress: ProgressCallback | None = None,
        chunk_samples: int | None = None,
        on_block: Callable[[SampleBlock], None] | None = None,
        keep: bool = True,
    ) -> SampleBlock:
        """Advance by ``duration`` seconds and return every sample as one block.

        The run goes in chunks (default: about 5e5 steps each); after each, ``on_block(chunk)``
        (a sink, e.g. the viewer) and ``progress(done, total)`` are called. With ``keep=False``
        the chunks are only handed to ``on_block`` (memory stays bounded) and the block
        returned is empty.
        """
        total = samples_in(duration, self.sample_period)
        chunk = chunk_samples or max(1, int(5e5 / self._decimation))
        blocks = []
        done = 0
        while done < total:
            n = min(chunk, total - done)
            block = self.advance(n)
            if keep:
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


#: The run :func:`gear_signal_levels` measures on, s (the last half counts).
LEVEL_RUN = 0.04


def gear_signal_levels(params: Parameters, model: str | None = None) -> list[float]:
    """The RMS about the mean (m/s²) of each accelerometer row (sensors.ACCELEROMETER_ROWS) of
    the gear signal alone: the same parameters from the steady state (if there is one), no
    background, noise or profile, over the last half of :data:`LEVEL_RUN` s (the reference of
    ``background.snr_db``). Computed once per :class:`LevelInputs` in a process."""
    return list(levels_of(LevelInputs.of(params, params.model if model is None else model)))


@dataclass(frozen=True)
class LevelInputs:
    """What :func:`gear_signal_levels`' reference run reads, compared by ``key``: the ``repr``
    of the parameters (every field, each float to the bit) with ``sensor.seed`` set to 0 where
    no bearing defect draws from it. The seed's other readers are the noise, the background
    and the speed fluctuation, all off in the reference run."""

    key: str
    model: str
    params: Parameters = field(compare=False, hash=False)

    @classmethod
    def of(cls, params: Parameters, model: str) -> LevelInputs:
        read = params
        if params.bearing_defect.type == "none":
            read = replace(params, sensor=replace(params.sensor, seed=0))
        return cls(repr(read), model, params)


@functools.lru_cache(maxsize=64)
def levels_of(inputs: LevelInputs) -> tuple[float, ...]:
    quiet = inputs.params.with_overrides(
        {"background.enabled": False, "sensor.noise_density": 0.0, "profile.type": "none"}
    )
    try:
        reference = Simulator(quiet.with_overrides({"initial.state": "steady"}), inputs.model)
    except ConfigError:  # no steady state (no torsional damping): from the run's own start
        reference = Simulator(quiet, inputs.model)
    block = reference.run(LEVEL_RUN)
    late = block.t >= 0.5 * LEVEL_RUN
    return tuple(float(np.std(block.data[row, late])) for row in ACCELEROMETER_ROWS)

