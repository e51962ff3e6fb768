"""ocpkit: optimal control in a few lines of Python, on CasADi.

Subpackages: `ocpkit.dynamics` (models, rollouts), `ocpkit.ocp` (problem statements,
transcriptions, solutions), `ocpkit.controllers` (LQR and tracking), `ocpkit.bench`
(problem library and benchmark studies).
"""

__version__ = "0.1.0"
