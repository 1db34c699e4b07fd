"""The surrogate table as the forward model where it covers the fitted parameters, the FE elsewhere.

The table (:mod:`gripper_twin.surrogate`) holds the finger of one design (dimensionless: lengths in h, stresses
in G_MAE, fields in √(G_MAE/μ0)) over (H_program, retention, H). A default field sweep at 313 K starts from the
straight austenite finger: the table's retention-0 state (fully recovered; there the response does not depend on
H_program). What scales out of the table:

* M_r: the magnetic load is a dead load bilinear in M_r and H (``magnetization`` "linear" or "zhao",
  :func:`gripper_twin.fe.forms.magnetic_dead_load`), so the finger at M_r in the field H responds as the
  table's finger (M_r,t) in the field H·M_r/M_r,t — as long as that field is inside the table's range;
* G_MAE does not, for the bi-layer: it is the stress unit, so a different G changes the dimensionless NiTi
  moduli E_A/G, E_M/G (the layers' stiffness ratio; only a pure-MAE beam depends on M_r·H/G alone).

:meth:`SurrogateForward.covers` says why a parameter set is not covered (any dimensionless parameter other than
M_r that differs from the table's design, the discretisation, a program, a blocked-force test, a field angle
other than 90°, a scaled field outside the table); those parameter sets are run by the FE forward model (the
refusal is counted and its reason kept in :attr:`SurrogateForward.refusals`).
"""
from __future__ import annotations

import numpy as np

from ..fe.program import THETA_HOT
from ..model_file import field_differences
from .forward import FD_STEP, ForwardModel, _values
from .sensitivity import KINEMATIC

REL = 1e-6   # relative tolerance of "the same parameter as the table's"


def _differences(a, b, prefix: str, skip=()) -> list[str]:
    """``"prefix.field = a (table b)"`` for each field of ``a`` that is not the table's ``b``."""
    return [f"{k} = {va!r} (table {vb!r})" for k, va, vb in field_differences(a, b, prefix, REL, skip)]


class SurrogateForward:
    """``predict``/``predict_and_jacobian`` of the table where :meth:`covers` the parameter set, else of ``fe``."""

    def __init__(self, fe: ForwardModel, surrogate=None):
        from ..surrogate import Surrogate

        self.fe = fe
        self.experiments = fe.experiments
        self.surrogate = surrogate if surrogate is not None else Surrogate()
        design = self.surrogate.table.spec.design
        self.design_model = design.model()
        self.table_evaluations = 0
        self.refusals: list[str] = []
        self._slice = None

    @property
    def runs(self) -> int:
        """FE runs (the table's evaluations are :attr:`table_evaluations`)."""
        return self.fe.runs

    def model_file(self, values: dict):
        return self.fe.model_file(values)

    def covers(self, values: dict) -> str | None:
        """None if the table covers the parameter set ``values``, else why not (one line)."""
        mf = self.fe.model_file(values)
        m, t = mf.model, self.design_model
        if self.surrogate.dimension != 2 or m.solver.dimension != 2:
            return "the surrogate forward model is 2-D only"
        diff = (_differences(m.geometry, t.geometry, "geometry", skip=("width",))
                + _differences(m.niti, t.niti, "niti") + _differences(m.mae, t.mae, "mae", skip=("Mr",))
                + [f"solver.{k} = {getattr(m.solver, k)!r} (table {getattr(t.solver, k)!r})"
                   for k in ("order", "mesh") if getattr(m.solver, k) != getattr(t.solver, k)])
        if m.mae.magnetization not in ("linear", "zhao"):
            diff.append(f"mae.magnetization = {m.mae.magnetization!r} (M_r scales out only of a dead magnetic load)")
        if diff:
            return "differs from the table's design (dimensionless): " + "; ".join(diff)
        for e in self.experiments:
            if e.kind != "sweep" or e.data.response not in KINEMATIC:
                return f"{e.data.path}: only a default field sweep with a kinematic response is in the table"
            if e.field_angle_deg != 90.0 or e.temperature_K != THETA_HOT:
                return f"{e.data.path}: the table holds the field at 90 deg at {THETA_HOT:g} K only"
            H = np.array([mf.scales.field_from_kA_m(v) for v in e.data.x]) * (m.mae.Mr / t.mae.Mr)
            lo, hi = self.surrogate.grids[2][0], self.surrogate.grids[2][-1]
            if H.min() < lo or H.max() > hi:
                return (f"{e.data.path}: the field scaled by M_r/M_r,table reaches {H.min():.4g}..{H.max():.4g}, "
                        f"outside the table's H range [{lo:g}, {hi:g}]")
        return None

    def _predict_table(self, values: dict) -> list[np.ndarray]:
        mf = self.fe.model_file(values)
        m = mf.model
        if self._slice is None:
            self._slice = self.surrogate.slice(0.0, 0.0)   # straight austenite (retention 0)
        out = []
        for e in self.experiments:
            H = np.array([mf.scales.field_from_kA_m(v) for v in e.data.x]) * (m.mae.Mr / self.design_model.mae.Mr)
            tip = self._slice.tip(H)                      # (rows, 3): u_x, u_y, rotation
            self.table_evaluations += len(H)
            r = e.data.response
            if r == "tip_deflection_mm":
                out.append(np.array([mf.scales.length_to_mm(v) for v in tip[:, 1]]))
            elif r == "deflection_over_length":
                out.append(tip[:, 1] / m.geometry.length)
            else:
                out.append(np.degrees(tip[:, 2]))
        return out

    def predict(self, values: dict) -> list[np.ndarray]:
        """The table's predictions if it covers ``values``, else the FE's (the refusal is recorded)."""
        why = self.covers(values)
        if why is not None:
            self.refusals.append(why)
            return self.fe.predict(values)
        return self._predict_table(values)

    def predict_and_jacobian(self, params, x, fd_step: float = FD_STEP):
        """Predictions and d(prediction)/dx: central differences of the table (step ``fd_step``) when it covers x
        and its neighbours, else the FE forward model's (:meth:`ForwardModel.predict_and_jacobian`)."""
        x = np.asarray(x, float)
        pts = [x] + [x + s * fd_step * np.eye(len(x))[j] for j in range(len(x)) for s in (1.0, -1.0)]
        why = next((w for w in (self.covers(_values(params, p)) for p in pts) if w is not None), None)
        if why is not None:
            self.refusals.append(why)
            return self.fe.predict_and_jacobian(params, x, fd_step=fd_step)
        preds = self._predict_table(_values(params, x))
        jacs = [np.empty((len(p), len(x))) for p in preds]
        for j in range(len(x)):
            up, dn = (self._predict_table(_values(params, pts[1 + 2 * j + k])) for k in (0, 1))
            for J, a, b in zip(jacs, up, dn):
                J[:, j] = (a - b) / (2.0 * fd_step)
        return preds, jacs
