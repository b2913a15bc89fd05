"""Faults: the paper's model unchanged when off, a cracked tooth, eccentricity, backlash."""

from __future__ import annotations

import hashlib
import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.model.channels import CHANNELS
from gear_rig_sim.model.faults import unbalance_response
from gear_rig_sim.model.mesh import mesh_cycle, mesh_phase
from gear_rig_sim.model.reference import ReferenceModel, reference_trajectory
from gear_rig_sim.model.simulator import SampleBlock, Simulator
from gear_rig_sim.ros.params_file import load_params

#: SHA-256 of the 22 contract channels of 0.02 s runs of the fault-free model (x86-64, eq. 5's
#: sign as printed): with every fault off and the paper's sign, the output must stay identical
#: bit for bit. First pinned before faults existed (ba0f5cd); re-pinned once, when the
#: accelerometer became an interval mean and the changes of contact were solved against the
#: moving two-pair boundary (issue 13), both deliberate changes of the fault-free model.
PAPER_MODEL_SHA256 = [
    ("new", {}, "8b6b5d59a22e084ebdc815c84e43881e85dd198264cacff034032bf3ceedf04f"),
    ("previous", {}, "a1c7169791ec03b6a067cb4258608f4b5b0be22e328989859df0c17e5b14f239"),
    ("torsional", {}, "fe3763a74fcb5a657c2aa0b1648f48fb1e32495c8c7c23159ac4c777bf0b7464"),
    (
        "new",
        {"initial.state": "steady", "pinion.eccentricity": 1e-4, "gear.eccentricity": 5e-5},
        "d15bc534493502821beed88b72a0cb9be1113574604a39cf297894e25fd9051d",
    ),
]
STEADY = {"initial.state": "steady"}


def run(overrides: dict[str, Any], duration: float, model: str | None = None) -> SampleBlock:
    return Simulator(load_params(None, overrides), model).run(duration)


@pytest.mark.parametrize(("model", "overrides", "digest"), PAPER_MODEL_SHA256)
def test_faults_off_reproduce_the_paper_model_bit_for_bit(model: str, overrides: dict[str, Any], digest: str) -> None:
    block = run({**overrides, "mesh.sign_convention": "paper"}, 0.02, model)
    assert CHANNELS[22:] == (
        "contact_state", "tachometer", "drive_torque", "brake_torque", "accel_housing_x", "accel_housing_y",
        "fault_severity",
    )
    assert block.data.shape[0] == len(CHANNELS)
    assert hashlib.sha256(block.data[:22].tobytes()).hexdigest() == digest
    assert np.all(block.column("contact_state") == 1.0)
    assert np.all(block.column("fault_severity") == 0.0)


def test_mesh_cycle_counts_whole_cycles_and_keeps_the_phase() -> None:
    scale = 20 / (2 * math.pi)
    for hi, lo in ((0.0, 0.0), (1e7, 3e-10), (-2.5, 1e-17), (0.9, -1e-12)):
        n, phase = mesh_cycle(hi, lo, scale)
        assert phase == mesh_phase(hi, lo, scale)
        assert n == math.floor((hi + lo) * scale)


def tacho_tsa(block: SampleBlock, channel: str, points: int = 400) -> np.ndarray:
    """Time-synchronous average over the revolutions that the tachometer marks."""
    starts = np.flatnonzero(block.column("tachometer"))
    x = block.column(channel)
    revs = []
    for a, b in itertools.pairwise(starts):
        revs.append(np.interp(np.linspace(a, b, points, endpoint=False), np.arange(a, b + 1), x[a : b + 1]))
    return np.mean(revs, axis=0)


def line(block: SampleBlock, channel: str, freq: np.ndarray, t0: float) -> np.ndarray:
    """Amplitudes of the Hann-windowed spectrum at ``freq`` (largest of the 3 nearest bins)."""
    keep = block.t >= t0
    x = block.column(channel)[keep]
    w = np.hanning(x.size)
    spectrum = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2 / w.sum()
    bins = np.rint(freq * x.size * block.sample_period).astype(int)
    return np.array([spectrum[i - 1 : i + 2].max() for i in bins])


@pytest.fixture(scope="module")
def healthy_and_cracked() -> tuple[SampleBlock, SampleBlock]:
    healthy = run(STEADY, 0.5)
    cracked = run({**STEADY, "fault.type": "crack", "fault.severity": 0.75, "fault.tooth": 3}, 0.5)
    return healthy, cracked


def test_cracked_tooth_shows_once_per_revolution_at_its_angle(
    healthy_and_cracked: tuple[SampleBlock, SampleBlock],
) -> None:
    healthy, cracked = (b.data[:, b.t >= 0.2] for b in healthy_and_cracked)
    period = healthy_and_cracked[0].sample_period
    residual = tacho_tsa(SampleBlock(cracked, period), "accel_t") - tacho_tsa(SampleBlock(healthy, period), "accel_t")
    per_tooth = np.sqrt(np.mean(residual.reshape(20, -1) ** 2, axis=1))  # RMS over each tooth pitch
    m_p = float(np.mean(healthy_and_cracked[0].column("contact_ratio")))
    # Tooth 3 is in mesh from 3 to 3 + m_p tooth pitches after the revolution mark.
    assert int(np.argmax(per_tooth)) in (3, 4)
    inside = per_tooth[3 : 3 + math.ceil(m_p) + 1]
    assert np.sum(inside**2) > 0.9 * np.sum(per_tooth**2)
    assert per_tooth.max() > 0.5 * np.sqrt(np.mean(tacho_tsa(SampleBlock(healthy, period), "accel_t") ** 2))


def test_cracked_tooth_gives_sidebands_at_the_rotation_frequency(
    healthy_and_cracked: tuple[SampleBlock, SampleBlock],
) -> None:
    healthy, cracked = healthy_and_cracked
    f_rot = float(np.mean(healthy.column("dtheta1")[healthy.t >= 0.2])) / (2 * math.pi)
    f_mesh = 20 * f_rot
    harmonics = line(healthy, "accel_t", f_mesh * np.arange(1, 20), 0.2)
    k = int(np.argmax(harmonics)) + 1  # the strongest mesh harmonic (near the mesh mode)
    offsets = np.array([-3, -2, 2, 3])  # ±1 f_rot is also the rotating sensor's own modulation
    side_h = line(healthy, "accel_t", k * f_mesh + offsets * f_rot, 0.2)
    side_c = line(cracked, "accel_t", k * f_mesh + offsets * f_rot, 0.2)
    assert np.all(side_c > 10.0 * side_h)
    assert np.all(side_c > 0.02 * harmonics.max())


@pytest.mark.parametrize(("wheel", "rows"), [("pinion", ("x1", "y1")), ("gear", ("x2", "y2"))])
def test_eccentricity_gives_the_predicted_shaft_order(wheel: str, rows: tuple[str, str]) -> None:
    base = load_params(None, STEADY)
    params = base.with_overrides({f"{wheel}.eccentricity": 1e-4})
    reference = Simulator(base)
    q = reference.positions()
    healthy = reference.run(0.5)
    eccentric = Simulator(params).run(0.5)
    keep = eccentric.t >= 0.25
    angle = eccentric.column("theta1" if wheel == "pinion" else "theta2")[keep]
    omega = float(np.mean(eccentric.column("dtheta1" if wheel == "pinion" else "dtheta2")[keep]))
    predicted = unbalance_response(params, q, omega, wheel)
    basis = np.column_stack([np.ones(angle.size), np.cos(angle), np.sin(angle)])
    sign = 1.0 if omega > 0 else -1.0
    for row in rows:
        change = eccentric.column(row)[keep] - healthy.column(row)[keep]
        _, a, b = np.linalg.lstsq(basis, change, rcond=None)[0]
        x = predicted[CHANNELS.index(row) - 1]  # q rows follow t in CHANNELS
        assert math.hypot(a, b) == pytest.approx(abs(x), rel=0.03)
        assert a == pytest.approx(x.real, abs=0.03 * abs(x))
        assert b == pytest.approx(-sign * x.imag, abs=0.03 * abs(x))


def test_backlash_light_load_loses_contact_and_is_never_tensile() -> None:
    light = {**STEADY, "load.drive_torque": 2.0, "fault.type": "pitting", "fault.profile_error": 1e-5}
    linear = run(light, 0.05)
    assert linear.column("mesh_force").min() < 0.0  # the paper's linear mesh pulls the teeth
    block = run({**light, "backlash.enabled": True, "backlash.width": 2e-6}, 0.05)
    state, force = block.column("contact_state"), block.column("mesh_force")
    assert set(np.unique(state)) == {-1.0, 0.0, 1.0}
    assert np.all(force[state == 1.0] >= 0.0)
    assert np.all(force[state == 0.0] == 0.0)
    assert np.all(force[state == -1.0] <= 0.0)
    delta = block.column("mesh_deformation")
    assert np.all(delta[state == -1.0] < -2e-6) and np.all(delta[state == 1.0] > 0.0)


def test_backlash_on_never_pulls_at_full_load() -> None:
    # eq. 5's sign: its mesh force turns tensile at times, which contact loss must cut off
    block = run({**STEADY, "backlash.enabled": True, "mesh.sign_convention": "paper"}, 0.05)
    state, force = block.column("contact_state"), block.column("mesh_force")
    assert np.all(force >= 0.0) and np.any(state == 0.0) and not np.any(state == -1.0)
    # the physical sign at full load: the teeth stay on their drive flanks
    block = run({**STEADY, "backlash.enabled": True}, 0.05)
    assert np.all(block.column("mesh_force") >= 0.0) and not np.any(block.column("contact_state") == -1.0)


def test_chip_lowers_the_stiffness_only_while_the_tooth_is_in_mesh() -> None:
    block = run({**STEADY, "fault.type": "chip", "fault.severity": 0.5, "fault.tooth": 7}, 0.05)
    km = block.column("mesh_stiffness")
    tooth = np.floor(block.column("theta1") * 20 / (2 * math.pi)) % 20  # pinion tooth entering
    assert set(np.unique(km)) == {0.375e8, 0.75e8, 0.9375e8, 1.25e8}  # k_l/2, k_l, 3k_u/4, k_u
    one_pair = np.isin(km, (0.375e8, 0.75e8))
    assert np.all(km[one_pair & (tooth != 7)] == 0.75e8)
    assert np.all(km[one_pair & (tooth == 7)] == 0.375e8)
    assert np.all(km[~one_pair & ~np.isin(tooth, (7, 8))] == 1.25e8)


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        ({"fault.type": "dent"}, "fault.type"),
        ({"fault.severity": 1.0}, "fault.severity"),
        ({"fault.tooth": 20}, "fault.tooth"),
        ({"fault.wheel": "gear", "fault.tooth": 30}, "fault.tooth"),
        ({"fault.profile_error": -1e-6}, "fault.profile_error"),
        ({"backlash.enabled": "maybe"}, "backlash.enabled"),
        ({"sensor.noise_density": -1.0}, "sensor.noise_density"),
        ({"sensor.seed": -1}, "sensor.seed"),
    ],
)
def test_fault_parameters_are_validated_by_name(overrides: dict[str, Any], key: str) -> None:
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_params(None, overrides)


@pytest.mark.parametrize(  # the NumPy reference is slow: the fast tier keeps the pitted tooth with backlash
    "fault",
    [
        pytest.param({"fault.type": "chip", "fault.severity": 0.5, "fault.tooth": 0}, marks=pytest.mark.slow),
        pytest.param({"fault.type": "chip", "fault.severity": 0.5, "fault.wheel": "gear", "fault.tooth": 29},
                     marks=pytest.mark.slow),
        {"fault.type": "pitting", "fault.profile_error": 2e-7, "backlash.enabled": True, "backlash.width": 1e-7},
    ],
)
def test_faulty_kernel_matches_the_reference(fault: dict[str, Any]) -> None:
    """2200 steps from rest, with the faulty tooth in mesh, against the NumPy reference."""
    p = load_params(None, {"output.sample_rate": 1e6, "integrator.tolerance": 1e-12, **fault})
    n = 2200
    block = Simulator(p).advance(n)
    ref = ReferenceModel(p)
    expected = reference_trajectory(ref, n)
    scale = np.abs(expected).max(axis=1) + 1e-30
    assert np.all(np.abs(block.data[1:7] - expected).max(axis=1) / scale < 1e-6)
    assert len(np.unique(block.column("mesh_stiffness"))) >= 2
    if fault.get("backlash.enabled"):
        # the pitted tooth bounces off its drive flank; the load pushes the centres apart, which
        # opens the backlash from its nominal 0.1 µm (2 sin α' per unit of d'), so the back flanks
        # stay apart (back-flank contact against the reference: test_backlash_geometry.py)
        assert set(np.unique(block.column("contact_state"))) == {0.0, 1.0}
    terms = [ref.stiffness(q) for q in expected.T]
    forces = np.array([ref.mesh_force(q, v, m) for q, v, m in zip(expected.T, block.data[7:13].T, terms)])
    same = block.column("mesh_stiffness") == np.array([k for k, _ in terms])  # not at a switch
    assert np.mean(same) > 0.95
    assert np.abs(block.column("mesh_force") - forces)[same].max() < 1e-3 * np.abs(forces).max()


def test_realistic_parameter_set_keeps_the_papers_teeth_and_never_pulls() -> None:
    """config/realistic.yaml: the paper's tooth pair on a rig's shafts and bearings, with contact
    loss and the noisy oversampled accelerometer; the mesh force is never tensile. (Its mesh mode's
    damping ratio: test_modes.py; its levels: test_datasets.py.)"""
    path = Path(__file__).resolve().parents[1] / "config" / "realistic.yaml"
    realistic = load_params(path, {})
    table1 = load_params(None, {})
    for wheel in ("pinion", "gear"):
        for key in ("teeth", "base_radius", "addendum_radius"):
            assert getattr(getattr(realistic, wheel), key) == getattr(getattr(table1, wheel), key), (wheel, key)
    assert realistic.mesh.stiffness_one_pair == table1.mesh.stiffness_one_pair
    assert realistic.mesh.center_distance == table1.mesh.center_distance
    assert realistic.backlash.enabled and realistic.sensor.oversampling == 4 and realistic.sensor.noise_density > 0
    assert np.all(Simulator(realistic).run(0.04).column("mesh_force") >= 0.0)
