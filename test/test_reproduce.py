"""The paper reproduction: a short run's key numbers and verdicts against docs/reproduction.md.

The document's generated block holds the full reproduction's numbers (200 ms runs at the
paper's dt = 1e-9 s); the quick version here (80 ms at dt = 1e-6 s) must land on them within
the tolerances below, and must reach the same verdict on each of the paper's six conclusions.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from gear_rig_sim.cli.main import main
from gear_rig_sim.paper import cases, conclusions, measures
from gear_rig_sim.paper import reproduce as rp
from gear_rig_sim.reports import reproduction

DOC = Path(__file__).resolve().parents[1] / "docs" / "reproduction.md"
#: Quick (80 ms, dt = 1e-6 s) against full (200 ms, dt = 1e-9 s): absolute tolerances.
#: (The measured differences are about 1e-5 of each unit; the document rounds to 6 digits.)
TOLERANCE = {"alpha_deg": 1e-3, "contact_ratio": 2e-4, "T1_ms": 1e-3, "T2_ms": 1e-3, "Tm_ms": 1e-4}


@pytest.fixture(scope="module")
def quick() -> cases.Numbers:
    return rp.measure(cases.Settings.quick())


@pytest.fixture(scope="module")
def quick_physical() -> cases.Numbers:
    settings = cases.Settings.quick()
    return rp.measure(settings, runs=cases.RunCache(settings, base=cases.physical_params()))


@pytest.fixture(scope="module")
def stated() -> reproduction.Stated:
    return reproduction.read_document(DOC.read_text(encoding="utf-8"))


@pytest.mark.slow
@pytest.mark.parametrize("kb", cases.BEARING_STIFFNESSES)
def test_steady_pressure_angle_and_contact_ratio_per_bearing_stiffness(
    quick: cases.Numbers, stated: reproduction.Stated, kb: float
) -> None:
    doc = stated.numbers
    for name in ("alpha_deg", "contact_ratio"):
        key = f"fig13.kb_{kb:.0e}.{name}".replace("e+0", "e")
        assert quick[key] == pytest.approx(doc[key], abs=TOLERANCE[name]), key


@pytest.mark.slow
@pytest.mark.parametrize("model", ["new", "previous"])
def test_contact_zones_of_fig_7(quick: cases.Numbers, stated: reproduction.Stated, model: str) -> None:
    doc = stated.numbers
    for name in ("T1_ms", "T2_ms", "Tm_ms"):
        key = f"fig7.{model}.{name}"
        assert quick[key] == pytest.approx(doc[key], abs=TOLERANCE[name]), key
    t1, t2, tm, m_p = (quick[f"fig7.{model}.{k}"] for k in ("T1_ms", "T2_ms", "Tm_ms", "contact_ratio"))
    assert t1 + t2 == pytest.approx(tm, rel=1e-3)
    assert t1 == pytest.approx((m_p - 1.0) * tm, rel=1e-2)  # Fig. 4: T1 = (m_p - 1) T_m


@pytest.mark.slow
def test_verdicts_on_the_six_conclusions_match_the_document(
    quick: cases.Numbers, stated: reproduction.Stated
) -> None:
    doc_verdicts = stated.verdicts
    verdicts = {v.number: v.holds for v in conclusions.conclusions(quick)}
    assert doc_verdicts == verdicts and sorted(verdicts) == [1, 2, 3, 4, 5, 6]
    # Conclusion 6 the other way round: stiffer bearings, α nearer its nominal value, m_p lower.
    alpha = [quick[f"fig13.kb_{kb:.0e}.alpha_deg".replace("e+0", "e")] for kb in cases.BEARING_STIFFNESSES]
    nominal = math.degrees(math.acos(0.047 / 0.050))
    assert alpha[0] < alpha[1] < alpha[2] < nominal
    assert verdicts[6] is False


@pytest.mark.slow
def test_physical_sign_side_by_side_matches_the_document_and_conclusion_6_holds(
    quick_physical: cases.Numbers, stated: reproduction.Stated
) -> None:
    """The block states every number with the physical sign too; with it the centres move
    apart under load and stiffer bearings bring α down towards nominal and m_p up: the paper's
    conclusion 6 as its text says (its printed numbers follow its printed sign)."""
    for kb in cases.BEARING_STIFFNESSES:
        for name in ("alpha_deg", "contact_ratio"):
            key = f"fig13.kb_{kb:.0e}.{name}".replace("e+0", "e")
            assert quick_physical[key] == pytest.approx(stated.physical_numbers[key], abs=TOLERANCE[name]), key
    verdicts = {v.number: v.holds for v in conclusions.conclusions(quick_physical)}
    assert verdicts == stated.physical_verdicts and verdicts[6] is True
    alpha = [quick_physical[f"fig13.kb_{kb:.0e}.alpha_deg".replace("e+0", "e")] for kb in cases.BEARING_STIFFNESSES]
    nominal = math.degrees(math.acos(0.047 / 0.050))
    assert alpha[0] > alpha[1] > alpha[2] > nominal
    assert alpha[0] == pytest.approx(21.519, abs=2e-3)  # the static state of docs/model.md


@pytest.mark.slow
@pytest.mark.parametrize("name", ["alpha_deg", "contact_ratio"])
def test_convergence_the_default_step_gives_the_papers_step_numbers(
    quick: cases.Numbers, stated: reproduction.Stated, name: str
) -> None:
    """The block was made at the paper's dt = 1e-9 s and also states every number at the default
    1e-6 s. The quick rerun, at 1e-6 s, lands on both within a tenth of the tolerance: on the
    document's 1e-6 s numbers (the same step, a shorter run) and on its 1e-9 s ones (the default
    step converged)."""
    assert cases.Settings.quick().dt == cases.DEFAULT_DT == 1e-6
    for kb in cases.BEARING_STIFFNESSES:
        key = f"fig13.kb_{kb:.0e}.{name}".replace("e+0", "e")
        assert quick[key] == pytest.approx(stated.default_step_numbers[key], abs=TOLERANCE[name] / 10), key
        assert quick[key] == pytest.approx(stated.numbers[key], abs=TOLERANCE[name] / 10), key
    assert "at dt = 1e-09 s" in DOC.read_text(encoding="utf-8")


def test_markdown_round_trip() -> None:
    numbers = {"fig13.kb_1e6.alpha_deg": 18.3461, "fig7.new.T1_ms": 0.866415}
    physical = {"fig13.kb_1e6.alpha_deg": 21.519, "fig7.new.T1_ms": 0.7}
    result = rp.Reproduction(cases.Settings(), numbers, [conclusions.Verdict(6, "claim", False, "evidence")],
                             {"fig7.new.T1_ms": 0.866}, physical, [conclusions.Verdict(6, "claim", True, "other")])
    assert reproduction.read_document(reproduction.render_markdown(result)) == reproduction.Stated(
        numbers, {"fig7.new.T1_ms": 0.866}, {6: False}, physical, {6: True}
    )


def test_contact_zones_match_the_stiffness_channel() -> None:
    """T1 / T_m from the interpolated mesh phase equals the share of samples at k_u."""
    runs = cases.RunCache(cases.Settings.quick())
    block = runs.get("new")
    mask = runs.steady(block)
    t1, _, tm = measures.contact_zones(block, runs.params().pinion.teeth, mask)
    two_pair = np.mean(block.column("mesh_stiffness")[mask] == runs.params().mesh.stiffness_two_pair)
    assert t1 / tm == pytest.approx(two_pair, abs=0.01)


@pytest.mark.slow
def test_cli_reproduce_quick_writes_figures_and_numbers(tmp_path: Path) -> None:
    assert main(["reproduce", "--out", str(tmp_path), "--quick", "--figures", "13", "--quiet"]) == 0
    assert (tmp_path / "fig13_bearing_angle_ratio.png").stat().st_size > 10_000
    numbers = json.loads((tmp_path / "key_numbers.json").read_text())["numbers"]
    assert numbers["fig13.kb_1e6.alpha_deg"] < numbers["fig13.kb_1e7.alpha_deg"]
    assert main(["reproduce", "--out", str(tmp_path), "--figures", "4"]) == 2
