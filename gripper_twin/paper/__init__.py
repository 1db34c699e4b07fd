"""Reproduce the paper's Figs. 3–9 (§3) with the FE model, and tabulate our numbers beside the paper's.

Modules: :mod:`.config` (what to compute, the paper's numbers), :mod:`.case` (one FE case), :mod:`.sweep`
(the plan of cases and the worker pool), :mod:`.optimum` (the Fig. 7 maxima), :mod:`.report` (summary and
markdown), :mod:`.plots` (one function per figure) and :mod:`.study` (:func:`reproduce`: all of it).
The command ``gripper-twin paper`` is :mod:`gripper_twin.cli.paper`.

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
from .case import displacement_norm, loading_diagram, run_case
from .config import PAPER, STAGES, PaperConfig, make_config, mesh_label
from .optimum import maximise_tip
from .plots import FIGURES, plot_all
from .report import jsonable, render_markdown, summarise
from .study import reproduce
from .sweep import Plan, plan_study, run_plan

__all__ = ["PAPER", "STAGES", "PaperConfig", "make_config", "mesh_label", "displacement_norm", "run_case",
           "loading_diagram", "Plan", "plan_study", "run_plan", "maximise_tip", "summarise", "render_markdown",
           "jsonable", "FIGURES", "plot_all", "reproduce"]
