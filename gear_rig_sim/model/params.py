"""The parameter set: :class:`Parameters`, one field per section of :mod:`.sections`, the schema
of its dotted names (:data:`SCHEMA`), and the validation of a flat mapping of names
(:func:`from_flat`: every value against its entry, then the cross-parameter rules of
:mod:`.physics_checks`).

One schema serves the command line, the parameter files and the ROS node: a dotted name such
as ``pinion.bearing_stiffness`` is a key of ``--set``, a nested key of a YAML file (plain or
of a ROS 2 params file, read by :mod:`gear_rig_sim.ros.params_file`) and a ROS
parameter name. Defaults are the paper's Table 1 and section 4 text (:data:`PAPER_TABLE_1`).
Every value is SI (m, kg, s, N, rad). Validated values come back as frozen dataclasses; every
problem raises :class:`~gear_rig_sim.errors.ConfigError` naming the key.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.model.channels import CHANNELS, CONTRACT_CHANNELS
from gear_rig_sim.model.physics_checks import check_physics
from gear_rig_sim.model.schema import Spec, build_schema, coerce, param, section, section_types, suggest
from gear_rig_sim.model.sections import (
    MODELS,
    Background,
    Backlash,
    BearingDefect,
    Drive,
    Fault,
    GearBody,
    Housing,
    Initial,
    Integrator,
    Load,
    Mesh,
    Output,
    RigSettings,
    Sensor,
    Tooth,
    TorqueProfileSettings,
    Viewer,
)

#: Parameters of the rig's structure that may change while the model runs
#: (gear_rig_sim.model.simulator.Simulator.set_structure): faults, backlash, eccentricities,
#: bearing stiffnesses.
STRUCTURE_PARAMETERS = (
    "fault.type", "fault.wheel", "fault.tooth", "fault.severity", "fault.profile_error", "fault.crack_formulation",
    "fault.chip_height", "fault.pit_width", "fault.pit_start", "fault.pit_end",
    "fault.growth", "fault.onset", "fault.growth_duration", "fault.final_severity",
    "backlash.enabled", "backlash.width", "pinion.eccentricity", "gear.eccentricity",
    "pinion.bearing_stiffness", "gear.bearing_stiffness",
    "bearing_defect.type", "bearing_defect.wheel", "bearing_defect.size", "bearing_defect.slip",
    "bearing_defect.growth", "bearing_defect.onset", "bearing_defect.growth_duration", "bearing_defect.final_size",
)

#: Parameters that may change while the rig runs (a live rig's ROS parameters, gear_rig_sim.ros.commands). Setting any
#: ``profile.*`` starts that profile (gear_rig_sim.model.torque_profile) of the torque, or in
#: speed mode of the set-point, ``profile.start`` seconds of simulated time after the change.
#: ``drive.mode`` switches the drive (to ``load.drive_torque`` or to ``drive.speed``). The
#: structure (faults, backlash, eccentricities, bearing stiffnesses: STRUCTURE_PARAMETERS) changes
#: at the next tick, each change an event on ``~/events``; a ``fault.growth`` begins
#: ``fault.onset`` s of simulated time after it.
PROFILE_PARAMETERS = ("profile.type", "profile.start", "profile.duration", "profile.torque", "profile.speed")
LIVE_PARAMETERS = (
    "load.drive_torque", "load.brake_torque", "drive.mode", "drive.speed", "rig.real_time_factor",
    *PROFILE_PARAMETERS, *STRUCTURE_PARAMETERS,
)


@dataclass(frozen=True)
class Parameters:
    """A complete, validated parameter set: one field per section of dotted names (the
    schema, :data:`SCHEMA`, is read off these fields)."""

    model: str = param(
        "", "new (eqs. 2-26) | previous (eqs. 29-36) | torsional (eqs. 37-38)", "choice",
        default="new", choices=MODELS,
    )
    pinion: GearBody = section(
        1, teeth=20, base_radius=0.0188, addendum_radius=0.022, mass=0.0784, inertia=1.39e-5, radial_damping=5.6
    )
    gear: GearBody = section(
        2, teeth=30, base_radius=0.0282, addendum_radius=0.032, mass=0.1765, inertia=7.01e-5, radial_damping=8.4
    )
    mesh: Mesh = section()
    load: Load = section()
    drive: Drive = section()
    sensor: Sensor = section()
    housing: Housing = section()
    integrator: Integrator = section()
    output: Output = section()
    initial: Initial = section()
    rig: RigSettings = section()
    fault: Fault = section()
    backlash: Backlash = section()
    bearing_defect: BearingDefect = section()
    background: Background = section()
    profile: TorqueProfileSettings = section()
    tooth: Tooth = section()
    viewer: Viewer = section()

    @property
    def decimation(self) -> int:
        """Integrator steps per output sample."""
        return round(1.0 / (self.output.sample_rate * self.integrator.dt))

    @property
    def sample_period(self) -> float:
        """Output sample period, s (an exact multiple of dt)."""
        return self.decimation * self.integrator.dt

    @property
    def samples_per_tick(self) -> int:
        """Output samples a tick of the rig makes (and a batch recording's ``~/signals`` message holds)."""
        return max(1, round(self.output.sample_rate / self.rig.tick_rate))

    def to_flat(self) -> dict[str, Any]:
        """The parameters as a flat mapping of dotted names (the schema's order)."""
        flat: dict[str, Any] = {}
        for key in SCHEMA:
            section, _, name = key.partition(".")
            value = getattr(self, section)
            flat[key] = getattr(value, name) if name else value
        return flat

    def with_overrides(self, overrides: Mapping[str, Any]) -> Parameters:
        """A new validated set with some dotted names changed."""
        flat = self.to_flat()
        flat.update(check_names(overrides, "override"))
        return from_flat(flat)


#: The schema: every dotted name, its default, unit, doc and rule (the order of docs/interfaces.md).
#: Sources beside the numbers, PyBaMM style.
SCHEMA: dict[str, Spec] = build_schema(Parameters)

#: The paper's values (Table 1 and section 4 text) as a flat mapping of dotted names.
PAPER_TABLE_1: dict[str, Any] = {key: spec.default for key, spec in SCHEMA.items()}


def check_names(values: Mapping[str, Any], what: str) -> dict[str, Any]:
    """``values`` as a dict, if every key is a parameter of the schema; ``what`` says where
    the names came from, for the error."""
    for key in values:
        if key not in SCHEMA:
            raise ConfigError(key, f"unknown parameter ({what}); {suggest(key, SCHEMA)}")
    return dict(values)


def signal_rows(p: Parameters) -> tuple[int, ...] | None:
    """The rows of a sample block that ``~/signals`` carries (``output.channels``); ``None``: all."""
    selection = p.output.channels
    if selection == "all":
        return None
    if selection == "contract":
        return tuple(range(CONTRACT_CHANNELS))
    wanted = set(selection.split(","))
    return tuple(i for i, name in enumerate(CHANNELS) if name in wanted)


def from_flat(values: Mapping[str, Any]) -> Parameters:
    """Validate a flat mapping of dotted names (missing names take the defaults)."""
    flat = dict(PAPER_TABLE_1)
    flat.update(check_names(values, "parameter"))
    checked = {key: coerce(key, SCHEMA[key], flat[key]) for key in SCHEMA}
    sections: dict[str, dict[str, Any]] = {}
    top: dict[str, Any] = {}
    for key, value in checked.items():
        section, _, name = key.partition(".")
        if name:
            sections.setdefault(section, {})[name] = value
        else:
            top[key] = value
    built = {name: cls(**sections[name]) for name, cls in section_types(Parameters).items()}
    params = Parameters(**top, **built)
    check_physics(params)
    return params


def parse_overrides(items: Iterable[str]) -> dict[str, Any]:
    """``KEY=VALUE`` strings to a mapping of dotted names; each VALUE stays a string, read as its
    parameter's type when validated (so ``1:30`` or ``yes`` are refused, not reinterpreted)."""
    overrides: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(item, "an override must look like KEY=VALUE")
        overrides[key] = text.strip()
    return overrides


def default_params() -> Parameters:
    """The paper's parameter set (Table 1 and section 4)."""
    return from_flat({})


__all__ = [
    "LIVE_PARAMETERS", "PAPER_TABLE_1", "PROFILE_PARAMETERS", "SCHEMA", "STRUCTURE_PARAMETERS", "Parameters",
    "check_names", "default_params", "from_flat",
    "parse_overrides", "signal_rows",
]
