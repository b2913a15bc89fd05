"""Output channels: names, units, meanings and order of one output sample (the contract of
docs/interfaces.md).

A sample block is an array of shape ``(len(CHANNELS), n_samples)``: one row per channel, in
this order, SI units and radians (the first 22 are the original contract; later channels are
appended at the end). The same order is the CSV header, the NPZ keys, the label of
``~/signals`` dim[0] and the MCAP dataset columns.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gear_rig_sim.errors import ConfigError

_SENSOR = "the point fixed to the pinion at sensor.radius from its centre, interval-mean acceleration"
#: (name, unit, meaning) of every channel, in order.
CHANNEL_TABLE: tuple[tuple[str, str, str], ...] = (
    ("t", "s", "simulation time of the sample"),
    ("x1", "m", "pinion centre displacement, x (q1)"),
    ("y1", "m", "pinion centre displacement, y (q2)"),
    ("theta1", "rad", "pinion rotation, total (q3)"),
    ("x2", "m", "gear centre displacement from (d, 0), x (q4)"),
    ("y2", "m", "gear centre displacement, y (q5)"),
    ("theta2", "rad", "gear rotation, total (q6)"),
    ("dx1", "m/s", "velocity of x1"),
    ("dy1", "m/s", "velocity of y1"),
    ("dtheta1", "rad/s", "pinion speed"),
    ("dx2", "m/s", "velocity of x2"),
    ("dy2", "m/s", "velocity of y2"),
    ("dtheta2", "rad/s", "gear speed"),
    ("accel_x", "m/s^2", f"{_SENSOR}, fixed frame x"),
    ("accel_y", "m/s^2", f"{_SENSOR}, fixed frame y"),
    ("accel_t", "m/s^2", f"{_SENSOR}, tangential in the pinion's frame (a body-mounted accelerometer)"),
    ("accel_r", "m/s^2", f"{_SENSOR}, radial in the pinion's frame (centripetal included)"),
    ("pressure_angle", "rad", "pressure angle α (eq. 3; constant in the previous and torsional models)"),
    ("contact_ratio", "", "contact ratio m_p (eq. 6)"),
    ("mesh_deformation", "m", "mesh deformation δ (eq. 5, eq. 30 or eq. 37's R1θ1 + R2θ2)"),
    ("mesh_stiffness", "N/m", "mesh stiffness k_m of the last (part-)step"),
    ("mesh_force", "N", "mesh force k_m δ + c_m δ̇ (compressive positive)"),
    ("contact_state", "", "1 drive flank, 0 separated, -1 back flank (always 1 without backlash)"),
    ("tachometer", "", "1 in the first sample after the pinion passes θ1 = 2πk, else 0"),
    ("drive_torque", "N m", "drive torque M on the pinion applied in the last step (speed mode: the controller's)"),
    ("brake_torque", "N m", "the brake's torque Q2 on the gear, against its rotation"),
    ("accel_housing_x", "m/s^2", "the housing accelerometer at the pinion bearing (gear_rig_sim.model.housing), x"),
    ("accel_housing_y", "m/s^2", "the housing accelerometer, y"),
    ("fault_severity", "", "the fault's severity in force: crack depth or chip fraction, pitting depth in m; 0 "
     "without a fault"),
)
#: Channel names, in order, with their units.
CHANNEL_UNITS: dict[str, str] = {name: unit for name, unit, _ in CHANNEL_TABLE}

CHANNELS: tuple[str, ...] = tuple(CHANNEL_UNITS)
N_CHANNELS = len(CHANNELS)
#: The original contract's channels: the first 22 (``output.channels: contract``).
CONTRACT_CHANNELS = 22

#: Row index of each channel in a sample block.
INDEX: dict[str, int] = {name: i for i, name in enumerate(CHANNELS)}


@dataclass(frozen=True)
class SampleBlock:
    """Consecutive output samples: ``data[channel, sample]``, rows in :data:`CHANNELS` order."""

    data: np.ndarray
    sample_period: float  #: s

    channels: tuple[str, ...] = CHANNELS

    def __len__(self) -> int:
        return int(self.data.shape[1])

    @property
    def t(self) -> np.ndarray:
        """Sample times, s."""
        times: np.ndarray = self.data[0]
        return times

    def column(self, name: str) -> np.ndarray:
        """One channel's samples (a view)."""
        try:
            row: np.ndarray = self.data[INDEX[name]]
            return row
        except KeyError:
            raise KeyError(f"no channel {name!r}; channels: {', '.join(CHANNELS)}") from None

    @property
    def end_time(self) -> float:
        """Time of the sample that would follow this block, s."""
        if len(self) == 0:
            return math.nan
        return float(self.data[0, -1] + self.sample_period)

    @staticmethod
    def concatenate(blocks: Sequence[SampleBlock]) -> SampleBlock:
        """Join consecutive blocks into one."""
        if not blocks:
            raise ValueError("no blocks to concatenate")
        return SampleBlock(np.concatenate([b.data for b in blocks], axis=1), blocks[0].sample_period)


def samples_in(duration: float, sample_period: float) -> int:
    """Number of output samples in ``duration`` s (rounded to the nearest whole sample)."""
    if not (math.isfinite(duration) and duration >= 0.0):
        raise ConfigError("duration", f"must be a finite, non-negative number of seconds (got {duration})")
    return int(round(duration / sample_period))
