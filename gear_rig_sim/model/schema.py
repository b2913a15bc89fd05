"""The machinery of the parameter schema: how a section's field declares its parameter (unit,
source, rule and bounds: :func:`param`), how a section is placed in the parameter set
(:func:`section`), how the dotted names are read off the dataclasses (:func:`build_schema`),
and how one value is checked against its entry (:func:`coerce`; strings from ``--set`` must
spell a value of the parameter's type, YAML 1.2's way).
"""

from __future__ import annotations

import difflib
import functools
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, field, fields, replace
from typing import Any, get_type_hints

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.model.channels import CHANNELS


@dataclass(frozen=True)
class Spec:
    """One parameter of the schema: default, type, unit and the rule it must satisfy."""

    default: Any
    unit: str
    doc: str
    rule: str = "finite"  #: finite | positive | nonnegative | fraction | choice | bool | int>=N
    choices: tuple[str, ...] = ()  #: the valid values of a ``choice``
    maximum: float | None = None  #: the largest value accepted (a bound of sanity, in the unit)
    minimum: float | None = None  #: the smallest value accepted, beyond what ``rule`` says


def param(
    unit: str,
    doc: str,
    rule: str = "finite",
    *,
    default: Any = None,
    choices: tuple[str, ...] = (),
    maximum: float | None = None,
    minimum: float | None = None,
    bounds: tuple[float, float] | None = None,
) -> Any:
    """Declare a parameter on a section's dataclass field: its unit, doc and rule (and the
    default where the section does not give one, see :func:`section`); ``bounds`` is
    ``(minimum, maximum)`` at once."""
    if bounds is not None:
        minimum, maximum = bounds
    return field(metadata={"spec": Spec(default, unit, doc, rule, choices, maximum, minimum)})


def section(index: int = 0, **defaults: Any) -> Any:
    """Declare a section of :class:`Parameters`; ``defaults`` override its fields' defaults and
    ``index`` fills the ``{i}`` of their docs (1: the pinion, 2: the gear)."""
    return field(metadata={"defaults": defaults, "index": index})


@functools.lru_cache(maxsize=8)
def section_types(root: type) -> dict[str, type]:
    """Section name → its dataclass, read off the annotations of ``root`` (the parameter set;
    once per process: every parameter set built asks). Do not change the dict returned."""
    hints = get_type_hints(root)
    return {f.name: hints[f.name] for f in fields(root) if "defaults" in f.metadata}


def build_schema(root: type) -> dict[str, Spec]:
    """Every dotted name of the parameter set ``root`` with its :class:`Spec`, in the order of
    the fields (top-level parameters by their own name, section fields as ``section.name``)."""
    sections = section_types(root)
    schema: dict[str, Spec] = {}
    for top in fields(root):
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


def suggest(key: str, names: Iterable[str]) -> str:
    """What to say of an unknown name: the close ones, or every valid one."""
    names = list(names)
    close = difflib.get_close_matches(key, names, n=3, cutoff=0.6)
    if close:
        return "did you mean " + " or ".join(close) + "?"
    return "valid names: " + ", ".join(names)


#: Numbers as YAML 1.2's core schema writes them (no sexagesimal 1:30, no 1_000, no 0x10 for
#: a float): what a string from ``--set`` or a quoted YAML value must look like.
_INT_TEXT = re.compile(r"[-+]?[0-9]+")
_FLOAT_TEXT = re.compile(r"[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?")


def coerce(key: str, spec: Spec, raw: Any) -> Any:
    """Check the value of ``key`` against its schema entry ``spec`` and return it in its proper
    type (strings, as ``--set`` gives them, must spell a value of that type)."""
    rule = spec.rule
    text = raw.strip() if isinstance(raw, str) else None
    if rule == "channels":
        return _channel_selection(key, raw)
    if rule == "choice":
        if raw not in spec.choices:
            raise ConfigError(key, f"must be one of {', '.join(spec.choices)} (got {raw!r})")
        return raw
    if rule == "bool":
        if isinstance(raw, bool):
            return raw
        if text is not None and text.lower() in ("true", "false"):
            return text.lower() == "true"
        raise ConfigError(key, f"must be true or false (got {raw!r})")
    if isinstance(raw, bool):
        raise ConfigError(key, f"must be a number, not a boolean (got {raw!r})")
    if rule.startswith("int"):
        if text is not None and _INT_TEXT.fullmatch(text):
            raw = int(text)
        elif isinstance(raw, float) and raw.is_integer():
            raw = int(raw)
        if not isinstance(raw, int):
            raise ConfigError(key, f"must be an integer (got {raw!r})")
        low = int(rule.partition(">=")[2])
        if raw < low:
            raise ConfigError(key, f"must be at least {low} (got {raw})")
        if spec.maximum is not None and raw > spec.maximum:
            raise ConfigError(key, f"must be at most {int(spec.maximum)} (got {raw})")
        return raw
    if text is not None:
        if text.lower().lstrip("+-").lstrip(".") in ("nan", "inf", "infinity"):
            raise ConfigError(key, f"must be finite (got {raw!r})")
        if not _FLOAT_TEXT.fullmatch(text):
            raise ConfigError(key, f"must be a number (got {raw!r})")
        raw = float(text)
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
    if spec.maximum is not None and value > spec.maximum:
        raise ConfigError(key, f"must be at most {spec.maximum:g}{unit} (got {value:g}{unit})")
    if spec.minimum is not None and value < spec.minimum:
        raise ConfigError(key, f"must be at least {spec.minimum:g}{unit} (got {value:g}{unit})")
    return value


def _channel_selection(key: str, raw: Any) -> str:
    """``output.channels`` in its normal form: ``all``, ``contract`` or known names in table order, t first."""
    if not isinstance(raw, str) or not raw.strip():
        raise ConfigError(key, f"must be all, contract or channel names joined by commas (got {raw!r})")
    text = raw.strip()
    if text in ("all", "contract"):
        return text
    names = [name.strip() for name in text.split(",")]
    if "" in names:
        raise ConfigError(key, f"an empty channel name in {text!r} (names joined by single commas)")
    unknown = [name for name in names if name not in CHANNELS]
    if unknown:
        raise ConfigError(key, f"no channel {unknown[0]!r}; channels: {', '.join(CHANNELS)}")
    repeated = sorted({name for name in names if names.count(name) > 1}, key=names.index)
    if repeated:
        raise ConfigError(key, f"channel {repeated[0]!r} named twice in {text!r}")
    return ",".join(name for name in CHANNELS if name == "t" or name in names)


__all__ = ["Spec", "build_schema", "coerce", "param", "section", "section_types", "suggest"]
