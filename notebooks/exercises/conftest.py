"""nbval runs the instructor versions (source/) only: nbgrader's working folders hold student copies."""

collect_ignore_glob = ["release/*", "submitted/*", "autograded/*", "feedback/*", "source_with_tests/*", "solution/*"]
