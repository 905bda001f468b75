"""The robot world: pymunk arenas with a differential-drive robot and coloured cylinders (book/choices.md, World).

Paper, "Robot and Environment": a two-wheeled cylindrical robot (24 cm diameter) in front of
one target cylinder and, in five of six episodes, one dummy cylinder of another colour
(13 cm diameter), placed at random in a 120 cm x 134 cm area.

Physics is pymunk (Chipmunk2D) in cm, one simulation step per control step. The robot is a
dynamic circle pulled by a kinematic control body through a PivotJoint and a GearJoint with
`max_bias = 0` and finite forces (the pattern of pymunk's tank example): the joints impose the
wheel velocities, contacts with the static cylinders stop the robot without it sinking in.

Many arenas run at once. One pymunk Space holds up to `arenas_per_space` arenas laid on a grid
far apart, so objects of different arenas never meet; `pymunk.batch` reads and writes every
body's state in one call. The grid origin is 2**20 cm and the spacing 2**11 cm, so every
coordinate of every arena lies in the same binade [2**20, 2**21): floating-point rounding is
then translation invariant and an arena gives bit-identical trajectories whether it runs alone
or among a thousand others.

Each control step is `substeps` pymunk steps. Chipmunk moves bodies with their current velocity
before it solves the joints, so the first substep after a new command still uses the previous
velocity: a wheel command takes effect after one third of a step (a small actuation lag).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymunk
import pymunk.batch as pb

from .calibration import DEFAULT_CALIBRATION, Calibration
from .interactions import COLOURS, HUES_DEG
from .paper import OBJECT_DIAMETER_CM, OBJECT_HEIGHT_CM, ROBOT_DIAMETER_CM, ROBOT_HEIGHT_CM


@dataclass(frozen=True)
class WorldConfig:
    """Geometry and physics of one arena. Lengths in cm, angles in radians."""

    robot_radius: float = ROBOT_DIAMETER_CM / 2  # robot body: 24 cm diameter (paper)
    robot_height: float = ROBOT_HEIGHT_CM  # robot body height (paper: 14 cm); the camera sits at half of it
    object_radius: float = OBJECT_DIAMETER_CM / 2  # cylinders: 13 cm diameter (paper)
    object_height: float = OBJECT_HEIGHT_CM  # cylinder height (paper: 25 cm)
    robot_mass: float = 1.0  # arbitrary: the joints impose the wheel velocities
    drive_max_force: float = 20.0  # PivotJoint force limit; > mass * 1 cm/step^2, so speeds are met
    turn_max_torque: float = 2000.0  # GearJoint torque limit, ample for the robot's moment
    friction: float = 0.5  # robot-object contact friction
    substeps: int = 3  # physics substeps per control step: impact penetration <= ~0.2 cm (1 gives 1.1 cm)
    solver_iterations: int = 5  # pymunk solver iterations; 5 stops the robot as well as the default 10
    arenas_per_space: int = 1000  # arenas per pymunk Space; ~1,000 was fastest (book/choices.md, World)


# Arena grid: every coordinate in [2**20, 2**21) so rounding is the same in every arena.
_GRID_ORIGIN = 2.0**20 + 2.0**10  # cm; 2**10 keeps x, y >= 2**20 even at slot 0
_GRID_SPACING = 2.0**11  # cm; an episode moves the robot at most 250 cm
_GRID_COLUMNS = 2**8  # arenas per grid row (column index * spacing stays < 2**20)


@dataclass
class Scene:
    """Object layouts of N arenas, in the robot's start frame (robot at the origin facing +x).

    positions: (N, K, 2) object centres [cm]; object 0 is the target.
    hues: (N, K) object hues [rad] (full saturation and value).
    present: (N, K) bool; an absent object is not built and not seen.
    """

    positions: np.ndarray  # (N, K, 2)
    hues: np.ndarray  # (N, K)
    present: np.ndarray  # (N, K) bool

    def __post_init__(self):
        self.positions = np.asarray(self.positions, dtype=np.float64)
        self.hues = np.asarray(self.hues, dtype=np.float64)
        self.present = np.asarray(self.present, dtype=bool)
        n, k = self.hues.shape if self.hues.ndim == 2 else (None, None)
        if n is None or self.positions.shape != (n, k, 2) or self.present.shape != (n, k):
            raise ValueError(
                "Scene needs positions (N, K, 2), hues (N, K) and present (N, K); got "
                f"{self.positions.shape}, {self.hues.shape}, {self.present.shape}"
            )
        if n and not self.present[:, 0].all():
            raise ValueError("object 0 is the target and must be present in every scene")

    def __len__(self) -> int:
        return self.hues.shape[0]

    def subset(self, index) -> "Scene":
        return Scene(self.positions[index], self.hues[index], self.present[index])

    @staticmethod
    def concatenate(scenes: list["Scene"]) -> "Scene":
        return Scene(
            np.concatenate([s.positions for s in scenes]),
            np.concatenate([s.hues for s in scenes]),
            np.concatenate([s.present for s in scenes]),
        )


def colour_hue(colour: str) -> float:
    """Hue of a named object colour [rad]."""
    if colour not in HUES_DEG:
        raise ValueError(f"unknown colour {colour!r}; valid colours: {', '.join(COLOURS)}")
    return float(np.radians(HUES_DEG[colour]))


def single_scene(target_xy, target_colour="cyan", dummy_xy=None, dummy_colour=None) -> Scene:
    """One scene from explicit positions (robot frame, cm) and colour names."""
    positions = np.zeros((1, 2, 2))
    positions[0, 0] = target_xy
    hues = np.array([[colour_hue(target_colour), 0.0]])
    present = np.array([[True, dummy_xy is not None]])
    if dummy_xy is not None:
        positions[0, 1] = dummy_xy
        hues[0, 1] = colour_hue(dummy_colour or "magenta")
    return Scene(positions, hues, present)


_STATE_FIELDS = pb.BodyFields.POSITION | pb.BodyFields.ANGLE | pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_VELOCITY_FIELDS = pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_ROBOT_TYPE, _OBJECT_TYPE = 1, 2  # pymunk collision types


class _SpaceChunk:
    """Up to `arenas_per_space` arenas in one pymunk Space."""

    def __init__(self, scene: Scene, config: WorldConfig):
        n, k = scene.hues.shape
        self.n, self.k = n, k
        self.space = pymunk.Space()  # no gravity: top view
        self.space.iterations = config.solver_iterations
        self.substeps = config.substeps
        slot = np.arange(n)
        self.origin = np.stack(
            [
                _GRID_ORIGIN + (slot % _GRID_COLUMNS) * _GRID_SPACING,
                _GRID_ORIGIN + (slot // _GRID_COLUMNS) * _GRID_SPACING,
            ],
            axis=1,
        )  # (n, 2)
        self.touching = np.zeros((n, k), dtype=bool)  # (n, k) current contacts
        self._shape_slot: dict[pymunk.Shape, tuple[int, int]] = {}
        robots, controls = [], []
        moment = pymunk.moment_for_circle(config.robot_mass, 0.0, config.robot_radius)
        for a in range(n):
            ox, oy = self.origin[a]
            control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            control.position = (ox, oy)
            robot = pymunk.Body(config.robot_mass, moment)
            robot.position = (ox, oy)
            shape = pymunk.Circle(robot, config.robot_radius)
            shape.friction = config.friction
            shape.collision_type = _ROBOT_TYPE
            pivot = pymunk.PivotJoint(control, robot, (0, 0), (0, 0))
            pivot.max_bias = 0.0  # impose velocity only, never pull back to the control body
            pivot.max_force = config.drive_max_force
            gear = pymunk.GearJoint(control, robot, 0.0, 1.0)
            gear.max_bias = 0.0
            gear.max_force = config.turn_max_torque
            self.space.add(control, robot, shape, pivot, gear)
            for j in range(k):
                if not scene.present[a, j]:
                    continue
                px, py = scene.positions[a, j]
                obj = pymunk.Circle(self.space.static_body, config.object_radius, (ox + px, oy + py))
                obj.friction = config.friction
                obj.collision_type = _OBJECT_TYPE
                self.space.add(obj)
                self._shape_slot[obj] = (a, j)
            robots.append(robot)
            controls.append(control)
        self.space.on_collision(_ROBOT_TYPE, _OBJECT_TYPE, begin=self._begin, separate=self._separate)

        # Row of each body in the batch buffers (pymunk's native iteration order).
        buf = pb.Buffer()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp)
        row_of = {int(body_id): r for r, body_id in enumerate(ids)}
        self.robot_rows = np.array([row_of[b.id] for b in robots])  # (n,)
        self.control_rows = np.array([row_of[b.id] for b in controls])  # (n,)
        self.n_bodies = len(ids)
        layout = pb.get_body_layout(_STATE_FIELDS)
        self._stride = layout.float_stride
        self._pos = layout[pb.BodyFields.POSITION][0]
        self._ang = layout[pb.BodyFields.ANGLE][0]
        vel_layout = pb.get_body_layout(_VELOCITY_FIELDS)
        self._vstride = vel_layout.float_stride
        self._vel = vel_layout[pb.BodyFields.VELOCITY][0]
        self._angvel = vel_layout[pb.BodyFields.ANGULAR_VELOCITY][0]
        self._read_buf = pb.Buffer()
        self._write = np.zeros((self.n_bodies, self._vstride))  # (bodies, 3) velocities to write
        self._write_buf = pb.Buffer()
        self._write_buf.set_float_buf(self._write)
        self._state = np.zeros((self.n_bodies, self._stride))

    def _begin(self, arbiter, space, data):
        a, j = self._shape_slot[arbiter.shapes[1]]
        self.touching[a, j] = True

    def _separate(self, arbiter, space, data):
        slot = self._shape_slot.get(arbiter.shapes[1])  # None while the Space is torn down
        if slot is not None:
            self.touching[slot] = False

    def read_state(self) -> np.ndarray:
        """All bodies' [angle, x, y, vx, vy, omega] rows, (bodies, 6)."""
        self._read_buf.clear()
        pb.get_space_bodies(self.space, _STATE_FIELDS, self._read_buf)
        self._state[:] = np.frombuffer(self._read_buf.float_buf(), dtype=np.float64).reshape(
            self.n_bodies, self._stride
        )
        return self._state

    def pose(self) -> np.ndarray:
        """(n, 3) robot x, y [cm] relative to the arena origin and heading [rad]."""
        s = self.read_state()[self.robot_rows]
        return np.stack(
            [s[:, self._pos] - self.origin[:, 0], s[:, self._pos + 1] - self.origin[:, 1], s[:, self._ang]], axis=1
        )

    def step(self, forward: np.ndarray, turn: np.ndarray, heading: np.ndarray) -> None:
        """Drive every robot at speed forward (n,) [cm/step] and turn rate turn (n,) [rad/step]."""
        state = self.read_state()
        self._write[:, 0:2] = state[:, 3:5]  # keep every body's own velocity ...
        self._write[:, 2] = state[:, 5]
        rows = self.control_rows  # ... except the control bodies', which carry the command
        self._write[rows, self._vel] = forward * np.cos(heading)
        self._write[rows, self._vel + 1] = forward * np.sin(heading)
        self._write[rows, self._angvel] = turn
        pb.set_space_bodies(self.space, _VELOCITY_FIELDS, self._write_buf)
        for _ in range(self.substeps):
            self.space.step(1.0 / self.substeps)


class Arenas:
    """N arenas stepped together. The robot starts at the origin of each, facing +x.

    Batched state: `pose` (N, 3) [x, y, heading], `touching` (N, K) contacts with each object.
    """

    def __init__(
        self, scene: Scene, config: WorldConfig = WorldConfig(), calibration: Calibration = DEFAULT_CALIBRATION
    ):
        self.scene = scene
        self.config = config
        self.wheel_separation = calibration.wheel_separation
        per = config.arenas_per_space
        if per < 1 or per > _GRID_COLUMNS**2:
            raise ValueError(f"arenas_per_space must be in 1..{_GRID_COLUMNS**2}, got {per}")
        self._bounds = [(s, min(s + per, len(scene))) for s in range(0, len(scene), per)]
        self._chunks = [_SpaceChunk(scene.subset(slice(s, e)), config) for s, e in self._bounds]
        self.pose = np.concatenate([c.pose() for c in self._chunks]) if self._chunks else np.zeros((0, 3))
        self.steps_taken = 0

    def __len__(self) -> int:
        return len(self.scene)

    @property
    def touching(self) -> np.ndarray:
        """(N, K) bool: the robot is in contact with object k (pymunk collision begin/separate)."""
        return np.concatenate([c.touching for c in self._chunks])

    def step(self, wheel_speeds: np.ndarray) -> np.ndarray:
        """Apply wheel speeds (N, 2) = (vL, vR) [cm/step], clipped to [-1, 1]; return the new pose.

        Differential drive: v = (vL + vR) / 2, omega = (vR - vL) / b.
        """
        speeds = np.clip(np.asarray(wheel_speeds, dtype=np.float64), -1.0, 1.0)
        if speeds.shape != (len(self), 2):
            raise ValueError(f"wheel_speeds must have shape ({len(self)}, 2), got {speeds.shape}")
        forward = 0.5 * (speeds[:, 0] + speeds[:, 1])  # (N,)
        turn = (speeds[:, 1] - speeds[:, 0]) / self.wheel_separation  # (N,)
        for chunk, (s, e) in zip(self._chunks, self._bounds):
            chunk.step(forward[s:e], turn[s:e], self.pose[s:e, 2])
        self.pose = np.concatenate([c.pose() for c in self._chunks])
        self.steps_taken += 1
        return self.pose


def relative_polar(pose: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance r (N, K) [cm] and bearing theta (N, K) [rad, + = left] of objects from robots.

    pose: (N, 3) [x, y, heading]; positions: (N, K, 2).
    """
    d = positions - pose[:, None, :2]  # (N, K, 2)
    r = np.hypot(d[..., 0], d[..., 1])
    theta = wrap_angle(np.arctan2(d[..., 1], d[..., 0]) - pose[:, None, 2])
    return r, theta


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


FIELD_OF_VIEW = np.radians(120.0)  # the retina's horizontal field; objects start fully inside it


def _inside_view(xy: np.ndarray, object_radius: float, field_of_view: float) -> np.ndarray:
    """(M,) bool: a cylinder at xy (M, 2), seen from the start pose, lies fully inside the view."""
    d = np.hypot(xy[:, 0], xy[:, 1])
    half = np.arcsin(np.clip(object_radius / np.maximum(d, 1e-9), 0, 1))
    return np.abs(np.arctan2(xy[:, 1], xy[:, 0])) + half <= field_of_view / 2


def _segment_distance(p: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(M,) distance of points p (M, 2) from the segments from the origin to b (M, 2)."""
    t = np.clip(np.sum(p * b, axis=1) / np.maximum(np.sum(b * b, axis=1), 1e-12), 0.0, 1.0)
    return np.hypot(*(p - t[:, None] * b).T)


def _area_points(rng: np.random.Generator, m: int, cal: Calibration) -> np.ndarray:
    x = rng.uniform(cal.area_near, cal.area_near + cal.area_depth, m)
    y = rng.uniform(-cal.area_width / 2, cal.area_width / 2, m)
    return np.stack([x, y], axis=1)  # (m, 2)


def sample_scenes(
    rng: np.random.Generator,
    target_hues: np.ndarray,
    dummy_hues: np.ndarray,
    calibration: Calibration = DEFAULT_CALIBRATION,
    config: WorldConfig = WorldConfig(),
    field_of_view: float = FIELD_OF_VIEW,
) -> Scene:
    """Random scenes by the placement rules (book/choices.md, World), one per entry of target_hues (N,).

    dummy_hues (N,): the dummy's hue [rad], NaN for a scene with the target alone. Both objects
    lie in the placement area, fully inside the field of view, at least `min_object_distance`
    from the robot, `min_object_gap` apart, and the dummy outside the clear-path corridor
    around the robot-target segment. Deterministic given the generator's state.
    """
    target_hues = np.asarray(target_hues, dtype=np.float64)
    dummy_hues = np.asarray(dummy_hues, dtype=np.float64)
    n = len(target_hues)
    if dummy_hues.shape != (n,):
        raise ValueError(f"dummy_hues must have shape ({n},), got {dummy_hues.shape}")
    has_dummy = ~np.isnan(dummy_hues)
    cal, rad = calibration, config.object_radius
    positions = np.zeros((n, 2, 2))
    pending = np.arange(n)
    for _ in range(10_000):
        if len(pending) == 0:
            break
        m = len(pending)
        target, dummy = _area_points(rng, m, cal), _area_points(rng, m, cal)
        ok = _inside_view(target, rad, field_of_view) & (np.hypot(*target.T) >= cal.min_object_distance)
        dummy_ok = (
            _inside_view(dummy, rad, field_of_view)
            & (np.hypot(*dummy.T) >= cal.min_object_distance)
            & (np.hypot(*(dummy - target).T) >= 2 * rad + cal.min_object_gap)
            & (_segment_distance(dummy, target) >= cal.corridor)
        )
        ok &= dummy_ok | ~has_dummy[pending]
        done = pending[ok]
        positions[done, 0] = target[ok]
        positions[done, 1] = np.where(has_dummy[done, None], dummy[ok], 0.0)
        pending = pending[~ok]
    else:
        raise RuntimeError("scene sampling did not converge: the placement rules admit (almost) no scene")
    hues = np.stack([target_hues, np.where(has_dummy, dummy_hues, 0.0)], axis=1)
    return Scene(positions, hues, np.stack([np.ones(n, dtype=bool), has_dummy], axis=1))
