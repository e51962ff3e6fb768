"""The memory and time an NLP build will take, estimated from its sizes before it starts.

A transcription's NLP grows with the intervals ``N``, the integrator steps per interval
(``substeps`` times the integrator's stages: Euler 1, RK4 4) or the collocation points
(``degree`` per interval), and with the model: each step copies the model's expression graph
(its ``f``'s instructions) plus a few operations per state. The estimate counts those
expression nodes and charges each the memory and build time measured on P1 and P3
(MultipleShooting with RK4 and DirectCollocation at N = 400 and 1,600, IPOPT and fatrop:
1.1 to 2.0 KiB and 50 to 70 microseconds per node, derivatives and solver memory included, on
a busy two-core machine). It takes the low end, 1 KiB and 20 microseconds, so that what it
refuses surely does not fit: the memory the system has (`ocpkit._resources`) or an hour.
"""

from __future__ import annotations

from typing import Any

from ..._resources import check_budget

__all__ = ["BYTES_PER_NODE", "SECONDS_PER_NODE", "nlp_estimate", "check_nlp_size",
           "check_phases_size"]

#: Memory per expression node of an NLP [bytes] (graph, derivatives, solver memory).
BYTES_PER_NODE = 1024.0
#: Build time per expression node [s].
SECONDS_PER_NODE = 2e-5
#: Stages of an integrator step (one model evaluation each); others count one per interval.
_STAGES = {"euler": 1, "rk4": 4}


def _model_nodes(model: Any) -> int:
    """Instructions of the model's dynamics function (10 per state when it cannot say)."""
    try:
        return max(int(model.f.n_instructions()), 1)
    except (AttributeError, RuntimeError, TypeError):
        return 10 * max(int(model.nx), 1)


def nlp_estimate(transcription: Any, model: Any) -> tuple[int, int, str]:
    """``(expression nodes, variables, what)`` of `transcription`'s NLP for `model`.

    Parameters
    ----------
    transcription : Transcription
        Its ``N`` and, where it has them, ``substeps`` and ``integrator`` or ``degree``.
    model : Model
        Its ``nx``, ``nu`` and dynamics function ``f``.

    Returns
    -------
    nodes : int
        Expression nodes: model evaluations x (the model's instructions + 2 per state).
    variables : int
        The NLP's variables: states at the nodes (and collocation points) and controls.
    what : str
        The sizes, naming the arguments, for a message.
    """
    N, nx, nu = int(transcription.N), int(model.nx), int(model.nu)
    degree = getattr(transcription, "degree", None)
    substeps = getattr(transcription, "substeps", None)
    per_eval = _model_nodes(model) + 2 * nx
    if degree:
        evals = N * int(degree)
        per_eval += (int(degree) + 1) * nx  # the polynomial's derivative at each point
        variables = (N + 1) * nx + N * nu + N * int(degree) * nx
        what = f"`N` = {N:,}, `degree` = {int(degree)}"
    else:
        steps = int(substeps or 1)
        evals = N * steps * _STAGES.get(str(getattr(transcription, "integrator", "")), 1)
        variables = (N + 1) * nx + N * nu
        what = f"`N` = {N:,}" + (f", `substeps` = {steps:,}" if substeps else "")
    return evals * per_eval, variables, f"{what}; nx = {nx}, nu = {nu}"


def check_nlp_size(transcription: Any, model: Any, memory: int | None = None) -> None:
    """Refuse a build whose estimate (`nlp_estimate`) passes the memory or the time limit.

    Parameters
    ----------
    transcription : Transcription
        The transcription about to be built.
    model : Model
        The OCP's model.
    memory : int, optional
        The memory limit [bytes]; default what the system has available.

    Raises
    ------
    ValueError
        With the estimate (memory or time, expression nodes and variables) and the limit.
    """
    nodes, variables, what = nlp_estimate(transcription, model)
    check_budget(f"{type(transcription).__name__}({what})", nodes * BYTES_PER_NODE,
                 nodes * SECONDS_PER_NODE,
                 f"an NLP of about {nodes:.2g} expression nodes and {variables:,} variables",
                 memory=memory, hint="a smaller `N`, fewer `substeps` or a lower `degree`")


def check_phases_size(transcriptions: Any, models: Any, memory: int | None = None) -> None:
    """Refuse a multi-phase build whose phases together pass the memory or the time limit.

    Parameters
    ----------
    transcriptions : sequence of Transcription
        One per phase.
    models : sequence of Model
        Each phase's model, in the same order.
    memory : int, optional
        The memory limit [bytes]; default what the system has available.

    Raises
    ------
    ValueError
        With the summed estimate, each phase's sizes named by its index, and the limit.
    """
    nodes, variables, parts = 0, 0, []
    for k, (tr, model) in enumerate(zip(transcriptions, models)):
        n, v, what = nlp_estimate(tr, model)
        nodes, variables = nodes + n, variables + v
        parts.append(f"phase {k}: {type(tr).__name__}({what})")
    check_budget("; ".join(parts), nodes * BYTES_PER_NODE, nodes * SECONDS_PER_NODE,
                 f"an NLP of about {nodes:.2g} expression nodes and {variables:,} variables",
                 memory=memory, hint="a smaller `N`, fewer `substeps` or a lower `degree`")
