"""A third shape touches the objects package and one option file, nothing else.

A square prism is registered here as a shape's module registers itself (its class, its
schema, ``@object_shape`` on its builder) and given its ``object/square.yaml`` in a search
path of its own: ``proxexp run`` then composes it, validates it by its own size key, builds
it and reads it back from a run folder, with no edit to :mod:`proxexp.config` or the CLI.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest
from cli_fixtures import compose_config
from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from proxexp.cli import BadOverride, precheck
from proxexp.config import object_config_of, register_configs
from proxexp.objects import OBJECT_OPTIONS, Box, ObjectConfig, object_shape, shape_from_config
from proxexp.validation import ConfigError, validate

MM = 1e-3


@dataclass(frozen=True)
class Square(Box):
    """A square prism: the box's geometry (tested in test_objects.py), a name of its own."""

    def describe(self) -> str:
        return f"a square prism of side {self.width * 1e3:.1f} mm"


@dataclass
class SquareConfig(ObjectConfig):
    """An upright square prism."""

    name: str = "square"
    # hand=opposed grasps 64-70 mm squares at the paper's start and goal; hand=pinning none.
    side_mm: float = 66.0
    size_keys: ClassVar[tuple[str, ...]] = ("side_mm",)


def build_square(cfg: SquareConfig) -> Square:
    side = cfg.side_mm * MM
    return Square(width=side, depth=side, height=cfg.height_mm * MM)


OPTION_FILE = """\
defaults:
  - square_schema
  - _self_
name: square
"""


@pytest.fixture
def square_search_path(tmp_path):
    """Registers the square for one test; the Hydra override that finds its option file."""
    object_shape(SquareConfig)(build_square)
    register_configs()  # as the CLI does on import, now with the square among the options
    (tmp_path / "object").mkdir()
    (tmp_path / "object" / "square.yaml").write_text(OPTION_FILE)
    yield f"hydra.searchpath=[file://{tmp_path}]"
    del OBJECT_OPTIONS["square"]
    del ConfigStore.instance().repo["object"]["square_schema.yaml"]


def test_a_registered_shape_with_its_option_file_runs_composes_and_builds(square_search_path):
    overrides = ["object=square", "hand=opposed", square_search_path]
    precheck([*overrides, "object.side_mm=68"], None)
    shape = shape_from_config(object_config_of(compose_config(*overrides)))
    assert shape == Square(width=0.066, depth=0.066, height=0.14)
    assert shape.describe() == "a square prism of side 66.0 mm"
    assert shape.symmetry == pytest.approx(np.pi / 2)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["object.side_mm=-5"], "object.side_mm: must be > 0, got -5.0"),
        (["hand=opposed", "object.side_mm=80"], "object.side_mm: the object does not fit"),
    ],
)
def test_a_registered_shapes_size_is_refused_by_its_own_key(square_search_path, overrides, message):
    with pytest.raises(ConfigError) as caught:
        validate(compose_config("object=square", *overrides, square_search_path))
    assert str(caught.value).startswith(message)


def test_a_key_the_registered_shape_lacks_is_refused(square_search_path):
    with pytest.raises(BadOverride, match="sides_mm"):
        precheck(["object=square", "object.sides_mm=5", square_search_path], None)


def test_a_run_folder_of_a_registered_shape_reads_back_as_its_schema(square_search_path):
    saved = OmegaConf.create({"task": {"name": "paper"}, "object": {"name": "square"}})
    assert object_config_of(saved) == SquareConfig()


def test_the_moved_radius_key_is_refused_naming_every_option(square_search_path):
    with pytest.raises(BadOverride) as caught:
        precheck(["task.object_radius_mm=30"], None)
    assert str(caught.value) == (
        "task.object_radius_mm moved to object.radius_mm (the object group: object=cylinder "
        "or object=box or object=square); write object.radius_mm=30"
    )


def test_an_option_registered_twice_is_refused():
    with pytest.raises(ValueError, match="'box' is registered twice"):
        object_shape(type("AnotherBoxConfig", (ObjectConfig,), {"name": "box"}))
