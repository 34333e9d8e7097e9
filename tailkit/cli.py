"""The command line: ``python -m tailkit`` or ``tailkit``.

``demo`` (the README's main job): the three primitives' predicted object motion from the paper's start
pose, as a printed table and a figure of sample clouds and robot paths. Bad arguments exit with code 2
and a one-line message, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tailkit.errors import TailkitError
from tailkit.motion_models import Primitive
from tailkit.primitives import Primitives

#: The paper's start pose (Sec. VI-C), m, m, rad.
PAPER_START = (-1.0, 1.0, 0.0)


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


def demo_table(
    primitives: Primitives, phi: float, direction: int, n: int, rng: np.random.Generator
) -> list[dict]:
    """One row a primitive: mean and spread of the predicted object motion (from samples) and the time."""
    start = np.asarray(PAPER_START)
    robot = start - np.array([0.6 * np.cos(phi), 0.6 * np.sin(phi), 0.0])
    robot[2] = phi
    rows = []
    for p in Primitive:
        samples = primitives.model(p).sample(start, phi, n, rng, direction)
        step = np.hypot(*(samples[:, :2] - start[:2]).T)
        motions = primitives.motions(p, start, robot, phi, direction)
        rows.append(
            {
                "primitive": p.name,
                "samples": samples,
                "motions": motions,
                "travel_m": float(step.mean()),
                "travel_sd_m": float(step.std()),
                "rotation_rad": float(primitives.model(p).displacement_mean(phi, direction)[2]),
                "time_s": motions.time,
                "m_per_s": float(step.mean()) / motions.time,
            }
        )
    return rows


def _print_table(rows: list[dict]) -> None:
    print(f"{'primitive':<10}{'travel (m)':>12}{'sd (m)':>9}{'rotation (rad)':>16}{'time (s)':>10}{'m/s':>8}")
    for r in rows:
        print(
            f"{r['primitive']:<10}{r['travel_m']:>12.3f}{r['travel_sd_m']:>9.3f}{r['rotation_rad']:>16.3f}"
            f"{r['time_s']:>10.2f}{r['m_per_s']:>8.3f}"
        )


def _demo(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tailkit.viz import plots
    from tailkit.world import World

    primitives = Primitives.paper()
    rows = demo_table(primitives, args.phi, args.direction, args.samples, np.random.default_rng(args.seed))
    print(
        f"Predicted object motion of one primitive from {PAPER_START}, phi = {args.phi:.3f} rad, "
        f"direction {args.direction:+d} ({args.samples} samples, seed {args.seed})"
    )
    _print_table(rows)
    fig, axes = plt.subplots(1, 3, figsize=(15, 5), sharex=True, sharey=True)
    for ax, r in zip(axes, rows, strict=True):
        plots.plot_world(World.paper(), ax)
        plots.plot_motions(r["motions"], ax)
        plots.plot_samples(r["samples"], ax, color=plots.PRIMITIVE_COLOURS[r["primitive"]])
        plots.plot_object(PAPER_START, primitives.system.r, ax)
        ax.set_title(f"{r['primitive']}: {r['travel_m']:.2f} m in {r['time_s']:.1f} s")
        ax.set_xlim(-2.0, 1.0)
        ax.set_ylim(-0.2, 2.2)
    axes[0].legend(loc="lower left", fontsize=8)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "primitives.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    print(f"figure written to {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m tailkit``."""
    parser = argparse.ArgumentParser(prog="tailkit", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="print and plot the three primitives' predicted object motion")
    demo.add_argument("--phi", type=_angle, default=0.0, help="drag direction (rad), default 0")
    demo.add_argument(
        "--direction",
        type=int,
        choices=(1, -1),
        default=1,
        help="object rotation: 1 counterclockwise, -1 clockwise",
    )
    demo.add_argument("--samples", type=_positive_int, default=500, help="samples a primitive (default 500)")
    demo.add_argument("--seed", type=int, default=0, help="seed of the random generator (default 0)")
    demo.add_argument("--out", default="out", help="folder for the figure (default ./out)")
    demo.set_defaults(func=_demo)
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
