"""The ``proxexp`` command: a thin typer shell over ``@hydra.main``.

``proxexp run`` hands its arguments to Hydra, so overrides, ``-m`` sweeps, launchers and
per-run folders are Hydra's own; before it does, every job's config is composed and checked
here, so a bad override fails with a message naming the key before any trial starts.
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import hydra
import typer
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from proxexp.config import register_configs
from proxexp.viz.show import show_command

CONF_DIR = Path(__file__).resolve().parent / "conf"
PRECHECK_MAX_JOBS = 256

register_configs()


def _config_groups() -> dict[str, list[str]]:
    """The config groups under ``proxexp/conf`` and their options (schemas left out)."""
    groups = {}
    for folder in sorted(p for p in CONF_DIR.iterdir() if p.is_dir()):
        options = sorted(f.stem for f in folder.glob("*.yaml"))
        if options:
            groups[folder.name] = options
    return groups


def _groups_epilog() -> str:
    lines = ["Config groups (pick one with GROUP=OPTION; keys with GROUP.KEY=VALUE):"]
    for group, options in _config_groups().items():
        prefix = "+" if group == "experiment" else ""
        lines.append(f"  {prefix}{group}: {', '.join(options)}")
    lines.append(
        "  hydra/launcher: basic, joblib (sweeps' default), submitit_slurm, submitit_local"
    )
    lines.append("Top-level keys: trials=N (>= 1), seed=S (>= 0), first_trial=K (>= 0).")
    lines.append("Examples: proxexp run modality=tactile trials=10;")
    lines.append("proxexp run -m modality=proximity,tactile,fiducial;  proxexp run --cfg job")
    return "\n\n".join(lines)


app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    rich_markup_mode=None,
    help="Proximity-sensing in-hand manipulation experiments (PyBullet sim or the real hand).",
)


class BadOverride(Exception):
    """An override or config value that cannot run."""


def _format_hydra_error(err: Exception) -> str:
    parts = [str(err).strip()]
    cause = err.__cause__
    while cause is not None:
        text = str(cause).strip()
        if text and text not in parts[-1]:
            parts.append(text)
        cause = cause.__cause__
    lines = []
    for line in "\n".join(parts).splitlines():
        stripped = line.strip()
        if stripped.endswith("_schema") or stripped.startswith(("object_type=", "provider=")):
            continue
        if stripped.startswith("Config search path"):
            continue
        lines.append(line)
    return "\n".join(lines).strip()


def _expand_sweeps(overrides: list[str]) -> list[list[str]]:
    """The override lists of every job a sweep would launch (basic sweeper semantics)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(overrides)
    choices = []
    for override in parsed:
        if override.is_sweep_override():
            key = override.get_key_element()
            choices.append([f"{key}={value}" for value in override.sweep_string_iterator()])
        else:
            choices.append([override.input_line])
    return [list(job) for job in itertools.islice(itertools.product(*choices), PRECHECK_MAX_JOBS)]


def precheck(overrides: list[str], multirun: bool) -> None:
    """Compose and validate every job's config; raise :class:`BadOverride` naming the problem."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from proxexp.validation import ConfigError, validate

    try:
        jobs = _expand_sweeps(overrides) if multirun else [overrides]
    except HydraException as err:
        raise BadOverride(_format_hydra_error(err)) from None
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="proxexp"):
        for job in jobs:
            try:
                cfg = compose(config_name="config", overrides=job)
            except (HydraException, OmegaConfBaseException, ValueError) as err:
                raise BadOverride(_format_hydra_error(err)) from None
            try:
                validate(cfg)
            except ConfigError as err:
                label = " ".join(job) if job else "(defaults)"
                raise BadOverride(f"bad value in {label}\n{err}") from None
            except (OmegaConfBaseException, ValueError, TypeError) as err:
                raise BadOverride(_format_hydra_error(err)) from None


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def hydra_job(cfg: DictConfig) -> None:
    """One Hydra job: a run of ``cfg.trials`` trials into the job's output folder."""
    from proxexp.trial.results import RunFolderError
    from proxexp.trial.runner import run_experiment
    from proxexp.validation import ConfigError
    from proxexp.world.real import BusError

    hydra_cfg = HydraConfig.get()
    try:
        run_experiment(cfg, Path(hydra_cfg.runtime.output_dir), list(hydra_cfg.overrides.task))
    except (ConfigError, RunFolderError, BusError) as err:
        typer.echo(f"proxexp run: error: {err}", err=True)
        sys.exit(2)


@app.command(
    context_settings={"allow_extra_args": True, "ignore_unknown_options": True},
    epilog=_groups_epilog(),
)
def run(
    ctx: typer.Context,
    multirun: bool = typer.Option(
        False, "-m", "--multirun", help="Sweep: one job per combination of comma-separated values."
    ),
    cfg: str | None = typer.Option(
        None, "--cfg", "-c", help="Print the composed config (job, hydra or all) and exit."
    ),
) -> None:
    """Run trials: proxexp run [OVERRIDES...], e.g. modality=tactile trials=10 seed=3."""
    overrides = list(ctx.args)
    if cfg is None:
        try:
            precheck(overrides, multirun)
        except BadOverride as err:
            typer.echo(f"proxexp run: error: {err}", err=True)
            raise typer.Exit(code=2) from None
    argv = [sys.argv[0]]
    if cfg is not None:  # Hydra takes one command: printing the config wins over a sweep
        argv += ["--cfg", cfg]
    elif multirun:
        argv.append("--multirun")
    sys.argv = argv + overrides
    hydra_job()


@app.command()
def analyze(
    paths: list[Path] | None = typer.Argument(
        None, help="Run or sweep folders (default: the newest sweep under results/)."
    ),
    out: Path | None = typer.Option(None, "--out", help="Folder for tables and figures."),
    results_root: Path = typer.Option(Path("results"), help="Where to look for the default."),
) -> None:
    """Tables, statistics, figures and report.md from finished runs (never reruns trials)."""
    from proxexp.analysis import AnalysisError, default_target
    from proxexp.analysis import analyze as run_analysis

    try:
        targets = list(paths) if paths else [default_target(results_root)]
        run_analysis(targets, out_dir=out)
    except AnalysisError as err:
        typer.echo(f"proxexp analyze: error: {err}", err=True)
        raise typer.Exit(code=2) from None


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def emulate(
    ctx: typer.Context,
    fault: list[str] | None = typer.Option(
        None,
        "--fault",
        help="Inject a fault, KIND[:ID][:after=N][:count=N][:ms=X] (repeatable); kinds: drop, "
        "crc, garble, latency, hardware_error, silent, stale, tracker_silent.",
    ),
    seed: int = typer.Option(0, help="Seed of the plant's placement errors and sensor noise."),
    journal: Path | None = typer.Option(
        None, help="Append every torque, brake and plant-reset event here as JSON lines."
    ),
) -> None:
    """Emulate the hand's Dynamixel bus on a pseudo-terminal until stopped (Ctrl-C).

    Takes the same overrides as `proxexp run` (hand=..., task..., backend.ids..., the
    calibration, backend.fiducial.udp_port=...) so the emulated devices match the run's config.
    """
    import signal
    import threading

    import numpy as np
    from hydra import compose, initialize_config_dir

    from proxexp.config import HandConfig, RealBackendConfig, SimBackendConfig, TaskConfig
    from proxexp.hand import HandDescription
    from proxexp.trial.build import to_dataclass
    from proxexp.world.emulated_bus import EmulatedBus, Fault

    overrides = ["backend=real", *ctx.args]
    try:
        faults = tuple(Fault.parse(text) for text in fault or [])
        precheck(overrides, multirun=False)
    except (ValueError, BadOverride) as err:
        typer.echo(f"proxexp emulate: error: {err}", err=True)
        raise typer.Exit(code=2) from None
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="emulate"):
        cfg = compose(config_name="config", overrides=overrides)
    bus = to_dataclass(cfg.backend, RealBackendConfig)
    emu = EmulatedBus(
        HandDescription.from_config(to_dataclass(cfg.hand, HandConfig)),
        to_dataclass(cfg.task, TaskConfig),
        bus,
        SimBackendConfig(),
        np.random.default_rng(seed),
        faults=faults,
        journal=journal,
    )
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    emu.start()
    typer.echo(f"port={emu.port}", err=False)
    typer.echo(
        f"emulating the hand's bus on {emu.port} at {bus.baud_rate} baud, tracker -> UDP "
        f"127.0.0.1:{bus.fiducial.udp_port}; in another shell:\n"
        f"  proxexp run backend=real backend.port={emu.port}\nCtrl-C stops.",
        err=True,
    )
    sys.stdout.flush()
    try:
        while not stop.wait(0.2):
            pass
    finally:
        emu.stop()


app.command("show")(show_command)


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    main()
