"""Parameters: the schema of dotted names, YAML loading, ``--set`` overrides and validation.

One schema serves the command line, the parameter files and the ROS node: a dotted name such
as ``pinion.bearing_stiffness`` is a key of ``--set``, a nested key of the YAML file (plain or
under ``<node>: ros__parameters:``) and a ROS parameter name. Defaults are the paper's Table 1
and section 4 text (:data:`PAPER_TABLE_1`). Every value is SI (m, kg, s, N, rad).

Validated values come back as frozen dataclasses (:class:`Parameters`); every problem raises
:class:`~gear_rig_sim.errors.ConfigError` naming the key.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, get_type_hints

import yaml

from gear_rig_sim.errors import ConfigError

MODELS = ("new", "previous", "torsional")
INITIAL_STATES = ("rest", "steady")
FAULT_TYPES = ("none", "crack", "chip", "pitting")
FAULT_WHEELS = ("pinion", "gear")
PROFILE_TYPES = ("none", "step", "ramp")

_TABLE = "paper Table 1"
_SEC4 = "paper section 4"


@dataclass(frozen=True)
class Spec:
    """One parameter of the schema: default, type, unit and the rule it must satisfy."""

    default: Any
    unit: str
    doc: str
    rule: str = "finite"  #: finite | positive | nonnegative | fraction | choice | bool | int>=N
    choices: tuple[str, ...] = ()  #: the valid values of a ``choice``


def param(unit: str, doc: str, rule: str = "finite", *, default: Any = None, choices: tuple[str, ...] = ()) -> Any:
    """Declare a parameter on a section's dataclass field: its unit, doc and rule (and the
    default where the section does not give one, see :func:`section`)."""
    return field(metadata={"spec": Spec(default, unit, doc, rule, choices)})


def section(index: int = 0, **defaults: Any) -> Any:
    """Declare a section of :class:`Parameters`; ``defaults`` override its fields' defaults and
    ``index`` fills the ``{i}`` of their docs (1: the pinion, 2: the gear)."""
    return field(metadata={"defaults": defaults, "index": index})


# -- the sections: every parameter is stated once, on its field --------------------------


@dataclass(frozen=True)
class GearBody:
    """One wheel (pinion or gear) and its bearing; SI units (defaults: :class:`Parameters`)."""

    teeth: int = param("", f"tooth number N{{i}} ({_TABLE})", "int>=3")
    base_radius: float = param("m", f"base circle radius R{{i}} ({_TABLE})", "positive")
    addendum_radius: float = param("m", f"addendum circle radius A{{i}} ({_TABLE})", "positive")
    mass: float = param("kg", f"mass m{{i}} ({_TABLE})", "positive")
    inertia: float = param("kg m^2", f"mass moment of inertia I{{i}} ({_TABLE})", "positive")
    eccentricity: float = param(
        "m", "mass-centre eccentricity eps{i} (eq. 1; not given in the paper)", "nonnegative", default=0.0
    )
    bearing_stiffness: float = param("N/m", f"bearing stiffness k{{i}} ({_TABLE})", "positive", default=1.0e6)
    radial_damping: float = param("N s/m", f"radial bearing damping c{{i}} ({_TABLE})", "nonnegative")
    torsional_damping: float = param(
        "N m s", f"torsional bearing damping ct{{i}} ({_TABLE})", "nonnegative", default=0.1
    )


@dataclass(frozen=True)
class Mesh:
    """The tooth mesh: nominal centre distance, base pitch, square-wave stiffness, damping."""

    center_distance: float = param("m", f"nominal centre distance d ({_SEC4})", "positive", default=0.050)
    base_pitch: float = param("m", f"base pitch p_b ({_SEC4})", "positive", default=0.0059)
    stiffness_one_pair: float = param(
        "N/m", f"mesh stiffness k_l, one pair in contact ({_TABLE})", "positive", default=0.75e8
    )
    stiffness_two_pair: float = param(
        "N/m", f"mesh stiffness k_u, two pairs in contact ({_TABLE})", "positive", default=1.25e8
    )
    damping: float = param("N s/m", f"mesh damping c_m ({_TABLE})", "nonnegative", default=1.8)


@dataclass(frozen=True)
class Load:
    drive_torque: float = param("N m", f"drive torque M on the pinion, eq. 11 ({_SEC4})", default=45.0)
    max_torque: float = param("N m", "largest |torque command| the rig accepts", "positive", default=200.0)


@dataclass(frozen=True)
class Sensor:
    radius: float = param("m", f"accelerometer distance from the pinion centre ({_SEC4})", "positive", default=0.07)
    noise_density: float = param(
        "m/s^2/sqrt(Hz)", "accelerometer white-noise density (one-sided)", "nonnegative", default=0.0
    )
    seed: int = param("", "seed of the noise generator (numpy PCG64)", "int>=0", default=0)
    oversampling: int = param(
        "", "internal samples per output sample; > 1 adds an anti-alias FIR and decimation", "int>=1", default=1
    )


@dataclass(frozen=True)
class Integrator:
    dt: float = param("s", "Newmark time step (the paper uses 1e-9 s)", "positive", default=1.0e-6)
    beta: float = param("", "Newmark beta (1/4: average acceleration)", "nonnegative", default=0.25)
    gamma: float = param("", "Newmark gamma (1/2: no numerical damping)", "nonnegative", default=0.5)
    tolerance: float = param("", "relative tolerance of the implicit step's iteration", "positive", default=1.0e-8)
    max_iterations: int = param("", "iteration limit of the implicit step", "int>=1", default=25)


@dataclass(frozen=True)
class Output:
    sample_rate: float = param("Hz", "output samples per simulated second", "positive", default=50000.0)


@dataclass(frozen=True)
class Initial:
    state: str = param(
        "", "rest (q = 0, as in the paper) | steady (loaded steady state)", "choice",
        default="rest", choices=INITIAL_STATES,
    )


@dataclass(frozen=True)
class RigSettings:
    """Settings of the live (wall-clock paced) rig."""

    real_time_factor: float = param(
        "", "simulated seconds per wall-clock second of the live rig", "positive", default=1.0
    )
    tick_rate: float = param("Hz", "rate at which the live rig advances the model", "positive", default=100.0)
    publish_rate: float = param("Hz", "rate of the per-quantity topics", "positive", default=100.0)
    publish_clock: bool = param("", "publish /clock with the simulation time", "bool", default=True)


@dataclass(frozen=True)
class Fault:
    """A localized tooth fault (docs/faults.md); ``type == "none"`` is the paper's healthy pair."""

    type: str = param(
        "", "tooth fault: none | crack | chip | pitting (docs/faults.md)", "choice",
        default="none", choices=FAULT_TYPES,
    )
    wheel: str = param(
        "", "wheel carrying the faulty tooth: pinion | gear", "choice", default="pinion", choices=FAULT_WHEELS
    )
    tooth: int = param(
        "", "index of the faulty tooth (tooth n meshes in mesh cycles n, n+N, ...)", "int>=0", default=0
    )
    severity: float = param(
        "", "crack: depth as a fraction of the depth that reaches the centre line; "
        "chip: lost fraction of the face width", "fraction", default=0.0,
    )
    profile_error: float = param(
        "m", "pitting/wear: material removed from the faulty flank along the line of action (e of eq. 5)",
        "nonnegative", default=0.0,
    )


@dataclass(frozen=True)
class Backlash:
    enabled: bool = param(
        "", "contact loss: no tensile mesh force, back-flank contact beyond the backlash", "bool", default=False
    )
    width: float = param("m", "circumferential backlash along the line of action", "nonnegative", default=1.0e-4)


@dataclass(frozen=True)
class TorqueProfileSettings:
    """A step or ramp of the drive torque (:mod:`gear_rig_sim.model.torque_profile`)."""

    type: str = param(
        "", "drive-torque profile: none | step | ramp (gear_rig_sim.model.torque_profile)", "choice",
        default="none", choices=PROFILE_TYPES,
    )
    start: float = param("s", "time at which the step or ramp begins", "nonnegative", default=0.0)
    duration: float = param("s", "length of the ramp", "positive", default=0.1)
    torque: float = param("N m", "drive torque after the step or ramp", default=45.0)


@dataclass(frozen=True)
class Tooth:
    """Tooth face width and material for :mod:`gear_rig_sim.model.tooth_stiffness` (the module and
    pressure angle follow from the centre distance, tooth numbers and base radii)."""

    face_width: float = param(
        "m", "face width L (not in the paper; used by the tooth-stiffness model)", "positive", default=0.01
    )
    youngs_modulus: float = param("Pa", "Young's modulus E (paper section 4, case 2)", "positive", default=2.1e11)
    poisson_ratio: float = param("", "Poisson's ratio nu (steel)", "fraction", default=0.3)
    rim_ratio: float = param(
        "", "root radius over bore radius, h_f of Sainsot's fillet-foundation fit", "positive", default=2.0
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
    sensor: Sensor = section()
    integrator: Integrator = section()
    output: Output = section()
    initial: Initial = section()
    rig: RigSettings = section()
    fault: Fault = section()
    backlash: Backlash = section()
    profile: TorqueProfileSettings = section()
    tooth: Tooth = section()

    @property
    def decimation(self) -> int:
        """Integrator steps per output sample."""
        return round(1.0 / (self.output.sample_rate * self.integrator.dt))

    @property
    def sample_period(self) -> float:
        """Output sample period, s (an exact multiple of dt)."""
        return self.decimation * self.integrator.dt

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


def _section_types() -> dict[str, type]:
    """Section name → its dataclass, read off the annotations of :class:`Parameters`."""
    hints = get_type_hints(Parameters)
    return {f.name: hints[f.name] for f in fields(Parameters) if "defaults" in f.metadata}


def _schema() -> dict[str, Spec]:
    """Every dotted name with its :class:`Spec`, in the order of the fields."""
    sections = _section_types()
    schema: dict[str, Spec] = {}
    for top in fields(Parameters):
        if top.name not in sections:
            schema[top.name] = top.metadata["spec"]
            continue
        defaults, index = top.metadata["defaults"], top.metadata["index"]
        for f in fields(sections[top.name]):
            spec: Spec = f.metadata["spec"]
            default = defaults.get(f.name, spec.default)
            if default is None:
                raise TypeError(f"{top.name}.{f.name} has no default")
            schema[f"{top.name}.{f.name}"] = replace(spec, default=default, doc=spec.doc.replace("{i}", str(index)))
    return schema


#: The schema: every dotted name, its default, unit, doc and rule (DESIGN.md's order).
#: Sources beside the numbers, PyBaMM style.
SCHEMA: dict[str, Spec] = _schema()

#: The paper's values (Table 1 and section 4 text) as a flat mapping of dotted names.
PAPER_TABLE_1: dict[str, Any] = {key: spec.default for key, spec in SCHEMA.items()}


def nominal_contact_ratio(p: Parameters) -> float:
    """Contact ratio at the nominal centre distance, eq. 6 with d and alpha = acos((R1+R2)/d)."""
    r1, r2, d = p.pinion.base_radius, p.gear.base_radius, p.mesh.center_distance
    line_of_action = math.sqrt(d * d - (r1 + r2) ** 2)  # d sin(alpha)
    return (
        math.sqrt(p.pinion.addendum_radius**2 - r1**2)
        + math.sqrt(p.gear.addendum_radius**2 - r2**2)
        - line_of_action
    ) / p.mesh.base_pitch


def _suggest(key: str) -> str:
    close = difflib.get_close_matches(key, SCHEMA, n=3, cutoff=0.6)
    if close:
        return "did you mean " + " or ".join(close) + "?"
    return "valid names: " + ", ".join(SCHEMA)


def check_names(values: Mapping[str, Any], what: str) -> dict[str, Any]:
    """``values`` as a dict, if every key is a parameter of the schema; ``what`` says where
    the names came from, for the error."""
    for key in values:
        if key not in SCHEMA:
            raise ConfigError(key, f"unknown parameter ({what}); {_suggest(key)}")
    return dict(values)


def _coerce(key: str, raw: Any) -> Any:
    """Check one value against its schema entry and return it in its proper type."""
    spec = SCHEMA[key]
    rule = spec.rule
    if rule == "choice":
        if raw not in spec.choices:
            raise ConfigError(key, f"must be one of {', '.join(spec.choices)} (got {raw!r})")
        return raw
    if rule == "bool":
        if isinstance(raw, bool):
            return raw
        if isinstance(raw, str) and raw.lower() in ("true", "false"):
            return raw.lower() == "true"
        raise ConfigError(key, f"must be true or false (got {raw!r})")
    if isinstance(raw, bool):
        raise ConfigError(key, f"must be a number, not a boolean (got {raw!r})")
    if rule.startswith("int"):
        if isinstance(raw, float) and raw.is_integer():
            raw = int(raw)
        if not isinstance(raw, int):
            raise ConfigError(key, f"must be an integer (got {raw!r})")
        low = int(rule.partition(">=")[2])
        if raw < low:
            raise ConfigError(key, f"must be at least {low} (got {raw})")
        return raw
    if isinstance(raw, str):
        try:
            raw = float(raw)  # YAML 1.1 reads 1e6 as a string
        except ValueError:
            raise ConfigError(key, f"must be a number (got {raw!r})") from None
    if not isinstance(raw, (int, float)):
        raise ConfigError(key, f"must be a number (got {raw!r})")
    value = float(raw)
    unit = f" {spec.unit}" if spec.unit else ""
    if not math.isfinite(value):
        raise ConfigError(key, f"must be finite (got {value})")
    if rule == "positive" and value <= 0.0:
        raise ConfigError(key, f"must be positive (got {value:g}{unit})")
    if rule == "nonnegative" and value < 0.0:
        raise ConfigError(key, f"must not be negative (got {value:g}{unit})")
    if rule == "fraction" and not 0.0 <= value < 1.0:
        raise ConfigError(key, f"must lie in [0, 1) (got {value:g})")
    return value


def _check_physics(p: Parameters) -> None:
    """Cross-parameter rules: a gear pair that can mesh, a stable and consistent integrator."""
    r1, r2, d = p.pinion.base_radius, p.gear.base_radius, p.mesh.center_distance
    if r1 + r2 >= d:
        raise ConfigError(
            "mesh.center_distance",
            f"{d:g} m is not larger than the sum of the base radii R1+R2 = {r1 + r2:g} m "
            "(the pressure angle of eq. 3 would not exist)",
        )
    for name, body in (("pinion", p.pinion), ("gear", p.gear)):
        if body.addendum_radius <= body.base_radius:
            raise ConfigError(
                f"{name}.addendum_radius",
                f"{body.addendum_radius:g} m must exceed the base radius {body.base_radius:g} m",
            )
    ratio_teeth = p.pinion.teeth / p.gear.teeth
    ratio_radii = r1 / r2
    if abs(ratio_radii / ratio_teeth - 1.0) > 1e-3:
        raise ConfigError(
            "gear.base_radius",
            f"base radii ratio R1/R2 = {ratio_radii:.5f} differs from the tooth ratio "
            f"N1/N2 = {ratio_teeth:.5f}: involute gears of one base pitch need R1/R2 = N1/N2",
        )
    m_p = nominal_contact_ratio(p)
    if m_p < 1.0:
        raise ConfigError(
            "mesh.base_pitch",
            f"the nominal contact ratio (eq. 6) is {m_p:.3f} < 1: the teeth would lose contact",
        )
    if abs(p.load.drive_torque) > p.load.max_torque:
        raise ConfigError(
            "load.drive_torque",
            f"|{p.load.drive_torque:g}| N m exceeds load.max_torque = {p.load.max_torque:g} N m",
        )
    integ = p.integrator
    if not 0.5 <= integ.gamma <= 1.0:
        raise ConfigError("integrator.gamma", f"must lie in [0.5, 1] (got {integ.gamma:g})")
    if not 0.0 < integ.beta <= 0.5:
        raise ConfigError("integrator.beta", f"must lie in (0, 0.5] (got {integ.beta:g})")
    steps = 1.0 / (p.output.sample_rate * integ.dt)
    if steps < 1.0 - 1e-9:
        raise ConfigError(
            "output.sample_rate",
            f"{p.output.sample_rate:g} Hz is above the integration rate 1/dt = {1.0 / integ.dt:g} Hz",
        )
    if abs(steps - round(steps)) > 1e-6 * steps:
        raise ConfigError(
            "output.sample_rate",
            f"the sample period must be a whole number of time steps (1/(rate*dt) = {steps:.6g})",
        )
    if abs(p.profile.torque) > p.load.max_torque:
        raise ConfigError(
            "profile.torque", f"|{p.profile.torque:g}| N m exceeds load.max_torque = {p.load.max_torque:g} N m"
        )
    if p.decimation % p.sensor.oversampling != 0:
        raise ConfigError(
            "sensor.oversampling",
            f"{p.sensor.oversampling} does not divide the {p.decimation} time steps of one output sample",
        )
    wheel_teeth = p.pinion.teeth if p.fault.wheel == "pinion" else p.gear.teeth
    if p.fault.tooth >= wheel_teeth:
        raise ConfigError(
            "fault.tooth", f"{p.fault.tooth} is not a tooth of the {p.fault.wheel} (0 to {wheel_teeth - 1})"
        )


def from_flat(values: Mapping[str, Any]) -> Parameters:
    """Validate a flat mapping of dotted names (missing names take the defaults)."""
    flat = dict(PAPER_TABLE_1)
    flat.update(check_names(values, "parameter"))
    checked = {key: _coerce(key, flat[key]) for key in SCHEMA}
    sections: dict[str, dict[str, Any]] = {}
    top: dict[str, Any] = {}
    for key, value in checked.items():
        section, _, name = key.partition(".")
        if name:
            sections.setdefault(section, {})[name] = value
        else:
            top[key] = value
    built = {name: cls(**sections[name]) for name, cls in _section_types().items()}
    params = Parameters(**top, **built)
    _check_physics(params)
    return params


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings to dotted names; ``ros__parameters`` levels are unwrapped."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        key = str(key)
        if isinstance(value, Mapping) and "ros__parameters" in value:
            flat.update(flatten(value["ros__parameters"], prefix))
        elif isinstance(value, Mapping):
            flat.update(flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a parameter file (plain nested YAML or a ROS 2 params file) as dotted names."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(str(path), f"cannot read the parameter file ({exc.strerror})") from None
    try:
        tree = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(str(path), f"not valid YAML ({exc})") from None
    if tree is None:
        return {}
    if not isinstance(tree, Mapping):
        raise ConfigError(str(path), "a parameter file must hold a mapping of names to values")
    return flatten(tree)


def parse_overrides(items: Iterable[str]) -> dict[str, Any]:
    """``KEY=VALUE`` strings (VALUE read as YAML) to a mapping of dotted names."""
    overrides: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(item, "an override must look like KEY=VALUE")
        try:
            overrides[key] = yaml.safe_load(text) if text.strip() else text
        except yaml.YAMLError:
            overrides[key] = text
    return overrides


def load_params(
    path: str | Path | None = None,
    overrides: Iterable[str] | Mapping[str, Any] = (),
) -> Parameters:
    """Defaults, then the file (if any), then the overrides; validated.

    Args:
        path: a YAML parameter file (plain nested keys, dotted keys or ROS ``ros__parameters``).
        overrides: ``KEY=VALUE`` strings or a mapping of dotted names to values.
    """
    flat: dict[str, Any] = read_yaml(path) if path is not None else {}
    check_names(flat, f"in {path}")
    if isinstance(overrides, Mapping):
        extra = dict(overrides)
    else:
        extra = parse_overrides(overrides)
    flat.update(check_names(extra, "override"))
    return from_flat(flat)


def default_params() -> Parameters:
    """The paper's parameter set (Table 1 and section 4)."""
    return from_flat({})


__all__ = [
    "MODELS",
    "PAPER_TABLE_1",
    "SCHEMA",
    "Backlash",
    "Fault",
    "GearBody",
    "Initial",
    "Integrator",
    "Load",
    "Mesh",
    "Output",
    "Parameters",
    "RigSettings",
    "Sensor",
    "Tooth",
    "TorqueProfileSettings",
    "check_names",
    "default_params",
    "flatten",
    "from_flat",
    "load_params",
    "nominal_contact_ratio",
    "parse_overrides",
    "read_yaml",
]
