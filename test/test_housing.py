"""The housing accelerometer: the SDOF housing's transfer function, and the channels in a run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_rig_sim.model.housing import HousingSensor, transfer_function
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.ros.params_file import load_params


@pytest.mark.parametrize("frequency", [200.0, 1000.0, 2900.0, 3000.0, 8000.0])
def test_harmonic_bearing_force_gives_the_sdof_transfer_function(frequency: float) -> None:
    """A bearing force F sin ωt (k1 x1 + c1 ẋ1 of a harmonic x1) gives |H| F in amplitude and
    arg H in phase after the transient, within 1 %, H = -ω²/(k_h - m_h ω² + iω c_h)."""
    params = load_params(None, {})
    rate = 200_000.0
    k1, c1 = params.pinion.bearing_stiffness, params.pinion.radial_damping
    sensor = HousingSensor(params.housing, 1.0 / rate, k1, c1)
    t = np.arange(40_000) / rate  # 0.2 s: the transient (time constant 1/(ζω) ≤ 16 ms) dies out
    omega = 2 * math.pi * frequency
    x = 1e-6 * np.sin(omega * t)
    dx = 1e-6 * omega * np.cos(omega * t)
    halves = [sensor.accelerations(x[s], dx[s], 0 * x[s], 0 * dx[s]) for s in (slice(0, 20_000), slice(20_000, None))]
    ax = np.concatenate([h[0] for h in halves])  # two blocks: the state carries over
    force = k1 * x + c1 * dx
    late = t > 0.1
    basis = np.exp(1j * omega * t[late])
    response = 2 * np.mean(ax[late] * basis.conj())
    forcing = 2 * np.mean(force[late] * basis.conj())
    h = transfer_function(params.housing, frequency)
    assert abs(response / forcing) == pytest.approx(abs(h), rel=0.01)
    assert np.angle(response / forcing / h) == pytest.approx(0.0, abs=0.01)
    assert np.all(halves[0][1] == 0.0)  # no force in y, no motion


def test_transfer_function_limits() -> None:
    housing = load_params(None, {}).housing
    assert abs(transfer_function(housing, 1e-3)) < 1e-12  # a static force only deflects the housing
    assert abs(transfer_function(housing, 1e6)) == pytest.approx(1 / housing.mass, rel=1e-4)  # mass line
    assert abs(transfer_function(housing, housing.frequency)) == pytest.approx(
        1 / (2 * housing.damping_ratio * housing.mass), rel=1e-9
    )


def test_the_housing_channels_follow_the_bearing_force_in_a_run() -> None:
    block = Simulator(load_params(None, {"initial.state": "steady"})).run(0.05)
    ax, ay = block.column("accel_housing_x"), block.column("accel_housing_y")
    assert abs(ax.mean()) < 0.05 * ax.std() and abs(ay.mean()) < 0.05 * ay.std()  # no DC: a static force
    # the mesh's dynamic bearing force, through a 2 kg housing: about 0.3 m/s² RMS at Table 1,
    # whose soft bearings (k1 = 1e6 N/m, a 570 Hz mode) isolate the housing from the 990 Hz mesh
    assert 0.05 < ay.std() < 10.0
    torsional = Simulator(load_params(None, {"initial.state": "steady", "model": "torsional"})).run(0.01)
    assert np.all(torsional.column("accel_housing_x") == 0.0)  # no translation, no bearing force
