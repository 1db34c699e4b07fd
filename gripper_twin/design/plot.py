"""Plot of a design query: the target against the unknown, with the chosen design marked (matplotlib, Agg)."""
from __future__ import annotations

from pathlib import Path

from .problem import TARGET_LABELS
from ..io import save_figure
from .result import DesignResult


def plot_design(result: DesignResult, path) -> Path:
    """Write a PNG: 1-D: FE points (feasible / infeasible), the surrogate curve when used, the requested value
    and the chosen design; 2-D (both unknowns): the grid's target values as a map with the chosen design."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = result.problem
    c = result.curve
    u = result.unit
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6.8, 4.4))
    label = f"{TARGET_LABELS[p.target]} ({u})"
    if c.get("kind") == "2d":
        import numpy as np

        X = np.array(c["grid_x"])
        Y = np.array(c["grid_y"])
        V = np.array([[np.nan if v is None else v for v in row] for row in c["grid_value"]], dtype=float)
        F = np.array(c["grid_feasible"])
        V = np.where(F, V, np.nan)  # infeasible cells blank (and crossed)
        m = ax.pcolormesh(X, Y, V.T, shading="nearest", cmap="viridis")
        fig.colorbar(m, ax=ax, label=label)
        any_bad = False
        for i, x in enumerate(X):
            for j, y in enumerate(Y):
                if not F[i, j]:
                    ax.plot(x, y, "x", color="r", ms=8, label="violates a constraint" if not any_bad else None)
                    any_bad = True
        pts = [q for q in c["points"] if q["value"] is not None]
        ax.plot([q["x"] for q in pts], [q["y"] for q in pts], ".", color="w", ms=4, label="FE runs")
        ax.plot(result.H_program_kA_m, result.h_N, "*", color="orange", mec="k", ms=16,
                label=f"design: {result.H_program_kA_m:.1f} kA/m, h_N = {result.h_N:.4f} → {result.value_fe:.4g} {u}")
        ax.set_yscale("log")
        from matplotlib.ticker import FormatStrFormatter, NullFormatter

        ax.set_yticks(Y)
        ax.yaxis.set_major_formatter(FormatStrFormatter("%.3g"))
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("programming field H_program (kA/m)")
        ax.set_ylabel("h_N / h")
    else:
        field_x = c.get("x_name") == "H_program_kA_m"
        if "surrogate" in c:
            s = c["surrogate"]
            ax.plot(s["x"], s["value"], "-", color="0.5", lw=1.5, label="surrogate")
        fe = sorted((q for q in c["fe"] if q["value"] is not None), key=lambda q: q["x"])
        ok = [q for q in fe if q["feasible"]]
        bad = [q for q in fe if not q["feasible"]]
        ax.plot([q["x"] for q in fe], [q["value"] for q in fe], "-", color="C0", lw=0.8, alpha=0.6)
        ax.plot([q["x"] for q in ok], [q["value"] for q in ok], "o", color="C0", ms=5, label="FE runs")
        if bad:
            ax.plot([q["x"] for q in bad], [q["value"] for q in bad], "x", color="r", ms=7,
                    label="FE runs violating a constraint")
        failed = [q for q in c["fe"] if q["value"] is None]
        for q in failed:
            ax.axvline(q["x"], color="r", ls=":", lw=1)
        if c.get("target") is not None:
            ax.axhline(c["target"], color="k", ls="--", lw=1, label=f"requested {c['target']:g} {u}")
        xc = result.H_program_kA_m if field_x else result.h_N
        ax.plot(xc, result.value_fe, "*", color="orange", mec="k", ms=16, zorder=5,
                label=f"design: {xc:.4g} {'kA/m' if field_x else ''} → {result.value_fe:.4g} {u} (FE)")
        ax.set_xlabel("programming field H_program (kA/m)" if field_x else "h_N / h (NiTi thickness fraction)")
        ax.set_ylabel(label)
        if field_x:
            ax.axvline(p.max_field_kA_m, color="0.3", ls="-.", lw=1, label=f"max field {p.max_field_kA_m:g} kA/m")
        else:
            sec = ax.secondary_xaxis("top", functions=(lambda x: x * p.thickness_mm, lambda x: x / p.thickness_mm))
            sec.set_xlabel("NiTi thickness (mm)")
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"design: {p.target} vs {p.unknown} ({result.path.split(' (')[0]}); l = {p.length_mm:g} mm, "
                 f"h = {p.thickness_mm:g} mm", fontsize=9)
    return save_figure(fig, path, dpi=120)
