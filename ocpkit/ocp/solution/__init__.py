"""`Solution`: the plan a solve returns, its sampling, save/load, re-simulation and verdict."""
