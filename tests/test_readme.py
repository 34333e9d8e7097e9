"""The README's Python examples run as written, at a smaller scale (fewer vertices, no replanning trees), and
its main job speaks at once."""

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
#: Paper scale -> test scale; each replacement must apply, so an edited example cannot slip past the test.
SMALLER = [
    ("n_nodes=250_000", "n_nodes=5_000, n_particles=16"),
    ("PlannerConfig(directions=(-1,))", "PlannerConfig(n_nodes=5_000, n_particles=16, directions=(-1,))"),
    ('"replanning"', '"adjustable"'),
]


def test_the_readme_has_examples():
    assert len(BLOCKS) >= 2


@pytest.mark.parametrize("code", BLOCKS, ids=lambda c: c.splitlines()[1][:40])
def test_readme_example_runs(code, capsys):
    for big, small in SMALLER:
        code = code.replace(big, small)
    assert "250_000" not in code
    exec(compile(code, str(README), "exec"), {})
    assert capsys.readouterr().out.strip()


def test_the_readmes_reproduction_figures_are_the_sweep_records():
    """Every count and J2 margin the README gives for Fig. 8 and Fig. 12 is computed here from data/sweep.jsonl."""
    import numpy as np

    from tailkit.datafiles import data_file
    from tailkit.paper.sweep import fig8_frequencies, fig12_frequencies, j2_shortfalls, read_results

    records = read_results(data_file("sweep.jsonl"))
    f8, f12, gaps = fig8_frequencies(records), fig12_frequencies(records), j2_shortfalls(records)
    seeds = len({r["task"]["seed"] for r in records})
    text = " ".join(README.read_text().split())
    mix, strikes = gaps["0.0002"], gaps["0.0003"]
    fig8 = [r["plans"]["0.0001"] for r in records if r["task"]["figure"] == "fig8"]
    u1_misses = [p for p in fig8 if p["kind"] != "U1-only"]
    for phrase in (
        f"grows {seeds} 250,000-vertex trees a figure",
        f"U0-only at alpha1 = 1e-5 in {f8['1e-05']}, U1-only at 1e-4 in {f8['0.0001']}",
        f"the paper's U1/U2 mix at 2e-4 in {f8['0.0002']} and U2-only at 3e-4 in {f8['0.0003']}",
        f"the regimes run in the paper's order in {f8['order']}",
        f"Fig. 12's four conditions hold in {f12['all']}",
        f"J2 lower by {np.median(mix):.2f} (median of {len(mix)} trees)",
        f"the best U2 plan by {np.median(strikes):.2f} ({len(strikes)})",
        f"Path-2 is safer than Path-1 in {f12['safer']}, and Path-3 is U1-only in {f12['path3_u1']},",
        f"U1-only at 1e-4 misses in {len(u1_misses)}, {sum(p['counts']['U0'] > 0 for p in u1_misses)} of them with U0",
    ):
        assert phrase in text, phrase


def test_the_readmes_per_metre_figures_are_the_models():
    """The README's per-metre rates, the U1-U2 tie and the step times a tie at 1.41e-4 needs, recomputed."""
    import numpy as np

    from tailkit.paper.regimes import step_rate, tie_alpha1
    from tailkit.primitives import PrimitiveSet

    pulley, drag, strike = (step_rate(PrimitiveSet.paper(), p) for p in ("U0", "U1", "U2"))
    assert pulley.j2 < 1e-3
    target = float(np.sqrt(1e-4 * 2e-4))
    gap = (strike.j2_per_metre - drag.j2_per_metre) * (1 - target) / target  # ms/m of J1 the tie needs
    text = " ".join(README.read_text().split())
    for phrase in (
        f"costs a U1 step's drag {drag.j1_per_metre / 1e3:.2f} s of J1 and {drag.j2_per_metre:.3f} of J2",
        f"a strike {strike.j1_per_metre / 1e3:.2f} s and {strike.j2_per_metre:.3f}",
        f"the same at alpha1 = {tie_alpha1(drag, strike):.2e}".replace("e-0", "e-"),
        f"at {target:.2e} (midway on a log scale)".replace("e-0", "e-"),
        f"would take {(strike.j1_per_metre + gap) * drag.travel / 1e3:.2f} s instead of {drag.j1 / 1e3:.2f} s",
        f"or a strike {(drag.j1_per_metre - gap) * strike.travel / 1e3:.2f} s instead of {strike.j1 / 1e3:.2f} s",
        f"a full U0 drag costs {pulley.j1_per_metre / 1e3:.2f} s of J1 a metre, only "
        f"{100 * (pulley.j1_per_metre / drag.j1_per_metre - 1):.0f} % more than U1, and no J2",
    ):
        assert phrase in text, phrase


# The README's main job (its first command): its first line within FIRST_LINE s of the interpreter's start
# on an idle machine. The heavy imports (numba, scipy: 1.2-1.3 s at a load of one job a core) come after it.
# On a shared machine the bound grows with the load a core, which slows the interpreter's start as much.
FIRST_LINE = 1.0
DEMO = ["-m", "tailkit", "demo", "--nodes", "300"]


def test_the_demo_speaks_before_its_heavy_imports(tmp_path):
    """With numba and scipy unimportable, the demo still prints its first line, then fails on them."""
    block = (
        "import runpy, sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('numba', 'scipy'):\n"
        "            raise ImportError('blocked: ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        f"sys.argv = ['tailkit', *{DEMO[2:]!r}, '--out', sys.argv[1]]\n"
        "runpy.run_module('tailkit', run_name='__main__', alter_sys=True)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", block, str(tmp_path)], capture_output=True, text=True, timeout=60, cwd=ROOT
    )
    assert out.stdout.startswith("tailkit demo: starting"), out
    assert "blocked: " in out.stderr and out.returncode != 0, out.stderr[-2000:]


def test_the_demo_prints_within_a_second(tmp_path):
    load = os.getloadavg()[0] / (os.cpu_count() or 1)
    t0 = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, *DEMO, "--out", str(tmp_path)], stdout=subprocess.PIPE, text=True, cwd=ROOT
    )
    try:
        first = proc.stdout.readline()
        elapsed = time.monotonic() - t0
    finally:
        proc.kill()
        proc.wait(timeout=60)
        proc.stdout.close()
    print(f"demo's first line after {elapsed:.2f} s (load {load:.2f} a core): {first.strip()}")
    assert first.startswith("tailkit demo:"), first
    assert elapsed <= FIRST_LINE * max(1.0, load), (elapsed, load)
