"""Potential-energy mesh stiffness: magnitude, scaling and the root crack."""

from __future__ import annotations

import itertools

import pytest

from gear_rig_sim.model import tooth_stiffness as ts
from gear_rig_sim.model.params import load_params


def test_paper_geometry_case_2_is_near_the_paper_stiffness() -> None:
    cycle = ts.mesh_stiffness_cycle(load_params(None, {"tooth.youngs_modulus": 2.1e11}), samples=60)
    assert cycle.contact_ratio == pytest.approx(1.609, abs=1e-3)
    # Paper case 2 (E = 21e10 Pa): k_l = 1.07e8, k_u = 1.53e8 N/m; 10 mm face width assumed.
    assert cycle.one_pair_mean == pytest.approx(1.07e8, rel=0.2)
    assert cycle.two_pair_mean == pytest.approx(1.53e8, rel=0.4)
    assert 1.4 < cycle.two_pair_mean / cycle.one_pair_mean < 2.0


def test_stiffness_scales_with_modulus_and_face_width() -> None:
    base = load_params(None, {})
    k = ts.pair_stiffness(base, 0.012)
    assert ts.pair_stiffness(base.with_overrides({"tooth.youngs_modulus": 4.2e11}), 0.012) == pytest.approx(2 * k)
    assert ts.pair_stiffness(base.with_overrides({"tooth.face_width": 0.02}), 0.012) == pytest.approx(2 * k)


def test_root_crack_reduction_grows_with_depth() -> None:
    params = load_params(None, {})
    reductions = [ts.cracked_pair_reduction(params, "pinion", s) for s in (0.0, 0.25, 0.5, 0.75)]
    assert reductions[0] == 0.0
    assert all(a < b for a, b in itertools.pairwise(reductions))
    assert 0.05 < reductions[2] < 0.3
    assert ts.cracked_pair_reduction(params, "gear", 0.5) > 0.0
