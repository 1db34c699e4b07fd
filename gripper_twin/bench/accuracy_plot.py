"""The figure of ``bench accuracy``: error vs time (log-log) with both Pareto fronts and the presets."""
from __future__ import annotations

from ..io import save_figure
from .accuracy_design import PRESET_TARGETS


def plot(res: dict, path) -> None:
    """Write the error-vs-time figure of a ``run_benchmark`` result to ``path`` (PNG)."""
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
