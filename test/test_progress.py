"""The one progress bar: redrawn in place on a terminal, a few whole lines in a log."""

from __future__ import annotations

import io

from gear_rig_sim.progress import ProgressBar


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_log_gets_few_whole_lines_and_always_the_last() -> None:
    log = io.StringIO()
    bar = ProgressBar("new model", stream=log)
    for done in range(0, 1001, 10):
        bar(done, 1000)
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue()
    assert len(lines) == 2  # the first state, then (within LOG_INTERVAL) only the last
    assert lines[0].startswith("new model [------------------------------]   0.0%")
    assert lines[-1].startswith("new model [##############################] 100.0% done in")


def test_a_terminal_line_is_redrawn_in_place_and_ended() -> None:
    tty = Terminal()
    bar = ProgressBar("sweep diagnosis", "runs", stream=tty, counts=True)
    bar(0, 4)
    bar(4, 4, ", 1 failed")
    text = tty.getvalue()
    assert text.count("\r") == 2 and text.endswith("\n") and text.count("\n") == 1
    assert "] 4/4 runs, 1 failed, " in text.split("\r")[-1]


def test_finish_ends_a_run_stopped_early_and_disabled_draws_nothing() -> None:
    log = io.StringIO()
    bar = ProgressBar("sweep x", "runs", stream=log, counts=True)
    bar.finish(2, 5, ", 0 failed")
    assert log.getvalue().startswith("sweep x [############------------------] 2/5 runs, 0 failed")
    quiet = io.StringIO()
    ProgressBar("x", enabled=False, stream=quiet)(5, 5)
    assert quiet.getvalue() == ""
