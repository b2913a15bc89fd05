"""The command line run in this process for the tests: :func:`run_cli` (``main([...])`` with
what it printed and its exit status, checked to leave the process as it found it) and
:func:`refused` (the one error line of a refused command). The ``cli`` fixture of conftest.py
wraps :func:`run_cli`."""

from __future__ import annotations

import logging
import os
import signal
import warnings
from dataclasses import dataclass

import pytest

from gear_rig_sim.cli.main import main


@dataclass(frozen=True)
class Done:
    """A finished command, as :class:`subprocess.CompletedProcess` names it."""

    returncode: int
    stdout: str
    stderr: str


#: Warnings a real process does not print by default; any other would be a line on its stderr.
QUIET_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)


def process_state() -> tuple[object, ...]:
    """What a command must leave as it found it: cwd, SIGINT/SIGTERM/SIGHUP handlers, root logging."""
    root = logging.getLogger()
    handlers = tuple(signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP))
    return os.getcwd(), handlers, list(root.handlers), root.level


def run_cli(capsys: pytest.CaptureFixture[str], *args: str) -> Done:
    """``gear-rig-sim ARGS`` in this process; warnings a real process would print count as stderr."""
    capsys.readouterr()
    before = process_state()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse: a usage error exits 2
            code = 0 if exc.code is None else exc.code if isinstance(exc.code, int) else 1
    assert process_state() == before, "the command changed this process's state"
    out = capsys.readouterr()
    shown = [w for w in caught if not issubclass(w.category, QUIET_WARNINGS)]
    err = out.err + "".join(warnings.formatwarning(w.message, w.category, w.filename, w.lineno) for w in shown)
    return Done(code, out.out, err)


def refused(done: Done, status: int, *parts: str) -> str:
    """The one error line of a refused command, checked: ``status``, no traceback, ``parts`` in it."""
    assert done.returncode == status, (done.returncode, done.stderr)
    assert "Traceback" not in done.stderr and "Traceback" not in done.stdout, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    for part in parts:
        assert part in lines[0], lines[0]
    return lines[0]
