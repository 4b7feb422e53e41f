"""``proxexp show``: draw one moment of the task from above, from a pose or from a logged trial.

Two ways to say what to draw:

* a pose: ``--q`` (six joint angles in degrees, left j0-j2 then right j0-j2, or ``contact``
  for the approach's preset grasp), ``--object`` and ``--goal`` in mm. The readings are ray
  cast against the hand and the object by the simulated sensor itself
  (``proxexp.world.sim.SimWorld.noise_free_ranges``, PyBullet ``rayTestBatch``) when that
  module is importable, else by the filter's own caster
  (``proxexp.estimation.expected_ranges``); the figure's title says which.
* a logged trial replayed: ``--run DIR --trial N --animate FILE.gif`` writes one frame per
  control tick (5 Hz) of the trial's ``steps.csv``: the hand, the beams, the true object,
  the estimate and the latest particle snapshot of ``particles.npz`` (kept every 0.5 s, so
  the cloud moves in steps), with the cloud's logged spread across and along the contact
  line and whether it is split in the title, so a reader sees what ``cloud.csv`` describes.
  Frames are drawn on a bare Figure (no pyplot) and written with Pillow on one fixed
  palette of the drawing's own colours (:func:`gif_palette`): per-frame adaptive palettes,
  as matplotlib's Pillow writer leaves them to Pillow, drop a colour a frame holds only a
  few pixels of, and the particles then flicker red.
* a logged step: ``--run DIR --trial N --step K`` redraws row K of
  ``DIR/trials/trial_NNNN/steps.csv`` (see ``docs/results.md``) with the run's own hand and
  task from ``DIR/config.yaml`` and the latest particle snapshot of ``particles.npz`` at or
  before it, read as Fig. 4 reads it (:func:`proxexp.trial.log.logged_step`).

Inputs at this edge are mm and degrees, as a person types them; everything is converted to
SI once, here, before it reaches the hand description or the drawing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import typer
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException
from PIL import Image

from proxexp.config import (
    CONF_DIR,
    HandConfig,
    SimBackendConfig,
    TaskConfig,
    ToFModel,
    compose_run_config,
    goal_of,  # the runner's rule, so the picture agrees
    object_config_of,
    task_node_of,
    to_dataclass,
)
from proxexp.hand import JOINTS_PER_FINGER, N_JOINTS, HandDescription
from proxexp.objects import ALIGNED, ObjectShape, shape_from_config
from proxexp.trial.log import (
    LoggedStep,
    ParticleSnapshots,
    logged_step,
    read_particles,
)
from proxexp.viz import topdown
from proxexp.viz.export import save_figure_file
from proxexp.viz.topdown import SceneArtists, draw_scene

MM = 1e-3
OUT_SUFFIXES = (".png", ".pdf")


@dataclass(frozen=True)
class Scene:
    """Everything one top-down picture shows, in SI units (see :func:`draw_scene`)."""

    q: np.ndarray
    object_xy: np.ndarray | None
    shape: ObjectShape
    ranges: np.ndarray | None
    goal_xy: np.ndarray | None
    particles: np.ndarray | None = None
    estimate_xy: np.ndarray | None = None
    title: str = ""
    object_theta: float = ALIGNED
    estimate_theta: float | None = None
    particles_theta: np.ndarray | None = None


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
    shape: ObjectShape,
    task: TaskConfig,
    backend: SimBackendConfig,
    q: np.ndarray,
    object_xy: np.ndarray,
    model: ToFModel,
    theta: float = ALIGNED,
) -> tuple[np.ndarray, str]:
    """Noise-free readings of the eight modules with the hand at ``q`` and the object at xy.

    Prefers the simulated world's own sensor (PyBullet ray casts against the built world:
    what a trial's readings are made from); falls back to the filter's numpy caster when the
    world module is not available.

    Args:
        hand: the hand description.
        shape: the object's shape.
        task: the task the world is built for.
        backend: the simulation settings (the cone's shape is the hand's, ``hand.tof``).
        q: ``(6,)`` joint angles [rad].
        object_xy: ``(2,)`` object centre [m].
        model: ``line`` (one ray along each normal, drawn exactly) or ``cone``.
        theta: the object's orientation [rad].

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
        world = SimWorld(hand, shape, task, backend, np.random.default_rng(0))
        try:
            world.set_state(q, object_xy, theta)
            ranges = np.asarray(world.noise_free_ranges(model), dtype=float)
        finally:
            world.close()
        return ranges, "PyBullet ray cast (SimWorld)"
    from proxexp.estimation.expected_ranges import expected_ranges

    ranges = expected_ranges(
        hand,
        q,
        np.asarray(object_xy, dtype=float)[None, :],
        shape,
        model=model,
        cone_half_angle=hand.cone_half_angle,
        cone_rays=hand.cone_rays,
        theta=theta,
    )[0]
    return ranges, "the filter's ray cast (expected_ranges)"


def draw_scene_of(ax: Axes, hand: HandDescription, scene: Scene, title: str) -> SceneArtists:
    """Draw one :class:`Scene` on ``ax`` (a still or one frame of a replay)."""
    return draw_scene(
        ax,
        hand,
        scene.q,
        scene.object_xy,
        scene.shape,
        ranges=scene.ranges,
        goal_xy=scene.goal_xy,
        particles=scene.particles,
        estimate_xy=scene.estimate_xy,
        title=title,
        object_theta=scene.object_theta,
        estimate_theta=scene.estimate_theta,
        particles_theta=scene.particles_theta,
    )


def render(scene: Scene, hand: HandDescription, out: Path) -> Path:
    """Draw ``scene`` into a new figure and save it to ``out`` (.png or .pdf).

    Uses a bare :class:`~matplotlib.figure.Figure` (no pyplot): headless, and no global
    figure state left behind by a CLI call or a test.
    """
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    draw_scene_of(fig.add_subplot(), hand, scene, scene.title)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_figure_file(fig, out, dpi=150)  # PDFs with TrueType fonts, as venues require
    return out


def pose_scene(
    q_text: str | None,
    object_text: str | None,
    goal_text: str | None,
    hand_cfg: HandConfig,
    shape: ObjectShape,
    task: TaskConfig,
    backend: SimBackendConfig,
    model: ToFModel,
    theta_deg: float = 0.0,
) -> Scene:
    """The scene of mode (a): a pose typed in degrees, the object and goal in mm.

    ``theta_deg`` turns an object whose orientation matters (a box) about its centre; the
    preset grasp (``contact``) is then searched for it turned.

    ``q_text`` None means all joints at zero (the trial's start); ``"contact"`` means the
    approach's preset grasp of the object (:func:`proxexp.hand.poses.contact_pose`).
    ``object_text`` None puts the object at the task's start, ``goal_text`` None at its goal.
    """
    hand = HandDescription.from_config(hand_cfg)
    theta = float(np.radians(theta_deg)) if shape.oriented else ALIGNED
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
            q = contact_pose(hand, object_xy, shape, theta=theta)
        except ValueError as err:
            raise typer.BadParameter(str(err), param_hint="--q") from None
    else:
        q = parse_joint_angles_deg(q_text, hand)
    ranges, caster = ray_cast_ranges(hand, shape, task, backend, q, object_xy, model, theta)
    q_deg = ", ".join(f"{v:.0f}" for v in np.degrees(q))
    turned = f" turned {np.degrees(theta):.1f} deg" if shape.oriented else ""
    title = (
        f"q = [{q_deg}] deg, object ({object_xy[0] / MM:.1f}, {object_xy[1] / MM:.1f}) mm"
        f"{turned}\nreadings: {caster}, {model.value} model"
    )
    overlap = overlapping_parts(hand, q, object_xy, shape, theta)
    if overlap:
        # Still drawn (seeing the clash is the point), but the readings of a beam that
        # starts inside the object are not physical, so say so where the person looks.
        typer.echo(f"warning: the object overlaps the {', '.join(overlap)}", err=True)
        title += f"\nobject overlaps the {', '.join(overlap)}"
    return Scene(q, object_xy, shape, ranges, goal_xy, title=title, object_theta=theta)


PDMS_CONTACT_DEPTH = 3e-3
RIGID_CONTACT_DEPTH = 0.5e-3


def overlapping_parts(
    hand: HandDescription,
    q: np.ndarray,
    object_xy: np.ndarray,
    shape: ObjectShape,
    theta: float = ALIGNED,
) -> list[str]:
    """Names of the hand's shapes that the object penetrates in pose ``q``.

    Pressing up to 3 mm into a fingertip's compliant PDMS is contact, not overlap (the preset
    grasp presses about 1 mm in); the links and the palm are rigid (0.5 mm).
    """
    caps = hand.capsules(q)
    xy = np.asarray(object_xy, dtype=float)
    a, e = caps.start, caps.end - caps.start
    gap = -shape.capsule_depth(a[:, 0], a[:, 1], e[:, 0], e[:, 1], caps.radius, xy[0], xy[1], theta)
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


def configured_object(name: str) -> ObjectShape:
    """The shape of config group ``object=<name>``, as ``proxexp run object=<name>`` builds it.

    Raises:
        typer.BadParameter: no such file in the group (the message lists those there are), or
            one that does not compose.
    """
    from hydra.errors import HydraException

    options = sorted(path.stem for path in (CONF_DIR / "object").glob("*.yaml"))
    if name not in options:
        raise typer.BadParameter(
            f"{name!r} is not an object config; choose from {', '.join(options)}",
            param_hint="--object-config",
        )
    try:
        cfg = compose_run_config([f"object={name}"])
    except HydraException as err:
        reason = str(err).splitlines()[0]
        raise typer.BadParameter(reason, param_hint="--object-config") from None
    return shape_from_config(object_config_of(cfg))


def _structured(node: DictConfig | None, schema: type, key: str, config_path: Path):
    """Build a config dataclass from the ``key`` node of a run's saved config."""
    if node is None:
        raise typer.BadParameter(f"{config_path} has no '{key}' section", param_hint="--run")
    try:
        return to_dataclass(node, schema)
    except OmegaConfBaseException as err:
        raise typer.BadParameter(
            f"{config_path}: '{key}' does not fit {schema.__name__}: {err}", param_hint="--run"
        ) from None


def logged_scene(run: Path, trial: int, step: int) -> tuple[Scene, HandDescription]:
    """The scene of mode (b): row ``step`` of a logged trial, drawn with the run's own config.

    The row is read as :func:`proxexp.trial.log.logged_step` reads it for Fig. 4 too: the hand
    at its exact joint angles, the true object, the latest particle snapshot.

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
    task: TaskConfig = _structured(
        task_node_of(cfg) if "task" in cfg else None, TaskConfig, "task", config_path
    )
    try:
        shape = shape_from_config(object_config_of(cfg))
    except (OmegaConfBaseException, KeyError) as err:
        raise typer.BadParameter(
            f"{config_path}: 'object' does not describe a shape: {err}", param_hint="--run"
        ) from None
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
    logged = _logged_step(steps, step, hand.n_sensors, _particles_of(trial_dir), steps_path)
    modality = OmegaConf.select(cfg, "modality.name", default="?")
    note = ""
    if logged.particles is not None:
        note = f"\nparticles: snapshot at t = {logged.particles_t:.2f} s"
    title = (
        f"{run.name}: trial {trial}, step {step}, t = {logged.t:.2f} s ({logged.phase}), "
        f"{modality}{note}"
    )
    scene = scene_of(logged, shape, goal_of(task), title)
    return scene, hand


def scene_of(logged: LoggedStep, shape: ObjectShape, goal_xy, title: str = "") -> Scene:
    """The picture of one logged step (``goal_xy`` the run's task's, ``shape`` its object)."""
    return Scene(
        logged.q,
        logged.object_xy,
        shape,
        logged.ranges,
        goal_xy,
        particles=logged.particles,
        estimate_xy=logged.estimate_xy,
        title=title,
        object_theta=logged.object_theta,
        estimate_theta=logged.estimate_theta,
        particles_theta=logged.particles_theta,
    )


def _logged_step(
    steps: pd.DataFrame,
    row: int,
    n_sensors: int,
    snapshots: ParticleSnapshots | None,
    steps_path: Path,
) -> LoggedStep:
    try:
        return logged_step(steps, row, n_sensors, snapshots)
    except ValueError as err:
        raise typer.BadParameter(f"{steps_path}, step {row}: {err}", param_hint="--step") from None


def _particles_of(trial_dir: Path) -> ParticleSnapshots | None:
    """The trial's particle snapshots; an unusable file is said and the picture drawn without."""
    path = trial_dir / "particles.npz"
    try:
        return read_particles(path)
    except ValueError as err:
        typer.echo(f"warning: {path}: {err}; drawn without particles", err=True)
        return None


# ------------------------------------------------------------------ --animate: a replay

FRAME_PERIOD_S = 0.2  # one frame per control tick at the paper's 5 Hz
PLAYBACK_SPEEDUP = 2.0  # a 60 s trial plays in 30 s
FRAME_DPI = 80  # keeps a 300-frame GIF to a few MB


def frame_rows(steps: pd.DataFrame, period: float = FRAME_PERIOD_S) -> list[int]:
    """Rows of ``steps`` one ``period`` apart in ``t_s``, the first and the last included."""
    t = steps["t_s"].to_numpy(dtype=float)
    marks = np.arange(t[0], t[-1] + 1e-9, period)
    rows = np.searchsorted(t, marks - 1e-9)
    rows = np.clip(rows, 0, len(t) - 1)
    return list(dict.fromkeys([*rows.tolist(), len(t) - 1]))


def _cloud_note(steps: pd.DataFrame, row: int) -> str:
    """The latest logged cloud shape at or before ``row``, as a line of the title."""
    if "cloud_along_mm" not in steps.columns:
        return ""
    logged = steps["cloud_along_mm"].iloc[: row + 1].dropna()
    if logged.empty:
        return ""
    k = logged.index[-1]
    split = steps.at[k, "cloud_split"] == 1
    return (
        f"\ncloud: across {steps.at[k, 'cloud_across_mm']:.1f} mm, "
        f"along {steps.at[k, 'cloud_along_mm']:.1f} mm, {'SPLIT' if split else 'one cluster'}"
    )


def animate_trial(run: Path, trial: int, out: Path, speedup: float = PLAYBACK_SPEEDUP) -> int:
    """Write ``out`` (.gif) replaying trial ``trial`` of run folder ``run``.

    Returns:
        The number of frames written.

    Raises:
        typer.BadParameter: as :func:`proxexp.viz.show.logged_scene` for a bad run or trial,
            or when ``out`` is not a .gif.
    """
    if out.suffix.lower() != ".gif":
        raise typer.BadParameter(f"{out} must end in .gif", param_hint="--animate")
    first, hand = logged_scene(run, trial, 0)  # validates the run, its config and the trial
    trial_dir = run / "trials" / f"trial_{trial:04d}"
    steps = pd.read_csv(trial_dir / "steps.csv")
    snapshots = _particles_of(trial_dir)
    rows = frame_rows(steps)
    path = np.array([[r.true_x_mm, r.true_y_mm] for r in steps.itertuples()], dtype=float) * MM
    limits = _fixed_limits(hand, steps, rows, first, path, trial_dir / "steps.csv")

    fig = Figure(figsize=(8.0, 6.0), dpi=FRAME_DPI, layout="constrained")
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    palette = gif_palette()
    modality = OmegaConf.select(OmegaConf.load(run / "config.yaml"), "modality.name", default="?")
    frames = []
    for row in rows:
        ax.clear()
        scene = _row_scene(steps, row, first, snapshots, trial_dir, hand.n_sensors)
        t = float(steps.at[row, "t_s"])
        title = (
            f"{run.name}: trial {trial}, {modality}, t = {t:.1f} s ({steps.at[row, 'phase']})"
            f"{_cloud_note(steps, row)}"
        )
        draw_scene_of(ax, hand, scene, title)
        # The same view in every frame, or the hand would jump as the fit follows it.
        ax.set_xlim(*limits[0])
        ax.set_ylim(*limits[1])
        trace = path[: row + 1] / MM
        ax.plot(trace[:, 0], trace[:, 1], color=topdown.TRUTH_COLOR, lw=0.8)
        canvas.draw()
        rgb = Image.fromarray(np.asarray(canvas.buffer_rgba())).convert("RGB")
        frames.append(rgb.quantize(palette=palette, dither=Image.Dither.NONE))
    out.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(
        out,
        save_all=True,
        append_images=frames[1:],
        duration=round(1000 * FRAME_PERIOD_S / speedup),
        loop=0,
    )
    return len(frames)


def gif_palette() -> Image.Image:
    """A fixed 256-colour palette: a grey ramp (text, edges) and every colour of the
    top-down drawing, each blended toward white (transparency) and toward black."""
    colours = [(v, v, v) for v in np.linspace(0.0, 1.0, 64)]
    for name in (
        "LINK_COLOR", "PALM_COLOR", "FINGERTIP_COLOR", "FINGERTIP_EDGE", "JOINT_COLOR",
        "SENSOR_COLOR", "BEAM_COLOR", "TRUTH_COLOR", "ESTIMATE_COLOR", "GOAL_COLOR",
        "PARTICLE_COLOR",
    ):  # fmt: skip
        base = np.array(to_rgb(getattr(topdown, name)))
        colours += [tuple(base + (1.0 - base) * f) for f in np.linspace(0.0, 0.9, 12)]
        colours += [tuple(base * f) for f in (0.4, 0.55, 0.7, 0.85)]
    table = np.rint(np.clip(colours, 0.0, 1.0) * 255).astype(np.uint8)
    palette = Image.new("P", (1, 1))
    palette.putpalette(table.ravel().tolist())
    return palette


def _row_scene(
    steps: pd.DataFrame,
    row: int,
    first: Scene,
    snapshots: ParticleSnapshots | None,
    trial_dir: Path,
    n_sensors: int,
) -> Scene:
    """The scene of one row: the logged pose and readings, the latest particle snapshot."""
    logged = _logged_step(steps, row, n_sensors, snapshots, trial_dir / "steps.csv")
    return scene_of(logged, first.shape, first.goal_xy)


def _fixed_limits(
    hand: HandDescription,
    steps: pd.DataFrame,
    rows: list[int],
    first: Scene,
    path: np.ndarray,
    steps_path: Path,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """One view (mm) holding the hand in every frame's pose, the object's path and the goal."""
    pts = []
    for r in rows:
        caps = hand.capsules(_logged_step(steps, r, hand.n_sensors, None, steps_path).q)
        pts += [caps.start - caps.radius[:, None], caps.end + caps.radius[:, None]]
        pts += [caps.start + caps.radius[:, None], caps.end - caps.radius[:, None]]
    finite = path[np.all(np.isfinite(path), axis=1)]
    # Whatever way the object turns on its path, it stays within its circumscribed circle.
    reach = max(first.shape.extent(theta).max() for theta in np.linspace(0.0, np.pi, 37))
    for centre in (finite, first.goal_xy):
        if centre is not None and np.size(centre):
            c = np.reshape(centre, (-1, 2))
            pts += [c - reach, c + reach]
    allp = np.concatenate([np.reshape(p, (-1, 2)) for p in pts]) / MM
    margin = 15.0
    lo, hi = allp.min(axis=0) - margin, allp.max(axis=0) + margin
    if not all(math.isfinite(v) for v in (*lo, *hi)):
        raise typer.BadParameter("the logged poses hold no finite positions", param_hint="--run")
    return (float(lo[0]), float(hi[0])), (float(lo[1]), float(hi[1]))
