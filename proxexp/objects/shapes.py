"""The held object's shape: what every stage asks of it, batched over poses.

A shape stands on the support with its pose ``(x, y, theta)`` in the hand's plane and answers

* its distance along the ToF beams (:meth:`ObjectShape.beam_caster`; the expected readings),
* its penetration by the hand's capsules (links, palm) and discs (fingertips): depth and the
  direction that pushes it out (the filter's overlap, the model's contact and push-out, the
  grasp search),
* how far it reaches from its centre in a direction (:meth:`ObjectShape.support`; the palm as
  a floor, the drawings' bounds),
* its PyBullet collision shape, and its outline for the drawings.

No stage asks which shape it holds. Arrays come with x and y apart and broadcast together
(``(S, 1)`` hand parts against ``(P,)`` poses give ``(S, P)``), the layout the hot paths use.
Each shape's answers are its scalar compiled primitives (:mod:`.circle`, :mod:`.rectangle`)
looped over the broadcast batch: a new shape is one set of primitives.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple, TypeVar

import numpy as np
import pybullet as p

import proxexp.objects.circle as circle
import proxexp.objects.primitives as primitives
import proxexp.objects.rectangle as rectangle
from proxexp import portable
from proxexp.objects.schema import ObjectConfig

MM = 1e-3

# Its frame aligned with the hand's: the orientation of a shape whose orientation does not
# matter (the cylinder), and the nominal orientation of one that does (a box placed square).
ALIGNED = 0.0


class Penetration(NamedTuple):
    """How deep a hand part is in the object, and which way pushes the object out.

    Attributes:
        depth: overlap [m]; negative is the gap between them.
        dx, dy: the direction from the part toward the object, not normalised: the unit
            direction is ``(dx, dy) / norm``. (The cylinder's is its centre's offset from the
            part, so callers keep their own arithmetic on it; a box's is already unit.)
        norm: the length of ``(dx, dy)``, at least 1e-9 (1 where an overlap query leaves a
            part that does not overlap at ``(0, 0)``).
    """

    depth: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    norm: np.ndarray


@dataclass(frozen=True)
class BeamFans:
    """The rays of the ToF beams at one hand pose, as the expected readings cast them.

    Attributes:
        origins: ``(B, 2)`` each module's position [m].
        directions: ``(B, 2)`` each module's unit normal (the fan's centre).
        offsets: ``(K,)`` the distinct, evenly spaced angular offsets of the fan [rad]
            (``[0]`` for a line beam).
        cos_offsets, sin_offsets: ``(K,)`` their cosines and sines.
        ray_directions: ``(B, R, 2)`` every ray's unit direction, as the world casts it.
    """

    origins: np.ndarray
    directions: np.ndarray
    offsets: np.ndarray
    cos_offsets: np.ndarray
    sin_offsets: np.ndarray
    ray_directions: np.ndarray


# Distance along each beam's nearest ray to the object at poses ``xy (P, 2)``, ``theta``
# (``(P,)`` or a float): ``(B, P)`` [m], inf where every ray misses, <= 0 from inside it.
BeamCaster = Callable[[np.ndarray, "np.ndarray | float"], np.ndarray]


class ObjectShape(ABC):
    """A convex prism standing on the support, seen from above. SI units.

    Attributes:
        height: [m], along the support's normal.
    """

    height: float

    # The period of the shape's orientation [rad]: theta and theta + symmetry look the same.
    # None for a shape whose orientation nobody can see (a cylinder), so the filter, the model
    # and the logs leave theta out for it.
    symmetry: float | None = None

    # Which primitives of :mod:`.primitives` answer for the shape in compiled code, and the
    # two sizes they take (``size``).
    code: ClassVar[int]

    @property
    @abstractmethod
    def size(self) -> tuple[float, float]:
        """The two sizes [m] the shape's compiled primitives take (:mod:`.primitives`)."""

    @property
    def oriented(self) -> bool:
        """Whether the shape's orientation matters (and is estimated, simulated and logged)."""
        return self.symmetry is not None

    def orientation_error(self, theta, reference) -> np.ndarray:
        """``theta - reference`` [rad] wrapped to the shape's symmetry, in ``[-s/2, s/2)``."""
        period = self.symmetry if self.symmetry is not None else 2.0 * np.pi
        d = np.subtract(theta, reference)
        return (d + period / 2.0) % period - period / 2.0

    def mean_orientation(self, theta: np.ndarray, weights: np.ndarray) -> float:
        """The weighted circular mean of orientations ``theta`` on the shape's symmetry [rad].

        Orientations a period apart are one (a box turned half a turn is the same box), so the
        mean is taken of ``theta * 2 pi / period`` on the circle and scaled back.
        """
        period = self.symmetry if self.symmetry is not None else 2.0 * np.pi
        k = 2.0 * np.pi / period
        c = float(portable.dot(weights, portable.cos(k * theta)))
        s = float(portable.dot(weights, portable.sin(k * theta)))
        return float(portable.arctan2(s, c)) / k

    @abstractmethod
    def describe(self) -> str:
        """The shape and its size in words, for messages (``a cylinder of radius 40 mm``)."""

    @abstractmethod
    def beam_caster(self, fans: BeamFans) -> BeamCaster:
        """Prepare casting ``fans`` (one hand pose) against many poses of the object."""

    @abstractmethod
    def capsule_penetration(self, ax, ay, ex, ey, radius, x, y, theta) -> Penetration:
        """Penetration by capsules: segments from ``(ax, ay)`` along ``(ex, ey)``, ``radius``.

        All arguments broadcast together; the object's pose is ``(x, y, theta)`` [m, rad].
        """

    def capsule_depth(self, ax, ay, ex, ey, radius, x, y, theta) -> np.ndarray:
        """Only the depth of :meth:`capsule_penetration` (shapes may answer it faster)."""
        return self.capsule_penetration(ax, ay, ex, ey, radius, x, y, theta).depth

    def disc_penetration(self, cx, cy, radius, x, y, theta) -> Penetration:
        """Penetration by discs at ``(cx, cy)`` of ``radius`` (a capsule of no length)."""
        zero = np.zeros(np.shape(cx))
        return self.capsule_penetration(cx, cy, zero, zero, radius, x, y, theta)

    def disc_depth(self, cx, cy, radius, x, y, theta) -> np.ndarray:
        """Only the depth of :meth:`disc_penetration` (shapes may answer it faster)."""
        return self.disc_penetration(cx, cy, radius, x, y, theta).depth

    def floor_penetration(self, ax, ay, ex, radius, x, y, theta) -> Penetration:
        """Penetration by a horizontal capsule (the palm): from ``(ax, ay)`` along ``(ex, 0)``."""
        return self.capsule_penetration(ax, ay, ex, 0.0, radius, x, y, theta)

    def capsule_overlap(self, ax, ay, ex, ey, radius, x, y, theta) -> Penetration:
        """:meth:`capsule_penetration` only where the capsules overlap the object.

        What a push-out asks (the model's links and palm): the depth is at least 0, and the
        direction is :meth:`capsule_penetration`'s where the depth is positive; elsewhere a
        shape may leave it ``(0, 0)`` with norm 1 (shapes may answer this faster).
        """
        pen = self.capsule_penetration(ax, ay, ex, ey, radius, x, y, theta)
        return pen._replace(depth=np.maximum(pen.depth, 0.0))

    def floor_overlap(self, ax, ay, ex, radius, x, y, theta) -> Penetration:
        """:meth:`floor_penetration` only where the capsule overlaps, as :meth:`capsule_overlap`."""
        pen = self.floor_penetration(ax, ay, ex, radius, x, y, theta)
        return pen._replace(depth=np.maximum(pen.depth, 0.0))

    def friction_radius(self) -> float:
        """Mean distance [m] of the footprint's points from its centre.

        A footprint pressed evenly onto the support and turned about its centre meets the
        support's Coulomb friction times this as a torque.
        """
        # A grid over the footprint's bounding box, the points inside the outline kept.
        hx, hy = self.extent(ALIGNED)
        g = np.linspace(-1.0, 1.0, 101)
        px, py = np.meshgrid(hx * g, hy * g)
        inside = self.capsule_depth(px, py, 0.0, 0.0, 0.0, 0.0, 0.0, ALIGNED) >= 0.0
        return float(np.mean(portable.hypot(px, py)[inside]))

    @abstractmethod
    def support(self, nx, ny, theta) -> np.ndarray:
        """How far the shape reaches from its centre along the unit direction ``(nx, ny)``."""

    def reach(self) -> float:
        """How far [m] the shape's farthest point lies from its centre (at any orientation)."""
        return float(np.max(portable.hypot(*self.outline(np.zeros(2), ALIGNED).T)))

    def extent(self, theta) -> np.ndarray:
        """``(2,)`` half extents of the shape's bounding box along x and y [m]."""
        return np.array([self.support(1.0, 0.0, theta), self.support(0.0, 1.0, theta)], float)

    @abstractmethod
    def collision_shape(self, client: int) -> int:
        """Create the shape in PyBullet client ``client`` (centred, axis along z); its id."""

    @abstractmethod
    def outline(self, xy: np.ndarray, theta: float) -> np.ndarray:
        """``(K, 2)`` the boundary at pose ``(xy, theta)`` as a closed polygon [m]."""

    def patch(self, xy: np.ndarray, theta: float, scale: float = 1.0, **style):
        """A matplotlib patch of the shape at ``(xy, theta)``, coordinates times ``scale``."""
        from matplotlib.patches import Polygon

        return Polygon(self.outline(xy, theta) * scale, closed=True, **style)


@dataclass(frozen=True)
class Cylinder(ObjectShape):
    """An upright cylinder: a disc seen from above, so theta changes nothing.

    Attributes:
        radius: [m].
        height: [m].
    """

    radius: float
    height: float
    code: ClassVar[int] = primitives.CIRCLE

    @property
    def size(self) -> tuple[float, float]:
        return self.radius, self.radius

    def describe(self) -> str:
        return f"a cylinder of radius {self.radius * 1e3:.1f} mm"

    def beam_caster(self, fans: BeamFans) -> BeamCaster:
        # One ray per beam and pose (circle.fan_distances says why): P x B work whatever the fan.
        radius2 = self.radius**2

        def cast(xy: np.ndarray, theta) -> np.ndarray:
            out = np.empty((len(fans.origins), len(xy)))
            circle.fan_distances(
                radius2,
                fans.origins,
                fans.directions,
                fans.offsets,
                fans.cos_offsets,
                fans.sin_offsets,
                np.ascontiguousarray(xy),
                out,
            )
            return out

        return cast

    def capsule_penetration(self, ax, ay, ex, ey, radius, x, y, theta) -> Penetration:
        shape, args = _packed(ax, ay, ex, ey, radius, x, y)
        out = _outputs(shape, 4)
        circle.capsule_penetrations(self.radius, args, out)
        return _penetration(shape, out)

    def capsule_depth(self, ax, ay, ex, ey, radius, x, y, theta) -> np.ndarray:
        shape, args = _packed(ax, ay, ex, ey, radius, x, y)
        out = _outputs(shape, 1)
        circle.capsule_depths(self.radius, args, out)
        return out[0].reshape(shape)

    def disc_penetration(self, cx, cy, radius, x, y, theta) -> Penetration:
        shape, args = _packed(cx, cy, radius, x, y)
        out = _outputs(shape, 4)
        circle.disc_penetrations(self.radius, args, out)
        return _penetration(shape, out)

    def floor_penetration(self, ax, ay, ex, radius, x, y, theta) -> Penetration:
        shape, args = _packed(ax, ay, ex, radius, x, y)
        out = _outputs(shape, 4)
        circle.floor_penetrations(self.radius, args, out)
        return _penetration(shape, out)

    def support(self, nx, ny, theta) -> np.ndarray:
        return np.full(
            np.broadcast_shapes(np.shape(nx), np.shape(ny), np.shape(theta)), self.radius
        )

    def extent(self, theta) -> np.ndarray:
        return np.array([self.radius, self.radius])

    def collision_shape(self, client: int) -> int:
        return p.createCollisionShape(
            p.GEOM_CYLINDER, radius=self.radius, height=self.height, physicsClientId=client
        )

    def outline(self, xy: np.ndarray, theta: float, n: int = 96) -> np.ndarray:
        t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        unit = np.stack([portable.cos(t), portable.sin(t)], axis=-1)
        return np.asarray(xy, float) + self.radius * unit

    def patch(self, xy: np.ndarray, theta: float, scale: float = 1.0, **style):
        from matplotlib.patches import Circle

        return Circle(tuple(np.asarray(xy) * scale), self.radius * scale, **style)


@dataclass(frozen=True)
class Box(ObjectShape):
    """An upright box: a rectangle seen from above, turned by theta about its centre.

    Attributes:
        width: [m], along the box's own x axis (the hand's x at theta = 0).
        depth: [m], along its own y axis.
        height: [m].
    """

    width: float
    depth: float
    height: float
    code: ClassVar[int] = primitives.RECTANGLE

    @property
    def size(self) -> tuple[float, float]:
        return self.half

    @property
    def symmetry(self) -> float:
        # A rectangle looks the same half a turn on; a square a quarter.
        return np.pi / 2.0 if np.isclose(self.width, self.depth) else np.pi

    @property
    def half(self) -> tuple[float, float]:
        return self.width / 2.0, self.depth / 2.0

    def describe(self) -> str:
        return f"a box of {self.width * 1e3:.1f} x {self.depth * 1e3:.1f} mm"

    def beam_caster(self, fans: BeamFans) -> BeamCaster:
        # No fan trick for flat sides: every ray of the fan is cast, the nearest return kept.
        def cast(xy: np.ndarray, theta) -> np.ndarray:
            out = np.empty((len(fans.origins), len(xy)))
            theta = np.ascontiguousarray(np.broadcast_to(np.asarray(theta, float), len(xy)))
            rectangle.fan_distances(
                *self.half, fans.origins, fans.ray_directions, np.ascontiguousarray(xy), theta, out
            )
            return out

        return cast

    def capsule_penetration(self, ax, ay, ex, ey, radius, x, y, theta) -> Penetration:
        shape, args = _packed(ax, ay, ex, ey, radius, x, y, theta)
        out = _outputs(shape, 4)
        rectangle.capsule_penetrations(*self.half, args, out)
        return _penetration(shape, out)

    def capsule_depth(self, ax, ay, ex, ey, radius, x, y, theta) -> np.ndarray:
        shape, args = _packed(ax, ay, ex, ey, radius, x, y, theta)
        out = _outputs(shape, 1)
        rectangle.capsule_depths(*self.half, args, out)
        return out[0].reshape(shape)

    def disc_penetration(self, cx, cy, radius, x, y, theta) -> Penetration:
        shape, args = _packed(cx, cy, radius, x, y, theta)
        out = _outputs(shape, 4)
        rectangle.disc_penetrations(*self.half, args, out)
        return _penetration(shape, out)

    def disc_depth(self, cx, cy, radius, x, y, theta) -> np.ndarray:
        shape, args = _packed(cx, cy, radius, x, y, theta)
        out = _outputs(shape, 1)
        rectangle.disc_depths(*self.half, args, out)
        return out[0].reshape(shape)

    def support(self, nx, ny, theta) -> np.ndarray:
        shape, args = _packed(nx, ny, theta)
        out = _outputs(shape, 1)
        rectangle.supports(*self.half, args, out)
        return out[0].reshape(shape)

    def collision_shape(self, client: int) -> int:
        hx, hy = self.half
        return p.createCollisionShape(
            p.GEOM_BOX, halfExtents=[hx, hy, self.height / 2.0], physicsClientId=client
        )

    def outline(self, xy: np.ndarray, theta: float) -> np.ndarray:
        hx, hy = self.half
        corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        c, s = portable.cos(theta), portable.sin(theta)
        return np.asarray(xy, float) + portable.matmul(corners, np.array([[c, s], [-s, c]]))


def _packed(*args) -> tuple[tuple[int, ...], np.ndarray]:
    """The arguments broadcast together: their shape, and an ``(m, n)`` array whose rows are
    the ``m`` arguments flattened, as the primitives' batch loops take them."""
    shape = np.broadcast_shapes(*(np.shape(a) for a in args))
    packed = np.empty((len(args), int(np.prod(shape))))
    for row, a in zip(packed, args, strict=True):
        row.reshape(shape)[...] = a
    return shape, packed


def _outputs(shape: tuple[int, ...], count: int) -> np.ndarray:
    """``(count, n)`` for a batch loop's answers at ``shape``."""
    return np.empty((count, int(np.prod(shape))))


def _penetration(shape: tuple[int, ...], out: np.ndarray) -> Penetration:
    return Penetration(*(a.reshape(shape) for a in out))


class ObjectOption(NamedTuple):
    """One option of the ``object`` config group: a shape's schema and its builder."""

    schema: type[ObjectConfig]
    build: Callable[[Any], ObjectShape]


# The object group's options by name, each registered below with @object_shape: the config
# group's schemas, their validation and shape_from_config all read this table.
OBJECT_OPTIONS: dict[str, ObjectOption] = {}

Schema = TypeVar("Schema", bound=ObjectConfig)


def object_shape(
    schema: type[Schema],
) -> Callable[[Callable[[Schema], ObjectShape]], Callable[[Schema], ObjectShape]]:
    """Register the decorated builder as the ``object`` option named ``schema.name``.

    The option's file ``proxexp/conf/object/NAME.yaml`` then extends ``NAME_schema``.
    """
    name = schema.name
    if name in OBJECT_OPTIONS:
        raise ValueError(f"object option {name!r} is registered twice")

    def register(build: Callable[[Schema], ObjectShape]) -> Callable[[Schema], ObjectShape]:
        OBJECT_OPTIONS[name] = ObjectOption(schema, build)
        return build

    return register


# Each shape's schema and how it is built from it, mm converted once here.
@dataclass
class CylinderConfig(ObjectConfig):
    """An upright cylinder: the paper's object (radius 40 mm)."""

    name: str = "cylinder"  # the option's name
    radius_mm: float = 40.0  # the paper's cylinder (design §5)
    size_keys: ClassVar[tuple[str, ...]] = ("radius_mm",)


@object_shape(CylinderConfig)
def _cylinder(cfg: CylinderConfig) -> Cylinder:
    return Cylinder(radius=cfg.radius_mm * MM, height=cfg.height_mm * MM)


@dataclass
class BoxConfig(ObjectConfig):
    """An upright box, the paper's motivating object with flat sides (its Fig. 2).

    ``width_mm`` lies along the hand's x axis (across the hand) at orientation 0, ``depth_mm``
    along y. The default is as wide as the paper's cylinder and shallower, so hand=pinning's
    preset grasp reaches its top (face or corners, the paper's Fig. 2) at the paper's start,
    half-way and at the goal; 80 mm deep, or 70 mm wide, it reaches it at neither end.
    """

    name: str = "box"  # the option's name
    width_mm: float = 80.0  # across the hand at orientation 0 (ours; the paper's Fig. 2)
    depth_mm: float = 60.0  # along the fingers at orientation 0 (ours)
    size_keys: ClassVar[tuple[str, ...]] = ("width_mm", "depth_mm")


@object_shape(BoxConfig)
def _box(cfg: BoxConfig) -> Box:
    return Box(width=cfg.width_mm * MM, depth=cfg.depth_mm * MM, height=cfg.height_mm * MM)


def shape_from_config(cfg: ObjectConfig) -> ObjectShape:
    """The shape an ``object`` config group describes (its schema says which)."""
    option = OBJECT_OPTIONS.get(cfg.name)
    if option is None or type(cfg) is not option.schema:
        raise TypeError(f"no object shape is built from {type(cfg).__name__}")
    return option.build(cfg)
