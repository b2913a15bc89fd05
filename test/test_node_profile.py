"""The live rig follows a torque profile from its parameters; a torque command ends it.

In-process, against the fake transport of ``test_node`` (a hand-driven clock): the drive torque
of every sample is checked against the profile, by sample index (50 kHz output).
"""

from __future__ import annotations

import logging

import numpy as np
import pytest
from test_node import RATE, RecordingSink, _rig

from gear_rig_sim.messages import interface as m
from gear_rig_sim.model.channels import INDEX


def _torque(sink: RecordingSink) -> np.ndarray:
    """The drive torque of every sample the rig made, in order (sample k at k / RATE s)."""
    return np.concatenate([block[INDEX["drive_torque"]] for block in sink.blocks])


def test_rig_follows_a_ramp_and_a_command_ends_it() -> None:
    rig, transport, sink = _rig(**{
        "load.drive_torque": 20.0, "profile.type": "ramp", "profile.start": 0.0,
        "profile.duration": 0.04, "profile.torque": 40.0,
    })
    for _ in range(2):
        transport.time += 0.01
        rig.tick()
    assert rig.sim.torque == pytest.approx(30.0, abs=0.1)  # half way at 0.02 s
    assert sink.torques == pytest.approx([20.0, 25.0], abs=0.1)  # the torque at each block start
    transport.subscriptions["~/torque_cmd"](m.float64_msg(10.0))  # at 0.02 s: its extra tick makes nothing
    transport.time += 0.03
    rig.tick()
    assert rig.sim.torque == 10.0 and transport.of("~/joint_states")[-1].effort[0] == 10.0
    torque = _torque(sink)
    k = np.arange(torque.size)
    ramp = k < round(0.02 * RATE)
    np.testing.assert_allclose(torque[ramp], 20.0 + 20.0 * (k[ramp] / RATE) / 0.04, rtol=0, atol=1e-9)
    assert torque.size == round(0.05 * RATE) and np.all(torque[~ramp] == 10.0)  # ended: not on to 40 N m


def test_profile_parameters_start_a_ramp_from_the_present_torque() -> None:
    rig, transport, sink = _rig(**{"load.drive_torque": 20.0})
    transport.time += 0.01
    rig.tick()
    refusal = transport.handler({"profile.torque": 500.0})
    assert refusal == "profile.torque: |500| N m exceeds load.max_torque = 200 N m"
    assert transport.handler({"profile.type": "ramp", "profile.duration": 0.02, "profile.torque": 30.0}) is None
    transport.time += 0.01
    rig.tick()
    assert rig.sim.torque == pytest.approx(25.0, abs=0.1)  # half way, 0.01 s after the change
    transport.time += 0.02
    rig.tick()
    assert rig.sim.torque == 30.0
    # sample by sample: 20 N m until the change at 0.01 s, a ramp from there to 30 N m over 0.02 s
    # (the refused 500 N m never reached it), then 30 N m
    torque = _torque(sink)
    t = np.arange(torque.size) / RATE
    expected = np.clip(20.0 + 10.0 * (t - 0.01) / 0.02, 20.0, 30.0)
    np.testing.assert_allclose(torque, expected, rtol=0, atol=1e-9)
    assert torque.size == round(0.04 * RATE) and torque.max() == 30.0


def test_drive_parameters_switch_the_mode_and_load_the_brake(caplog: pytest.LogCaptureFixture) -> None:
    rig, transport, _ = _rig()
    transport.time += 0.01
    rig.tick()
    with caplog.at_level(logging.INFO):
        assert transport.handler({"drive.mode": "speed", "drive.speed": 250.0, "load.brake_torque": 10.0}) is None
        transport.time += 0.1
        rig.tick()
    assert rig.sim.mode == "speed" and rig.sim.brake_torque == 10.0
    assert "drive switched from torque to speed mode by a parameter change: set-point 250 rad/s" in caplog.text
    assert transport.of("~/joint_states")[-1].effort[1] == pytest.approx(10.0)
    assert transport.handler({"drive.mode": "current"}) == "drive.mode: must be one of torque, speed (got 'current')"
    assert transport.handler({"load.brake_torque": -1.0}) == "load.brake_torque: must not be negative (got -1 N m)"
    transport.time += 0.01
    rig.tick()
    assert rig.sim.mode == "speed" and rig.sim.brake_torque == 10.0  # the refused changes took no effect
    assert rig.sim.speed_set_point == 250.0
    transport.subscriptions["~/speed_cmd"](m.float64_msg(300.0))
    transport.subscriptions["~/load_cmd"](m.float64_msg(0.0))
    assert rig.sim.speed_set_point == 300.0 and rig.sim.brake_torque == 0.0  # applied by the extra tick
    assert transport.handler({"drive.mode": "torque"}) is None  # back to load.drive_torque
    transport.time += 0.01
    rig.tick()
    assert rig.sim.mode == "torque" and rig.sim.torque == 45.0
