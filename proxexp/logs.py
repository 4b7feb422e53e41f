"""Where proxexp's messages go: the same lines on the terminal and in the run folder's log.

Hydra configures logging for every job from ``hydra/job_logging`` (ours is
``conf/hydra/job_logging/proxexp.yaml``), whose handlers are built here: the run folder's
``<job>.log`` gets plain lines naming the job; the terminal gets a rich handler when it is
a terminal and the process is not a sweep worker, and otherwise the same plain lines as the
file, since a sweep's jobs interleave on one stream and a pipe cannot redraw a bar.
Code logs through ``logging.getLogger(__name__)`` under the ``proxexp`` logger.
"""

from __future__ import annotations

import logging
from pathlib import Path

from rich.console import Console
from rich.highlighter import RegexHighlighter
from rich.logging import RichHandler
from rich.theme import Theme

SWEEP_MODE = "MULTIRUN"


class JobFormatter(logging.Formatter):
    """Plain lines that name their job: ``[time][job][LEVEL] message``.

    Args:
        run_dir: the job's output folder; its name is the job's label (a sweep's
            ``<num>_<modality>`` subfolder, or a single run's folder).
    """

    def __init__(self, run_dir: str):
        job = Path(run_dir).name.replace("%", "%%")
        super().__init__(f"[%(asctime)s][{job}][%(levelname)s] %(message)s")


class _OutcomeHighlighter(RegexHighlighter):
    """Colours a trial's outcome on the terminal (the log file keeps plain words)."""

    base_style = "proxexp."
    highlights = [r"(?P<success>\bsuccess\b)", r"(?P<failure>\bfailure\b)"]


_THEME = Theme({"proxexp.success": "green", "proxexp.failure": "bold red"})


def console_handler(run_dir: str, mode: object) -> logging.Handler:
    """The terminal's handler: rich on a terminal outside a sweep, else plain job lines.

    Args:
        run_dir: the job's output folder (names the job in plain lines).
        mode: Hydra's run mode (``hydra.mode``); in a sweep (``MULTIRUN``) jobs share the
            terminal, so their lines must say whose they are.
    """
    console = Console(stderr=True, theme=_THEME)
    in_sweep = getattr(mode, "name", str(mode)) == SWEEP_MODE
    if console.is_terminal and not in_sweep:
        return RichHandler(
            console=console,
            show_path=False,
            markup=False,
            highlighter=_OutcomeHighlighter(),
            log_time_format="[%X]",
        )
    handler = logging.StreamHandler(console.file)
    handler.setFormatter(JobFormatter(run_dir))
    return handler


def live_console(logger: logging.Logger) -> Console | None:
    """The terminal console ``logger``'s messages are drawn on by rich, or None.

    A progress bar must draw on that same console so that log lines scroll above it; where
    there is none (no terminal, a sweep worker, logging not set up by Hydra) there is no bar.
    """
    current: logging.Logger | None = logger
    while current is not None:
        for handler in current.handlers:
            if isinstance(handler, RichHandler) and handler.console.is_terminal:
                return handler.console
        current = current.parent if current.propagate else None
    return None
