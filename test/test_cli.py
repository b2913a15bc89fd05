"""The ``gear-rig-sim simulate`` command: outputs and every input error, in this process
(``main([...])``: its exit status, what it printed); the console script, the exit statuses and
Ctrl-C through a real process (``integration``)."""

from __future__ import annotations

import argparse
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import Done

from gear_rig_sim.interrupts import interrupted
from gear_rig_sim.model.channels import CHANNELS
from gear_rig_sim.model.params import default_params
from gear_rig_sim.model.simulator import Simulator


def process(*args: str) -> subprocess.CompletedProcess[str]:
    """``python -m gear_rig_sim.cli ARGS``: a real process."""
    command = [sys.executable, "-m", "gear_rig_sim.cli", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=120)


# -- outputs ---------------------------------------------------------------------------------


@pytest.mark.parametrize("model", ["new", "previous", "torsional"])
def test_simulate_csv_equals_the_simulator(tmp_path: Path, cli: Callable[..., Done], model: str) -> None:
    out = tmp_path / "run.csv"
    done = cli("simulate", "--model", model, "--duration", "0.004", "--set", "pinion.bearing_stiffness=5e6",
               "--out", str(out))
    assert done.returncode == 0, done.stderr
    lines = out.read_text().splitlines()
    assert lines[0] == ",".join(CHANNELS)
    data = np.loadtxt(out, delimiter=",", skiprows=1).T
    expected = Simulator(default_params().with_overrides({"pinion.bearing_stiffness": 5e6}), model).run(0.004)
    assert data.shape == expected.data.shape == (len(CHANNELS), 200)
    np.testing.assert_array_equal(data, expected.data)


def test_simulate_npz_with_dt_and_rate(tmp_path: Path, cli: Callable[..., Done]) -> None:
    out = tmp_path / "run.npz"
    done = cli("simulate", "--duration", "0.002", "--dt", "5e-7", "--sample-rate", "1e5", "--out", str(out))
    assert done.returncode == 0, done.stderr
    with np.load(out) as npz:
        assert set(CHANNELS) <= set(npz.files)
        assert npz["t"].shape == (200,) and npz["t"][1] == pytest.approx(1e-5)
        assert '"integrator.dt": 5e-07' in str(npz["metadata"])


def test_simulate_mcap_reads_back(tmp_path: Path, cli: Callable[..., Done]) -> None:
    from gear_rig_sim.recording import dataset

    out = tmp_path / "run.mcap"
    done = cli("simulate", "--duration", "0.01", "--model", "previous", "--label", "case=demo", "--out", str(out))
    assert done.returncode == 0, done.stderr
    data = dataset.load(out)
    expected = Simulator(default_params(), "previous").run(0.01)
    np.testing.assert_array_equal(np.vstack([data.samples[name] for name in CHANNELS]), expected.data)
    assert data.labels["case"] == "demo" and data.model == "previous"
    done = cli("simulate", "--duration", "0.01", "--out", str(out))
    assert done.returncode == 2 and "exists" in done.stderr


# -- input errors ----------------------------------------------------------------------------

BAD = [
    (["--set", "pinion.mass=-1"], "pinion.mass: must be positive"),
    (["--set", "gear.bearing_stiffnes=1e6"], "gear.bearing_stiffnes: unknown parameter"),
    (["--set", "mesh.center_distance=0.04"],
     "mesh.center_distance: 0.04 m is not larger than the sum of the base radii"),
    (["--set", "pinion.addendum_radius=0.01"], "pinion.addendum_radius: 0.01 m must exceed the base radius"),
    (["--dt", "0"], "integrator.dt: must be positive"),
    (["--dt=-1e-6"], "integrator.dt: must be positive"),
    (["--set", "load.drive_torque=nan"], "load.drive_torque: must be finite"),
    (["--set", "pinion.teeth=twenty"], "pinion.teeth: must be an integer"),
    (["--sample-rate", "33333"], "output.sample_rate: the sample period must be a whole number"),
    (["--set", "integrator.beta=0.7"], "integrator.beta: must lie in"),
    (["--set", "novalue"], "novalue: an override must look like KEY=VALUE"),
]


@pytest.mark.parametrize(("extra", "message"), BAD)
def test_bad_input_exits_2_with_one_line(
    tmp_path: Path, cli: Callable[..., Done], extra: list[str], message: str
) -> None:
    out = tmp_path / "x.csv"
    done = cli("simulate", "--duration", "0.001", "--out", str(out), *extra)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], done.stderr
    assert not out.exists()


def test_bad_config_file_and_outputs(tmp_path: Path, cli: Callable[..., Done]) -> None:
    cfg = tmp_path / "c.yaml"
    cfg.write_text("pinion:\n  mass: -0.1\n")
    done = cli("simulate", "--duration", "0.001", "--config", str(cfg), "--out", str(tmp_path / "a.csv"))
    assert done.returncode == 2 and "pinion.mass: must be positive" in done.stderr
    done = cli("simulate", "--duration", "0.001", "--out", str(tmp_path / "a.txt"))
    assert done.returncode == 2 and "unknown format" in done.stderr
    done = cli("simulate", "--duration", "-1", "--out", str(tmp_path / "a.csv"))
    assert done.returncode == 2 and "--duration" in done.stderr
    done = cli("simulate", "--duration", "0.001", "--out", str(tmp_path / "missing" / "a.csv"))
    assert done.returncode == 2 and "does not exist" in done.stderr
    kept = tmp_path / "kept.csv"
    kept.write_text("earlier results\n")
    done = cli("simulate", "--duration", "0.001", "--out", str(kept))
    assert done.returncode == 2 and "exists" in done.stderr
    assert kept.read_text() == "earlier results\n"


def test_diverging_run_exits_1(tmp_path: Path, cli: Callable[..., Done]) -> None:
    done = cli("simulate", "--duration", "0.05", "--set", "pinion.bearing_stiffness=1e3",  # eq. 5's sign pulls
               "--set", "gear.bearing_stiffness=1e3", "--set", "mesh.sign_convention=paper",  # d' down to R1+R2
               "--out", str(tmp_path / "a.csv"))
    assert done.returncode == 1 and "base radii" in done.stderr
    assert not (tmp_path / "a.csv").exists()


def test_rig_options_are_one_set() -> None:
    """``gear-rig-sim run`` and ``gear_rig_node`` share their options and the backend names."""
    from gear_rig_sim.cli.main import build_parser
    from gear_rig_sim.cli.run import BACKENDS
    from gear_rig_sim.cli.run import build_node_parser as node_parser
    from gear_rig_sim.ros.transport.base import BACKEND_CHOICES

    assert tuple(BACKENDS) == tuple(BACKEND_CHOICES)
    run = build_parser().parse_args(["run", "--duration", "2", "--set", "a=1"])
    node = node_parser().parse_args(["--duration", "2", "--set", "a=1"])
    assert (run.backend, node.backend) == ("auto", "rclpy")
    assert vars(run).keys() - {"command"} == vars(node).keys()


def test_run_validates_before_starting(cli: Callable[..., Done]) -> None:
    done = cli("run", "--backend", "dds", "--duration", "0", "--out-of-place")
    assert done.returncode == 2
    done = cli("run", "--backend", "dds", "--duration", "-1")
    assert done.returncode == 2 and "--duration" in done.stderr
    done = cli("run", "--backend", "dds", "--set", "pinion.mass=0", "--duration", "1")
    assert done.returncode == 2 and "pinion.mass: must be positive" in done.stderr
    done = cli("run", "--backend", "dds", "--lifecycle", "--duration", "1")
    assert done.returncode == 2 and "--lifecycle: a managed node needs the rclpy backend" in done.stderr


def test_a_ctrl_c_as_soon_as_the_served_viewer_says_until_ctrl_c_ends_its_wait(monkeypatch: pytest.MonkeyPatch) -> None:
    """The wait after a run with a served viewer has its handlers before it prints the line
    that invites the Ctrl-C: a SIGINT the moment that line is written ends the wait (status 0
    follows), it is not a KeyboardInterrupt (``interrupted``, 130)."""
    from types import SimpleNamespace

    from gear_rig_sim.cli import simulate

    class SignalOnWrite:
        def write(self, text: str) -> int:
            if "until Ctrl-C" in text:
                signal.raise_signal(signal.SIGINT)  # the user's Ctrl-C, as soon as the line is out
            return len(text)

        def flush(self) -> None:
            pass

    monkeypatch.setattr(sys, "stderr", SignalOnWrite())
    before = signal.getsignal(signal.SIGINT)
    try:
        simulate._keep_serving(SimpleNamespace(page_url="http://127.0.0.1:9/"))  # type: ignore[arg-type]
    except KeyboardInterrupt:
        pytest.fail("the SIGINT came before the wait's handlers: a KeyboardInterrupt")
    assert signal.getsignal(signal.SIGINT) is before  # restored


def _loads_an_extension(interrupt: bool) -> Callable[[object], int]:
    """A command whose start loads an extension module that turns whatever interrupts its
    initialisation into an ImportError, as numpy's core does; ``interrupt``: a Ctrl-C then."""

    def command(args: object) -> int:
        try:
            if interrupt:
                signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt as exc:
            raise ImportError('PyCapsule_Import could not import module "datetime"') from exc
        raise ImportError("a real failure")

    return command


#: The two command lines: the entry point, the module whose handler the command is, its name there, the arguments.
ENTRY_POINTS = {
    "gear-rig-sim": ("gear_rig_sim.cli.main:main", "simulate", "simulate",
                     ["simulate", "--duration", "0.01", "--out", "x.csv"]),
    "gear_rig_node": ("gear_rig_sim.cli.node:node_main", "run", "run_command", ["--duration", "0.01"]),
}


def _entry(name: str, monkeypatch: pytest.MonkeyPatch, interrupt: bool) -> Callable[[], int]:
    """``name``'s entry point, its command replaced by :func:`_loads_an_extension`."""
    import importlib

    target, module, handler, argv = ENTRY_POINTS[name]
    monkeypatch.setattr(importlib.import_module(f"gear_rig_sim.cli.{module}"), handler,
                        _loads_an_extension(interrupt))
    path, _, function = target.partition(":")
    entry = getattr(importlib.import_module(path), function)
    return lambda: int(entry(argv))


@pytest.mark.parametrize("name", ENTRY_POINTS)
def test_a_ctrl_c_that_an_import_turned_into_an_error_is_the_interruption(
    name: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    before = signal.getsignal(signal.SIGINT)
    assert _entry(name, monkeypatch, interrupt=True)() == 130
    assert capsys.readouterr().err == "gear-rig-sim: interrupted\n"
    assert signal.getsignal(signal.SIGINT) is before  # restored
    assert not interrupted()  # nor left noted for the next command line in this process


@pytest.mark.parametrize("name", ENTRY_POINTS)
def test_an_import_error_without_a_ctrl_c_is_not_hidden(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ImportError, match="a real failure"):
        _entry(name, monkeypatch, interrupt=False)()


@pytest.mark.parametrize("interrupt", [True, False], ids=["ctrl-c", "no-ctrl-c"])
def test_the_same_while_the_command_line_loads(interrupt: bool, capsys: pytest.CaptureFixture[str]) -> None:
    """The parser's modules load under the command line's handler: an error a Ctrl-C caused
    there is the interruption; one without a Ctrl-C is not hidden."""
    from gear_rig_sim.cli.command_line import command_line

    load = _loads_an_extension(interrupt)

    def build() -> argparse.ArgumentParser:
        load(None)
        raise AssertionError("unreachable: the load raises")

    if interrupt:
        assert command_line([], build) == 130
        assert capsys.readouterr().err == "gear-rig-sim: interrupted\n"
    else:
        with pytest.raises(ImportError, match="a real failure"):
            command_line([], build)


# -- through a real process ------------------------------------------------------------------

HEAVY = ("numba", "rerun", "cyclonedds", "rosbags", "rclpy", "matplotlib", "dask", "distributed", "mcap")


@pytest.mark.integration
def test_help_is_instant_and_lists_commands() -> None:
    """The installed console script starts, and ``--help`` imports none of the heavy modules."""
    script = shutil.which("gear-rig-sim", path=str(Path(sys.executable).parent))
    command = [script] if script else ["-m", "gear_rig_sim.cli"]  # not installed: the module
    done = subprocess.run([sys.executable, "-X", "importtime", *command, "--help"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "simulate" in done.stdout and "reproduce" in done.stdout, done.stderr
    imported = {line.rpartition("|")[2].strip().split(".")[0] for line in done.stderr.splitlines()}
    assert "gear_rig_sim" in imported  # -X importtime's table was read
    assert not imported & set(HEAVY), sorted(imported & set(HEAVY))


@pytest.mark.integration
def test_exit_statuses_through_a_real_process(tmp_path: Path) -> None:
    """0 after a run; 2 and one line for bad input (argparse's usage errors too); 1 when the
    simulation fails; never a traceback."""
    done = process("simulate", "--duration", "0.002", "--out", str(tmp_path / "a.csv"))
    assert done.returncode == 0 and done.stderr == "" and (tmp_path / "a.csv").is_file(), done.stderr
    done = process("simulate", "--duration", "0.001", "--set", "pinion.mass=-1", "--out", str(tmp_path / "b.csv"))
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert lines[0].startswith("gear-rig-sim: error: pinion.mass: must be positive"), done.stderr
    done = process("simulate", "--duration", "0.001")
    assert done.returncode == 2 and "--out" in done.stderr and "Traceback" not in done.stderr
    done = process("simulate", "--duration", "0.05", "--set", "pinion.bearing_stiffness=1e3",
                   "--set", "gear.bearing_stiffness=1e3", "--set", "mesh.sign_convention=paper",
                   "--out", str(tmp_path / "c.csv"))
    assert done.returncode == 1 and done.stderr.startswith("gear-rig-sim: simulation failed:"), done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and not (tmp_path / "c.csv").exists()


def _signalled_simulate(out: Path, duration: str, signum: int, ready: Callable[[], bool]) -> tuple[int, str]:
    """``simulate --duration DURATION --out OUT`` in its own process, sent ``signum`` once
    ``ready()``; its exit status and stderr."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "gear_rig_sim.cli", "simulate", "--duration", duration, "--quiet", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        end = time.monotonic() + 180.0
        while not ready():
            assert proc.poll() is None and time.monotonic() < end, proc.stderr.read() if proc.stderr else ""
            time.sleep(0.02)
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err


@pytest.mark.integration
@pytest.mark.parametrize(
    "signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=["SIGINT", "SIGTERM", "SIGHUP"]
)
def test_a_signal_ends_a_recording_with_130_and_a_complete_file(tmp_path: Path, signum: int) -> None:
    from gear_rig_sim.recording import dataset

    out = tmp_path / "long.mcap"
    # a chunk of samples is on disk
    returncode, err = _signalled_simulate(out, "1000", signum, lambda: out.exists() and out.stat().st_size > 100_000)
    assert returncode == 130, err
    assert "Traceback" not in err
    ds = dataset.load(out)
    assert ds.complete and 0 < len(ds) < 1000 * 50_000


@pytest.mark.integration
@pytest.mark.parametrize("suffix", [".csv", ".npz"])
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_a_signal_during_a_tabular_run_leaves_no_file(tmp_path: Path, suffix: str, signum: int) -> None:
    """SIGTERM and SIGHUP end a CSV or NPZ run as Ctrl-C does: status 130, one line, neither
    the file nor its hidden temporary (``.NAME.*.part``) left."""
    out = tmp_path / f"long{suffix}"
    # the run is under way: the CSV's temporary file has data, the NPZ's exists (written at the end)
    least = 100_000 if suffix == ".csv" else -1
    returncode, err = _signalled_simulate(
        out, "30", signum, lambda: any(p.stat().st_size > least for p in tmp_path.glob(".*.part"))
    )
    assert returncode == 130 and err.strip() == "gear-rig-sim: interrupted", err
    assert list(tmp_path.iterdir()) == []


def _maps(pid: int, name: str) -> bool:
    """Whether process ``pid`` has a file whose path contains ``name`` mapped."""
    try:
        return name in Path(f"/proc/{pid}/maps").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return False


@pytest.mark.integration
@pytest.mark.parametrize("delay", [0.0, 0.2])
def test_ctrl_c_while_the_command_starts_is_one_line(tmp_path: Path, delay: float) -> None:
    """SIGINT while the model loads (before any handler of the command): ``interrupted`` and
    130, no KeyboardInterrupt traceback. The signal goes ``delay`` s after numpy's core is
    mapped, which the command's modules load first; a fixed delay from the process's start
    could land, on a busy host, while the interpreter itself starts, before any code of the
    program runs."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "gear_rig_sim.cli", "simulate", "--duration", "30", "--quiet",
         "--out", str(tmp_path / "x.csv")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    end = time.monotonic() + 60.0
    while not _maps(proc.pid, "_multiarray_umath") and proc.poll() is None and time.monotonic() < end:
        time.sleep(0.005)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    # 130, or death by SIGINT where the interrupt landed in an extension's start-up code (CPython
    # then re-raises it at exit): a shell reports both as 130
    assert proc.returncode in (130, -signal.SIGINT) and err.strip() == "gear-rig-sim: interrupted", err
