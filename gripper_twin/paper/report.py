"""The study's summary (JSON-ready) and its markdown table: our numbers beside the paper's."""
from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np

from .case import case_key
from .config import PAPER, mesh_label


def _rel(ours, paper):
    if ours is None or not math.isfinite(ours):
        return None
    return (ours - paper) / paper


def summarise(cfg, plan, results: dict, maxima: dict, evaluations: dict) -> dict:
    """The JSON-ready summary of the study: each figure's numbers, ours beside the paper's, and the failures.
    ``plan``: the :class:`~.sweep.Plan` whose cases ``results`` holds (by case key)."""
    sweep, sweep_keys, fig4_key = plan.sweep, plan.sweep_keys, plan.fig4_key
    fig5_keys, fig8_keys, fig9_keys = plan.fig5_keys, plan.fig8_keys, plan.fig9_keys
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
    from ..units import PAPER_SCALES

    for row in fig8:
        row["H0_kA_m"] = PAPER_SCALES.field_to_kA_m(row["H0"])
    fig6 = {str(h): results[case_key(h, cfg.H, cfg.mesh, cfg.steps)].get("history") for h in cfg.fig6_h_N}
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


def jsonable(o):
    if isinstance(o, dict):
        return {str(k): jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return jsonable(o.tolist())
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


def _headline(s: dict) -> list[str]:
    """Title and the headline table: the Fig. 7 maxima and the Fig. 5 phase strain beside the paper's."""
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
    return L


def _reference_section(s: dict) -> list[str]:
    """Reference case (Fig. 4): the stages' tip values."""
    L = []
    rc = s["reference_case"]
    L += ["## Reference case (Fig. 4): h_N = 0.1, H̄0 = 0.1", "",
          "| stage | tip u_x/h | tip u_y/h | rotation (deg) | max e_ph,xx |", "|---|---|---|---|---|"]
    for name, st in rc["stages"].items():
        L.append(f"| {name} | {st['tip_ux']:.4f} | {st['tip_uy']:.4f} | {math.degrees(st['tip_rotation']):.2f} | "
                 f"{st['max_phase_strain_xx']:.5f} |")
    L += ["", f"Mesh `{rc['mesh']}`, {rc['dofs']} dofs, {rc['wall_s']:.2f} s; smallest MAE principal stretch "
          f"{_f(rc['min_stretch_mae'], '{:.3f}')} (St Venant–Kirchhoff limit 1/√3 = 0.577).", ""]
    return L


def _fig5_section(s: dict) -> list[str]:
    """Fig. 5: the maximum axial phase strain by mesh level."""
    L = []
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
    return L


def _fig7_section(s: dict) -> list[str]:
    """Fig. 7: the coarse h_N sweep."""
    L = []
    f7 = s["fig7"]
    L += ["", "## Fig. 7: tip deflection vs h_N (coarse sweep)", "",
          "| h_N | field on | in field (cooled) | after removal |", "|---|---|---|---|"]
    for r in f7["sweep"]:
        L.append(f"| {r['h_N']:.3f} | {_f(r['field_on'], '{:.4f}')} | {_f(r['in_field'], '{:.4f}')} | "
                 f"{_f(r['field_off'], '{:.4f}')} |")
    return L


def _fig8_section(s: dict) -> list[str]:
    """Fig. 8: tip deflection vs programming field."""
    L = []
    L += ["", "## Fig. 8: tip deflection vs programming field (h_N = 0.1)", "",
          "| H̄0 | H0 (kA/m, G = 1 MPa) | field on | in field (cooled) | after removal |", "|---|---|---|---|---|"]
    for r in s["fig8"]:
        L.append(f"| {r['H0']:.3f} | {r['H0_kA_m']:.1f} | {_f(r['field_on'], '{:.4f}')} | {_f(r['in_field'], '{:.4f}')} | "
                 f"{_f(r['field_off'], '{:.4f}')} |")
    return L


def _fig9_section(s: dict) -> list[str]:
    """Fig. 9: the displacement norm vs mesh."""
    L = []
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
    return L


def _failures_and_time(s: dict) -> list[str]:
    """The failed FE runs and the total time."""
    L = []
    c = s["config"]
    if s["failures"]:
        L += ["", "## Failed FE runs", ""]
        L += [f"- h_N = {f['h_N']:.4f}, H̄0 = {f['H']}, mesh `{f['mesh']}`: {f['error']}" for f in s["failures"]]
    L += ["", f"Total wall time {s['wall_s']:.1f} s for {s['fe_runs']} FE runs on {c['jobs']} worker(s) "
          f"(sum of the runs' own times {s['fe_wall_s_sum']:.1f} s).", ""]
    return L


def render_markdown(s: dict) -> str:
    """The markdown table of a :func:`summarise` result: headline numbers, then one section per figure."""
    sections = (_headline, _reference_section, _fig5_section, _fig7_section, _fig8_section, _fig9_section,
                _failures_and_time)
    return "\n".join(line for section in sections for line in section(s))
