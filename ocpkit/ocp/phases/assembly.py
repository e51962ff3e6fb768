"""The one NLP of a `Trajectory`: its phases phase after phase, joined by junction rows.

Variables: phase 0's (in its own stage order), then phase 0's junction controls (fatrop
only), then phase 1's, ... Rows: phase i's rows before its last stage, then the junction
rows to phase i+1 (the last stage's gap rows, so that a stage-wise solver sees one long
chain of stages), then the rest of phase i's rows. A trajectory of one phase is therefore
exactly the plain OCP's NLP. Start times: phase j's ``t0`` symbol is replaced by the sum of
the earlier durations; parameters of the same name are replaced by the first phase's.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import casadi as ca
import numpy as np

from ...errors import OCPDefinitionError
from ..nlp.builder import NLP
from ..nlp.stages import with_stage_structure
from ..session.size_guard import check_phases_size
from ..solvers.quiet import build_nlpsol
from ..solvers.registry import resolve_options, solver_preset
from ..solvers.scaling import solver_problem
from .build import PhaseBuild, build_phase
from .junctions import junction_rows

__all__ = ["BuiltTrajectory", "assemble"]


@dataclass
class BuiltTrajectory:
    """A built trajectory NLP and where each phase sits in it.

    Attributes
    ----------
    nlp : NLP
        The solver and its warm instance (``maps`` has only ``nw`` and ``ng``).
    phases : list of PhaseBuild
    var_slices : list of slice
        Each phase's variables in ``w``.
    row_maps : list of ndarray
        Each phase's rows in ``g`` (global row of each local row).
    junction_rows : ndarray, shape (m,)
        Global rows of the junction and link rows, with `junction_lb`, `junction_ub`,
        `junction_labels`.
    jc_idx, jc_from : ndarray
        Junction controls in ``w`` and the variables whose start values they copy.
    param_names : list of str
        The trajectory's parameters, in the order of ``p``.
    """

    nlp: NLP
    phases: list[PhaseBuild]
    var_slices: list[slice]
    row_maps: list[np.ndarray]
    junction_rows: np.ndarray
    junction_lb: np.ndarray
    junction_ub: np.ndarray
    junction_labels: list[str]
    jc_idx: np.ndarray
    jc_from: np.ndarray
    param_names: list[str]
    key: tuple = field(default=())
    #: ``(numbers key, w0)``: the default start of the last solve without a guess.
    default_start: tuple | None = field(default=None, repr=False)


def _named(ocp, values: dict) -> dict:
    return {ocp.model.state_names[i]: v for i, v in values.items()}


def _check_stagewise_time(ocps, prefixes) -> None:
    for j, o in enumerate(ocps):
        if j == 0 or not o.statement.spec().uses_time:
            continue
        if any(p.horizon.free for p in ocps[:j]):
            raise OCPDefinitionError(
                f"{prefixes[j]}uses `ocp.t` after a free-time phase: its start time (a sum of "
                f"earlier durations) would couple non-adjacent stages, so this trajectory "
                f"cannot be laid out stage-wise (fatrop); use solver='ipopt'")


def assemble(traj, transcriptions, solver, solver_options) -> BuiltTrajectory:
    """Build the trajectory's NLP (see the module docstring)."""
    t_start = time.perf_counter()
    check_phases_size(transcriptions, [o.statement.model for o in traj.phases])
    preset = solver_preset(solver)
    suggested: dict = {}
    for tr in transcriptions:
        suggested.update(tr.solver_defaults(preset))
    options = resolve_options(preset, solver_options, suggested=suggested)
    ocps, prefixes = traj.phases, traj._prefixes()
    if preset.stagewise:
        _check_stagewise_time(ocps, prefixes)
    builds = []
    for j, (o, tr) in enumerate(zip(ocps, transcriptions)):
        t0 = ca.SX.sym(f"t0_{j}") if j > 0 else None
        builds.append(build_phase(o, tr, preset, prefixes[j], t0))
    # design variables shared by name: the earliest phase that has each entry
    from .junctions import _layout_entries

    owners: dict = {}
    for P in builds:
        for e in _layout_entries(P.view.spec.variable_layout):
            owners.setdefault(e, (P, P.view.w))
    w_parts, g_parts = [], []
    var_slices, row_maps = [], []
    j_rows, j_lb, j_ub, j_labels, jc_idx, jc_from = [], [], [], [], [], []
    at_w = at_g = 0
    for i, P in enumerate(builds):
        nw, ng = int(P.view.w.numel()), int(P.view.g.numel())
        var_slices.append(slice(at_w, at_w + nw))
        w_parts.append(P.view.w)
        at_w += nw
        rmap = np.empty(ng, int)
        rmap[:P.split] = at_g + np.arange(P.split)
        if P.split:
            g_parts.append(P.view.g[:P.split])
        at_g += P.split
        if i + 1 < len(builds):
            Q = builds[i + 1]
            rows, lb, ub, labels, jc, jc_src = junction_rows(
                P, Q, P.view.w, Q.view.w, continuity=traj.continuity,
                stagewise=preset.stagewise, prefix=prefixes[i + 1], owners=owners,
                fixed=(_named(ocps[i], ocps[i].statement.final),
                       _named(ocps[i + 1], ocps[i + 1].statement.initial)))
            link_rows = [lk for lk in traj._links if lk.j == i + 1]
            if link_rows and preset.stagewise:
                raise OCPDefinitionError(
                    f"{prefixes[i + 1]}a `link` relation couples the start of a phase with "
                    f"the end of another: it cannot be laid out stage-wise (fatrop); use "
                    f"solver='ipopt'")
            parts, lbl, ubl = [rows], [lb], [ub]
            for lk in link_rows:
                Pi = builds[lk.i]
                xf = Pi.X[:, Pi.view.transcription.N]
                g = ca.substitute(lk.rows.g, ca.vertcat(lk.xf, lk.x0), ca.vertcat(xf, Q.X[:, 0]))
                parts.append(g)
                lbl.append(lk.rows.lb)
                ubl.append(lk.rows.ub)
                labels = labels + [f"{prefixes[i + 1]}link {lk.index} (phase {lk.i} to "
                                   f"phase {lk.j}) row {r}" for r in range(int(g.numel()))]
            rows = ca.vertcat(*parts)
            m = int(rows.numel())
            g_parts.append(rows)
            j_rows.append(at_g + np.arange(m))
            j_lb.append(np.concatenate(lbl))
            j_ub.append(np.concatenate(ubl))
            j_labels.extend(labels)
            at_g += m
            n_jc = int(jc.numel())
            if n_jc:
                w_parts.append(jc)
                jc_idx.append(at_w + np.arange(n_jc))
                at_w += n_jc
                jc_from.append(at_w + jc_src)  # phase i+1 starts right after them
        rest = ng - P.split
        if rest:
            rmap[P.split:] = at_g + np.arange(rest)
            g_parts.append(P.view.g[P.split:])
            at_g += rest
        row_maps.append(rmap)
    w = ca.vertcat(*w_parts)
    g = ca.vertcat(*[gp for gp in g_parts if gp.numel()]) if at_g else ca.SX(0, 1)
    f = sum((P.view.f for P in builds[1:]), builds[0].view.f)
    # start times and shared parameters
    old, new = [], []
    elapsed = ca.SX(0)
    for j, P in enumerate(builds):
        if P.t0 is not None:
            old.append(P.t0)
            new.append(elapsed)
        elapsed = elapsed + P.tf
    first: dict = {}
    for o in ocps:
        for name, sym in o.statement.parameter_symbols.items():
            if name in first:
                if first[name].numel() != sym.numel():
                    raise OCPDefinitionError(
                        f"parameter {name!r} has {first[name].numel()} entries in one phase "
                        f"and {sym.numel()} in another: a shared parameter needs one size")
                old.append(sym)
                new.append(first[name])
            else:
                first[name] = sym
    p = ca.vertcat(*first.values()) if first else ca.SX(0, 1)
    if old:
        g, f = ca.substitute([g, f], [ca.vertcat(*old)], [ca.vertcat(*new)])
    eq = np.zeros(at_g, bool)
    for P, rmap in zip(builds, row_maps):
        eq[rmap] = P.view.maps.equality
    jrows = np.concatenate(j_rows) if j_rows else np.zeros(0, int)
    jlb = np.concatenate(j_lb) if j_lb else np.zeros(0)
    jub = np.concatenate(j_ub) if j_ub else np.zeros(0)
    eq[jrows] = jlb == jub
    nlp = _solver(w, f, g, p, preset, options, eq)
    nlp.build_time = time.perf_counter() - t_start
    sizes = nlp.sizes()
    for P in builds:  # a phase's view reports the trajectory's sizes
        P.view._sizes = sizes
        P.view.solver = nlp.solver
    return BuiltTrajectory(
        nlp=nlp, phases=builds, var_slices=var_slices, row_maps=row_maps,
        junction_rows=jrows, junction_lb=jlb, junction_ub=jub, junction_labels=j_labels,
        jc_idx=np.concatenate(jc_idx) if jc_idx else np.zeros(0, int),
        jc_from=np.concatenate(jc_from) if jc_from else np.zeros(0, int),
        param_names=list(first))


def _solver(w, f, g, p, preset, options: dict, eq: np.ndarray) -> NLP:
    """The ``nlpsol`` of the assembled problem and its warm instance, as `NLPBuilder.finish`
    makes them (`solver_problem`: fatrop's NaN-safe, scaled cost; equality flags where the
    solver takes them).
    """
    opts = with_stage_structure(options, None)  # phases: CasADi detects the stages
    if preset.equality_flags:
        opts["equality"] = [bool(e) for e in eq]
    problem, scaling = solver_problem(w, f, g, p, preset)
    if preset.problem_options is not None:  # sqp_hpipm's convexified Hessian, say
        opts = preset.problem_options(problem, opts)
    solver = build_nlpsol("trajectory", preset, problem, opts)
    maps = SimpleNamespace(nw=int(w.numel()), ng=int(g.numel()))
    nlp = NLP(solver=solver, traj=None, maps=maps, w=w, g=g, f=f, p=p, options=opts,
              source=problem, scaling=scaling)
    nlp.preset = preset  # the warm-start instance is built by the first warm start
    return nlp
