"""``gripper-twin paper``: reproduce the paper's Figs. 3–9 and tabulate our numbers beside the paper's."""
from __future__ import annotations

PAPER_HELP = "reproduce the paper's Figs. 3-9 (PNG) and a table of our numbers beside the paper's"


def _f(v, fmt="{:.4g}"):
    import math

    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)


def _pct(v):
    return "—" if v is None else f"{100 * v:+.1f} %"


def add_paper_args(p) -> None:
    p.add_argument("--out", default="out/paper", help="output folder (default out/paper)")
    p.add_argument("--quick", action="store_true", help="coarse mesh, few points (a smoke test, < 1 min)")
    p.add_argument("--mesh", default=None, help="mesh level (coarse, draft, default, ...) or nx,nN,nM; "
                                                "default: 'default' ('coarse' with --quick)")
    p.add_argument("--steps", type=int, default=None, help="load steps per stage (default 10; 5 with --quick)")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default min(2, cores))")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run_paper(args) -> int:
    from pathlib import Path

    from ..paper import make_config, mesh_label, reproduce

    cfg = make_config(quick=args.quick, mesh=args.mesh, steps=args.steps, jobs=args.jobs)
    out = Path(args.out)
    print(f"gripper-twin paper: mesh {mesh_label(cfg.mesh)}, {cfg.steps} steps per stage, {cfg.jobs} worker(s)"
          f"{' (quick)' if cfg.quick else ''} -> {out}", flush=True)
    s = reproduce(cfg, out, progress=not args.no_progress)
    f7 = s["fig7"]
    for tag, label in (("in_field", "in field     "), ("field_off", "field removed")):
        m = f7[tag]
        print(f"Fig. 7 max {label}: {_f(m.get('max'), '{:.3f}')} at h_N = {_f(m.get('h_N'), '{:.4f}')}   "
              f"(paper {m['paper_max']} at {m['paper_h_N']}; {_pct(m['rel_diff_max'])})")
    for r in s["fig5"]["by_mesh"]:
        v = r.get("max_phase_strain_xx")
        print(f"Fig. 5 max e_ph,xx, mesh {r['mesh']:<8} ({r['dofs']:>6} dofs): "
              f"{'failed' if v is None else f'{100 * v:.3f} %'}   (paper 1.6 %)")
    if s["failures"]:
        print(f"{len(s['failures'])} FE run(s) failed; see paper_table.md")
    print(f"wrote {len(s.get('figures', []))} figures, paper_table.md, paper_table.json in {out} "
          f"({s['wall_s']:.1f} s, {s['fe_runs']} FE runs)")
    return 0
