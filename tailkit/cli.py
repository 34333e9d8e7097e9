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
* ``experiments``: the experiments of Sec. VI-C in the simulation (Figs. 9-12), trials in parallel
  processes; figures, a table and a JSON record.

Bad arguments exit with code 2 and a one-line message, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tailkit import paper
from tailkit.errors import TailkitError
from tailkit.execution import PLANNERS
from tailkit.motion_models import Primitive
from tailkit.planning.rrt import MODES, PlannerConfig, check_pose_free, grow_tree
from tailkit.planning.search import Plan, Search, check_alpha
from tailkit.planning.tree import Tree
from tailkit.primitives import PrimitiveSet
from tailkit.world import SCENARIOS, World, scenario


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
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


def _tree(args: argparse.Namespace, world: World, primitive_set: PrimitiveSet, start: np.ndarray) -> Tree:
    """Load ``--tree`` if it exists and was grown with the same settings, else grow (and save) one."""
    config = PlannerConfig(
        n_nodes=args.nodes,
        n_particles=args.particles,
        mode=args.mode,
        allowed=args.primitives,
        directions=tuple(args.directions),
    )
    path = Path(args.tree) if args.tree else None
    # A tree holds its models' predictions: it is only reused for the same robot and models.
    want = {
        "config": config.to_dict(),
        "start": start.tolist(),
        "seed": args.seed,
        "scenario": args.scenario,
        "robot": getattr(args, "robot", "paper"),
        "models": getattr(args, "models", None),
        "turning_radius": primitive_set.system.turning_radius,
    }
    if path is not None and path.exists():
        tree = Tree.load(path)
        if all(tree.meta.get(k) == v for k, v in want.items()):
            print(f"loaded tree {path} ({len(tree)} vertices)")
            return tree
        print(f"{path} was grown with other settings; growing a new tree")
    tree = grow_tree(start, world, primitive_set, config, np.random.default_rng(args.seed))
    tree.meta.update({k: want[k] for k in ("seed", "scenario", "robot", "models", "turning_radius")})
    if path is not None:
        tree.save(path)
        print(f"tree saved to {path}")
    return tree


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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tailkit.viz import plots

    out = Path(args.out)
    primitive_set = PrimitiveSet.paper()
    world = scenario(args.scenario)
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
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "primitives.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    print(f"figure written to {out / 'primitives.png'}\n")

    start, goal = np.asarray(paper.START), np.asarray(paper.GOAL)
    tree = _tree(args, world, primitive_set, start)
    search = Search(tree, goal)
    plans = [search.plan([a1, 1.0 - a1, 0.0]) for a1 in paper.FIG8_ALPHA1]
    print(f"\nFig. 8: plans from {paper.START} to (1, -1, pi) in a tree of {len(tree)} vertices")
    _print_plans(plans, paper.FIG8_PAPER)
    titles = [f"alpha1 = {a}: {p.counts} in {p.time:.0f} s" for a, p in zip(paper.FIG8_ALPHA1, plans, strict=True)]
    _figure_plans(plans, titles, primitive_set, world, goal, out / "fig8_plans.png")
    (out / "fig8_plans.json").write_text(json.dumps([p.to_dict() for p in plans], indent=1))
    _execute(args, out)
    return 0


def _execute(args: argparse.Namespace, out: Path) -> None:
    """Plan for the simulated robot with its fitted models and execute the plan in the simulation."""
    import matplotlib.pyplot as plt

    from tailkit.execution import ClosedLoopSettings, final_error
    from tailkit.experiments import Trial, execute_trial, make_plan, trial_robot
    from tailkit.sim.robot import robot_primitive_set
    from tailkit.viz import plots
    from tailkit.viz.meshcat_view import MeshcatView, trajectory_frames

    primitive_set = robot_primitive_set("simulated")
    world = scenario(args.scenario)
    alpha = check_alpha(args.execute_alpha)
    config = PlannerConfig(n_nodes=args.nodes, n_particles=args.particles, directions=tuple(args.directions))
    print(f"\nSimulated robot: a tree of {args.nodes} vertices with its fitted models (data/sim_models.json)")
    plan = make_plan(primitive_set, alpha, world, config, args.seed)
    _print_plans([plan])
    trial = Trial(
        args.scenario, "demo", args.planner, args.seed, plan, primitive_set, world, config, ClosedLoopSettings()
    )
    robot = trial_robot(trial)
    result = execute_trial(trial, robot)
    final = robot.scene.object_pose
    print(
        f"executed ({args.planner}): {result.counts} in {result.time:.1f} s simulated, {result.replans} replans; "
        f"the object ends {final_error(result, final):.3f} m from the goal"
    )
    fig, ax = plt.subplots(figsize=(7, 6))
    plots.plot_execution(result.plans[0], robot.trajectory, primitive_set, world, ax, goal=paper.GOAL)
    ax.set_title(f"{args.planner}: {final_error(result, final):.2f} m from the goal in {result.time:.0f} s")
    fig.savefig(out / "execution.png", dpi=100, bbox_inches="tight")
    plt.close(fig)
    cfg = robot.scene.config
    with MeshcatView(world, primitive_set.system, cfg.n_links, robot_size=(*cfg.robot_size, 0.08)) as view:
        view.animate(trajectory_frames(robot.trajectory), fps=20, play=False)
        view.export_html(out / "replay.html")
    print(f"figure written to {out / 'execution.png'}, 3-D replay to {out / 'replay.html'}")


def _calibrate(args: argparse.Namespace) -> int:
    from tailkit.calibration import model_table
    from tailkit.motion_models import MotionModels
    from tailkit.sim.calibration_runs import calibrate_and_fit
    from tailkit.sim.robot import simulated_system

    models, path = calibrate_and_fit(args.out, args.runs, args.seed)
    print(f"fitted models written to {path}\n")
    print(model_table({"paper": MotionModels.paper(simulated_system()), "simulated": models}))
    return 0


def _experiments(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tailkit import experiments as ex
    from tailkit.sim.robot import robot_primitive_set
    from tailkit.viz import plots

    primitive_set = robot_primitive_set("simulated")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    parts = {
        "fig9": ex.fig9_trials(primitive_set, args.nodes, args.trials, args.seed),
        "fig12": ex.fig12_trials(primitive_set, args.nodes, args.trials, args.seed),
    }
    record = {}
    records = [out / "experiments.json"] + ([Path(args.record)] if args.record else [])
    for name, trials in parts.items():
        results = ex.run_trials(trials, max_workers=args.workers)
        summaries = ex.summarize(trials, results)
        print(f"\n{name}:\n{ex.summary_table(summaries)}")
        record[name] = ex.results_to_dict(summaries, results)
        for path in records:  # after each part, so a later failure keeps the finished one
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(record, indent=1))
        fig = plots.plot_trials(trials, results, primitive_set, paper.GOAL)
        fig.savefig(out / f"{name}_trials.png", dpi=80, bbox_inches="tight")
        plt.close(fig)
        fig = plots.plot_summary(summaries)
        fig.savefig(out / f"{name}_summary.png", dpi=90, bbox_inches="tight")
        plt.close(fig)
    print(f"\nfigures and the record written to {', '.join(map(str, [out, *records[1:]]))}")
    return 0


def _plan(args: argparse.Namespace) -> int:
    from tailkit.sim.robot import robot_primitive_set

    primitive_set = robot_primitive_set(args.robot, args.models)
    world = scenario(args.scenario)
    alpha = check_alpha(args.alpha)
    start = check_pose_free(world, args.start, primitive_set.system.r, "start")
    goal = check_pose_free(world, args.goal, primitive_set.system.r, "goal")
    tree = _tree(args, world, primitive_set, start)
    plan = Search(tree, goal).plan(alpha)
    _print_plans([plan])
    print(
        f"{'step':>4} {'primitive':>9} {'phi (rad)':>10} {'dir':>4} {'time (s)':>9} {'spread (m)':>11}  predicted state"
    )
    for i, c in enumerate(plan.commands):
        print(
            f"{i + 1:>4} {c.primitive.name:>9} {c.phi:>10.3f} {c.direction:>4} {plan.times[i]:>9.2f} "
            f"{plan.spread[i + 1]:>11.3f}  {np.round(plan.states[i + 1], 3).tolist()}"
        )
    out = Path(args.out)
    _figure_plans(
        [plan], [f"alpha = {np.round(alpha, 5).tolist()}: {plan.counts}"], primitive_set, world, goal, out / "plan.png"
    )
    (out / "plan.json").write_text(json.dumps(plan.to_dict(), indent=1))
    print(f"plan written to {out / 'plan.json'}")
    return 0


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
    p.add_argument("--seed", type=int, default=0, help="seed of the random generator (default 0)")
    p.add_argument("--tree", default=None, help="npz file: load the tree from it if it matches, else save it there")
    p.add_argument("--out", default="out", help="folder for figures and JSON (default ./out)")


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


def _sweep(args: argparse.Namespace) -> int:
    from tailkit import sweep

    # Every task is validated here, before a cluster starts.
    tasks = sweep.sweep_tasks(
        args.figures, range(args.seed, args.seed + args.seeds), args.nodes, args.particles, args.nearest, args.goal_term
    )
    with sweep.dask_executor(args.scheduler, args.workers) as executor:
        records = sweep.run_sweep(tasks, args.out, executor)
    failed = len(tasks) - len(records)
    print(sweep.frequency_table(records))
    if failed:
        print(f"{failed} task(s) failed; their errors are in {args.out}; run the same command again to retry them")
    return 1 if failed else 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m tailkit``."""
    parser = argparse.ArgumentParser(prog="tailkit", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="primitives and the Fig. 8 plans for the paper's scenario")
    _tree_options(demo, 250_000)
    _alpha_option(demo, "--execute-alpha", [0.0002, 0.9998], "preferences of the plan executed in the simulation")
    demo.add_argument(
        "--planner", choices=PLANNERS, default="replanning", help="closed-loop planner (default replanning)"
    )
    demo.set_defaults(func=_demo)
    cal = sub.add_parser("calibrate", help="calibration runs in the simulation and the fitted models")
    cal.add_argument("--runs", type=_positive_int, default=20, help="runs a primitive (default 20, at least 10)")
    cal.add_argument("--seed", type=int, default=0, help="seed of the runs (default 0)")
    cal.add_argument("--out", default="data", help="folder for the run files and sim_models.json (default data)")
    cal.set_defaults(func=_calibrate)
    exp = sub.add_parser("experiments", help="the experiments of Sec. VI-C (Figs. 9-12) in the simulation")
    exp.add_argument("--trials", type=_positive_int, default=10, help="trials a preference and planner (default 10)")
    exp.add_argument("--nodes", type=_positive_int, default=250_000, help="vertices of each tree (default 250000)")
    exp.add_argument("--workers", type=_positive_int, default=None, help="processes (default: one a core)")
    exp.add_argument("--seed", type=int, default=0, help="seed (default 0)")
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
    _tree_options(plan, 50_000)
    plan.set_defaults(func=_plan)
    from tailkit.planning.rrt import NEAREST_RULES
    from tailkit.planning.search import GOAL_TERMS

    sw = sub.add_parser("sweep", help="seed sweeps of Fig. 8 and Fig. 12 on Dask (resumable JSON lines)")
    sw.add_argument("--figures", nargs="+", choices=("fig8", "fig12"), default=["fig8", "fig12"], help="figures")
    sw.add_argument("--seeds", type=_positive_int, default=10, help="seeds a figure (default 10)")
    sw.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    sw.add_argument("--nodes", type=_positive_int, default=250_000, help="vertices a tree (default 250000)")
    sw.add_argument("--particles", type=_positive_int, default=64, help="particles a vertex (default 64)")
    sw.add_argument("--nearest", choices=NEAREST_RULES, default="plain", help="NEAREST rule (default plain)")
    sw.add_argument("--goal-term", choices=GOAL_TERMS, default="every", help="J2's goal term (default every)")
    sw.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler (default: a LocalCluster)")
    sw.add_argument("--workers", type=_positive_int, default=None, help="LocalCluster workers (default: one a core)")
    sw.add_argument("--out", default="out/sweep.jsonl", help="JSON-lines results, appended and resumed")
    sw.set_defaults(func=_sweep)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for bad arguments or input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except TailkitError as exc:
        print(f"tailkit: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
