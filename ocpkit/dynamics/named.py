"""`Named`: a read-only view of a vector whose entries are addressed by name (``x["vx"]``).

The views a model's ``ode`` and ``alg`` and an OCP's cost and constraint functions receive.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .._validation import check_name

__all__ = ["Named"]


class Named:
    """A read-only view of a vector whose entries are addressed by name.

    ``view["vx"]`` returns the entry (a CasADi expression or a float); ``view.vector`` the
    whole vector.

    Parameters
    ----------
    vector : casadi.SX, casadi.MX or array_like, shape (n,)
    names : sequence of str, length n
    what : str
        What the entries are ("state", "control", ...), for error messages.
    """

    __slots__ = ("vector", "names", "_what", "_index")

    def __init__(self, vector: Any, names: Sequence[str], what: str = "entry") -> None:
        self.vector = vector
        self.names = tuple(names)
        self._what = what
        self._index = {n: i for i, n in enumerate(self.names)}

    def __getitem__(self, name: str) -> Any:
        i = self._index.get(name) if isinstance(name, str) else None
        if i is None:
            check_name(name, self.names, self._what)
        return self.vector[i]

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __len__(self) -> int:
        return len(self.names)

    def __iter__(self):
        return iter(self.names)

    def __repr__(self) -> str:
        return f"Named({self._what}s={list(self.names)})"
