"""``proxexp show``: draw one moment of the task from above, from a pose or from a logged trial.

Two ways to say what to draw:

* a pose: ``--q`` (six joint angles in degrees, left j0-j2 then right j0-j2, or ``contact``
  for the approach's preset grasp), ``--object`` and ``--goal`` in mm. The readings are ray
  cast against the hand and the object by the simulated sensor itself
  (``proxexp.world.sim.SimWorld.noise_free_ranges``, PyBullet ``rayTestBatch``) when that
  module is importable, else by the filter's numpy caster
  (``proxexp.estimation.expected_ranges``); the figure's title says which.
* a logged step: ``--run DIR --trial N --step K`` redraws row K of
  ``DIR/trials/trial_NNNN/steps.csv`` (see ``docs/results.md``) with the run's own hand and
  task from ``DIR/config.yaml`` and the nearest particle snapshot of ``particles.npz``.

Inputs at this edge are mm and degrees, as a person types them; everything is converted to
SI once, here, before it reaches the hand description or the drawing.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import typer
from matplotlib.figure import Figure
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from proxexp.config import (
    HandConfig,
    SimBackendConfig,
    TaskConfig,
    ToFModel,
    goal_of,  # the runner's rule, so the picture agrees
)
from proxexp.hand import JOINTS_PER_FINGER, N_JOINTS, HandDescription, segment_point_distance
from proxexp.viz.export import save_figure_file
from proxexp.viz.topdown import draw_scene

MM = 1e-3
OUT_SUFFIXES = (".png", ".pdf")


@dataclass(frozen=True)
class Scene:
    """Everything one top-down picture shows, in SI units (see :func:`draw_scene`)."""

    q: np.ndarray
    object_xy: np.ndarray | None
    object_radius: float
    ranges: np.ndarray | None
    goal_xy: np.ndarray | None
    particles: np.ndarray | None = None
    estimate_xy: np.ndarray | None = None
    title: str = ""


def parse_numbers(text: str, option: str, count: int) -> np.ndarray:
    """Parse ``"a,b,c"`` into ``count`` finite floats.

    Args:
        text: comma-separated numbers, as typed on the command line.
        option: the option's name, for the error message.
        count: how many numbers are required.

    Raises:
        typer.BadParameter: naming the option, when a number is unparseable, not finite, or
            the count is wrong.
    """
    parts = [p.strip() for p in text.split(",")]
    try:
        values = np.array([float(p) for p in parts])
    except ValueError:
        bad = next(p for p in parts if not _is_float(p))
        raise typer.BadParameter(
            f"{bad!r} is not a number (expected {count} comma-separated numbers, got {text!r})",
            param_hint=option,
        ) from None
    if len(values) != count:
        raise typer.BadParameter(
            f"expected {count} comma-separated numbers, got {len(values)}: {text!r}",
            param_hint=option,
        )
    if not np.all(np.isfinite(values)):
        raise typer.BadParameter(f"numbers must be finite, got {text!r}", param_hint=option)
    return values


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def parse_joint_angles_deg(text: str, hand: HandDescription) -> np.ndarray:
    """Six joint angles in degrees, checked against the hand's joint limits, to radians.

    Raises:
        typer.BadParameter: wrong count, unparseable, or an angle outside the limits (the
            message names the joint and the allowed range).
    """
    q_deg = parse_numbers(text, "--q", N_JOINTS)
    lo, hi = hand.config.joint_min_deg, hand.config.joint_max_deg
    bad = np.flatnonzero((q_deg < lo) | (q_deg > hi))
    if bad.size:
        names = ", ".join(f"{_joint_name(i)} = {q_deg[i]:g} deg" for i in bad)
        raise typer.BadParameter(
            f"joint angles must lie in {lo:g}-{hi:g} deg; got {names}", param_hint="--q"
        )
    return np.radians(q_deg)


def _joint_name(i: int) -> str:
    finger = "left" if i < N_JOINTS // 2 else "right"
    return f"{finger} j{i % (N_JOINTS // 2)}"


def ray_cast_ranges(
    hand: HandDescription,
    task: TaskConfig,
    backend: SimBackendConfig,
    q: np.ndarray,
    object_xy: np.ndarray,
    model: ToFModel,
) -> tuple[np.ndarray, str]:
    """Noise-free readings of the eight modules with the hand at ``q`` and the object at xy.

    Prefers the simulated world's own sensor (PyBullet ray casts against the built world:
    what a trial's readings are made from); falls back to the filter's numpy caster when the
    world module is not available.

    Args:
        hand: the hand description.
        task: the task (object size) the world is built for.
        backend: the simulation settings (cone shape for ``model=cone``).
        q: ``(6,)`` joint angles [rad].
        object_xy: ``(2,)`` object centre [m].
        model: ``line`` (one ray along each normal, drawn exactly) or ``cone``.

    Returns:
        ``(8,)`` readings [m] capped at max range, and the name of the caster used.
    """
    try:
        from proxexp.world.sim import SimWorld
    except ModuleNotFoundError as err:
        if err.name != "proxexp.world.sim":
            raise  # the module exists but something it needs is missing: say so
        SimWorld = None  # noqa: N806 - the class, or its absence
    if SimWorld is not None:
        # No random draws are used: readings are noise-free. The generator is required by
        # the world's constructor, so give it a fixed one.
        world = SimWorld(hand, task, backend, np.random.default_rng(0))
        try:
            world.set_state(q, object_xy)
            ranges = np.asarray(world.noise_free_ranges(model), dtype=float)
        finally:
            world.close()
        return ranges, "PyBullet ray cast (SimWorld)"
    from proxexp.estimation.expected_ranges import expected_ranges

    ranges = expected_ranges(
        hand,
        q,
        np.asarray(object_xy, dtype=float)[None, :],
        task.object_radius_mm * MM,
        model=model,
        cone_half_angle=np.radians(backend.tof.cone_half_angle_deg),
        cone_rays=backend.tof.cone_rays,
    )[0]
    return ranges, "numpy ray cast (expected_ranges)"


def render(scene: Scene, hand: HandDescription, out: Path) -> Path:
    """Draw ``scene`` into a new figure and save it to ``out`` (.png or .pdf).

    Uses a bare :class:`~matplotlib.figure.Figure` (no pyplot): headless, and no global
    figure state left behind by a CLI call or a test.
    """
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    ax = fig.add_subplot()
    draw_scene(
        ax,
        hand,
        scene.q,
        scene.object_xy,
        scene.object_radius,
        ranges=scene.ranges,
        goal_xy=scene.goal_xy,
        particles=scene.particles,
        estimate_xy=scene.estimate_xy,
        title=scene.title,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    save_figure_file(fig, out, dpi=150)  # PDFs with TrueType fonts, as venues require
    return out


def pose_scene(
    q_text: str | None,
    object_text: str | None,
    goal_text: str | None,
    hand_cfg: HandConfig,
    task: TaskConfig,
    backend: SimBackendConfig,
    model: ToFModel,
) -> Scene:
    """The scene of mode (a): a pose typed in degrees, the object and goal in mm.

    ``q_text`` None means all joints at zero (the trial's start); ``"contact"`` means the
    approach's preset grasp of the object (:func:`proxexp.hand.poses.contact_pose`).
    ``object_text`` None puts the object at the task's start, ``goal_text`` None at its goal.
    """
    hand = HandDescription.from_config(hand_cfg)
    radius = task.object_radius_mm * MM
    if object_text is None:
        object_xy = np.asarray(task.start_mm, dtype=float) * MM
    else:
        object_xy = parse_numbers(object_text, "--object", 2) * MM
    goal_xy = goal_of(task) if goal_text is None else parse_numbers(goal_text, "--goal", 2) * MM
    if q_text is None:
        q = np.zeros(N_JOINTS)
    elif q_text.strip().lower() == "contact":
        from proxexp.hand.poses import contact_pose

        try:
            q = contact_pose(hand, object_xy, radius)
        except ValueError as err:
            raise typer.BadParameter(str(err), param_hint="--q") from None
    else:
        q = parse_joint_angles_deg(q_text, hand)
    ranges, caster = ray_cast_ranges(hand, task, backend, q, object_xy, model)
    q_deg = ", ".join(f"{v:.0f}" for v in np.degrees(q))
    title = (
        f"q = [{q_deg}] deg, object ({object_xy[0] / MM:.1f}, {object_xy[1] / MM:.1f}) mm\n"
        f"readings: {caster}, {model.value} model"
    )
    overlap = overlapping_parts(hand, q, object_xy, radius)
    if overlap:
        # Still drawn (seeing the clash is the point), but the readings of a beam that
        # starts inside the object are not physical, so say so where the person looks.
        typer.echo(f"warning: the object overlaps the {', '.join(overlap)}", err=True)
        title += f"\nobject overlaps the {', '.join(overlap)}"
    return Scene(q, object_xy, radius, ranges, goal_xy, title=title)


PDMS_CONTACT_DEPTH = 3e-3
RIGID_CONTACT_DEPTH = 0.5e-3


def overlapping_parts(
    hand: HandDescription, q: np.ndarray, object_xy: np.ndarray, object_radius: float
) -> list[str]:
    """Names of the hand's shapes that the object (a disc) penetrates in pose ``q``.

    Pressing up to 3 mm into a fingertip's compliant PDMS is contact, not overlap (the preset
    grasp presses about 1 mm in); the links and the palm are rigid (0.5 mm).
    """
    caps = hand.capsules(q)
    xy = np.broadcast_to(np.asarray(object_xy, dtype=float), caps.start.shape)
    gap = segment_point_distance(caps.start, caps.end, xy) - caps.radius - object_radius
    names = []
    tolerance = np.where(caps.is_fingertip, PDMS_CONTACT_DEPTH, RIGID_CONTACT_DEPTH)
    for i in np.flatnonzero(gap < -tolerance):
        if caps.finger[i] < 0:
            names.append("palm")
            continue
        side = "left" if caps.finger[i] == 0 else "right"
        link = int(i) % JOINTS_PER_FINGER
        names.append(f"{side} fingertip" if caps.is_fingertip[i] else f"{side} link {link}")
    return names


def _structured(node: DictConfig | None, schema: type, key: str, config_path: Path):
    """Build a config dataclass from the ``key`` node of a run's saved config."""
    if node is None:
        raise typer.BadParameter(f"{config_path} has no '{key}' section", param_hint="--run")
    try:
        return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema), node))
    except OmegaConfBaseException as err:
        raise typer.BadParameter(
            f"{config_path}: '{key}' does not fit {schema.__name__}: {err}", param_hint="--run"
        ) from None


def _finite_xy(row: pd.Series, x: str, y: str) -> np.ndarray | None:
    if x not in row or y not in row:
        return None
    xy = np.array([row[x], row[y]], dtype=float)
    return xy * MM if np.all(np.isfinite(xy)) else None


def logged_scene(run: Path, trial: int, step: int) -> tuple[Scene, HandDescription]:
    """The scene of mode (b): row ``step`` of a logged trial, drawn with the run's own config.

    The hand is drawn at the exact joint angles (``qtrue*_deg``) where the log has them, since
    those are where the readings were taken; the encoder columns ``q*_deg`` otherwise.

    Raises:
        typer.BadParameter: missing run folder, config, trial or steps file; a step out of
            range; a log missing required columns.
    """
    if not run.is_dir():
        raise typer.BadParameter(f"no run folder at {run}", param_hint="--run")
    config_path = run / "config.yaml"
    if not config_path.is_file():
        raise typer.BadParameter(f"{config_path} is missing", param_hint="--run")
    try:
        cfg = OmegaConf.load(config_path)
    except Exception as err:  # a YAML parser error has no common base class we can name
        raise typer.BadParameter(f"cannot read {config_path}: {err}", param_hint="--run") from None
    hand_cfg: HandConfig = _structured(cfg.get("hand"), HandConfig, "hand", config_path)
    task: TaskConfig = _structured(cfg.get("task"), TaskConfig, "task", config_path)
    hand = HandDescription.from_config(hand_cfg)

    trial_dir = run / "trials" / f"trial_{trial:04d}"
    steps_path = trial_dir / "steps.csv"
    if not steps_path.is_file():
        found = sorted(p.name for p in (run / "trials").glob("trial_*") if p.is_dir())
        have = ", ".join(found) if found else "none"
        raise typer.BadParameter(
            f"no {steps_path.relative_to(run)} in {run} (trials there: {have})",
            param_hint="--trial",
        )
    steps = pd.read_csv(steps_path)
    if not 0 <= step < len(steps):
        raise typer.BadParameter(
            f"step {step} is out of range: {steps_path} has {len(steps)} steps "
            f"(0-{len(steps) - 1})",
            param_hint="--step",
        )
    row = steps.iloc[step]
    q = _joint_angles(row, steps_path)
    tof_cols = [f"tof{j}_mm" for j in range(hand.n_sensors)]
    ranges = None
    if all(c in row for c in tof_cols):
        ranges = np.array([row[c] for c in tof_cols], dtype=float) * MM
    object_xy = _finite_xy(row, "true_x_mm", "true_y_mm")
    if object_xy is None:
        object_xy = _finite_xy(row, "fid_x_mm", "fid_y_mm")
    estimate_xy = _finite_xy(row, "est_x_mm", "est_y_mm")

    t = float(row["t_s"]) if "t_s" in row else float("nan")
    particles, particles_note = _nearest_particles(trial_dir / "particles.npz", t)
    modality = OmegaConf.select(cfg, "modality.name", default="?")
    phase = row["phase"] if "phase" in row else "?"
    title = (
        f"{run.name}: trial {trial}, step {step}, t = {t:.2f} s ({phase}), {modality}"
        f"{particles_note}"
    )
    scene = Scene(
        q,
        object_xy,
        task.object_radius_mm * MM,
        ranges,
        goal_of(task),
        particles=particles,
        estimate_xy=estimate_xy,
        title=title,
    )
    return scene, hand


def _joint_angles(row: pd.Series, steps_path: Path) -> np.ndarray:
    for prefix in ("qtrue", "q"):
        cols = [f"{prefix}{i}_deg" for i in range(N_JOINTS)]
        if all(c in row for c in cols):
            q_deg = np.array([row[c] for c in cols], dtype=float)
            if np.all(np.isfinite(q_deg)):
                return np.radians(q_deg)
    raise typer.BadParameter(
        f"{steps_path} has no joint angles (q0_deg..q5_deg) in this step", param_hint="--step"
    )


def _nearest_particles(path: Path, t: float) -> tuple[np.ndarray | None, str]:
    """The particle snapshot closest in time to ``t`` [s], and a note for the title."""
    if not path.is_file() or not np.isfinite(t):
        return None, ""
    with np.load(path) as snap:
        times = np.asarray(snap["t_s"], dtype=float)
        if times.size == 0:
            return None, ""
        k = int(np.argmin(np.abs(times - t)))
        return np.asarray(snap["particles_mm"][k], dtype=float) * MM, (
            f"\nparticles: snapshot at t = {times[k]:.2f} s"
        )


def show_command(
    q: str | None = typer.Option(
        None,
        "--q",
        help="Six joint angles in degrees, left j0-j2 then right j0-j2, e.g. '0,10,20,0,30,40'; "
        "'contact' for the approach's preset grasp. Default: all zero.",
    ),
    object_mm: str | None = typer.Option(
        None, "--object", help="Object centre 'x,y' in mm. Default: the task's start."
    ),
    goal_mm: str | None = typer.Option(
        None, "--goal", help="Goal 'x,y' in mm. Default: the task's goal."
    ),
    run: Path | None = typer.Option(
        None, "--run", help="A run folder: draw a logged step instead of a pose."
    ),
    trial: int = typer.Option(0, "--trial", help="Trial number in the run folder (with --run)."),
    step: int = typer.Option(0, "--step", help="Row of the trial's steps.csv (with --run)."),
    tof_model: ToFModel = typer.Option(
        ToFModel.line,
        "--tof-model",
        help="Beam model of the ray cast for a pose: 'line' (drawn exactly) or 'cone'.",
    ),
    out: Path = typer.Option(Path("show.png"), "--out", help="Image to write (.png or .pdf)."),
) -> None:
    """Draw the hand, its ToF beams, the object and the goal from above, into an image."""
    if out.suffix.lower() not in OUT_SUFFIXES:
        raise typer.BadParameter(
            f"{out} must end in {' or '.join(OUT_SUFFIXES)}", param_hint="--out"
        )
    if run is not None:
        typed = [
            name for name, v in (("--q", q), ("--object", object_mm), ("--goal", goal_mm)) if v
        ]
        if typed:
            raise typer.BadParameter(
                f"{', '.join(typed)} cannot be combined with --run (the log gives the pose)",
                param_hint="--run",
            )
        scene, hand = logged_scene(run, trial, step)
    else:
        hand_cfg, task, backend = HandConfig(), TaskConfig(), SimBackendConfig()
        scene = pose_scene(q, object_mm, goal_mm, hand_cfg, task, backend, tof_model)
        hand = HandDescription.from_config(hand_cfg)
    render(scene, hand, out)
    typer.echo(f"wrote {out}")
