"""The package's new model against the plain C anchor (bench/anchor/gear_anchor.c), an
implementation of the same paper written without the package's kernel: same parameters (Table
1), same start (``initial.state: steady``), same sample instants, statistics of the second half
of a 0.2 s run.

The anchor evaluates the square-wave stiffness at the end of each step and does not split steps
at changes of contact, so it is first order in dt where the package is second order
(docs/model.md): its δ RMS approaches the package's dt → 0 limit with errors that halve with dt,
and the two agree to within the anchor's own error.
"""

from __future__ import annotations

import itertools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gear_rig_sim.model.channels import INDEX
from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.simulator import Simulator

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import anchor

SECONDS = 0.2
STEPS = (2e-7, 1e-7, 5e-8)  # s


def _anchor_or_skip() -> Path:
    try:
        return anchor.executable()
    except anchor.AnchorUnavailable as error:
        pytest.skip(str(error))


def package(dt: float) -> dict[str, float]:
    """The package's figures over the second half of the samples, as the anchor prints them."""
    params = default_params().with_overrides({"initial.state": "steady", "integrator.dt": dt})
    block = Simulator(params).run(SECONDS)
    half = block.data[:, len(block) - len(block) // 2 :]
    delta = half[INDEX["mesh_deformation"]]
    return {
        "samples": half.shape[1], "delta_mean": delta.mean(), "delta_rms": float(np.sqrt(np.mean(delta**2))),
        "delta_std": delta.std(), "force_mean": half[INDEX["mesh_force"]].mean(),
        "contact_ratio_mean": half[INDEX["contact_ratio"]].mean(),
        "pressure_angle_mean": half[INDEX["pressure_angle"]].mean(), "dtheta1_mean": half[INDEX["dtheta1"]].mean(),
    }


def c_anchor(dt: float) -> anchor.AnchorRun:
    params = default_params().with_overrides({"initial.state": "steady", "integrator.dt": dt})
    sim = Simulator(params)  # its steady start state, passed as numbers
    return anchor.run_anchor(params, SECONDS, 0.0, params.decimation, [*sim.positions(), *sim.velocities()])


@pytest.fixture(scope="module")
def runs() -> tuple[dict[float, dict[str, float]], dict[float, anchor.AnchorRun]]:
    _anchor_or_skip()
    return {dt: package(dt) for dt in STEPS[1:]}, {dt: c_anchor(dt) for dt in STEPS}


@pytest.mark.integration
def test_the_c_anchor_agrees_with_the_package_at_table_1(
    runs: tuple[dict[float, dict[str, float]], dict[float, anchor.AnchorRun]],
) -> None:
    ours, theirs = runs[0][1e-7], runs[1][1e-7]
    assert theirs.samples == ours["samples"] == 5000 and theirs.unconverged_steps == 0
    # The geometry follows the centre distance, which the bearings' slow motion sets: the
    # physical sign's separated centres (α = 21.52°, m_p = 1.359 at 1e6 N/m, docs/model.md).
    assert theirs.pressure_angle_mean == pytest.approx(np.radians(21.519), abs=1e-5)
    assert theirs.contact_ratio_mean == pytest.approx(1.3592, abs=1e-4)
    for name, rel in (("contact_ratio_mean", 1e-8), ("pressure_angle_mean", 1e-8), ("dtheta1_mean", 1e-6)):
        assert getattr(theirs, name) == pytest.approx(ours[name], rel=rel), name
    # Means of quantities that jump at the changes of contact: a change placed up to half a step
    # off moves them by O(dt / mesh period) = 1e-4 per change, mostly averaging out (2e-6 seen).
    for name in ("delta_mean", "delta_rms", "force_mean"):
        assert getattr(theirs, name) == pytest.approx(ours[name], rel=2e-5), name
    # The mesh-frequency content: the anchor's first-order error at 1e-7 s (7e-5, the next test).
    assert theirs.delta_std == pytest.approx(ours["delta_std"], rel=2e-4)


@pytest.mark.integration
def test_the_c_anchors_delta_rms_converges_to_the_packages_at_first_order(
    runs: tuple[dict[float, dict[str, float]], dict[float, anchor.AnchorRun]],
) -> None:
    ours, theirs = runs
    coarse, fine = ours[1e-7]["delta_std"], ours[5e-8]["delta_std"]
    limit = fine - (coarse - fine) / 3.0  # Richardson: the package is second order
    assert abs(coarse - fine) < 1e-4 * limit
    errors = [abs(theirs[dt].delta_std / limit - 1.0) for dt in STEPS]
    assert errors[-1] < 1e-4, errors
    for big, small in itertools.pairwise(errors):
        assert 1.5 < big / small < 3.0, errors  # first order: halved with dt


@pytest.mark.integration
def test_the_c_anchor_refuses_an_unknown_key_in_one_line() -> None:
    done = subprocess.run([str(_anchor_or_skip()), "mass=1"], capture_output=True, text=True, check=False)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.strip().splitlines() == ["gear_anchor: unknown argument 'mass=1' (expected KEY=VALUE)"]
