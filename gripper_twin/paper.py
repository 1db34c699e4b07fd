"""Reproduce the paper's Figs. 3–9 (§3) with the FE model, and tabulate our numbers beside the paper's.

:func:`reproduce` runs every FE case the figures need (in worker processes, ``jobs`` at a time), locates
the two maxima of Fig. 7 with a bounded scalar optimisation around the best point of a coarse h_N sweep,
and writes to ``out``:

* ``fig3_loading.png`` … ``fig9_convergence.png`` (matplotlib, Agg backend);
* ``paper_table.md`` and ``paper_table.json``: our numbers, the paper's, and their relative differences.

All quantities are dimensionless as in the paper (lengths in h, stresses in G_MAE, fields in sqrt(G_MAE/μ0)).
The tip deflection is u_y at the midpoint of the end face.

The paper's only stated numbers (§3): Fig. 5 maximum axial phase strain 1.6 %; Fig. 7 maximum deflection
5.5 at h_N = 0.088 in the field H̄0 = 0.1, and 4.6 at h_N = 0.106 after the field is removed. The Fig. 5
maximum is a pointwise maximum next to the clamp (on the tension face of the NiTi layer; it moves toward
the clamped corner as the mesh is refined), so it is reported for three mesh levels and not tuned.
"""
from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from .errors import ConvergenceError, ParameterError

# the numbers the paper states in §3
PAPER = {
    "H0": 0.1,
    "fig5_max_phase_strain_xx": 0.016,
    "fig7_in_field_max": 5.5,
    "fig7_in_field_h_N": 0.088,
    "fig7_field_off_max": 4.6,
    "fig7_field_off_h_N": 0.106,
}

STAGES = ("field_on", "cooled", "field_off")


# ------------------------------------------------------------------------------------------ configuration

@dataclass(frozen=True)
class PaperConfig:
    """What to compute. ``mesh`` is a level name of :data:`gripper_twin.fe.mesh.MESH_LEVELS` or (nx, nN, nM)."""

    mesh: object = "default"
    steps: int = 10                      # load steps per stage (the paper's k is not stated)
    H: float = 0.1                       # programming field of Figs. 4–7 and 9
    h_N: float = 0.1                     # NiTi thickness of Figs. 4, 5, 8, 9
    fig6_h_N: tuple = (0.05, 0.1, 0.15, 0.2, 0.3)
    sweep_h_N: tuple = (0.02, 0.04, 0.06, 0.08, 0.1, 0.12, 0.14, 0.17, 0.2, 0.25, 0.3, 0.4)
    sweep_H: tuple = (0.0, 0.025, 0.05, 0.075, 0.1, 0.125, 0.15)
    fig5_meshes: tuple = ("default", "medium", "fine")
    fig9_meshes: tuple = ("coarse", "draft", "default", "medium", "fine", "xfine")
    xatol: float = 1e-3                  # h_N tolerance of the bounded optimisation (Fig. 7 maxima)
    jobs: int = 2
    quick: bool = False

    def __post_init__(self):
        if int(self.steps) != self.steps or not 1 <= self.steps <= 1000:
            raise ParameterError(f"steps = {self.steps!r} is outside the allowed range [1, 1000]")
        if int(self.jobs) != self.jobs or not 1 <= self.jobs <= 256:
            raise ParameterError(f"jobs = {self.jobs!r} is outside the allowed range [1, 256]")
        if not 0 < self.xatol <= 0.05:
            raise ParameterError(f"xatol = {self.xatol!r} is outside the allowed range (0, 0.05]")
        if len(self.sweep_h_N) < 3:
            raise ParameterError("sweep_h_N needs at least 3 values")


def make_config(quick: bool = False, mesh=None, steps: int | None = None, jobs: int | None = None) -> PaperConfig:
    """The default configuration, or the quick one (coarse mesh, few points: a smoke test in well under a minute).

    An explicit ``mesh`` sets the working mesh and the three Fig. 5 levels (it and the next two finer levels).
    """
    from .fe.mesh import MESH_LEVELS, MeshSpec

    if quick:
        cfg = PaperConfig(mesh="coarse", steps=5, fig6_h_N=(0.05, 0.1, 0.2, 0.3), sweep_h_N=(0.05, 0.1, 0.15, 0.2, 0.3),
                          sweep_H=(0.05, 0.1, 0.15), fig5_meshes=("coarse", "draft", "default"),
                          fig9_meshes=("coarse", "draft", "default"), xatol=5e-3, quick=True)
    else:
        cfg = PaperConfig()
    if mesh is not None:
        if isinstance(mesh, str) and "," in mesh:
            try:
                mesh = tuple(int(v) for v in mesh.split(","))
            except ValueError:
                raise ParameterError(f"mesh = {mesh!r}; expected a level name or nx,nN,nM") from None
        MeshSpec.from_level(mesh)  # validates
        levels = list(MESH_LEVELS)
        if isinstance(mesh, str):
            i = levels.index(mesh)
            fig5 = tuple(levels[i:i + 3]) if i + 3 <= len(levels) else tuple(levels[-3:])
        else:
            nx, nN, nM = mesh
            fig5 = (tuple(mesh), (nx * 3 // 2, nN + 1, nM + 2), (nx * 2, nN * 2, nM * 2))
        cfg = replace(cfg, mesh=mesh, fig5_meshes=fig5)
    if steps is not None:
        cfg = replace(cfg, steps=int(steps))
    cfg = replace(cfg, jobs=int(jobs) if jobs is not None else max(1, min(2, os.cpu_count() or 1)))
    return cfg


def mesh_label(mesh) -> str:
    return mesh if isinstance(mesh, str) else "x".join(str(int(v)) for v in mesh)


# ------------------------------------------------------------------------------------------ one FE case

def displacement_norm(cantilever, u: np.ndarray) -> float:
    """||u|| = (∫ u·u dV)^(1/2) over the (unit-width) domain, with the mass matrix of the P2 (or P1) basis."""
    from skfem import BilinearForm

    @BilinearForm
    def mass(a, b, w):
        return a * b

    M = mass.assemble(cantilever.basis)
    ux, uy = u[0::2], u[1::2]
    return float(math.sqrt(ux @ (M @ ux) + uy @ (M @ uy)))


def run_case(h_N: float, H: float, mesh, steps: int, fields: bool = False) -> dict:
    """Run the paper's program (Fig. 3) for one case; a plain, picklable summary.

    Keys: ``ok``, ``error`` (first line of the ConvergenceError), ``stages`` {name: tip and maxima},
    ``history`` (per step), mesh sizes, ``norm_u`` (final ||u||), the location of the largest phase strain,
    and with ``fields`` the nodal fields at each stage plus element values after cooling (Figs. 4, 5).
    """
    from .fe import Cantilever, Geometry, Model, SolverSettings, paper_program

    t0 = time.perf_counter()
    model = Model(geometry=Geometry(h_N=h_N), solver=SolverSettings(mesh=mesh))
    cant = Cantilever(model)
    spec = cant.mesh_spec
    out = {"h_N": float(h_N), "H": float(H), "mesh": mesh_label(mesh), "steps": int(steps), "ok": False,
           "error": None, "mesh_cells": [spec.nx, spec.nN, spec.nM], "dofs": int(cant.ndof),
           "nodes": int(cant.basis.N), "vertices": int(cant.mesh.p.shape[1]), "elements": int(cant.mesh.t.shape[1])}
    try:
        res = cant.run(paper_program(H=H, steps=steps), keep_states=fields)
    except ConvergenceError as e:
        out["error"] = str(e).splitlines()[0][:400]
        out["wall_s"] = time.perf_counter() - t0
        return out
    out["ok"] = True
    out["stages"] = {k: {"tip_ux": r.tip_ux, "tip_uy": r.tip_uy, "tip_rotation": r.tip_rotation,
                         "max_phase_strain_xx": r.max_phase_strain_xx, "max_stress_intensity": r.max_stress_intensity}
                     for k, r in res.stages.items()}
    out["history"] = [{"k": r.step, "stage": r.stage, "H": r.H, "Theta": r.Theta, "tip_ux": r.tip_ux, "tip_uy": r.tip_uy}
                      for r in res.history]
    stretches = [r.min_stretch_mae for r in res.history if r.min_stretch_mae is not None and math.isfinite(r.min_stretch_mae)]
    out["min_stretch_mae"] = min(stretches) if stretches else None
    out["min_detF"] = min(r.min_detF for r in res.history)
    out["max_phase_strain_xx"] = res.max_phase_strain_xx
    out["newton_iterations"] = res.newton_iterations
    out["cuts"] = res.cuts
    out["norm_u"] = displacement_norm(cant, res.final_state.u)
    sf = cant.stress_fields(res.final_state)  # phase strain is frozen after cooling (φ = 1 at 293 K)
    if "niti_e_xx" in sf:
        e = sf["niti_e_xx"]
        i = int(np.argmax(e))
        out["max_phase_strain_at"] = [float(v) for v in cant.g_niti.xq.reshape(-1, 2)[i]]
        out["max_phase_strain_xx_element_mean"] = float(e.mean(axis=1).max())
    if fields:
        ends = np.cumsum([s.steps for s in res.program.segments]) - 1
        stage_fields = {"initial": cant.nodal_fields(cant.initial_state())}
        for name, j in zip(res.stages, ends):
            stage_fields[name] = cant.nodal_fields(res.states[j])
        cooled = res.states[ends[1]]
        sfc = cant.stress_fields(cooled)
        ne = cant.mesh.t.shape[1]
        si = np.zeros(ne)
        exx = np.full(ne, np.nan)
        si[cant.g_niti.elements] = sfc["niti_sigma_i"].mean(axis=1)
        si[cant.g_mae.elements] = sfc["mae_sigma_i"].mean(axis=1)
        exx[cant.g_niti.elements] = sfc["niti_e_xx"].mean(axis=1)
        out["fields"] = stage_fields
        out["cooled_elements"] = {"stress_intensity": si, "phase_strain_xx": exx}
    out["wall_s"] = time.perf_counter() - t0
    return out


def _run_case_task(args) -> dict:
    return run_case(*args)


# ------------------------------------------------------------------------------------------ executors

class _SerialExecutor:
    """Runs submissions at once in the calling thread (``jobs = 1``)."""

    def submit(self, fn, *a, **kw):
        f = Future()
        try:
            f.set_result(fn(*a, **kw))
        except BaseException as e:  # noqa: BLE001 - handed to the caller through the future
            f.set_exception(e)
        return f

    def shutdown(self, wait=True, cancel_futures=False):
        pass


_ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _make_executor(jobs: int):
    if jobs <= 1:
        return _SerialExecutor()
    import multiprocessing as mp

    return ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"))


# ------------------------------------------------------------------------------------------ the study

def loading_diagram(H: float, steps: int):
    """Fig. 3: arrays (k, H̄0, Θ) at the ends of the load steps k = 0 … 3·steps, and the stage boundaries."""
    from .fe import paper_program
    from .fe.program import ramp

    prog = paper_program(H=H, steps=steps)
    k, Hs, Ts, bounds = [0], [prog.initial.H], [prog.initial.Theta], []
    state = prog.initial
    for seg in prog.segments:
        for j in range(1, seg.steps + 1):
            ld = ramp(state, seg, j / seg.steps)
            k.append(k[-1] + 1)
            Hs.append(ld.H)
            Ts.append(ld.Theta)
        state = ramp(state, seg, 1.0)
        bounds.append((seg.name, k[-1]))
    return np.array(k), np.array(Hs), np.array(Ts), bounds


def _key(h_N, H, mesh, steps):
    m = mesh if isinstance(mesh, str) else tuple(int(v) for v in mesh)
    return (round(float(h_N), 12), round(float(H), 12), m, int(steps))


def reproduce(cfg: PaperConfig, out: Path, progress: bool = True, log=print) -> dict:
    """Run the whole study, write the figures and tables into ``out``; returns the JSON-ready summary."""
    from tqdm import tqdm

    t_start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)

    # ---- phase 1: the fixed set of cases (deduplicated; the h_N sweep first, it gates phase 2)
    sweep = sorted(set(cfg.sweep_h_N) | set(cfg.fig6_h_N) | {cfg.h_N})
    cases: dict = {}

    def want(h_N, H, mesh, fields=False):
        k = _key(h_N, H, mesh, cfg.steps)
        cases[k] = cases.get(k, False) or fields
        return k

    sweep_keys = [want(h, cfg.H, cfg.mesh) for h in sweep]
    fig4_key = want(cfg.h_N, cfg.H, cfg.mesh, fields=True)
    fig9_keys = [want(cfg.h_N, cfg.H, m) for m in cfg.fig9_meshes]
    fig5_keys = [want(cfg.h_N, cfg.H, m) for m in cfg.fig5_meshes]
    fig8_keys = [want(cfg.h_N, H, cfg.mesh) for H in cfg.sweep_H]

    def cost(k):  # rough: FE work grows with the number of cells
        from .fe.mesh import MeshSpec

        s = MeshSpec.from_level(k[2])
        return s.nx * (s.nN + s.nM)

    order = sweep_keys + sorted((k for k in cases if k not in sweep_keys), key=cost, reverse=True)
    order = list(dict.fromkeys(order))
    bar = tqdm(total=len(order), desc="gripper-twin paper", unit="run", disable=not progress, file=sys.stderr,
               dynamic_ncols=True)
    bar_lock = threading.Lock()

    def tick(_f=None):
        with bar_lock:
            bar.update(1)

    saved_env = {k: os.environ.get(k) for k in _ONE_THREAD}
    if cfg.jobs > 1:  # one BLAS thread per worker process (inherited by the spawned workers)
        for k, v in _ONE_THREAD.items():
            os.environ.setdefault(k, v)
    pool = _make_executor(cfg.jobs)
    results: dict = {}
    evaluations = {"in_field": [], "field_off": []}
    try:
        futures = {}
        for k in order:
            f = pool.submit(_run_case_task, (k[0], k[1], k[2], k[3], cases[k]))
            f.add_done_callback(tick)
            futures[k] = f
        for k in sweep_keys:
            results[k] = futures[k].result()

        # ---- phase 2: the two maxima of Fig. 7 (bounded scalar optimisation around the sweep maxima)
        def objective_factory(stage, tag):
            def obj(h):
                with bar_lock:
                    bar.total += 1
                    bar.refresh()
                f = pool.submit(_run_case_task, (float(h), cfg.H, cfg.mesh, cfg.steps, False))
                f.add_done_callback(tick)
                r = f.result()
                evaluations[tag].append(r)
                if not r["ok"]:
                    return 1e6  # a failed run is never the maximum
                return -r["stages"][stage]["tip_uy"]
            return obj

        def maximise(stage, tag):
            return _maximise(sweep, [results[k] for k in sweep_keys], stage, objective_factory(stage, tag), cfg.xatol)

        if cfg.jobs > 1:
            with ThreadPoolExecutor(max_workers=2) as tp:
                fa = tp.submit(maximise, "cooled", "in_field")
                fb = tp.submit(maximise, "field_off", "field_off")
                maxima = {"in_field": fa.result(), "field_off": fb.result()}
        else:
            maxima = {"in_field": maximise("cooled", "in_field"), "field_off": maximise("field_off", "field_off")}
        for k, f in futures.items():
            results[k] = f.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        for k, v in saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        bar.close()

    fig4 = results[fig4_key]
    if not fig4["ok"]:
        raise ConvergenceError(f"the reference case h_N = {cfg.h_N}, H = {cfg.H} failed: {fig4['error']}")

    summary = _summarise(cfg, results, sweep, sweep_keys, fig4_key, fig5_keys, fig8_keys, fig9_keys, maxima, evaluations)
    summary["wall_s"] = time.perf_counter() - t_start
    summary["fe_runs"] = len(order) + sum(len(v) for v in evaluations.values())
    summary["fe_wall_s_sum"] = sum(r.get("wall_s", 0.0) for r in list(results.values()) +
                                   [r for v in evaluations.values() for r in v])

    _plot_all(cfg, out, summary, fig4, results, sweep_keys, log)
    md = render_markdown(summary)
    from .io import atomic_write_text

    atomic_write_text(out / "paper_table.md", md)
    atomic_write_text(out / "paper_table.json", json.dumps(_jsonable(summary), indent=2, allow_nan=False))
    return summary


def _maximise(hs, runs, stage, objective, xatol) -> dict:
    """Maximum of the tip deflection of ``stage`` over h_N: bracket at the sweep's best point, then Brent."""
    from scipy.optimize import minimize_scalar

    vals = np.array([r["stages"][stage]["tip_uy"] if r["ok"] else -np.inf for r in runs])
    if not np.isfinite(vals).any():
        return {"ok": False, "error": "every run of the h_N sweep failed"}
    i = int(np.argmax(vals))
    lo, hi = hs[max(i - 1, 0)], hs[min(i + 1, len(hs) - 1)]
    res = minimize_scalar(objective, bounds=(lo, hi), method="bounded", options={"xatol": xatol})
    h_best, v_best = float(res.x), float(-res.fun)
    if v_best < vals[i]:  # cannot happen for a unimodal bracket; keep the better point
        h_best, v_best = float(hs[i]), float(vals[i])
    edge = i in (0, len(hs) - 1) or min(h_best - lo, hi - h_best) < 2 * xatol
    return {"ok": bool(np.isfinite(v_best) and v_best > -1e5), "h_N": h_best, "max": v_best, "bracket": [lo, hi],
            "sweep_best": {"h_N": float(hs[i]), "tip_uy": float(vals[i])}, "evaluations": int(res.nfev),
            "xatol": xatol, "at_bracket_edge": bool(edge)}


def _rel(ours, paper):
    if ours is None or not math.isfinite(ours):
        return None
    return (ours - paper) / paper


def _summarise(cfg, results, sweep, sweep_keys, fig4_key, fig5_keys, fig8_keys, fig9_keys, maxima, evaluations):
    failures = [{k: r[k] for k in ("h_N", "H", "mesh", "error")} for r in
                list(results.values()) + [r for v in evaluations.values() for r in v] if not r["ok"]]

    def stage_uy(r, s):
        return r["stages"][s]["tip_uy"] if r["ok"] else None

    fig7 = {}
    for tag, stage in (("in_field", "cooled"), ("field_off", "field_off")):
        m = maxima[tag]
        pv, ph = PAPER[f"fig7_{tag}_max"], PAPER[f"fig7_{tag}_h_N"]
        fig7[tag] = dict(m, stage=stage, paper_max=pv, paper_h_N=ph,
                         rel_diff_max=_rel(m.get("max"), pv) if m.get("ok") else None,
                         diff_h_N=(m["h_N"] - ph) if m.get("ok") else None,
                         rel_diff_h_N=_rel(m.get("h_N"), ph) if m.get("ok") else None,
                         points=sorted([{"h_N": r["h_N"], "tip_uy": stage_uy(r, stage)} for r in evaluations[tag]],
                                       key=lambda d: d["h_N"]))
    fig7["sweep"] = [{"h_N": h, "in_field": stage_uy(results[k], "cooled"), "field_off": stage_uy(results[k], "field_off"),
                      "field_on": stage_uy(results[k], "field_on")} for h, k in zip(sweep, sweep_keys)]

    def mesh_row(k):
        r = results[k]
        row = {"mesh": r["mesh"], "cells": r["mesh_cells"], "vertices": r["vertices"], "nodes": r["nodes"],
               "dofs": r["dofs"], "ok": r["ok"], "error": r["error"], "wall_s": r.get("wall_s")}
        if r["ok"]:
            row.update(max_phase_strain_xx=r["max_phase_strain_xx"],
                       max_phase_strain_xx_element_mean=r.get("max_phase_strain_xx_element_mean"),
                       max_phase_strain_at=r.get("max_phase_strain_at"),
                       tip_uy_cooled=stage_uy(r, "cooled"), tip_uy_field_off=stage_uy(r, "field_off"),
                       norm_u=r["norm_u"], min_stretch_mae=r["min_stretch_mae"], min_detF=r["min_detF"],
                       newton_iterations=r["newton_iterations"], cuts=r["cuts"])
        return row

    fig5_rows = [mesh_row(k) for k in fig5_keys]
    for row in fig5_rows:
        row["rel_diff_vs_paper"] = _rel(row.get("max_phase_strain_xx"), PAPER["fig5_max_phase_strain_xx"])
    fig9_rows = sorted((mesh_row(k) for k in fig9_keys), key=lambda d: d["nodes"])
    ok9 = [r for r in fig9_rows if r["ok"]]
    for a, b in zip(ok9, ok9[1:]):
        b["rel_change_norm"] = (b["norm_u"] - a["norm_u"]) / a["norm_u"]
    r4 = results[fig4_key]
    fig8 = [{"H0": results[k]["H"], "in_field": stage_uy(results[k], "cooled"),
             "field_off": stage_uy(results[k], "field_off"), "field_on": stage_uy(results[k], "field_on"),
             "error": results[k]["error"]} for k in fig8_keys]
    from .units import PAPER_SCALES

    for row in fig8:
        row["H0_kA_m"] = PAPER_SCALES.field_to_kA_m(row["H0"])
    fig6 = {str(h): results[_key(h, cfg.H, cfg.mesh, cfg.steps)].get("history") for h in cfg.fig6_h_N}
    cfg_d = asdict(cfg)
    cfg_d["mesh"] = mesh_label(cfg.mesh)
    cfg_d["fig5_meshes"] = [mesh_label(m) for m in cfg.fig5_meshes]
    cfg_d["fig9_meshes"] = [mesh_label(m) for m in cfg.fig9_meshes]
    return {
        "units": "dimensionless (h = 1, G_MAE = 1, H in sqrt(G_MAE/mu0)); tip = end-face midpoint",
        "config": cfg_d,
        "model": "P2 triangles, St Venant-Kirchhoff MAE, linearised magnetic couple (the paper's), "
                 "c0 = 0.283e-3 / G_MAE",
        "paper": PAPER,
        "reference_case": {"h_N": cfg.h_N, "H0": cfg.H, "mesh": r4["mesh"], "dofs": r4["dofs"], "wall_s": r4["wall_s"],
                           "stages": r4["stages"], "max_phase_strain_xx": r4["max_phase_strain_xx"],
                           "max_phase_strain_at": r4.get("max_phase_strain_at"), "norm_u": r4["norm_u"],
                           "min_stretch_mae": r4["min_stretch_mae"]},
        "fig5": {"paper_max_phase_strain_xx": PAPER["fig5_max_phase_strain_xx"], "by_mesh": fig5_rows},
        "fig6": fig6,
        "fig7": fig7,
        "fig8": fig8,
        "fig9": fig9_rows,
        "failures": failures,
    }


def _jsonable(o):
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


# ------------------------------------------------------------------------------------------ tables

def _f(v, fmt="{:.4g}"):
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)


def _pct(v):
    return "—" if v is None else f"{100 * v:+.1f} %"


def render_markdown(s: dict) -> str:
    c = s["config"]
    L = ["# The paper's §3 numbers beside ours", "",
         f"Model: {s['model']}. Working mesh `{c['mesh']}`, {c['steps']} load steps per stage, "
         f"H̄0 = {c['H']}, h_N = {c['h_N']} for Figs. 4, 5, 8, 9. {s['units']}.", "",
         "## Headline numbers", "",
         "| quantity | ours | paper | difference |", "|---|---|---|---|"]
    f7 = s["fig7"]
    for tag, label in (("in_field", "in field (after cooling)"), ("field_off", "after field removal")):
        m = f7[tag]
        L.append(f"| Fig. 7 max deflection u_y/h, {label} | {_f(m.get('max'), '{:.3f}')} | {m['paper_max']} | "
                 f"{_pct(m['rel_diff_max'])} |")
        L.append(f"| Fig. 7 h_N at that maximum | {_f(m.get('h_N'), '{:.4f}')} | {m['paper_h_N']} | "
                 f"{_f(m['diff_h_N'], '{:+.4f}')} ({_pct(m['rel_diff_h_N'])}) |")
    for row in s["fig5"]["by_mesh"]:
        L.append(f"| Fig. 5 max phase strain e_ph,xx, mesh `{row['mesh']}` ({row['dofs']} dofs) | "
                 f"{_f(row.get('max_phase_strain_xx') and 100 * row['max_phase_strain_xx'], '{:.2f} %')} | 1.6 % | "
                 f"{_pct(row['rel_diff_vs_paper'])} |")
    L += ["", "Fig. 7 maxima: bounded Brent search (scipy `minimize_scalar`, "
          f"xatol = {c['xatol']}) in the bracket around the best point of the coarse h_N sweep "
          f"({f7['in_field'].get('evaluations', '—')} + {f7['field_off'].get('evaluations', '—')} FE runs). "
          "The location is that of our discrete model's maximum; the curves are flat there.", ""]

    rc = s["reference_case"]
    L += ["## Reference case (Fig. 4): h_N = 0.1, H̄0 = 0.1", "",
          "| stage | tip u_x/h | tip u_y/h | rotation (deg) | max e_ph,xx |", "|---|---|---|---|---|"]
    for name, st in rc["stages"].items():
        L.append(f"| {name} | {st['tip_ux']:.4f} | {st['tip_uy']:.4f} | {math.degrees(st['tip_rotation']):.2f} | "
                 f"{st['max_phase_strain_xx']:.5f} |")
    L += ["", f"Mesh `{rc['mesh']}`, {rc['dofs']} dofs, {rc['wall_s']:.2f} s; smallest MAE principal stretch "
          f"{_f(rc['min_stretch_mae'], '{:.3f}')} (St Venant–Kirchhoff limit 1/√3 = 0.577).", ""]

    L += ["## Fig. 5: maximum axial phase strain by mesh level", "",
          "A pointwise maximum at a quadrature point next to the clamp, on the bottom (tension) face of the NiTi "
          "layer; it moves toward the clamped corner as the mesh is refined (column 'at'), so it depends on the "
          "mesh. It is not tuned to the paper's 1.6 %.", "",
          "| mesh | cells (nx, nN, nM) | dofs | max e_ph,xx (quad. point) | element mean max | at (x, y) | "
          "tip u_y cooled | tip u_y field off | min MAE stretch |", "|---|---|---|---|---|---|---|---|---|"]
    for r in s["fig5"]["by_mesh"]:
        if r["ok"]:
            at = r.get("max_phase_strain_at")
            L.append(f"| {r['mesh']} | {tuple(r['cells'])} | {r['dofs']} | {100 * r['max_phase_strain_xx']:.3f} % | "
                     f"{_f(r.get('max_phase_strain_xx_element_mean') and 100 * r['max_phase_strain_xx_element_mean'], '{:.3f} %')} | "
                     f"({at[0]:.4f}, {at[1]:.4f}) | {r['tip_uy_cooled']:.4f} | {r['tip_uy_field_off']:.4f} | "
                     f"{_f(r['min_stretch_mae'], '{:.3f}')} |")
        else:
            L.append(f"| {r['mesh']} | {tuple(r['cells'])} | {r['dofs']} | failed: {r['error']} | | | | | |")

    L += ["", "## Fig. 7: tip deflection vs h_N (coarse sweep)", "",
          "| h_N | field on | in field (cooled) | after removal |", "|---|---|---|---|"]
    for r in f7["sweep"]:
        L.append(f"| {r['h_N']:.3f} | {_f(r['field_on'], '{:.4f}')} | {_f(r['in_field'], '{:.4f}')} | "
                 f"{_f(r['field_off'], '{:.4f}')} |")

    L += ["", "## Fig. 8: tip deflection vs programming field (h_N = 0.1)", "",
          "| H̄0 | H0 (kA/m, G = 1 MPa) | field on | in field (cooled) | after removal |", "|---|---|---|---|---|"]
    for r in s["fig8"]:
        L.append(f"| {r['H0']:.3f} | {r['H0_kA_m']:.1f} | {_f(r['field_on'], '{:.4f}')} | {_f(r['in_field'], '{:.4f}')} | "
                 f"{_f(r['field_off'], '{:.4f}')} |")

    L += ["", "## Fig. 9: ‖u‖ = (∫ u·u dV)^½ at the end (field off) vs mesh", "",
          "| mesh | vertices | P2 nodes | ‖u‖ | change vs previous | tip u_y field off | Newton its / step cuts | "
          "wall (s) |", "|---|---|---|---|---|---|---|---|"]
    for r in s["fig9"]:
        if r["ok"]:
            L.append(f"| {r['mesh']} | {r['vertices']} | {r['nodes']} | {r['norm_u']:.5f} | "
                     f"{_pct(r.get('rel_change_norm')) if 'rel_change_norm' in r else '—'} | {r['tip_uy_field_off']:.4f} | "
                     f"{r['newton_iterations']} / {r['cuts']} | {r['wall_s']:.1f} |")
        else:
            L.append(f"| {r['mesh']} | {r['vertices']} | {r['nodes']} | failed: {r['error']} | | | | |")

    if s["failures"]:
        L += ["", "## Failed FE runs", ""]
        L += [f"- h_N = {f['h_N']:.4f}, H̄0 = {f['H']}, mesh `{f['mesh']}`: {f['error']}" for f in s["failures"]]
    L += ["", f"Total wall time {s['wall_s']:.1f} s for {s['fe_runs']} FE runs on {c['jobs']} worker(s) "
          f"(sum of the runs' own times {s['fe_wall_s_sum']:.1f} s).", ""]
    return "\n".join(L)


# ------------------------------------------------------------------------------------------ figures

def _plot_all(cfg, out: Path, s: dict, fig4: dict, results: dict, sweep_keys, log):
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
    from matplotlib.tri import Triangulation

    written = []

    def save(fig, name):
        fig.tight_layout()
        fig.savefig(out / name, dpi=130)
        plt.close(fig)
        written.append(name)

    # Fig. 3: loading diagram
    k, Hs, Ts, bounds = loading_diagram(cfg.H, cfg.steps)
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.plot(k, Hs, "b-o", ms=3, label="field H̄0")
    ax.set_xlabel("step k")
    ax.set_ylabel("H̄0", color="b")
    ax2 = ax.twinx()
    ax2.plot(k, Ts, "r-s", ms=3, label="temperature Θ")
    ax2.set_ylabel("Θ (K)", color="r")
    for _, kb in bounds[:-1]:
        ax.axvline(kb, color="0.7", lw=0.8, ls="--")
    ax.set_title(f"Fig. 3: loading diagram ({cfg.steps} steps per stage)")
    save(fig, "fig3_loading.png")

    # Fig. 4: the four configurations, coloured by u_y/h
    stages = [("initial", "1"), ("field_on", "2"), ("cooled", "3"), ("field_off", "4")]
    F = fig4["fields"]
    vmax = max(float(np.abs(F[n].displacement[:, 1]).max()) for n, _ in stages) or 1.0
    fig, ax = plt.subplots(figsize=(8.0, 5.0))
    pc = None
    for name, lab in stages:
        nf = F[name]
        xy = nf.points + nf.displacement
        tri = Triangulation(xy[:, 0], xy[:, 1], nf.triangles)
        pc = ax.tripcolor(tri, nf.displacement[:, 1], shading="gouraud", cmap="viridis", vmin=0.0, vmax=vmax)
        j = int(np.argmax(nf.points[:, 0] + 1e-6 * nf.points[:, 1]))
        ax.annotate(lab, xy[j], xytext=(6, 0), textcoords="offset points", fontsize=12, weight="bold")
    fig.colorbar(pc, ax=ax, label="ū_y = u_y / h")
    ax.set_aspect("equal")
    ax.set_xlabel("x / h")
    ax.set_ylabel("y / h")
    ax.set_title(f"Fig. 4: configurations, h_N = {cfg.h_N}, H̄0 = {cfg.H} (1 initial, 2 field on, 3 cooled, 4 field off)",
                 fontsize=9)
    save(fig, "fig4_configurations.png")

    # Fig. 5: stress intensity (a) and axial phase strain (b) after cooling, left part of the sample
    nf = F["cooled"]
    el = fig4["cooled_elements"]
    xlim = 3.0
    tri_ref = nf.triangles
    left = nf.points[tri_ref].mean(axis=1)[:, 0] <= xlim
    xy = nf.points + nf.displacement
    fig, (a, b) = plt.subplots(2, 1, figsize=(8.0, 7.0))
    tri = Triangulation(xy[:, 0], xy[:, 1], tri_ref[left])
    si = el["stress_intensity"][left]
    pos = si[si > 0]
    norm = LogNorm(vmin=max(pos.min(), pos.max() * 1e-4), vmax=pos.max()) if pos.size else None
    pa = a.tripcolor(tri, facecolors=np.maximum(si, pos.min() if pos.size else 1.0), cmap="inferno", norm=norm)
    fig.colorbar(pa, ax=a, label="σ_i / G_MAE, element mean (log scale)")
    used = xy[np.unique(tri_ref[left])]
    pad = 0.05
    a.set_xlim(used[:, 0].min() - pad, used[:, 0].max() + pad)
    a.set_ylim(used[:, 1].min() - pad, used[:, 1].max() + pad)
    a.set_aspect("equal")
    a.set_title(f"Fig. 5a: stress intensity after cooling, x/h ≤ {xlim:g} (deformed)")
    a.set_xlabel("x / h")
    a.set_ylabel("y / h")
    niti = left & nf.is_niti
    tri_n = Triangulation(nf.points[:, 0], nf.points[:, 1], tri_ref[niti])
    exx = 100 * el["phase_strain_xx"][niti]
    pb = b.tripcolor(tri_n, facecolors=exx, cmap="RdBu_r", vmin=-np.abs(exx).max(), vmax=np.abs(exx).max())
    fig.colorbar(pb, ax=b, label="e_ph,xx (%), element mean")
    rc = s["reference_case"]
    at = rc.get("max_phase_strain_at")
    if at:
        b.plot(*at, "k*", ms=10)
        b.annotate(f"max {100 * rc['max_phase_strain_xx']:.2f} % (quadrature point; paper 1.6 %)", at,
                   xytext=(20, 10), textcoords="offset points", fontsize=8)
    b.set_xlim(0, xlim)
    b.set_ylim(0, cfg.h_N)
    b.set_xlabel("x / h (reference)")
    b.set_ylabel("y / h")
    b.set_title("Fig. 5b: axial phase strain in the NiTi layer (reference configuration, y stretched)")
    save(fig, "fig5_stress_phase_strain.png")

    # Fig. 6: tip u_y vs step k for several h_N
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for h in cfg.fig6_h_N:
        hist = s["fig6"][str(h)]
        if hist:
            ax.plot([0] + [r["k"] for r in hist], [0.0] + [r["tip_uy"] for r in hist], "-o", ms=2.5, label=f"h_N = {h:g}")
    for _, kb in bounds[:-1]:
        ax.axvline(kb, color="0.7", lw=0.8, ls="--")
    ax.set_xlabel("step k")
    ax.set_ylabel("ū_y^end")
    ax.legend()
    ax.set_title("Fig. 6: tip deflection vs step")
    save(fig, "fig6_tip_vs_step.png")

    # Fig. 7: deflection in field and after removal vs h_N
    f7 = s["fig7"]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for tag, col, lab in (("in_field", "b", "in field (cooled)"), ("field_off", "r", "after field removal")):
        pts = [(r["h_N"], r[tag]) for r in f7["sweep"] if r[tag] is not None]
        pts += [(p["h_N"], p["tip_uy"]) for p in f7[tag]["points"] if p["tip_uy"] is not None]
        pts.sort()
        if pts:
            ax.plot(*zip(*pts), col + "-", lw=1.2, label=lab)
            sw = [(r["h_N"], r[tag]) for r in f7["sweep"] if r[tag] is not None]
            ax.plot(*zip(*sw), col + "o", ms=4)
        m = f7[tag]
        if m.get("ok"):
            ax.plot(m["h_N"], m["max"], col + "*", ms=13, label=f"max {m['max']:.2f} at h_N = {m['h_N']:.3f}")
        ax.plot(m["paper_h_N"], m["paper_max"], "o", mfc="none", mec=col, ms=10,
                label=f"paper: {m['paper_max']} at {m['paper_h_N']}")
    ax.set_xlabel("h̄_N = h_N / h")
    ax.set_ylabel("ū_y^end")
    ax.legend(fontsize=8)
    ax.set_title(f"Fig. 7: tip deflection vs NiTi thickness (H̄0 = {cfg.H})")
    save(fig, "fig7_deflection_vs_hN.png")

    # Fig. 8: deflection vs programming field
    from .units import PAPER_SCALES

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    rows = [r for r in s["fig8"] if r["in_field"] is not None]
    if rows:
        ax.plot([r["H0"] for r in rows], [r["in_field"] for r in rows], "b-o", ms=4, label="in field (cooled)")
        ax.plot([r["H0"] for r in rows], [r["field_off"] for r in rows], "r-o", ms=4, label="after field removal")
    ax.set_xlabel("H̄0")
    ax.set_ylabel("ū_y^end")
    sec = ax.secondary_xaxis("top", functions=(PAPER_SCALES.field_to_kA_m, PAPER_SCALES.field_from_kA_m))
    sec.set_xlabel("H0 (kA/m) for G_MAE = 1 MPa")
    ax.legend()
    ax.set_title(f"Fig. 8: tip deflection vs field (h_N = {cfg.h_N})")
    save(fig, "fig8_deflection_vs_H.png")

    # Fig. 9: convergence of ||u||
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ok = [r for r in s["fig9"] if r["ok"]]
    if ok:
        ax.semilogx([r["nodes"] for r in ok], [r["norm_u"] for r in ok], "k-o")
        for r in ok:
            ax.annotate(r["mesh"], (r["nodes"], r["norm_u"]), xytext=(4, -10), textcoords="offset points", fontsize=7)
    for r in s["fig9"]:
        if not r["ok"]:
            ax.axvline(r["nodes"], color="r", ls=":", lw=1)
            ax.annotate(f"{r['mesh']}: failed", (r["nodes"], ax.get_ylim()[0]), rotation=90, fontsize=7, color="r")
    ax.set_xlabel("number of mesh nodes (P2)")
    ax.set_ylabel("‖ū‖ = (∫ ū·ū dV̄)^½")
    ax.set_title("Fig. 9: displacement norm at the end (field off) vs mesh")
    save(fig, "fig9_convergence.png")
    s["figures"] = written
    return written
