"""Property-based sweep of the FE program over its valid input domain: never a traceback, NaN or Inf.

Every draw of (h_N, H, field angle, steps, heating, a small mesh, element order, MAE law, magnetization)
that the parameter records accept must either converge with finite results everywhere (stage records,
history, reactions, nodal fields) or raise ConvergenceError whose message is one line. Any other exception
fails the test.

CI runs a fixed, derandomised set of ``GRIPPER_TWIN_FE_SWEEP_EXAMPLES`` (default 12) draws on tiny meshes
(≤ 10 × (2 + 3) cells); a larger search, with the share of refusals:
``GRIPPER_TWIN_FE_SWEEP_EXAMPLES=300 pytest tests/test_fe_sweep.py --hypothesis-show-statistics``.
"""
from __future__ import annotations

import math
import os

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from gripper_twin.errors import ConvergenceError
from gripper_twin.fe import Cantilever, Geometry, MAEParams, Model, SolverSettings, paper_program

EXAMPLES = int(os.environ.get("GRIPPER_TWIN_FE_SWEEP_EXAMPLES", "12"))

inputs = st.fixed_dictionaries({
    "h_N": st.one_of(st.just(0.0), st.floats(1e-6, 0.95)),  # thinner is refused (ParameterError, fe/mesh.py)
    "H": st.one_of(st.floats(-10.0, 10.0), st.floats(-0.3, 0.3)),
    "field_angle": st.floats(-360.0, 360.0),
    "steps": st.integers(1, 4),
    "heat": st.booleans(),
    "mesh": st.tuples(st.integers(2, 10), st.integers(1, 2), st.integers(1, 3)),
    "order": st.sampled_from([1, 2]),
    "law": st.sampled_from(["svk", "neohooke"]),
    "magnetization": st.sampled_from(["linear", "polar"]),
})


def _finite(x) -> bool:
    if isinstance(x, dict):
        return all(_finite(v) for v in x.values())
    if isinstance(x, (list, tuple)):
        return all(_finite(v) for v in x)
    if isinstance(x, float):
        return math.isfinite(x)
    return True


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(inputs)
def test_program_converges_finite_or_refuses_in_one_line(p):
    model = Model(geometry=Geometry(length=10.0, h_N=p["h_N"]),
                  mae=MAEParams(law=p["law"], magnetization=p["magnetization"]),
                  solver=SolverSettings(order=p["order"], mesh=p["mesh"], max_cuts=6))
    program = paper_program(H=p["H"], steps=p["steps"], heat=p["heat"], field_angle=p["field_angle"])
    try:
        res = Cantilever(model).run(program)
    except ConvergenceError as e:
        msg = str(e)
        assert msg and "\n" not in msg and e.stage and e.reason
        event(f"refused in {e.stage}")
        return
    event("converged")
    d = res.to_dict()
    for rec in d["history"]:  # min_detF / min_stretch_mae are None (not NaN) when undefined
        assert all(v is None or not isinstance(v, float) or math.isfinite(v) for v in rec.values()), rec
    assert _finite(d["stages"]) and _finite(d["reactions"]) and math.isfinite(d["max_phase_strain_xx"])
    f = res.fields
    for arr in (f.displacement, f.stress_intensity, f.phase_strain_xx):
        assert np.all(np.isfinite(arr))
