"""A convexified Hessian of the Lagrangian that cannot fail, for sqpmethod's ``hess_lag``.

sqpmethod's own ``"eigen-clip"`` (and ``"eigen-reflect"``) convexification splits the
Hessian into the strongly connected components of its sparsity (the stage blocks of an
optimal control problem) and diagonalizes each block with a symmetric QR iteration of its
own, which gives up after ``max_iter_eig`` iterations; sqpmethod then stops inside the
iteration without a return status. That iteration chooses its active window from the
leading and trailing zeros of the tridiagonal's off-diagonal only: once an off-diagonal
inside the window deflates to zero, the QR steps run across the split with the Wilkinson
shift of the bottom sub-block, the rotations stop at the zero (the bottom sub-block never
changes) and the top sub-block iterates with a shift that is not its own. With a pair of
eigenvalues nearly symmetric about that shift, as the ``+-a`` pair of the rank-two blocks
that the constraint multipliers give a stage of the P3 plan, it converges by
``|lambda_2 / lambda_1|`` a step: 0.988 on one of P3's blocks at its first iterate (1876
steps, past the ``max_iter_eig`` of 1000), 1.000 on another (``+-0.04022``: not within
50000). Its deflation test, relative to the two neighbouring diagonal entries only, also
never deflates the round-off entries (1e-23 beside 1e-16) of such a block.

`convexified_hessian` returns the same convexification computed by LAPACK's symmetric
eigensolver (``numpy.linalg.eigh``) instead: the same blocks, each block's eigenvalues
below the margin lifted to it (``"eigen-clip"``) or their magnitudes taken first
(``"eigen-reflect"``), the same block-dense sparsity (so a Riccati QP solver keeps its
stage structure). Blocks of equal size are decomposed together, one stacked call per size;
a block that Gershgorin's bound already shows to have no eigenvalue below the margin is
kept as it is.
A non-finite Hessian gives a NaN one (the QP solver or the line search then fails by
name). `hessian_options` swaps it in for sqpmethod's own convexification.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["BlockConvexify", "convexified_hessian", "hessian_options", "STRATEGIES"]

#: sqpmethod's convexification strategies that `hessian_options` computes itself.
STRATEGIES = ("eigen-clip", "eigen-reflect")


def _blocks(sparsity: ca.Sparsity) -> list[np.ndarray]:
    """The variables of each strongly connected component of ``sparsity + sparsity'``,
    sorted within each (CasADi's blocks for its eigenvalue convexification).
    """
    n_blocks, index, offset = (sparsity + sparsity.T).scc()
    index = np.asarray(index, dtype=int)
    return [np.sort(index[offset[k]:offset[k + 1]]) for k in range(n_blocks)]


class BlockConvexify(ca.Callback):
    """The nonzeros of a block-wise convexified symmetric matrix from those of the matrix.

    Parameters
    ----------
    name : str
        The function's name.
    sparsity : casadi.Sparsity
        The sparsity of the (symmetric) input matrix, shape (n, n).
    margin : float
        The smallest eigenvalue of every block after convexification (>= 0).
    reflect : bool
        Take each eigenvalue's magnitude before lifting it to `margin` (``"eigen-reflect"``);
        otherwise eigenvalues below `margin` become `margin` (``"eigen-clip"``).

    Attributes
    ----------
    out_sparsity : casadi.Sparsity
        Shape (n, n): every block dense (the input's, with the zeros inside a block made
        structural nonzeros). The input is ``(sparsity.nnz(), 1)`` and the output
        ``(out_sparsity.nnz(), 1)``, both in CasADi's column-major nonzero order.
    """

    def __init__(self, name: str, sparsity: ca.Sparsity, margin: float = 1e-7,
                 reflect: bool = False) -> None:
        ca.Callback.__init__(self)
        self.margin, self.reflect = float(margin), bool(reflect)
        self.in_nnz = int(sparsity.nnz())
        by_size: dict[int, list[np.ndarray]] = {}
        for block in _blocks(sparsity):
            by_size.setdefault(block.size, []).append(block)
        rows = np.concatenate([np.repeat(b, b.size) for bs in by_size.values() for b in bs])
        cols = np.concatenate([np.tile(b, b.size) for bs in by_size.values() for b in bs])
        n = sparsity.size1()
        self.out_sparsity = ca.Sparsity.triplet(n, n, rows.tolist(), cols.tolist())
        self.out_nnz = int(self.out_sparsity.nnz())
        # per block size m: (n_m, m, m) gather indices into the input nonzeros (in_nnz: an
        # entry that is no nonzero, read as 0) and scatter indices into the output's
        self.groups: list[tuple[np.ndarray, np.ndarray]] = []
        for blocks in by_size.values():
            m = blocks[0].size
            # get_nz(rows, cols): the nonzero positions of the rows x cols submatrix (-1: none)
            gather = np.array([sparsity.get_nz(b.tolist(), b.tolist()) for b in blocks],
                              dtype=np.int64).reshape(-1, m, m)
            gather[gather < 0] = self.in_nnz
            scatter = np.array([self.out_sparsity.get_nz(b.tolist(), b.tolist())
                                for b in blocks], dtype=np.int64).reshape(-1, m, m)
            self.groups.append((gather, scatter))
        self.construct(name, {})

    # -- casadi.Callback interface ------------------------------------------------------
    def get_n_in(self) -> int:
        """One input: the matrix's nonzeros."""
        return 1

    def get_n_out(self) -> int:
        """One output: the convexified matrix's nonzeros."""
        return 1

    def get_name_in(self, i: int) -> str:
        """``h``."""
        return "h"

    def get_name_out(self, i: int) -> str:
        """``h_convex``."""
        return "h_convex"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        """Dense, shape (in_nnz, 1)."""
        return ca.Sparsity.dense(self.in_nnz, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        """Dense, shape (out_nnz, 1)."""
        return ca.Sparsity.dense(self.out_nnz, 1)

    def has_eval_buffer(self) -> bool:
        """Evaluated on CasADi's buffers (`eval_buffer`), without conversions."""
        return True

    def eval_buffer(self, arg: list, res: list) -> int:
        """`convexify` from CasADi's input buffer into its output buffer."""
        h = np.frombuffer(arg[0], dtype=np.float64, count=self.in_nnz)
        out = np.frombuffer(res[0], dtype=np.float64, count=self.out_nnz)
        out[:] = self.convexify(h)
        return 0

    def eval(self, arg: list) -> list:
        """`convexify` on CasADi matrices (used when buffers are not)."""
        return [self.convexify(np.asarray(arg[0], dtype=float).reshape(-1))]

    # -- the computation ----------------------------------------------------------------
    def convexify(self, h: np.ndarray) -> np.ndarray:
        """The output nonzeros, shape (out_nnz,), from the input nonzeros `h` (in_nnz,)."""
        if not np.all(np.isfinite(h)):
            return np.full(self.out_nnz, np.nan)
        padded = np.append(h, 0.0)
        out = np.empty(self.out_nnz)
        for gather, scatter in self.groups:
            blocks = padded[gather]  # (n_m, m, m)
            blocks = 0.5 * (blocks + np.swapaxes(blocks, 1, 2))  # round-off asymmetry
            if blocks.shape[1] == 1:
                lam = blocks[:, 0, 0]
                out[scatter[:, 0, 0]] = np.maximum(np.abs(lam) if self.reflect else lam,
                                                   self.margin)
                continue
            # a block whose Gershgorin bound is at least the margin keeps its eigenvalues
            diag = np.diagonal(blocks, axis1=1, axis2=2)
            bound = (2 * diag - np.abs(blocks).sum(axis=2)).min(axis=1)
            todo = bound < self.margin
            out[scatter[~todo]] = blocks[~todo]
            if todo.any():
                lam, vec = np.linalg.eigh(blocks[todo])
                lam = np.maximum(np.abs(lam) if self.reflect else lam, self.margin)
                out[scatter[todo]] = (vec * lam[:, None, :]) @ np.swapaxes(vec, 1, 2)
        return out


def convexified_hessian(problem: Mapping[str, Any], strategy: str = "eigen-clip",
                        margin: float = 1e-7) -> ca.Function:
    """sqpmethod's ``hess_lag``: the exact Hessian of the Lagrangian, convexified per block.

    Parameters
    ----------
    problem : mapping
        ``x`` (nw, 1), ``p`` (np, 1), ``f`` (1, 1), ``g`` (ng, 1): SX or MX expressions.
    strategy : {"eigen-clip", "eigen-reflect"}
        As sqpmethod's ``convexify_strategy``.
    margin : float
        As sqpmethod's ``convexify_margin``: the smallest eigenvalue of each block.

    Returns
    -------
    casadi.Function
        ``(x, p, lam_f, lam_g) -> hess_gamma_x_x``, shape (nw, nw), symmetric, block-dense.
        It holds the `BlockConvexify` it calls as its attribute ``convexify`` (CasADi keeps
        no reference to a Python callback): keep this object, not only a copy CasADi hands
        back (``solver.get_function("nlp_hess_l")``), as long as a solver uses it.
    """
    x, p, f, g = problem["x"], problem["p"], problem["f"], problem["g"]
    sym = ca.SX.sym if isinstance(x, ca.SX) else ca.MX.sym
    lam_f, lam_g = sym("lam_f"), sym("lam_g", g.numel())
    lagrangian = lam_f * f + (ca.dot(lam_g, g) if g.numel() else 0)
    hess = ca.hessian(lagrangian, x)[0]
    exact = ca.Function("nlp_hess_exact", [x, p, lam_f, lam_g], [hess])
    callback = BlockConvexify("nlp_hess_convexify", hess.sparsity(), margin,
                              reflect=strategy == "eigen-reflect")
    mx = [ca.MX.sym(n, s.sparsity()) for n, s in
          (("x", x), ("p", p), ("lam_f", lam_f), ("lam_g", lam_g))]
    h = exact(*mx)
    h_nz = h.nz[:] if h.nnz() else ca.MX(0, 1)
    out = ca.sparsity_cast(callback(h_nz), callback.out_sparsity)
    fn = ca.Function("nlp_hess_l", mx, [out], ["x", "p", "lam_f", "lam_g"],
                     ["hess_gamma_x_x"])
    fn.convexify = callback  # the callback lives as long as this function object
    return fn


def hessian_options(problem: Mapping[str, Any], options: dict[str, Any]) -> dict[str, Any]:
    """`options` with sqpmethod's eigenvalue convexification replaced by `convexified_hessian`.

    Only for the exact Hessian with ``convexify_strategy`` in `STRATEGIES` and no ``hess_lag``
    of the user's; other options are returned as they are. The replacement sets
    ``hess_lag`` (the function holds its callback: keep the returned options as long as the
    solver built from them) and
    ``convexify_strategy="none"``, and drops ``max_iter_eig`` (no iteration to bound).
    """
    strategy = options.get("convexify_strategy", "none")
    if (strategy not in STRATEGIES or "hess_lag" in options
            or options.get("hessian_approximation", "exact") != "exact"):
        return options
    margin = float(options.get("convexify_margin", 1e-7))
    fn = convexified_hessian(problem, strategy, margin)
    out = {k: v for k, v in options.items() if k != "max_iter_eig"}
    out.update(hess_lag=fn, convexify_strategy="none")
    return out
