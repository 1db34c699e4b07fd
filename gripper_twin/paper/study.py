"""The whole reproduction: run the planned cases (:mod:`.sweep`), summarise them (:mod:`.report`), draw the
figures (:mod:`.plots`) and write the tables."""
from __future__ import annotations

import json
import time
from pathlib import Path

from ..errors import ConvergenceError
from .config import PaperConfig
from .plots import plot_all
from .report import jsonable, render_markdown, summarise
from .sweep import plan_study, run_plan


def reproduce(cfg: PaperConfig, out: Path, progress: bool = True, log=print) -> dict:
    """Run the whole study, write the figures and tables into ``out``; returns the JSON-ready summary."""
    from ..io import atomic_write_text

    t_start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plan = plan_study(cfg)
    results, maxima, evaluations = run_plan(cfg, plan, progress)
    fig4 = results[plan.fig4_key]
    if not fig4["ok"]:
        raise ConvergenceError(f"the reference case h_N = {cfg.h_N}, H = {cfg.H} failed: {fig4['error']}")

    summary = summarise(cfg, plan, results, maxima, evaluations)
    summary["wall_s"] = time.perf_counter() - t_start
    summary["fe_runs"] = len(plan.cases) + sum(len(v) for v in evaluations.values())
    summary["fe_wall_s_sum"] = sum(r.get("wall_s", 0.0) for r in list(results.values()) +
                                   [r for v in evaluations.values() for r in v])
    summary["figures"] = plot_all(cfg, out, summary, fig4)
    atomic_write_text(out / "paper_table.md", render_markdown(summary))
    atomic_write_text(out / "paper_table.json", json.dumps(jsonable(summary), indent=2, allow_nan=False))
    return summary
