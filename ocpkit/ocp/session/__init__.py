"""The session around a statement: the build cache, start points, the start-point guard,
the diagnostics that turn a solver's result into a `Solution`, and the one solve loop.
"""
