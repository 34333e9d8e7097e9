"""The house rules: `import tailkit` needs no simulator or viewer, and imports flow one way through the layers."""

import ast
import subprocess
import sys
from pathlib import Path

import tailkit

PACKAGE = Path(tailkit.__file__).parent

#: The layers, lowest first. A module may import from its own layer and the ones below, never above.
LAYERS: list[set[str]] = [
    {  # core
        "errors", "angles", "validation", "system", "world", "dubins", "paths", "paper", "datafiles", "storage",
        "provenance", "robot_geometry",
        "shapes", "trajectory",
    },
    {"pulley", "motion_models", "command", "calibration", "primitives"},  # models
    # planning
    {"planning", "planning.tree", "planning.kernels", "planning.rrt", "planning.search"},
    {"robot", "execution", "testing"},  # execution
    {  # simulation, viewers, the paper's studies
        "sim", "sim.variability", "sim.scene", "sim.physical_primitives", "sim.free_body", "sim.robot",
        "sim.calibration_runs", "sim.contacts",
        "viz", "viz.plots", "viz.live", "viz.meshcat_view", "paper.experiments", "paper.sweep", "paper.regimes",
    },
    {"cli", "__main__", "__init__"},  # the command line and the public face
]  # fmt: skip


def _modules() -> dict[str, Path]:
    out = {}
    for f in PACKAGE.rglob("*.py"):
        rel = f.relative_to(PACKAGE).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" and len(rel.parts) > 1 else rel.parts
        out[".".join(parts)] = f
    return out


def _layer(name: str) -> int:
    for i, layer in enumerate(LAYERS):
        if name in layer:
            return i
    raise AssertionError(f"tailkit.{name} is in no layer of tests/test_architecture.py: add it")


def _runtime_imports(tree: ast.Module) -> set[str]:
    """tailkit modules imported at run time (imports under ``if TYPE_CHECKING:`` are hints only)."""
    skip = {
        id(n)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for n in ast.walk(node)
    }
    names = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("tailkit"):
            base = node.module.removeprefix("tailkit").lstrip(".")
            for alias in node.names:
                sub = f"{base}.{alias.name}".lstrip(".")
                names.add(sub if sub in _modules() else base)
        elif isinstance(node, ast.Import):
            names |= {a.name.removeprefix("tailkit.") for a in node.names if a.name.startswith("tailkit.")}
    return {n for n in names if n}


def test_every_module_has_a_layer_and_imports_only_downwards():
    bad = []
    for name, path in _modules().items():
        own = _layer(name)
        for dep in _runtime_imports(ast.parse(path.read_text())):
            if _layer(dep) > own:
                bad.append(f"tailkit.{name} (layer {own}) imports tailkit.{dep} (layer {_layer(dep)})")
            # The simulator knows primitives, not the planner: execution is where they meet.
            if name.startswith("sim") and dep.startswith("planning"):
                bad.append(f"tailkit.{name} (the simulator) imports the planner tailkit.{dep}")
    assert not bad, "\n".join(bad)


def test_import_tailkit_needs_no_simulator_or_viewer():
    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('pymunk', 'meshcat', 'matplotlib', 'ipywidgets'):\n"
        "            raise ImportError('blocked: ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import tailkit as tk\n"
        "ps = tk.PrimitiveSet.paper()\n"
        "cfg = tk.PlannerConfig(n_nodes=300, n_particles=8)\n"
        "tree = tk.grow_tree(tk.paper.START, tk.World.paper(), ps, cfg, __import__('numpy').random.default_rng(0),"
        " progress=False)\n"
        "assert len(tree) == 300\n"
        "assert not any(m.startswith('tailkit.sim') for m in sys.modules)\n"
        "try:\n"
        "    tk.sim\n"
        "except ImportError as exc:\n"
        "    assert 'pymunk' in str(exc)\n"
        "else:\n"
        "    raise AssertionError('tailkit.sim loaded without pymunk')\n"
    )
    # A hang guard, not a speed test: a clean clone compiles the numba kernels first, maybe on a busy machine.
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr


def test_the_public_face_is_small_and_documented():
    names = set(tailkit.__all__)
    assert {"PrimitiveSet", "Command", "PlannerConfig", "grow_tree", "Search", "Plan", "execute_plan"} <= names
    assert len(names) <= 25
    for name in names - {"sim", "paper"}:
        assert getattr(tailkit, name).__doc__, name
    assert tailkit.sim.SimulatedRobot.__doc__  # loaded on first use
