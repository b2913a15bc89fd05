"""The computations behind the viewer's Diagnosis tab, as plain functions on one window of samples.

* :func:`whole_revolutions`: the samples of a window that span whole revolutions of a shaft, so
  that every shaft order, and the mesh frequency with it, falls on a bin of the spectrum.
* :func:`amplitude_spectrum`: the Hann-windowed one-sided amplitude spectrum (a tone on a bin
  reads its amplitude).
* :func:`markers`: the mesh frequency, its harmonics and their ± shaft-order sidebands at the
  present speed.
* :func:`spectrogram_column`: one column of the scrolling spectrogram, dB, pooled to a few rows.
* :func:`order_view`: the order spectrum, one averaged revolution and its residual, from the
  band-limited TSA of :mod:`gear_rig_sim.diagnosis.synchronous`.
* :func:`rms`; :func:`indicator_values`: FM4, NA4 (against a healthy reference) and SER, from
  :mod:`gear_rig_sim.diagnosis.indicators`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from gear_rig_sim.diagnosis import indicators as ind
from gear_rig_sim.diagnosis.synchronous import (
    AngleResampler,
    difference_signal,
    order_amplitudes,
    residual_signal,
)

TWO_PI = 2.0 * math.pi
#: Grid points per revolution of the TSA: orders up to 128 (over six mesh orders of a 20-tooth
#: pinion), at a quarter of the cost of the alias-free default.
TSA_POINTS = 256
#: Most revolutions averaged per update (the last ones of the window): bounds the cost.
TSA_REVOLUTIONS = 5


@dataclass(frozen=True)
class Spectrum:
    """A one-sided amplitude spectrum: ``frequency`` (Hz) and ``amplitude`` (signal units, peak)."""

    frequency: np.ndarray
    amplitude: np.ndarray

    @property
    def resolution(self) -> float:
        """Bin spacing, Hz."""
        return float(self.frequency[1] - self.frequency[0])


@dataclass(frozen=True)
class Marker:
    """A frequency of interest: ``label`` (e.g. ``2 f_m + f_s``) and ``frequency`` (Hz)."""

    label: str
    frequency: float


@dataclass(frozen=True)
class OrderView:
    """The order domain of one window: ``orders`` 0 … P/2 and their ``amplitudes``; the TSA
    (``average``) and its ``residual`` over one revolution at ``angle`` (deg)."""

    orders: np.ndarray
    amplitudes: np.ndarray
    angle: np.ndarray
    average: np.ndarray
    residual: np.ndarray
    difference: np.ndarray
    mesh_order: int


def whole_revolutions(theta: np.ndarray) -> slice:
    """The samples from the first to the last crossing of a whole revolution (θ = 2πk, rad) in
    ``theta`` (either sense of rotation); an empty slice when there are not two crossings."""
    angle = np.asarray(theta, dtype=float)
    if angle.size < 2:
        return slice(0, 0)
    if angle[-1] < angle[0]:
        angle = -angle
    turns = np.floor(angle / TWO_PI)
    crossed = np.flatnonzero(np.diff(turns) > 0) + 1  # first sample of each new revolution
    if crossed.size < 2:
        return slice(0, 0)
    return slice(int(crossed[0]), int(crossed[-1]))


def amplitude_spectrum(signal: np.ndarray, sample_rate: float) -> Spectrum:
    """The one-sided amplitude spectrum of ``signal`` (sampled at ``sample_rate`` Hz), mean
    removed, Hann-windowed (periodic) and scaled so that a sinusoid on a bin reads its amplitude."""
    x = np.asarray(signal, dtype=float)
    if x.size < 4:
        raise ValueError("a spectrum needs at least 4 samples")
    window = 0.5 - 0.5 * np.cos(TWO_PI * np.arange(x.size) / x.size)  # periodic Hann: a bin's tone leaks into ±1 only
    amplitude = np.abs(np.fft.rfft((x - x.mean()) * window)) * 2.0 / float(np.sum(window))
    return Spectrum(np.fft.rfftfreq(x.size, 1.0 / sample_rate), amplitude)


def markers(shaft_speed: float, teeth: int, harmonics: int = 3, sidebands: int = 1) -> list[Marker]:
    """The mesh frequency f_m = N f_s of a shaft turning at ``shaft_speed`` rad/s with ``teeth``
    teeth, its ``harmonics`` first multiples and their sidebands k f_m ± j f_s, j = 1 … ``sidebands``
    (f_s = |ω| / 2π, Hz)."""
    shaft = abs(shaft_speed) / TWO_PI
    mesh = teeth * shaft
    found: list[Marker] = []
    for k in range(1, harmonics + 1):
        name = "f_m" if k == 1 else f"{k} f_m"
        found.append(Marker(name, k * mesh))
        for j in range(1, sidebands + 1):
            side = "f_s" if j == 1 else f"{j} f_s"
            found.append(Marker(f"{name} - {side}", k * mesh - j * shaft))
            found.append(Marker(f"{name} + {side}", k * mesh + j * shaft))
    return found


def spectrogram_column(spectrum: Spectrum, top: float, rows: int) -> np.ndarray:
    """One spectrogram column: ``spectrum`` from 0 to ``top`` Hz max-pooled into ``rows`` rows
    of equal width, in dB re 1 (signal units); row 0 is 0 Hz."""
    edges = np.linspace(0.0, top, rows + 1)
    end = max(1, int(np.searchsorted(spectrum.frequency, top, side="right")))
    starts = np.clip(np.searchsorted(spectrum.frequency, edges[:-1]), 0, end - 1)
    column = np.maximum.reduceat(spectrum.amplitude[:end], starts)  # each row's largest line (at least one)
    result: np.ndarray = 20.0 * np.log10(np.maximum(column, 1e-12))
    return result


def order_view(
    signal: np.ndarray, theta: np.ndarray, mesh_order: int, points: int = TSA_POINTS,
    revolutions: int = TSA_REVOLUTIONS,
) -> OrderView:
    """The TSA of ``signal`` over at most the last ``revolutions`` whole revolutions of
    ``theta`` (rad), on ``points`` points per revolution (band-limited, nothing folds), with
    its order spectrum, residual and difference signals for ``mesh_order`` teeth.

    Raises:
        ValueError: the window holds no whole revolution clear of the resampling filter.
    """
    angle = np.asarray(theta, dtype=float)
    x = np.asarray(signal, dtype=float)
    span = np.abs(angle - angle[-1])
    # revolutions + 2 turns back: the filter's support and a partial revolution at either end
    start = int(np.searchsorted(-span, -TWO_PI * (revolutions + 2))) if span[0] > TWO_PI * (revolutions + 2) else 0
    resampler = AngleResampler(angle[start:], points)
    average = resampler.average(x[start:])
    amplitudes = order_amplitudes(average)
    return OrderView(
        orders=np.arange(amplitudes.size, dtype=float),
        amplitudes=amplitudes,
        angle=np.arange(points) * 360.0 / points,
        average=average,
        residual=residual_signal(average, mesh_order),
        difference=difference_signal(average, mesh_order),
        mesh_order=mesh_order,
    )


def rms(signal: np.ndarray) -> float:
    """The RMS of ``signal`` about its mean (signal units)."""
    x = np.asarray(signal, dtype=float)
    return float(np.sqrt(np.mean((x - x.mean()) ** 2)))


@dataclass(frozen=True)
class Indicators:
    """Condition indicators of one TSA: FM4 of the difference signal, NA4 of the residual
    against the healthy reference, SER of the TSA."""

    fm4: float
    na4: float
    ser: float


def indicator_values(view: OrderView, reference: Sequence[np.ndarray] = ()) -> Indicators:
    """:class:`Indicators` of an :class:`OrderView`; NA4 is normalized by the residuals of
    ``reference`` (the run's healthy first seconds) and the present one. An indicator that is
    undefined (a constant signal) is NaN."""

    def guarded(compute: Callable[[], float]) -> float:
        try:
            return float(compute())
        except ValueError:
            return math.nan

    return Indicators(
        fm4=guarded(lambda: ind.fm4(view.difference)),
        na4=guarded(lambda: ind.na4(view.residual, reference)),
        ser=guarded(lambda: ind.sideband_energy_ratio(view.average, view.mesh_order)),
    )


__all__ = [
    "TSA_POINTS",
    "TSA_REVOLUTIONS",
    "Indicators",
    "Marker",
    "OrderView",
    "Spectrum",
    "amplitude_spectrum",
    "indicator_values",
    "markers",
    "order_view",
    "rms",
    "spectrogram_column",
    "whole_revolutions",
]
