"""Structured configs: one dataclass per config group, registered in Hydra's ConfigStore.

Configs speak the paper's units (mm, degrees) where the paper does; every field carrying a
unit says so in its name, and code converts to SI exactly once, where it builds the thing the
config describes (for example :class:`proxexp.hand.HandDescription`).

The YAML files under ``proxexp/conf`` pick these schemas as their defaults, so a bad override
(``trials=abc``, ``modality=fiducal``, an unknown key) is rejected by Hydra and OmegaConf
before any trial starts; :func:`validate` adds the checks a type cannot express.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np
from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from proxexp.objects import OBJECT_OPTIONS, ObjectConfig

# The config groups, shipped inside the package (found installed editable or not).
CONF_DIR = Path(__file__).resolve().parent / "conf"


def to_dataclass(node: Any, schema: type) -> Any:
    """A config node (a run's group, or one read back from its ``config.yaml``) as its
    schema's dataclass instance: keys it lacks take the schema's defaults, enums and nested
    types are restored, and a key or value the schema refuses raises OmegaConf's error."""
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema), node))


def with_dotlist(value: Any, dotlist: list[str]) -> Any:
    """The dataclass ``value`` with each ``KEY=VALUE`` of ``dotlist`` set, checked by its
    schema as an override is (an unknown key or a wrong type raises OmegaConf's error)."""
    merged = OmegaConf.merge(OmegaConf.structured(value), OmegaConf.from_dotlist(dotlist))
    return to_dataclass(merged, type(value))


class ToFModel(str, Enum):
    """How a ToF module's detection zone is ray cast."""

    line = "line"  # one ray along the sensor's normal
    cone = "cone"  # a fan of rays in the hand's plane, nearest return wins


class Estimator(str, Enum):
    """Where the controller's object position comes from."""

    particle_filter = "particle_filter"
    fiducial = "fiducial"


class ContactSolve(str, Enum):
    """How the dynamics model resolves the fingertips' contacts with the object."""

    sequential = "sequential"  # the fingers move against a still object, then it is pushed out
    joint = "joint"  # fingers and object together, with the fingertips' Coulomb friction


class Reading(str, Enum):
    """A kind of measurement a backend can deliver to the estimators."""

    tof = "tof"  # the fingertips' ToF ranges (Observation.ranges)
    tracker = "tracker"  # the external tracker's object pose (Observation.fiducial_xy)


# What each estimator reads: a modality can run only on a backend that delivers all of it.
ESTIMATOR_NEEDS: dict[Estimator, frozenset[Reading]] = {
    Estimator.particle_filter: frozenset({Reading.tof}),
    Estimator.fiducial: frozenset({Reading.tracker}),
}


@dataclass
class ToFBeamConfig:
    """The shape of a ToF module's detection zone: a property of the sensor, not of a backend.

    The sim world casts these rays and the filter's expected readings cast the same fan,
    whichever backend produced the readings (design §1).
    """

    model: ToFModel = ToFModel.cone  # the zone ray cast as a cone of rays, or one line (design §1)
    # Ours (the paper gives no angle, only that the zone is a thin cone); what the cone
    # against the paper's line does to the filter's error: decision 0003.
    cone_half_angle_deg: float = 3.0
    cone_rays: int = 5  # rays in the cone's fan, edges included (ours)


@dataclass
class HandConfig:
    """Geometry and actuation of the two-fingered hand (design §1).

    The hand lies in the horizontal x-y plane: x runs across the hand (left negative), y runs
    from the palm along the fingers. Finger 0 is the left finger, finger 1 the right one; each
    points along +y at zero joint angles and flexes toward the midline.
    """

    name: str = "pinning"  # the option's name: pinning, opposed or lab
    # A design that exists in simulation only (hand=opposed): backend=real refuses it, so the
    # physical hand is never driven with another hand's geometry (pass hand=lab).
    simulated_only: bool = False
    # Geometry (ours; chosen so the paper's task is feasible, see tests/test_hand.py).
    base_half_spacing_mm: float = 100.0  # half the distance between the finger bases
    # Joint axis to joint axis, proximal first; the last to the fingertip arc's centre (ours).
    link_lengths_mm: list[float] = field(default_factory=lambda: [60.0, 30.0, 30.0])
    link_radius_mm: float = 8.0  # the links' capsules: half their width in the plane (ours)
    # Each finger's mounting angle on the palm [left, right]: the first link's heading at zero
    # joint angles, turned this far from +y toward the midline (negative: splayed outward).
    # The joints keep the paper's 0-90 deg; the mount decides where that range points.
    finger_mount_deg: list[float] = field(default_factory=lambda: [0.0, 0.0])
    # Joint-zero offsets [j0, j1, j2], the same on both fingers: the bend of each joint at
    # its zero (encoder) angle, toward flexion, so a joint's 0-90 deg range spans offset to
    # offset + 90 deg of bend (a finger built pre-curled).
    joint_zero_offsets_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    palm_thickness_mm: float = 20.0  # the palm's depth along y (ours)
    # The palm's surface (its depth), this far along y from the line of the finger bases
    # (negative: below it). For hand=pinning, 5 mm rests the paper's object (radius 40 mm,
    # start and goal 45 mm above the bases) on the palm exactly at the start's and the
    # goal's height, so no grasp presses it below the goal (decision 0001). hand=opposed
    # holds the object off its deeper palm instead.
    palm_surface_mm: float = 5.0
    hand_height_mm: float = 40.0  # height of the hand's plane above the support
    # Fingertip sensors (paper): 4 modules on a 15 mm arc at 25 deg, PDMS 15 mm beyond them.
    sensors_per_finger: int = 4  # ToF modules per fingertip
    sensor_arc_radius_mm: float = 15.0  # arc centre to each module's window (paper)
    sensor_spacing_deg: float = 25.0  # between neighbouring modules on the arc (paper)
    pdms_thickness_mm: float = 15.0  # sensor window to the PDMS contact surface (paper)
    # Angle of the sensor array's centre normal from the distal link's axis, toward flexion.
    sensor_center_angle_deg: float = 60.0
    tof_max_range_mm: float = 255.0  # the reading meaning nothing in range (paper, VL6180X)
    tof_min_range_mm: float = 10.0  # the shortest range a module reports (paper)
    tof_rate_hz: float = 30.0  # each module's sample rate (paper)
    # Joints and encoders (paper: 0-90 deg, AEAT-8800 at 30 Hz).
    joint_min_deg: float = 0.0  # every joint's extension limit
    joint_max_deg: float = 90.0  # every joint's flexion limit; joint_min_deg the other (paper)
    encoder_rate_hz: float = 30.0  # the AEAT-8800 encoders' sample rate (paper)
    encoder_bits: int = 12  # the encoders' resolution: 4096 counts per turn
    # Actuation (ours): tendon through all three joints of a finger, springs extend them.
    motor_pulley_radius_mm: float = 10.0  # the tendon's drum on the motor
    # The motors' profile velocity, below the XM430-W350's no-load 4.8 rad/s: at full speed
    # the released tendon snaps the object across the hand faster than a 30 Hz filter can
    # follow (decision 0002).
    motor_max_speed_rad_s: float = 1.0
    motor_min_rad: float = 0.0  # the motor's target range, from the tendon's slack end (ours)
    motor_max_rad: float = 6.0  # ...to the fully flexed finger's (ours)
    # The tendon's lever at each joint, proximal first (ours).
    tendon_moment_arms_mm: list[float] = field(default_factory=lambda: [10.0, 8.0, 6.0])
    tendon_stiffness_n_per_m: float = 3000.0  # the tendon's stretch under tension (ours)
    # The extension springs' stiffness at each joint, proximal first (ours).
    spring_stiffness_nm_per_rad: list[float] = field(default_factory=lambda: [0.10, 0.08, 0.06])
    spring_preload_nm: float = 0.01  # each spring's torque at the joint's zero (ours)
    joint_damping_nms_per_rad: float = 0.05  # viscous damping of every joint (ours)
    brake_holding_torque_nm: float = 0.5  # the most an engaged brake holds (ours; design §1)
    # Compliant PDMS contact and friction of the fingertips.
    fingertip_contact_stiffness_n_per_m: float = 3000.0  # the PDMS contact's stiffness
    fingertip_contact_damping_ns_per_m: float = 30.0  # the PDMS contact's damping (ours)
    fingertip_friction: float = 0.8  # Coulomb coefficient of PDMS on the object (ours)
    # --- The ToF modules' beam shape (hand.tof.*), read by the sim's ray casts and the
    # filter's expected readings alike.
    tof: ToFBeamConfig = field(default_factory=ToFBeamConfig)


@dataclass
class ToFNoiseConfig:
    """Noise of the simulated VL6180X modules (the beam's shape is the hand's: hand.tof)."""

    sigma_mm: float = 1.5  # Gaussian noise of each reading (ours; the VL6180X's datasheet)
    # Each module's ranging offset, drawn once per trial (part-to-part and cover-glass
    # variation of the VL6180X behind its PDMS; ours). Readings repeat it every sample.
    offset_sigma_mm: float = 0.0
    outlier_prob: float = 0.01  # a reading replaced by a uniform draw in [min, max]
    dropout_prob: float = 0.01  # a reading lost: reported as max range


@dataclass
class TrackerConfig:
    """What the fiducial modality needs of a tracker, the same on every backend."""

    # Its measurement noise: the sim's tracker draws it, the fiducial Kalman filter assumes it.
    sigma_mm: float = 0.5
    # How late a reading arrives after the pose it measured [s]: the sim's tracker holds each
    # sample this long; the fiducial Kalman filter predicts its estimate this far ahead when
    # the modality's kf_compensate_latency is on. A real tracker's must be measured (0: none).
    latency_s: float = 0.0


@dataclass
class FiducialConfig(TrackerConfig):
    """The simulated fiducial tracker: true pose plus noise, late by a fixed latency."""

    # Ours: a camera tracker's frame plus processing, about one and a half 30 Hz frames.
    latency_s: float = 0.05
    rate_hz: float = 30.0  # the tracker's sample rate (ours, a 30 Hz camera)
    # The tag's orientation noise, for objects whose orientation matters (a box): a tag of a
    # few centimetres seen at the paper's distance, about a degree.
    theta_sigma_deg: float = 1.0


@dataclass
class BackendConfig:
    """Where measurements come from. ``name`` picks the implementation.

    Each backend says which readings it delivers (:meth:`readings`), so validation can check
    what a modality needs without knowing which backend it is.
    """

    name: str = MISSING  # the implementation: sim or real

    def readings(self) -> frozenset[Reading]:
        """The kinds of measurement this backend delivers, as configured."""
        raise NotImplementedError(f"backend {self.name!r} does not say what it delivers")


@dataclass
class SimBackendConfig(BackendConfig):
    """The PyBullet world (design §2), headless."""

    name: str = "sim"
    timestep_s: float = 1.0 / 240.0  # PyBullet's physics step (its default, 240 Hz)
    solver_iterations: int = 50  # PyBullet's contact solver iterations per step
    tof: ToFNoiseConfig = field(default_factory=ToFNoiseConfig)  # the ToF modules' noise
    encoder_noise_deg: float = 0.0  # Gaussian noise on top of quantisation (none: the paper's)
    fiducial: FiducialConfig = field(default_factory=FiducialConfig)  # the simulated tracker
    # Physical properties only the PyBullet world needs (the dynamics model is quasi-static).
    # The joint damping is applied explicitly each physics step, which is stable only while
    # joint_damping * timestep / inertia stays well below 2: hence a generous inertia, like a
    # geared brake's reflected inertia.
    link_mass_kg: float = 0.05
    link_inertia_kg_m2: float = 5e-4  # each link's inertia about its joint (see above)
    fingertip_mass_kg: float = 0.02  # the PDMS fingertip's mass (ours)
    fingertip_height_mm: float = 30.0  # the PDMS disc's extent along z, centred on the plane
    # Rigid links and palm against the object: a smooth (e.g. PTFE-faced) palm. At 0.3 the
    # fingertips, which can only reach the object's upper half, press it onto the palm and
    # its friction jams every push across the hand (docs in proxexp/dynamics/model.py).
    link_friction: float = 0.05
    contact_distance_mm: float = 0.5  # a fingertip counts as touching within this gap
    # Whether the fingers' middle and distal links and fingertips collide with the palm. false:
    # the URDF flag that leaves every parent (the palm) out of the body's self-collision lets a
    # fingertip pass through it, as in the tables run before decision 0016. The contact is
    # soft: a fingertip pressed onto the palm by its tendon sinks in by up to about 20 mm.
    solid_palm: bool = True

    def readings(self) -> frozenset[Reading]:
        return frozenset({Reading.tof, Reading.tracker})


class Placement(str, Enum):
    """How the object gets to its start before a trial on the real hand."""

    prompt = "prompt"  # the operator places it and presses Enter
    tracker = "tracker"  # wait until the tracker sees it at the start (unattended)


class TrialAbort(str, Enum):
    """What a run does after a trial aborted on a bus fault."""

    next = "next"  # record it as aborted and go on with the next trial
    stop = "stop"  # record it and end the run


@dataclass
class BusIdsConfig:
    """Dynamixel IDs of the devices on the hand's bus (docs/hardware.md)."""

    motors: list[int] = field(default_factory=lambda: [1, 2])  # left finger's motor first
    fingertips: list[int] = field(default_factory=lambda: [11, 12])  # left fingertip first
    encoders: int = 21  # the encoder board
    brakes: int = 31  # the brake driver


@dataclass
class BusCalibrationConfig:
    """Raw counts at the hand's zero, and the sign of each count (docs/hardware.md: calibration).

    A joint angle is ``direction * (raw - zero) * 2 pi / 4096``; a motor angle likewise from
    Present Position. Motor zero is the tendon's slack end, joint zero the extended finger.
    """

    # Present Position at a just-taut tendon, left motor first.
    motor_zero_ticks: list[int] = field(default_factory=lambda: [64, 64])
    motor_directions: list[int] = field(default_factory=lambda: [1, 1])  # +1 or -1: flexion's sign
    # Each joint's raw count with the fingers straight, left j0-j2 then right j0-j2.
    encoder_zero_ticks: list[int] = field(default_factory=lambda: [0] * 6)
    encoder_directions: list[int] = field(default_factory=lambda: [1] * 6)  # +1 or -1 per joint


@dataclass
class TrackerStreamConfig(TrackerConfig):
    """The external tracker's pose stream (JSON lines over UDP on loopback)."""

    udp_port: int = 9870  # the loopback UDP port the tracker sends to (docs/hardware.md)
    # The stream is 30 Hz; this long without a datagram ends the trial as a fault.
    timeout_s: float = 0.5
    # The only sender whose datagrams are taken, "HOST" or "HOST:PORT" (the tracker's socket
    # bound to that port); others are counted and skipped. null: any local process, since
    # the port is on loopback (docs/hardware.md: who can send).
    sender: str | None = None


@dataclass
class RealBackendConfig(BackendConfig):
    """The physical hand over a Dynamixel Protocol 2.0 bus (design §2, docs/hardware.md)."""

    name: str = "real"
    port: str = "/dev/ttyUSB0"  # the bus adapter's serial device (proxexp emulate prints its own)
    # 1 Mbps: one 30 Hz tick's packets take ~3 ms of the 33 ms period (bench/bus.py);
    # the XM430's factory 57600 would need 32 ms and is refused at start-up.
    baud_rate: int = 1_000_000
    # Every device waits this long before it answers (Return Delay Time, 2 us steps).
    return_delay_us: int = 20
    # The USB adapter holds received bytes up to its latency timer: FTDI's default 16 ms
    # would cost 64 ms per tick; set it to 1 (docs/hardware.md: wiring). Counted once per reply.
    usb_latency_ms: float = 1.0
    # The bus may take at most this share of a sensor period; the rest is the host's.
    bus_budget_fraction: float = 0.5
    ids: BusIdsConfig = field(default_factory=BusIdsConfig)  # the devices' Dynamixel IDs
    # Zero counts and directions, measured once (docs/hardware.md: calibration).
    calibration: BusCalibrationConfig = field(default_factory=BusCalibrationConfig)
    # The external tracker's stream: ground truth, and the fiducial modality's readings.
    fiducial: TrackerStreamConfig = field(default_factory=TrackerStreamConfig)
    placement: Placement = Placement.tracker  # how the object is placed between trials
    placement_tol_mm: float = 3.0  # the object counts as placed within this of the start...
    placement_hold_s: float = 0.5  # ...for this long
    placement_timeout_s: float = 120.0  # waiting longer for a placement ends the run
    # Attempts of one transaction (a write or a read of a group) before the trial aborts.
    attempts: int = 3
    # A board whose sequence counter has not moved for this many ticks has stopped sampling.
    stale_ticks: int = 10
    # A joint measured this far past its limit refuses commands that would flex it further.
    joint_limit_margin_deg: float = 5.0
    # A ToF reading within the PDMS thickness plus this counts as a fingertip contact.
    contact_tolerance_mm: float = 2.0
    # Brakes on every exit: released is the de-energised state of an electrostatic brake,
    # and lets the springs open the hand.
    safe_brakes_engaged: bool = False

    def readings(self) -> frozenset[Reading]:
        # The fingertip boards' ranges, and the tracker stream (every trial reads it: placement
        # and the logged true pose need it whichever modality runs).
        return frozenset({Reading.tof, Reading.tracker})


@dataclass
class TaskConfig:
    """The object, its start and goal, and what makes a trial succeed (design §5)."""

    name: str = "paper"  # the option's name
    object_mass_kg: float = 0.15  # the held object's mass (ours)
    # The object's nominal start [x, y]: 45 mm left of the midline, 45 mm up (paper, design §5).
    start_mm: list[float] = field(default_factory=lambda: [-45.0, 45.0])
    # The goal; null mirrors the start across the plane that bisects the hand.
    goal_mm: list[float] | None = None
    support_friction: float = 0.3  # Coulomb coefficient of the object on its support (ours)
    # Trial-to-trial variation (ours): placement error and friction drawn around nominal.
    placement_sigma_mm: float = 2.0
    # The placement's orientation error, drawn only for an object whose orientation matters.
    placement_theta_sigma_deg: float = 2.0
    friction_rel_sigma: float = 0.1  # each trial's friction: nominal times 1 + N(0, this) (ours)
    success_tol_mm: float = 1.0  # success: across-the-hand distance to the goal below this (paper)
    timeout_s: float = 60.0  # failure: no success this long after first contact (paper)
    approach_timeout_s: float = 10.0  # the approach's limit to first contact (ours)


# The paper's object: the object group's default, and what a run folder saved before the
# group existed held in its task.
PAPER_OBJECT = "cylinder"

# Keys that moved: an override of the old name fails naming the new one (cli.precheck).
MOVED_KEYS = {
    "task.object_radius_mm": "object.radius_mm",
    "task.object_height_mm": "object.height_mm",
}

# Group options that were renamed, (group, old option) -> (new option, why): an override or a
# sweep naming the old one fails naming the new one (cli.precheck), and a run folder saved
# under the old name reads under the new one (with_current_names). Decision 0022.
RENAMED_OPTIONS = {
    ("hand", "paper"): ("pinning", "its palm pins the object; the default is now hand=opposed"),
    ("experiment", "workspace_paper"): ("workspace_pinning", "it runs on hand=pinning"),
}

# Where a saved config names a group's options besides the group's own ``name``: the hands
# controller=gait's modes are written for.
OPTION_LISTS = {"hand": ("controller.hands",)}


def goal_of(task: TaskConfig) -> np.ndarray:
    """``(2,)`` the task's goal [m]: ``goal_mm``, or the start mirrored across x = 0."""
    if task.goal_mm is not None:
        return np.asarray(task.goal_mm, dtype=float) * 1e-3
    return np.asarray(task.start_mm, dtype=float) * 1e-3 * np.array([-1.0, 1.0])


@dataclass
class ModalityConfig:
    """How the object's pose is known: the filter on (possibly truncated) ToF, or a tracker."""

    name: str = MISSING  # proximity, tactile or fiducial
    estimator: Estimator = Estimator.particle_filter  # the filter on ToF, or the tracker
    # Tactile mode truncates real and expected readings above this range; null = no truncation.
    truncate_mm: float | None = None
    # The fiducial modality's constant-velocity Kalman filter: the object's acceleration noise
    # [m/s^2]. Small values smooth the tracker's noise but lag and overshoot when the object
    # snaps across the hand; unused by the filter modalities (decision 0012).
    kf_accel_sigma_mps2: float = 0.05
    # Predict the Kalman filter's estimate ahead by the tracker's latency (backend.fiducial.
    # latency_s) along its velocity, so the controller acts on where the object is now rather
    # than where it was when the tracker saw it. Off: the estimate is the tracker's past.
    kf_compensate_latency: bool = False


@dataclass
class FilterConfig:
    """The particle filter over the object's (x, y) (design §3)."""

    name: str = "pf"  # the option's name
    particles: int = 1000  # N (paper)
    sigma_mm: float = 5.0  # the sensor model's Gaussian sigma (paper, eq. 2)
    w_hit: float = 0.95  # w1, the Gaussian's weight in the sensor model (paper)
    w_rand: float = 0.05  # w2, the uniform's weight in the sensor model (paper)
    # The beam shape of the expected readings: the sensor's (a thin cone, hand.tof), or the
    # paper's infinitely thin line. The cone, because the line's mismatch with the sensor's
    # cone is proximity's main error where beams graze the object; the paper blamed its
    # early errors on the line (decision 0003).
    expected_model: ToFModel = ToFModel.cone
    resample_ess_fraction: float = 0.5  # resample below this share of effective N (ours)
    roughening_mm: float = 0.3  # jitter added to resampled particles (ours)
    init_spread_mm: float = 3.0  # the first cloud's sigma about the nominal start (ours)
    motion_noise_mm: float = 0.3  # the motion model's base noise per tick (ours)
    # Motion noise also grows with the predicted displacement (odometry-style): the dynamics
    # model is least trustworthy when it predicts the object moves. sd = base + rel * |step|.
    # Without it the cloud lags a moving object; much more and a tactile cloud grows wide
    # enough to wander (decision 0004).
    motion_noise_rel: float = 0.5
    # Not in the paper: hypotheses inside the hand are impossible, so weigh them down. Off,
    # so the filter is the paper's, which weighs by the readings alone; on, the hand's shape
    # does what the tactile readings cannot (decision 0005).
    overlap_penalty: bool = False
    # The compliant PDMS allows a few mm; beyond the tolerance each mm of overlap costs
    # 0.5 * (mm / overlap_sigma_mm)^2 in log weight.
    overlap_tolerance_mm: float = 3.0
    overlap_sigma_mm: float = 1.0  # see overlap_tolerance_mm
    # A motion-model prediction this deep inside the hand is the model's error: the particle
    # stays where it was (null: keep every prediction).
    overlap_reject_mm: float | None = 10.0
    # Recovery from a lost track (augmented MCL, Thrun et al., the paper's [39], which the
    # paper's filter follows; the paper does not say whether it recovers): when the
    # short-term average likelihood of the readings falls below the long-term one, that
    # share of particles is redrawn around the estimate, where the object can be: not inside
    # the hand, nor behind a finger (reachable in a straight line from the estimate). On,
    # because the object can snap across the hand faster than the motion model predicts,
    # and a filter that cannot recover then loses the track for the rest of the trial
    # (decision 0006).
    recovery: bool = True
    recovery_alpha_slow: float = 0.01  # the long-term likelihood average's rate (ours)
    recovery_alpha_fast: float = 0.3  # the short-term average's rate (ours)
    recovery_spread_mm: float = 30.0  # how far around the estimate hypotheses are redrawn (ours)
    # The orientation's counterparts of the spreads above, for a shape whose orientation
    # matters (the filter then estimates (x, y, theta)); unused for the cylinder.
    init_spread_deg: float = 3.0
    motion_noise_deg: float = 0.3  # see init_spread_deg (decision 0011)
    roughening_deg: float = 0.3  # see init_spread_deg (decision 0011)
    recovery_spread_deg: float = 10.0  # see init_spread_deg (decision 0011)


@dataclass
class DynamicsConfig:
    """The batched dynamics model that MPPI's rollouts and the filter's motion model share."""

    name: str = "quasistatic"  # the option's name
    # Longest internal sub-step: 2 per 0.2 s control step, as few as follow SimWorld as
    # closely as finer ones on hand=pinning (decision 0007). hand=opposed with MPPI: 0.025 s,
    # whose pushes its controller needs (hand_controller/opposed_mppi.yaml).
    substep_s: float = 0.1
    # A fingertip within this gap of the object counts as touching (the cost's indicator I).
    contact_tolerance_mm: float = 0.5
    # The model's belief of the palm-object Coulomb coefficient (the world's link_friction).
    palm_friction: float = 0.05
    # ...and of the fingertips against the object sliding across them; null: the hand's.
    # 0: a pushing fingertip moves with the object; at the hand's 0.8 the model predicts that
    # no push ever moves it (decision 0008).
    tip_friction: float | None = 0.0
    # The fingertips' static friction, Coulomb at fingertip_friction (below). A push that
    # the two touching fingertips' friction can balance leaves the object where it is, and a
    # joint turning a touching fingertip across the object is resisted by up to that friction
    # times its lever. false: frictionless fingertips, as every table was run.
    # Without it the model moves an object the world holds between two fingertips, mostly
    # toward the palm (decision 0013). For a shape that turns
    # only the joints' part applies.
    tip_stick: bool = False
    # sequential: each sub-step moves the fingers against the object where it is, then pushes
    # it by the force beyond its friction (tip_friction and tip_stick apply). joint: the
    # fingertips' contact forces, with Coulomb friction at fingertip_friction (below) (stick
    # and slide), and the object's motion solved together (tip_friction and tip_stick unused):
    # a fingertip drags what it sticks to, and two can hold it (decision 0023).
    contact: ContactSolve = ContactSolve.sequential
    # The model's belief of the object's Coulomb coefficient on its support, as proxexp
    # calibrate fits it; null: task.support_friction.
    support_friction: float | None = None
    # ...of the fingertips' contact stiffness [N/m]; null: the hand's
    # fingertip_contact_stiffness_n_per_m.
    contact_stiffness_n_per_m: float | None = None
    # ...of every joint's viscous damping [Nm s/rad], how fast a finger follows its tendon and
    # so how far it pushes in a step; null: the hand's joint_damping_nms_per_rad.
    joint_damping_nms_per_rad: float | None = None
    # ...of the fingertips' Coulomb coefficient on the object where they stick or slide (the
    # joint solve's friction, and tip_stick's); null: the hand's fingertip_friction.
    fingertip_friction: float | None = None


@dataclass
class ControllerConfig:
    """Which controller drives the hand after first contact."""

    name: str = MISSING  # the controller: mppi, gait or scripted


@dataclass
class RegraspConfig:
    """Grasping the object again where it is estimated when MPPI has stopped moving it toward
    the goal (ours, not the paper's): the hand opens, then the approach brings it to the
    preset grasp of the estimated pose, and MPPI starts again from there."""

    # Re-grasp when the estimate has come no closer to the goal across the hand, by
    # progress_mm, than its best so far for this long [s] of control; null: never.
    after_s: float | None = None
    progress_mm: float = 2.0  # what counts as coming closer [mm]
    # The opening: brakes released, motors to their minimum, until every joint is within
    # open_tol_deg of zero...
    open_tol_deg: float = 5.0
    open_max_s: float = 3.0  # ...or this long has passed [s]
    max_count: int = 3  # the most re-grasps in one trial


@dataclass
class MPPIConfig(ControllerConfig):
    """Hybrid MPPI (design §4): one braking configuration per rollout."""

    name: str = "mppi"
    rollouts: int = 297  # K, 33 per braking configuration (paper)
    horizon: int = 10  # T, control steps per rollout (paper)
    lambda_: float = 0.1  # MPPI's temperature lambda (paper)
    c_contact: float = 0.1  # c1, cost per fingertip out of contact per step (paper)
    c_goal: float = 200.0  # c2, cost per metre from the goal at the horizon's end (paper)
    # The weight of the squared height error in c_goal's distance. 1: the paper's Euclidean
    # distance (its object rests on the palm, so only the distance across the hand varies).
    # 0: the distance across the hand alone, which is what success measures.
    goal_height_weight: float = 1.0
    # The braking configurations MPPI searches, as indices into
    # proxexp.control.brakes.BRAKE_CONFIGS (3 * left free joint + right free joint). None: all
    # nine, the paper's. Searched in ascending order; they share the rollouts equally (the
    # paper's 33 each of 297), so rollouts must be a multiple of their number.
    brake_configs: list[int] | None = None
    switch_threshold: float = 0.25  # phi: switch configuration when this much cheaper (paper)
    rate_hz: float = 5.0  # control rate (paper)
    # Sampling noise on the two motor targets (not in the paper; decision 0009).
    motor_noise_sigma_rad: float = 0.3
    regrasp: RegraspConfig = field(default_factory=RegraspConfig)  # when progress stops (ours)


@dataclass
class ContactMode:
    """Which joints are braked and where the motors go (left j0-j2, right j0-j2; left motor
    first), as the scripted controller's steps and the gait's modes hold them. The lengths
    are the hand's (proxexp.hand: N_JOINTS, N_FINGERS), which this module cannot import."""

    brakes: list[bool] = field(default_factory=lambda: [True] * 6)  # true: engaged
    motor_targets_rad: list[float] = field(default_factory=lambda: [0.0, 0.0])  # left first


@dataclass
class ScriptedStep(ContactMode):
    """Hold one braking configuration and motor targets for a while."""

    duration_s: float = 1.0  # how long the step holds


@dataclass
class ScriptedConfig(ControllerConfig):
    """A fixed sequence of steps, for driving and inspecting the world before MPPI."""

    name: str = "scripted"
    rate_hz: float = 5.0  # control rate, as MPPI's
    steps: list[ScriptedStep] = field(default_factory=list)  # played once, in order


@dataclass
class GaitMode(ContactMode):
    """One contact mode of the gait: which joints are braked, where the motors go."""

    # Instead of the left finger's brakes and motor target: bring it, one joint at a time (as
    # the approach does), to the pose whose fingertip touches the object's left side at this
    # height [mm], at the estimate's x, with the distal link pointing as far down as the joint
    # limits let it (so its spring, released, pushes the fingertip across, not up). null: none.
    place_left_at_y_mm: float | None = None
    # Or: to the pose whose fingertip touches the top-left corner of the object's bounding box
    # (the estimate's), from this direction [deg from straight up, toward -x], the distal link
    # as far down as the limits let it (a hook on the corner, whatever the object's size).
    place_on_corner_deg: float | None = None
    # The gap [mm] the placed fingertip leaves to the estimated side or corner.
    place_clearance_mm: float = 1.0


@dataclass
class GaitStep:
    """Hold one of the gait's modes for a while."""

    mode: str = MISSING  # a key of the gait's modes
    duration_s: float = 1.0  # how long the mode holds
    # Move the motor targets from the previous step's to this mode's linearly over this long
    # [s] instead of at once, so a joint opens gradually (0: at once).
    ramp_s: float = 0.0


@dataclass
class GaitPhase:
    """Steps played in order and repeated, until the estimate's x across the hand reaches
    ``until_x_mm`` (checked after each repetition) or ``max_repeats`` are played."""

    steps: list[GaitStep] = field(default_factory=list)  # played in order
    # null: repeat until the trial ends (the last phase's usual setting).
    until_x_mm: float | None = None
    max_repeats: int = 1  # the most repetitions of the steps


@dataclass
class GaitConfig(ControllerConfig):
    """A contact-mode gait with the estimate as feedback (conf/controller/gait.yaml)."""

    name: str = "gait"
    # The hands the modes are written for (their brakes and motor targets move these fingers):
    # hand=pinning, and the physical hand it describes (hand=lab).
    hands: list[str] = field(default_factory=lambda: ["pinning", "lab"])
    rate_hz: float = 5.0  # control rate, as MPPI's
    modes: dict[str, GaitMode] = field(default_factory=dict)  # contact modes by name
    phases: list[GaitPhase] = field(default_factory=list)  # played in order (decision 0015)
    # Once the estimate is this far past the goal's x [mm], brake every joint and stay: pushing
    # on only moves the object further away. Past, not at: the filter's estimate runs up to
    # 6 mm ahead of the box near the goal, and stopping at it stopped boxes short (decision 0015).
    stop_past_goal_mm: float = 5.0
    # While stopped: if the estimate falls back this far short of the goal [mm], push on, from
    # the last phase's first step.
    resume_short_mm: float = 5.0


@dataclass
class DrawsConfig:
    """What each trial draws, from its own seed, around the run's nominal conditions (ours):
    the robustness experiment's variation (``proxexp/trial/draws.py``). A range left null
    draws nothing, so by default a trial is its run's config."""

    # [low, high]: every size of the object in the hand's plane times one U(low, high).
    object_scale: list[float] | None = None
    # [low, high]: the placement error's sigma, task.placement_sigma_mm times U(low, high).
    placement_sigma_scale: list[float] | None = None
    # [low, high]: the support's friction, task.support_friction times U(low, high). The
    # model keeps believing the nominal value (dynamics.support_friction), as it would not
    # know a new support's.
    support_friction_scale: list[float] | None = None
    # [[x_low, x_high], [y_low, y_high]] [mm]: where the start is drawn.
    start_region_mm: list[list[float]] | None = None
    # [[x_low, x_high], [y_low, y_high]] [mm]: where the goal is drawn.
    goal_region_mm: list[list[float]] | None = None
    # A draw the hand cannot do (validation refuses it: the object does not fit, or no grasp
    # along the path) is drawn again, at most this many times in all.
    max_draws: int = 200

    def draws_anything(self) -> bool:
        """Whether any quantity is drawn (a range is set)."""
        return any(
            value is not None
            for value in (
                self.object_scale,
                self.placement_sigma_scale,
                self.support_friction_scale,
                self.start_region_mm,
                self.goal_region_mm,
            )
        )


@dataclass
class ProxexpConfig:
    """The whole run: one hand, backend, task, modality, filter and controller."""

    # Each group's default option (Hydra's defaults list; conf/config.yaml orders them).
    defaults: list[Any] = field(
        default_factory=lambda: [
            {"hand": "opposed"},
            {"backend": "sim"},
            {"task": "paper"},
            {"object": PAPER_OBJECT},
            {"modality": "proximity"},
            {"filter": "pf"},
            {"dynamics": "quasistatic"},
            {"controller": "mppi"},
            "_self_",
        ]
    )
    hand: HandConfig = MISSING  # the hand description
    backend: BackendConfig = MISSING  # where readings come from
    task: TaskConfig = MISSING  # start, goal, success
    object: ObjectConfig = MISSING  # the held object
    modality: ModalityConfig = MISSING  # how the pose is known
    filter: FilterConfig = MISSING  # the particle filter
    dynamics: DynamicsConfig = MISSING  # the batched model
    controller: ControllerConfig = MISSING  # what drives the hand
    # What each trial draws around the nominal conditions (nothing by default).
    draws: DrawsConfig = field(default_factory=DrawsConfig)
    trials: int = 10  # trials per run (paper: ten per modality)
    # Index of the run's first trial: a sweep can split one condition's trials into shards
    # (first_trial=0 and 5 with trials=5) that run on different cores with the same seeds.
    first_trial: int = 0
    seed: int = 0  # trial k of the run uses seed + k (design §6: reported seeds 0-29)
    # After a trial aborted on a bus fault (real hand): go on with the next, or stop.
    trial_abort: TrialAbort = TrialAbort.next


SCHEMAS = {
    "hand": HandConfig,
    "task": TaskConfig,
    "modality": ModalityConfig,
    "filter": FilterConfig,
    "dynamics": DynamicsConfig,
}


def register_configs() -> None:
    """Register the schemas the YAML files under ``proxexp/conf`` extend."""
    cs = ConfigStore.instance()
    cs.store(name="proxexp_schema", node=ProxexpConfig)
    for group, schema in SCHEMAS.items():
        cs.store(group=group, name=f"{group}_schema", node=schema)
    cs.store(group="backend", name="sim_schema", node=SimBackendConfig)
    cs.store(group="backend", name="real_schema", node=RealBackendConfig)
    cs.store(group="controller", name="mppi_schema", node=MPPIConfig)
    cs.store(group="controller", name="scripted_schema", node=ScriptedConfig)
    cs.store(group="controller", name="gait_schema", node=GaitConfig)
    for name, option in OBJECT_OPTIONS.items():
        cs.store(group="object", name=f"{name}_schema", node=option.schema)


def compose_run_config(overrides: Sequence[str] = ()) -> DictConfig:
    """The config ``proxexp run OVERRIDES...`` composes, without a Hydra app running (for the
    benches and ``proxexp show``). Hydra's errors (an unknown key or group option) propagate."""
    from hydra import compose, initialize_config_dir

    register_configs()  # the schemas the config groups' files extend
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def object_config_of(cfg: Any) -> ObjectConfig:
    """A run's ``object`` group as its schema's dataclass (composed or reloaded config).

    A run folder saved before the object group existed held the paper's cylinder in its task
    (``task.object_radius_mm``, ``task.object_height_mm``): it reads as that cylinder.
    """
    node = cfg.get("object")
    if node is None:
        task = cfg.task
        legacy = {
            new.split(".")[1]: task[old.split(".")[1]]
            for old, new in MOVED_KEYS.items()
            if old.split(".")[1] in task
        }
        return to_dataclass(legacy, OBJECT_OPTIONS[PAPER_OBJECT].schema)
    return to_dataclass(node, OBJECT_OPTIONS[node.name].schema)


def with_current_names(cfg: DictConfig) -> DictConfig:
    """A saved run's config (its ``config.yaml``) with each renamed option under its new name.

    A run folder saved before an option was renamed (:data:`RENAMED_OPTIONS`) names the old
    one in its group's ``name`` and in the lists of that group's options it holds
    (:data:`OPTION_LISTS`); the copy returned names the new one, so the run is analysed,
    replayed, resumed and fitted as that option. Nothing else changes: the option's values
    are the run's own.
    """
    current = copy.deepcopy(cfg)
    for (group, old), (new, _why) in RENAMED_OPTIONS.items():
        if OmegaConf.select(current, f"{group}.name", default=None) == old:
            OmegaConf.update(current, f"{group}.name", new)
        for key in OPTION_LISTS.get(group, ()):
            listed = OmegaConf.select(current, key, default=None)
            if isinstance(listed, Sequence) and not isinstance(listed, str) and old in listed:
                OmegaConf.update(current, key, [new if v == old else v for v in listed])
    return current


def task_node_of(cfg: Any) -> Any:
    """A run's ``task`` node without the keys that moved to other groups (old run folders)."""
    moved = {old.split(".")[1] for old in MOVED_KEYS if old.startswith("task.")}
    return {k: v for k, v in cfg.task.items() if k not in moved}
