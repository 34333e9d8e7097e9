"""Physics simulation (pymunk) of the robot, its chain tail and the object."""
