"""``python -m tailkit``: see `tailkit.cli`."""

import sys


def _run() -> int:
    if sys.argv[1:2] == ["demo"]:
        # The command line's imports (numba, scipy, the planner) take a second or more on a busy machine:
        # the README's main job says it has started before them.
        print("tailkit demo: starting (loading numba, scipy and the planner) ...", flush=True)
    from tailkit.cli import main

    return main()


sys.exit(_run())
