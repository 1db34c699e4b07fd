"""The paper's Figs. 3–9 from the study's summary, one function per figure (each returns a matplotlib Figure;
:func:`plot_all` writes them as PNG)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .case import loading_diagram
from .config import PaperConfig


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _stage_lines(ax, bounds) -> None:
    for _, kb in bounds[:-1]:
        ax.axvline(kb, color="0.7", lw=0.8, ls="--")


def fig3_loading(cfg: PaperConfig, s: dict, fig4: dict):
    """Fig. 3: the loading diagram, field and temperature vs load step."""
    k, Hs, Ts, bounds = loading_diagram(cfg.H, cfg.steps)
    fig, ax = _plt().subplots(figsize=(6.4, 3.8))
    ax.plot(k, Hs, "b-o", ms=3, label="field H̄0")
    ax.set_xlabel("step k")
    ax.set_ylabel("H̄0", color="b")
    ax2 = ax.twinx()
    ax2.plot(k, Ts, "r-s", ms=3, label="temperature Θ")
    ax2.set_ylabel("Θ (K)", color="r")
    _stage_lines(ax, bounds)
    ax.set_title(f"Fig. 3: loading diagram ({cfg.steps} steps per stage)")
    return fig


def fig4_configurations(cfg: PaperConfig, s: dict, fig4: dict):
    """Fig. 4: the four configurations (initial, field on, cooled, field off), coloured by u_y/h."""
    from matplotlib.tri import Triangulation

    stages = [("initial", "1"), ("field_on", "2"), ("cooled", "3"), ("field_off", "4")]
    F = fig4["fields"]
    vmax = max(float(np.abs(F[n].displacement[:, 1]).max()) for n, _ in stages) or 1.0
    fig, ax = _plt().subplots(figsize=(8.0, 5.0))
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
    return fig


def fig5_stress_phase_strain(cfg: PaperConfig, s: dict, fig4: dict, xlim: float = 3.0):
    """Fig. 5: stress intensity (a, deformed) and axial phase strain (b, NiTi, reference configuration) after
    cooling, on the left part x/h ≤ ``xlim`` of the sample."""
    from matplotlib.colors import LogNorm
    from matplotlib.tri import Triangulation

    nf = fig4["fields"]["cooled"]
    el = fig4["cooled_elements"]
    tri_ref = nf.triangles
    left = nf.points[tri_ref].mean(axis=1)[:, 0] <= xlim
    xy = nf.points + nf.displacement
    fig, (a, b) = _plt().subplots(2, 1, figsize=(8.0, 7.0))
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
    return fig


def fig6_tip_vs_step(cfg: PaperConfig, s: dict, fig4: dict):
    """Fig. 6: tip deflection vs load step for several h_N."""
    fig, ax = _plt().subplots(figsize=(6.4, 4.2))
    for h in cfg.fig6_h_N:
        hist = s["fig6"][str(h)]
        if hist:
            ax.plot([0] + [r["k"] for r in hist], [0.0] + [r["tip_uy"] for r in hist], "-o", ms=2.5, label=f"h_N = {h:g}")
    _stage_lines(ax, loading_diagram(cfg.H, cfg.steps)[3])
    ax.set_xlabel("step k")
    ax.set_ylabel("ū_y^end")
    ax.legend()
    ax.set_title("Fig. 6: tip deflection vs step")
    return fig


def fig7_deflection_vs_hN(cfg: PaperConfig, s: dict, fig4: dict):
    """Fig. 7: deflection in field and after its removal vs NiTi thickness, our maxima and the paper's."""
    f7 = s["fig7"]
    fig, ax = _plt().subplots(figsize=(6.4, 4.2))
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
    return fig


def fig8_deflection_vs_H(cfg: PaperConfig, s: dict, fig4: dict):
    """Fig. 8: deflection vs programming field (dimensionless, and kA/m for G_MAE = 1 MPa)."""
    from ..units import PAPER_SCALES

    fig, ax = _plt().subplots(figsize=(6.4, 4.2))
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
    return fig


def fig9_convergence(cfg: PaperConfig, s: dict, fig4: dict):
    """Fig. 9: the displacement norm at the end (field off) vs the number of mesh nodes."""
    fig, ax = _plt().subplots(figsize=(6.4, 4.2))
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
    return fig


#: file name -> the function that draws it
FIGURES = {"fig3_loading.png": fig3_loading, "fig4_configurations.png": fig4_configurations,
           "fig5_stress_phase_strain.png": fig5_stress_phase_strain, "fig6_tip_vs_step.png": fig6_tip_vs_step,
           "fig7_deflection_vs_hN.png": fig7_deflection_vs_hN, "fig8_deflection_vs_H.png": fig8_deflection_vs_H,
           "fig9_convergence.png": fig9_convergence}


def plot_all(cfg: PaperConfig, out: Path, s: dict, fig4: dict) -> list[str]:
    """Write every figure of :data:`FIGURES` into ``out``; returns the file names written."""
    from ..io import save_figure

    for name, draw in FIGURES.items():
        save_figure(draw(cfg, s, fig4), Path(out) / name, dpi=130)
    return list(FIGURES)
