"""Physics simulation (pymunk) of the robot, its chain tail and the object, and the simulated robot.

``tailkit.sim`` offers the simulated robot and its setup; the modules below hold the rest:
`tailkit.sim.scene` (the pymunk scene), `tailkit.sim.physical_primitives` (U0-U2 driven physically),
`tailkit.sim.free_body` (Fig. 3's experiment) and `tailkit.sim.calibration_runs` (Appendix A's protocol).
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

__all__ = [
    "DriveRules",
    "PrimitiveDriver",
    "PrimitiveRun",
    "Scene",
    "SimConfig",
    "SimulatedRobot",
    "load_sim_models",
    "robot_primitive_set",
    "simulated_primitive_set",
    "simulated_system",
]
