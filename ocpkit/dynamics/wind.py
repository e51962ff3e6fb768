"""`WindField`: a 2-D vector field on a rectilinear grid, used as a rollout disturbance.

Conventions (those of the reference homework, P3):

- Grid arrays are indexed ``[i, j]`` for the point ``(xs[i], ys[j])``: shape
  ``(len(xs), len(ys))``, the layout of ``np.meshgrid(xs, ys, indexing="ij")`` and of
  ``scipy.interpolate.RegularGridInterpolator((xs, ys), w)``.
- Between grid points the field is bilinear; outside the grid's rectangle it is zero.
- As a disturbance, the field is evaluated at the states named by `position` and returns
  wind accelerations ``(wx, wy)``: for a model's disturbance inputs
  (``disturbance_mode="dynamics"``) or added as ``v += dt * wind(x, y)`` to the states
  named by `velocity` after each step (``"after_step"``, the homework's way).
- `gaussian_process` samples the grid points in ``indexing="ij"`` order (x-major) and draws
  ``(wx, wy) = rng.multivariate_normal(zeros, K, 2)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import check_name, check_positive, check_seed
from ..errors import DimensionError

if TYPE_CHECKING:
    from .model import Model

__all__ = ["WindField"]

RandomSource = Union[np.random.Generator, np.random.RandomState]


def _numeric(values: ArrayLike, name: str) -> NDArray[np.float64]:
    if isinstance(values, (str, bytes)):
        raise DimensionError(f"`{name}` must be numeric, got {values!r}")
    try:
        return np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise DimensionError(f"`{name}` must be numeric, got {values!r}") from None


def _points(values: ArrayLike, name: str) -> NDArray[np.float64]:
    """Query coordinates: numbers, finite (a NaN position has no wind, not zero wind)."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be numeric, got {values!r}") from None
    if not np.isfinite(arr).all():
        raise ValueError(f"`{name}` must be finite (a NaN or inf position has no wind)")
    return arr


def _axis(values: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = _numeric(values, name)
    if arr.ndim != 1 or arr.size < 2:
        raise DimensionError(f"`{name}` must be 1-D with at least 2 points, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(np.diff(arr) <= 0):
        raise DimensionError(f"`{name}` must be finite and strictly increasing")
    return arr


def _interval(axis: NDArray[np.float64], p: NDArray[np.float64]):
    """Cell index and fraction of `p` along `axis`, and whether `p` is inside."""
    inside = (p >= axis[0]) & (p <= axis[-1])
    i = np.clip(np.searchsorted(axis, p, side="right") - 1, 0, axis.size - 2)
    frac = (p - axis[i]) / (axis[i + 1] - axis[i])
    return i, frac, inside


class WindField:
    """A wind (acceleration) field ``w(px, py) -> (wx, wy)`` on a rectilinear grid.

    Parameters
    ----------
    xs : array_like, shape (nx,)
        Grid coordinates along x, strictly increasing.
    ys : array_like, shape (ny,)
        Grid coordinates along y, strictly increasing.
    wx, wy : array_like, shape (nx, ny)
        Field components at the grid points: ``wx[i, j]`` at ``(xs[i], ys[j])``.
    position : (str, str), optional
        Names of the model states that hold the position (default ``("x", "y")``).
    velocity : (str, str), optional
        Names of the states the wind accelerates in ``"after_step"`` mode
        (default ``("vx", "vy")``).

    Examples
    --------
    >>> field = WindField([0, 1], [0, 1], [[0, 0], [1, 1]], [[0, 0], [0, 0]])
    >>> field.wind(0.5, 0.5)
    array([0.5, 0. ])
    """

    def __init__(
        self,
        xs: ArrayLike,
        ys: ArrayLike,
        wx: ArrayLike,
        wy: ArrayLike,
        *,
        position: Sequence[str] = ("x", "y"),
        velocity: Sequence[str] = ("vx", "vy"),
    ) -> None:
        self.xs = _axis(xs, "xs")
        self.ys = _axis(ys, "ys")
        shape = (self.xs.size, self.ys.size)
        grids = []
        for name, w in (("wx", wx), ("wy", wy)):
            arr = _numeric(w, name)
            if arr.shape != shape:
                transposed = arr.shape == shape[::-1]
                hint = " (transpose it: arrays are indexed [x, y])" if transposed else ""
                raise DimensionError(
                    f"`{name}` must have shape (len(xs), len(ys)) = {shape}, got {arr.shape}{hint}"
                )
            if not np.all(np.isfinite(arr)):
                raise DimensionError(f"`{name}` must be finite")
            arr.setflags(write=False)
            grids.append(arr)
        self.wx, self.wy = grids
        self.position = self._pair(position, "position")
        self.velocity = self._pair(velocity, "velocity")

    @staticmethod
    def _pair(names: Sequence[str], what: str) -> tuple[str, str]:
        if isinstance(names, str) or len(names) != 2 or not all(isinstance(n, str) for n in names):
            raise DimensionError(f"`{what}` must be two state names, got {names!r}")
        return (names[0], names[1])

    # -- evaluation -----------------------------------------------------------------------
    def wind(self, px: ArrayLike, py: ArrayLike) -> NDArray[np.float64]:
        """The field at points ``(px, py)``: bilinear inside the grid, zero outside.

        Parameters
        ----------
        px, py : array_like, broadcastable to a common shape S
            Coordinates of the points.

        Returns
        -------
        ndarray, shape S + (2,)
            ``[..., 0]`` is wx, ``[..., 1]`` is wy.
        """
        return self._wind(_points(px, "px"), _points(py, "py"))

    __call__ = wind

    def _wind(self, px: NDArray[np.float64], py: NDArray[np.float64]) -> NDArray[np.float64]:
        """`wind` without the checks; a NaN position gives NaN wind (not zero)."""
        try:
            px, py = np.broadcast_arrays(px, py)
        except ValueError:
            raise DimensionError(
                f"`px` and `py` must broadcast to one shape, got shapes {px.shape} and {py.shape}"
            ) from None
        i, fx, in_x = _interval(self.xs, px)
        j, fy, in_y = _interval(self.ys, py)
        w00 = (1 - fx) * (1 - fy)
        w10 = fx * (1 - fy)
        w01 = (1 - fx) * fy
        w11 = fx * fy
        inside = in_x & in_y
        out = np.empty(px.shape + (2,))
        for c, grid in enumerate((self.wx, self.wy)):
            val = (
                w00 * grid[i, j] + w10 * grid[i + 1, j] + w01 * grid[i, j + 1]
                + w11 * grid[i + 1, j + 1]
            )
            out[..., c] = np.where(inside, val, 0.0)
        nan = np.isnan(px) | np.isnan(py)
        if nan.any():
            out[nan] = np.nan
        return out

    def as_disturbance(self, model: "Model"):
        """The field as a `rollout` disturbance for `model`: ``(t, X) -> (R, 2)``.

        The returned callable reads the positions from the states named `position`; its
        attribute ``states`` (the `velocity` names) is the default ``disturbance_states``
        of ``disturbance_mode="after_step"``.
        """
        if not hasattr(model, "state_names"):
            raise TypeError(f"`model` must be an ocpkit Model, got {type(model).__name__}")
        ix = check_name(self.position[0], model.state_names, "state")
        iy = check_name(self.position[1], model.state_names, "state")
        for name in self.velocity:
            check_name(name, model.state_names, "state")
        field = self

        def disturbance(t: float, X: NDArray[np.float64]) -> NDArray[np.float64]:
            return field._wind(X[:, ix], X[:, iy])

        disturbance.states = self.velocity  # type: ignore[attr-defined]
        return disturbance

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def gaussian_process(
        cls,
        xs: ArrayLike,
        ys: ArrayLike,
        *,
        length_scale: float = np.sqrt(8.0),
        variance: float = 1.0,
        seed: int | None = None,
        rng: RandomSource | None = None,
        position: Sequence[str] = ("x", "y"),
        velocity: Sequence[str] = ("vx", "vy"),
    ) -> "WindField":
        """A field sampled from a zero-mean Gaussian process on the grid.

        The kernel is squared-exponential,
        ``k(p, q) = variance * exp(-||p - q||^2 / (2 length_scale^2))`` (the default
        ``length_scale = sqrt(8)`` gives the homework's ``exp(-||p - q||^2 / 16)``). The
        grid points are ordered x-major (``indexing="ij"``) and both components are drawn
        together as ``rng.multivariate_normal(zeros, K, 2)``.

        Parameters
        ----------
        xs, ys : array_like
            Grid axes.
        length_scale, variance : float, optional
            Of the squared-exponential kernel above.
        seed : int, optional
            Seed of a fresh ``numpy.random.default_rng``.
        rng : numpy.random.Generator or numpy.random.RandomState, optional
            A ``RandomState`` reproduces legacy ``np.random.seed`` scripts.
        position, velocity : (str, str), optional
            As in `WindField`.
        """
        length_scale = check_positive(length_scale, "length_scale")
        variance = check_positive(variance, "variance")
        if seed is not None and rng is not None:
            raise ValueError("give `seed` or `rng`, not both")
        if rng is None:
            rng = np.random.default_rng(check_seed(seed))
        elif not isinstance(rng, (np.random.Generator, np.random.RandomState)):
            raise TypeError(
                "`rng` must be a numpy.random.Generator or numpy.random.RandomState, "
                f"got {type(rng).__name__}"
            )
        xs, ys = _axis(xs, "xs"), _axis(ys, "ys")
        PX, PY = np.meshgrid(xs, ys, indexing="ij")
        pts = np.column_stack([PX.ravel(), PY.ravel()])
        sq = ((pts[:, None, :] - pts[None, :, :]) ** 2).sum(-1)
        K = variance * np.exp(-sq / (2.0 * length_scale**2))
        wx, wy = rng.multivariate_normal(np.zeros(len(pts)), K, 2)
        shape = (xs.size, ys.size)
        return cls(xs, ys, wx.reshape(shape), wy.reshape(shape), position=position,
                   velocity=velocity)

    @classmethod
    def homework(cls) -> "WindField":
        """The wind field of reference problem P3.

        ``np.random.seed(1)``, then a squared-exponential GP sample
        (``exp(-||p - q||^2 / 16)``) on ``x in arange(-3, 15)``, ``y in arange(3, 10)``.
        """
        return cls.gaussian_process(
            np.arange(-3, 15), np.arange(3, 10), rng=np.random.RandomState(1)
        )

    def __repr__(self) -> str:
        return (
            f"WindField(x in [{self.xs[0]:g}, {self.xs[-1]:g}] ({self.xs.size} points), "
            f"y in [{self.ys[0]:g}, {self.ys[-1]:g}] ({self.ys.size} points))"
        )
