"""nbgrader configuration of the tailkit lab exercises: run nbgrader from this folder (see README.md)."""

c = get_config()  # noqa: F821 -- nbgrader's config loader provides get_config

# nbgrader reads this file from the folder it is started in, which is the course folder: source/<lab>/
# holds the instructor versions; nbgrader writes release/, submitted/, autograded/, feedback/ and
# gradebook.db beside it (all ignored by git).
c.CourseDirectory.course_id = "tailkit"

# What replaces a solution in the student version.
c.ClearSolutions.code_stub = {"python": "# YOUR CODE HERE\nraise NotImplementedError()"}
c.ClearSolutions.text_stub = "YOUR ANSWER HERE"

# Exercise 6 drives the simulated robot: a closed-loop cell takes about a minute on a laptop in full mode.
# A cell that runs longer than this is stopped, so a student's endless loop cannot hang the grader.
c.Execute.timeout = 600
