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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from gear_rig_sim.errors import ConfigError

MODELS = ("new", "previous", "torsional")
INITIAL_STATES = ("rest", "steady")
FAULT_TYPES = ("none", "crack", "chip", "pitting")
FAULT_WHEELS = ("pinion", "gear")
PROFILE_TYPES = ("none", "step", "ramp")


@dataclass(frozen=True)
class Spec:
    """One parameter of the schema: default, type, unit and the rule it must satisfy."""

    default: Any
    unit: str
    doc: str
    rule: str = "finite"  # finite | positive | nonnegative | fraction | choice | bool | int>=N


_TABLE = "paper Table 1"
_SEC4 = "paper section 4"

#: The schema, in the order of DESIGN.md. Sources beside the numbers, PyBaMM style.
SCHEMA: dict[str, Spec] = {
    "model": Spec("new", "", "new (eqs. 2-26) | previous (eqs. 29-36) | torsional (eqs. 37-38)", "choice"),
    "pinion.teeth": Spec(20, "", f"tooth number N1 ({_TABLE})", "int>=3"),
    "gear.teeth": Spec(30, "", f"tooth number N2 ({_TABLE})", "int>=3"),
    "pinion.base_radius": Spec(0.0188, "m", f"base circle radius R1 ({_TABLE})", "positive"),
    "gear.base_radius": Spec(0.0282, "m", f"base circle radius R2 ({_TABLE})", "positive"),
    "pinion.addendum_radius": Spec(0.022, "m", f"addendum circle radius A1 ({_TABLE})", "positive"),
    "gear.addendum_radius": Spec(0.032, "m", f"addendum circle radius A2 ({_TABLE})", "positive"),
    "pinion.mass": Spec(0.0784, "kg", f"mass m1 ({_TABLE})", "positive"),
    "gear.mass": Spec(0.1765, "kg", f"mass m2 ({_TABLE})", "positive"),
    "pinion.inertia": Spec(1.39e-5, "kg m^2", f"mass moment of inertia I1 ({_TABLE})", "positive"),
    "gear.inertia": Spec(7.01e-5, "kg m^2", f"mass moment of inertia I2 ({_TABLE})", "positive"),
    "pinion.eccentricity": Spec(
        0.0, "m", "mass-centre eccentricity eps1 (eq. 1; not given in the paper)", "nonnegative"
    ),
    "gear.eccentricity": Spec(0.0, "m", "mass-centre eccentricity eps2 (eq. 1; not given in the paper)", "nonnegative"),
    "pinion.bearing_stiffness": Spec(1.0e6, "N/m", f"bearing stiffness k1 ({_TABLE})", "positive"),
    "gear.bearing_stiffness": Spec(1.0e6, "N/m", f"bearing stiffness k2 ({_TABLE})", "positive"),
    "pinion.radial_damping": Spec(5.6, "N s/m", f"radial bearing damping c1 ({_TABLE})", "nonnegative"),
    "gear.radial_damping": Spec(8.4, "N s/m", f"radial bearing damping c2 ({_TABLE})", "nonnegative"),
    "pinion.torsional_damping": Spec(0.1, "N m s", f"torsional bearing damping ct1 ({_TABLE})", "nonnegative"),
    "gear.torsional_damping": Spec(0.1, "N m s", f"torsional bearing damping ct2 ({_TABLE})", "nonnegative"),
    "mesh.center_distance": Spec(0.050, "m", f"nominal centre distance d ({_SEC4})", "positive"),
    "mesh.base_pitch": Spec(0.0059, "m", f"base pitch p_b ({_SEC4})", "positive"),
    "mesh.stiffness_one_pair": Spec(0.75e8, "N/m", f"mesh stiffness k_l, one pair in contact ({_TABLE})", "positive"),
    "mesh.stiffness_two_pair": Spec(1.25e8, "N/m", f"mesh stiffness k_u, two pairs in contact ({_TABLE})", "positive"),
    "mesh.damping": Spec(1.8, "N s/m", f"mesh damping c_m ({_TABLE})", "nonnegative"),
    "load.drive_torque": Spec(45.0, "N m", f"drive torque M on the pinion, eq. 11 ({_SEC4})", "finite"),
    "load.max_torque": Spec(200.0, "N m", "largest |torque command| the rig accepts", "positive"),
    "sensor.radius": Spec(0.07, "m", f"accelerometer distance from the pinion centre ({_SEC4})", "positive"),
    "integrator.dt": Spec(1.0e-6, "s", "Newmark time step (the paper uses 1e-9 s)", "positive"),
    "integrator.beta": Spec(0.25, "", "Newmark beta (1/4: average acceleration)", "nonnegative"),
    "integrator.gamma": Spec(0.5, "", "Newmark gamma (1/2: no numerical damping)", "nonnegative"),
    "integrator.tolerance": Spec(1.0e-8, "", "relative tolerance of the implicit step's iteration", "positive"),
    "integrator.max_iterations": Spec(25, "", "iteration limit of the implicit step", "int>=1"),
    "output.sample_rate": Spec(50000.0, "Hz", "output samples per simulated second", "positive"),
    "initial.state": Spec("rest", "", "rest (q = 0, as in the paper) | steady (loaded steady state)", "choice"),
    "rig.real_time_factor": Spec(1.0, "", "simulated seconds per wall-clock second of the live rig", "positive"),
    "rig.tick_rate": Spec(100.0, "Hz", "rate at which the live rig advances the model", "positive"),
    "rig.publish_rate": Spec(100.0, "Hz", "rate of the per-quantity topics", "positive"),
    "rig.publish_clock": Spec(True, "", "publish /clock with the simulation time", "bool"),
    # --- faults and sensor realism (issue 7; all off by default, docs/faults.md) ---------
    "fault.type": Spec("none", "", "tooth fault: none | crack | chip | pitting (docs/faults.md)", "choice"),
    "fault.wheel": Spec("pinion", "", "wheel carrying the faulty tooth: pinion | gear", "choice"),
    "fault.tooth": Spec(0, "", "index of the faulty tooth (tooth n meshes in mesh cycles n, n+N, ...)", "int>=0"),
    "fault.severity": Spec(
        0.0, "", "crack: depth as a fraction of the depth that reaches the centre line; "
        "chip: lost fraction of the face width", "fraction",
    ),
    "fault.profile_error": Spec(
        0.0, "m", "pitting/wear: material removed from the faulty flank along the line of action (e of eq. 5)",
        "nonnegative",
    ),
    "backlash.enabled": Spec(
        False, "", "contact loss: no tensile mesh force, back-flank contact beyond the backlash", "bool"
    ),
    "backlash.width": Spec(1.0e-4, "m", "circumferential backlash along the line of action", "nonnegative"),
    "sensor.noise_density": Spec(0.0, "m/s^2/sqrt(Hz)", "accelerometer white-noise density (one-sided)", "nonnegative"),
    "sensor.seed": Spec(0, "", "seed of the noise generator (numpy PCG64)", "int>=0"),
    "sensor.oversampling": Spec(
        1, "", "internal samples per output sample; > 1 adds an anti-alias FIR and decimation", "int>=1"
    ),
    "profile.type": Spec(
        "none", "", "drive-torque profile: none | step | ramp (gear_rig_sim.model.profiles)", "choice"
    ),
    "profile.start": Spec(0.0, "s", "time at which the step or ramp begins", "nonnegative"),
    "profile.duration": Spec(0.1, "s", "length of the ramp", "positive"),
    "profile.torque": Spec(45.0, "N m", "drive torque after the step or ramp", "finite"),
    "tooth.face_width": Spec(
        0.01, "m", "face width L (not in the paper; used by the tooth-stiffness model)", "positive"
    ),
    "tooth.youngs_modulus": Spec(2.1e11, "Pa", "Young's modulus E (paper section 4, case 2)", "positive"),
    "tooth.poisson_ratio": Spec(0.3, "", "Poisson's ratio nu (steel)", "fraction"),
    "tooth.rim_ratio": Spec(
        2.0, "", "root radius over bore radius, h_f of Sainsot's fillet-foundation fit", "positive"
    ),
}

_CHOICES = {"model": MODELS, "initial.state": INITIAL_STATES, "fault.type": FAULT_TYPES, "fault.wheel": FAULT_WHEELS,
            "profile.type": PROFILE_TYPES}

#: The paper's values (Table 1 and section 4 text) as a flat mapping of dotted names.
PAPER_TABLE_1: dict[str, Any] = {key: spec.default for key, spec in SCHEMA.items()}


@dataclass(frozen=True)
class GearBody:
    """One wheel (pinion or gear) and its bearing; SI units."""

    teeth: int
    base_radius: float  #: m
    addendum_radius: float  #: m
    mass: float  #: kg
    inertia: float  #: kg m^2
    eccentricity: float  #: m
    bearing_stiffness: float  #: N/m
    radial_damping: float  #: N s/m
    torsional_damping: float  #: N m s


@dataclass(frozen=True)
class Mesh:
    """The tooth mesh: nominal centre distance, base pitch, square-wave stiffness, damping."""

    center_distance: float  #: m
    base_pitch: float  #: m
    stiffness_one_pair: float  #: N/m (k_l)
    stiffness_two_pair: float  #: N/m (k_u)
    damping: float  #: N s/m


@dataclass(frozen=True)
class Load:
    drive_torque: float  #: N m
    max_torque: float  #: N m


@dataclass(frozen=True)
class Sensor:
    radius: float  #: m
    noise_density: float  #: (m/s^2)/sqrt(Hz), one-sided
    seed: int
    oversampling: int  #: internal samples per output sample


@dataclass(frozen=True)
class Fault:
    """A localized tooth fault (docs/faults.md); ``type == "none"`` is the paper's healthy pair."""

    type: str
    wheel: str
    tooth: int
    severity: float  #: crack depth fraction or lost face-width fraction
    profile_error: float  #: m


@dataclass(frozen=True)
class Backlash:
    enabled: bool
    width: float  #: m, along the line of action


@dataclass(frozen=True)
class Profile:
    """A step or ramp of the drive torque (gear_rig_sim.model.profiles)."""

    type: str
    start: float  #: s
    duration: float  #: s
    torque: float  #: N m


@dataclass(frozen=True)
class Tooth:
    """Tooth face width and material for :mod:`gear_rig_sim.model.tooth_stiffness` (the module and
    pressure angle follow from the centre distance, tooth numbers and base radii)."""

    face_width: float  #: m
    youngs_modulus: float  #: Pa
    poisson_ratio: float
    rim_ratio: float  #: root radius / bore radius


@dataclass(frozen=True)
class Integrator:
    dt: float  #: s
    beta: float
    gamma: float
    tolerance: float
    max_iterations: int


@dataclass(frozen=True)
class Output:
    sample_rate: float  #: Hz


@dataclass(frozen=True)
class Initial:
    state: str


@dataclass(frozen=True)
class Rig:
    """Settings of the live (wall-clock paced) rig."""

    real_time_factor: float
    tick_rate: float  #: Hz
    publish_rate: float  #: Hz
    publish_clock: bool


@dataclass(frozen=True)
class Parameters:
    """A complete, validated parameter set."""

    model: str
    pinion: GearBody
    gear: GearBody
    mesh: Mesh
    load: Load
    sensor: Sensor
    integrator: Integrator
    output: Output
    initial: Initial
    rig: Rig
    fault: Fault
    backlash: Backlash
    profile: Profile
    tooth: Tooth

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
        choices = _CHOICES[key]
        if raw not in choices:
            raise ConfigError(key, f"must be one of {', '.join(choices)} (got {raw!r})")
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
    for key, value in checked.items():
        section, _, name = key.partition(".")
        if name:
            sections.setdefault(section, {})[name] = value
    built: dict[str, Any] = {
        "pinion": GearBody(**sections["pinion"]),
        "gear": GearBody(**sections["gear"]),
        "mesh": Mesh(**sections["mesh"]),
        "load": Load(**sections["load"]),
        "sensor": Sensor(**sections["sensor"]),
        "integrator": Integrator(**sections["integrator"]),
        "output": Output(**sections["output"]),
        "initial": Initial(**sections["initial"]),
        "rig": Rig(**sections["rig"]),
        "fault": Fault(**sections["fault"]),
        "backlash": Backlash(**sections["backlash"]),
        "profile": Profile(**sections["profile"]),
        "tooth": Tooth(**sections["tooth"]),
    }
    params = Parameters(model=checked["model"], **built)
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
    "Profile",
    "Rig",
    "Sensor",
    "Tooth",
    "check_names",
    "default_params",
    "flatten",
    "from_flat",
    "load_params",
    "nominal_contact_ratio",
    "parse_overrides",
    "read_yaml",
]
