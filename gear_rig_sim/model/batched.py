"""Simulators of one shape advanced together (:mod:`gear_rig_sim.model.lockstep`).

:class:`SimulatorBatch` holds up to :data:`~gear_rig_sim.model.lockstep.LANES` simulators whose
kernel calls have the same shape (model, Δt, decimation, oversampling, output rate) and
advances them in one call of :func:`~gear_rig_sim.model.lockstep.advance_lanes`; every other
stage (the drive's factors, the fault's schedule, the sensor stage, the checks) is each
simulator's own, so each gets the blocks :meth:`Simulator.advance` gives it, bit for bit.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import TypeVar

import numpy as np

from gear_rig_sim.errors import SimulationError
from gear_rig_sim.model import dynamics as dyn
from gear_rig_sim.model.channels import N_CHANNELS, SampleBlock
from gear_rig_sim.model.lockstep import LANES, advance_lanes
from gear_rig_sim.model.simulator import KernelCall, Simulator

T = TypeVar("T")


def shape_of(sim: Simulator) -> tuple[int, float, float, float, int, int, float]:
    """What the simulators of one batch share: (model code, Δt s, Newmark's β and γ, decimation,
    oversampling, sample period s)."""
    c = sim._constants
    return (sim._code, float(c[dyn.C_DT]), float(c[dyn.C_BETA]), float(c[dyn.C_GAMMA]), sim._decimation,
            sim._sensors.oversampling, sim.sample_period)


class SimulatorBatch:
    """Simulators of one :func:`shape_of` advanced in lock step.

    Args:
        simulators: 1 to LANES simulators of one shape, each at the same sample index.

    A simulator whose advance fails (its kernel status, a non-finite channel) gets its
    :class:`~gear_rig_sim.errors.SimulationError` in place of a block, then and at every later
    :meth:`advance`; the others go on (its failure does not change their samples).
    """

    def __init__(self, simulators: Sequence[Simulator]) -> None:
        if not 1 <= len(simulators) <= LANES:
            raise ValueError(f"a batch holds 1 to {LANES} simulators (got {len(simulators)})")
        shapes = {shape_of(sim) for sim in simulators}
        if len(shapes) > 1:
            raise ValueError(f"the simulators of a batch must have one shape (model, dt, Newmark's beta and "
                             f"gamma, decimation, oversampling, sample period); got {sorted(shapes)}")
        if len({sim.sample_index for sim in simulators}) > 1:
            raise ValueError("the simulators of a batch must be at the same sample index")
        self.simulators = list(simulators)
        self._failed: dict[int, SimulationError] = {}
        #: Newmark steps of the runs taken in the lane loop and by the single-run kernel.
        self.steps_in_lanes = 0
        self.steps_alone = 0

    def advance(self, n_samples: int) -> list[SampleBlock | SimulationError]:
        """The next ``n_samples`` output samples of every simulator (its block, or its error)."""
        if n_samples < 0:
            raise ValueError("n_samples must not be negative")
        live = [i for i in range(len(self.simulators)) if i not in self._failed]
        lockstep = [i for i in live if self.simulators[i]._profile is None]
        results: dict[int, SampleBlock | SimulationError] = dict(self._failed)
        for i in live:
            if i not in lockstep:  # a torque profile splits the call at its changes: on its own
                results[i] = self._own(i, functools.partial(Simulator.advance, n_samples=n_samples))
        calls: dict[int, KernelCall] = {}
        for i in lockstep:  # the kernel call's inputs (q̈ solved first where the torque changed)
            prepared = self._own(i, functools.partial(Simulator._kernel_call, n_samples=n_samples))
            if isinstance(prepared, SimulationError):
                results[i] = prepared
            else:
                calls[i] = prepared
        if calls:
            results.update(self._advance_together(calls, n_samples))
        return [results[i] for i in range(len(self.simulators))]

    def _own(self, i: int, step: Callable[[Simulator], T]) -> T | SimulationError:
        """``step`` of simulator ``i``, or its SimulationError (kept: the simulator is failed)."""
        try:
            return step(self.simulators[i])
        except SimulationError as error:
            self._failed[i] = error
            return error

    def _advance_together(
        self, prepared: dict[int, KernelCall], n_samples: int
    ) -> dict[int, SampleBlock | SimulationError]:
        lanes = list(prepared)
        sims = [self.simulators[i] for i in lanes]
        first = sims[0].sample_index
        calls = [prepared[i] for i in lanes]
        states = np.array([sim._state for sim in sims])
        width = max(sim._constants.size for sim in sims)  # the potential-energy stiffness's tables make it longer
        constants = np.zeros((len(sims), width))
        for row, sim in zip(constants, sims, strict=True):
            row[: sim._constants.size] = sim._constants
        torques = np.array([sim._torque for sim in sims])
        samples = calls[0].samples
        raws = np.empty((len(sims), N_CHANNELS, samples))
        scales = _rows([call.scale for call in calls], samples, 1.0)
        slots = np.array([call.fault_slot for call in calls], dtype=np.int64)
        fault_values = _rows([call.fault_values for call in calls], samples,
                             [sim._constants[call.fault_slot] for sim, call in zip(sims, calls, strict=True)])
        defect_values = _rows([call.defect_values for call in calls], samples,
                              [sim._constants[dyn.C_DEFECT_DUTY] for sim in sims])
        over = calls[0].over
        status, _, _, alone = advance_lanes(
            states, constants, sims[0]._code, torques, samples, sims[0]._decimation // over, raws, first * over,
            sims[0].sample_period / over, scales, fault_values, slots, over, defect_values,
        )
        if status != dyn.OK:  # one run failed: each run again on its own from the same start
            self.steps_alone += samples * (sims[0]._decimation // over) * len(sims)
            for call in calls:
                call.raw[:] = np.nan
            return {i: self._own(i, functools.partial(_alone, call=call, first=first))
                    for i, call in zip(lanes, calls, strict=True)}
        total = samples * (sims[0]._decimation // over) * len(sims)
        self.steps_alone += alone
        self.steps_in_lanes += total - alone
        results: dict[int, SampleBlock | SimulationError] = {}
        for i, sim, call, raw, state, values in zip(lanes, sims, calls, raws, states, constants, strict=True):
            sim._state[:] = state
            sim._constants[:] = values[: sim._constants.size]
            call.raw[:] = raw
            results[i] = self._own(i, functools.partial(_finish, call=call, status=dyn.OK, done=samples, first=first))
        return results


def _finish(sim: Simulator, call: KernelCall, status: int, done: int, first: int) -> SampleBlock:
    """The block of ``sim``'s kernel call ``call`` from sample ``first`` (``done`` internal
    samples, its ``status``)."""
    return sim._block(sim._kernel_done(call, status, done), first, call.n_samples)


def _alone(sim: Simulator, call: KernelCall, first: int) -> SampleBlock:
    """The single-run kernel's call ``call`` of ``sim`` (its state not yet advanced) and its block."""
    status, done = dyn.advance(
        sim._state, sim._constants, sim._code, sim._torque, call.samples, sim._decimation // call.over, call.raw,
        first * call.over, sim.sample_period / call.over, call.scale, call.fault_values, call.fault_slot,
        call.over, call.defect_values,
    )
    return _finish(sim, call, status, done, first)


def _rows(values: list[np.ndarray], samples: int, fill: float | list[float]) -> np.ndarray:
    """The per-run arrays ``values`` (each empty or of ``samples``) as the rows of one (K,
    ``samples``) array, an empty one filled with ``fill`` (its run's unchanged value); (K, 0)
    where every one is empty."""
    if all(value.size == 0 for value in values):
        return np.empty((len(values), 0))
    fills = fill if isinstance(fill, list) else [fill] * len(values)
    return np.array([value if value.size else np.full(samples, f) for value, f in zip(values, fills, strict=True)])
