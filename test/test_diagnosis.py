"""The diagnosis indicators against synthetic signals whose values are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_rig_sim.diagnosis.indicators import envelope_spectrum, fm0, fm4, kurtosis, na4, sideband_energy_ratio
from gear_rig_sim.diagnosis.synchronous import (
    AngleResampler,
    difference_signal,
    envelope_signal,
    order_amplitudes,
    resampling,
    residual_signal,
    synchronous_average,
)

POINTS = 256
TEETH = 20


def test_tsa_keeps_the_shaft_locked_part_at_a_varying_speed_and_averages_the_rest_away() -> None:
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 2.0, 400_001)
    theta = 2 * math.pi * (20.0 * t + 5.0 * t**2)  # a run-up, 20 → 40 rev/s
    locked = np.sin(TEETH * theta) + 0.3 * np.cos(3 * theta)
    tone = np.sin(2 * math.pi * 777.0 * t)  # asynchronous: its shaft order sweeps 38.9 → 19.4
    noise = rng.standard_normal(t.size)
    signal = locked + tone + noise
    plan = resampling(theta, POINTS)
    tsa = synchronous_average(signal, theta, POINTS)
    phi = 2 * math.pi * np.arange(POINTS) / POINTS
    expected = np.sin(TEETH * phi) + 0.3 * np.cos(3 * phi)
    # The TSA is linear: the locked part comes back (within the pass band's ripple), and what is
    # left of the noise and of the tone adds to it.
    parts = [synchronous_average(part, theta, POINTS) for part in (locked, tone, noise)]
    np.testing.assert_allclose(tsa, sum(parts), atol=1e-9)
    np.testing.assert_allclose(parts[0], expected, atol=1e-3)
    # white noise of unit variance through a low-pass at 0.9 of the cut-off keeps 2 (0.9 f_c) of
    # its power, then the average over the revolutions divides it by their number
    kept = 2.0 * 0.9 * plan.cutoff
    assert float(np.std(synchronous_average(noise, theta, POINTS))) == pytest.approx(
        math.sqrt(kept / plan.revolutions), rel=0.1
    )
    assert float(np.std(synchronous_average(tone, theta, POINTS))) < 0.2 * float(np.std(tone))
    amplitudes = order_amplitudes(tsa)
    assert amplitudes[TEETH] == pytest.approx(1.0, abs=0.02) and amplitudes[3] == pytest.approx(0.3, abs=0.02)
    reverse = synchronous_average(signal[::-1], -theta[::-1], POINTS)  # the shaft turning the other way
    assert reverse.shape == (POINTS,)
    with pytest.raises(ValueError, match="whole"):
        synchronous_average(signal[:100], theta[:100], POINTS)
    with pytest.raises(ValueError, match="increase strictly"):
        synchronous_average(signal, np.concatenate([theta[:10], theta[9:-1]]), POINTS)


def _record(
    order: float, shaft: float = 40.0, rate: float = 50_000.0, seconds: float = 0.6
) -> tuple[np.ndarray, np.ndarray]:
    """(signal, θ): a unit shaft order ``order`` sampled at ``rate`` Hz, the shaft at ``shaft``
    rev/s speeding up by 1 %/s."""
    t = np.arange(int(seconds * rate)) / rate
    theta = 2 * math.pi * shaft * (t + 0.005 * t**2)
    return np.cos(order * theta + 0.3), theta


def test_an_order_above_half_the_points_is_removed_not_folded() -> None:
    """With P = 256, order 200 lies above P/2: linear interpolation onto the grid folds it onto
    order 56 at full amplitude; the band-limited TSA removes it and keeps order 20."""
    points = 256
    high, theta = _record(200.0)
    mesh, _ = _record(float(TEETH))
    tsa = order_amplitudes(synchronous_average(high + mesh, theta, points))
    assert tsa[TEETH] == pytest.approx(1.0, rel=0.01)
    assert np.max(np.delete(tsa, TEETH)) < 0.01
    start = 2 * math.pi * math.ceil(theta[0] / (2 * math.pi))
    revolutions = int((theta[-1] - start) // (2 * math.pi))
    grid = start + 2 * math.pi * np.arange(revolutions * points) / points
    folded = order_amplitudes(np.interp(grid, theta, high).reshape(revolutions, points).mean(axis=0))
    assert folded[points - 200] > 0.5  # what the test guards against


def test_an_order_near_the_sampled_nyquist_does_not_fold() -> None:
    """0.45 f_s: between the default band (0.4 f_s) and the Nyquist frequency. The points chosen
    hold every order the samples hold, so with the whole band kept it stays at its own order, and
    by default it is filtered out; either way no other order gets 1 % of it."""
    samples_per_revolution = 50_000.0 / 40.0
    order = round(0.45 * samples_per_revolution)
    signal, theta = _record(float(order))
    whole = order_amplitudes(synchronous_average(signal, theta, bandwidth=0.5))
    assert whole.size - 1 >= samples_per_revolution / 2  # P/2 at least the Nyquist order
    assert np.max(np.delete(whole, order)) < 0.01
    assert whole[order] > 0.3  # in the filter's transition band, attenuated, not moved
    default = order_amplitudes(synchronous_average(signal, theta))
    assert np.max(default) < 0.01


def test_a_pure_mesh_order_reads_its_amplitude() -> None:
    for points in (None, 512, 4096):
        signal, theta = _record(float(TEETH))
        amplitudes = order_amplitudes(synchronous_average(2.5 * signal, theta, points))
        assert amplitudes[TEETH] == pytest.approx(2.5, rel=0.01), points
        assert np.max(np.delete(amplitudes, TEETH)) < 0.01 * 2.5, points


def test_fm4_of_the_tsa_of_gaussian_noise_is_three_within_its_sampling_spread() -> None:
    """White noise through the TSA and the difference signal stays Gaussian: FM4 = 3. The
    sample kurtosis of N Gaussian values correlated as ρ(k) has the variance (24/N) Σ ρ(k)⁴
    (Bartlett); for noise that fills n orders of the P/2 the grid holds, Σ ρ⁴ = (2/3)(P/2n),
    so the standard error is √(8/n), with n ≈ 0.9 f_c S orders (f_c the filter's cut-off,
    S samples per revolution)."""
    rate, shaft = 50_000.0, 40.0
    t = np.arange(int(0.6 * rate)) / rate
    theta = 2 * math.pi * shaft * t
    resampler = AngleResampler(theta)
    orders = 0.9 * resampler.plan.cutoff * resampler.plan.slowest
    standard_error = math.sqrt(8.0 / orders)
    values = [
        fm4(difference_signal(resampler.average(np.random.default_rng(seed).standard_normal(t.size)), TEETH))
        for seed in range(24)
    ]
    assert all(abs(v - 3.0) < 4.0 * standard_error for v in values), values
    assert abs(float(np.mean(values)) - 3.0) < 4.0 * standard_error / math.sqrt(len(values))
    assert float(np.std(values, ddof=1)) == pytest.approx(standard_error, rel=0.4)


def test_one_impulse_per_revolution_gives_the_closed_form_kurtosis() -> None:
    """A Gaussian pulse of width σ once per revolution (narrow against the revolution, wide
    against the grid, so band-limited well inside the pass band): with a = σ/√(2π) its
    moments are E[xⁿ] = a/√n per revolution, whence the kurtosis in closed form."""
    sigma = 2 * math.pi / 100.0
    rate, shaft = 50_000.0, 40.0
    t = np.arange(int(0.6 * rate)) / rate
    theta = 2 * math.pi * shaft * (t + 0.005 * t**2)
    offset = np.mod(theta - 1.0 + math.pi, 2 * math.pi) - math.pi  # angle from the pulse, in [-π, π)
    pulse = np.exp(-0.5 * (offset / sigma) ** 2)
    a = sigma / math.sqrt(2 * math.pi)
    moments = {n: a / math.sqrt(n) for n in (1, 2, 3, 4)}
    variance = moments[2] - a * a
    fourth = moments[4] - 4 * a * moments[3] + 6 * a * a * moments[2] - 3 * a**4
    tsa = synchronous_average(pulse, theta)
    assert kurtosis(tsa) == pytest.approx(fourth / variance**2, rel=1e-3)


def test_the_tsa_refuses_bad_points_and_bands() -> None:
    signal, theta = _record(float(TEETH))
    for points in (4, 1 << 20):
        with pytest.raises(ValueError, match="points"):
            synchronous_average(signal, theta, points)
    for bandwidth in (0.0, 0.6):
        with pytest.raises(ValueError, match="bandwidth"):
            synchronous_average(signal, theta, bandwidth=bandwidth)
    with pytest.raises(ValueError, match="finite"):
        synchronous_average(np.full(theta.size, np.nan), theta)


def test_residual_and_difference_signals_remove_their_orders() -> None:
    phi = 2 * math.pi * np.arange(POINTS) / POINTS
    mesh = np.sin(TEETH * phi) + 0.5 * np.sin(2 * TEETH * phi)
    sidebands = 0.2 * np.sin((TEETH - 1) * phi) + 0.2 * np.sin((TEETH + 1) * phi)
    other = 0.05 * np.sin(7 * phi)
    tsa = 3.0 + 0.4 * np.cos(phi) + mesh + sidebands + other
    np.testing.assert_allclose(residual_signal(tsa, TEETH), sidebands + other, atol=1e-12)
    np.testing.assert_allclose(difference_signal(tsa, TEETH), other, atol=1e-12)


def test_fm0_and_sideband_energy_ratio_of_known_spectra() -> None:
    phi = 2 * math.pi * np.arange(POINTS) / POINTS
    assert fm0(2.5 * np.sin(TEETH * phi), TEETH) == pytest.approx(2.0)  # peak-to-peak 2A over A
    tsa = np.sin(TEETH * phi) + 0.1 * np.sin((TEETH - 1) * phi) + 0.1 * np.sin((TEETH + 2) * phi)
    assert sideband_energy_ratio(tsa, TEETH) == pytest.approx(0.2)
    assert sideband_energy_ratio(tsa, TEETH, count=1) == pytest.approx(0.1)


def test_fm4_of_gaussian_noise_is_three() -> None:
    noise = np.random.default_rng(2).standard_normal(200_000)
    assert fm4(noise) == pytest.approx(3.0, abs=0.05)
    assert kurtosis(np.sin(np.linspace(0, 200 * math.pi, 100_000, endpoint=False))) == pytest.approx(1.5, abs=1e-3)
    with pytest.raises(ValueError, match="constant"):
        kurtosis(np.ones(10))


def test_na4_of_a_periodic_impulse_train_and_its_normalization() -> None:
    n, period = 1000, 50  # an impulse every 50 samples: 20 of 1000 samples are 1
    train = np.zeros(n)
    train[::period] = 1.0
    p = 1.0 / period
    # Bernoulli(p) moments: variance p(1-p), fourth central moment p(1-p)(1 - 3p + 3p²)
    expected = (1 - 3 * p + 3 * p * p) / (p * (1 - p))
    assert na4(train) == pytest.approx(expected, rel=1e-12)
    assert na4(train) == pytest.approx(kurtosis(train))
    # normalized by a history of quieter records (half the amplitude: a quarter of the variance)
    quiet = [0.5 * train, 0.5 * train, 0.5 * train]
    mean_variance = (3 * 0.25 + 1.0) / 4
    assert na4(train, quiet) == pytest.approx(expected / mean_variance**2, rel=1e-12)


def test_envelope_spectrum_finds_the_modulation() -> None:
    rate, f_mod, f_carrier, depth = 20_000.0, 25.0, 3_000.0, 0.4
    t = np.arange(40_000) / rate
    signal = (1.0 + depth * np.cos(2 * math.pi * f_mod * t)) * np.cos(2 * math.pi * f_carrier * t)
    freqs, amplitudes = envelope_spectrum(signal, rate, band=(2_000.0, 4_000.0))
    assert freqs[np.argmax(amplitudes)] == pytest.approx(f_mod)
    assert amplitudes.max() == pytest.approx(depth, rel=1e-3)


def test_envelope_signal_of_an_amplitude_modulated_mesh_order() -> None:
    phi = 2 * math.pi * np.arange(POINTS) / POINTS
    modulation = 1.0 + 0.5 * np.cos(phi - 0.4)
    tsa = modulation * np.cos(TEETH * phi) + 0.7 * np.cos(2 * TEETH * phi)  # the second harmonic lies outside the band
    np.testing.assert_allclose(envelope_signal(tsa, TEETH), modulation, atol=1e-12)
