"""``gripper-twin bench accuracy``: accuracy vs cost of the FE solver for the paper's program.

Case: the paper's Fig. 3 program (field 0 → H0 at 313 K, cool to 293 K in the field, field off) at
h_N = 0.1, H0 = 0.1, St Venant–Kirchhoff MAE. Measured quantity: the tip deflection u_y (end-face midpoint)
after the ``cooled`` and ``field_off`` stages.

Design (not the full cartesian product, which would take hours on 2 cores):

* **steps sweep** – P2 on the default mesh, ``steps`` load steps per stage (all three stages);
* **P2 mesh sweep** – every P2 mesh level at the default steps, up to the finest level (detects where the
  SVK MAE stops converging near the clamped corner);
* **P1 mesh sweep** – P1 on finer meshes (P1 locks: it needs many more cells for a comparable answer);
* **linear solver** – the other solver (PARDISO when available) on the P2 mesh levels up to ``fine``;
* **variants** at the default point – field ramps with fewer steps (they are path independent: nothing
  transforms at constant temperature), the first-order ``exp-euler`` integrator, and the currently shipped
  accuracy presets of :mod:`gripper_twin.fe.presets`.

Reference: the finest P2 mesh that converges, run at the default steps n and at 2n; the step error is
removed by Richardson extrapolation in the number of steps, u* = u(2n) + (u(2n) − u(n)) / (2^p − 1), with the
order p observed on the default mesh from the three largest step counts of the steps sweep. The remaining
mesh dependence (relative difference between the two finest converging P2 meshes) is the uncertainty of the
reference and is reported with it.

Errors: the relative error of u_y against the reference, per stage, and its maximum over the two stages
(the quantity of the Pareto front). Coarse meshes give too small a deflection and few steps too large a
one, so the two errors can cancel at a particular case; the *error bound* adds them up separately (mesh
part: against the reference mesh at the same steps; step part: against the step-extrapolated value on the
default mesh) and the *robust front* uses max(error, bound). The recommended default and the presets are
taken from the robust front, so that they do not rest on a cancellation that another h_N or H0 would undo;
the plain front's pick is reported beside them when it differs.

Each configuration runs in a fresh forked process (see :mod:`._runner`): wall and CPU time, Newton
iterations, peak RSS growth, and the assembly / constitutive / linear-solve split of Cantilever.counters.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace

from ..io import save_figure

STAGES = ("cooled", "field_off")
PRESET_TARGETS = {"draft": 0.05, "default": 0.01, "fine": 0.005}   # as gripper_twin.fe.presets (0.2 % would be
# below the reference's own mesh uncertainty, 0.3 %, and not verifiable)


@dataclass(frozen=True)
class Config:
    order: int = 2
    mesh: object = "default"            # level name or (nx, nN, nM)
    steps: int = 10
    field_steps: int | None = None      # None: same as steps
    linear_solver: str = "superlu"
    integrator: str = "exp-trapezoid"

    @property
    def key(self) -> str:
        m = self.mesh if isinstance(self.mesh, str) else "x".join(str(v) for v in self.mesh)
        k = f"P{self.order}/{m}/n{self.steps}"
        if self.field_steps is not None and self.field_steps != self.steps:
            k += f"+f{self.field_steps}"
        k += f"/{self.linear_solver}"
        if self.integrator != "exp-trapezoid":
            k += f"/{self.integrator}"
        return k

    def kwargs(self) -> dict:
        d = asdict(self)
        d["mesh"] = list(self.mesh) if isinstance(self.mesh, tuple) else self.mesh
        return d


@dataclass
class Design:
    mode: str
    default: Config
    steps: list[int]
    p2_levels: list
    p1_levels: list
    alt_solver_levels: list
    field_steps: list[int] = field(default_factory=list)
    field_steps_levels: list = field(default_factory=list)   # further P2 levels that get the field_steps variants
    integrators: list[str] = field(default_factory=list)
    shipped_presets: bool = True
    ref_factor: int = 2
    timeout_s: float = 1800.0

    def describe(self) -> list[str]:
        d = self.default
        lines = [f"default point: {d.key}",
                 f"steps sweep (P{d.order}, mesh {d.mesh}): steps per stage = {self.steps}",
                 f"P2 mesh sweep (n{d.steps}): {', '.join(_mesh_name(m) for m in self.p2_levels)}",
                 f"P1 mesh sweep (n{d.steps}): {', '.join(_mesh_name(m) for m in self.p1_levels)}"]
        if self.alt_solver_levels:
            lines.append(f"other linear solver on the P2 levels: {', '.join(_mesh_name(m) for m in self.alt_solver_levels)}")
        if self.field_steps:
            lines.append(f"field ramps with {self.field_steps} steps at the default point"
                         + (f" (and {self.field_steps[-1]} on {', '.join(_mesh_name(m) for m in self.field_steps_levels)})"
                            if self.field_steps_levels else "") + ": path independent, so only the cost changes")
        if self.integrators:
            lines.append(f"integrator variants at the default point: {self.integrators}")
        if self.shipped_presets:
            lines.append("the shipped gripper_twin.fe.presets configurations, measured as they are")
        lines.append(f"reference: finest converging P2 level at n{d.steps} and n{self.ref_factor * d.steps}, "
                     "Richardson in the number of steps (order observed on the default mesh)")
        return lines


def _mesh_name(m) -> str:
    return m if isinstance(m, str) else ",".join(str(v) for v in m)


def make_design(quick: bool, primary_solver: str = "superlu", have_pardiso: bool = False) -> Design:
    alt = None
    if have_pardiso:
        alt = "pardiso" if primary_solver == "superlu" else "superlu"
    if quick:
        # the observed step order needs n >= ~8 (below, the error is pre-asymptotic: p ~ 0.6 from 2, 4, 8)
        return Design("quick", Config(2, "coarse", 8, linear_solver=primary_solver), steps=[4, 8, 16],
                      p2_levels=["coarse", "draft", "default"], p1_levels=["default", "medium"],
                      alt_solver_levels=["coarse"] if alt else [], field_steps=[], integrators=[],
                      shipped_presets=False, timeout_s=300.0)
    return Design("full", Config(2, "default", 10, linear_solver=primary_solver), steps=[2, 5, 10, 20, 40],
                  p2_levels=["coarse", "draft", "default", "medium", "fine", "xfine", "xxfine"],
                  p1_levels=["default", "medium", "fine", "xfine", "xxfine"],
                  alt_solver_levels=["coarse", "draft", "default", "medium", "fine"] if alt else [],
                  field_steps=[1, 2], field_steps_levels=["medium", "fine"], integrators=["exp-euler"],
                  shipped_presets=True)


# ---------------------------------------------------------------------------------------------- numerics
def observed_order(ns, us, lo=0.05, hi=8.0):
    """Order p of u(n) = u* + C n^-p from three step counts n1 < n2 < n3 (None if not monotone)."""
    (n1, n2, n3), (u1, u2, u3) = ns, us
    d12, d23 = u1 - u2, u2 - u3
    if d12 == 0.0 or d23 == 0.0 or d12 * d23 < 0.0:
        return None
    target = d12 / d23

    def f(p):
        return (n1 ** -p - n2 ** -p) / (n2 ** -p - n3 ** -p)

    if not f(lo) <= target <= f(hi):
        return None
    a, b = lo, hi
    for _ in range(100):
        m = 0.5 * (a + b)
        a, b = (m, b) if f(m) < target else (a, m)
    return 0.5 * (a + b)


def richardson(n1, u1, n2, u2, p):
    """Step-extrapolated value from u(n1), u(n2), n2 > n1, error ~ n^-p."""
    return u2 + (u2 - u1) / ((n2 / n1) ** p - 1.0)


def pareto_front(points):
    """Indices of points (time, error) not dominated by another (<= in both, < in one). Sorted by time."""
    idx = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in idx:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


# ---------------------------------------------------------------------------------------------- driver
class Bench:
    def __init__(self, design: Design, isolate: bool = True, log=print):
        self.design = design
        self.isolate = isolate
        self.log = log
        self.results: dict[str, dict] = {}
        self.sweeps: dict[str, list[str]] = {}

    def run(self, cfg: Config, sweep: str) -> dict:
        from ._runner import fe_run, run_isolated

        self.sweeps.setdefault(cfg.key, [])
        if sweep not in self.sweeps[cfg.key]:
            self.sweeps[cfg.key].append(sweep)
        if cfg.key in self.results:
            return self.results[cfg.key]
        r = run_isolated(fe_run, cfg.kwargs(), timeout=self.design.timeout_s, isolate=self.isolate)
        r["config"] = cfg
        self.results[cfg.key] = r
        if r["status"] == "ok":
            u = r["tip_uy"]
            self.log(f"  {cfg.key:<34} {r['dofs']:>7} dofs {r['newton_iterations']:>4} it {r['wall_s']:>8.2f} s "
                     f"{r['peak_rss_mib']:>7.1f} MiB  uy cooled {u['cooled']:.6f}  field_off {u['field_off']:.6f}", flush=True)
        else:
            self.log(f"  {cfg.key:<34} FAILED after {r.get('wall_s', 0):.1f} s: {r.get('reason')}"
                     f"{' in ' + r['stage'] if r.get('stage') else ''}"
                     f"{' at (%.3f, %.3f)' % tuple(r['where']) if r.get('where') else ''}", flush=True)
        return r


def run_benchmark(design: Design, isolate: bool = True, log=print, time_metric: str = "wall") -> dict:
    from ._runner import MEMORY_METHOD, machine_info

    t_start = time.perf_counter()
    info = machine_info()
    b = Bench(design, isolate, log)
    D = design.default
    ok = lambda r: r.get("status") == "ok"  # noqa: E731
    tkey = "cpu_s" if time_metric == "cpu" else "wall_s"

    log(f"[1/5] steps sweep on P{D.order}/{_mesh_name(D.mesh)}", flush=True)
    steps_res = {n: b.run(replace(D, steps=n), "steps") for n in design.steps}

    log(f"[2/5] P2 mesh sweep at n{D.steps}", flush=True)
    p2 = [(m, b.run(replace(D, mesh=m), "mesh-P2")) for m in design.p2_levels]

    # observed order in steps on the default mesh (three largest converged step counts)
    good_steps = sorted(n for n, r in steps_res.items() if ok(r))
    order_info = {"stages": {}}
    for st in STAGES:
        p = None
        if len(good_steps) >= 3:
            ns = good_steps[-3:]
            p = observed_order(ns, [steps_res[n]["tip_uy"][st] for n in ns])
        order_info["stages"][st] = {"observed_order": p, "from_steps": good_steps[-3:] if len(good_steps) >= 3 else None}
    nominal = 2.0 if D.integrator == "exp-trapezoid" else 1.0
    ps = [v["observed_order"] for v in order_info["stages"].values() if v["observed_order"] is not None]
    p_used = sum(ps) / len(ps) if ps else nominal
    order_info.update(p_used=p_used, nominal_order=nominal,
                      note=("mean of the observed orders of the two stages" if ps else
                            f"step sequence not monotone: nominal order {nominal:g} of {D.integrator} assumed"))

    n2 = design.ref_factor * D.steps
    log(f"[3/5] reference: finest converging P2 level at n{D.steps} and n{n2}", flush=True)
    converged = sorted(((m, r) for m, r in p2 if ok(r)), key=lambda mr: mr[1]["dofs"])
    failed_levels = [{"mesh": _mesh_name(m), "steps": D.steps, "reason": r.get("reason"), "stage": r.get("stage"),
                      "where": r.get("where"), "message": r.get("message"), "wall_s": r.get("wall_s")}
                     for m, r in p2 if not ok(r)]
    ref = None
    for i in range(len(converged) - 1, -1, -1):
        m, r1 = converged[i]
        r2 = b.run(replace(D, mesh=m, steps=n2), "reference")
        if ok(r2):
            ref = {"mesh": _mesh_name(m), "mesh_cells": _mesh_cells(m), "config_n": replace(D, mesh=m).key,
                   "config_2n": replace(D, mesh=m, steps=n2).key, "dofs": r1["dofs"], "steps": [D.steps, n2],
                   "order_p": p_used, "tip_uy": {}, "tip_uy_n": dict(r1["tip_uy"]), "tip_uy_2n": dict(r2["tip_uy"]),
                   "step_correction": {}, "index": i}
            for st in STAGES:
                u1, u2 = r1["tip_uy"][st], r2["tip_uy"][st]
                ustar = richardson(D.steps, u1, n2, u2, p_used)
                ref["tip_uy"][st] = ustar
                ref["step_correction"][st] = abs(ustar - u2) / abs(ustar)
            break
        failed_levels.append({"mesh": _mesh_name(m), "steps": n2, "reason": r2.get("reason"), "stage": r2.get("stage"),
                              "where": r2.get("where"), "message": r2.get("message"), "wall_s": r2.get("wall_s")})
    if ref is None:
        raise RuntimeError("no P2 mesh level converged: no reference solution")

    # mesh dependence left: the two finest converging P2 levels (at the default steps)
    conv_ref = converged[:ref["index"] + 1]
    mesh_conv = {"levels": [{"mesh": _mesh_name(m), "dofs": r["dofs"], "tip_uy": r["tip_uy"]} for m, r in conv_ref],
                 "failed": failed_levels, "first_failing_level": failed_levels[0]["mesh"] if failed_levels else None,
                 "finest_converging_level": ref["mesh"]}
    if len(conv_ref) >= 2:
        (ma, ra), (mb, rb) = conv_ref[-2], conv_ref[-1]
        mesh_conv["finest_pair"] = [_mesh_name(ma), _mesh_name(mb)]
        mesh_conv["finest_pair_rel_diff"] = {st: abs(rb["tip_uy"][st] - ra["tip_uy"][st]) / abs(rb["tip_uy"][st])
                                             for st in STAGES}
        mesh_conv["successive_rel_diff"] = [
            {"from": _mesh_name(conv_ref[j][0]), "to": _mesh_name(conv_ref[j + 1][0]),
             **{st: abs(conv_ref[j + 1][1]["tip_uy"][st] - conv_ref[j][1]["tip_uy"][st]) / abs(conv_ref[j + 1][1]["tip_uy"][st])
                for st in STAGES}} for j in range(len(conv_ref) - 1)]
    else:
        mesh_conv["finest_pair_rel_diff"] = {st: math.nan for st in STAGES}
    ref_unc = max(mesh_conv["finest_pair_rel_diff"].values())
    sd = [max(d[st] for st in STAGES) for d in mesh_conv.get("successive_rel_diff", [])]
    mesh_conv["asymptotic"] = bool(len(sd) >= 2 and sd[-1] < sd[-2])
    mesh_conv["note"] = ("too few converging levels to judge the asymptotic range" if len(sd) < 2 else
                         "successive changes decrease at the finest levels" if mesh_conv["asymptotic"] else
                         "the change between the two finest levels is not smaller than the one before: the meshes are "
                         "not in the asymptotic range (clamp-corner singularity, SVK), so the true mesh error of the "
                         "reference is likely larger than the finest-pair difference")

    log("[4/5] P1 mesh sweep, other linear solver, variants", flush=True)
    for m in design.p1_levels:
        b.run(replace(D, order=1, mesh=m), "mesh-P1")
    if design.alt_solver_levels and info.get("have_pardiso"):
        alt = "pardiso" if D.linear_solver == "superlu" else "superlu"
        for m in design.alt_solver_levels:
            b.run(replace(D, mesh=m, linear_solver=alt), "solver")
    for fs in design.field_steps:
        b.run(replace(D, field_steps=fs), "field-steps")
    if design.field_steps:
        for m in design.field_steps_levels:
            if any(_mesh_name(m) == _mesh_name(c) for c, r in converged):
                b.run(replace(D, mesh=m, field_steps=design.field_steps[-1]), "field-steps")
    for integ in design.integrators:
        b.run(replace(D, integrator=integ), "integrator")
    shipped = {}
    if design.shipped_presets:
        try:
            from ..fe.presets import ACCURACY_PRESETS
        except ImportError:  # pragma: no cover
            ACCURACY_PRESETS = {}
        for name, pr in ACCURACY_PRESETS.items():
            c = Config(pr.order, pr.mesh, pr.steps, pr.field_steps, D.linear_solver, D.integrator)
            b.run(c, f"shipped:{name}")
            shipped[name] = {"config": c.key, "target_error": pr.target_error}
            # its step count on the default mesh, for the error decomposition below
            b.run(replace(D, steps=pr.steps, field_steps=pr.field_steps), "step-split")

    log("[5/5] errors, Pareto front, presets", flush=True)
    # step-extrapolated value on the default mesh (for the step part of the error)
    step_ref = {}
    big = [n for n in good_steps if n >= D.steps] or good_steps
    if len(big) >= 2:
        na, nb = big[-2:]
        for st in STAGES:
            step_ref[st] = richardson(na, steps_res[na]["tip_uy"][st], nb, steps_res[nb]["tip_uy"][st], p_used)
    mesh_ref_r = converged[ref["index"]][1]  # reference mesh at the default steps: mesh-only error
    ref_u = ref["tip_uy"]

    def norm_fs(c: Config):
        return c.steps if c.field_steps is None else c.field_steps

    mesh_part, step_part = {}, {}
    for key, r in b.results.items():
        c: Config = r["config"]
        if not ok(r):
            continue
        if c.steps == D.steps and norm_fs(c) == D.steps and c.integrator == D.integrator:
            mk = (c.order, _mesh_name(c.mesh))
            if mk not in mesh_part or c.linear_solver == D.linear_solver:
                mesh_part[mk] = {st: abs(r["tip_uy"][st] - mesh_ref_r["tip_uy"][st]) / abs(ref_u[st]) for st in STAGES}
        if c.order == D.order and _mesh_name(c.mesh) == _mesh_name(D.mesh) and step_ref:
            sk = (c.steps, norm_fs(c), c.integrator)
            if sk not in step_part or c.linear_solver == D.linear_solver:
                step_part[sk] = {st: abs(r["tip_uy"][st] - step_ref[st]) / abs(ref_u[st]) for st in STAGES}

    rows = []
    for key, r in b.results.items():
        cfg: Config = r["config"]
        row = {"key": key, "sweeps": b.sweeps[key], "order": cfg.order, "mesh": _mesh_name(cfg.mesh),
               "mesh_cells": _mesh_cells(cfg.mesh), "steps": cfg.steps, "field_steps": norm_fs(cfg),
               "linear_solver": cfg.linear_solver, "integrator": cfg.integrator, "status": r["status"]}
        for k in ("dofs", "newton_iterations", "cuts", "wall_s", "cpu_s", "setup_s", "run_s", "peak_rss_mib",
                  "timing", "tip_uy", "min_stretch_mae", "reason", "stage", "where", "message"):
            if k in r:
                row[k] = r[k]
        row["time_s"] = r.get(tkey, r.get("wall_s"))
        if ok(r):
            row["rel_error"] = {st: abs(r["tip_uy"][st] - ref_u[st]) / abs(ref_u[st]) for st in STAGES}
            row["max_error"] = max(row["rel_error"].values())
            mp = mesh_part.get((cfg.order, _mesh_name(cfg.mesh)))
            sp = step_part.get((cfg.steps, norm_fs(cfg), cfg.integrator))
            if mp is not None:
                row["mesh_error"] = mp
            if sp is not None:
                row["step_error"] = sp
            if mp is not None and sp is not None:
                row["error_bound"] = max(mp[st] + sp[st] for st in STAGES)
            row["robust_error"] = max(row["max_error"], row.get("error_bound", 0.0))
        rows.append(row)
    good = [r for r in rows if r["status"] == "ok"]
    front = [good[i] for i in pareto_front([(r["time_s"], r["max_error"]) for r in good])]
    rfront = [good[i] for i in pareto_front([(r["time_s"], r["robust_error"]) for r in good])]
    for r in rows:
        r["pareto"] = any(r is f for f in front)
        r["pareto_robust"] = any(r is f for f in rfront)

    def pick(points, err_key, tol):
        cands = [f for f in points if f[err_key] < tol]
        return min(cands, key=lambda f: f["time_s"]) if cands else None

    def describe(c, tol):
        d = {"config": c["key"], "order": c["order"], "mesh": c["mesh"], "mesh_cells": c["mesh_cells"],
             "steps": c["steps"], "field_steps": c["field_steps"], "linear_solver": c["linear_solver"],
             "integrator": c["integrator"], "max_error": c["max_error"], "error_bound": c.get("error_bound"),
             "robust_error": c["robust_error"], "time_s": c["time_s"], "wall_s": c["wall_s"], "dofs": c["dofs"]}
        d["verifiable"] = tol > ref_unc
        if tol <= ref_unc:
            d["note"] = f"target below the reference's own mesh uncertainty ({ref_unc:.2%}): not verifiable"
        return d

    presets = {}
    for name, tol in PRESET_TARGETS.items():
        naive, robust = pick(front, "max_error", tol), pick(rfront, "robust_error", tol)
        presets[name] = {"target_error": tol,
                         **(describe(robust, tol) if robust else {"config": None,
                                                                  "note": "no front point reaches this error"}),
                         "front_pick": describe(naive, tol) if naive else None}
        if naive and robust and naive["key"] != robust["key"]:
            presets[name]["front_pick_note"] = (
                f"{naive['key']} is below {tol:.1%} on the plain front only because its mesh error and step error "
                f"have opposite signs and cancel (error bound {naive.get('error_bound', float('nan')):.2%})")
    for name, s in shipped.items():
        r = next((x for x in rows if x["key"] == s["config"]), None)
        if r is not None and r["status"] == "ok":
            s.update(max_error=r["max_error"], error_bound=r.get("error_bound"), robust_error=r["robust_error"],
                     time_s=r["time_s"], meets_target=r["max_error"] < s["target_error"],
                     meets_target_robustly=r["robust_error"] < s["target_error"], on_front=r["pareto"],
                     on_robust_front=r["pareto_robust"])
        elif r is not None:
            s.update(status="failed", reason=r.get("reason"))
    # the same choice with the other time metric (wall vs CPU), as a check of the timing noise
    okey = "cpu_s" if tkey == "wall_s" else "wall_s"
    ofront = [good[i] for i in pareto_front([(r[okey], r["robust_error"]) for r in good])]
    presets_other = {}
    for name, tol in PRESET_TARGETS.items():
        c = [f for f in ofront if f["robust_error"] < tol]
        presets_other[name] = min(c, key=lambda f: f[okey])["key"] if c else None
    rec = presets["default"]
    recommended = dict(rec, rule="cheapest point of the (robust) Pareto front with error < 1 %")

    info["loadavg_end"] = list(__import__("os").getloadavg())
    return {
        "benchmark": "gripper-twin bench accuracy",
        "mode": design.mode,
        "case": {"program": "paper Fig. 3: field 0 -> H0 at 313 K, cool to 293 K in field, field off",
                 "h_N": 0.1, "H0": 0.1, "mae_law": "svk",
                 "quantity": "tip u_y (end-face midpoint) after 'cooled' and 'field_off'",
                 "error": "relative |u_y - u_y,ref| / |u_y,ref| per stage; max_error = max over the two stages",
                 "error_bound": "mesh part (vs the reference mesh at the same steps) + step part (vs the step-extrapolated "
                                "value on the default mesh), max over stages: immune to cancellation of the mesh error "
                                "(too small u_y) and the step error (too large u_y); robust_error = max(max_error, error_bound)"},
        "design": design.describe(),
        "time_metric": f"time_s = {tkey} ({'wall time' if tkey == 'wall_s' else 'user + system CPU time'} of "
                       "Cantilever construction + run in the child process; 2 shared cores: noisy). Both are in each row.",
        "memory_method": MEMORY_METHOD,
        "timing_split": "timing = Cantilever.counters.timing (seconds): assembly (residual + tangent), "
                        "constitutive (NiTi update), solve (factorisation + back-substitution)",
        "step_order": order_info,
        "reference": {**{k: v for k, v in ref.items() if k != "index"}, "mesh_uncertainty": ref_unc,
                      "how": (f"P2 on the finest converging level {ref['mesh']!r} {tuple(ref['mesh_cells'])} "
                              f"({ref['dofs']} dofs) at n = {ref['steps'][0]} and {ref['steps'][1]} steps per stage, "
                              f"Richardson-extrapolated in the number of steps with p = {p_used:.3f} "
                              f"(observed on the default mesh from n = {good_steps[-3:]}; {order_info['note']})")},
        "mesh_convergence": mesh_conv,
        "step_reference_default_mesh": step_ref,
        "configs": rows,
        "pareto_front": [f["key"] for f in front],
        "pareto_front_robust": [f["key"] for f in rfront],
        "recommended_default": recommended,
        "presets": presets,
        "presets_by_other_time_metric": {"metric": okey, **presets_other},
        "shipped_presets": shipped,
        "machine": info,
        "total_wall_s": time.perf_counter() - t_start,
    }


def _mesh_cells(mesh):
    from ..fe.mesh import MESH_LEVELS

    return list(MESH_LEVELS[mesh]) if isinstance(mesh, str) else list(mesh)


# ---------------------------------------------------------------------------------------------- output
def _pct(v):
    return "-" if v is None else f"{v:.3%}"


def format_report(res: dict) -> str:
    L = []
    L.append(f"gripper-twin bench accuracy ({res['mode']}): {res['case']['program']}, h_N = 0.1, H0 = 0.1, SVK MAE")
    L.append("design:")
    L += [f"  - {d}" for d in res["design"]]
    L.append(f"time: {res['time_metric']}")
    L.append(f"memory: {res['memory_method']}")
    L.append(f"errors: {res['case']['error']}; bound: {res['case']['error_bound']}")
    hdr = (f"{'':3}{'config':<32}{'sweep':<15}{'dofs':>6}{'Newton':>7}{'cuts':>5}{'wall/s':>8}{'cpu/s':>7}"
           f"{'asm/s':>7}{'solve/s':>8}{'mem/MiB':>8}{'err cooled':>11}{'err off':>9}{'err max':>9}{'bound':>9}")
    L.append("")
    L.append(hdr)
    for r in sorted(res["configs"], key=lambda r: (r["status"] != "ok", r.get("time_s") or 0.0)):
        sw = ",".join(r["sweeps"])[:14]
        if r["status"] != "ok":
            where = f" at ({r['where'][0]:.3f}, {r['where'][1]:.3f})" if r.get("where") else ""
            L.append(f"{'':3}{r['key']:<32}{sw:<15}{'FAILED':>6} after {r.get('wall_s', 0):.0f} s: {r.get('reason')}"
                     f"{' (stage ' + r['stage'] + ')' if r.get('stage') else ''}{where}")
            continue
        t = r.get("timing", {})
        e = r["rel_error"]
        mark = ("*" if r["pareto"] else " ") + ("+" if r["pareto_robust"] else " ")
        L.append(f"{mark:<3}{r['key']:<32}{sw:<15}{r['dofs']:>6}{r['newton_iterations']:>7}{r['cuts']:>5}"
                 f"{r['wall_s']:>8.2f}{r['cpu_s']:>7.2f}{t.get('assembly', 0):>7.2f}{t.get('solve', 0):>8.2f}"
                 f"{r['peak_rss_mib']:>8.1f}{e['cooled']:>11.3%}{e['field_off']:>9.3%}{r['max_error']:>9.3%}"
                 f"{_pct(r.get('error_bound')):>9}")
    L.append("(* = Pareto front in (time, max error); + = robust front in (time, max(max error, bound)); "
             "bound '-' = no decomposition available)")
    ref = res["reference"]
    L.append("")
    L.append(f"reference: {ref['how']}")
    L.append(f"  tip u_y,ref: cooled {ref['tip_uy']['cooled']:.6f}, field_off {ref['tip_uy']['field_off']:.6f} (units of h); "
             f"step correction {max(ref['step_correction'].values()):.3%} (n{ref['steps'][1]} -> extrapolated)")
    so = res["step_order"]["stages"]
    L.append("  observed step order on the default mesh: " +
             ", ".join(f"{st} p = {('%.3f' % v['observed_order']) if v['observed_order'] is not None else 'n/a'}"
                       f" (steps {v['from_steps']})" for st, v in so.items()))
    mc = res["mesh_convergence"]
    L.append("mesh convergence (P2, default steps; u_y cooled/field_off): " + ", ".join(
        f"{lv['mesh']} {lv['tip_uy']['cooled']:.5f}/{lv['tip_uy']['field_off']:.5f}" for lv in mc["levels"]))
    if mc.get("successive_rel_diff"):
        L.append("  successive changes: " + ", ".join(
            f"{d['from']}->{d['to']} {max(d['cooled'], d['field_off']):.3%}" for d in mc["successive_rel_diff"]))
    if mc.get("finest_pair"):
        d = mc["finest_pair_rel_diff"]
        L.append(f"  mesh dependence left: {mc['finest_pair'][0]} vs {mc['finest_pair'][1]}: cooled {d['cooled']:.3%}, "
                 f"field_off {d['field_off']:.3%} (= uncertainty of the reference, {ref['mesh_uncertainty']:.3%})")
    if mc.get("note"):
        L.append(f"  {mc['note']}")
    if mc["failed"]:
        for f in mc["failed"]:
            where = f" at (x, y) = ({f['where'][0]:.3f}, {f['where'][1]:.3f}) h" if f.get("where") else ""
            L.append(f"  level {f['mesh']} (n{f.get('steps')}) FAILS after {f.get('wall_s') or 0:.0f} s: {f['reason']}"
                     f"{' in stage ' + f['stage'] if f.get('stage') else ''}{where}")
        L.append(f"  -> SVK mesh convergence stops at {mc['first_failing_level']!r}; finest converging level "
                 f"{mc['finest_converging_level']!r}")
    else:
        L.append("  no P2 level failed in this sweep (the SVK clamp-corner instability is not reached at these meshes)")
    L.append("")
    rec = res["recommended_default"]
    if rec.get("config"):
        L.append(f"RECOMMENDED SOLVER DEFAULT (cheapest robust-front point with error < 1 %): {rec['config']}")
        L.append(f"  = P{rec['order']}, mesh {rec['mesh']} {tuple(rec['mesh_cells'])}, {rec['steps']} steps per stage"
                 f"{'' if rec['field_steps'] == rec['steps'] else ', %d per field ramp' % rec['field_steps']}, "
                 f"{rec['linear_solver']}: max error {rec['max_error']:.3%} (bound {_pct(rec.get('error_bound'))}), "
                 f"{rec['time_s']:.2f} s, {rec['dofs']} dofs. This should become the solver's default.")
    else:
        L.append("RECOMMENDED SOLVER DEFAULT: no front point reaches 1 %")
    L.append("presets (cheapest robust-front point below the target error):")
    for name, p in res["presets"].items():
        if p.get("config"):
            L.append(f"  {name:<8} < {p['target_error']:.1%}: {p['config']:<32} max error {p['max_error']:.3%}, bound "
                     f"{_pct(p.get('error_bound'))}, {p['time_s']:.2f} s{('  [' + p['note'] + ']') if p.get('note') else ''}")
        else:
            L.append(f"  {name:<8} < {p['target_error']:.1%}: {p['note']}")
        if p.get("front_pick_note"):
            L.append(f"           (plain-front pick differs: {p['front_pick_note']})")
    po = res.get("presets_by_other_time_metric")
    if po:
        same = all(po.get(n) == res["presets"][n].get("config") for n in PRESET_TARGETS)
        L.append(f"  with {po['metric']} as the time metric instead: " + ", ".join(f"{n} {po.get(n)}" for n in PRESET_TARGETS)
                 + (" (same choice)" if same else " (differs: timing noise or multithreading)"))
    if res.get("shipped_presets"):
        L.append("shipped presets (gripper_twin/fe/presets.py) as measured:")
        for name, s in res["shipped_presets"].items():
            if "max_error" in s:
                verdict = ("meets it (error and bound)" if s.get("meets_target_robustly", s["meets_target"]) else
                           "meets it by its error, NOT by its bound" if s["meets_target"] else "MISSES it")
                fr = ", ".join(n for n, f in (("front", s["on_front"]), ("robust front", s.get("on_robust_front"))) if f)
                L.append(f"  {name:<8} {s['config']:<32} max error {s['max_error']:.3%}, bound {_pct(s.get('error_bound'))} "
                         f"vs target {s['target_error']:.1%}: {verdict}; {s['time_s']:.2f} s"
                         f"{'; on the ' + fr if fr else ''}")
            else:
                L.append(f"  {name:<8} {s['config']:<32} {s.get('status', '?')}: {s.get('reason')}")
    L.append(f"total benchmark time {res['total_wall_s']:.0f} s; load average start "
             f"{[round(v, 1) for v in res['machine'].get('loadavg_start', [])]}, end "
             f"{[round(v, 1) for v in res['machine'].get('loadavg_end', [])]} on {res['machine'].get('cpus')} cpus")
    return "\n".join(L)


def plot(res: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    good = [r for r in res["configs"] if r["status"] == "ok"]
    fig, ax = plt.subplots(figsize=(9, 6.5))
    styles = {"steps": ("o", "C0"), "mesh-P2": ("s", "C1"), "mesh-P1": ("^", "C2"), "solver": ("D", "C3"),
              "field-steps": ("v", "C4"), "integrator": ("P", "C5"), "reference": ("*", "k")}
    floor = 1e-6
    seen = set()
    for r in good:
        sw = r["sweeps"][0]
        sw = "shipped preset" if sw.startswith("shipped:") else "step split" if sw == "step-split" else sw
        mk, col = styles.get(sw, ("x", "C7") if sw == "shipped preset" else ("1", "C8"))
        lab = sw if sw not in seen else None
        seen.add(sw)
        ax.scatter(r["time_s"], max(r["max_error"], floor), marker=mk, color=col, s=36, label=lab, zorder=3)
        if r.get("error_bound") is not None and r["error_bound"] > r["max_error"] * 1.05:
            ax.plot([r["time_s"]] * 2, [max(r["max_error"], floor), r["error_bound"]], color=col, lw=0.8, alpha=0.5)
    front = sorted((r for r in good if r["pareto"]), key=lambda r: r["time_s"])
    ax.plot([r["time_s"] for r in front], [max(r["max_error"], floor) for r in front], "-", color="red", lw=2,
            alpha=0.6, zorder=2, label="Pareto front (max error)")
    ax.scatter([r["time_s"] for r in front], [max(r["max_error"], floor) for r in front], s=140, facecolors="none",
               edgecolors="red", lw=1.5, zorder=4)
    rfront = sorted((r for r in good if r["pareto_robust"]), key=lambda r: r["time_s"])
    ax.plot([r["time_s"] for r in rfront], [max(r["robust_error"], floor) for r in rfront], "--", color="purple",
            lw=1.2, alpha=0.7, zorder=2, label="robust front (max(error, bound))")
    for r in front:
        ax.annotate(r["key"], (r["time_s"], max(r["max_error"], floor)), fontsize=6.5, xytext=(4, 4),
                    textcoords="offset points")
    for r in rfront:
        if not r["pareto"]:
            ax.annotate(r["key"], (r["time_s"], max(r["robust_error"], floor)), fontsize=6, color="purple",
                        xytext=(4, 2), textcoords="offset points")
    tmin = min(r["time_s"] for r in good)
    for name, tol in PRESET_TARGETS.items():
        ax.axhline(tol, ls=":", color="gray", lw=1)
        ax.text(tmin, tol * 1.05, f"{name} < {tol:.1%}", fontsize=7, color="gray")
    for name, p in res["presets"].items():
        if p.get("config"):
            ax.scatter([p["time_s"]], [max(p["max_error"], floor)], marker="*", s=220, color="gold", edgecolors="k",
                       zorder=5)
            ax.annotate(f"preset {name}", (p["time_s"], max(p["max_error"], floor)), fontsize=8, xytext=(-10, -14),
                        textcoords="offset points", weight="bold")
    ax.set_xscale("log")
    ax.set_yscale("log")
    lo = min(max(r["max_error"], floor) for r in good) / 3.0
    ax.set_ylim(bottom=lo)
    unc = res["reference"]["mesh_uncertainty"]
    if unc == unc and unc > lo:
        ax.axhspan(lo, unc, color="gray", alpha=0.12, lw=0, label="below the reference's mesh uncertainty")
    ax.set_xlabel("time per program run (s), " + res["time_metric"].split(" (")[0].replace("time_s = ", ""))
    ax.set_ylabel("max relative error of tip u_y (cooled, field_off)")
    ax.set_title(f"FE accuracy vs time, paper program h_N = 0.1, H0 = 0.1 ({res['mode']})\n"
                 f"reference: P2 {res['reference']['mesh']}, steps extrapolated", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    save_figure(fig, path, dpi=130)
