"""Physics simulation (pymunk) of the robot, its chain tail and the object, and the simulated robot.

``tailkit.sim`` offers the simulated robot and its setup; the modules below hold the rest:
`tailkit.sim.scene` (the pymunk scene), `tailkit.sim.physical_primitives` (U0-U2 driven physically),
`tailkit.sim.variability` (what varies from run to run), `tailkit.sim.free_body` (Fig. 3's experiment),
`tailkit.sim.calibration_runs` (Appendix A's protocol) and `tailkit.sim.contacts` (what the tail does to
the object).
"""

from tailkit.sim.physical_primitives import DriveRules, PrimitiveDriver, PrimitiveRun
from tailkit.sim.robot import (
    SimulatedRobot,
    load_sim_models,
    robot_primitive_set,
    simulated_primitive_set,
    simulated_system,
)
from tailkit.sim.scene import Scene, SimConfig
from tailkit.sim.variability import Variability, Variation

__all__ = [
    "DriveRules",
    "PrimitiveDriver",
    "PrimitiveRun",
    "Scene",
    "SimConfig",
    "SimulatedRobot",
    "Variability",
    "Variation",
    "load_sim_models",
    "robot_primitive_set",
    "simulated_primitive_set",
    "simulated_system",
]
