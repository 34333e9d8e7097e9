"""Planning with the motion primitives (Kim & Shell, Sec. V): the particle RRT, objectives and search."""
