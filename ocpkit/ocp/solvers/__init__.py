"""The solvers ocpkit wraps: their presets, option names and values, objective scaling,
NaN-safe wrapping, repeatable instances and quiet output.
"""
