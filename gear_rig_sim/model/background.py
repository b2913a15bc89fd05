"""Background: what a measured rig's accelerometers pick up besides the gear pair.

Two seeded sources, added to every accelerometer channel (the pinion sensor's four and the
housing's two) at the internal sample rate, before the anti-alias filter, like the sensor noise:

* broadband background: white Gaussian noise whose RMS is the channel's gear-signal RMS over
  10^(SNR/20), ``background.snr_db`` (the other machine elements, the structure, the
  electrical pick-up of a test bench, lumped);
* the harmonics 1 … n of another shaft at ``background.shaft_frequency`` (a motor, a fan), of
  equal amplitude, random phases, their total RMS ``background.shaft_level`` times the gear
  signal's.

The gear-signal RMS of each channel (about its mean) is measured once, on a short run of the
same parameters from the steady state with background and noise off
(:func:`gear_rig_sim.model.simulator.gear_signal_levels`), so the background follows the run's
speed and load and a dataset can be made at a chosen difficulty. The SNR holds in the output
samples: with the anti-alias filter (``sensor.oversampling`` > 1) the broadband draws are
raised by the filter's white-noise gain. Draws come from
``numpy.random.default_rng([sensor.seed, 2])``, sample by sample, so a record does not depend on
how it is cut into blocks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gear_rig_sim.model.channels import INDEX
from gear_rig_sim.model.sections import Background


class BackgroundSource:
    """The background of consecutive blocks of internal samples.

    Args:
        settings: the ``background.*`` parameters.
        levels: the gear-signal RMS of each row of ``rows`` (m/s²).
        rows: the accelerometer rows of a sample block.
        seed: ``sensor.seed``.
    """

    def __init__(self, settings: Background, levels: Sequence[float], rows: Sequence[int], seed: int) -> None:
        self.rows = list(rows)
        self.sigma = np.asarray(levels, dtype=float) / 10.0 ** (settings.snr_db / 20.0)  #: m/s² per row
        self._rng = np.random.default_rng([seed, 2])
        n = settings.shaft_harmonics
        self.harmonics = (
            settings.shaft_frequency * np.arange(1, n + 1) if settings.shaft_frequency > 0.0 else np.zeros(0)
        )  #: Hz
        #: amplitude of each harmonic per row, m/s²
        self.amplitude = settings.shaft_level * np.asarray(levels, dtype=float) * math.sqrt(2.0 / n)
        self.phases = self._rng.uniform(0.0, 2.0 * math.pi, (len(self.rows), self.harmonics.size))

    def filtered_by(self, noise_gain: float) -> None:
        """The anti-alias filter passes white noise with the RMS gain ``noise_gain`` (√Σh²):
        raise the broadband draws by its inverse, so the SNR holds in the output band."""
        self.sigma = self.sigma / noise_gain

    def add(self, raw: np.ndarray) -> None:
        """Add the background to the accelerometer rows of ``raw[channel, internal sample]``."""
        n = raw.shape[1]
        raw[self.rows] += self.sigma[:, None] * self._rng.standard_normal((n, len(self.rows))).T
        if self.harmonics.size:
            t = raw[INDEX["t"]]
            angle = 2.0 * math.pi * self.harmonics[None, :] * t[:, None]  # (sample, harmonic)
            for i, row in enumerate(self.rows):
                raw[row] += self.amplitude[i] * np.sin(angle + self.phases[i]).sum(axis=1)


__all__ = ["BackgroundSource"]
