"""Calibration runs in the simulation, by the protocol of Appendix A.

Each run places the object at a random spot of the arena's middle, the robot at a random pose about a
metre away with its tail in a random (smooth, free) configuration (the paper's "The tail configuration was
not tracked"), draws the physics' variability for the run (floor friction per run and per floor patch,
the car's speed and path-tracking error: `tailkit.sim.variability`), executes one primitive with a random
drag direction phi and rotation direction, and records the object's pose change and the robot's final
pose relative to the object, both in the model frame (`tailkit.calibration`). Every run is appended to
its CSV file as soon as it finishes (flushed to disk), so an interrupted or crashed calibration loses no
finished run, and calling `calibrate` again resumes where it stopped: run k always uses the k-th child
of the seed, so a resumed calibration records what an uninterrupted one would have. A torn final row
(a write cut short) is dropped before resuming (`tailkit.calibration.drop_torn_row`), and a calibration
holds an exclusive lock on its folder (`tailkit.storage.FolderLock`): a second one started on the same
folder is refused at once instead of recording duplicate runs.

U0 runs draw the drag distance d uniformly from the planner's range, [`U0_MIN_DISTANCE`, (L - L_min) / 2],
and record it; U0's model is then fitted as offset + gain * d (`tailkit.calibration.fit_drag_model`),
since the wrap itself moves the object before the drag begins, so the simulated U0 is not proportional
to d (the README gives the measured values).

Each object shape (Sec. VI-D) is calibrated on its own (``shape``, `calibrate_and_fit`): its run files and
models file carry its name (``sim_square_U0.csv``, ``sim_square_models.json``; the cylinder keeps
``sim_U0.csv`` and ``sim_models.json``) and say the shape in their headers; runs of one shape are never
appended to, or fitted with, another's. A setup other than the default one (another tail, robot or
world) is named in the runs' source, so its runs are never appended to the default's or resumed with
them; a file is fitted only as the primitive its header names, and with its first ``n_runs`` runs (the
runs a calibration of ``n_runs`` records). Units: m, s, rad.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, fields, is_dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from tailkit.calibration import MIN_RUNS, append_run, drop_torn_row, fit_drag_model, read_runs
from tailkit.command import Command
from tailkit.errors import ModelDataError, TailkitError
from tailkit.motion_models import MotionModels, Primitive, save_models
from tailkit.primitives import PrimitiveSet
from tailkit.pulley import U0_MIN_DISTANCE
from tailkit.shapes import check_shape
from tailkit.sim.physical_primitives import DriveRules, PrimitiveDriver, PrimitiveRun
from tailkit.sim.robot import file_stem, models_file, simulated_primitive_set
from tailkit.sim.scene import Scene, SimConfig
from tailkit.sim.variability import Variability
from tailkit.storage import FolderLock
from tailkit.validation import FloatArray, integer_at_least
from tailkit.world import World

#: Object positions are drawn from this central square (m) of the arena, so strikes stay inside it.
OBJECT_BOX = 0.6
#: Robot start distance from the object (m).
START_DISTANCE = (0.8, 1.2)
#: Standard deviation of the bend between successive links of a random tail (rad).
TAIL_BEND = 0.25


def runs_file(directory: str | os.PathLike, primitive: Primitive | int | str, shape: str = "cylinder") -> Path:
    """Where the runs of a primitive are recorded: ``<directory>/sim_<U0|U1|U2>.csv`` for the cylinder,
    ``sim_<shape>_<U0|U1|U2>.csv`` for another shape (`tailkit.sim.robot.file_stem`)."""
    return Path(directory) / f"{file_stem(shape)}_{Primitive.parse(primitive).name}.csv"


def random_tail(
    robot: FloatArray,
    obj: FloatArray,
    primitive_set: PrimitiveSet,
    config: SimConfig,
    world: World,
    rng: np.random.Generator,
) -> FloatArray:
    """Joints (n_links + 1, 2) of a smooth random tail behind the robot, clear of the object and walls."""
    n, link = config.n_links, primitive_set.system.L / config.n_links
    rear = robot[:2] - 0.5 * config.robot_size[0] * np.array([np.cos(robot[2]), np.sin(robot[2])])
    keep = primitive_set.system.r + 2 * config.link_radius
    for _ in range(100):
        heading = robot[2] + np.pi + np.cumsum(rng.normal(0.0, TAIL_BEND, n))
        steps = link * np.column_stack([np.cos(heading), np.sin(heading)])
        joints = rear + np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])
        if np.all(np.hypot(*(joints - obj[:2]).T) > keep) and np.all(world.points_free(joints, 0.02)):
            return joints
    raise TailkitError("could not place a random tail clear of the object; is the robot too close to it?")


@dataclass(frozen=True)
class CalibrationSetup:
    """What a calibration runs on: the robot's geometry, world, settings and physical variability."""

    primitive_set: PrimitiveSet
    world: World
    sim_config: SimConfig
    drive_rules: DriveRules
    variability: Variability = Variability()


def one_run(
    setup: CalibrationSetup,
    primitive: Primitive,
    rng: np.random.Generator,
    listener: Callable[[Scene], None] | None = None,
) -> PrimitiveRun:
    """One calibration run from a random start (see the module docstring); ``listener(scene)`` is called at
    every recorded sample (`PrimitiveDriver.subscribe`), e.g. to read contacts (`tailkit.sim.contacts`)."""
    obj = np.r_[rng.uniform(-0.5 * OBJECT_BOX, 0.5 * OBJECT_BOX, 2), rng.uniform(-np.pi, np.pi)]
    bearing = rng.uniform(-np.pi, np.pi)
    dist = rng.uniform(*START_DISTANCE)
    robot = np.r_[obj[:2] + dist * np.array([np.cos(bearing), np.sin(bearing)]), rng.uniform(-np.pi, np.pi)]
    tail = random_tail(robot, obj, setup.primitive_set, setup.sim_config, setup.world, rng)
    scene = Scene(setup.primitive_set.system, setup.world, obj, robot, tail, setup.sim_config, rng, setup.variability)
    phi = rng.uniform(-np.pi, np.pi)
    direction = int(rng.choice([-1, 1]))
    d = (
        rng.uniform(U0_MIN_DISTANCE, setup.primitive_set.system.max_drag_distance)
        if primitive is Primitive.U0
        else None
    )
    command = Command(primitive, phi, direction, d)
    driver = PrimitiveDriver(scene, setup.primitive_set, setup.drive_rules)
    if listener is not None:
        driver.subscribe(listener)
    return driver.execute(command)


def calibrate(
    directory: str | os.PathLike,
    n_runs: int = MIN_RUNS,
    seed: int = 0,
    primitives_to_run: tuple[Primitive | int | str, ...] = (Primitive.U0, Primitive.U1, Primitive.U2),
    setup: CalibrationSetup | None = None,
    progress: bool = True,
    shape: str = "cylinder",
) -> dict[Primitive, Path]:
    """Record ``n_runs`` runs of each primitive into ``directory`` (resuming any runs already there).

    Args:
        directory: where the run files go (`runs_file`).
        n_runs: runs a primitive (at least `tailkit.calibration.MIN_RUNS` for a fit).
        seed: seed of every run's generator (run k of a primitive uses child k).
        primitives_to_run: which primitives to calibrate.
        setup: robot, world and settings; default the simulated robot in the paper's arena.
        progress: show a progress bar over the runs.
        shape: the object (`tailkit.shapes.OBJECT_SHAPES`); a given ``setup``'s ``sim_config`` must hold it.
    Returns:
        The run file of every calibrated primitive.
    Raises:
        FolderInUseError: another calibration holds ``directory``.
        ModelDataError: a run file there holds runs of another shape.
    """
    integer_at_least(n_runs, "n_runs", 1)
    setup = _setup(setup, shape)
    with FolderLock(directory):
        return _record(directory, n_runs, seed, primitives_to_run, setup, progress)


def default_setup(shape: str = "cylinder") -> CalibrationSetup:
    """What `calibrate` runs on by default: the simulated robot in the paper's arena moving ``shape``, with
    the physics' variability (`tailkit.sim.variability.Variability`)."""
    check_shape(shape)
    return CalibrationSetup(simulated_primitive_set(), World.paper(), SimConfig(object_shape=shape), DriveRules())


def _setup(setup: CalibrationSetup | None, shape: str) -> CalibrationSetup:
    """``setup``, or the default one for ``shape``; TailkitError if ``setup`` holds another shape."""
    check_shape(shape)
    if setup is None:
        return default_setup(shape)
    if setup.sim_config.object_shape != shape:
        raise TailkitError(f"shape {shape!r} differs from the setup's object_shape {setup.sim_config.object_shape!r}")
    return setup


def _record(
    directory: str | os.PathLike,
    n_runs: int,
    seed: int,
    primitives_to_run: tuple[Primitive | int | str, ...],
    setup: CalibrationSetup,
    progress: bool,
) -> dict[Primitive, Path]:
    """`calibrate`'s work, with the folder's lock held by the caller."""
    system, shape = setup.primitive_set.system, setup.sim_config.object_shape
    prims = [Primitive.parse(p) for p in primitives_to_run]
    files = {p: runs_file(directory, p, shape) for p in prims}
    source = f"tailkit simulation (pymunk), seed {seed}, turning radius {setup.primitive_set.system.turning_radius} m"
    changed = _changed(setup, _setup(None, shape))
    source += f", setup {'; '.join(changed)}" if changed else ""
    done = {}
    for p, f in files.items():
        if f.exists():
            drop_torn_row(f)
        existing = read_runs(f, system, p) if f.exists() and f.stat().st_size else None
        if existing is not None and existing.shape != shape:
            raise ModelDataError(f"{f} holds runs of the {existing.shape}; this calibration moves the {shape}")
        if existing is not None and existing.source != source:
            raise TailkitError(
                f"{f} holds runs of another calibration ({existing.source!r}); resuming it with {source!r} "
                "would mix them: use another directory or remove the file"
            )
        done[p] = 0 if existing is None else len(existing)
    todo = [(p, k) for p in prims for k in range(done[p], n_runs)]
    children = {p: np.random.SeedSequence([seed, int(p)]).spawn(n_runs) for p in prims}
    for p, k in tqdm(todo, desc="calibration runs", unit="run", disable=not progress):
        run = one_run(setup, p, np.random.default_rng(children[p][k]))
        append_run(files[p], p, run.object_delta, run.robot_relative, source, run.command.d, system, shape)
    return files


def _changed(setup: CalibrationSetup, default: CalibrationSetup) -> list[str]:
    """The settings in which ``setup`` differs from ``default`` ("sim_config.n_links=10"), by their reprs."""
    out = []
    for f in fields(setup):
        a, b = getattr(setup, f.name), getattr(default, f.name)
        if repr(a) == repr(b):
            continue
        sub = (
            [g.name for g in fields(a) if repr(getattr(a, g.name)) != repr(getattr(b, g.name))]
            if is_dataclass(a)
            else []
        )
        names: list[str | None] = list(sub) or [None]
        for name in names:
            value = a if name is None else getattr(a, name)
            label = f.name if name is None else f"{f.name}.{name}"
            out.append(f"{label}={value!r}" if len(repr(value)) <= 40 else label)
    return out


def fit_models(
    files: dict[Primitive, Path],
    primitive_set: PrimitiveSet | None = None,
    min_runs: int = MIN_RUNS,
    n_runs: int | None = None,
) -> MotionModels:
    """Motion models fitted from recorded run files of all three primitives (U0 as offset + gain * d), of
    one object shape (the models' ``shape``); each file must hold its primitive's runs, and with ``n_runs``
    only its first ``n_runs`` runs are fitted."""
    primitive_set = primitive_set or simulated_primitive_set()
    missing = {Primitive.U0, Primitive.U1, Primitive.U2} - set(files)
    if missing:
        raise TailkitError(f"fit_models needs run files of U0, U1 and U2; missing {sorted(p.name for p in missing)}")
    runs = {p: read_runs(f, primitive_set.system, p) for p, f in files.items()}
    runs = {p: r if n_runs is None else r.first(n_runs) for p, r in runs.items()}
    shapes = {p.name: r.shape for p, r in runs.items()}
    if len(set(shapes.values())) != 1:
        raise ModelDataError(f"the run files hold runs of different objects ({shapes}); fit each shape on its own")
    u0 = fit_drag_model(runs[Primitive.U0], primitive_set.system, min_runs)
    u1, u2 = (runs[p].fit(min_runs) for p in (Primitive.U1, Primitive.U2))
    counts = ", ".join(f"{p.name} {len(r)}" for p, r in runs.items())
    shape = runs[Primitive.U0].shape
    return MotionModels(u0, u1, u2, source=f"fitted from simulated runs of the {shape} ({counts})", shape=shape)


def calibrate_and_fit(
    directory: str | os.PathLike, n_runs: int = MIN_RUNS, seed: int = 0, progress: bool = True, shape: str = "cylinder"
) -> tuple[MotionModels, Path]:
    """`calibrate` all three primitives with the object ``shape``, `fit_models`, and save them in the shape's
    models file (`tailkit.sim.robot.models_file`: ``<directory>/sim_models.json`` for the cylinder).

    The folder stays locked from the first run to the saved models (saved atomically).
    """
    if integer_at_least(n_runs, "n_runs", 1) < MIN_RUNS:
        raise TailkitError(f"n_runs must be at least {MIN_RUNS} to fit the models, got {n_runs}")
    setup = _setup(None, shape)
    with FolderLock(directory):
        files = _record(directory, n_runs, seed, tuple(Primitive), setup, progress)
        models = fit_models(files, n_runs=n_runs)
        path = save_models(models_file(directory, shape), models, f"{models.source}, seed {seed}")
    return models, path
