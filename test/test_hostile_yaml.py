"""Hostile YAML (issue 32): every YAML reader of the project (``--config`` of ``simulate`` and
``run``, ``--params-file`` of either side, ``-p`` values, a sweep's scenario, its base and its
``--storage-option`` values) reads through :mod:`gear_rig_sim.yaml12`'s bounded loader. An alias
bomb, a file too large, too many keys or values and a key given twice are refused in one line,
exit status 2, before any work and within seconds; random and adversarial documents either read
or raise a ConfigError, bounded in time and memory."""

from __future__ import annotations

import random
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from cli_helpers import Done, refused
from rig_helpers import ROOT, rig_env, unique_domain

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.model.params import default_params
from gear_rig_sim.ros.params_file import load_params
from gear_rig_sim.ros.transport.base import rclpy_available
from gear_rig_sim.ros.transport.ros_args import parse_ros_args, read_params_file
from gear_rig_sim.sweeps.storage import parse_storage_options
from gear_rig_sim.sweeps.sweep import MAX_SCENARIO_BYTES, load_scenario
from gear_rig_sim.yaml12 import MAX_YAML_BYTES, MAX_YAML_KEYS, MAX_YAML_NODES, load_yaml

#: Generous bounds for one read of one document (the slowest here take about a second).
SECONDS = 20.0
#: Most memory one read may allocate (tracemalloc's peak), bytes; a sweep's scenario read
#: buffers up to its 16 MiB bound.
PEAK_BYTES = 128 * 2**20


def _bomb(levels: int = 9, width: int = 9) -> str:
    """A "billion laughs": each list names the one before ``width`` times (9**9 values)."""
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * width)}]" for i in range(1, levels)]
    return "\n".join(lines) + "\n"


BOMB = _bomb()


def _write(path: Path, text: str | bytes) -> Path:
    if isinstance(text, str):
        path.write_text(text, encoding="utf-8")
    else:
        path.write_bytes(text)
    return path


def _timed(call: Callable[[], Done]) -> Done:
    start = time.monotonic()
    done = call()
    assert time.monotonic() - start < SECONDS, done.stderr
    return done


def _usable(backend: str) -> bool:
    if backend == "rclpy":
        return rclpy_available()
    import importlib.util

    return importlib.util.find_spec("cyclonedds") is not None


# -- the command line ------------------------------------------------------------------------


@pytest.mark.parametrize("command", ["simulate", "run"])
def test_an_alias_bomb_config_is_refused_before_any_work(
    tmp_path: Path, cli: Callable[..., Done], command: str
) -> None:
    assert len(BOMB) < 600  # the issue's: 465 bytes
    config = _write(tmp_path / "bomb.yaml", BOMB)
    out = tmp_path / ("x.csv" if command == "simulate" else "x.mcap")
    output = ["--out", str(out)] if command == "simulate" else ["--backend", "dds", "--record", str(out)]
    done = _timed(lambda: cli(command, "--config", str(config), "--duration", "0.01", *output))
    refused(done, 2, str(config), f"more than {MAX_YAML_NODES} values", "an alias counted at each use")
    assert not out.exists()


@pytest.mark.parametrize("backend", ["dds", "rclpy"])
def test_an_alias_bomb_params_file_is_refused_on_either_side(
    tmp_path: Path, cli: Callable[..., Done], backend: str
) -> None:
    if not _usable(backend):
        pytest.skip(f"the {backend} side is not installed")
    params = _write(tmp_path / "bomb.yaml", "gear_rig:\n  ros__parameters:\n    " + BOMB.replace("\n", "\n    "))
    out = tmp_path / "x.mcap"
    done = _timed(lambda: cli("run", "--backend", backend, "--duration", "0.01", "--record", str(out),
                              "--ros-args", "--params-file", str(params)))
    refused(done, 2, str(params), f"more than {MAX_YAML_NODES} values")
    assert not out.exists()


@pytest.mark.integration
def test_the_console_refuses_an_alias_bomb_params_file_at_once(tmp_path: Path) -> None:
    """``gear-rig-sim run --backend dds --ros-args --params-file BOMB`` in a real process."""
    params = _write(tmp_path / "bomb.yaml", BOMB)
    done = subprocess.run(
        [sys.executable, "-m", "gear_rig_sim.cli", "run", "--backend", "dds", "--ros-args", "--params-file",
         str(params)],
        cwd=ROOT, env=rig_env(unique_domain()), capture_output=True, text=True, timeout=60,
    )
    refused(Done(done.returncode, done.stdout, done.stderr), 2, str(params), f"more than {MAX_YAML_NODES} values")


@pytest.mark.parametrize(("text", "words"), [
    ("pinion:\n  mass: 1\n  mass: 2\n", ["mass is given twice (lines 2 and 3)"]),
    ("pinion: {mass: 1}\npinion.mass: 2\n", ["pinion.mass is given twice (lines 1 and 2", "a dotted name"]),
    ("pinion.mass: 1\ngear: {mass: 2}\npinion.mass: 3\n", ["pinion.mass is given twice (lines 1 and 3)"]),
    ("gear_rig:\n  ros__parameters:\n    pinion:\n      mass: 1\n    pinion.mass: 2\n",
     ["pinion.mass is given twice (lines 4 and 5"]),
], ids=["nested", "dotted-and-nested", "dotted", "params-file"])
def test_a_key_given_twice_in_a_config_is_refused(
    tmp_path: Path, cli: Callable[..., Done], text: str, words: list[str]
) -> None:
    config = _write(tmp_path / "twice.yaml", text)
    out = tmp_path / "x.csv"
    refused(cli("simulate", "--config", str(config), "--duration", "0.001", "--out", str(out)), 2,
            str(config), *words, "give each key once")
    assert not out.exists()


@pytest.mark.parametrize("backend", ["dds", "rclpy"])
def test_a_key_given_twice_in_a_params_file_is_refused_on_either_side(
    tmp_path: Path, cli: Callable[..., Done], backend: str
) -> None:
    if not _usable(backend):
        pytest.skip(f"the {backend} side is not installed")
    params = _write(tmp_path / "twice.yaml", "/**:\n  ros__parameters:\n    pinion: {mass: 1}\n    pinion.mass: 2\n")
    refused(cli("run", "--backend", backend, "--duration", "0.01", "--ros-args", "--params-file", str(params)), 2,
            str(params), "pinion.mass is given twice")


def test_a_key_given_twice_in_a_scenario_or_its_base_is_refused(tmp_path: Path, cli: Callable[..., Done]) -> None:
    scenario = _write(tmp_path / "s.yaml", "name: s\nduration: 0.01\nduration: 0.02\n")
    out = tmp_path / "runs"
    refused(cli("sweep", str(scenario), "--out", str(out)), 2, str(scenario), "duration is given twice")
    _write(tmp_path / "base.yaml", "pinion: {mass: 1}\npinion.mass: 2\n")
    _write(scenario, "name: s\nduration: 0.01\nbase: base.yaml\n")
    refused(cli("sweep", str(scenario), "--out", str(out)), 2, "base.yaml", "pinion.mass is given twice")
    assert not out.exists()


def test_files_beyond_the_size_bound_are_refused_unread(tmp_path: Path, cli: Callable[..., Done]) -> None:
    big = _write(tmp_path / "big.yaml", "# " + "x" * MAX_YAML_BYTES + "\n")
    out = tmp_path / "x.csv"
    refused(_timed(lambda: cli("simulate", "--config", str(big), "--duration", "0.001", "--out", str(out))), 2,
            str(big), "too large", str(MAX_YAML_BYTES))
    refused(_timed(lambda: cli("run", "--backend", "dds", "--duration", "0.01", "--ros-args", "--params-file",
                               str(big))), 2, str(big), "too large")
    scenario = _write(tmp_path / "s.yaml", "name: s\n# " + "x" * MAX_SCENARIO_BYTES + "\n")
    refused(_timed(lambda: cli("sweep", str(scenario), "--out", str(tmp_path / "runs"))), 2, "too large")
    assert not out.exists()


@pytest.mark.parametrize(("text", "words"), [
    ("".join(f"k{i}: {i}\n" for i in range(MAX_YAML_KEYS + 1)), [f"holds more than {MAX_YAML_KEYS} keys"]),
    ("".join(f"- {{a: {i}}}\n" for i in range(MAX_YAML_NODES // 3 + 1)), [f"more than {MAX_YAML_NODES} values"]),
    ("a: " + "[" * 5000 + "]" * 5000 + "\n", ["nested too deeply"]),
    ("k" * 1001 + ": 1\n", ["longer than 1000 characters"]),
], ids=["keys", "values", "depth", "key-length"])
def test_a_config_beyond_the_other_bounds_is_refused_within_seconds(
    tmp_path: Path, cli: Callable[..., Done], text: str, words: list[str]
) -> None:
    config = _write(tmp_path / "c.yaml", text)
    assert len(text.encode()) <= MAX_YAML_BYTES
    refused(_timed(lambda: cli("simulate", "--config", str(config), "--duration", "0.001",
                               "--out", str(tmp_path / "x.csv"))), 2, str(config), *words)


def test_a_large_scenario_is_read_within_seconds(tmp_path: Path, cli: Callable[..., Done]) -> None:
    """A scenario just under its 16 MiB bound (a long comment) is read, and its problem said,
    in well under a second (PyYAML's own scanner takes some 15 s on this machine)."""
    lines = "#" + "x" * 62 + "\n"
    scenario = _write(tmp_path / "s.yaml", "name: s\nduration: -1\n" + lines * (MAX_SCENARIO_BYTES // len(lines) - 1))
    start = time.monotonic()
    done = cli("sweep", str(scenario), "--out", str(tmp_path / "runs"))
    seconds = time.monotonic() - start
    refused(done, 2, "duration: must be a positive")
    assert seconds < 10.0, seconds  # 0.15 s with libyaml; 15-19 s with the pure-Python scanner


# -- --storage-option values -----------------------------------------------------------------

STORAGE_VALUES = ["2001-02-30", "!!float abc", "!!binary '@'", "[" * 2000, BOMB, "a: 1\na: 2", "9" * 5000,
                  "*undefined", "&a [*a]"]


@pytest.mark.parametrize("value", STORAGE_VALUES,
                         ids=["date", "float-tag", "binary", "deep", "bomb", "twice", "digits", "alias", "recursive"])
def test_a_storage_option_value_that_is_no_scalar_stays_text(
    tmp_path: Path, cli: Callable[..., Done], value: str
) -> None:
    """Read within the loader's bounds; a value that is no plain scalar is the text itself (it may
    be a secret: never said back), so the sweep goes on to its next check: a folder as ``--out``."""
    assert parse_storage_options([f"key={value}"]) == {"key": value}
    scenario = _write(tmp_path / "s.yaml", "name: s\nduration: 0.01\n")
    option = ["--storage-option", f"key={value}"]
    done = _timed(lambda: cli("sweep", str(scenario), "--out", str(tmp_path / "runs"), *option))
    line = refused(done, 2, "--storage-option", "needs an fsspec URL")
    assert value not in line


def test_storage_option_scalars_are_yaml_1_2() -> None:
    assert parse_storage_options(["anon=true", "port=9000", "ratio=0.5", "mode=yes", "n=010"]) == {
        "anon": True, "port": 9000, "ratio": 0.5, "mode": "yes", "n": 10}


# -- every reader, random and adversarial documents ------------------------------------------

_NAMES = list(default_params().to_flat())
_KEYS = [*dict.fromkeys(name.split(".")[0] for name in _NAMES), *_NAMES, "ros__parameters", "/**", "gear_rig",
         "/ns/gear_rig", "'*'", "<<", "name", "base", "duration", "set", "labels", "runs", "grid", "description", "1",
         "0x1", "true", "~", "null", ".nan", "a.b", "2001-02-03", "'quoted key'", "? complex"]
_SCALARS = ["0", "-1", "1.5", "1e400", "-.inf", ".nan", "0x1F", "0o17", "010", "1_000", "1:30", "yes", "true",
            "null", "~", "''", '"\\u0000\\x85"', "2001-02-30", "2001-02-03", "!!binary aGk=", "!!binary '@@'",
            "!!int x", "!!float x", "!!python/object:os.system x", "!!set {a, b}", "!!omap [a: 1, a: 2]",
            "!!str 1", "!!timestamp 3", "9" * 1200, "x" * 3000, "é∂\U0001f600", "'it''s'", "\"tab\\tquote\"",
            "base.yaml", "../gear_rig.yaml", "/dev/zero", "[]", "{}"]
_JUNK = ["\t", "\x00", "\x85", "\u2028", "\ufeff", "\x1b", "{", "}", "[", "]", ":", ": ", ",", "&a ", "*a", "*a0 ",
         "&a0 *a0", "<<: *a0\n", "!!", "!<tag:x>", "%YAML 1.1\n---\n", "%TAG ! !x\n", "---\n", "...\n", "\n", "? ",
         "- ", "|\n", ">-\n", "#", "'", '"', "\\", "@", "`", "\r", "  ", "\n" + " " * 40]


class _Doc:
    """A random YAML document: mappings, sequences, scalars, anchors, aliases and merge keys."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng
        self.anchors: list[str] = []

    def value(self, depth: int) -> str:
        rng = self.rng
        if self.anchors and rng.random() < 0.15:
            return f"*{rng.choice(self.anchors)}"
        kind = rng.random() if depth < 6 else 0.0
        if kind < 0.55:
            text = rng.choice(_SCALARS)
        elif kind < 0.75:
            text = "[" + ", ".join(self.value(depth + 1) for _ in range(rng.randrange(6))) + "]"
        else:
            text = self.mapping(depth + 1)
        if rng.random() < 0.15:
            anchor = f"a{len(self.anchors)}"
            self.anchors.append(anchor)
            text = f"&{anchor} {text}"
        return text

    def mapping(self, depth: int) -> str:
        rng = self.rng
        items = [f"{key}: {self.value(depth)}" for key in rng.sample(_KEYS, rng.randrange(7))]
        if self.anchors and rng.random() < 0.1:
            items.insert(rng.randrange(len(items) + 1), f"<<: *{rng.choice(self.anchors)}")
        return "{" + ", ".join(items) + "}"

    def text(self) -> str:
        rng = self.rng
        lines = [f"{key}: {self.value(1)}" for key in rng.sample(_KEYS, rng.randrange(1, 12))]
        if rng.random() < 0.2:  # a key given twice
            lines.append(rng.choice(lines))
        text = "\n".join(lines) + "\n"
        for _ in range(rng.choice([0, 0, 0, 1, 2, 3])):  # mutations
            at = rng.randrange(len(text) + 1)
            if rng.random() < 0.7:
                text = text[:at] + rng.choice(_JUNK) + text[at:]
            else:
                text = text[:at] + text[at + rng.randrange(1, 20):]
        return text


def _random_documents(count: int) -> list[bytes]:
    docs = []
    for seed in range(count):
        rng = random.Random(seed)
        data = _Doc(rng).text().encode("utf-8", "surrogatepass")
        if rng.random() < 0.1:  # not UTF-8: a stray byte, or another encoding
            at = rng.randrange(len(data) + 1)
            data = data[:at] + rng.choice([b"\xff", b"\xc3\x28", b"\xed\xa0\x80", b"\x80"]) + data[at:]
        elif rng.random() < 0.03:
            data = data.decode("utf-8", "replace").encode("utf-16")
        docs.append(data)
    return docs


#: Documents made to hurt: alias bombs (through lists and merge keys), anchors on anchors,
#: deep nesting, many keys, long scalars and keys, binary junk, tabs, other encodings.
ADVERSARIAL: dict[str, bytes] = {
    "bomb": BOMB.encode(),
    "bomb-wide": _bomb(4, 400).encode(),
    "bomb-merge": ("m0: &m0 {k: 1}\n" + "".join(
        f"m{i}: &m{i} {{<<: [{', '.join([f'*m{i - 1}'] * 9)}], k{i}: 1}}\n" for i in range(1, 9))).encode(),
    "merge-chain": ("m0: &m0 {k0: 1}\n" + "".join(f"m{i}: &m{i} {{<<: *m{i - 1}, k{i}: 1}}\n"
                                                  for i in range(1, 600))).encode(),
    "aliases-many": ("a: &a [" + ", ".join(["1"] * 1000) + "]\nb: [" + ", ".join(["*a"] * 101) + "]\n").encode(),
    "recursive": b"a: &a [*a]\n",
    "recursive-map": b"a: &a {b: *a}\n",
    "anchor-on-anchor": b"a: &a &b 1\n",
    "anchor-on-alias": b"a: &a 1\nb: &b *a\n",
    "anchor-redefined": b"a: &a 1\nb: &a [2]\nc: *a\n",
    "alias-key": b"k: &k pinion.mass\n*k : 1\npinion.mass: 2\n",
    "deep-flow": b"a: " + b"[" * 20000 + b"]" * 20000 + b"\n",
    "deep-unclosed": b"{" * 200000,
    "deep-block": b"".join(b"  " * i + b"k:\n" for i in range(300)),
    "deep-seq": b"- " * 5000 + b"1\n",
    "keys": b"".join(b"k%d: 1\n" % i for i in range(MAX_YAML_KEYS + 1)),
    "dotted-keys": b"".join(b"pinion.k%d: 1\n" % i for i in range(5000)) + b"pinion: {k1: 2}\n",
    "long-scalar": b"description: " + b"x" * 900_000 + b"\n",
    "long-key": b"k" * 5000 + b": 1\n",
    "long-int": b"pinion.teeth: " + b"9" * 100_000 + b"\n",
    "binary": bytes(range(256)) * 16,
    "nul": b"pinion.mass: \x00\n",
    "tabs": b"pinion:\n\tmass: 1\n",
    "latin-1": "pinion.mass: 1 # é\n".encode("latin-1"),
    "utf-16": "pinion.mass: 1\n".encode("utf-16"),
    "utf-8-bom": b"\xef\xbb\xbfpinion.mass: 1\n",
    "surrogate": b"pinion.mass: \xed\xa0\x80\n",
    "documents": b"a: 1\n---\nb: 2\n" * 1000,
    "tags": b"a: !!python/object/apply:os.system [echo]\nb: !!binary '@'\nc: !<tag:yaml.org,2002:int> x\n",
    "complex-keys": b"? [a, b]\n: 1\n? {a: 1}\n: 2\n",
    "merge-bad": b"a: {<<: 1}\nb: {<<: [1, 2]}\n",
    "merge-twice": b"b: &b {x: 1}\na: {<<: *b, <<: *b}\n",
    "params-twice": b"/**:\n  ros__parameters:\n    pinion: {mass: 1}\ngear_rig:\n  ros__parameters:\n"
                    b"    pinion.mass: 2\n",
    "params-null": b"gear_rig:\n  ros__parameters:\n",
    "scenario-grid": b"name: s\ngrid: {pinion.mass: [" + b", ".join(b"%d" % i for i in range(400)) + b"], gear.mass: ["
                     + b", ".join(b"%d" % i for i in range(400)) + b"]}\n",
    "crlf": b"pinion:\r\n  mass: 1\r\n  mass: 2\r\n",
    "empty": b"",
    "comment": b"# nothing\n",
}


def _readers(path: Path, text: str, tmp: Path) -> dict[str, Callable[[], Any]]:
    """Every YAML reader of the project, given the document ``path`` (or its text, on a command line)."""
    scenario = _write(tmp / "uses-base.yaml", f"name: s\nduration: 0.01\nbase: {path.name}\n")
    argv_text = text.replace("\x00", "")  # a command line holds no NUL
    return {
        "load_yaml": lambda: load_yaml(text, str(path)),
        "--config": lambda: load_params(path),
        "--params-file": lambda: read_params_file(str(path), "/gear_rig"),
        "scenario": lambda: load_scenario(path),
        "scenario base": lambda: load_scenario(scenario),
        "-p": lambda: parse_ros_args(["--ros-args", "-p", f"pinion.mass:={argv_text}"]),
        "--storage-option": lambda: parse_storage_options([f"key={argv_text}"]),
    }


def _read_bounded(reader: Callable[[], Any], what: str) -> None:
    tracemalloc.start()
    start = time.monotonic()
    try:
        reader()
    except ConfigError as exc:
        assert "\n" not in str(exc), (what, str(exc))
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    seconds = time.monotonic() - start
    assert seconds < SECONDS, (what, seconds)
    assert peak < PEAK_BYTES, (what, peak)


@pytest.mark.parametrize("name", list(ADVERSARIAL))
def test_every_reader_is_bounded_on_an_adversarial_document(tmp_path: Path, name: str) -> None:
    """Each reader returns or raises a ConfigError (one line), in seconds and bounded memory;
    any other exception fails the test."""
    path = _write(tmp_path / f"{name}.yaml", ADVERSARIAL[name])
    text = ADVERSARIAL[name].decode("utf-8", "surrogateescape")
    for what, reader in _readers(path, text, tmp_path).items():
        _read_bounded(reader, f"{name} through {what}")


def test_every_reader_is_bounded_on_random_documents(tmp_path: Path) -> None:
    """200 random documents (seeded: the same each run), every reader."""
    for seed, data in enumerate(_random_documents(200)):
        path = _write(tmp_path / f"r{seed}.yaml", data)
        text = data.decode("utf-8", "surrogateescape")
        for what, reader in _readers(path, text, tmp_path).items():
            _read_bounded(reader, f"seed {seed} through {what}: {data[:200]!r}")
