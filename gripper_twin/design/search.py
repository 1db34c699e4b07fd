"""Search machinery, independent of the FE model: monotone brackets by a coarse scan + Brent, bounded maxima.

Every function works on an :class:`Objective`, a caching wrapper around ``fn(x) -> Eval(value, margins)``
where ``margins`` maps constraint names to relative margins (>= 0: satisfied; (limit − actual)/limit).
A failed evaluation (``Eval.error``) is infeasible. The feasible set seen by a scan is split into
*segments* (runs of consecutive feasible points); where feasibility changes between two scan points the
boundary is located by Brent's method on the margin (or bisection next to a failed run), so a constraint
limits the search to within ``xtol``.

* :func:`find_root`: a bracket [a, b] of consecutive feasible points with the target between their values
  (on which the function is taken to be monotone), then :func:`scipy.optimize.brentq`, stopped early once the
  value is within ``ftol`` of the target. No bracket: :class:`NoSolution` with the best reachable point.
* :func:`maximize`: the best feasible scan point, then bounded Brent
  (:func:`scipy.optimize.minimize_scalar`) between its neighbours; a maximum at a segment end (an interval
  bound or a constraint boundary) is reported as such.
* :func:`maximize_2d` and :func:`least_x_reaching`: a 2-D grid scan, then coordinate-wise refinement with
  the 1-D tools.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

CTOL = 1e-3   # constraints count as satisfied down to a relative margin of −CTOL
_BIG = 1e12


@dataclass
class Eval:
    value: float
    margins: dict = field(default_factory=dict)
    payload: object = None
    error: str | None = None


@dataclass
class Point:
    x: float
    value: float
    margins: dict = field(default_factory=dict)
    payload: object = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None and math.isfinite(self.value)

    @property
    def margin(self) -> float:
        if not self.ok:
            return -math.inf
        return min(self.margins.values(), default=math.inf)

    @property
    def limiting(self) -> str | None:
        """Name of the constraint with the smallest margin (None without constraints or on failure)."""
        if not self.ok or not self.margins:
            return None
        return min(self.margins, key=self.margins.get)

    def feasible(self, ctol: float = CTOL) -> bool:
        return self.ok and self.margin >= -ctol


class Objective:
    """Caches ``fn(x) -> Eval`` by x; ``points`` lists every evaluation in order of x."""

    def __init__(self, fn, ctol: float = CTOL):
        self.fn = fn
        self.ctol = ctol
        self._cache: dict[float, Point] = {}
        self.calls = 0

    def __call__(self, x) -> Point:
        x = float(x)
        k = round(x, 13)
        p = self._cache.get(k)
        if p is None:
            e = self.fn(x)
            self.calls += 1
            p = Point(x, float(e.value) if e.error is None else math.nan, dict(e.margins), e.payload, e.error)
            self._cache[k] = p
        return p

    def prefill(self, xs, evals):
        for x, e in zip(xs, evals):
            k = round(float(x), 13)
            if k not in self._cache:
                self._cache[k] = Point(float(x), float(e.value) if e.error is None else math.nan, dict(e.margins),
                                       e.payload, e.error)

    @property
    def points(self) -> list[Point]:
        return sorted(self._cache.values(), key=lambda p: p.x)

    def feasible(self, p: Point) -> bool:
        return p.feasible(self.ctol)


class NoSolution(Exception):
    """No feasible x reaches the target. ``best``: the feasible point closest to it; ``limited_by``: why it
    cannot go further ("upper bound", "lower bound", a constraint name, "interior extremum", "infeasible")."""

    def __init__(self, best: Point | None, limited_by: str, direction: str, segments=()):
        super().__init__(f"no solution (best {best}, limited by {limited_by})")
        self.best = best
        self.limited_by = limited_by
        self.direction = direction  # "above": the target is above every reachable value; "below": under
        self.segments = segments


class _Hit(Exception):
    def __init__(self, x):
        self.x = x


# ------------------------------------------------------------------------------------------ feasibility

def refine_boundaries(obj: Objective, lo: float, hi: float, xtol: float, n_bisect: int = 3) -> None:
    """Locate feasibility changes between consecutive evaluated points in [lo, hi] (adds evaluations)."""
    from scipy.optimize import brentq

    pts = [p for p in obj.points if lo - 1e-15 <= p.x <= hi + 1e-15]
    for a, b in zip(pts, pts[1:]):
        fa, fb = obj.feasible(a), obj.feasible(b)
        if fa == fb or b.x - a.x <= xtol:
            continue
        if a.ok and b.ok and math.isfinite(a.margin) and math.isfinite(b.margin):
            # the root of the margin itself, unless the feasible end is only feasible within ctol
            shift = 0.0 if max(a.margin, b.margin) >= 0.0 else obj.ctol

            def g(x):
                p = obj(x)
                return p.margin + shift if p.ok else -1.0  # failures count as infeasible
            xb = brentq(g, a.x, b.x, xtol=xtol)
            pb = obj(xb)
            if not obj.feasible(pb):  # take the feasible side of the located boundary
                obj(xb - xtol if fa else xb + xtol)
        else:  # next to a failed evaluation: a few bisection steps on feasibility
            good, bad = (a.x, b.x) if fa else (b.x, a.x)
            for _ in range(n_bisect):
                m = 0.5 * (good + bad)
                if obj.feasible(obj(m)):
                    good = m
                else:
                    bad = m


def segments(obj: Objective, lo: float, hi: float) -> list[list[Point]]:
    """Runs of consecutive feasible evaluated points in [lo, hi]."""
    out, cur = [], []
    for p in obj.points:
        if not lo - 1e-15 <= p.x <= hi + 1e-15:
            continue
        if obj.feasible(p):
            cur.append(p)
        elif cur:
            out.append(cur)
            cur = []
    if cur:
        out.append(cur)
    return out


def _end_reason(obj: Objective, seg: list[Point], j: int, lo: float, hi: float) -> str:
    """Why a segment ends at its point j (0 or last): an interval bound, a constraint or a failed run."""
    p = seg[j]
    if j == len(seg) - 1 and abs(p.x - hi) <= 1e-12 * max(1.0, abs(hi)):
        return "upper bound"
    if j == 0 and abs(p.x - lo) <= 1e-12 * max(1.0, abs(lo)):
        return "lower bound"
    pts = obj.points
    i = next(k for k, q in enumerate(pts) if q is p)
    k = i + 1 if j == len(seg) - 1 else i - 1
    if not 0 <= k < len(pts):
        return "scan end"
    nb = pts[k]
    if not nb.ok:
        return "failed FE run"
    return nb.limiting or "constraint"


# ------------------------------------------------------------------------------------------ roots

@dataclass
class RootResult:
    point: Point
    bracket: tuple[float, float]
    brackets: list[tuple[float, float]]
    segments: list[list[Point]]


def brackets_for(segs: list[list[Point]], target: float) -> list[tuple[Point, Point]]:
    """Consecutive feasible pairs whose values lie on both sides of ``target`` (monotone brackets)."""
    out = []
    for seg in segs:
        for a, b in zip(seg, seg[1:]):
            if (a.value - target) * (b.value - target) < 0.0:
                out.append((a, b))
    return out


def find_root(obj: Objective, xs, target: float, *, xtol: float, ftol: float, lo: float | None = None,
              hi: float | None = None, prefer: str = "low") -> RootResult:
    """x in [lo, hi] with value(x) = target, feasible, from a scan at ``xs`` (see the module docstring).

    ``prefer``: which bracket when there are several ("low": smallest x, "high": largest x).
    """
    from scipy.optimize import brentq

    xs = sorted(float(x) for x in xs)
    lo = xs[0] if lo is None else lo
    hi = xs[-1] if hi is None else hi
    for x in xs:
        obj(x)
    refine_boundaries(obj, lo, hi, xtol)
    segs = segments(obj, lo, hi)
    hits = [p for seg in segs for p in seg if abs(p.value - target) <= ftol]
    br = brackets_for(segs, target)
    if hits and not br:
        p = hits[0] if prefer == "low" else hits[-1]
        return RootResult(p, (p.x, p.x), [], segs)
    if not br:
        best, why = best_reachable(obj, segs, target, xtol, lo, hi)
        raise NoSolution(best, why, "above" if best is None or best.value < target else "below", segs)
    a, b = br[0] if prefer == "low" else br[-1]

    def f(x):
        p = obj(x)
        if not p.ok:
            raise NoSolution(p, "failed FE run", "above", segs)
        d = p.value - target
        if abs(d) <= ftol:
            raise _Hit(x)
        return d

    try:
        x = brentq(f, a.x, b.x, xtol=xtol, rtol=4 * np.finfo(float).eps)
    except _Hit as h:
        x = h.x
    return RootResult(obj(x), (a.x, b.x), [(p.x, q.x) for p, q in br], segs)


def best_reachable(obj: Objective, segs, target: float, xtol: float, lo: float, hi: float):
    """(feasible point closest to ``target``, what limits it); refined when it is an interior extremum."""
    from scipy.optimize import minimize_scalar

    feas = [(si, j, p) for si, seg in enumerate(segs) for j, p in enumerate(seg)]
    if not feas:
        return None, "infeasible"
    si, j, p = min(feas, key=lambda t: abs(t[2].value - target))
    seg = segs[si]
    if 0 < j < len(seg) - 1:
        a, b = seg[j - 1], seg[j + 1]

        def d(x):
            q = obj(x)
            return abs(q.value - target) if obj.feasible(q) else _BIG
        res = minimize_scalar(d, bounds=(a.x, b.x), method="bounded", options={"xatol": xtol})
        q = obj(float(res.x))
        if obj.feasible(q) and abs(q.value - target) < abs(p.value - target):
            p = q
        return p, "interior maximum" if p.value < target else "interior minimum"
    return p, _end_reason(obj, seg, j, lo, hi)


# ------------------------------------------------------------------------------------------ maxima

@dataclass
class MaxResult:
    point: Point
    limited_by: str          # "interior" or why the maximum sits at a segment end
    bracket: tuple[float, float]
    segments: list[list[Point]]
    evaluations: int


def maximize(obj: Objective, xs, *, xatol: float, lo: float | None = None, hi: float | None = None,
             sign: float = 1.0, max_walk: int = 20) -> MaxResult:
    """Maximum of ``sign * value`` over the feasible part of [lo, hi], from a scan at ``xs``.

    When the best point is an end of the scanned points but not of [lo, hi] (a local scan), the scan walks
    on in that direction (``max_walk`` steps of the end spacing) until the maximum is bracketed.
    """
    from scipy.optimize import minimize_scalar

    xs = sorted(float(x) for x in xs)
    lo = xs[0] if lo is None else lo
    hi = xs[-1] if hi is None else hi
    n0 = obj.calls
    for x in xs:
        obj(x)
    refine_boundaries(obj, lo, hi, xatol)
    segs = segments(obj, lo, hi)
    feas = [(si, j, p) for si, seg in enumerate(segs) for j, p in enumerate(seg)]
    if not feas:
        raise NoSolution(None, "infeasible", "above", segs)
    si, j, p = max(feas, key=lambda t: sign * t[2].value)
    seg = segs[si]
    for _ in range(max_walk):  # the best point ends the scanned range inside [lo, hi]: walk on
        if 0 < j < len(seg) - 1 or _end_reason(obj, seg, j, lo, hi) != "scan end":
            break
        step = (seg[1].x - seg[0].x) if j == 0 and len(seg) > 1 else (seg[-1].x - seg[-2].x) if len(seg) > 1 \
            else max(xatol, 0.1 * (hi - lo))
        x_new = min(max(p.x - step if j == 0 else p.x + step, lo), hi)
        obj(x_new)
        refine_boundaries(obj, lo, hi, xatol)
        segs = segments(obj, lo, hi)
        feas = [(si, jj, q) for si, sg in enumerate(segs) for jj, q in enumerate(sg)]
        si, j, p = max(feas, key=lambda t: sign * t[2].value)
        seg = segs[si]
    if 0 < j < len(seg) - 1:
        a, b = seg[j - 1], seg[j + 1]

        def negf(x):
            q = obj(x)
            return -sign * q.value if obj.feasible(q) else _BIG
        res = minimize_scalar(negf, bounds=(a.x, b.x), method="bounded", options={"xatol": xatol})
        q = obj(float(res.x))
        if obj.feasible(q) and sign * q.value >= sign * p.value:
            p = q
        return MaxResult(p, "interior", (a.x, b.x), segs, obj.calls - n0)
    why = _end_reason(obj, seg, j, lo, hi)
    nb = seg[j - 1].x if j > 0 else (seg[j + 1].x if len(seg) > 1 else p.x)
    return MaxResult(p, why, (min(nb, p.x), max(nb, p.x)), segs, obj.calls - n0)


def _local_grid(x0: float, step: float, lo: float, hi: float) -> list[float]:
    return sorted({min(max(x0 - step, lo), hi), x0, min(max(x0 + step, lo), hi)})


@dataclass
class Max2DResult:
    x: float
    y: float
    point: Point
    limited_by: str
    grid_x: list
    grid_y: list
    grid: list                # grid[i][j] = Point at (grid_x[i], grid_y[j]) (payload of the 2-D function)
    path: list                # (x, y, value) of the refinement iterates
    evaluations: int


class Objective2D:
    """Caching wrapper of ``fn(x, y) -> Eval``; 1-D slices share its cache."""

    def __init__(self, fn, ctol: float = CTOL):
        self.fn = fn
        self.ctol = ctol
        self._cache: dict = {}
        self.calls = 0

    def __call__(self, x, y) -> Point:
        k = (round(float(x), 13), round(float(y), 13))
        p = self._cache.get(k)
        if p is None:
            e = self.fn(float(x), float(y))
            self.calls += 1
            p = Point(float(y), float(e.value) if e.error is None else math.nan, dict(e.margins), e.payload, e.error)
            p.xy = (float(x), float(y))
            self._cache[k] = p
        return p

    def slice_y(self, x) -> Objective:
        """value as a function of y at fixed x."""
        o = Objective(lambda y: self._as_eval(x, y), self.ctol)
        return o

    def slice_x(self, y) -> Objective:
        return Objective(lambda x: self._as_eval(x, y), self.ctol)

    def _as_eval(self, x, y) -> Eval:
        p = self(x, y)
        return Eval(p.value, p.margins, p.payload, p.error)


def maximize_2d(obj: Objective2D, xs, ys, *, xatol: float, yatol: float, sweeps: int = 3,
                sign: float = 1.0) -> Max2DResult:
    """Grid scan over xs × ys, then coordinate-wise bounded maximisation (y, then x) from the best point."""
    xs = sorted(float(v) for v in xs)
    ys = sorted(float(v) for v in ys)
    n0 = obj.calls
    grid = [[obj(x, y) for y in ys] for x in xs]
    feas = [(i, j) for i in range(len(xs)) for j in range(len(ys)) if grid[i][j].feasible(obj.ctol)]
    if not feas:
        raise NoSolution(None, "infeasible", "above")
    i, j = max(feas, key=lambda t: sign * grid[t[0]][t[1]].value)
    x, y = xs[i], ys[j]
    best = grid[i][j]
    dx = (xs[-1] - xs[0]) / max(len(xs) - 1, 1)
    path = [(x, y, best.value)]
    why_x = why_y = "interior"
    ygrid = ys
    for k in range(sweeps):
        r = maximize(obj.slice_y(x), ygrid, xatol=yatol, lo=ys[0], hi=ys[-1], sign=sign)
        y, why_y = r.point.x, r.limited_by
        step = max(dx / 2 ** k, xatol)
        r = maximize(obj.slice_x(y), _local_grid(x, step, xs[0], xs[-1]), xatol=xatol, lo=xs[0], hi=xs[-1],
                     sign=sign)
        x_new, why_x = r.point.x, r.limited_by
        p = obj(x_new, y)
        improved = sign * (p.value - best.value)
        moved = abs(x_new - x)
        x, best = x_new, p if sign * p.value >= sign * best.value else best
        path.append((x, y, p.value))
        if moved <= xatol or improved <= 1e-9 * max(1.0, abs(best.value)):
            break  # coordinate-wise optimal: y is optimal at this x and x at this y
        ygrid = _local_grid(y, max(0.1 * abs(y), 2 * yatol), ys[0], ys[-1])
    best = obj(x, y)
    why = f"x: {why_x}; y: {why_y}"
    return Max2DResult(x, y, best, why, xs, ys, grid, path, obj.calls - n0)


@dataclass
class Reach2DResult:
    x: float
    y: float
    point: Point
    envelope: list           # (x, best y, best value) of the rows refined
    grid_x: list
    grid_y: list
    grid: list
    evaluations: int


def least_x_reaching(obj: Objective2D, xs, ys, target: float, *, xtol: float, yatol: float, ftol: float,
                     lo: float | None = None, sign: float = 1.0) -> Reach2DResult:
    """Smallest x in [lo, max xs] at which max_y value(x, y) reaches ``target``, with the y that maximises it.

    Grid scan over xs × ys; the row envelope E(x) = max_y value(x, y) is refined by bounded Brent in y
    around the grid's best y; the first grid row whose envelope reaches the target and the row below it (or
    ``lo``) bracket the answer, found by Brent's root finder on E(x) − target.
    """
    from scipy.optimize import brentq

    xs = sorted(float(v) for v in xs)
    ys = sorted(float(v) for v in ys)
    lo = xs[0] if lo is None else float(lo)
    n0 = obj.calls
    grid = [[obj(x, y) for y in ys] for x in xs]
    env: dict = {}

    def row_best(i):
        feas = [j for j in range(len(ys)) if grid[i][j].feasible(obj.ctol)]
        if not feas:
            return None, -math.inf
        j = max(feas, key=lambda j: sign * grid[i][j].value)
        return ys[j], grid[i][j].value

    def E(x, y_hint):
        """(best y, best value) at x, searching y in the grid cells around y_hint."""
        local = _local_grid(float(y_hint), max(0.1 * abs(y_hint), 2 * yatol), ys[0], ys[-1])
        try:
            r = maximize(obj.slice_y(x), local, xatol=yatol, lo=ys[0], hi=ys[-1], sign=sign)
        except NoSolution:
            env[x] = (y_hint, -math.inf)
            return y_hint, -math.inf
        env[x] = (r.point.x, r.point.value)
        return r.point.x, r.point.value

    def done(x, y):
        p = obj(x, y)
        return Reach2DResult(x, y, p, sorted((k, *v) for k, v in env.items()), xs, ys, grid, obj.calls - n0)

    rows = [row_best(i) for i in range(len(xs))]
    reach = [i for i, (_, v) in enumerate(rows) if v >= target]
    if not reach:  # the refined envelope of the best row may still reach it
        i = max(range(len(xs)), key=lambda k: rows[k][1])
        if rows[i][0] is None:
            raise NoSolution(None, "infeasible", "above")
        yb, vb = E(xs[i], rows[i][0])
        if vb < target:
            raise NoSolution(obj(xs[i], yb), "upper bound" if i == len(xs) - 1 else "interior maximum", "above")
        reach = [i]
    i = reach[0]
    y_up = rows[i][0]
    while True:
        if i > 0:
            x_below, hint = xs[i - 1], rows[i - 1][0] or y_up
        elif lo < xs[0]:
            x_below, hint = lo, y_up
        else:  # the lowest x already reaches the target
            yb, _ = E(xs[0], y_up)
            return done(xs[0], yb)
        yb, vb = E(x_below, hint)
        if vb < target:
            break
        if i == 0:  # lo itself reaches it
            return done(lo, yb)
        i -= 1
        y_up = rows[i][0]
    state = {"y": y_up}
    x_up, v_up = xs[i], rows[i][1]

    def g(x):
        if x == x_up and v_up - target > ftol:  # the grid row already reaches it: no refinement needed
            return v_up - target
        yb, vb = E(x, state["y"])
        state["y"] = yb
        d = vb - target
        if abs(d) <= ftol:
            raise _Hit(x)
        return d

    try:
        x = brentq(g, x_below, xs[i], xtol=xtol)
    except _Hit as h:
        x = h.x
    yb = env[x][0] if x in env else E(x, state["y"])[0]
    return done(x, yb)
