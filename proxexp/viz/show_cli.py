"""``proxexp show``'s command line; the drawing is :mod:`proxexp.viz.show`'s, imported when
the command runs (matplotlib takes half a second to import, which every other command and
every sweep worker would pay)."""

from __future__ import annotations

from pathlib import Path

import typer

from proxexp.config import ToFModel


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
    object_config: str | None = typer.Option(
        None,
        "--object-config",
        help="For a pose: the object config group to draw (a file of proxexp/conf/object, "
        "e.g. 'box', as 'proxexp run object=box'). Default: the paper's cylinder.",
    ),
    theta_deg: float | None = typer.Option(
        None,
        "--theta",
        help="For a pose of an object whose orientation matters (--object-config box): "
        "its orientation in degrees, counter-clockwise. Default: 0, the task's.",
    ),
    tof_model: ToFModel = typer.Option(
        ToFModel.line,
        "--tof-model",
        help="Beam model of the ray cast for a pose: 'line' (drawn exactly) or 'cone'.",
    ),
    out: Path = typer.Option(Path("show.png"), "--out", help="Image to write (.png or .pdf)."),
    animate: Path | None = typer.Option(
        None,
        "--animate",
        help="With --run: write a GIF replaying the whole trial (hand, beams, object, "
        "particle cloud) instead of one step.",
    ),
) -> None:
    """Draw the hand, its ToF beams, the object and the goal from above, into an image."""
    from proxexp.config import HandConfig, SimBackendConfig, TaskConfig
    from proxexp.hand import HandDescription
    from proxexp.objects import CylinderConfig, shape_from_config
    from proxexp.viz import show

    if animate is not None:
        if run is None:
            raise typer.BadParameter(
                "needs --run (a logged trial to replay)", param_hint="--animate"
            )
        frames = show.animate_trial(run, trial, animate)
        typer.echo(f"wrote {animate} ({frames} frames)")
        return
    if out.suffix.lower() not in show.OUT_SUFFIXES:
        raise typer.BadParameter(
            f"{out} must end in {' or '.join(show.OUT_SUFFIXES)}", param_hint="--out"
        )
    if run is not None:
        typed = [
            name
            for name, v in (
                ("--q", q),
                ("--object", object_mm),
                ("--goal", goal_mm),
                ("--object-config", object_config),
                ("--theta", theta_deg),
            )
            if v is not None
        ]
        if typed:
            raise typer.BadParameter(
                f"{', '.join(typed)} cannot be combined with --run (the log gives the pose, "
                "the run's config the object)",
                param_hint="--run",
            )
        scene, hand = show.logged_scene(run, trial, step)
    else:
        hand_cfg, task, backend = HandConfig(), TaskConfig(), SimBackendConfig()
        if object_config is None:
            shape = shape_from_config(CylinderConfig())
        else:
            shape = show.configured_object(object_config)
        if theta_deg is not None and not shape.oriented:
            raise typer.BadParameter(
                f"{shape.describe()} looks the same at every orientation; --theta is for an "
                "object whose orientation matters (--object-config box)",
                param_hint="--theta",
            )
        scene = show.pose_scene(
            q, object_mm, goal_mm, hand_cfg, shape, task, backend, tof_model, theta_deg or 0.0
        )
        hand = HandDescription.from_config(hand_cfg)
    show.render(scene, hand, out)
    typer.echo(f"wrote {out}")
