"""Every refusal of :func:`proxexp.validation.validate`, with the message a user reads.

Each case composes the shipped config with one bad override, as ``proxexp run`` does, and
checks the key named and the whole message; the default config itself passes.
"""

from dataclasses import dataclass
from pathlib import Path

import pytest
from cli_fixtures import compose_config
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from proxexp import validation
from proxexp.cli import CONF_DIR
from proxexp.config import BackendConfig, Reading
from proxexp.validation import ConfigError, validate

THREE_LENGTHS = "must be three positive lengths (one per link)"
WEIGHTS = "w_hit and w_rand must be >= 0 and not both 0"
NOT_FIT = "the object does not fit the hand at {}: no pose within the joint limits lets the"

REFUSALS = [
    # (overrides, key named, the message after "key: ")
    (["trials=0"], "trials", "must be a whole number >= 1, got 0"),
    (["seed=-1"], "seed", "must be a whole number >= 0, got -1"),
    (["first_trial=-2"], "first_trial", "must be a whole number >= 0, got -2"),
    (["hand.link_lengths_mm=[60,30]"], "hand.link_lengths_mm", THREE_LENGTHS),
    (["hand.link_lengths_mm=[60,0,30]"], "hand.link_lengths_mm", THREE_LENGTHS),
    (["object.radius_mm=0"], "object.radius_mm", "must be > 0, got 0.0"),
    (["object.height_mm=0"], "object.height_mm", "must be > 0, got 0.0"),
    (["object=box", "object.depth_mm=-5"], "object.depth_mm", "must be > 0, got -5.0"),
    (["task.object_mass_kg=0"], "task.object_mass_kg", "must be > 0"),
    (["task.start_mm=[-45]"], "task.start_mm", "must be [x, y] in mm"),
    (
        ["task.goal_mm=[45,45,0]"],
        "task.goal_mm",
        "must be [x, y] in mm, or null for the start mirrored across the hand",
    ),
    (["task.timeout_s=0"], "task.timeout_s", "must be > 0"),
    (["task.success_tol_mm=0"], "task.success_tol_mm", "must be > 0"),
    (["task.support_friction=-0.1"], "task.support_friction", "must be >= 0"),
    (["task.placement_sigma_mm=-1"], "task.placement_sigma_mm", "must be >= 0"),
    (
        ["modality=tactile", "modality.truncate_mm=0"],
        "modality.truncate_mm",
        "must be > 0 mm, or null for no truncation",
    ),
    (["filter.particles=0"], "filter.particles", "must be >= 1, got 0"),
    (["filter.sigma_mm=0"], "filter.sigma_mm", "must be > 0"),
    (["filter.w_hit=-0.5"], "filter.w_hit", WEIGHTS),
    (["filter.w_rand=-0.5"], "filter.w_hit", WEIGHTS),
    (["filter.w_hit=0", "filter.w_rand=0"], "filter.w_hit", WEIGHTS),
    (["filter.resample_ess_fraction=0"], "filter.resample_ess_fraction", "must be in (0, 1]"),
    (["filter.resample_ess_fraction=1.5"], "filter.resample_ess_fraction", "must be in (0, 1]"),
    (["controller.rate_hz=0"], "controller.rate_hz", "must be > 0"),
    (["controller=scripted", "controller.rate_hz=-5"], "controller.rate_hz", "must be > 0"),
    (
        ["controller.rollouts=100"],
        "controller.rollouts",
        "must be a positive multiple of 9 (rollouts per braking configuration x the 9 "
        "configurations searched), got 100",
    ),
    (
        ["controller.rollouts=0"],
        "controller.rollouts",
        "must be a positive multiple of 9 (rollouts per braking configuration x the 9 "
        "configurations searched), got 0",
    ),
    (["controller.horizon=0"], "controller.horizon", "must be >= 1"),
    (["controller.lambda_=0"], "controller.lambda_", "must be > 0"),
    (
        ["controller.goal_height_weight=-1"],
        "controller.goal_height_weight",
        "must be >= 0 (1: the paper's Euclidean goal distance), got -1.0",
    ),
    (
        ["controller.brake_configs=[0,2,6,8]", "controller.rollouts=297"],
        "controller.rollouts",
        "must be a positive multiple of 4 (rollouts per braking configuration x the 4 "
        "configurations searched), got 297",
    ),
    (
        ["controller.brake_configs=[0,9]"],
        "controller.brake_configs",
        "braking configurations [0, 9]: indices must be 0-8"
        " (index 3 * left free joint + right free joint, or null for all nine)",
    ),
    (
        ["controller.brake_configs=[2,2]"],
        "controller.brake_configs",
        "braking configurations [2, 2]: give distinct indices"
        " (index 3 * left free joint + right free joint, or null for all nine)",
    ),
    (
        ["controller.brake_configs=[]"],
        "controller.brake_configs",
        "braking configurations []: give at least one index"
        " (index 3 * left free joint + right free joint, or null for all nine)",
    ),
    (["controller.switch_threshold=1"], "controller.switch_threshold", "must be in [0, 1)"),
    (["controller.switch_threshold=-0.1"], "controller.switch_threshold", "must be in [0, 1)"),
    (["backend.timestep_s=0"], "backend.timestep_s", "must be > 0"),
    (["hand.tof.cone_rays=0"], "hand.tof.cone_rays", "must be >= 1"),
    (["hand.tof.cone_half_angle_deg=-1"], "hand.tof.cone_half_angle_deg", "must be >= 0"),
    (["backend.tof.sigma_mm=-1"], "backend.tof.sigma_mm", "must be >= 0"),
    (["backend.tof.offset_sigma_mm=-1"], "backend.tof.offset_sigma_mm", "must be >= 0"),
    (["backend.fiducial.sigma_mm=-1"], "backend.fiducial.sigma_mm", "must be >= 0"),
    (["backend.fiducial.latency_s=-0.01"], "backend.fiducial.latency_s", "must be >= 0"),
    (
        ["backend=real", "hand=lab", "backend.fiducial.latency_s=-0.01"],
        "backend.fiducial.latency_s",
        "must be >= 0",
    ),
    (
        ["backend=real", "hand=lab", "backend.fiducial.sigma_mm=0"],
        "backend.fiducial.sigma_mm",
        "must be > 0",
    ),
    (["backend.tof.outlier_prob=1.5"], "backend.tof.outlier_prob", "must be in [0, 1]"),
    (["backend.tof.outlier_prob=-0.1"], "backend.tof.outlier_prob", "must be in [0, 1]"),
    (["backend.tof.dropout_prob=2"], "backend.tof.dropout_prob", "must be in [0, 1]"),
]


def refusal_of(overrides: list[str]) -> ConfigError:
    cfg = compose_config(*overrides)
    with pytest.raises(ConfigError) as caught:
        validate(cfg)
    return caught.value


@pytest.mark.parametrize(
    ("overrides", "key", "message"), REFUSALS, ids=[" ".join(o) for o, _, _ in REFUSALS]
)
def test_refusal_names_the_key_and_what_is_allowed(overrides, key, message):
    err = refusal_of(overrides)
    assert err.key == key
    assert str(err) == f"{key}: {message}"


@pytest.mark.parametrize(
    ("overrides", "key", "where"),
    [
        # Too small for hand=pinning: at the paper's start no fingertip pose touches it without
        # a link inside it.
        (["hand=pinning", "object.radius_mm=30"], "object.radius_mm", "task.start_mm"),
        # Too large for its fingers to reach round it.
        (["hand=pinning", "object.radius_mm=50"], "object.radius_mm", "task.start_mm"),
        # A goal the fingertips cannot reach, from a start they can.
        (["task.goal_mm=[0,200]"], "task.goal_mm", "task.goal_mm"),
        # A box too deep for hand=pinning's fingertips to reach its top corners: both sizes named.
        (
            ["hand=pinning", "object=box", "object.depth_mm=80"],
            "object.width_mm, object.depth_mm",
            "task.start_mm",
        ),
    ],
)
def test_an_object_that_does_not_fit_the_hand_is_refused_naming_the_pose(overrides, key, where):
    err = refusal_of(overrides)
    assert err.key == key
    assert str(err).startswith(f"{key}: {NOT_FIT.format(where)}")


def searched_poses(monkeypatch) -> list[tuple[list[float], str]]:
    """Every grasp validate searches, as ([x, y] mm, the object's shape's class name), while
    the search itself runs as always."""
    searched = []
    search = validation.contact_pose

    def recorded(hand, xy, shape, *args, **kwargs):
        searched.append(([round(float(v) * 1e3, 3) for v in xy], type(shape).__name__))
        return search(hand, xy, shape, *args, **kwargs)

    monkeypatch.setattr(validation, "contact_pose", recorded)
    return searched


@pytest.mark.parametrize(
    ("overrides", "shape"),
    [
        ([], "Cylinder"),
        (["object=box"], "Box"),
        (["hand=opposed"], "Cylinder"),
        (["object=box", "hand=opposed"], "Box"),
    ],
)
def test_the_shipped_defaults_pass_with_a_grasp_at_start_goal_and_half_way(
    monkeypatch, overrides, shape
):
    searched = searched_poses(monkeypatch)
    cfg = compose_config(*overrides)
    validate(cfg)
    start = [float(v) for v in cfg.task.start_mm]
    goal = [-start[0], start[1]] if cfg.task.goal_mm is None else list(cfg.task.goal_mm)
    middle = [(s + g) / 2 for s, g in zip(start, goal, strict=True)]
    assert searched == [(start, shape), (goal, shape), (middle, shape)]


# ---------------------------------------------------------------- what a modality needs
@dataclass
class ToFOnlyBackendConfig(BackendConfig):
    """A backend with fingertip ranges and no tracker (say, a hand on a bench, no camera)."""

    name: str = "tof_only"

    def readings(self) -> frozenset[Reading]:
        return frozenset({Reading.tof})


@dataclass
class TrackerOnlyBackendConfig(BackendConfig):
    """A backend with a tracker and no ToF (say, a hand whose fingertip boards are off)."""

    name: str = "tracker_only"

    def readings(self) -> frozenset[Reading]:
        return frozenset({Reading.tracker})


@pytest.fixture()
def no_checks(monkeypatch):
    """The two backends above pass their own (empty) feasibility checks."""
    for schema in (ToFOnlyBackendConfig, TrackerOnlyBackendConfig):
        monkeypatch.setitem(validation.BACKEND_CHECKS, schema, lambda backend, hand: None)


def composed(*overrides: str, backend: type[BackendConfig] | None = None):
    """The shipped config with ``overrides``; ``backend`` swaps in another backend schema."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name="config", overrides=list(overrides))
    if backend is not None:
        cfg.backend = OmegaConf.structured(backend)
    return cfg


def refused(cfg) -> ConfigError:
    with pytest.raises(ConfigError) as caught:
        validate(cfg)
    return caught.value


@pytest.mark.parametrize("backend", ["sim", "real"])
@pytest.mark.parametrize("modality", ["proximity", "tactile", "fiducial"])
def test_every_modality_runs_on_both_shipped_backends(monkeypatch, backend, modality):
    checked = []
    for schema, check in list(validation.BACKEND_CHECKS.items()):

        def recorded(config, hand, check=check):
            checked.append(config.name)
            return check(config, hand)

        monkeypatch.setitem(validation.BACKEND_CHECKS, schema, recorded)
    hand = ["hand=lab"] if backend == "real" else []  # the real backend drives the lab's hand
    cfg = composed(f"backend={backend}", f"modality={modality}", *hand)
    validate(cfg)
    # Passing means the backend delivers what the modality reads and its own checks ran.
    needs = validation.ESTIMATOR_NEEDS[validation.Estimator(cfg.modality.estimator)]
    assert needs <= OmegaConf.to_object(cfg.backend).readings()
    assert checked == [backend]


def test_a_backend_without_a_tracker_refuses_the_fiducial_modality(no_checks):
    err = refused(composed("modality=fiducial", backend=ToFOnlyBackendConfig))
    assert err.key == "modality"
    assert str(err) == (
        "modality: modality=fiducial needs tracker readings; backend=tof_only delivers tof "
        "(missing: tracker)"
    )
    for modality in ("proximity", "tactile"):
        validate(composed(f"modality={modality}", backend=ToFOnlyBackendConfig))


@pytest.mark.parametrize("modality", ["proximity", "tactile"])
def test_a_backend_without_tof_refuses_the_filters_modalities(no_checks, modality):
    err = refused(composed(f"modality={modality}", backend=TrackerOnlyBackendConfig))
    assert err.key == "modality"
    assert str(err) == (
        f"modality: modality={modality} needs tof readings; backend=tracker_only delivers "
        "tracker (missing: tof)"
    )
    validate(composed("modality=fiducial", backend=TrackerOnlyBackendConfig))


def test_a_cone_too_fine_for_pybullets_ray_batch_is_refused_on_sim_only():
    err = refused(composed("hand.tof.cone_rays=5000"))
    assert str(err) == (
        "hand.tof.cone_rays: 5000 rays per beam make 20000 rays per PyBullet rayTestBatch call "
        "on backend=sim, which returns nothing above 16383"
    )
    # The real hand casts no rays in PyBullet: the filter's own caster takes any fan.
    validate(composed("backend=real", "hand=lab", "hand.tof.cone_rays=5000"))


def test_a_backend_without_its_own_checks_is_refused_not_waved_through():
    err = refused(composed(backend=ToFOnlyBackendConfig))
    assert str(err) == "backend: backend=tof_only (ToFOnlyBackendConfig) has no feasibility checks"


def test_a_backend_not_built_on_a_backend_schema_is_refused():
    # An untyped copy, as a run folder's config.yaml reloads: its backend says nothing of
    # what it delivers.
    cfg = OmegaConf.create(OmegaConf.to_container(composed()))
    with pytest.raises(ConfigError, match="backend: must be a backend config built on"):
        validate(cfg)


def test_every_shipped_controller_has_its_checks():
    shipped = {
        OmegaConf.load(path).name for path in sorted((Path(CONF_DIR) / "controller").glob("*.yaml"))
    }
    assert shipped == set(validation.CONTROLLER_CHECKS)


def test_a_controller_without_checks_is_refused_naming_it(monkeypatch):
    monkeypatch.delitem(validation.CONTROLLER_CHECKS, "scripted")
    err = refused(composed("controller=scripted"))
    assert err.key == "controller"
    assert "controller=scripted has no feasibility checks" in str(err)
