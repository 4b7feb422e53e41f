"""The configuration reference: every schema field by config group, with its default and comment.

Rendered into a Markdown block by ``proxexp report`` (block kind ``config``), so the page
cannot drift from :mod:`proxexp.config`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from proxexp.publish.schema_fields import SchemaField, schema_fields


@dataclass(frozen=True)
class Section:
    """One table of the page: a group's option (or the run itself) and its schemas.

    Attributes:
        title: the heading.
        intro: one line under the heading.
        schemas: ``(key prefix, schema)`` pairs, or ``(key prefix, schema, label)`` for a
            table of one option (``object=box``); a nested dataclass field is listed under its
            own prefix (``hand.tof.``), not as a row of its own.
    """

    title: str
    intro: str
    schemas: tuple[tuple, ...]


def sections() -> list[Section]:
    """The page's sections, in the order of a run's defaults list."""
    from proxexp import config as c
    from proxexp.objects import OBJECT_OPTIONS, ObjectConfig

    objects = tuple(
        ("object.", option.schema, f"object={name}") for name, option in OBJECT_OPTIONS.items()
    )
    return [
        Section(
            "The run", "Top-level keys (`proxexp run trials=30 seed=10`).", (("", c.ProxexpConfig),)
        ),
        Section(
            "hand",
            "`hand=opposed` (default), `pinning`, `lab`: `proxexp/conf/hand/`. The schema's "
            "defaults are hand=pinning's; `proxexp/conf/hand/opposed.yaml` sets its own geometry "
            "and motor speed.",
            (("hand.", c.HandConfig), ("hand.tof.", c.ToFBeamConfig)),
        ),
        Section(
            "backend=sim",
            "The PyBullet world (default): `proxexp/conf/backend/sim.yaml`.",
            (
                ("backend.", c.SimBackendConfig),
                ("backend.tof.", c.ToFNoiseConfig),
                ("backend.fiducial.", c.FiducialConfig),
            ),
        ),
        Section(
            "backend=real",
            "The physical hand over its Dynamixel bus: `proxexp/conf/backend/real.yaml`.",
            (
                ("backend.", c.RealBackendConfig),
                ("backend.ids.", c.BusIdsConfig),
                ("backend.calibration.", c.BusCalibrationConfig),
                ("backend.fiducial.", c.TrackerStreamConfig),
            ),
        ),
        Section(
            "task", "`task=paper`: `proxexp/conf/task/paper.yaml`.", (("task.", c.TaskConfig),)
        ),
        Section(
            "draws",
            "What each trial draws from its own seed, in the simulation only: nothing by default; "
            "`+experiment=robustness` draws every one (`proxexp/trial/draws.py`; decision 0021).",
            (("draws.", c.DrawsConfig),),
        ),
        Section(
            "object",
            "`object=cylinder` (default), `box`: `proxexp/conf/object/`.",
            (("object.", ObjectConfig), *objects),
        ),
        Section(
            "modality",
            "`modality=proximity` (default), `tactile`, `fiducial`: `proxexp/conf/modality/`.",
            (("modality.", c.ModalityConfig),),
        ),
        Section(
            "filter", "`filter=pf`: `proxexp/conf/filter/pf.yaml`.", (("filter.", c.FilterConfig),)
        ),
        Section(
            "dynamics",
            "`dynamics=quasistatic` (default): `proxexp/conf/dynamics/quasistatic.yaml`; "
            "`opposed_cylinder_fitted` and `opposed_box_fitted`, beliefs `proxexp calibrate` "
            "fitted to hand=opposed's logged trials of each object (decision 0025), and what "
            "calibrate writes.",
            (("dynamics.", c.DynamicsConfig),),
        ),
        Section(
            "controller=mppi",
            "Hybrid MPPI (default): `proxexp/conf/controller/mppi.yaml`.",
            (("controller.", c.MPPIConfig), ("controller.regrasp.", c.RegraspConfig)),
        ),
        Section(
            "controller=gait",
            "The box's contact-mode gait: `proxexp/conf/controller/gait.yaml`.",
            (
                ("controller.", c.GaitConfig),
                ("controller.modes.NAME.", c.GaitMode),
                ("controller.phases[i].", c.GaitPhase),
                ("controller.phases[i].steps[j].", c.GaitStep),
            ),
        ),
        Section(
            "controller=scripted",
            "A fixed script: `proxexp/conf/controller/scripted.yaml`.",
            (("controller.", c.ScriptedConfig), ("controller.steps[i].", c.ScriptedStep)),
        ),
    ]


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _rows(prefix: str, schema: type) -> list[tuple[str, SchemaField]]:
    rows = []
    for f in schema_fields(schema):
        nested = dataclasses.is_dataclass(schema) and f.default == "(below)"
        if f.name == "defaults" or nested:
            continue
        rows.append((f"{prefix}{f.name}", f))
    return rows


def _group_defaults() -> dict[str, str]:
    from proxexp.config import ProxexpConfig

    picked = {}
    for entry in ProxexpConfig().defaults:
        if isinstance(entry, dict):
            picked.update({k: str(v) for k, v in entry.items()})
    return picked


def reference_markdown() -> str:
    """The reference's tables, one per section, each row a key, its default and its comment."""
    groups = _group_defaults()
    lines = [
        "Every key of every config schema (`proxexp/config.py`, and the object shapes' schemas "
        "in `proxexp/objects/`), with the schema's default. An option file may set another "
        "default: `proxexp run --cfg job` prints what a run composes. Units are in the names "
        "(`_mm`, `_deg`, `_s`, `_hz`); *paper* marks the paper's values, *ours* values the "
        "paper does not give, and a number the decision record that chose it.",
        "",
    ]
    for section in sections():
        lines += [f"## {section.title}", "", section.intro, ""]
        for prefix, schema, *label in section.schemas:
            rows = _rows(prefix, schema)
            if label:
                lines += [f"`{label[0]}`:", ""]
            lines += ["| key | default | meaning |", "|---|---|---|"]
            for key, f in rows:
                default = groups.get(f.name, f.default) if prefix == "" else f.default
                lines.append(f"| `{key}` | `{_cell(default)}` | {_cell(f.doc)} |")
            lines.append("")
    return "\n".join(lines).rstrip() + "\n"
