"""Plans exported as CasADi functions and as C code that run without ocpkit.

`to_function` wraps one built NLP (`OCP.build`) and its solver in a ``casadi.Function``:
``(x0, p[, w0]) -> (u0, X, U, tf)``. The OCP's numbers (bounds, final state) are fixed
at export; the initial state and the parameters are inputs, the initial guess an optional
one (otherwise the guess of the OCP's default start at export). `generate_c` writes that
function as self-contained C source for a solver CasADi can generate code for
(``sqpmethod`` with CasADi's own QP solver ``qrqp``), to compile with any C compiler and
call through ``casadi.external`` or from C.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from .._validation import check_bool
from ..errors import OptionError
from .session.auto import pick
from .solvers.auto import AUTO
from .solvers.base import Solver
from .solvers.registry import CODEGEN_SOLVER, SOLVERS, registered
from .solvers.scaling import MAX_GRADIENT, MIN_SCALE
from .statement.view import StatementOwner, StatementView

if TYPE_CHECKING:
    from .transcriptions.base import Transcription

__all__ = ["to_function", "generate_c", "CODEGEN_SOLVERS"]

#: Solvers whose ``nlpsol`` CasADi turns into self-contained C (`Solver.codegen_options`).
CODEGEN_SOLVERS = registered("codegen_options")


def to_function(
    ocp: StatementOwner,
    transcription: "Transcription",
    solver: str | Solver = AUTO,
    solver_options: Mapping[str, Any] | None = None,
    *,
    name: str = "ocp_plan",
    with_guess: bool = False,
    measured_initial: bool | None = None,
) -> ca.Function:
    """The plan of `ocp` as a ``casadi.Function`` of the initial state and the parameters.

    Parameters
    ----------
    ocp : OCP
        The problem; its initial state and parameters become the function's inputs.
    transcription : Transcription
        How the plan is transcribed (`OCP.build`).
    solver : {"auto", "sqpmethod", "ipopt", "fatrop"} or Solver
        A registered name or a `Solver`; ``"auto"`` (the default): the automatic choice
        among the solvers CasADi generates C code for (`Solver.codegen_options`).
    solver_options : dict, optional
        As for `OCP.solve`.
    name : str, optional
        The function's name (and the C symbol's, in `generate_c`).
    with_guess : bool, optional
        Add an input ``w0``, shape (nw,): the solver's start (`OCP.build`'s variable
        layout; ``sol._w`` of a solution of the same NLP is one). Default: the start
        `OCP.solve` would take at export.
    measured_initial : bool, optional
        Build the NLP as `ocpkit.controllers.MPC` does (every state fixed at node 0, path
        constraints on states not imposed there). Default: True unless the OCP fixes every
        initial state.

    Returns
    -------
    casadi.Function
        Inputs ``x0`` (nx,), ``p`` (n_par,) [, ``w0`` (nw,)]; outputs ``u0`` (nu,),
        ``X`` (nx, N+1), ``U`` (nu, N), ``tf`` (1,). Column-major like CasADi: ``X.T`` is
        ``Solution.x``.
    """
    _check_export(ocp, name, with_guess, measured_initial)
    st = ocp.statement
    nx = st.model.nx
    if measured_initial is None:
        measured_initial = set(st.initial) != set(range(nx))
    solver = pick(st, transcription, solver, solver_options, ("codegen_options",))[0]
    nlp = ocp.build(transcription, solver, solver_options, measured_initial=measured_initial)
    maps = nlp.maps
    initial = {i: st.initial.get(i, 0.0) for i in range(nx)} if measured_initial else st.initial
    lbx, ubx, lbg, ubg = maps.bounds(st.state_bounds, st.control_bounds,
                                     (st.horizon.lower, st.horizon.upper), initial, st.final,
                                     v_bounds=st.variable_bounds)
    (rows, idx), = [(r, i) for kind, r, i in maps.sources if kind == "initial"] or [(None, None)]
    x0 = ca.MX.sym("x0", nx)
    p = ca.MX.sym("p", int(nlp.p.numel()))
    sel = ca.DM(maps.ng, nx)
    if rows is not None and idx is not None:  # both set, or neither
        lbg[rows], ubg[rows] = 0.0, 0.0
        for r, i in zip(rows.tolist(), idx.tolist()):
            sel[r, i] = 1.0
    if measured_initial:  # as MPC: no bounds on the measured state itself
        lbx[maps.x_idx[0]], ubx[maps.x_idx[0]] = -np.inf, np.inf
    start, _ = st.start(nlp, None) if not measured_initial else (_measured_start(st, nlp), {})
    if with_guess:
        w0 = ca.MX.sym("w0", maps.nw)
        inputs, names = [x0, p, w0], ["x0", "p", "w0"]
    else:
        w0 = ca.DM(start)
        inputs, names = [x0, p], ["x0", "p"]
    if measured_initial:  # the measured state is the start at node 0
        keep = np.ones(maps.nw)
        keep[maps.x_idx[0]] = 0.0
        put = ca.DM(maps.nw, nx)
        for i, j in enumerate(maps.x_idx[0].tolist()):
            put[j, i] = 1.0
        w0 = w0 * ca.DM(keep) + ca.mtimes(put, x0)
    p_solver = p
    if nlp.scaling is not None:  # IPOPT's gradient rule at the start, as `ScaledCall` does
        g = nlp.scaling.grad(w0, p)
        s = ca.fmax(ca.fmin(1.0, MAX_GRADIENT / ca.fmax(ca.norm_inf(g), 1e-300)), MIN_SCALE)
        p_solver = ca.vertcat(p, s)
    res = nlp.solver(x0=w0, p=p_solver, lbx=ca.DM(lbx), ubx=ca.DM(ubx),
                     lbg=ca.DM(lbg) + ca.mtimes(sel, x0), ubg=ca.DM(ubg) + ca.mtimes(sel, x0))
    X, U, tf = nlp.traj(res["x"], p)[:3]
    return ca.Function(name, inputs, [U[:, 0], X, U, tf], names, ["u0", "X", "U", "tf"])


def _check_export(ocp: Any, name: Any, with_guess: Any, measured_initial: Any) -> None:
    """The arguments `to_function` and `generate_c` share, checked before anything is built."""
    if not isinstance(ocp, StatementOwner):
        raise TypeError(f"`ocp` must be an ocpkit OCP, got {type(ocp).__name__}")
    if not isinstance(name, str) or not name.isidentifier() or not name.isascii():
        raise ValueError(f"`name` must be a C identifier (letters, digits, '_'; not starting "
                         f"with a digit), got {name!r}")
    check_bool(with_guess, "with_guess")
    if measured_initial is not None:
        check_bool(measured_initial, "measured_initial")


def _measured_start(statement: StatementView, nlp) -> np.ndarray:
    """The default start of a measured-initial NLP: the OCP's default guess."""
    from .session.guess import resolve_guess

    m, tau = nlp.maps, nlp.node_tau
    model = statement.model
    g = resolve_guess(None, statement.default_guess(), tau, model.nx, model.nu)
    w0 = np.zeros(m.nw)
    if m.x_idx.size:
        w0[m.x_idx] = g.X(m.x_tau)
    w0[m.u_idx] = g.U(m.u_tau)
    w0[m.tf_idx] = g.tf
    return w0


def generate_c(
    ocp: StatementOwner,
    transcription: "Transcription",
    directory: str | Path,
    *,
    name: str = "ocp_plan",
    solver_options: Mapping[str, Any] | None = None,
    with_guess: bool = False,
    measured_initial: bool | None = None,
    with_header: bool = True,
) -> Path:
    """Write the plan function (`to_function`, solver ``sqpmethod`` with ``qrqp``: the
    first registered solver with `Solver.codegen_options`, under them) as C.

    Parameters
    ----------
    ocp : OCP
        The problem, as for `to_function`.
    transcription : Transcription
        How the plan is transcribed, as for `to_function`.
    directory : str or Path
        Where ``<name>.c`` (and ``<name>.h``) go; created if missing.
    name : str, optional
        The function's name, its C symbol and the files' stem (default ``"ocp_plan"``).
    solver_options : dict, optional
        sqpmethod options; ``qpsol`` must stay ``"qrqp"`` (the QP solvers qpOASES and OSQP
        are libraries CasADi does not generate).
    with_guess, measured_initial : bool, optional
        As for `to_function`.
    with_header : bool, optional
        Also write ``<name>.h``.

    Returns
    -------
    Path
        The C file. Compile it as a shared library (``cc -shared -fPIC -O2 <name>.c -o
        lib<name>.so -lm``) and load it with ``casadi.external(name, path)``, or link it
        into a C program (CasADi's generated API: ``<name>(arg, res, iw, w, mem)``).
    """
    _check_export(ocp, name, with_guess, measured_initial)
    check_bool(with_header, "with_header")
    if not isinstance(directory, (str, Path)):
        raise TypeError(f"`directory` must be a str or a Path, got {type(directory).__name__}")
    if Path(directory).exists() and not Path(directory).is_dir():
        raise ValueError(f"`directory` {str(directory)!r} exists and is not a folder")
    if solver_options is not None and not isinstance(solver_options, Mapping):
        raise OptionError(f"`solver_options` must be a dict, got {type(solver_options).__name__}")
    options = dict(solver_options or {})
    for key, needed in (SOLVERS[CODEGEN_SOLVER].codegen_options or {}).items():
        got = options.setdefault(key, needed)
        if got != needed:
            raise OptionError(f"`generate_c` needs {key}={needed!r} (CasADi generates no code "
                              f"for {got!r}), got {got!r}")
    fn = to_function(ocp, transcription, CODEGEN_SOLVER, options, name=name,
                     with_guess=with_guess, measured_initial=measured_initial)
    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    cg = ca.CodeGenerator(f"{name}.c", {"with_header": bool(with_header)})
    cg.add(fn)
    cg.generate(str(folder) + "/")
    return folder / f"{name}.c"
