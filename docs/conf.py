"""Sphinx configuration of tailkit's documentation: the notebooks (myst-nb), the guide and the API reference.

Build: ``sphinx-build -W -b html docs docs/_build/html`` (tests/test_docs.py builds a copy offline). The
build copies ``notebooks/*.ipynb`` into ``docs/notebooks/``, renders the result tables from the records
(``docs/generate_tables.py``) into ``docs/_generated/`` and writes the API page from ``tailkit.__all__``,
``tailkit.sim.__all__``, ``tailkit.viz``'s modules and ``tailkit.paper``'s studies; those three are build
products, not sources. The notebooks run in tailkit's fast test mode (``TAILKIT_FAST=1``) at every build
(myst-nb's ``force`` mode: its jupyter-cache mode hung waiting on the first kernel here), so the pages hold
this code's outputs.
``$TAILKIT_ROOT`` names the checkout when the docs folder is built from a copy.
"""

import os
import shutil
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = Path(os.environ.get("TAILKIT_ROOT", DOCS.parent)).resolve()
sys.path[:0] = [str(ROOT), str(DOCS)]
# The notebook kernels import this checkout's tailkit, in the fast mode, drawing without a display.
os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
os.environ.setdefault("TAILKIT_FAST", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import generate_tables  # noqa: E402

import tailkit  # noqa: E402
import tailkit.sim  # noqa: E402

(DOCS / "notebooks").mkdir(exist_ok=True)
for notebook in sorted((ROOT / "notebooks").glob("[0-9]*.ipynb")):
    shutil.copyfile(notebook, DOCS / "notebooks" / notebook.name)
generate_tables.generate(DOCS / "_generated", ROOT / "data")


def _api_page() -> str:
    def names(module: str, items: list[str]) -> str:
        listed = "\n".join(f"   {name}" for name in items)
        return f".. currentmodule:: {module}\n\n.. autosummary::\n   :toctree: api\n   :nosignatures:\n\n{listed}\n"

    viz = ["plots", "meshcat_view"]
    return "\n".join(
        [
            "API reference\n=============\n",
            "Generated from the docstrings. ``import tailkit as tk`` gives the names of ``tailkit.__all__``;",
            "``tailkit.sim`` is the pymunk simulation, ``tailkit.viz`` the figures and the 3-D view, and",
            "``tailkit.paper`` the paper's scenario and studies.\n",
            "tailkit\n-------\n",
            names("tailkit", sorted(n for n in tailkit.__all__ if n not in ("sim",))),
            "tailkit.sim\n-----------\n",
            names("tailkit.sim", sorted(tailkit.sim.__all__)),
            "tailkit.viz\n-----------\n",
            names("tailkit.viz", viz),
            "tailkit.paper\n-------------\n",
            names("tailkit.paper", ["experiments", "sweep", "regimes"]),
        ]
    )


(DOCS / "api.rst").write_text(_api_page())

project = "tailkit"
author = "the tailkit authors"
copyright = "2026, the tailkit authors"
release = tailkit.__version__ if hasattr(tailkit, "__version__") else "0.1.0"

extensions = ["myst_nb", "sphinx.ext.autodoc", "sphinx.ext.autosummary", "sphinx.ext.napoleon", "sphinx.ext.mathjax"]
exclude_patterns = ["_build", "_generated", "generate_tables.py", "**.ipynb_checkpoints"]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}

autosummary_generate = True
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
napoleon_google_docstring = True
napoleon_numpy_docstring = False

myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

nb_execution_mode = "force"
nb_execution_timeout = 1200
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True

html_theme = "sphinx_book_theme"
html_title = "tailkit"
html_theme_options = {"show_toc_level": 2, "navigation_with_keys": False}
