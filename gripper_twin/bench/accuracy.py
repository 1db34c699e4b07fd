"""``gripper-twin bench accuracy``: accuracy vs cost of the FE solver for the paper's program.

Case: the paper's Fig. 3 program (field 0 → H0 at 313 K, cool to 293 K in the field, field off) at
h_N = 0.1, H0 = 0.1, St Venant–Kirchhoff MAE. Measured quantity: the tip deflection u_y (end-face midpoint)
after the ``cooled`` and ``field_off`` stages.

Design (not the full cartesian product, which would take hours on 2 cores):

* **steps sweep** – P2 on the default mesh, ``steps`` load steps per stage (all three stages);
* **P2 mesh sweep** – every P2 mesh level at the default steps, up to the finest level (detects where the
  SVK MAE stops converging near the clamped corner);
* **P1 mesh sweep** – P1 on finer meshes (P1 locks: it needs many more cells for a comparable answer);
* **linear solver** – the other solver (PARDISO when available) on the P2 mesh levels up to ``fine``;
* **variants** at the default point – field ramps with fewer steps (they are path independent: nothing
  transforms at constant temperature), the first-order ``exp-euler`` integrator, and the currently shipped
  accuracy presets of :mod:`gripper_twin.fe.presets`.

Reference: the finest P2 mesh that converges, run at the default steps n and at 2n; the step error is
removed by Richardson extrapolation in the number of steps, u* = u(2n) + (u(2n) − u(n)) / (2^p − 1), with the
order p observed on the default mesh from the three largest step counts of the steps sweep. The remaining
mesh dependence (relative difference between the two finest converging P2 meshes) is the uncertainty of the
reference and is reported with it.

Errors: the relative error of u_y against the reference, per stage, and its maximum over the two stages
(the quantity of the Pareto front). Coarse meshes give too small a deflection and few steps too large a
one, so the two errors can cancel at a particular case; the *error bound* adds them up separately (mesh
part: against the reference mesh at the same steps; step part: against the step-extrapolated value on the
default mesh) and the *robust front* uses max(error, bound). The recommended default and the presets are
taken from the robust front, so that they do not rest on a cancellation that another h_N or H0 would undo;
the plain front's pick is reported beside them when it differs.

Each configuration runs in a fresh forked process (see :mod:`._runner`): wall and CPU time, Newton
iterations, peak RSS growth, and the assembly / constitutive / linear-solve split of Cantilever.counters.
"""

from __future__ import annotations

# The library lives in five modules; their public names are re-exported here, imported on first use:
#   accuracy_design   Config, Design, make_design, STAGES, PRESET_TARGETS (the targets of fe.presets)
#   accuracy_numerics observed_order, richardson, pareto_front
#   accuracy_run      Bench, run_benchmark
#   accuracy_report   format_report
#   accuracy_plot     plot
_EXPORTS = {"Config": "accuracy_design", "Design": "accuracy_design", "make_design": "accuracy_design",
            "STAGES": "accuracy_design", "PRESET_TARGETS": "accuracy_design",
            "observed_order": "accuracy_numerics", "richardson": "accuracy_numerics", "pareto_front": "accuracy_numerics",
            "Bench": "accuracy_run", "run_benchmark": "accuracy_run", "format_report": "accuracy_report",
            "plot": "accuracy_plot"}
__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __package__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
