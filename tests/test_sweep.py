"""Seed sweeps on a 2-worker Dask LocalCluster: JSON lines appended as tasks finish, resume after an interruption."""

import json
from concurrent.futures import ThreadPoolExecutor

import pytest

from tailkit import TailkitError
from tailkit.cli import main
from tailkit.paper.sweep import (
    SweepTask,
    dask_executor,
    fig8_frequencies,
    fig8_regimes,
    fig12_frequencies,
    frequency_table,
    j2_shortfalls,
    read_results,
    run_sweep,
    run_task,
    sweep_tasks,
)

TINY = {"n_nodes": 1500, "n_particles": 8}


@pytest.fixture(scope="module")
def executor():
    with dask_executor(n_workers=2) as ex:
        yield ex


def test_dask_sweep_appends_and_resumes(executor, tmp_path):
    out = tmp_path / "sweep.jsonl"
    tasks = sweep_tasks(["fig8"], range(3), **TINY)
    # An interrupted sweep: one finished record and a torn last line.
    first = run_task(tasks[0])
    out.write_text(json.dumps(first) + "\n" + '{"key": "fig8/aff')
    records = run_sweep(tasks, out, executor, progress=False)
    assert [r["key"] for r in records] == [t.key for t in tasks]
    assert records[0] == first  # not redone
    lines = [
        json.loads(line) for line in out.read_text().splitlines()[1:] if line.startswith('{"key": "fig8/composition')
    ]
    assert len([r for r in read_results(out)]) == 3 and len(lines) == 2  # only the two missing tasks ran
    # The same seed gives the same plans, wherever the task ran.
    assert run_task(tasks[1])["plans"] == records[1]["plans"]
    again = run_sweep(tasks, out, executor, progress=False)
    assert again == records and len(read_results(out)) == 3
    for plan in records[0]["plans"].values():
        assert sum(plan["counts"].values()) == len(plan["primitives"]) > 0


def test_any_executor_and_the_frequency_table(tmp_path):
    tasks = sweep_tasks(["fig8", "fig12"], [4, 12], **TINY)
    with ThreadPoolExecutor(1) as pool:
        records = run_sweep(tasks, tmp_path / "s.jsonl", pool, progress=False)
    f8, f12 = fig8_frequencies(records), fig12_frequencies(records)
    assert set(f8) == {"1e-05", "0.0001", "0.0002", "0.0003", "order"} and all(0 <= v <= 2 for v in f8.values())
    assert 0 <= f12["all"] <= min(f12["distinct"], f12["safer"], f12["time_between"], f12["path3_u1"]) <= 2
    table = frequency_table(records)
    # One column a seed set: seed 4 among the seeds the readings were chosen on, seed 12 among the held-out ones.
    assert "| seeds 0-9 | seeds 10-19 |" in table.splitlines()[0]
    assert "| Fig. 8 | alpha1 = 1e-05 |" in table and "/ 1 | " in table
    for r in records:
        census = r["goal_plans"]
        assert census["goal plans"] == sum(v for k, v in census.items() if k != "goal plans")
    f8_record = next(r for r in records if r["task"]["figure"] == "fig8")
    hull = f8_record["hull"]
    assert all(a[0] < b[0] and a[1] > b[1] for a, b in zip(hull, hull[1:], strict=False))
    # Fig. 8 records carry the regime map and each composition's best plan.
    reg = fig8_regimes(records)
    assert reg["seeds"] == 2 and {label for _, _, label in f8_record["regimes"]} <= set(reg["wins_somewhere"])
    f12_record = next(r for r in records if r["task"]["figure"] == "fig12")
    assert set(f12_record["safety_trade"]) == {"accuracy", "both"}
    assert "| Fig. 12 | raising alpha3 (weight from both) |" in table and "(seed, alpha1) pairs" in table


def test_bad_sweep_input_is_a_clear_error(capsys):
    with pytest.raises(TailkitError, match="figure must be one of"):
        SweepTask("fig9", 0)
    with pytest.raises(TailkitError, match="nearest"):
        SweepTask("fig8", 0, nearest="closest")
    assert main(["sweep", "--nodes", "1"]) == 2  # before any cluster starts
    assert "n_nodes must be an integer >= 2" in capsys.readouterr().err


@pytest.mark.filterwarnings("error")
def test_a_cluster_starts_when_the_dashboard_port_is_taken():
    """Another Dask on the machine holds 8787: the sweep's cluster uses any free port and does not warn
    (warnings are errors in this suite)."""
    import socket

    with socket.socket() as held:
        try:
            held.bind(("", 8787))
            held.listen()
        except OSError:
            pass  # taken already: the case under test
        with dask_executor(n_workers=1) as ex:
            assert ex.submit(sum, [1, 2]).result() == 3


def test_j2_shortfalls_price_the_papers_plan_where_it_misses():
    def record(primitives, chosen_j, best):
        plans = {
            "0.0002": {"primitives": primitives, "costs": {"J": chosen_j}},
            "0.0003": {"primitives": ["U2"] * 4, "costs": {"J": 1}},
        }
        return {"task": {"figure": "fig8", "seed": 0}, "plans": plans, "best": {"0.0002": best, "0.0003": {}}}

    records = [
        record(["U1"] * 10, 3.0, {"U1+U2": {"J": 3.5}}),  # misses: J2 would have to fall by 0.5 / (1 - 2e-4)
        record(["U1", "U2", "U2"], 3.0, {"U1+U2": {"J": 3.0}}),  # the paper's kind: nothing to price
        record(["U0", "U1"], 2.0, {"U1": {"J": 2.0}}),  # no U1 + U2 plan in the tree
        {"task": {"figure": "fig12", "seed": 0}, "plans": {}},
    ]
    gaps = j2_shortfalls(records)
    assert gaps["0.0002"] == pytest.approx([0.5 / (1 - 2e-4)]) and gaps["0.0003"] == []
