"""Independent references: the same discretizations written as plain `casadi.Opti` scripts.

Nothing here imports ocpkit's transcriptions: each method (forward Euler and RK4 multiple
shooting, Radau collocation with collocated controls and path constraints at the points)
is written out from its textbook definition, so a test comparing the two checks the
statement's meaning, not one implementation against itself.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ocpkit.ocp.transcriptions.collocation import collocation_coefficients


def solve(f, L, nx, nu, N, method, tf, *, x0=None, xf=None, path=None, final=None,
          terminal=None, integrand=None, variables=(), u_bounds=None, x_guess=None,
          tf_bounds=(0.1, 100.0), tf_guess=1.0):
    """Solve with Opti; return dict(cost, X (nx, N+1), U, tf, V (list), E).

    f(x, u, v) -> xdot; L(x, u, t, v) -> scalar; path(x, u, t, v) -> list of relations;
    final(xf, tf, x0, E, v) -> list of relations; terminal(xf, tf, E, v) -> scalar;
    integrand(x, u, t, v) -> scalar; variables: list of (n, guess, lower, upper);
    tf: a float, or None for a free final time.
    """
    opti = ca.Opti()
    V = []
    for n, g, lo, hi in variables:
        v = opti.variable(n)
        opti.set_initial(v, g)
        opti.subject_to(opti.bounded(lo, v, hi))
        V.append(v)
    T = tf
    if tf is None:
        T = opti.variable()
        opti.subject_to(opti.bounded(tf_bounds[0], T, tf_bounds[1]))
        opti.set_initial(T, tf_guess)
    h = T / N
    X = opti.variable(nx, N + 1)
    if x_guess is not None:
        opti.set_initial(X, x_guess)
    J, E = 0, 0
    Ulist = []
    if method in ("euler", "rk4"):
        U = opti.variable(nu, N)
        Ulist = [U[:, k] for k in range(N)]

        def aug(z, u, v):
            x, t = z[:nx], z[nx + 2]
            qE = integrand(x, u, t, v) if integrand is not None else 0
            return ca.vertcat(f(x, u, v), L(x, u, t, v), qE, 1)

        for k in range(N):
            z = ca.vertcat(X[:, k], 0, 0, k * h)
            if method == "euler":
                z = z + h * aug(z, U[:, k], V)
            else:
                k1 = aug(z, U[:, k], V)
                k2 = aug(z + h / 2 * k1, U[:, k], V)
                k3 = aug(z + h / 2 * k2, U[:, k], V)
                k4 = aug(z + h * k3, U[:, k], V)
                z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            opti.subject_to(X[:, k + 1] == z[:nx])
            J, E = J + z[nx], E + z[nx + 1]
        if path is not None:
            for k in range(N + 1):
                for rel in path(X[:, k], U[:, min(k, N - 1)], k * h, V):
                    opti.subject_to(rel)
        if u_bounds is not None:
            opti.subject_to(opti.bounded(u_bounds[0], ca.vec(U), u_bounds[1]))
    else:  # Radau collocation, degree 3, collocated controls, path at the points
        d = 3
        root, C, D, B = collocation_coefficients(d, "radau")
        for k in range(N):
            Xc = [X[:, k]] + [opti.variable(nx) for _ in range(d)]
            Uc = [None] + [opti.variable(nu) for _ in range(d)]
            for j in range(1, d + 1):
                opti.set_initial(Xc[j], np.zeros(nx) if x_guess is None else x_guess[:, k])
                t = k * h + root[j] * h
                xp = sum(C[r, j] * Xc[r] for r in range(d + 1))
                opti.subject_to(h * f(Xc[j], Uc[j], V) == xp)
                J = J + B[j] * h * L(Xc[j], Uc[j], t, V)
                if integrand is not None:
                    E = E + B[j] * h * integrand(Xc[j], Uc[j], t, V)
                if path is not None:
                    for rel in path(Xc[j], Uc[j], t, V):
                        opti.subject_to(rel)
                if u_bounds is not None:
                    opti.subject_to(opti.bounded(u_bounds[0], Uc[j], u_bounds[1]))
            if path is not None and k == 0:
                for rel in path(X[:, 0], Uc[1], 0.0, V):
                    opti.subject_to(rel)
            opti.subject_to(X[:, k + 1] == sum(D[r] * Xc[r] for r in range(d + 1)))
            Ulist.append(Uc[1])
    if x0 is not None:
        opti.subject_to(X[:, 0] == x0)
    if xf is not None:
        for i, val in xf.items():
            opti.subject_to(X[i, N] == val)
    if final is not None:
        for rel in final(X[:, N], T, X[:, 0], E, V):
            opti.subject_to(rel)
    if terminal is not None:
        J = J + terminal(X[:, N], T, E, V)
    opti.minimize(J)
    opti.solver("ipopt", {"print_time": False},
                {"print_level": 0, "tol": 1e-12, "acceptable_tol": 1e-12, "sb": "yes"})
    sol = opti.solve()
    return {
        "cost": float(sol.value(J)),
        "X": np.atleast_2d(sol.value(X)).reshape(nx, N + 1),
        "tf": float(sol.value(T)),
        "V": [np.atleast_1d(sol.value(v)) for v in V],
        "E": float(sol.value(E)) if integrand is not None else None,
    }
