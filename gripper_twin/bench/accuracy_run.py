"""The measurement of ``bench accuracy``: run the sweeps of a :class:`~.accuracy_design.Design`, build the
reference, split each configuration's error into its mesh and step parts, and pick the fronts and presets.

The method is described in :mod:`gripper_twin.bench.accuracy`. :func:`run_benchmark` returns a JSON-ready dict;
:mod:`.accuracy_report` and :mod:`.accuracy_plot` turn it into text and a figure.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import replace

from .accuracy_design import PRESET_TARGETS, STAGES, Config, Design, mesh_cells, mesh_name
from .accuracy_numerics import observed_order, pareto_front, richardson


def _ok(r: dict) -> bool:
    return r.get("status") == "ok"


class Bench:
    """Runs configurations once each (isolated, see :mod:`._runner`), remembering which sweeps asked for them."""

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


# ---------------------------------------------------------------------------------------------- steps
def step_order(steps_res: dict, default: Config) -> tuple[dict, float, list]:
    """Observed order in the steps on the default mesh, from the three largest converged step counts.

    Returns (order_info, p_used, converged step counts); p_used is the mean over the stages, or the
    integrator's nominal order when the sequence is not monotone."""
    good_steps = sorted(n for n, r in steps_res.items() if _ok(r))
    order_info = {"stages": {}}
    for st in STAGES:
        p = None
        if len(good_steps) >= 3:
            ns = good_steps[-3:]
            p = observed_order(ns, [steps_res[n]["tip_uy"][st] for n in ns])
        order_info["stages"][st] = {"observed_order": p, "from_steps": good_steps[-3:] if len(good_steps) >= 3 else None}
    nominal = 2.0 if default.integrator == "exp-trapezoid" else 1.0
    ps = [v["observed_order"] for v in order_info["stages"].values() if v["observed_order"] is not None]
    p_used = sum(ps) / len(ps) if ps else nominal
    order_info.update(p_used=p_used, nominal_order=nominal,
                      note=("mean of the observed orders of the two stages" if ps else
                            f"step sequence not monotone: nominal order {nominal:g} of {default.integrator} assumed"))
    return order_info, p_used, good_steps


def step_reference(steps_res: dict, good_steps: list, default: Config, p: float) -> dict:
    """Step-extrapolated tip deflection on the default mesh (the step part of the error is measured against it)."""
    big = [n for n in good_steps if n >= default.steps] or good_steps
    if len(big) < 2:
        return {}
    na, nb = big[-2:]
    return {st: richardson(na, steps_res[na]["tip_uy"][st], nb, steps_res[nb]["tip_uy"][st], p) for st in STAGES}


# ---------------------------------------------------------------------------------------------- reference
def _failure(mesh, steps: int, r: dict) -> dict:
    return {"mesh": mesh_name(mesh), "steps": steps, "reason": r.get("reason"), "stage": r.get("stage"),
            "where": r.get("where"), "message": r.get("message"), "wall_s": r.get("wall_s")}


def reference(b: Bench, p2: list, p: float) -> tuple[dict, list, list]:
    """The finest converging P2 level at n and 2n steps, Richardson-extrapolated in the steps with order p.

    Returns (reference, converged P2 levels sorted by dofs, failed levels). Raises RuntimeError if none converges."""
    D, n2 = b.design.default, b.design.ref_factor * b.design.default.steps
    converged = sorted(((m, r) for m, r in p2 if _ok(r)), key=lambda mr: mr[1]["dofs"])
    failed = [_failure(m, D.steps, r) for m, r in p2 if not _ok(r)]
    for i in range(len(converged) - 1, -1, -1):
        m, r1 = converged[i]
        r2 = b.run(replace(D, mesh=m, steps=n2), "reference")
        if not _ok(r2):
            failed.append(_failure(m, n2, r2))
            continue
        ref = {"mesh": mesh_name(m), "mesh_cells": mesh_cells(m), "config_n": replace(D, mesh=m).key,
               "config_2n": replace(D, mesh=m, steps=n2).key, "dofs": r1["dofs"], "steps": [D.steps, n2],
               "order_p": p, "tip_uy": {}, "tip_uy_n": dict(r1["tip_uy"]), "tip_uy_2n": dict(r2["tip_uy"]),
               "step_correction": {}, "index": i}
        for st in STAGES:
            ustar = richardson(D.steps, r1["tip_uy"][st], n2, r2["tip_uy"][st], p)
            ref["tip_uy"][st] = ustar
            ref["step_correction"][st] = abs(ustar - r2["tip_uy"][st]) / abs(ustar)
        return ref, converged, failed
    raise RuntimeError("no P2 mesh level converged: no reference solution")


def _rel_diff(ra: dict, rb: dict) -> dict:
    return {st: abs(rb["tip_uy"][st] - ra["tip_uy"][st]) / abs(rb["tip_uy"][st]) for st in STAGES}


def mesh_convergence(converged: list, ref: dict, failed: list) -> dict:
    """The P2 levels up to the reference's, their successive changes, and the mesh dependence left (the two
    finest levels' difference: the uncertainty of the reference)."""
    levels = converged[:ref["index"] + 1]
    mc = {"levels": [{"mesh": mesh_name(m), "dofs": r["dofs"], "tip_uy": r["tip_uy"]} for m, r in levels],
          "failed": failed, "first_failing_level": failed[0]["mesh"] if failed else None,
          "finest_converging_level": ref["mesh"]}
    if len(levels) >= 2:
        (ma, ra), (mb, rb) = levels[-2], levels[-1]
        mc["finest_pair"] = [mesh_name(ma), mesh_name(mb)]
        mc["finest_pair_rel_diff"] = _rel_diff(ra, rb)
        mc["successive_rel_diff"] = [{"from": mesh_name(levels[j][0]), "to": mesh_name(levels[j + 1][0]),
                                      **_rel_diff(levels[j][1], levels[j + 1][1])} for j in range(len(levels) - 1)]
    else:
        mc["finest_pair_rel_diff"] = {st: math.nan for st in STAGES}
    sd = [max(d[st] for st in STAGES) for d in mc.get("successive_rel_diff", [])]
    mc["asymptotic"] = bool(len(sd) >= 2 and sd[-1] < sd[-2])
    mc["note"] = ("too few converging levels to judge the asymptotic range" if len(sd) < 2 else
                  "successive changes decrease at the finest levels" if mc["asymptotic"] else
                  "the change between the two finest levels is not smaller than the one before: the meshes are "
                  "not in the asymptotic range (clamp-corner singularity, SVK), so the true mesh error of the "
                  "reference is likely larger than the finest-pair difference")
    return mc


# ---------------------------------------------------------------------------------------------- other sweeps
def run_variants(b: Bench, converged: list, have_pardiso: bool) -> dict:
    """P1 sweep, the other linear solver, field-ramp steps, integrators and the shipped presets.

    Returns the shipped presets {name: {"config", "target_error"}} (measured later by :func:`judge_shipped`)."""
    design, D = b.design, b.design.default
    for m in design.p1_levels:
        b.run(replace(D, order=1, mesh=m), "mesh-P1")
    if design.alt_solver_levels and have_pardiso:
        alt = "pardiso" if D.linear_solver == "superlu" else "superlu"
        for m in design.alt_solver_levels:
            b.run(replace(D, mesh=m, linear_solver=alt), "solver")
    for fs in design.field_steps:
        b.run(replace(D, field_steps=fs), "field-steps")
    if design.field_steps:
        for m in design.field_steps_levels:
            if any(mesh_name(m) == mesh_name(c) for c, r in converged):
                b.run(replace(D, mesh=m, field_steps=design.field_steps[-1]), "field-steps")
    for integ in design.integrators:
        b.run(replace(D, integrator=integ), "integrator")
    shipped = {}
    if design.shipped_presets:
        from ..fe.presets import ACCURACY_PRESETS

        for name, pr in ACCURACY_PRESETS.items():
            c = Config(pr.order, pr.mesh, pr.steps, pr.field_steps, D.linear_solver, D.integrator)
            b.run(c, f"shipped:{name}")
            shipped[name] = {"config": c.key, "target_error": pr.target_error}
            # its step count on the default mesh, for the error decomposition
            b.run(replace(D, steps=pr.steps, field_steps=pr.field_steps), "step-split")
    return shipped


# ---------------------------------------------------------------------------------------------- errors
def _field_steps(c: Config) -> int:
    return c.steps if c.field_steps is None else c.field_steps


def error_parts(b: Bench, ref_mesh_run: dict, ref_u: dict, step_ref: dict) -> tuple[dict, dict]:
    """Mesh part (vs the reference mesh at the same steps) and step part (vs the step-extrapolated value on the
    default mesh) of the errors, keyed by (order, mesh) and by (steps, field steps, integrator)."""
    D = b.design.default
    mesh_part, step_part = {}, {}
    for r in b.results.values():
        c: Config = r["config"]
        if not _ok(r):
            continue
        if c.steps == D.steps and _field_steps(c) == D.steps and c.integrator == D.integrator:
            mk = (c.order, mesh_name(c.mesh))
            if mk not in mesh_part or c.linear_solver == D.linear_solver:
                mesh_part[mk] = {st: abs(r["tip_uy"][st] - ref_mesh_run["tip_uy"][st]) / abs(ref_u[st]) for st in STAGES}
        if c.order == D.order and mesh_name(c.mesh) == mesh_name(D.mesh) and step_ref:
            sk = (c.steps, _field_steps(c), c.integrator)
            if sk not in step_part or c.linear_solver == D.linear_solver:
                step_part[sk] = {st: abs(r["tip_uy"][st] - step_ref[st]) / abs(ref_u[st]) for st in STAGES}
    return mesh_part, step_part


_ROW_KEYS = ("dofs", "newton_iterations", "cuts", "wall_s", "cpu_s", "setup_s", "run_s", "peak_rss_mib",
             "timing", "tip_uy", "min_stretch_mae", "reason", "stage", "where", "message")


def config_rows(b: Bench, tkey: str, ref_u: dict, mesh_part: dict, step_part: dict) -> list[dict]:
    """One row per configuration: what it is, its measurements, its errors and error bound."""
    rows = []
    for key, r in b.results.items():
        cfg: Config = r["config"]
        row = {"key": key, "sweeps": b.sweeps[key], "order": cfg.order, "mesh": mesh_name(cfg.mesh),
               "mesh_cells": mesh_cells(cfg.mesh), "steps": cfg.steps, "field_steps": _field_steps(cfg),
               "linear_solver": cfg.linear_solver, "integrator": cfg.integrator, "status": r["status"]}
        row.update({k: r[k] for k in _ROW_KEYS if k in r})
        row["time_s"] = r.get(tkey, r.get("wall_s"))
        if _ok(r):
            row["rel_error"] = {st: abs(r["tip_uy"][st] - ref_u[st]) / abs(ref_u[st]) for st in STAGES}
            row["max_error"] = max(row["rel_error"].values())
            mp = mesh_part.get((cfg.order, mesh_name(cfg.mesh)))
            sp = step_part.get((cfg.steps, _field_steps(cfg), cfg.integrator))
            if mp is not None:
                row["mesh_error"] = mp
            if sp is not None:
                row["step_error"] = sp
            if mp is not None and sp is not None:
                row["error_bound"] = max(mp[st] + sp[st] for st in STAGES)
            row["robust_error"] = max(row["max_error"], row.get("error_bound", 0.0))
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------------------------- fronts, presets
def mark_fronts(rows: list[dict]) -> tuple[list, list, list]:
    """Mark each row with ``pareto`` (time, max error) and ``pareto_robust`` (time, max(error, bound)).
    Returns (converged rows, front, robust front)."""
    good = [r for r in rows if r["status"] == "ok"]
    front = [good[i] for i in pareto_front([(r["time_s"], r["max_error"]) for r in good])]
    rfront = [good[i] for i in pareto_front([(r["time_s"], r["robust_error"]) for r in good])]
    for r in rows:
        r["pareto"] = any(r is f for f in front)
        r["pareto_robust"] = any(r is f for f in rfront)
    return good, front, rfront


def _cheapest_below(points: list, err_key: str, tol: float):
    cands = [f for f in points if f[err_key] < tol]
    return min(cands, key=lambda f: f["time_s"]) if cands else None


def _describe(c: dict, tol: float, ref_unc: float) -> dict:
    d = {"config": c["key"], "order": c["order"], "mesh": c["mesh"], "mesh_cells": c["mesh_cells"],
         "steps": c["steps"], "field_steps": c["field_steps"], "linear_solver": c["linear_solver"],
         "integrator": c["integrator"], "max_error": c["max_error"], "error_bound": c.get("error_bound"),
         "robust_error": c["robust_error"], "time_s": c["time_s"], "wall_s": c["wall_s"], "dofs": c["dofs"]}
    d["verifiable"] = tol > ref_unc
    if tol <= ref_unc:
        d["note"] = f"target below the reference's own mesh uncertainty ({ref_unc:.2%}): not verifiable"
    return d


def pick_presets(front: list, rfront: list, ref_unc: float) -> dict:
    """Per preset target: the cheapest robust-front point below it (and the plain front's pick beside it)."""
    presets = {}
    for name, tol in PRESET_TARGETS.items():
        naive, robust = _cheapest_below(front, "max_error", tol), _cheapest_below(rfront, "robust_error", tol)
        presets[name] = {"target_error": tol,
                         **(_describe(robust, tol, ref_unc) if robust else
                            {"config": None, "note": "no front point reaches this error"}),
                         "front_pick": _describe(naive, tol, ref_unc) if naive else None}
        if naive and robust and naive["key"] != robust["key"]:
            presets[name]["front_pick_note"] = (
                f"{naive['key']} is below {tol:.1%} on the plain front only because its mesh error and step error "
                f"have opposite signs and cancel (error bound {naive.get('error_bound', float('nan')):.2%})")
    return presets


def presets_by_time(good: list, tkey: str) -> dict:
    """The preset choice with time metric ``tkey`` (a check of the timing noise: wall vs CPU time)."""
    ofront = [good[i] for i in pareto_front([(r[tkey], r["robust_error"]) for r in good])]
    out = {}
    for name, tol in PRESET_TARGETS.items():
        c = [f for f in ofront if f["robust_error"] < tol]
        out[name] = min(c, key=lambda f: f[tkey])["key"] if c else None
    return out


def judge_shipped(shipped: dict, rows: list[dict]) -> None:
    """Add to each shipped preset its measured errors and whether it meets its target (in place)."""
    for s in shipped.values():
        r = next((x for x in rows if x["key"] == s["config"]), None)
        if r is not None and r["status"] == "ok":
            s.update(max_error=r["max_error"], error_bound=r.get("error_bound"), robust_error=r["robust_error"],
                     time_s=r["time_s"], meets_target=r["max_error"] < s["target_error"],
                     meets_target_robustly=r["robust_error"] < s["target_error"], on_front=r["pareto"],
                     on_robust_front=r["pareto_robust"])
        elif r is not None:
            s.update(status="failed", reason=r.get("reason"))


# ---------------------------------------------------------------------------------------------- driver
CASE = {"program": "paper Fig. 3: field 0 -> H0 at 313 K, cool to 293 K in field, field off",
        "h_N": 0.1, "H0": 0.1, "mae_law": "svk",
        "quantity": "tip u_y (end-face midpoint) after 'cooled' and 'field_off'",
        "error": "relative |u_y - u_y,ref| / |u_y,ref| per stage; max_error = max over the two stages",
        "error_bound": "mesh part (vs the reference mesh at the same steps) + step part (vs the step-extrapolated "
                       "value on the default mesh), max over stages: immune to cancellation of the mesh error "
                       "(too small u_y) and the step error (too large u_y); robust_error = max(max_error, error_bound)"}


def run_benchmark(design: Design, isolate: bool = True, log=print, time_metric: str = "wall") -> dict:
    """Run every sweep of ``design`` and return the JSON-ready result (see the module docstring)."""
    from ._runner import MEMORY_METHOD, machine_info

    t_start = time.perf_counter()
    info = machine_info()
    b = Bench(design, isolate, log)
    D = design.default
    tkey = "cpu_s" if time_metric == "cpu" else "wall_s"

    log(f"[1/5] steps sweep on P{D.order}/{mesh_name(D.mesh)}", flush=True)
    steps_res = {n: b.run(replace(D, steps=n), "steps") for n in design.steps}
    log(f"[2/5] P2 mesh sweep at n{D.steps}", flush=True)
    p2 = [(m, b.run(replace(D, mesh=m), "mesh-P2")) for m in design.p2_levels]
    order_info, p_used, good_steps = step_order(steps_res, D)

    log(f"[3/5] reference: finest converging P2 level at n{D.steps} and n{design.ref_factor * D.steps}", flush=True)
    ref, converged, failed = reference(b, p2, p_used)
    mesh_conv = mesh_convergence(converged, ref, failed)
    ref_unc = max(mesh_conv["finest_pair_rel_diff"].values())

    log("[4/5] P1 mesh sweep, other linear solver, variants", flush=True)
    shipped = run_variants(b, converged, bool(info.get("have_pardiso")))

    log("[5/5] errors, Pareto front, presets", flush=True)
    step_ref = step_reference(steps_res, good_steps, D, p_used)
    mesh_part, step_part = error_parts(b, converged[ref["index"]][1], ref["tip_uy"], step_ref)
    rows = config_rows(b, tkey, ref["tip_uy"], mesh_part, step_part)
    good, front, rfront = mark_fronts(rows)
    presets = pick_presets(front, rfront, ref_unc)
    judge_shipped(shipped, rows)
    okey = "cpu_s" if tkey == "wall_s" else "wall_s"
    recommended = dict(presets["default"], rule="cheapest point of the (robust) Pareto front with error < 1 %")

    info["loadavg_end"] = list(os.getloadavg())
    return {
        "benchmark": "gripper-twin bench accuracy",
        "mode": design.mode,
        "case": CASE,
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
        "presets_by_other_time_metric": {"metric": okey, **presets_by_time(good, okey)},
        "shipped_presets": shipped,
        "machine": info,
        "total_wall_s": time.perf_counter() - t_start,
    }
