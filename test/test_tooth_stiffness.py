"""Potential-energy mesh stiffness: magnitude, scaling and the root crack."""

from __future__ import annotations

import itertools

import pytest

from gear_rig_sim.model import tooth_stiffness as ts
from gear_rig_sim.ros.params_file import load_params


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


@pytest.mark.parametrize("wheel", ["pinion", "gear"])
def test_both_crack_formulations_add_the_same_compliance(wheel: str) -> None:
    """A root crack adds one compliance Δc to the cracked tooth (bending, shear, axial); the
    formulations differ only in what else the pair has (the fillet foundation, kept by
    Chaari et al. 2009, absent in Tian 2004), so r = Δc k / (1 + Δc k) with each pair's k, and
    Tian's r is the larger (the table of docs/faults.md)."""
    params = load_params(None, {})
    start, pb, m_p = ts._path(params)
    s = start + 0.5 * m_p * pb
    for severity, expected_tian in ((0.25, 0.0886), (0.5, 0.2034), (0.75, 0.3475)):
        added = []
        for formulation in ("chaari", "tian"):
            k = ts.pair_stiffness(params, s, foundation=formulation == "chaari")
            r = ts.cracked_pair_reduction(params, wheel, severity, formulation)
            added.append(r / (1.0 - r) / k)  # Δc = (1/k_cracked - 1/k), m/N
        assert added[0] == pytest.approx(added[1], rel=1e-9)
        tian = ts.cracked_pair_reduction(params, wheel, severity, "tian")
        assert tian > ts.cracked_pair_reduction(params, wheel, severity, "chaari")
        if wheel == "pinion":
            assert tian == pytest.approx(expected_tian, abs=5e-4)
    assert load_params(None, {"fault.crack_formulation": "tian"}).fault.crack_formulation == "tian"
