"""Vectorised, C¹ interpolation of a surrogate table.

Each axis uses local cubic Hermite interpolation whose node slopes are the 3-point (parabolic) estimates
(Catmull-Rom on non-uniform grids): the interpolant and its first derivative are continuous, it is exact for
quadratics, and a query touches 4 nodes per axis. :meth:`Surrogate.slice` fixes the programmed state and
returns a 1-D table in the field with precomputed per-interval cubic coefficients: that is what the physics
engine calls every control step.

Queries outside the tabulated range raise :class:`~gripper_twin.errors.ParameterError` naming the range,
unless ``clamp=True``.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from .table import SurrogateTable, load

OUTPUTS = ("tip", "stiffness", "centreline")


def node_slopes_operator(x: np.ndarray) -> np.ndarray:
    """Matrix D (n×n) with D @ y = 3-point slope estimates at the nodes of grid x (one-sided at the ends)."""
    n = x.size
    D = np.zeros((n, n))
    if n == 2:
        D[:, 0], D[:, 1] = -1 / (x[1] - x[0]), 1 / (x[1] - x[0])
        return D
    for i in range(n):
        k = min(max(i - 1, 0), n - 3)          # stencil k, k+1, k+2 containing i
        xs = x[k:k + 3]
        for m in range(3):                      # derivative of the Lagrange basis at x[i]
            others = [xs[q] for q in range(3) if q != m]
            num = sum(np.prod([x[i] - o for o in others if o is not other]) for other in others)
            den = np.prod([xs[m] - o for o in others])
            D[i, k + m] = num / den
    return D


def hermite_weights(x: np.ndarray, D: np.ndarray, q: np.ndarray):
    """(cells (N,), weights (N, n)) of the C¹ interpolant at queries q (inside [x0, x_end])."""
    i = np.clip(np.searchsorted(x, q, side="right") - 1, 0, x.size - 2)
    h = x[i + 1] - x[i]
    t = (q - x[i]) / h
    t2, t3 = t * t, t * t * t
    h00 = 2 * t3 - 3 * t2 + 1
    h10 = t3 - 2 * t2 + t
    h01 = -2 * t3 + 3 * t2
    h11 = t3 - t2
    W = (h10 * h)[:, None] * D[i] + (h11 * h)[:, None] * D[i + 1]
    W[np.arange(q.size), i] += h00
    W[np.arange(q.size), i + 1] += h01
    return i, W


def _hermite_basis(x: np.ndarray, q: np.ndarray):
    """(cells (N,), [h00, h·h10, h01, h·h11] (N, 4)): the cubic Hermite basis at queries q in their cells."""
    i = np.clip(np.searchsorted(x, q, side="right") - 1, 0, x.size - 2)
    h = x[i + 1] - x[i]
    t = (q - x[i]) / h
    t2 = t * t
    t3 = t2 * t
    b = np.empty((q.size, 4))
    b[:, 0] = 2 * t3 - 3 * t2 + 1
    b[:, 1] = (t3 - 2 * t2 + t) * h
    b[:, 2] = -2 * t3 + 3 * t2
    b[:, 3] = (t3 - t2) * h
    return i, b


def _local_hermite(x: np.ndarray, D: np.ndarray):
    """Per cell i, the 4 × w map from the Hermite basis coefficients to the weights of the w ≤ 4 nodes
    first[i] … first[i] + w − 1 (values at i, i+1; slopes D[i], D[i+1]: 3-point stencils inside that window).
    The same weights as :func:`hermite_weights`, without its (N, n) dense rows."""
    n = x.size
    w = min(4, n)
    first = np.clip(np.arange(n - 1) - 1, 0, n - w)
    W4 = np.zeros((n - 1, 4, w))
    for i in range(n - 1):
        cols = first[i] + np.arange(w)
        W4[i, 0, i - first[i]] = 1.0
        W4[i, 1] = D[i, cols]
        W4[i, 2, i + 1 - first[i]] = 1.0
        W4[i, 3] = D[i + 1, cols]
        assert np.allclose(np.delete(D[i], cols), 0) and np.allclose(np.delete(D[i + 1], cols), 0)
    return W4, first


def _out_of_range(name, q: float, lo: float, hi: float) -> ParameterError:
    return ParameterError(f"{name} = {q:.6g} is outside the surrogate's range [{lo:g}, {hi:g}]; "
                          "pass clamp=True to clamp, or build a table that covers it")


def _check_range(name, q, grid, clamp):
    lo, hi = grid[0], grid[-1]
    if not np.all(np.isfinite(q)):
        raise ParameterError(f"{name} must be finite, got {q[~np.isfinite(q)][:3].tolist()}")
    if clamp:
        return np.clip(q, lo, hi)
    bad = (q < lo - 1e-12) | (q > hi + 1e-12)
    if bad.any():
        raise _out_of_range(name, float(q[bad][0]), lo, hi)
    return np.clip(q, lo, hi)


@dataclass
class Response:
    """Interpolated finger response (dimensionless). Shapes: tip (..., 3) = u_x, u_y, rotation;
    stiffness (..., 3, 3); centreline (..., nC, 2) at x = centreline_x."""

    tip: np.ndarray | None
    stiffness: np.ndarray | None
    centreline: np.ndarray | None
    centreline_x: np.ndarray


class Surrogate:
    """Queries of a :class:`SurrogateTable` (default: the shipped paper finger)."""

    def __init__(self, table: SurrogateTable | None = None):
        self.table = table if table is not None else load()
        s = self.table.spec
        self.grids = [np.asarray(g, dtype=float) for g in (s.H_program, s.retention, s.H)]
        self.names = ("H_program", "retention", "H")
        self.D = [node_slopes_operator(g) for g in self.grids]
        self._local = [_local_hermite(g, D) for g, D in zip(self.grids, self.D)]
        # for single-point queries (_query_point): grids as lists, the window's flat offsets, flat tables
        self._grid_lists = [g.tolist() for g in self.grids]
        nP, nR, nH = (g.size for g in self.grids)
        wP, wR, wH = (W4.shape[2] for W4, _ in self._local)
        self._off = ((np.arange(wP)[:, None, None] * nR + np.arange(wR)[None, :, None]) * nH
                     + np.arange(wH)[None, None, :]).ravel()
        n = [g.size for g in self.grids]
        self._flat = {
            "tip": self.table.tip.reshape(n + [-1]),
            "stiffness": self.table.stiffness.reshape(n + [-1]),
            "centreline": self.table.centreline.reshape(n + [-1]),
        }
        self._flat2 = {k: v.reshape(-1, v.shape[-1]) for k, v in self._flat.items()}
        self.n_evaluations = 0   # counted queries (for "effects cost nothing" checks)

    @property
    def dimension(self) -> int:
        """2: a plane-strain table (stiffness per unit width); 3: a table of the 3-D finger at its width."""
        return self.table.spec.design.dimension

    @property
    def stiffness_basis(self) -> str:
        """``"per_width"`` (2-D) or ``"total"`` (3-D, the whole finger): see ``FingerDesign.stiffness_basis``."""
        return self.table.spec.design.stiffness_basis

    def width_factor(self, width_m: float | None, h_m: float, what: str = "the finger") -> float:
        """Factor from this table's stiffness to the whole finger's (``FingerDesign.width_factor``): w/h for a
        2-D table, 1 for a 3-D one (which refuses another width)."""
        return self.table.spec.design.width_factor(width_m, h_m, what)

    @property
    def ranges(self) -> dict:
        return {n: (float(g[0]), float(g[-1])) for n, g in zip(self.names, self.grids)}

    def query(self, H_program, retention, H, outputs=OUTPUTS, clamp: bool = False) -> Response:
        """Response at arrays (broadcast together) of programming field, retention and operating field.

        Three scalars take a short path (:meth:`_query_point`, ≈ 20 µs instead of ≈ 100 µs) with the same result."""
        if np.ndim(H_program) == 0 and np.ndim(retention) == 0 and np.ndim(H) == 0:
            return self._query_point((H_program, retention, H), outputs, clamp)
        qs = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (H_program, retention, H)))
        shape = qs[0].shape
        qs = [_check_range(n, q.ravel(), g, clamp) for n, q, g in zip(self.names, qs, self.grids)]
        N = qs[0].size
        self.n_evaluations += N
        # local 4-node windows per axis (the Hermite weights with 3-point slopes have that support)
        starts, locals_, widths = [], [], []
        for g, (W4, first), q in zip(self.grids, self._local, qs):
            cell, basis = _hermite_basis(g, q)
            locals_.append(np.matmul(basis[:, None, :], W4[cell])[:, 0, :])     # (N, w) node weights
            starts.append(first[cell])
            widths.append(W4.shape[2])
        wp, wr, wh = locals_
        w3 = (wp[:, :, None, None] * wr[:, None, :, None] * wh[:, None, None, :]).reshape(N, 1, -1)
        nP, nR, nH = (g.size for g in self.grids)
        # flat table index of each query's window corner + the window's fixed offsets
        off = ((np.arange(widths[0])[:, None, None] * nR + np.arange(widths[1])[None, :, None]) * nH
               + np.arange(widths[2])[None, None, :]).ravel()
        flat = ((starts[0] * nR + starts[1]) * nH + starts[2])[:, None] + off
        out = {}
        for name in OUTPUTS:
            if name in outputs:
                T = self._flat[name]                       # (nP, nR, nH, k)
                block = np.take(T.reshape(-1, T.shape[-1]), flat, axis=0)   # (N, 64, k): one gather
                v = np.matmul(w3, block)[:, 0, :]
                tail = getattr(self.table, name).shape[3:]
                out[name] = v.reshape(shape + tail)
        return Response(out.get("tip"), out.get("stiffness"), out.get("centreline"), self.table.centreline_x)

    def _query_point(self, q3, outputs, clamp: bool) -> Response:
        """:meth:`query` at one point: the same weights, with Python floats for the 1-D parts."""
        ws, starts = [], []
        for name, x, (W4, first), q in zip(self.names, self._grid_lists, self._local, q3):
            q = float(q)
            lo, hi = x[0], x[-1]
            if not math.isfinite(q):
                raise ParameterError(f"{name} must be finite, got [{q}]")
            if clamp:
                q = min(max(q, lo), hi)
            elif q < lo - 1e-12 or q > hi + 1e-12:
                raise _out_of_range(name, q, lo, hi)
            q = min(max(q, lo), hi)
            i = min(max(bisect.bisect_right(x, q) - 1, 0), len(x) - 2)
            h = x[i + 1] - x[i]
            t = (q - x[i]) / h
            t2 = t * t
            t3 = t2 * t
            b = (2 * t3 - 3 * t2 + 1, (t3 - 2 * t2 + t) * h, -2 * t3 + 3 * t2, (t3 - t2) * h)
            ws.append(np.dot(b, W4[i]))
            starts.append(int(first[i]))
        self.n_evaluations += 1
        w3 = np.multiply.outer(np.multiply.outer(ws[0], ws[1]), ws[2]).ravel()
        _, nR, nH = (len(x) for x in self._grid_lists)
        idx = self._off + ((starts[0] * nR + starts[1]) * nH + starts[2])
        out = {}
        for name in OUTPUTS:
            if name in outputs:
                v = w3 @ self._flat2[name].take(idx, axis=0)
                out[name] = v.reshape(getattr(self.table, name).shape[3:])
        return Response(out.get("tip"), out.get("stiffness"), out.get("centreline"), self.table.centreline_x)

    def slice(self, H_program: float, retention: float = 1.0, clamp: bool = False) -> "SurrogateSlice":
        """The 1-D response in the operating field for a fixed programmed state."""
        p = _check_range("H_program", np.array([float(H_program)]), self.grids[0], clamp)
        r = _check_range("retention", np.array([float(retention)]), self.grids[1], clamp)
        w0 = hermite_weights(self.grids[0], self.D[0], p)[1][0]
        w1 = hermite_weights(self.grids[1], self.D[1], r)[1][0]
        cols = {name: np.einsum("pqhk,p,q->hk", self._flat[name], w0, w1) for name in OUTPUTS}
        return SurrogateSlice(self.grids[2], self.D[2], cols, self.table, float(p[0]), float(r[0]))


class SurrogateSlice:
    """Response vs operating field H for one programmed state: per-interval cubic coefficients.

    ``tip(H)``, ``stiffness(H)``, ``centreline(H)`` accept a float (fast scalar path) or an array.
    """

    def __init__(self, x, D, cols: dict, table: SurrogateTable, H_program: float, retention: float):
        self.x = x
        self.H_program, self.retention = H_program, retention
        self.centreline_x = table.centreline_x
        self._shapes = {n: getattr(table, n).shape[3:] for n in cols}
        h = np.diff(x)
        self._coef = {}
        for n, y in cols.items():
            m = D @ y                                   # node slopes (nH, k)
            y0, y1, m0, m1 = y[:-1], y[1:], m[:-1] * h[:, None], m[1:] * h[:, None]
            # y(t) = a + b t + c t² + d t³ on each interval, t ∈ [0, 1]
            self._coef[n] = np.stack([y0, m0, 3 * (y1 - y0) - 2 * m0 - m1, 2 * (y0 - y1) + m0 + m1], axis=1)
        self._h = h
        self._xl, self._hl = x.tolist(), h.tolist()
        self._ts = np.concatenate([self._coef["tip"], self._coef["stiffness"]], axis=-1)
        self.lo, self.hi = float(x[0]), float(x[-1])
        self.n_evaluations = 0

    def _eval(self, name, H, clamp):
        scalar = np.ndim(H) == 0
        if scalar:
            Hf = float(H)
            if not (self.lo <= Hf <= self.hi):
                if clamp:
                    Hf = min(max(Hf, self.lo), self.hi)
                else:
                    raise ParameterError(f"H = {Hf:.6g} is outside the surrogate's range [{self.lo:g}, {self.hi:g}]; "
                                         "pass clamp=True to clamp")
            i = min(max(int(np.searchsorted(self.x, Hf, side="right")) - 1, 0), self.x.size - 2)
            t = (Hf - self.x[i]) / self._h[i]
            a, b, c, d = self._coef[name][i]
            self.n_evaluations += 1
            return (a + t * (b + t * (c + t * d))).reshape(self._shapes[name])
        q = _check_range("H", np.asarray(H, dtype=float).ravel(), self.x, clamp)
        i = np.clip(np.searchsorted(self.x, q, side="right") - 1, 0, self.x.size - 2)
        t = ((q - self.x[i]) / self._h[i])[:, None]
        C = self._coef[name][i]
        self.n_evaluations += q.size
        v = C[:, 0] + t * (C[:, 1] + t * (C[:, 2] + t * C[:, 3]))
        return v.reshape(np.shape(H) + self._shapes[name])

    def evaluate(self, H: float, clamp: bool = False):
        """(tip (3,), stiffness (3, 3)) at a scalar field: one interval search, one Horner evaluation."""
        Hf = float(H)
        if not (self.lo <= Hf <= self.hi):
            if not clamp or Hf != Hf:
                raise ParameterError(f"H = {Hf:.6g} is outside the surrogate's range [{self.lo:g}, {self.hi:g}]; "
                                     "pass clamp=True to clamp")
            Hf = min(max(Hf, self.lo), self.hi)
        i = min(max(bisect.bisect_right(self._xl, Hf) - 1, 0), len(self._xl) - 2)
        t = (Hf - self._xl[i]) / self._hl[i]
        a, b, c, d = self._ts[i]
        v = a + t * (b + t * (c + t * d))
        self.n_evaluations += 1
        return v[:3], v[3:].reshape(3, 3)

    def tip(self, H, clamp=False):
        return self._eval("tip", H, clamp)

    def stiffness(self, H, clamp=False):
        return self._eval("stiffness", H, clamp)

    def centreline(self, H, clamp=False):
        return self._eval("centreline", H, clamp)
