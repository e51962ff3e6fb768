"""The solvers ocpkit wraps: their presets, option names and values, objective scaling,
NaN-safe wrapping, repeatable instances and quiet output. Each solver is a `Solver` (`base`)
defined in its own module (`ipopt`, `fatrop`, `sqpmethod`) and listed in `registry`.
"""
