"""`report`: a solve in a few lines of text, for a person to read.

``print(sol.report())`` says what the solver said (status, message, iterations, times), what
it solved (the NLP's size, the transcription and solver), what came out (cost, final time),
which constraints the returned point violates (the worst by name) and the re-simulation
verdict (`ocpkit.ocp.solution.verdict`): whether the plan holds between its nodes too.
"""

from __future__ import annotations

from typing import Any

from ...errors import OCPDefinitionError

__all__ = ["solution_report", "trajectory_report", "trajectory_report_lines", "verdict_lines"]

#: How many violated constraints a report names.
SHOWN_VIOLATIONS = 5


def _word(success: bool, status: str) -> str:
    return f"success ({status})" if success else f"FAILED ({status})"


def _violation_lines(violations: list) -> list[str]:
    if not violations:
        return ["  violations  none above 1e-6"]
    lines = [f"  violations  {len(violations)}, the worst:"]
    lines += [f"              {v}" for v in violations[:SHOWN_VIOLATIONS]]
    if len(violations) > SHOWN_VIOLATIONS:
        lines.append(f"              ... and {len(violations) - SHOWN_VIOLATIONS} more")
    return lines


def verdict_lines(sol: Any) -> list[str]:
    """The verdict's lines: its summary and one ``WARNING`` per failed check.

    Computes the verdict (``sol.verdict``) if it is not yet; a plan that cannot be
    re-simulated (a loaded user model, a re-simulation that fails) says why instead.
    """
    try:
        v = sol.verdict
    except (OCPDefinitionError, RuntimeError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return [f"  verdict     not available: {first}"]
    lines = [f"  verdict     {v.summary()}"]
    lines += [f"              WARNING: {w}" for w in v.warnings]
    return lines


def solution_report(sol: Any) -> str:
    """The report of a `Solution` (``Solution.report``); see the module docstring."""
    st = sol.stats
    lines = [
        f"Solution: {_word(sol.success, sol.status)}",
        f"  message     {sol.message}",
        f"  cost        {sol.cost:.10g}",
        f"  tf          {sol.tf:.6g} s",
        f"  mesh        N={sol.N} ({st.transcription or 'transcription unknown'}), "
        f"solver {st.solver or 'unknown'}",
        f"  NLP         {st.n_variables} variables, {st.n_constraints} constraints; "
        f"nonzeros: Jacobian {st.nnz_jacobian}, Hessian {st.nnz_hessian}",
        f"  iterations  {st.iterations}",
        f"  time        solve {st.solve_time:.3g} s, build {st.build_time:.3g} s",
        f"  max viol.   {st.max_violation:.3g}",
    ]
    if st.mesh_history:
        last = st.mesh_history[-1]
        lines.append(f"  refinement  {len(st.mesh_history)} rounds, last N={last.get('N')}, "
                     f"estimated error {last.get('max_error', float('nan')):.3g}")
    lines += _violation_lines(sol.violations)
    lines += verdict_lines(sol)
    return "\n".join(lines)


def trajectory_report(traj: Any) -> str:
    """The report of a `TrajectorySolution` (``TrajectorySolution.report``): the trajectory's
    numbers, then one line per phase, then the verdict over all phases.
    """
    return "\n".join(trajectory_report_lines(traj) + verdict_lines(traj))


def trajectory_report_lines(traj: Any) -> list[str]:
    """`trajectory_report` without the verdict (nothing re-simulated), as lines."""
    st = traj.stats
    lines = [
        f"TrajectorySolution: {_word(traj.success, traj.status)}",
        f"  message     {traj.message}",
        f"  cost        {traj.cost:.10g}",
        f"  tf          {traj.tf:.6g} s",
        f"  solver      {st.solver}",
        f"  NLP         {st.n_variables} variables, {st.n_constraints} constraints; "
        f"nonzeros: Jacobian {st.nnz_jacobian}, Hessian {st.nnz_hessian}",
        f"  iterations  {st.iterations}",
        f"  time        solve {st.solve_time:.3g} s, build {st.build_time:.3g} s",
        f"  max viol.   {st.max_violation:.3g}",
    ]
    for k, (s, t0) in enumerate(zip(traj.phases, traj.start_times)):
        lines.append(f"  phase {k}     t0={float(t0):.6g} s, duration {s.tf:.6g} s, N={s.N} "
                     f"({s.stats.transcription}), cost {s.cost:.8g}")
    lines += _violation_lines(traj.violations)
    return lines
