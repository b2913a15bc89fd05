"""Reading YAML as YAML 1.2, bounded: every YAML file of the project (``--config``, a sweep's
scenario and base, the ``--params-file`` of either side) goes through :func:`load_yaml_file`
(:func:`read_text`, a checked, size-bounded UTF-8 read, then :func:`load_yaml`, PyYAML's safe
loader with YAML 1.2's core schema); the dds side's ``-p`` values and a sweep's
``--storage-option`` values through :func:`load_value`. :func:`flatten` makes nested names dotted.

The bounds (the constants below), each refused in one line naming the file and the bound before
the work it would cost (the project's own files are under 10 KB, 1,000 values and 8 levels):
1 MiB a file (a scenario: the sweep's 16 MiB), 32 levels of nesting, 100,000 values with an
alias counted at each use with all it names (a "billion laughs" of a few hundred bytes is
refused at once), 10,000 keys a mapping of at most 1,000 characters each, integers of at most
1,000 digits; no key given twice in one mapping, nor one dotted name twice (``pinion: {mass: 1}``
beside ``pinion.mass: 2``; both lines are said), no alias inside the node it names. libyaml
parses where PyYAML has it (50 times PyYAML's own speed); the bounds are checked either way.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.resolver import Resolver

from gear_rig_sim.errors import ConfigError

try:  # libyaml's scanner and parser (PyYAML's wheels have it)
    from yaml.cyaml import CParser as _Parser
except ImportError:  # pragma: no cover - a PyYAML built without libyaml: its own reader and parser
    class _Parser(yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser):  # type: ignore[no-redef]
        def __init__(self, stream: str) -> None:
            yaml.reader.Reader.__init__(self, stream)
            yaml.scanner.Scanner.__init__(self)
            yaml.parser.Parser.__init__(self)

#: Deepest nesting of a parameter file's names (``section.name``; a little slack for errors to
#: name the unknown key rather than its depth).
MAX_NAME_DEPTH = 4
#: Deepest nesting any YAML file of the project may have (refused while parsing, before the
#: recursion of the composer or of a reader runs out).
MAX_YAML_DEPTH = 32
#: Largest parameter file or ROS 2 params file, bytes (the project's own are about 6 KB).
MAX_YAML_BYTES = 2**20
#: Most values in one YAML document (scalars, sequences, mappings and mapping keys), an alias
#: counted at each use with everything under its anchor (the project's largest file has ~800;
#: composing 100,000 takes about a second).
MAX_YAML_NODES = 100_000
#: Most keys in one mapping (a parameter file has about 80 names).
MAX_YAML_KEYS = 10_000
#: Longest mapping key, characters (the longest parameter names are QoS overrides, ~80).
MAX_YAML_KEY_CHARS = 1_000
#: Most digits of an integer (Python refuses to print one of more than 4,300 decimal digits).
MAX_INT_DIGITS = 1_000

_MERGE_TAG = "tag:yaml.org,2002:merge"


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings to dotted names."""
    flat: dict[str, Any] = {}
    if prefix.count(".") >= MAX_NAME_DEPTH:
        raise ConfigError(f"{prefix}...", "nested too deeply to be a parameter (names are SECTION.NAME)")
    for key, value in tree.items():
        if isinstance(value, Mapping):
            flat.update(flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


class YamlRefused(yaml.YAMLError):
    """A YAML document this module does not read: beyond one of its bounds, with a key given
    twice or a recursive alias (the message says which, and where)."""


class YamlTooDeep(YamlRefused):
    """A YAML document nested deeper than :data:`MAX_YAML_DEPTH`."""


def _line(mark: Any) -> int:
    return int(mark.line) + 1 if mark is not None else 0


class Yaml12Loader(Composer, _Parser, SafeConstructor, Resolver):
    """PyYAML's safe loader (libyaml's parser where there is one) with YAML 1.2's core schema for
    plain scalars, refusing while it composes what is beyond the module's bounds (:class:`YamlRefused`).

    PyYAML implements YAML 1.1, where ``1:30`` is 90 (sexagesimal), ``yes``/``on`` are true,
    ``010`` is 8 (octal) and ``1_000`` is 1000; under 1.2 the first two are strings and the
    others 10 and a string. ROS 2's own parser and most users read the file as 1.2.
    """

    def __init__(self, stream: str) -> None:
        _Parser.__init__(self, stream)
        Composer.__init__(self)
        SafeConstructor.__init__(self)
        Resolver.__init__(self)
        self._nodes = 0  # values composed so far, aliases expanded
        self._heights: list[int] = []  # per open node: the height of its tallest child so far
        self._anchored: dict[str, tuple[int, int]] = {}  # anchor: (values, height) it names

    def _count(self, nodes: int, mark: Any) -> None:
        self._nodes += nodes
        if self._nodes > MAX_YAML_NODES:
            raise YamlRefused(f"holds more than {MAX_YAML_NODES} values (an alias counted at each use "
                              f"with all it names; at line {_line(mark)})")

    def _nest(self, height: int, mark: Any) -> None:
        """A child of ``height`` levels in the node being composed (refused beyond the depth)."""
        if len(self._heights) + height > MAX_YAML_DEPTH + 1:
            raise YamlTooDeep(f"nested more than {MAX_YAML_DEPTH} levels deep (at line {_line(mark)})")
        if self._heights:
            self._heights[-1] = max(self._heights[-1], height)

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            named = self._anchored.get(event.anchor)
            if named is None and event.anchor in self.anchors:
                raise YamlRefused(f"the alias *{event.anchor} at line {_line(event.start_mark)} is inside "
                                  "the node it names (a recursive structure)")
            if named is not None:
                self._count(named[0], event.start_mark)
                self._nest(named[1], event.start_mark)
            return super().compose_node(parent, index)
        self._count(1, event.start_mark)
        self._nest(1, event.start_mark)
        start = self._nodes
        self._heights.append(0)
        node = super().compose_node(parent, index)
        height = self._heights.pop() + 1
        self._nest(height, event.start_mark)
        if getattr(event, "anchor", None) is not None:
            self._anchored[event.anchor] = (self._nodes - start + 1, height)
        return node

    def compose_mapping_node(self, anchor: Any) -> Any:
        node = super().compose_mapping_node(anchor)
        self._check_keys(node)
        return node

    def _check_keys(self, node: yaml.MappingNode) -> None:
        """At most :data:`MAX_YAML_KEYS` keys of bounded length, none given twice, nor one dotted
        name twice (``pinion.mass`` beside ``pinion: {mass: ...}``, as :func:`flatten` reads them)."""
        if len(node.value) > MAX_YAML_KEYS:
            raise YamlRefused(f"the mapping at line {_line(node.start_mark)} holds more than {MAX_YAML_KEYS} keys")
        seen: dict[Any, int] = {}
        groups: dict[str, list[tuple[str, yaml.Node, int]]] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == _MERGE_TAG:
                continue  # a merge, or a collection as a key (refused while constructing)
            line = _line(key_node.start_mark)
            if len(key_node.value) > MAX_YAML_KEY_CHARS:
                raise YamlRefused(f"the key at line {line} is longer than {MAX_YAML_KEY_CHARS} characters")
            key = self.construct_object(key_node)
            if key in seen:
                raise YamlRefused(f"{key} is given twice (lines {seen[key]} and {line}); give each key once")
            seen[key] = line
            groups.setdefault(str(key).split(".", 1)[0], []).append((str(key), value_node, line))
        for members in groups.values():
            if len(members) > 1:
                names: dict[str, int] = {}
                for name, value_node, line in members:
                    self._dotted(name, value_node, line, names)

    def _dotted(self, name: str, node: yaml.Node, line: int, names: dict[str, int]) -> None:
        """Record in ``names`` the dotted names that ``name: node`` gives (through nested mappings,
        as :func:`flatten` makes them); one given twice is refused."""
        if isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                if isinstance(key_node, yaml.ScalarNode) and key_node.tag != _MERGE_TAG:
                    key = self.construct_object(key_node)
                    self._dotted(f"{name}.{key}", value_node, _line(key_node.start_mark), names)
            return
        if name in names:
            raise YamlRefused(f"{name} is given twice (lines {names[name]} and {line}: a dotted name and "
                              "a nested one name the same key); give each key once")
        names[name] = line

    def construct_object(self, node: Any, deep: bool = False) -> Any:
        try:
            return super().construct_object(node, deep)
        except (ArithmeticError, AttributeError, LookupError, TypeError, ValueError) as exc:
            # a scalar its tag cannot hold (2001-02-30, !!int abc, !!bool x): PyYAML's own error
            shown = repr(node.value[:40]) if isinstance(node.value, str) else f"a {node.id}"
            raise yaml.constructor.ConstructorError(
                None, None, f"{node.tag.rsplit(':', 1)[-1]} {shown} cannot be read ({exc})", node.start_mark
            ) from None


Yaml12Loader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag.rsplit(":", 1)[-1] not in ("bool", "int", "float")]
    for first, resolvers in Resolver.yaml_implicit_resolvers.items()
}
Yaml12Loader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
Yaml12Loader.add_implicit_resolver(
    "tag:yaml.org,2002:int", re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$"), list("-+0123456789")
)
Yaml12Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+.0123456789"),
)


def _construct_int(loader: Yaml12Loader, node: yaml.ScalarNode) -> int:
    text = str(loader.construct_scalar(node))
    digits = text.lstrip("+-")
    if len(digits[2:] if digits.startswith(("0o", "0x")) else digits) > MAX_INT_DIGITS:
        raise YamlRefused(f"the integer at line {_line(node.start_mark)} has more than {MAX_INT_DIGITS} digits")
    if text.startswith(("0o", "0x")):
        return int(text[2:], 8 if text[1] == "o" else 16)
    return int(text, 10)  # 010 is ten under YAML 1.2


Yaml12Loader.add_constructor("tag:yaml.org,2002:int", _construct_int)


def _parse(text: str) -> Any:
    """``text`` through :class:`Yaml12Loader`; libyaml's nesting limit (1,000) is ours too."""
    try:
        return yaml.load(text, Loader=Yaml12Loader)
    except yaml.MarkedYAMLError as exc:
        if "maximum nesting depth" in str(exc.problem):
            raise YamlTooDeep(f"nested more than {MAX_YAML_DEPTH} levels deep") from None
        raise


def load_yaml(text: str, source: str) -> Any:
    """Parse YAML text with :class:`Yaml12Loader`, within the module's bounds; every failure is
    a ConfigError naming ``source`` (and the bound, or the line)."""
    try:
        return _parse(text)
    except (YamlTooDeep, RecursionError):
        raise ConfigError(source, f"nested too deeply (more than {MAX_YAML_DEPTH} levels)") from None
    except YamlRefused as exc:
        raise ConfigError(source, str(exc)) from None
    except yaml.YAMLError as exc:
        raise ConfigError(source, f"not valid YAML ({' '.join(str(exc).split())})") from None
    except UnicodeEncodeError as exc:  # a lone surrogate (undecodable bytes of a command line)
        raise ConfigError(source, f"is not UTF-8 text (character {exc.start})") from None


def load_value(text: str, source: str) -> Any:
    """A command-line value as YAML 1.2 (rcl's rule for ``-p NAME:=VALUE``): the value, or the
    text itself where it is empty or not YAML; beyond the bounds, a ConfigError naming ``source``."""
    if not text.strip():
        return text
    try:
        return _parse(text)
    except YamlRefused as exc:
        raise ConfigError(source, str(exc)) from None
    except (yaml.YAMLError, UnicodeEncodeError):
        return text


def load_yaml_file(path: str | Path, what: str, max_bytes: int = MAX_YAML_BYTES) -> Any:
    """The YAML tree of the file ``path`` (:func:`read_text`, then :func:`load_yaml`), within the
    module's bounds; else a ConfigError naming the file (``what`` it was to be: "a parameter file")."""
    return load_yaml(read_text(path, what, max_bytes), str(path))


def read_text(path: str | Path, what: str, max_bytes: int = MAX_YAML_BYTES) -> str:
    """The UTF-8 text of ``path`` (at most ``max_bytes`` long, :data:`MAX_YAML_BYTES` unless
    said); a ConfigError naming the file if it cannot be read as such (missing, a folder, not a
    regular file, too large, not UTF-8)."""
    path = Path(path)
    try:
        if path.is_dir():
            raise ConfigError(str(path), f"is a folder, not {what}")
        if not path.exists():
            raise ConfigError(str(path), f"does not exist (expected {what})")
        if not path.is_file():
            raise ConfigError(str(path), f"is not a regular file, not {what}")
        if path.stat().st_size > max_bytes:
            raise ConfigError(str(path), f"is too large for {what} ({path.stat().st_size} bytes; at most {max_bytes})")
        with path.open("rb") as file:  # bounded even where the size said is not the size read (/proc)
            data = file.read(max_bytes + 1)
        if len(data) > max_bytes:
            raise ConfigError(str(path), f"is too large for {what} (more than {max_bytes} bytes)")
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(str(path), f"is not UTF-8 text (byte {exc.start}): not {what}") from None
    except OSError as exc:
        raise ConfigError(str(path), f"cannot read {what} ({exc.strerror or exc})") from None
    except ValueError as exc:  # a NUL byte in the name
        raise ConfigError(str(path), f"not a usable file name ({exc})") from None


__all__ = [
    "MAX_INT_DIGITS", "MAX_NAME_DEPTH", "MAX_YAML_BYTES", "MAX_YAML_DEPTH", "MAX_YAML_KEYS", "MAX_YAML_KEY_CHARS",
    "MAX_YAML_NODES", "Yaml12Loader", "YamlRefused", "YamlTooDeep", "flatten", "load_value", "load_yaml",
    "load_yaml_file", "read_text",
]
