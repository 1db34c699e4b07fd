"""Viewer layouts (rerun blueprints), all defined here. rerun is imported inside the functions.

Entity paths the layouts refer to are the constants below; the recorders (:mod:`.fe`, :mod:`.sim`) log to
exactly these paths, so a recording opens with its views filled.

FE replay (:func:`fe_blueprint`)::

    ┌──────────────────────────────┬──────────────────────┐
    │ finger (3D view, seen along  │ field H              │
    │ −z: the plane of the FE      │ temperature Θ / K    │
    │ model, lengths in h)         │ tip u_x, u_y / h     │
    ├──────────────────────────────┤ tip rotation / deg   │
    │ colour scale | load step     │ max σ_i, max ε_ph,xx │
    └──────────────────────────────┴──────────────────────┘

Simulation replay (:func:`sim_blueprint`): a 3D view of ``world`` beside one time-series view per scalar
group (the first part of each scalar name, e.g. ``gripper/force`` → group ``gripper``).
"""
from __future__ import annotations

# FE entity paths
FE_ROOT = "fe"
FE_MESH = "fe/mesh"
FE_UNDEFORMED = "fe/undeformed"
FE_OUTLINE = "fe/outline"
FE_TIP_PATH = "fe/tip/path"
FE_TIP = "fe/tip/point"
FE_COLORBAR = "fe/colorbar"
FE_INFO_COLORS = "info/colour_scale"
FE_INFO_STEP = "info/step"
PLOT_FIELD = "plots/load/field"
PLOT_THETA = "plots/load/theta"
PLOT_TIP = "plots/tip"
PLOT_TIP_UX = "plots/tip/ux"
PLOT_TIP_UY = "plots/tip/uy"
PLOT_TIP_ROT = "plots/tip_rotation/deg"
PLOT_STRESS = "plots/stress/max_intensity"
PLOT_PHASE = "plots/phase_strain/max_xx"
FE_TIMELINE = "step"

# simulation entity paths
SIM_WORLD = "world"
SIM_BODIES = "world/bodies"
SIM_STATIC = "world/static"
SIM_CONTACTS = "world/contacts/points"
SIM_FORCES = "world/contacts/forces"
SIM_PLOTS = "plots"
SIM_TIMELINE = "sim_time"
SIM_FRAME_TIMELINE = "frame"


def fe_blueprint(length: float = 10.0, thickness: float = 1.0, extent=None):
    """Layout of an FE replay. ``extent`` = (xmin, xmax, ymin, ymax) of everything drawn (sets the eye)."""
    import rerun.blueprint as rrb

    if extent is None:
        extent = (0.0, length, -0.5 * length, 0.5 * length)
    x0, x1, y0, y1 = extent
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    size = max(x1 - x0, y1 - y0, thickness)
    eye = rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=[cx, cy, 1.6 * size], look_target=[cx, cy, 0.0],
                            eye_up=[0.0, 1.0, 0.0])
    finger = rrb.Spatial3DView(origin=FE_ROOT, name="finger (x, y in h; seen along -z)", eye_controls=eye,
                               line_grid=rrb.LineGrid3D(visible=False))
    info = rrb.Horizontal(rrb.TextDocumentView(origin=FE_INFO_COLORS, name="colour scale"),
                          rrb.TextDocumentView(origin=FE_INFO_STEP, name="load step"))
    plots = rrb.Vertical(
        rrb.TimeSeriesView(origin=PLOT_FIELD, name="field H (sqrt(G_MAE/mu0))"),
        rrb.TimeSeriesView(origin=PLOT_THETA, name="temperature Θ / K"),
        rrb.TimeSeriesView(origin=PLOT_TIP, name="tip displacement / h"),
        rrb.TimeSeriesView(origin=PLOT_TIP_ROT.rsplit("/", 1)[0], name="tip rotation / deg"),
        rrb.TimeSeriesView(origin=PLOT_STRESS.rsplit("/", 1)[0], name="max stress intensity / G_MAE"),
        rrb.TimeSeriesView(origin=PLOT_PHASE.rsplit("/", 1)[0], name="max axial phase strain"),
    )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(finger, info, row_shares=[4, 1]), plots, column_shares=[3, 2]),
        rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=FE_TIMELINE, state="expanded"),
    )


def sim_blueprint(scalar_groups=()):
    """Layout of a simulation replay: the 3D world beside one plot per scalar group."""
    import rerun.blueprint as rrb

    world = rrb.Spatial3DView(origin=SIM_WORLD, name="world")
    groups = list(dict.fromkeys(scalar_groups))
    if groups:
        plots = rrb.Vertical(*[rrb.TimeSeriesView(origin=f"{SIM_PLOTS}/{g}", name=g) for g in groups])
    else:
        plots = rrb.TimeSeriesView(origin=SIM_PLOTS, name="scalars")
    return rrb.Blueprint(
        rrb.Horizontal(world, plots, column_shares=[3, 2]),
        rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=SIM_TIMELINE, state="expanded"),
    )
