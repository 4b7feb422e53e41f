"""The ``proxexp`` command: a thin typer shell over ``@hydra.main``.

``proxexp run`` hands its arguments to Hydra, so overrides, ``-m`` sweeps, launchers and
per-run folders are Hydra's own; before it does, every job's config is composed and checked
here, so a bad override fails with a message naming the key before any trial starts.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import os
import re
import sys
from collections.abc import Iterator
from enum import Enum
from importlib.metadata import version
from pathlib import Path

import hydra
import typer
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig
from typer.core import TyperCommand

from proxexp import checked_jobs
from proxexp.config import CONF_DIR, register_configs
from proxexp.viz.show_cli import show_command

# Composing a job's config takes 0.2-0.4 s here: a longer sweep starts after checking this many.
PRECHECK_MAX_JOBS = 256
# `proxexp run`'s status when a lost port ended the run early (docs/hardware.md); 2 is a bad
# config or a bus that would not start.
EXIT_RUN_CUT_SHORT = 3

register_configs()


class ConfigPart(str, Enum):
    """What ``--cfg`` prints (Hydra's choices)."""

    job = "job"
    hydra = "hydra"
    all = "all"


class InfoTopic(str, Enum):
    """What ``--info`` prints (Hydra's choices; a bare ``--info`` means ``all``, as in Hydra)."""

    all = "all"
    config = "config"
    defaults = "defaults"
    defaults_tree = "defaults-tree"
    plugins = "plugins"
    searchpath = "searchpath"


INFO_FLAGS = ("--info", "-i")


def _group_options() -> dict[str, tuple[list[str], str | None]]:
    """Every config group a user picks from: the options Hydra would accept and the default
    (with, where an object brings its own, ``; object=box on hand=lab or hand=pinning: gait``).

    Asked of Hydra's own config loader, so plugin launchers and ours (``cluster``) both appear
    and the list cannot drift from what composes; the schemas behind the groups are left out.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    # hand_controller/ is not picked: Hydra adds its file when that hand meets that controller
    # (conf/config.yaml).
    folders = sorted(
        p.name
        for p in CONF_DIR.iterdir()
        if p.is_dir() and p.name not in ("hydra", "hand_controller")
    )
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        loader = GlobalHydra.instance().config_loader()

        def choices(*overrides: str):
            cfg = compose(config_name="config", overrides=list(overrides), return_hydra_config=True)
            return cfg.hydra.runtime.choices

        defaults = choices()
        groups = {}
        for group in [*folders, "hydra/launcher"]:
            options = [o for o in loader.get_group_options(group) if not o.endswith("_schema")]
            if options:
                groups[group] = (options, defaults.get(group))
        # An object may name its own option of another group, which a hand may name again
        # (object/box.yaml: the gait; hand/opposed.yaml: MPPI): said with the hands it holds on.
        hands = groups.get("hand", ([], None))[0]
        alone = {hand: choices(f"hand={hand}") for hand in hands}
        for obj in groups.get("object", ([], None))[0]:
            if obj == defaults.get("object"):
                continue
            brought: dict[tuple[str, str], list[str]] = {}
            for hand in hands:
                for group, picked in choices(f"object={obj}", f"hand={hand}").items():
                    if group in groups and group not in ("object", "hand"):
                        if picked != alone[hand].get(group):
                            brought.setdefault((group, picked), []).append(hand)
            for (group, picked), on in brought.items():
                options, default = groups[group]
                on_hands = " or ".join(f"hand={hand}" for hand in on)
                groups[group] = (options, f"{default}; object={obj} on {on_hands}: {picked}")
    return groups


def _groups_epilog() -> str:
    lines = ["Config groups (pick one with GROUP=OPTION; keys with GROUP.KEY=VALUE):"]
    for group, (options, default) in _group_options().items():
        prefix = "+" if group == "experiment" else ""
        # A run uses no launcher: the default one is the sweeps'.
        default_is = "sweeps' default" if group == "hydra/launcher" else "default"
        tail = f" ({default_is}: {default})" if default else ""
        lines.append(f"  {prefix}{group}: {', '.join(options)}{tail}")
    lines.append("Top-level keys: trials=N (>= 1), seed=S (>= 0), first_trial=K (>= 0).")
    lines.append("Examples: proxexp run modality=tactile trials=10;")
    lines.append("proxexp run -m modality=proximity,tactile,fiducial;  proxexp run --cfg job")
    return "\n\n".join(lines)


class RunCommand(TyperCommand):
    """``proxexp run``: Hydra's command-line conventions on top of typer's parsing."""

    def parse_args(self, ctx, args: list[str]) -> list[str]:
        # Hydra's --info takes an optional topic (argparse nargs="?"); typer's options cannot,
        # so a bare --info is spelled out as --info=all before typer parses.
        topics = {topic.value for topic in InfoTopic}
        spelled = [
            "--info=all"
            if arg in INFO_FLAGS and (i + 1 == len(args) or args[i + 1] not in topics)
            else arg
            for i, arg in enumerate(args)
        ]
        return super().parse_args(ctx, spelled)

    def format_epilog(self, ctx, formatter) -> None:
        # Built when help is asked for, not at import: it needs Hydra's config loader.
        self.epilog = _groups_epilog()
        super().format_epilog(ctx, formatter)


app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None)


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"proxexp {version('proxexp')}")
        raise typer.Exit()


@app.callback()
def proxexp_options(
    show_version: bool = typer.Option(
        False,
        "--version",
        callback=_print_version,
        is_eager=True,
        help="Print proxexp's version and exit.",
    ),
) -> None:
    """Proximity-sensing in-hand manipulation experiments (PyBullet sim or the real hand)."""


class BadOverride(Exception):
    """An override or config value that cannot run."""


def _renamed_message(key: str, old: str, values: list[str]) -> str:
    """The refusal of a renamed option (:data:`~proxexp.config.RENAMED_OPTIONS`): ``key`` as
    written (``hand``, ``+experiment``), ``values`` the option or sweep it was given."""
    from proxexp.config import RENAMED_OPTIONS

    group = key.lstrip("+~").split("@", 1)[0]
    new, why = RENAMED_OPTIONS[group, old]
    written = ",".join(new if value == old else value for value in values)
    return f"{key}={old} was renamed {key}={new} ({why}): write {key}={written}"


def _refuse_renamed_options(overrides: list[str]) -> None:
    """Raise :class:`BadOverride` for the first override that picks a renamed group option,
    alone or among a sweep's values, naming the new one."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import ValueType

    from proxexp.config import RENAMED_OPTIONS

    for override in OverridesParser.create().parse_overrides(overrides):
        # A glob matches only the options there are, never a name that was renamed.
        if override.value_type == ValueType.GLOB_CHOICE_SWEEP:
            continue
        if override.is_sweep_override():
            values = [str(v) for v in override.sweep_string_iterator()]
        else:
            values = [override.get_value_element_as_str()]
        for value in values:
            if (override.key_or_group, value) in RENAMED_OPTIONS:
                raise BadOverride(_renamed_message(override.get_key_element(), value, values))


def _format_hydra_error(err: Exception) -> str:
    from hydra.errors import MissingConfigException

    from proxexp.config import RENAMED_OPTIONS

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
    # A config file (an experiment's defaults list) that picks a renamed option.
    if isinstance(err, MissingConfigException) and err.missing_cfg_file is not None:
        group, _, option = err.missing_cfg_file.partition("/")
        if (group, option) in RENAMED_OPTIONS:
            lines.append(_renamed_message(group, option, [option]))
    return "\n".join(lines).strip()


def _expand_sweeps(overrides: list[str]) -> Iterator[list[str]]:
    """The override lists of every job a sweep would launch (basic sweeper semantics).

    As Hydra's basic sweeper does, a later override of a key replaces an earlier one in place,
    so the command line wins over an experiment file's ``hydra.sweeper.params`` (which come
    first) and the jobs keep the sweeper's order.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser

    choices: dict[str, list[str]] = {}
    for override in OverridesParser.create().parse_overrides(overrides):
        key = override.get_key_element()
        if override.is_sweep_override():
            choices[key] = [f"{key}={value}" for value in override.sweep_string_iterator()]
        else:
            choices[key] = [f"{key}={override.get_value_element_as_str()}"]
    return (list(job) for job in itertools.product(*choices.values()))


def _sweep_of(overrides: list[str], mode: RunMode | None) -> list[str] | None:
    """The sweep's overrides (experiment file's params, then the command line), or None.

    None means one run: ``mode`` is RUN, or it is None (as the config says) and no experiment
    file sets ``hydra.mode: MULTIRUN``. The mode and the params are read from the config the
    command line composes without its sweeps, as Hydra reads the mode before it launches.
    """
    from hydra import compose
    from hydra.core.override_parser.overrides_parser import OverridesParser

    if mode == RunMode.RUN:
        return None
    fixed = [
        o.input_line
        for o in OverridesParser.create().parse_overrides(overrides)
        if not o.is_sweep_override()
    ]
    hydra_cfg = compose(config_name="config", overrides=fixed, return_hydra_config=True).hydra
    if mode is None and hydra_cfg.mode != RunMode.MULTIRUN:
        return None
    params = hydra_cfg.sweeper.get("params") or {}
    return [f"{key}={value}" for key, value in params.items()] + overrides


def jobs_of(overrides: list[str], mode: RunMode | None) -> Iterator[list[str]]:
    """The override list of every job the command line launches, in Hydra's order.

    ``mode`` is Hydra's: RUN is one job of the overrides as given (what ``--cfg`` prints),
    MULTIRUN a sweep, None whichever the config's ``hydra.mode`` says. Call it with Hydra
    initialised on :data:`CONF_DIR`.
    """
    sweep = _sweep_of(overrides, mode)
    return iter([overrides]) if sweep is None else _expand_sweeps(sweep)


def precheck(overrides: list[str], mode: RunMode | None) -> None:
    """Compose and validate every job's config; raise :class:`BadOverride` naming the problem.

    The jobs are :func:`jobs_of`'s: a sweep's are those of the command line's sweeps and of
    an experiment file's ``hydra.sweeper.params`` together, the command line's values winning.
    """
    from hydra import initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from proxexp.config import MOVED_KEYS
    from proxexp.objects import OBJECT_OPTIONS
    from proxexp.validation import ConfigError, validate

    compose_errors = (HydraException, OmegaConfBaseException, ValueError)
    checked_jobs.forget()
    options = " or ".join(f"object={name}" for name in OBJECT_OPTIONS)
    for override in overrides:
        key = override.split("=", 1)[0].lstrip("+~")
        if key in MOVED_KEYS:
            raise BadOverride(
                f"{key} moved to {MOVED_KEYS[key]} (the object group: {options}); "
                f"write {MOVED_KEYS[key]}={override.split('=', 1)[-1]}"
            )
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        try:
            _refuse_renamed_options(overrides)
            jobs = jobs_of(overrides, mode)
        except compose_errors as err:
            raise BadOverride(_format_hydra_error(err)) from None
        # A sweep's shards (first_trial=0,5,...) compose alike but for where their trials
        # start: each other job is composed once (Hydra takes a third of a second for it).
        composed: dict[tuple[str, ...], DictConfig] = {}
        for n, job in enumerate(jobs):
            if n == PRECHECK_MAX_JOBS:
                typer.echo(
                    f"proxexp run: note: the sweep has more than {PRECHECK_MAX_JOBS} jobs; only "
                    "the first were checked, a bad value in a later one fails when it starts",
                    err=True,
                )
                break
            try:
                # An experiment file's sweep may name a renamed option too.
                _refuse_renamed_options(job)
                cfg = _compose_job(job, composed)
            except compose_errors as err:
                raise BadOverride(_format_hydra_error(err)) from None
            try:
                validate(cfg)
            except ConfigError as err:
                label = " ".join(job) if job else "(defaults)"
                raise BadOverride(f"bad value in {label}\n{err}") from None
            except (OmegaConfBaseException, ValueError, TypeError) as err:
                raise BadOverride(_format_hydra_error(err)) from None
            checked_jobs.mark_checked(job)


# Plain keys whose value changes nothing else in the composed config: a job that differs from
# one already composed only in these is that config with its values set.
SHARD_KEYS = ("first_trial",)


def _compose_job(job: list[str], composed: dict[tuple[str, ...], DictConfig]) -> DictConfig:
    """``job``'s composed config; one whose other overrides were composed before is that
    config with ``job``'s :data:`SHARD_KEYS` set (type-checked by the schema as Hydra would)."""
    from hydra import compose
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    shard = [o for o in job if o.split("=", 1)[0] in SHARD_KEYS]
    rest = tuple(o for o in job if o not in shard)
    base = composed.get(rest)
    if base is None:
        cfg = compose(config_name="config", overrides=job)
        composed[rest] = cfg
        return cfg
    cfg = base.copy()
    try:
        for override in OverridesParser.create().parse_overrides(shard):
            OmegaConf.update(cfg, override.get_key_element(), override.value(), force_add=False)
    except OmegaConfBaseException:
        return compose(config_name="config", overrides=job)  # for Hydra's own message
    return cfg


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def hydra_job(cfg: DictConfig) -> None:
    """One Hydra job: a run of ``cfg.trials`` trials into the job's output folder."""
    import signal

    from proxexp.trial.results import RunFolderError
    from proxexp.trial.runner import RunCutShort, run_experiment
    from proxexp.validation import ConfigError
    from proxexp.world.real import BusError, Terminated

    hydra_cfg = HydraConfig.get()
    _share_cores_with_the_sweep(hydra_cfg)
    try:
        run_experiment(cfg, Path(hydra_cfg.runtime.output_dir), list(hydra_cfg.overrides.task))
    except (ConfigError, RunFolderError, BusError) as err:
        typer.echo(f"proxexp run: error: {err}", err=True)
        sys.exit(2)
    except RunCutShort as err:
        typer.echo(f"proxexp run: error: {err}", err=True)
        sys.exit(EXIT_RUN_CUT_SHORT)
    except Terminated:
        # The hand is already safe (closed on the way here). A supervisor (systemd, Slurm)
        # reads a death by SIGTERM as a stop it asked for, as the simulation dies: status 143.
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)


def _share_cores_with_the_sweep(hydra_cfg: DictConfig) -> None:
    """A sweep's jobs on the joblib launcher run ``hydra.launcher.n_jobs`` at once on this
    machine's cores: each job's batches take its share of them (:mod:`proxexp.parallel`). A
    single run, and a job the cluster gave its own cores, use all it may run on."""
    from hydra.types import RunMode

    from proxexp import parallel

    target = str(hydra_cfg.launcher.get("_target_", ""))
    if hydra_cfg.mode == RunMode.MULTIRUN and target.endswith("JoblibLauncher"):
        from joblib import effective_n_jobs

        parallel.share_cores(effective_n_jobs(hydra_cfg.launcher.n_jobs))


def _completion_line_for_hydra() -> bool:
    """Make a shell's ``proxexp run ...`` line one Hydra completes; False if it is not run's.

    Hydra's completion reads the line from ``COMP_LINE`` and drops only the app's name, but
    a proxexp line also names its command. Completing the command word itself, the commands
    are offered instead.
    """
    line = os.environ.get("COMP_LINE")
    if line is None:  # not asked by a shell: install=/uninstall= need no line
        return True
    words = line.split()
    if len(words) >= 2 and words[1] == "run" and (len(words) > 2 or line.endswith(" ")):
        os.environ["COMP_LINE"] = re.sub(r"^(\s*\S+\s+)run\b\s*", r"\1", line, count=1)
        return True
    if len(words) == 1 or (len(words) == 2 and not line.endswith(" ")):
        typer.echo(" ".join(sorted(typer.main.get_command(app).commands)))
    return False


def _check_hydra_part_resolves(overrides: list[str]) -> None:
    """Refuse ``--cfg hydra --resolve`` where Hydra would fail with a traceback.

    Hydra resolves its part of the config alone, but our folder names (``hydra.run.dir``)
    interpolate the job's keys, which that part does not hold.
    """
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        hydra_part = compose("config", overrides, return_hydra_config=True).hydra
    alone = OmegaConf.create({"hydra": OmegaConf.to_container(hydra_part, resolve=False)})
    try:
        OmegaConf.resolve(alone)
    except OmegaConfBaseException as err:
        _fail(
            f"--cfg hydra --resolve: {err}: Hydra's part of the config names the job's keys "
            "and cannot be resolved alone; use --cfg all --resolve"
        )


def _check_completion_request(args: list[str]) -> None:
    """Refuse anything but one ``install|uninstall|query=SHELL``, before Hydra's traceback."""
    from hydra.core.plugins import Plugins
    from hydra.plugins.completion_plugin import CompletionPlugin

    shells = sorted(plugin.provides() for plugin in Plugins.instance().discover(CompletionPlugin))
    command, _, shell = args[0].partition("=") if len(args) == 1 else ("", "", "")
    if command not in ("install", "uninstall", "query") or shell not in shells:
        _fail(
            "--shell-completion takes one of install=SHELL, uninstall=SHELL, query=SHELL with "
            f"SHELL one of {', '.join(shells)}; got {' '.join(args) or 'nothing'}"
        )


def _fail(message: str) -> None:
    typer.echo(f"proxexp run: error: {message}", err=True)
    raise typer.Exit(code=2)


def _with_dynamics(logs, sets: list[str]):
    """``logs`` whose model is theirs with the ``dynamics`` keys ``KEY=VALUE`` of ``sets``."""
    from dataclasses import replace

    from omegaconf.errors import OmegaConfBaseException

    from proxexp.config import with_dotlist

    for item in sets:
        if "=" not in item:
            _calibrate_fail(f"--set {item}: expected KEY=VALUE, a key of the dynamics group")
    try:
        return replace(logs, dynamics=with_dotlist(logs.dynamics, sets))
    except (OmegaConfBaseException, ValueError) as err:
        _calibrate_fail(f"--set {' '.join(sets)}: {str(err).splitlines()[0]}")


def _calibrate_fail(message: str) -> None:
    typer.echo(f"proxexp calibrate: error: {message}", err=True)
    raise typer.Exit(code=2)


@app.command(cls=RunCommand)
def run(
    overrides: list[str] | None = typer.Argument(
        None,
        metavar="OVERRIDES",
        help="Hydra overrides: KEY=VALUE, GROUP=OPTION, +experiment=NAME, ...",
    ),
    multirun: bool = typer.Option(
        False, "-m", "--multirun", help="Sweep: one job per combination of comma-separated values."
    ),
    cfg: ConfigPart | None = typer.Option(
        None, "--cfg", "-c", help="Print the composed config (job, hydra or all) and exit."
    ),
    resolve: bool = typer.Option(
        False, "--resolve", help="With --cfg: resolve interpolations before printing."
    ),
    package: str | None = typer.Option(
        None, "--package", "-p", help="With --cfg: print only this package, e.g. task."
    ),
    info: InfoTopic | None = typer.Option(
        None,
        *INFO_FLAGS,
        help="Print Hydra's information (all when bare: config, defaults, defaults-tree, "
        "plugins, searchpath) and exit.",
    ),
    hydra_help: bool = typer.Option(False, "--hydra-help", help="Print Hydra's help and exit."),
    shell_completion: bool = typer.Option(
        False,
        "--shell-completion",
        "-sc",
        help="Shell completion: install=bash (or zsh, fish), uninstall=SHELL; e.g. "
        'eval "$(proxexp run -sc install=bash)".',
    ),
) -> None:
    """Run trials of one configuration, or a sweep of several (-m).

    For example: proxexp run modality=tactile trials=10 seed=3
    """
    overrides = list(overrides or [])
    commands = [
        name
        for name, given in [
            ("--multirun", multirun),
            ("--cfg", cfg is not None),
            ("--info", info is not None),
            ("--shell-completion", shell_completion),
        ]
        if given
    ]
    if len(commands) > 1:
        _fail(f"{' and '.join(commands)} cannot be combined: give one of them")
    if resolve and cfg is None:
        _fail("--resolve only goes with --cfg")
    if package is not None and cfg is None:
        _fail("--package only goes with --cfg")
    # Hydra's help and completion do not compose the overrides (completion's are commands such
    # as install=bash); everything else is checked first, so a bad override reads the same
    # whether it would run trials or print a config.
    if not (hydra_help or shell_completion):
        printing = cfg is not None or info is not None
        mode = RunMode.RUN if printing else RunMode.MULTIRUN if multirun else None
        try:
            precheck(overrides, mode)
        except BadOverride as err:
            _fail(str(err))
    if cfg == ConfigPart.hydra and resolve:
        _check_hydra_part_resolves(overrides)
    argv = [sys.argv[0]]
    if hydra_help:
        argv.append("--hydra-help")
    elif shell_completion:
        _check_completion_request(overrides)
        if not _completion_line_for_hydra():
            return
        argv.append("--shell-completion")
    elif cfg is not None:
        argv += ["--cfg", cfg.value]
        argv += ["--resolve"] if resolve else []
        argv += ["--package", package] if package is not None else []
    elif info is not None:
        argv += ["--info", info.value]
    elif multirun:
        argv.append("--multirun")
    sys.argv = argv + overrides
    if shell_completion and "COMP_LINE" in os.environ:
        # Hydra offers every option of a group, the schemas behind them too: not for users.
        with contextlib.redirect_stdout(io.StringIO()) as offered:
            hydra_job()
        words = offered.getvalue().split()
        typer.echo(" ".join(w for w in words if not w.rstrip("=.").endswith("_schema")))
        return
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


@app.command()
def report(
    files: list[Path] = typer.Argument(..., metavar="FILE.md...", help="Markdown files to fill."),
    check: bool = typer.Option(
        False, "--check", help="Change nothing; exit 1 naming each block that differs."
    ),
) -> None:
    """Fill the generated blocks of Markdown files from the run records they name.

    A block is the text between "<!-- report: KIND ARGS... -->" and "<!-- /report -->"; paths
    in ARGS are relative to the current folder. Exit status: 0 every block matches its records
    (or was filled), 1 with --check when one does not, 2 a file or block cannot be read.
    """
    from proxexp.publish.blocks import BlockError, fill_file
    from proxexp.publish.render import RenderError, render

    stale = []
    for path in files:
        try:
            changed = fill_file(path, lambda block: render(block, Path.cwd()), write=not check)
        except (OSError, BlockError, RenderError) as err:
            typer.echo(f"proxexp report: error: {path}: {err}", err=True)
            raise typer.Exit(code=2) from None
        stale += [f"{path}:{block.line}: {block.name}" for block in changed]
    verb = "differs from its records" if check else "filled"
    for name in stale:
        typer.echo(f"{name}: {verb}")
    if check and stale:
        raise typer.Exit(code=1)


@app.command()
def replay(
    run_dir: Path = typer.Argument(..., metavar="RUN_DIR", help="A finished run's folder."),
    trials: int | None = typer.Option(
        None, "--trials", metavar="K", help="Replay only the first K trials (default: all)."
    ),
) -> None:
    """Re-run a finished run's trials from its own config.yaml and check they are identical.

    Compares each trial's steps.csv (bytes) and trials.csv row (wall time aside) with the
    recorded ones; RUN_DIR is only read. Exit status: 0 all identical, 1 a trial differs,
    2 the run cannot be checked here (not a run folder, other library versions, real hand).
    """
    from proxexp.trial.replay import ReplayError, replay_run

    try:
        report = replay_run(run_dir, trials)
    except ReplayError as err:
        typer.echo(f"proxexp replay: error: {err}", err=True)
        raise typer.Exit(code=2) from None
    raise typer.Exit(code=0 if report.identical else 1)


@app.command()
def calibrate(
    run_dirs: list[Path] = typer.Argument(
        ..., metavar="RUN_DIR...", help="Run folders whose trials the model is fitted to."
    ),
    holdout: list[Path] | None = typer.Option(
        None,
        "--holdout",
        metavar="RUN_DIR",
        help="A run folder kept out of the fit; repeat the flag for each (--holdout A --holdout "
        "B: a folder after the first is fitted to).",
    ),
    name: str | None = typer.Option(
        None,
        help="The dynamics option written, conf/dynamics/NAME.yaml (default: calibrated, or "
        "the name of --out's file).",
    ),
    max_evaluations: int = typer.Option(1500, help="Model evaluations the search may spend."),
    out: Path | None = typer.Option(
        None, help="Write the option here (a file NAME.yaml) instead of conf/dynamics/."
    ),
    set_: list[str] | None = typer.Option(
        None,
        "--set",
        metavar="KEY=VALUE",
        help="The model to fit, where it differs from the runs' own: a dynamics key "
        "(repeatable), e.g. --set contact=joint to fit the joint contact solve to runs "
        "logged with the sequential one.",
    ),
) -> None:
    """Fit the model's friction, contact stiffness and damping beliefs to logged trials.

    Replays each trial's logged commands from its logged states, one and ten control steps
    ahead, and searches the beliefs that predict the logged object positions best. Prints the
    errors before and after, on the fitting runs and on the held-out ones, beside predicting
    no motion, and writes conf/dynamics/NAME.yaml (use it with dynamics=NAME). Runs of
    backend=real fit the same way.
    """
    import re

    from proxexp.dynamics.calibrate import (
        CalibrationError,
        beliefs_of,
        dynamics_yaml,
        fit,
        load_runs,
        model_errors,
        standing,
    )

    if name is None:
        name = out.stem if out is not None else "calibrated"
    if out is not None and out.name != f"{name}.yaml":
        # Hydra picks an option by its file's name: the name inside must be the same.
        _calibrate_fail(f"--out {out} must be a file named {name}.yaml (the option's name)")
    if not re.fullmatch(r"[A-Za-z0-9_]+", name):
        _calibrate_fail(f"--name {name!r}: letters, digits and _ only")
    if max_evaluations < 1:
        _calibrate_fail(f"--max-evaluations must be >= 1, got {max_evaluations}")
    try:
        logs = load_runs(run_dirs)
        held = load_runs(holdout, like=run_dirs) if holdout else None
    except CalibrationError as err:
        _calibrate_fail(f"{err}")
    if set_:
        logs = _with_dynamics(logs, set_)
    # Said before the fit's minutes: `--holdout A B` holds out A and fits B.
    typer.echo(f"fitting to: {', '.join(p.as_posix() for p in run_dirs)}")
    if holdout:
        typer.echo(f"holding out: {', '.join(p.as_posix() for p in holdout)}")
    fitted, evaluations = fit(logs, max_evaluations)
    lines = [f"{len(logs.episodes)} fitting trials, {evaluations} model evaluations"]
    sets = [("fitting runs", logs.episodes)]
    if held is not None:
        lines[0] += f", {len(held.episodes)} held-out trials"
        sets.append(("held-out runs", held.episodes))
    for label, episodes in sets:
        lines.append(standing(episodes).line(f"{label}, no motion"))
        lines.append(model_errors(logs, logs.dynamics, episodes).line(f"{label}, before"))
        lines.append(model_errors(logs, fitted, episodes).line(f"{label}, after"))
    fitted_values = ", ".join(
        f"{b.key}={getattr(fitted, b.key):.4g}" for b in beliefs_of(logs.dynamics)
    )
    lines.append(f"fitted: {fitted_values}")
    report = "\n".join(lines)
    target = out if out is not None else CONF_DIR / "dynamics" / f"{name}.yaml"
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(dynamics_yaml(name, fitted, logs.runs, report), encoding="utf-8")
    typer.echo(report)
    typer.echo(f"wrote {target} (use it with dynamics={name})")


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def emulate(
    ctx: typer.Context,
    fault: list[str] | None = typer.Option(
        None,
        "--fault",
        help="Inject a fault, KIND[:ID][:after=N][:count=N][:ms=X] (repeatable); kinds: drop, "
        "crc, garble, latency, hardware_error, silent, stale, tracker_silent, unplug (the pty "
        "closes after N packets on the bus, as a pulled adapter).",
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

    from proxexp.config import (
        HandConfig,
        RealBackendConfig,
        SimBackendConfig,
        TaskConfig,
        object_config_of,
        to_dataclass,
    )
    from proxexp.hand import HandDescription
    from proxexp.objects import shape_from_config
    from proxexp.world.emulated_bus import EmulatedBus, Fault

    overrides = ["backend=real", *ctx.args]
    try:
        faults = tuple(Fault.parse(text) for text in fault or [])
        precheck(overrides, RunMode.RUN)
    except (ValueError, BadOverride) as err:
        typer.echo(f"proxexp emulate: error: {err}", err=True)
        raise typer.Exit(code=2) from None
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name="emulate"):
        cfg = compose(config_name="config", overrides=overrides)
    bus = to_dataclass(cfg.backend, RealBackendConfig)
    emu = EmulatedBus(
        HandDescription.from_config(to_dataclass(cfg.hand, HandConfig)),
        shape_from_config(object_config_of(cfg)),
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
    # Hydra's bash completion asks `proxexp -sc query=bash`, naming the app but no command,
    # as --hydra-help's `eval "$(proxexp -sc install=bash)"` does: both mean run's.
    if sys.argv[1:2] in (["-sc"], ["--shell-completion"]):
        sys.argv.insert(1, "run")
    app()


if __name__ == "__main__":
    main()
