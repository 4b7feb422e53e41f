"""Where messages go: plain lines naming the job off a terminal or in a sweep, rich on one."""

import logging

import pytest
from hydra.types import RunMode

from proxexp.logs import console_handler, live_console


@pytest.fixture
def logger():
    """A logger of our own, so the test's handlers meet no others."""
    test_logger = logging.getLogger("proxexp.test_logs")
    test_logger.propagate = False
    test_logger.setLevel(logging.INFO)
    yield test_logger
    test_logger.handlers.clear()


@pytest.mark.parametrize("terminal", ["1", "0"])
def test_a_sweep_job_writes_plain_lines_naming_itself_even_on_a_terminal(
    logger, monkeypatch, capsys, tmp_path, terminal
):
    monkeypatch.setenv("TTY_COMPATIBLE", terminal)  # rich's own switch: stderr is a terminal
    logger.addHandler(console_handler(str(tmp_path / "3_tactile"), RunMode.MULTIRUN))
    logger.info("trial   0 (seed 0): success")
    err = capsys.readouterr().err
    assert err.endswith("[3_tactile][INFO] trial   0 (seed 0): success\n")
    assert "\x1b" not in err
    assert live_console(logger) is None  # so the runner draws no bar


def test_a_single_run_on_a_terminal_gets_rich_lines_and_a_console_for_the_bar(
    logger, monkeypatch, capsys, tmp_path
):
    monkeypatch.setenv("TTY_COMPATIBLE", "1")
    logger.addHandler(console_handler(str(tmp_path / "run"), RunMode.RUN))
    logger.info("trial   0 (seed 0): failure")
    err = capsys.readouterr().err
    assert "trial   0 (seed 0): " in err and "\x1b[" in err  # drawn by rich, in colour
    assert "[run]" not in err  # one job on its own terminal: no need to name it
    assert live_console(logger) is not None


def test_a_single_run_without_a_terminal_names_its_job(logger, monkeypatch, capsys, tmp_path):
    monkeypatch.setenv("TTY_COMPATIBLE", "0")
    logger.addHandler(console_handler(str(tmp_path / "14-02-11_proximity"), RunMode.RUN))
    logger.warning("resuming")
    assert capsys.readouterr().err.endswith("[14-02-11_proximity][WARNING] resuming\n")
    assert live_console(logger) is None
