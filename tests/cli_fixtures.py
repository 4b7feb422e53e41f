"""Config and command-line helpers several test files share: the config as Hydra composes
it, ``proxexp`` in a subprocess, and ``proxexp show`` in this process."""

import os
import re
import subprocess
import sys

import typer
from omegaconf import DictConfig
from typer.testing import CliRunner

from proxexp.config import compose_run_config
from proxexp.viz.show_cli import show_command

# rich's switches that would make a pipe count as a terminal (or a terminal not).
TERMINAL_OVERRIDES = ("FORCE_COLOR", "TTY_COMPATIBLE")


def compose_config(*overrides: str) -> DictConfig:
    """The run's config as ``proxexp run OVERRIDES...`` composes it (no Hydra app running)."""
    return compose_run_config(overrides)


def proxexp_process(*args: str, timeout: float | None = None) -> subprocess.CompletedProcess:
    """``proxexp ARGS`` in a process of its own, output captured, as a pipe (not a terminal)."""
    env = {k: v for k, v in os.environ.items() if k not in TERMINAL_OVERRIDES}
    return subprocess.run(
        [sys.executable, "-m", "proxexp.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
    )


show_app = typer.Typer()
show_app.command("show")(show_command)


@show_app.command("other")
def _other() -> None:  # a second command, so `show` is a subcommand as in the real CLI
    pass


def invoke_show(*args: str):
    """``proxexp show ARGS`` in this process."""
    # A wide terminal, so the error box never breaks a long path or message mid-word.
    return CliRunner().invoke(show_app, ["show", *args], env={"COLUMNS": "1000"})


def unframed(text: str) -> str:
    """The CLI's error box with its frame and line wrapping removed."""
    return " ".join(re.sub(r"[│╭╮╰╯─]", " ", text).split())
