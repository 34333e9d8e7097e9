"""The simulated robot: the `tailkit.robot.Robot` interface on the pymunk scene, and its setup.

Setup (`simulated_primitive_set`). One robot: the simulated car has the geometry the planner assumes,
`tailkit.primitives.PrimitiveSet` with the paper's system (steering lock 0.30 m, a full wrap circle, the
strike on the steering-lock circle), so any plan from the paper's or the fitted models executes as planned.
Its motion models come from calibration runs (`tailkit.sim.calibration_runs`), as in the paper, one set
per object shape (Sec. VI-D: the cylinder, a square, a triangle, a star): each shape's runs and models
have their own files (`models_file`), and a `SimulatedRobot` moves the object its models were calibrated
with, refusing models of another shape. The free-body check of the pulley itself, independent of the
wrap, is `tailkit.sim.free_body`.

Units: m, s, rad.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from tailkit.command import Command
from tailkit.datafiles import data_file
from tailkit.errors import ModelDataError, TailkitError
from tailkit.motion_models import MotionModels, load_models
from tailkit.primitives import PrimitiveSet
from tailkit.robot import TRACKER_ERROR, TRACKER_HEADING_ERROR, Observation
from tailkit.shapes import check_shape
from tailkit.sim.physical_primitives import DriveRules, PrimitiveDriver, PrimitiveRun
from tailkit.sim.scene import Scene, SimConfig
from tailkit.sim.variability import Variability
from tailkit.system import TailSystem
from tailkit.trajectory import Trajectory
from tailkit.validation import generator
from tailkit.world import World

#: The simulated car's commanded strike speed (m/s). The paper's car struck at "over 1.5 m/s" (Sec. VI-A),
#: and an unregulated car runs up to `Variability.speed` (8 %) below its command as its battery drains, so
#: it is commanded 1.5 / (1 - 0.08) = 1.63 m/s: over 1.5 m/s at any charge. Commanded 1.5 m/s, half the
#: runs under about 1.45 m/s left the tail folded across the circle's centre, and the strike missed (the
#: simulation guide's "The strike").
STRIKE_SPEED = 1.5 / (1.0 - Variability().speed)


def simulated_system(system: TailSystem | None = None) -> TailSystem:
    """The simulated robot's physical parameters: the paper's (or ``system``), the planner's turning radius."""
    return system or TailSystem.paper()


def simulated_primitive_set(models: MotionModels | None = None, system: TailSystem | None = None) -> PrimitiveSet:
    """PrimitiveSet of the simulated robot: the planner's geometry, with ``models`` (default the paper's), and
    the car's strike speed `STRIKE_SPEED`."""
    system = simulated_system(system)
    return PrimitiveSet(system, models or MotionModels.paper(system), strike_speed=STRIKE_SPEED)


def file_stem(shape: str) -> str:
    """Start of a shape's data file names: ``sim`` for the cylinder (its names came first), else ``sim_<shape>``."""
    return "sim" if check_shape(shape) == "cylinder" else f"sim_{shape}"


def models_file(directory: str | os.PathLike, shape: str = "cylinder") -> Path:
    """Where a shape's fitted models live: ``<directory>/sim_models.json``, ``sim_square_models.json``, ..."""
    return Path(directory) / f"{file_stem(shape)}_models.json"


def check_models_shape(models: MotionModels, shape: str, where: str) -> MotionModels:
    """``models`` if they were calibrated with the object ``shape``; else ModelDataError (no silent mix)."""
    if models.shape != check_shape(shape):
        raise ModelDataError(
            f"{where} holds models calibrated with the {models.shape}, not the {shape}: calibrate the {shape} "
            f"(python -m tailkit calibrate --shape {shape}) and use its models"
        )
    return models


def load_sim_models(path: str | os.PathLike | None = None, shape: str | None = None) -> MotionModels:
    """The models fitted to the simulated robot moving ``shape`` (default the cylinder).

    The file is ``path`` or the shape's own in the data folder (`models_file`; see `tailkit calibrate
    --shape`). With ``shape`` given, a file of another shape's models is refused (ModelDataError).
    """
    if path is None:
        own = check_shape(shape or "cylinder")
        path = data_file(models_file(".", own).name)
        if not path.exists():
            raise ModelDataError(
                f"no fitted models of the {own} in {path.parent} ({path.name}); record them with "
                f"python -m tailkit calibrate --shape {own}"
            )
    models = load_models(path, simulated_system())
    return models if shape is None else check_models_shape(models, shape, str(path))


def robot_primitive_set(robot: str, models_path: str | None = None, shape: str | None = None) -> PrimitiveSet:
    """The primitive set of the ``paper``'s robot or the ``simulated`` one, with models from ``models_path``.

    Default models: the paper's (``data/paper_models.json``) for the paper's robot, the fitted ones
    (``data/sim_models.json``, or the ``shape``'s own file, `models_file`) for the simulated robot; any
    model file (e.g. fitted to a real car's runs) can take their place. With ``shape`` given, models of
    another shape are refused; the paper's models are the cylinder's.
    """
    if robot not in ("paper", "simulated"):
        raise TailkitError(f"robot must be 'paper' or 'simulated', got {robot!r}")
    system = simulated_system()  # one robot: the paper's system for both
    if models_path is not None:
        models = load_models(models_path, system)
        return PrimitiveSet(system, models if shape is None else check_models_shape(models, shape, models_path))
    if robot == "paper":
        return PrimitiveSet(system, check_models_shape(MotionModels.paper(system), shape or "cylinder", "the paper"))
    return PrimitiveSet(system, load_sim_models(shape=shape or "cylinder"))


class SimulatedRobot:
    """A `tailkit.robot.Robot` on a pymunk `Scene`, with a tracker that errs like the paper's.

    The robot plans each primitive's motions from the *observed* object pose and its own true pose (it
    follows its paths exactly, as if by perfect odometry); the observed robot pose is what execution sees,
    e.g. as the robot start of a replanning tree.

    Args:
        world: arena and obstacles.
        object_pose, robot_pose: true start poses (3,).
        primitive_set: the robot's geometry (default `simulated_primitive_set()`).
        rng: generator of the tracker's errors (required: same seed, same run).
        tracker_error: half-width of the uniform position error (m); 0 for a perfect tracker.
        heading_error: half-width of the uniform heading error (rad).
        tail: initial chain joints (n_links + 1, 2); default straight behind the robot.
        variability: the physics' spreads (default `Variability()`: the floor, the car's speed and its path
            tracking vary as on the paper's robot), drawn from a generator spawned from ``rng`` so that the
            tracker's draws do not depend on them.
        sim_config, drive_rules: numerical settings and execution rules. The scene's object is the shape
            the models were calibrated with (``primitive_set.models.shape``); a ``sim_config`` with another
            ``object_shape`` is refused (ModelDataError), since those models would predict another object.
    """

    def __init__(
        self,
        world: World,
        object_pose: ArrayLike,
        robot_pose: ArrayLike,
        rng: np.random.Generator,
        primitive_set: PrimitiveSet | None = None,
        tracker_error: float = TRACKER_ERROR,
        heading_error: float = TRACKER_HEADING_ERROR,
        tail: ArrayLike | None = None,
        sim_config: SimConfig | None = None,
        drive_rules: DriveRules | None = None,
        variability: Variability | None = None,
    ) -> None:
        generator(rng)
        for name, v in (("tracker_error", tracker_error), ("heading_error", heading_error)):
            if not np.isfinite(v) or v < 0:
                raise TailkitError(f"{name} must be finite and >= 0, got {v!r}")
        self.primitive_set = primitive_set or simulated_primitive_set()
        self.world, self.rng = world, rng
        self.tracker_error, self.heading_error = float(tracker_error), float(heading_error)
        shape = self.primitive_set.models.shape
        if sim_config is None:
            sim_config = SimConfig(object_shape=shape)
        check_models_shape(self.primitive_set.models, sim_config.object_shape, "the primitive set")
        physics = rng.spawn(1)[0]
        self.scene = Scene(
            self.primitive_set.system, world, object_pose, robot_pose, tail, sim_config, physics, variability
        )
        self.driver = PrimitiveDriver(self.scene, self.primitive_set, drive_rules)
        self.runs: list[PrimitiveRun] = []
        self._last: Observation | None = None

    @property
    def trajectory(self) -> Trajectory:
        """Everything the scene did so far (recorded samples)."""
        return self.driver.trajectory

    def subscribe(self, listener: Callable[[Scene], None]) -> None:
        """Call ``listener(scene)`` at every recorded sample (e.g. a live meshcat view)."""
        self.driver.subscribe(listener)

    def observe(self) -> Observation:
        """True poses plus uniform tracker errors."""
        e = np.array([self.tracker_error, self.tracker_error, self.heading_error])
        obj = self.scene.object_pose + self.rng.uniform(-e, e)
        rob = self.scene.robot_pose + self.rng.uniform(-e, e)
        self._last = Observation(obj, rob, self.scene.time)
        return self._last

    def execute(self, command: Command) -> float:
        """Run one command planned from the latest observed object pose; returns its simulated time (s)."""
        believed = (self._last or self.observe()).object_pose
        run = self.driver.execute(command, believed_object=believed)
        self.runs.append(run)
        self._last = None
        return run.duration

    def stop(self) -> None:
        """Stop the robot (it is stopped between primitives already)."""
        self.scene.stop_robot()
