"""Every numeric parameter at the values a typo or a hostile file gives (0, negative, 1e-300,
1e300, NaN, infinity): refused with an error that names a parameter, or simulated with finite
output (or a :class:`SimulationError` saying why the integration stopped); never another
exception, never a hang (the bounds keep the step count of a short run small)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_rig_sim.errors import ConfigError, SimulationError
from gear_rig_sim.model.params import SCHEMA, default_params, from_flat
from gear_rig_sim.model.simulator import Simulator

NUMERIC = [key for key, spec in SCHEMA.items() if spec.rule not in ("choice", "bool", "channels")]
EXTREMES = (0.0, -1.0, 1e-300, 1e300, math.nan, math.inf)
#: Simulated time of each accepted case, s.
DURATION = 0.002


@pytest.mark.parametrize("key", NUMERIC)
def test_extreme_values_are_refused_or_simulate_finitely(key: str) -> None:
    defaults = default_params().to_flat()
    for value in EXTREMES:
        try:
            params = from_flat({**defaults, key: value})
        except ConfigError as exc:
            assert exc.key in SCHEMA, f"{key}={value}: the error names no parameter: {exc}"
            continue
        try:
            sim = Simulator(params)
            block = sim.advance(max(1, round(DURATION * params.output.sample_rate)))
        except SimulationError:
            continue
        assert np.isfinite(block.data).all(), f"{key}={value}: non-finite output without an error"
        assert np.abs(block.data).max() < 1e12, f"{key}={value}: an output beyond any sensor's range"


def test_the_issues_cases_are_refused() -> None:
    """sensor.radius 1e300, housing.mass 1e-300, sensor.noise_density 1e300 and a pitting final
    severity of 0.5 m were accepted and gave accelerations of 1e301-1e306 (issue 32, case 13)."""
    defaults = default_params().to_flat()
    cases = {
        "sensor.radius": ({"sensor.radius": 1e300}, "must be at most 1 m"),
        "housing.mass": ({"housing.mass": 1e-300}, "must be at least 0.001 kg"),
        "sensor.noise_density": ({"sensor.noise_density": 1e300}, "must be at most 10"),
        "fault.final_severity": (
            {"fault.type": "pitting", "fault.growth": "linear", "fault.final_severity": 0.5}, "at most 0.001 m"
        ),
    }
    for key, (values, words) in cases.items():
        with pytest.raises(ConfigError, match=words) as caught:
            from_flat({**defaults, **values})
        assert caught.value.key == key
