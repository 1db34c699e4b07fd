"""The text report of ``bench accuracy``: the table of configurations, the reference, the presets."""
from __future__ import annotations

from .accuracy_design import PRESET_TARGETS


def _pct(v):
    return "-" if v is None else f"{v:.3%}"


def format_report(res: dict) -> str:
    """The text report of a ``run_benchmark`` result: header, table, reference, presets, timing."""
    return "\n".join(_header(res) + _table(res) + _reference(res) + _presets(res) + _footer(res))


def _header(res: dict) -> list[str]:
    L = []
    L.append(f"gripper-twin bench accuracy ({res['mode']}): {res['case']['program']}, h_N = 0.1, H0 = 0.1, SVK MAE")
    L.append("design:")
    L += [f"  - {d}" for d in res["design"]]
    L.append(f"time: {res['time_metric']}")
    L.append(f"memory: {res['memory_method']}")
    L.append(f"errors: {res['case']['error']}; bound: {res['case']['error_bound']}")
    return L


def _table(res: dict) -> list[str]:
    L = []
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
    return L


def _reference(res: dict) -> list[str]:
    L = []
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
    return L


def _presets(res: dict) -> list[str]:
    L = [""]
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
    return L


def _footer(res: dict) -> list[str]:
    L = []
    L.append(f"total benchmark time {res['total_wall_s']:.0f} s; load average start "
             f"{[round(v, 1) for v in res['machine'].get('loadavg_start', [])]}, end "
             f"{[round(v, 1) for v in res['machine'].get('loadavg_end', [])]} on {res['machine'].get('cpus')} cpus")
    return L
