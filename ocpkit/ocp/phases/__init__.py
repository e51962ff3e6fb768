"""Phases: a `Trajectory` of OCPs joined in time, its one NLP and its `TrajectorySolution`."""
