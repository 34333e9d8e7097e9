"""The documentation's result tables, rendered from the records in ``data/`` (never typed by hand).

``python docs/generate_tables.py OUT`` writes one Markdown file a record into the folder OUT: the simulated
calibration (``sim*_models.json``), the Sec. VI-C experiments (``sim_experiments.json``), the other shapes
(``shape_experiments.json``), the Fig. 8/12 seed sweep (``sweep.jsonl``) and the benchmarks
(``bench_*.json``). Each table says the date, commit and machine its record was made on, from the record's
``recorded`` stamp (`tailkit.provenance.stamp`), or "not stamped" for a record without one: the fitted
models files carry none, so that a fit reproduces the committed file byte for byte. The documentation build
(docs/conf.py) runs it, so a re-recorded file changes the pages.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path

from tailkit.calibration import model_summary
from tailkit.motion_models import MotionModels, load_models
from tailkit.paper.sweep import frequency_table, read_results
from tailkit.shapes import OBJECT_SHAPES
from tailkit.sim.robot import models_file, simulated_system

DATA = Path(__file__).resolve().parents[1] / "data"
BENCHMARKS = ("bench_planner", "bench_dubins", "bench_sim")


def stamp_line(stamps: Iterable[dict | None]) -> str:
    """One line naming where and when the records were made: dates (their range), commits and machines."""
    given = [s for s in stamps]
    if not given or any(s is None for s in given):
        return "*Record not stamped (it carries no date, commit and machine of its own).*"
    dates = sorted(s["date"] for s in given)
    when = dates[0] if dates[0] == dates[-1] else f"{dates[0]} to {dates[-1]}"
    commits = ", ".join(sorted({s["commit"][:12] for s in given}))
    machines = "; ".join(sorted({s["machine"] for s in given}))
    return f"*Recorded {when}, commit {commits}, on {machines}.*"


def table(header: Sequence[str], rows: Iterable[Sequence[object]]) -> str:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _f(x: float, digits: int = 3) -> str:
    return f"{round(x, digits) + 0.0:.{digits}f}"  # + 0.0: no "-0.0" for a value that rounds to zero


def calibration(data: Path) -> str:
    """The fitted models beside the paper's (model frame, m and rad; U0 at the largest drag distance)."""
    system = simulated_system()
    sets = {"paper (Appendix A, Eq. 8)": MotionModels.paper(system)}
    stamps = []
    for shape in OBJECT_SHAPES:
        path = models_file(data, shape)
        sets[f"simulated, {shape}"] = load_models(path, system)
        stamps.append(json.loads(path.read_text()).get("recorded"))
    rows = []
    for name, models in sets.items():
        for p, m in model_summary(models).items():
            rows.append([p, name, *map(_f, m["mean"]), *map(_f, m["sd"]), *map(_f, m["robot_mean"][:2])])
    head = ["primitive", "models", "dx", "dy", "dtheta", "sd dx", "sd dy", "sd dtheta", "robot x", "robot y"]
    return table(head, sorted(rows, key=lambda r: r[0])) + "\n\n" + stamp_line(stamps)


def _trial_rows(summaries: Sequence[dict], extra: Sequence[str] = ()) -> list[list[object]]:
    return [
        [
            *(s[k] for k in extra),
            s["preference"],
            s["planner"],
            f"{s['mean_error']:.2f} [{s['min_error']:.2f}, {s['max_error']:.2f}]",
            _f(s["precision"], 2),
            f"{s['time_mean']:.1f} / {s['predicted_time']:.1f}",
            s["collisions"],
            s["arrivals"],
            s["failures"],
            s["n"],
        ]
        for s in summaries
    ]


TRIAL_HEAD = [
    "preference",
    "planner",
    "final error (m), mean [min, max]",
    "spread (m)",
    "time (s), executed / predicted",
    "collisions",
    "within 30 cm",
    "stopped",
    "trials",
]


def experiments(data: Path) -> str:
    """Figs. 9-12 with the simulated robot: every preference and planner of the record."""
    record = json.loads((data / "sim_experiments.json").read_text())
    parts = []
    for name, title in (("fig9", "Fig. 9 (open arena)"), ("fig12", "Fig. 12 (the obstacle)")):
        part = record[name]
        parts.append(f"**{title}**\n\n{table(TRIAL_HEAD, _trial_rows(part['summaries']))}")
        parts.append(stamp_line([part.get("recorded")]))
    return "\n\n".join(parts)


def shapes(data: Path) -> str:
    """Sec. VI-D: each shape's trials, fitted models and laid-tail free body."""
    record = json.loads((data / "shape_experiments.json").read_text())["shapes"]
    trials = table(["shape", *TRIAL_HEAD], _trial_rows(record["summaries"], extra=["shape"]))
    models = []
    for shape, m in record["models"].items():
        u0, fit = m["U0"], record["u0"][shape]
        models.append(
            [
                shape,
                f"{_f(u0['mean'][0])} m, {_f(u0['mean'][2], 2)} rad",
                f"{fit['stalled']:.0%} of {fit['runs']}",
                f"{_f(m['U1']['mean'][0])} ({_f(m['U1']['sd'][0])}) m",
                f"{_f(m['U1']['mean'][2], 2)} ({_f(m['U1']['sd'][2], 2)}) rad",
                f"{_f(m['U2']['mean'][0])} m, {_f(m['U2']['sd'][1])} m",
            ]
        )
    model_head = ["shape", "U0 dx, dtheta", "U0 stalled", "U1 dx (sd)", "U1 dtheta (sd)", "U2 dx, sd dy"]
    free = [
        [s, _f(f["pulley"]), _f(f["slip_onset"]), _f(f["l_min"]), _f(f["turn_rate"], 1), _f(f["eq8_turn_rate"], 1)]
        for s, f in record["free_body"].items()
    ]
    free_head = ["shape", "travel ratio (ideal 0.5)", "slip onset (m)", "L_min (m)", "turn rate (rad/m)", "Eq. 8: 2/r"]
    return "\n\n".join(
        [
            f"**Trials**\n\n{trials}",
            f"**Fitted models** (U0 at the largest d)\n\n{table(model_head, models)}",
            f"**The laid tail of Fig. 3**\n\n{table(free_head, free)}",
            stamp_line([record.get("recorded")]),
        ]
    )


def sweep(data: Path) -> str:
    """Fig. 8 and Fig. 12 over seeds: how often the paper's plan appears (`tailkit.paper.sweep.frequency_table`)."""
    records = read_results(data / "sweep.jsonl")
    return frequency_table(records) + "\n\n" + stamp_line(r.get("recorded") for r in records)


def benchmarks(data: Path) -> str:
    """Each benchmark's last JSON record (``python benchmarks/bench_*.py``)."""
    parts = []
    for name in BENCHMARKS:
        path = data / f"{name}.json"
        if not path.exists():
            parts.append(f"**{name}**: no record yet; `python benchmarks/{name}.py` writes it.")
            continue
        record = json.loads(path.read_text())
        rows = [[r["what"], r["value"], r["note"]] for r in record["rows"]]
        parts.append(
            f"**{name}**\n\n{table(['what', 'value', 'note'], rows)}\n\n{stamp_line([record.get('recorded')])}"
        )
    return "\n\n".join(parts)


TABLES = {
    "calibration": calibration,
    "experiments": experiments,
    "shapes": shapes,
    "sweep": sweep,
    "benchmarks": benchmarks,
}


def generate(out: Path, data: Path = DATA) -> list[Path]:
    """Write every table into ``out`` (one ``<name>.md`` each); returns the files."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, render in TABLES.items():
        path = out / f"{name}.md"
        path.write_text(render(data) + "\n")
        written.append(path)
    return written


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: python docs/generate_tables.py OUT_FOLDER")
    for p in generate(Path(sys.argv[1])):
        print(p)
