"""The bundle adjustment: problem types, solver, start values, statistics, and the link to a project."""
