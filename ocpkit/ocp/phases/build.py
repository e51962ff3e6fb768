"""One phase of a `Trajectory`, transcribed on its own: its variables, rows and index maps.

A phase is transcribed by its own transcription into its own `NLPBuilder`, exactly as a
single `OCP` would be (same sorting by stage and priority, same index maps), except that
its horizon starts at a symbolic time ``t0`` (`NLPBuilder.t0`) that the trajectory later
replaces by the sum of the earlier phases' durations. The trajectory concatenates the
phases (`ocpkit.ocp.phases.trajectory`); the phase keeps an `NLP` view of its own slice of the
variables and rows, so that bounds, start points and `Solution` assembly are those of a
single OCP.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..._casadi.fastcall import BufferedCall
from ...errors import OCPDefinitionError
from ..nlp.builder import NLP, NLPBuilder, _IndexMaps, _selection

__all__ = ["PhaseBuild", "build_phase"]


@dataclass
class PhaseBuild:
    """A transcribed phase.

    Attributes
    ----------
    view : NLP
        The phase's variables ``w`` (nw_i,) and rows ``g`` (ng_i,) with their index maps
        (its solver is the trajectory's; `view.sizes` reports the trajectory's sizes).
    X, U : casadi.SX
        Node states (nx, N+1) and controls (nu, N) as expressions of ``w``.
    tf : casadi.SX or float
        The phase's duration.
    t0 : casadi.SX or None
        The start-time symbol (None for the first phase: it starts at 0).
    split : int
        Rows before the phase's last stage (junction rows go there, as that stage's gap).
    stage0 : list of (str, int, int)
        The first stage's variables ``(kind, start, n, prio)`` in order (junction gap rows).
    v_last, v_first : (int, int) or None
        ``(start, n)`` of the design variables at the phase's first and last stage.
    cost : BufferedCall
        ``{"w", "p", "t0"} -> {"f"}``, the phase's share of the objective.
    """

    view: NLP
    X: ca.SX
    U: ca.SX
    tf: ca.SX | float
    t0: ca.SX | None
    split: int
    stage0: list
    v_first: tuple | None
    v_last: tuple | None
    cost: BufferedCall


def build_phase(ocp, transcription, preset, prefix: str, t0: ca.SX | None) -> PhaseBuild:
    """Transcribe `ocp` with `transcription` for the solver `preset`.

    Parameters
    ----------
    ocp : OCP
        The phase's problem.
    transcription : Transcription
        How the phase is transcribed.
    preset : Solver
        The solver the trajectory's NLP is built for (a stage-wise one needs a stage-wise
        transcription).
    prefix : str
        Prepended to every row label ("phase 1 (glide): ").
    t0 : casadi.SX or None
        The phase's start time as a symbol.
    """
    if preset.stagewise and not transcription.stagewise_capable:
        raise OCPDefinitionError(
            f"{prefix}{preset.name} needs a stage-wise NLP; {type(transcription).__name__} "
            f"has none: use MultipleShooting or DirectCollocation for this phase")
    spec = ocp.statement.spec()
    if transcription.needs_mx or spec.mx:
        raise OCPDefinitionError(
            f"{prefix}a phase of a Trajectory must be assembled in SX; this one needs MX "
            f"({type(transcription).__name__} with its model): solve it as a single OCP")
    builder = NLPBuilder(spec.p)
    builder.t0 = t0
    X, U, tf = transcription.transcribe(spec, builder, stagewise=preset.stagewise)
    blocks, cblocks = builder.stage_ordered()
    w = ca.vertcat(*[b.sym for b in blocks])
    g = ca.vertcat(*[c.expr for c in cblocks]) if cblocks else ca.SX(0, 1)
    maps = _IndexMaps.from_blocks(blocks, cblocks, ocp.model.nx, ocp.model.nu)
    maps.row_labels = [prefix + r for r in maps.row_labels]
    N = transcription.N
    split = sum(int(c.expr.numel()) for c in cblocks if c.stage < N)
    offsets, at = {}, 0
    stage0, v_first, v_last = [], None, None
    for b in blocks:
        n = int(b.sym.numel())
        offsets[id(b.sym)] = at
        if b.stage == 0:
            stage0.append((b.kind, at, n, b.prio))
        if b.kind == "v":
            v_first = v_first or (at, n)
            v_last = (at, n)
        at += n
    zero = (lambda e: e) if t0 is None else (lambda e: ca.substitute(e, t0, ca.SX(0)))
    outs = [zero(X), zero(U), zero(ca.SX(tf))]
    if builder.control_points is not None:
        outs.append(zero(builder.control_points[1]))
    traj = ca.Function("phase_traj", [w, spec.p], outs)
    picks = (_selection(ca.vertcat(ca.vec(outs[0]), ca.vec(outs[1]), outs[2]), w)
             if len(outs) == 3 else None)
    carried = None
    if builder.carried:  # start values of carried copies (a phase's t0 taken as 0 there)
        idx = np.concatenate([offsets[id(v)] + np.arange(v.numel()) for v, _ in builder.carried])
        carried = (idx, ca.Function("phase_carried", [w, spec.p],
                                    [zero(ca.vertcat(*[e for _, e in builder.carried]))]))
    view = NLP(solver=None, traj=traj, maps=maps, w=w, g=g, f=builder.f, p=spec.p,
               picks=picks, carried=carried,
               control_roots=None if builder.control_points is None
               else builder.control_points[0])
    view.spec, view.transcription, view.preset = spec, transcription, preset
    t0_in = t0 if t0 is not None else ca.SX.sym("t0_unused")
    cost = BufferedCall(ca.Function("phase_cost", [w, spec.p, t0_in], [ca.SX(builder.f)],
                                    ["w", "p", "t0"], ["f"]))
    return PhaseBuild(view=view, X=X, U=U, tf=tf, t0=t0, split=split, stage0=stage0,
                      v_first=v_first, v_last=v_last, cost=cost)
