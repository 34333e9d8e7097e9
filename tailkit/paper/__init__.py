"""The paper's studies (Kim & Shell, Sec. VI), apart from the library they use; here, its scenario.

This module holds the scenario in one place (Sec. VI-B and VI-C): start, goal, robot start and the
preferences of Figs. 8, 9 and 12. The CLI, the studies, the notebooks and the tests read these; nothing else
defines them. Poses are (x, y, theta) in m, m, rad in the arena frame (origin at the arena's centre). It
imports no other part of tailkit, so ``import tailkit`` gives ``tk.paper.START`` without the studies; each
study loads when imported:

* `tailkit.paper.experiments`: the experiments of Sec. VI-C (Figs. 9-12) and Sec. VI-D's other shapes;
* `tailkit.paper.sweep`: Fig. 8 and Fig. 12 over seeds;
* `tailkit.paper.regimes`: which kind of plan the search picks as alpha1 moves (Fig. 8's regimes).

The free-body study of Fig. 3 and the Appendix A calibration runs drive the physics, so they live with it
(`tailkit.sim.free_body`, `tailkit.sim.calibration_runs`).
"""

from __future__ import annotations

import math

#: Object start X_S = (-100 cm, 100 cm, 0 rad) and goal X_G = (100 cm, -100 cm, pi rad) (Sec. VI-C).
START = (-1.0, 1.0, 0.0)
GOAL = (1.0, -1.0, math.pi)
#: The robot starts 0.6 m behind the object (the paper gives no robot start; tailkit's choice).
ROBOT_START = (-1.6, 1.0, 0.0)
#: The Sec. VI-C experiments fix the object's rotation to clockwise.
DIRECTIONS = (-1,)

#: The four preferences of Fig. 8 (alpha1; alpha2 = 1 - alpha1, alpha3 = 0) ...
FIG8_ALPHA1 = (0.00001, 0.0001, 0.0002, 0.0003)
#: ... and the plans the paper reports for them.
FIG8_PAPER = ("20 U0", "12 U1", "1 U1 + 3 U2 + 2 U1", "4 U2")
#: Fig. 9's columns by label: (alpha1, alpha2, alpha3), the Fig. 8 preferences.
FIG9_PREFERENCES: dict[str, tuple[float, float, float]] = {
    label: (a1, 1.0 - a1, 0.0)
    for label, a1 in zip(("U0-only", "U1-only", "U1+U2", "U2-only"), FIG8_ALPHA1, strict=True)
}
#: Fig. 12's paths: label -> (alpha1, alpha2, alpha3), with (alpha1, alpha3) as the paper gives them.
FIG12_PREFERENCES: dict[str, tuple[float, float, float]] = {
    "Path-1": (3e-4, 1 - 3e-4 - 0.1, 0.1),
    "Path-2": (3e-4, 1 - 3e-4 - 0.4, 0.4),
    "Path-3": (1e-4, 1 - 1e-4 - 0.1, 0.1),
}
#: Fig. 12 counts an arrival within 30 cm of the goal.
ARRIVAL_RADIUS = 0.30
#: Trials a case in Figs. 9-12.
TRIALS = 10
