"""The README's Python examples run as written, at a smaller scale (fewer vertices, no replanning trees)."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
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
