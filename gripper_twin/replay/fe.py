"""FE loading history → rerun log calls (the only module that turns FE records into a recording).

Input: a :class:`~gripper_twin.fe.results.ProgramResult` run with ``keep_states=True`` (the states are turned
into :class:`~gripper_twin.fe.results.NodalFields` with ``Cantilever.nodal_fields``), or a list of
``(StepRecord, NodalFields)`` pairs, one per load step. What is logged (entity paths in :mod:`.blueprint`):

* on the ``step`` timeline (the global load-step number ``StepRecord.step``, 1 … N): the deformed mesh
  (``fe/mesh``, Mesh3D in the plane z = 0, vertex colours from the chosen field), the deformed outline and
  NiTi/MAE interface (``fe/outline``), the tip trajectory so far (``fe/tip/path``, a line strip from the
  undeformed tip) and the tip (``fe/tip/point``), and a text panel of the step (``info/step``);
* scalar series on the same timeline: field H (``plots/load/field``), temperature Θ in K
  (``plots/load/theta``), tip u_x, u_y in h (``plots/tip/ux``, ``plots/tip/uy``), tip rotation in degrees,
  and the maxima of stress intensity and axial phase strain over the quadrature points;
* static: the undeformed outline (``fe/undeformed``), a colour bar with its range written on it
  (``fe/colorbar``) and a text panel stating field, units, colormap and range (``info/colour_scale``).

The colour scale is fixed over the whole history (min and max over all steps, or ``color_range``) so that
colours compare between steps. Lengths are in h, stresses in G_MAE, H in sqrt(G_MAE/mu0) (the FE units).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from . import blueprint as bp

FIELDS = {
    "u_y": ("u_y", "transverse displacement", "h"),
    "stress_intensity": ("σ_i", "stress intensity (element means averaged to vertices)", "G_MAE"),
    "phase_strain_xx": ("ε_ph,xx", "axial phase strain (NiTi; 0 in the MAE)", "1"),
}
ALIASES = {"uy": "u_y", "u_y": "u_y", "stress": "stress_intensity", "sigma_i": "stress_intensity",
           "stress_intensity": "stress_intensity", "phase_strain": "phase_strain_xx", "e_xx": "phase_strain_xx",
           "e_ph_xx": "phase_strain_xx", "phase_strain_xx": "phase_strain_xx"}
Z_LINES = 0.01  # lines are drawn just in front of the mesh (towards the eye at +z)


def field_name(color_by: str) -> str:
    try:
        return ALIASES[color_by]
    except KeyError:
        raise ParameterError(f"color_by = {color_by!r}; choose one of {', '.join(FIELDS)}") from None


def field_values(nf, color_by: str) -> np.ndarray:
    """Per-vertex values of the field ``color_by`` in ``nf`` (a NodalFields)."""
    name = field_name(color_by)
    if name == "u_y":
        return np.asarray(nf.displacement[:, 1], dtype=float)
    return np.asarray(getattr(nf, name), dtype=float)


def frames_from_result(result, cantilever=None):
    """``[(StepRecord, NodalFields)]`` for every load step of ``result`` (needs ``keep_states=True``).

    ``cantilever`` is the :class:`~gripper_twin.fe.solver.Cantilever` that ran it; if omitted one is rebuilt
    from ``result.model`` (the mesh is deterministic). Without states only the final step is returned (with
    ``result.fields``).
    """
    if not result.history:
        raise ParameterError("the program result has no load steps to replay")
    if not result.states:
        return [(result.history[-1], result.fields)]
    if len(result.states) != len(result.history):
        raise ParameterError(f"result has {len(result.states)} states for {len(result.history)} load steps")
    if cantilever is None:
        from ..fe import Cantilever

        cantilever = Cantilever(result.model)
    return [(rec, cantilever.nodal_fields(st)) for rec, st in zip(result.history, result.states)]


@dataclass
class ColourScale:
    field: str
    lo: float
    hi: float
    colormap: str = "viridis"

    def rgb(self, values: np.ndarray) -> np.ndarray:
        import matplotlib

        t = np.clip((np.asarray(values, float) - self.lo) / (self.hi - self.lo), 0.0, 1.0)
        t = np.where(np.isfinite(t), t, 0.0)
        return (matplotlib.colormaps[self.colormap](t)[:, :3] * 255.0 + 0.5).astype(np.uint8)

    def clean(self, v: float) -> float:
        """``v`` with round-off around zero removed (|v| < 1e-6 of the range → 0)."""
        return 0.0 if abs(v) < 1e-6 * (self.hi - self.lo) else float(v)

    def describe(self) -> str:
        sym, what, unit = FIELDS[self.field]
        u = "" if unit == "1" else f" {unit}"
        return (f"### Colour: {sym} — {what}\n\n"
                f"Colormap **{self.colormap}**, fixed over all load steps: "
                f"dark = **{self.clean(self.lo):.4g}{u}** → bright = **{self.clean(self.hi):.4g}{u}** "
                f"(clipped outside).\n\n"
                f"Units: lengths in h (finger thickness), stresses in G_MAE, field H in sqrt(G_MAE/μ0), "
                f"temperature in K.")


def _scale(frames, name, color_range, colormap) -> ColourScale:
    if color_range is not None:
        lo, hi = (float(v) for v in color_range)
    else:
        vals = np.concatenate([field_values(nf, name) for _, nf in frames])
        vals = vals[np.isfinite(vals)]
        lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (0.0, 1.0)
    if not hi > lo:
        pad = max(abs(lo), 1.0) * 1e-6
        lo, hi = lo - pad, hi + pad
    return ColourScale(name, lo, hi, colormap)


def _edges(triangles: np.ndarray, is_niti: np.ndarray):
    """(boundary edges, NiTi/MAE interface edges) as (m, 2) vertex-index arrays."""
    e = np.sort(np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]]), axis=1)
    niti_owner = np.tile(np.asarray(is_niti, dtype=float), 3)
    uniq, inv, counts = np.unique(e, axis=0, return_inverse=True, return_counts=True)
    n_niti = np.bincount(inv.ravel(), weights=niti_owner, minlength=len(uniq))
    return uniq[counts == 1], uniq[(counts == 2) & (n_niti == 1)]


def _segments(xy: np.ndarray, edges: np.ndarray, z: float) -> np.ndarray:
    seg = np.zeros((len(edges), 2, 3))
    seg[:, :, :2] = xy[edges]
    seg[:, :, 2] = z
    return seg


def _xyz(xy: np.ndarray, z: float = 0.0) -> np.ndarray:
    return np.column_stack([xy, np.full(len(xy), z)])


def record_program(source, target, color_by: str = "u_y", *, cantilever=None, color_range=None,
                   colormap: str = "viridis", app_id: str = "gripper_twin_fe"):
    """Record an FE loading history to ``target``: an .rrd path (written atomically; returns the path) or an
    ``rr.RecordingStream`` the caller configured (e.g. ``rr.script_setup``; flushed, left open; returns None).

    ``source``: a ProgramResult (run with ``keep_states=True``; see :func:`frames_from_result`) or a list of
    ``(StepRecord, NodalFields)``. ``color_by``: ``"u_y"``, ``"stress_intensity"`` or ``"phase_strain_xx"``.
    ``color_range``: (lo, hi) of the colour scale (default: min and max over all steps).
    """
    from .recording import open_recording

    name = field_name(color_by)
    if isinstance(source, (list, tuple)):
        frames = list(source)
        history = [rec for rec, _ in frames]
        title = "FE loading history"
    else:
        frames = frames_from_result(source, cantilever)
        history = list(source.history)
        title = _title(source)
    if not frames:
        raise ParameterError("nothing to record: no load steps")
    nf0 = frames[0][1]
    P = np.asarray(nf0.points, float)
    T = np.asarray(nf0.triangles, dtype=np.uint32)
    L = float(P[:, 0].max())
    y_mid = 0.5 * float(P[:, 1].min() + P[:, 1].max())
    thick = float(P[:, 1].max() - P[:, 1].min())
    scale = _scale(frames, name, color_range, colormap)
    boundary, interface = _edges(np.asarray(nf0.triangles), nf0.is_niti)
    outline_edges = np.concatenate([boundary, interface])

    # extent of everything drawn, for the colour bar position and the eye
    allxy = np.concatenate([P] + [P + nf.displacement for _, nf in frames])
    xmin, xmax = float(allxy[:, 0].min()), float(allxy[:, 0].max())
    ymin, ymax = float(allxy[:, 1].min()), float(allxy[:, 1].max())
    bar_y1 = ymin - 0.6 * thick
    bar_y0 = bar_y1 - 0.3 * thick
    extent = (min(xmin, 0.0), max(xmax, L), bar_y0 - 0.6 * thick, ymax)

    with open_recording(target, app_id, blueprint=bp.fe_blueprint(L, thick, extent)) as rec:
        rr = rec.rr
        rec.log(bp.FE_ROOT, rr.ViewCoordinates.RIGHT_HAND_Y_UP, static=True)
        rec.log(bp.FE_UNDEFORMED, rr.LineStrips3D(_segments(P, outline_edges, -Z_LINES), colors=[150, 150, 150],
                                                   radii=0.01 * thick), static=True)
        rec.log(bp.FE_MESH, rr.Mesh3D.from_fields(triangle_indices=T, vertex_normals=np.tile([0.0, 0.0, 1.0], (len(P), 1))),
                static=True)
        _log_colorbar(rec, rr, scale, 0.0, L, bar_y0, bar_y1, thick)
        rec.log(bp.FE_INFO_COLORS, rr.TextDocument(f"## {title}\n\n" + scale.describe(),
                                                   media_type=rr.MediaType.MARKDOWN), static=True)
        tip0 = np.array([L, y_mid, Z_LINES])
        tips = [tip0]
        n = len(history)
        for rec_k, nf in frames:
            rec.set_time(bp.FE_TIMELINE, sequence=int(rec_k.step))
            xy = P + np.asarray(nf.displacement, float)
            rec.log(bp.FE_MESH, rr.Mesh3D.from_fields(vertex_positions=_xyz(xy),
                                                      vertex_colors=scale.rgb(field_values(nf, name))))
            rec.log(bp.FE_OUTLINE, rr.LineStrips3D(_segments(xy, outline_edges, Z_LINES), colors=[30, 30, 30],
                                                   radii=0.008 * thick))
            tip = np.array([L + rec_k.tip_ux, y_mid + rec_k.tip_uy, Z_LINES])
            tips.append(tip)
            rec.log(bp.FE_TIP_PATH, rr.LineStrips3D([np.array(tips)], colors=[220, 40, 40], radii=0.02 * thick))
            rec.log(bp.FE_TIP, rr.Points3D([tip], colors=[220, 40, 40], radii=0.06 * thick,
                                           labels=[f"tip ({rec_k.tip_ux:.3f}, {rec_k.tip_uy:.3f}) h"],
                                           show_labels=False))
            rec.log(bp.FE_INFO_STEP, rr.TextDocument(_step_text(rec_k, n), media_type=rr.MediaType.MARKDOWN))
        _log_series(rec, rr, history)
    return rec.path


def _title(result) -> str:
    try:
        g, s = result.model.geometry, result.model.solver
        segs = " → ".join(seg.name for seg in result.program.segments)
        return (f"FE program {segs}: h_N = {g.h_N:g} h, l = {g.length:g} h, P{s.order}, {result.dofs} dofs, "
                f"{len(result.history)} load steps")
    except AttributeError:
        return "FE loading history"


def _step_text(r, n) -> str:
    return (f"**{r.stage}** — load step {r.step} of {n}\n\n"
            f"H = {r.H:.4g} (angle {r.field_angle:g}°), Θ = {r.Theta:.2f} K\n\n"
            f"tip u_x = {r.tip_ux:.4f} h, u_y = {r.tip_uy:.4f} h, rotation = {math.degrees(r.tip_rotation):.2f}°\n\n"
            f"max σ_i = {r.max_stress_intensity:.4g} G_MAE, max ε_ph,xx = {r.max_phase_strain_xx:.4g}, "
            f"mean phase fraction = {r.mean_phase_fraction:.3f}\n\n"
            f"Newton iterations {r.newton_iterations}, step cuts {r.cuts}, min det F = {r.min_detF:.3f}")


SERIES = [  # entity, name, colour, value of a StepRecord
    (bp.PLOT_FIELD, "H", (40, 90, 220), lambda r: r.H),
    (bp.PLOT_THETA, "Θ / K", (220, 90, 30), lambda r: r.Theta),
    (bp.PLOT_TIP_UX, "tip u_x / h", (60, 160, 60), lambda r: r.tip_ux),
    (bp.PLOT_TIP_UY, "tip u_y / h", (220, 40, 40), lambda r: r.tip_uy),
    (bp.PLOT_TIP_ROT, "tip rotation / deg", (120, 60, 180), lambda r: math.degrees(r.tip_rotation)),
    (bp.PLOT_STRESS, "max σ_i / G_MAE", (90, 90, 90), lambda r: r.max_stress_intensity),
    (bp.PLOT_PHASE, "max ε_ph,xx", (200, 150, 0), lambda r: r.max_phase_strain_xx),
]


def _log_series(rec, rr, history):
    steps = np.array([int(r.step) for r in history], dtype=np.int64)
    for entity, label, colour, get in SERIES:
        rec.log(entity, rr.SeriesLines(names=label, colors=[colour], widths=2.0), static=True)
        vals = np.array([float(get(r)) for r in history])
        rec.send_columns(entity, [rr.TimeColumn(bp.FE_TIMELINE, sequence=steps)], rr.Scalars.columns(scalars=vals))


def _log_colorbar(rec, rr, scale: ColourScale, x0, x1, y0, y1, thick, n=48):
    xs = np.linspace(x0, x1, n + 1)
    verts = np.concatenate([np.column_stack([xs, np.full(n + 1, y0), np.zeros(n + 1)]),
                            np.column_stack([xs, np.full(n + 1, y1), np.zeros(n + 1)])])
    vals = np.tile(np.linspace(scale.lo, scale.hi, n + 1), 2)
    i = np.arange(n)
    tri = np.concatenate([np.column_stack([i, i + 1, i + n + 2]), np.column_stack([i, i + n + 2, i + n + 1])])
    rec.log(bp.FE_COLORBAR, rr.Mesh3D(vertex_positions=verts, triangle_indices=tri.astype(np.uint32),
                                      vertex_colors=scale.rgb(vals),
                                      vertex_normals=np.tile([0.0, 0.0, 1.0], (len(verts), 1))), static=True)
    sym, _, unit = FIELDS[scale.field]
    u = "" if unit == "1" else f" {unit}"
    ticks = np.linspace(scale.lo, scale.hi, 5)
    pos = np.column_stack([np.linspace(x0, x1, 5), np.full(5, y0 - 0.25 * thick), np.zeros(5)])
    labels = [f"{scale.clean(v):.3g}" for v in ticks]
    labels[0] = f"{sym} = {labels[0]}{u}"
    labels[-1] = f"{labels[-1]}{u}"
    rec.log(f"{bp.FE_COLORBAR}/ticks", rr.Points3D(pos, radii=0.02 * thick, colors=[0, 0, 0], labels=labels,
                                                   show_labels=True), static=True)
