"""The command line: ``python -m tailkit`` or ``tailkit``.

* ``demo`` (the README's main job): the three primitives' predicted object motion, then a particle RRT
  for the paper's scenario (Sec. VI-C: start (-1, 1, 0), goal (1, -1, pi), clockwise rotation) searched
  for the four preferences of Fig. 8; figures and a table.
  It then plans for the simulated robot with the models fitted to it (``data/sim_models.json``) and
  executes the plan in the pymunk simulation with the adjustable + replanning planner, writing the
  executed path as a figure and a self-contained meshcat replay (``replay.html``).
* ``plan``: one plan for a start, a goal and preferences alpha; writes a PNG and a JSON plan.
* ``calibrate``: the calibration runs of Appendix A in the simulation (recorded run by run), the fitted
  models and the table beside the paper's.
* ``experiments``: the experiments of Sec. VI-C in the simulation (Figs. 9-12) and, with ``--figures
  shapes``, Sec. VI-D's other object shapes; trials in parallel processes; figures, a table and a JSON record.

``--shape`` (calibrate, plan, demo, experiments) picks the object: the cylinder (default), a square, a
triangle or a star, each with its own run and models files; models of another shape are refused.

Bad arguments exit with code 2 and a one-line message, never a traceback, and are found before any long
work: seeds, preferences, output folders (created and test-written first), model files, tree files
(validated, see `tailkit.planning.tree.Tree.load`) and the memory a tree of ``--nodes`` would need.
A ``--tree`` file is reused only if it was grown with the same settings and for the same models, system
and world (its content digest, not file names); otherwise a new tree is grown and the file kept, unless
``--overwrite-tree`` (replace it) or ``--strict-tree`` (exit 2 instead). Every JSON file is written
atomically. An error of the machine itself (a full disk, no memory) exits with code 1 and one line;
Ctrl-C exits with code 130 and one line, and a closed pipe on stdout (``tailkit plan | head -1``) is
ignored: the command still writes its files.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np

from tailkit import paper
from tailkit.errors import TailkitError
from tailkit.execution import PLANNERS
from tailkit.motion_models import Primitive
from tailkit.planning.rrt import MODES, NEAREST_RULES, PlannerConfig, check_pose_free, grow_tree
from tailkit.planning.search import GOAL_TERMS, J1_READINGS, J2_READINGS, Plan, Search, check_alpha
from tailkit.planning.tree import Tree, check_tree_memory, inputs_digest
from tailkit.primitives import PrimitiveSet
from tailkit.shapes import OBJECT_SHAPES
from tailkit.storage import check_output_file, check_writable_folder, read_json, write_json
from tailkit.world import SCENARIOS, World, scenario


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"a seed is an integer >= 0, got {text!r}")
    return value


def _angle(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an angle in rad, got {text!r}") from None
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite angle in rad, got {text!r}")
    return value


def _primitives(text: str) -> tuple[Primitive, ...]:
    try:
        return tuple(Primitive.parse(t) for t in text.split(","))
    except TailkitError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def demo_table(primitive_set: PrimitiveSet, phi: float, direction: int, n: int, rng: np.random.Generator) -> list[dict]:
    """One row a primitive: mean and spread of the predicted object motion (from samples) and the time."""
    start = np.asarray(paper.START)
    robot = start - np.array([0.6 * np.cos(phi), 0.6 * np.sin(phi), 0.0])
    robot[2] = phi
    rows = []
    for p in Primitive:
        samples = primitive_set.model(p).sample(start, phi, n, rng, direction)
        step = np.hypot(*(samples[:, :2] - start[:2]).T)
        motions = primitive_set.motions(primitive_set.command(p, phi, direction), start, robot)
        rows.append(
            {
                "primitive": p.name,
                "samples": samples,
                "motions": motions,
                "travel_m": float(step.mean()),
                "travel_sd_m": float(step.std()),
                "rotation_rad": float(primitive_set.model(p).displacement_mean(phi, direction)[2]),
                "time_s": motions.time,
                "m_per_s": float(step.mean()) / motions.time,
            }
        )
    return rows


def _print_primitives(rows: list[dict]) -> None:
    print(f"{'primitive':<10}{'travel (m)':>12}{'sd (m)':>9}{'rotation (rad)':>16}{'time (s)':>10}{'m/s':>8}")
    for r in rows:
        print(
            f"{r['primitive']:<10}{r['travel_m']:>12.3f}{r['travel_sd_m']:>9.3f}{r['rotation_rad']:>16.3f}"
            f"{r['time_s']:>10.2f}{r['m_per_s']:>8.3f}"
        )


def _print_plans(plans: Sequence[Plan], notes: Sequence[str] = ()) -> None:
    print(
        f"{'alpha1':>9}{'alpha2':>8}{'alpha3':>8}{'U0':>5}{'U1':>5}{'U2':>5}{'time (s)':>10}{'J1':>10}"
        f"{'J2':>8}{'J3':>7}{'final spread (m)':>18}  {'paper' if notes else ''}"
    )
    for i, p in enumerate(plans):
        c = p.counts
        print(
            f"{p.alpha[0]:>9.5f}{p.alpha[1]:>8.4f}{p.alpha[2]:>8.3f}{c['U0']:>5}{c['U1']:>5}{c['U2']:>5}"
            f"{p.time:>10.1f}{p.costs['J1']:>10.0f}{p.costs['J2']:>8.3f}{p.costs['J3']:>7.3f}"
            f"{p.spread[-1]:>18.3f}  {notes[i] if i < len(notes) else ''}"
        )


def _tree_request(args: argparse.Namespace, world: World, primitive_set: PrimitiveSet, start: np.ndarray) -> dict:
    """What to do with ``--tree``, decided before any planning: load it, or grow a tree and save it or not.

    A tree holds its models' predictions, so it is reused only for the same settings and the same content
    of models, system and world (`tailkit.planning.tree.inputs_digest`), whatever the models file is called.
    """
    config = PlannerConfig(
        n_nodes=args.nodes,
        n_particles=args.particles,
        mode=args.mode,
        allowed=args.primitives,
        directions=tuple(args.directions),
        nearest=args.nearest,
    )
    want = {
        "config": config.to_dict(),
        "start": start.tolist(),
        "seed": args.seed,
        "scenario": args.scenario,
        "inputs": inputs_digest(primitive_set, world),
    }
    request = {"config": config, "want": want, "path": None, "load": False, "save": False}
    if not args.tree:
        return request
    path = request["path"] = Path(args.tree)
    check_writable_folder(path.parent, "--tree's folder")
    if (path.exists() or path.is_symlink()) and not path.is_file():  # a folder or a FIFO: not read, not replaced
        raise TailkitError(f"--tree {path} exists and is not a regular file; give the path of an .npz file")
    request["save"] = True
    if not path.exists():
        return request
    try:
        meta = Tree.read_meta(path)
    except TailkitError as exc:
        if not args.overwrite_tree:
            raise TailkitError(f"{exc} (pass --overwrite-tree to replace the file)") from None
        print(f"{exc}; growing a new tree to replace it (--overwrite-tree)")
        return request
    # Compared as JSON text: True is not 1 and 3000.0 is not 3000 here, as they are not in the file.
    differ = [k for k, v in want.items() if json.dumps(meta.get(k), sort_keys=True) != json.dumps(v, sort_keys=True)]
    if not differ:
        request.update(load=True, save=False)
        return request
    what = f"{path} was grown with other settings ({', '.join(differ)} differ)"
    if args.strict_tree:
        raise TailkitError(f"{what}; --strict-tree asks to fail (drop it to grow a new tree)")
    request["save"] = args.overwrite_tree
    keep = (
        "it will be replaced (--overwrite-tree)"
        if args.overwrite_tree
        else "the file is kept (--overwrite-tree replaces it)"
    )
    print(f"{what}: growing a new tree; {keep}")
    return request


def _tree(
    args: argparse.Namespace, world: World, primitive_set: PrimitiveSet, start: np.ndarray, request: dict
) -> Tree:
    """The tree `_tree_request` decided on: loaded, or grown (and saved if it said so)."""
    path = request["path"]
    if request["load"]:
        tree = Tree.load(path, world, primitive_set)  # its states and steps checked against both
        print(f"loaded tree {path} ({len(tree)} vertices, {_megabytes(path)})")
        return tree
    _compile_planner(world, primitive_set, start, request["config"])
    tree = grow_tree(start, world, primitive_set, request["config"], np.random.default_rng(args.seed))
    tree.meta.update({k: request["want"][k] for k in ("seed", "scenario")})
    tree.meta.update(robot=getattr(args, "robot", "paper"), models=getattr(args, "models", None))
    if request["save"]:
        tree.save(path)
        print(f"tree saved to {path} ({_megabytes(path)})")
    return tree


def _megabytes(path: Path) -> str:
    size = path.stat().st_size / 1e6
    return f"{size:.0f} MB" if size >= 10 else f"{size:.1f} MB"


#: Vertices of the throw-away tree that compiles the planner's kernels before the real tree's progress bar.
COMPILE_NODES = 64


def _compile_planner(world: World, primitive_set: PrimitiveSet, start: np.ndarray, config: PlannerConfig) -> None:
    """Grow a tiny tree first, so numba compiles (or loads from its cache) every planner kernel before the
    progress bar starts: compiling inside the bar's first step made it estimate hours."""
    t0 = time.perf_counter()
    print("compiling the planner's numba kernels (loaded from numba's cache after the first run) ...", flush=True)
    small = dataclasses.replace(config, n_nodes=min(config.n_nodes, COMPILE_NODES))
    grow_tree(start, world, primitive_set, small, np.random.default_rng(0), progress=False)
    print(f"kernels ready in {time.perf_counter() - t0:.1f} s", flush=True)


def _check_tree_args(args: argparse.Namespace, outputs: Sequence[str]) -> Path:
    """The checks every tree-growing command makes first: the tree's memory, the output folder and the
    files it will write there."""
    check_tree_memory(args.nodes, args.particles)
    out = check_writable_folder(args.out, "--out")
    for name in outputs:
        check_output_file(out / name, "output file")
    return out


def _figure_plans(plans, titles, primitive_set, world, goal, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tailkit.viz import plots

    fig, axes = plt.subplots(1, len(plans), figsize=(6 * len(plans), 5.5), squeeze=False)
    for ax, plan, title in zip(axes[0], plans, titles, strict=True):
        plots.plot_plan(plan, primitive_set, world, ax, goal=goal)
        ax.set_title(title, fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    print(f"figure written to {path}")


def _demo(args: argparse.Namespace) -> int:
    # Said before the imports and checks below, which take seconds on a loaded machine.
    print(
        f"tailkit demo: the primitives, Fig. 8's plans in a {args.nodes}-vertex tree and one simulated run; "
        f"output in {args.out}",
        flush=True,
    )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tailkit.sim.robot import robot_primitive_set
    from tailkit.viz import plots

    out = _check_tree_args(
        args, ("primitives.png", "fig8_plans.png", "fig8_plans.json", "execution.png", "replay.html")
    )
    check_alpha(args.execute_alpha)
    executed = robot_primitive_set("simulated", shape=args.shape)  # the shape's models, before any long work
    primitive_set = PrimitiveSet.paper()
    world = scenario(args.scenario)
    start, goal = np.asarray(paper.START), np.asarray(paper.GOAL)
    request = _tree_request(args, world, primitive_set, start)
    rng = np.random.default_rng(args.seed)
    rows = demo_table(primitive_set, 0.0, -1, 500, rng)
    print(f"Predicted object motion of one primitive from {paper.START}, phi = 0, clockwise (500 samples)")
    _print_primitives(rows)
    fig, axes = plt.subplots(1, 3, figsize=(15, 5), sharex=True, sharey=True)
    for ax, r in zip(axes, rows, strict=True):
        plots.plot_world(world, ax)
        plots.plot_motions(r["motions"], ax)
        plots.plot_samples(r["samples"], ax, color=plots.PRIMITIVE_COLOURS[r["primitive"]])
        plots.plot_object(paper.START, primitive_set.system.r, ax)
        ax.set_title(f"{r['primitive']}: {r['travel_m']:.2f} m in {r['time_s']:.1f} s")
        ax.set_xlim(-2.0, 1.0)
        ax.set_ylim(-0.2, 2.2)
    axes[0].legend(loc="lower left", fontsize=8)
    fig.savefig(out / "primitives.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    print(f"figure written to {out / 'primitives.png'}\n")

    tree = _tree(args, world, primitive_set, start, request)
    search = Search(tree, goal, goal_term=args.goal_term, j1=args.j1, j2=args.j2)
    plans = [search.plan([a1, 1.0 - a1, 0.0]) for a1 in paper.FIG8_ALPHA1]
    print(f"\nFig. 8: plans from {paper.START} to (1, -1, pi) in a tree of {len(tree)} vertices")
    _print_plans(plans, paper.FIG8_PAPER)
    titles = [f"alpha1 = {a}: {p.counts} in {p.time:.0f} s" for a, p in zip(paper.FIG8_ALPHA1, plans, strict=True)]
    _figure_plans(plans, titles, primitive_set, world, goal, out / "fig8_plans.png")
    write_json(out / "fig8_plans.json", [p.to_dict() for p in plans])
    _execute(args, out, executed)
    return 0


def _execute(args: argparse.Namespace, out: Path, primitive_set: PrimitiveSet) -> None:
    """Plan for the simulated robot with its fitted models (of ``--shape``'s object) and execute the plan in
    the simulation with that object."""
    import matplotlib.pyplot as plt

    from tailkit.execution import ClosedLoopSettings, ExecutionInterrupted, final_error
    from tailkit.paper.experiments import Trial, execute_trial, make_plan, trial_robot
    from tailkit.sim.robot import models_file
    from tailkit.viz import plots
    from tailkit.viz.meshcat_view import MeshcatView, trajectory_frames

    world = scenario(args.scenario)
    alpha = check_alpha(args.execute_alpha)
    config = PlannerConfig(
        n_nodes=args.nodes, n_particles=args.particles, directions=tuple(args.directions), nearest=args.nearest
    )
    print(
        f"\nSimulated robot with the {args.shape}: a tree of {args.nodes} vertices with its fitted models "
        f"(data/{models_file('.', args.shape).name})"
    )
    plan = make_plan(primitive_set, alpha, world, config, args.seed)
    _print_plans([plan])
    trial = Trial(
        args.scenario, "demo", args.planner, args.seed, plan, primitive_set, world, config, ClosedLoopSettings()
    )
    robot = trial_robot(trial)
    try:
        result, stopped = execute_trial(trial, robot), ""
    except ExecutionInterrupted as exc:  # the partial run is shown, not lost
        result, stopped = exc.result, f"; interrupted: {exc}"
    final = robot.scene.object_pose
    print(
        f"executed ({args.planner}): {result.counts} in {result.time:.1f} s simulated, {result.replans} replans; "
        f"the object ends {final_error(result, final):.3f} m from the goal{stopped}"
    )
    fig, ax = plt.subplots(figsize=(7, 6))
    plots.plot_execution(result.plans[0], robot.trajectory, primitive_set, world, ax, goal=paper.GOAL)
    ax.set_title(f"{args.planner}: {final_error(result, final):.2f} m from the goal in {result.time:.0f} s")
    fig.savefig(out / "execution.png", dpi=100, bbox_inches="tight")
    plt.close(fig)
    cfg = robot.scene.config
    size = (*cfg.robot_size, 0.08)
    with MeshcatView(world, primitive_set.system, cfg.n_links, robot_size=size, object_shape=cfg.object_shape) as view:
        view.animate(trajectory_frames(robot.trajectory), fps=20, play=False)
        view.export_html(out / "replay.html")
    print(f"figure written to {out / 'execution.png'}, 3-D replay to {out / 'replay.html'}")


def _calibrate(args: argparse.Namespace) -> int:
    from tailkit.calibration import model_table
    from tailkit.datafiles import data_dir
    from tailkit.motion_models import MotionModels
    from tailkit.sim.calibration_runs import calibrate_and_fit
    from tailkit.sim.robot import simulated_system

    out = check_writable_folder(data_dir() if args.out is None else args.out, "--out")
    models, path = calibrate_and_fit(out, args.runs, args.seed, shape=args.shape)
    print(f"fitted models of the {args.shape} written to {path}\n")
    print(model_table({"paper": MotionModels.paper(simulated_system()), "simulated": models}))
    return 0


def _experiments(args: argparse.Namespace) -> int:
    import matplotlib

    from tailkit.provenance import stamp

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tailkit.paper import experiments as ex
    from tailkit.sim.robot import robot_primitive_set
    from tailkit.viz import plots

    check_tree_memory(args.nodes, PlannerConfig().n_particles)
    out = check_writable_folder(args.out, "--out")
    check_output_file(out / "experiments.json", "output file")
    if args.record:
        check_output_file(args.record, "--record")
    # Every shape's models are loaded first, so a missing or mismatched file stops the command at once.
    primitive_set = robot_primitive_set("simulated", shape=args.shape)
    shape_sets = [robot_primitive_set("simulated", shape=s) for s in OBJECT_SHAPES] if "shapes" in args.figures else []
    make = {
        "fig9": lambda: ex.fig9_trials(primitive_set, args.nodes, args.trials, args.seed),
        "fig12": lambda: ex.fig12_trials(primitive_set, args.nodes, args.trials, args.seed),
        "shapes": lambda: ex.shape_trials(
            shape_sets, args.nodes, args.trials, args.seed, columns=args.columns or ex.SHAPE_COLUMNS
        ),
    }
    record: dict = {}
    # --record keeps the parts of an existing record that this run does not redo (each part has its stamp).
    kept = read_json(args.record, "--record") if args.record and Path(args.record).exists() else {}
    if not isinstance(kept, dict):
        raise TailkitError(f"--record {args.record} is not an experiments record (a JSON object of its parts)")
    records = {out / "experiments.json": {}, **({Path(args.record): kept} if args.record else {})}
    for name in dict.fromkeys(args.figures):
        trials = make[name]()
        results = ex.run_trials(trials, max_workers=args.workers)
        summaries = ex.summarize(trials, results)
        print(f"\n{name}:\n{ex.summary_table(summaries)}")
        record[name] = ex.shape_record(trials, results) if name == "shapes" else ex.results_to_dict(summaries, results)
        record[name]["recorded"] = stamp()  # date, commit and machine of the run
        if name == "shapes":
            print(f"\n{ex.shape_table(record[name])}")
        for path, base in records.items():  # after each part, so a later failure keeps the finished one
            write_json(path, {**base, **record})
        fig = plots.plot_trials(trials, results, primitive_set, paper.GOAL)
        fig.savefig(out / f"{name}_trials.png", dpi=80, bbox_inches="tight")
        plt.close(fig)
        fig = plots.plot_summary(summaries)
        fig.savefig(out / f"{name}_summary.png", dpi=90, bbox_inches="tight")
        plt.close(fig)
    print(f"\nfigures and the record written to {', '.join(map(str, [out, *list(records)[1:]]))}")
    return 0


def _plan(args: argparse.Namespace) -> int:
    from tailkit.sim.robot import robot_primitive_set

    out = _check_tree_args(args, ("plan.png", "plan.json"))
    primitive_set = robot_primitive_set(args.robot, args.models, args.shape)
    world = scenario(args.scenario)
    alpha = check_alpha(args.alpha)
    start = check_pose_free(world, args.start, primitive_set.system.r, "start")
    goal = check_pose_free(world, args.goal, primitive_set.system.r, "goal")
    tree = _tree(args, world, primitive_set, start, _tree_request(args, world, primitive_set, start))
    plan = Search(tree, goal, goal_term=args.goal_term, j1=args.j1, j2=args.j2).plan(alpha)
    _print_plans([plan])
    print(
        f"{'step':>4} {'primitive':>9} {'phi (rad)':>10} {'dir':>4} {'time (s)':>9} {'spread (m)':>11}  predicted state"
    )
    for i, c in enumerate(plan.commands):
        print(
            f"{i + 1:>4} {c.primitive.name:>9} {c.phi:>10.3f} {c.direction:>4} {plan.times[i]:>9.2f} "
            f"{plan.spread[i + 1]:>11.3f}  {np.round(plan.states[i + 1], 3).tolist()}"
        )
    _figure_plans(
        [plan], [f"alpha = {np.round(alpha, 5).tolist()}: {plan.counts}"], primitive_set, world, goal, out / "plan.png"
    )
    write_json(out / "plan.json", plan.to_dict())
    print(f"plan written to {out / 'plan.json'}")
    return 0


def _search_options(p: argparse.ArgumentParser) -> None:
    """NEAREST's rule and the search's readings of J1 and J2; the defaults are tailkit's (docs: decisions)."""
    nearest = PlannerConfig.nearest
    p.add_argument("--nearest", choices=NEAREST_RULES, default=nearest, help=f"NEAREST rule (default {nearest})")
    for flag, choices, what in (
        ("--goal-term", GOAL_TERMS, "where J2's goal term counts"),
        ("--j1", J1_READINGS, "what J1 counts of each primitive's motions"),
        ("--j2", J2_READINGS, "how J2 reads Pr(X_oi)"),
    ):
        p.add_argument(flag, choices=choices, default=choices[0], help=f"{what} (default {choices[0]})")


def _tree_options(p: argparse.ArgumentParser, nodes: int) -> None:
    p.add_argument("--scenario", choices=SCENARIOS, default="open", help="world: open arena or Fig. 12 obstacle")
    p.add_argument("--nodes", type=_positive_int, default=nodes, help=f"tree vertices (default {nodes})")
    p.add_argument("--particles", type=_positive_int, default=64, help="particles a vertex (default 64)")
    p.add_argument("--mode", choices=MODES, default="adjustable", help="particle propagation (default adjustable)")
    p.add_argument(
        "--primitives",
        type=_primitives,
        default=tuple(Primitive),
        help="comma-separated primitives the tree may use (default U0,U1,U2)",
    )
    p.add_argument(
        "--directions",
        type=int,
        nargs="+",
        choices=(1, -1),
        default=[-1],
        help="rotation directions: -1 clockwise (the paper's), 1 counterclockwise (default -1)",
    )
    _search_options(p)
    p.add_argument("--seed", type=_seed, default=0, help="seed of the random generator (default 0)")
    p.add_argument(
        "--tree",
        default=None,
        help="npz file: load the tree from it if it was grown with the same settings, models, system and world; "
        "else grow one (saved there if the file does not exist yet)",
    )
    p.add_argument(
        "--overwrite-tree", action="store_true", help="replace a --tree file grown with other settings or corrupt"
    )
    p.add_argument(
        "--strict-tree", action="store_true", help="exit (code 2) if the --tree file was grown with other settings"
    )
    p.add_argument("--out", default="out", help="folder for figures and JSON (default ./out)")


def _shape_option(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--shape", choices=OBJECT_SHAPES, default="cylinder", help=f"{what} (default cylinder)")


def _alpha_option(p: argparse.ArgumentParser, flag: str, default: list[float], what: str) -> None:
    p.add_argument(
        flag,
        type=float,
        nargs="+",
        default=default,
        metavar="A",
        help=f"{what}: alpha1 alpha2 [alpha3] (time, accuracy, safety); alpha3 = 1 - alpha1 - alpha2 "
        f"(default {' '.join(map(str, default))})",
    )


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage block): ``tailkit plan: error: ...``."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _sweep(args: argparse.Namespace) -> int:
    from tailkit.paper import sweep

    # Every task, the output file, the tree's memory and the scheduler's address are checked here, and the
    # results file is locked, before a cluster starts.
    tasks = sweep.sweep_tasks(
        args.figures,
        range(args.seed, args.seed + args.seeds),
        n_nodes=args.nodes,
        n_particles=args.particles,
        **{k: getattr(args, k) for k in ("nearest", "goal_term", "j1", "j2")},
    )
    check_tree_memory(args.nodes, args.particles)
    check_output_file(args.out, "--out")
    sweep.read_results(args.out)  # a corrupt results file is reported now, not after the cluster starts
    if args.scheduler is not None:
        sweep.check_scheduler_address(args.scheduler)
    with sweep.results_lock(args.out), sweep.dask_executor(args.scheduler, args.workers) as executor:
        records = sweep.run_sweep(tasks, args.out, executor, lock=False)
    failed = len(tasks) - len(records)
    print(sweep.frequency_table(records))
    if failed:
        print(f"{failed} task(s) failed; their errors are in {args.out}; run the same command again to retry them")
    return 1 if failed else 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m tailkit``."""
    parser = _Parser(prog="tailkit", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="primitives and the Fig. 8 plans for the paper's scenario")
    _tree_options(demo, 250_000)
    _alpha_option(demo, "--execute-alpha", [0.0002, 0.9998], "preferences of the plan executed in the simulation")
    demo.add_argument(
        "--planner", choices=PLANNERS, default="replanning", help="closed-loop planner (default replanning)"
    )
    _shape_option(demo, "the object the simulated robot plans for (with its fitted models) and moves")
    demo.set_defaults(func=_demo)
    cal = sub.add_parser("calibrate", help="calibration runs in the simulation and the fitted models")
    cal.add_argument("--runs", type=_positive_int, default=30, help="runs a primitive (default 30, at least 10)")
    cal.add_argument("--seed", type=_seed, default=0, help="seed of the runs (default 0)")
    _shape_option(cal, "the object calibrated (its own run and models files)")
    cal.add_argument(
        "--out",
        default=None,
        help="folder for the run files and sim_models.json (default: the data folder tailkit reads, $TAILKIT_DATA "
        "or the package's data/)",
    )
    cal.set_defaults(func=_calibrate)
    exp = sub.add_parser("experiments", help="the experiments of Sec. VI-C (Figs. 9-12) in the simulation")
    exp.add_argument(
        "--figures",
        nargs="+",
        choices=("fig9", "fig12", "shapes"),
        default=["fig9", "fig12"],
        help="which experiments: Figs. 9-11, Fig. 12, and/or 'shapes' (Sec. VI-D: Fig. 9's U1-only and U1 + U2 columns "
        "with the adjustable planner for every object shape, each with its own fitted models) (default fig9 fig12)",
    )
    _shape_option(exp, "the object of fig9 and fig12 (with its fitted models)")
    exp.add_argument(
        "--columns",
        nargs="+",
        choices=list(paper.FIG9_PREFERENCES),
        default=None,
        help="the Fig. 9 columns of the 'shapes' experiment (default U1-only U1+U2)",
    )
    exp.add_argument("--trials", type=_positive_int, default=10, help="trials a preference and planner (default 10)")
    exp.add_argument("--nodes", type=_positive_int, default=250_000, help="vertices of each tree (default 250000)")
    exp.add_argument("--workers", type=_positive_int, default=None, help="processes (default: one a core)")
    exp.add_argument("--seed", type=_seed, default=0, help="seed (default 0)")
    exp.add_argument("--out", default="out/experiments", help="folder for figures and JSON")
    exp.add_argument("--record", default=None, help="also write the JSON record here (e.g. data/sim_experiments.json)")
    exp.set_defaults(func=_experiments)
    plan = sub.add_parser("plan", help="plan a sequence of primitives from a start to a goal")
    for name, pose, shown in (("start", paper.START, "(-1, 1, 0)"), ("goal", paper.GOAL, "(1, -1, pi)")):
        plan.add_argument(
            f"--{name}",
            type=_angle,
            nargs=3,
            default=list(pose),
            metavar=("X", "Y", "THETA"),
            help=f"object {name} pose (m, m, rad); default the paper's {shown}",
        )
    _alpha_option(plan, "--alpha", [0.0001, 0.9999], "preferences of the plan")
    plan.add_argument(
        "--robot",
        choices=("paper", "simulated"),
        default="paper",
        help="whose geometry and models: the paper's robot (default) or the simulated one",
    )
    plan.add_argument(
        "--models", default=None, help="motion-model file to plan with (e.g. fitted ones); default the robot's own"
    )
    plan.add_argument(
        "--shape",
        choices=OBJECT_SHAPES,
        default=None,
        help="object shape: the simulated robot plans with that shape's fitted models (data/sim_<shape>_models.json); "
        "a --models file must hold that shape's (default: the cylinder, or whatever --models holds)",
    )
    _tree_options(plan, 50_000)
    plan.set_defaults(func=_plan)
    sw = sub.add_parser("sweep", help="seed sweeps of Fig. 8 and Fig. 12 on Dask (resumable JSON lines)")
    sw.add_argument("--figures", nargs="+", choices=("fig8", "fig12"), default=["fig8", "fig12"], help="figures")
    sw.add_argument(
        "--seeds",
        type=_positive_int,
        default=20,
        help="seeds a figure (default 20: 0-9, where the readings were chosen, and 10-19)",
    )
    sw.add_argument("--seed", type=_seed, default=0, help="first seed (default 0)")
    sw.add_argument("--nodes", type=_positive_int, default=250_000, help="vertices a tree (default 250000)")
    sw.add_argument("--particles", type=_positive_int, default=64, help="particles a vertex (default 64)")
    _search_options(sw)
    sw.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler (default: a LocalCluster)")
    sw.add_argument("--workers", type=_positive_int, default=None, help="LocalCluster workers (default: one a core)")
    sw.add_argument("--out", default="out/sweep.jsonl", help="JSON-lines results, appended and resumed")
    sw.set_defaults(func=_sweep)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for bad arguments or input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    stdout = sys.stdout
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning
        sys.stdout = _PipeSafe(stdout) if stdout is not None else None  # None: stdout closed (``>&-``)
        try:
            return args.func(args)
        except TailkitError as exc:
            print(f"tailkit: error: {exc}", file=sys.stderr)
            return 2
        except (OSError, MemoryError) as exc:  # the machine's, not the input's: a full disk, memory taken by others
            print(f"tailkit: error: {type(exc).__name__}: {exc}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print("tailkit: interrupted", file=sys.stderr)
            return 130
        finally:
            if sys.stdout is not None:
                sys.stdout.flush()  # a closed pipe is found here at the latest, not in the interpreter's exit
            sys.stdout = stdout


class _PipeSafe:
    """stdout that keeps going when its reader has gone (``| head -1``): the rest of the output is dropped,
    the command still writes its files."""

    def __init__(self, stream) -> None:
        self._stream = stream
        self._broken = False

    def write(self, text: str) -> int:
        if not self._broken:
            try:
                self._stream.write(text)
            except BrokenPipeError:
                self._drop()
        return len(text)

    def flush(self) -> None:
        if not self._broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._drop()

    def _drop(self) -> None:
        # Later writes (and the interpreter's flush at exit) go to the null device, not to the closed pipe.
        self._broken = True
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
            os.close(devnull)
        except (OSError, ValueError, AttributeError):
            pass

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings (e.g. a torn run row dropped) as one line each, like the errors."""
    print(f"tailkit: warning: {message}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
