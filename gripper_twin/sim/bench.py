"""Speed of the MuJoCo gripper (one core) and the choice of N, the number of segments per finger.

``bench_speed``: the two-finger scene with the object gripped (contacts active, gravity on), timed as
  * physics only: ``mj_step`` with ``nstep`` (no Python per step), constant field;
  * a Python control loop calling :meth:`GripperSim.step` once per physics step, constant field (the
    surrogate is not touched: :attr:`SurrogateCoupling.n_evaluations` stays put);
  * the same loop with the field changing at every control step (every ``control_every`` physics steps), so
    that the coupling re-evaluates the surrogate and rewrites rest angles, stiffness and damping each time.
``sweep_segments``: free-tip accuracy (validation 1), blocked force at 90 kA/m and speed for several N.
"""
from __future__ import annotations

import os
import platform
import time

import numpy as np

from .design import GripperDesign


def _closed_sim(design: GripperDesign, sur):
    from .simulator import GripperSim

    sim = GripperSim(design, sur)
    sim.settle(max_time_s=0.1)
    sim.ramp_field(sim.scales.field_from_kA_m(90.0), 0.1)
    sim.settle(max_time_s=0.2)
    eq = sim.model.equality("object_hold").id if design.object is not None else -1
    if eq >= 0:
        sim.data.eq_active[eq] = 0
        sim.model.body_gravcomp[sim.object_body] = 0.0
        sim.settle(max_time_s=0.1)
    return sim


def _best_rate(fn, n_steps: int, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n_steps / best


def bench_speed(sur, design: GripperDesign | None = None, n_steps: int = 20000, repeat: int = 3,
                control_every: int = 5) -> dict:
    import mujoco

    design = design or GripperDesign()
    sim = _closed_sim(design, sur)
    m, d = sim.model, sim.data
    state = np.zeros(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_INTEGRATION)

    def restore():
        mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_INTEGRATION)

    def physics():
        restore()
        mujoco.mj_step(m, d, nstep=n_steps)

    rate_physics = _best_rate(physics, n_steps, repeat)
    ncon = int(d.ncon)

    ev0 = sim.coupling.n_evaluations

    def loop_const():
        restore()
        H = sim.H
        for _ in range(n_steps):
            sim.set_field(H)        # unchanged: returns at once
            sim.step(1)

    rate_loop = _best_rate(loop_const, n_steps, repeat)
    evals_const = sim.coupling.n_evaluations - ev0

    H0 = sim.H
    lo, hi = sim.coupling.field_range
    amp = 0.02 * (hi - lo)

    def loop_ramp():
        restore()
        for i in range(n_steps):
            if i % control_every == 0:
                sim.set_field(H0 + amp * np.sin(i * 1e-3))
            sim.step(1)

    u0, t0u = sim.coupling.n_updates, sim.coupling.update_time_s
    rate_ramp = _best_rate(loop_ramp, n_steps, repeat)
    n_upd = sim.coupling.n_updates - u0
    t_upd = (sim.coupling.update_time_s - t0u) / max(n_upd, 1)
    # the update alone, many times
    Hs = H0 + amp * np.sin(np.arange(2000) * 0.37)
    t0 = time.perf_counter()
    for H in Hs:
        sim.coupling.set_field(float(H))
    t_upd_only = (time.perf_counter() - t0) / Hs.size
    step_s = 1.0 / rate_loop
    share = t_upd_only / (t_upd_only + control_every * step_s)
    return {
        "segments_per_finger": design.segments, "timestep_s": float(m.opt.timestep), "integrator": design.integrator,
        "stiffness_mode": design.stiffness, "nq": int(m.nq), "nv": int(m.nv), "ngeom": int(m.ngeom), "contacts": ncon,
        "physics_steps_per_s": rate_physics, "physics_us_per_step": 1e6 / rate_physics,
        "realtime_factor_physics": rate_physics * m.opt.timestep,
        "python_loop_steps_per_s": rate_loop, "python_loop_us_per_step": 1e6 / rate_loop,
        "surrogate_evaluations_constant_field": int(evals_const),
        "ramp_loop_steps_per_s": rate_ramp, "control_every_steps": control_every,
        "surrogate_update_us": 1e6 * t_upd_only, "surrogate_update_us_in_loop": 1e6 * t_upd,
        "surrogate_update_share_of_step_time": share,
        "surrogate_evaluations_per_update": (sim.coupling.n_evaluations - ev0 - evals_const) / max(sim.coupling.n_updates - u0, 1),
        "threads": "1 (MuJoCo steps single-threaded; no thread pool)", "cpu": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
    }


def sweep_segments(sur, Ns=(4, 6, 8, 10, 12, 16, 20), design: GripperDesign | None = None, fields=(0.0, 0.1, 0.2),
                   n_steps: int = 5000, log=None, fe=None) -> list[dict]:
    """Accuracy of validations (1) and (3) and physics speed vs N."""
    from .validate import blocked_force, fe_blocked_forces, free_tip
    from ..units import Scales

    design = design or GripperDesign()
    sc = Scales(G_MAE_Pa=design.finger.G_MAE_Pa, h_m=design.finger.thickness_m)
    H90 = sc.field_from_kA_m(90.0)
    if fe is None:
        fe = fe_blocked_forces(sur.table, design.H_program, design.retention, [H90])
    rows = []
    for N in Ns:
        dN = design.replace(segments=int(N))
        ft = free_tip(sur, dN, fields)
        bf, _ = blocked_force(sur, dN, [H90], fe=fe)
        sp = bench_speed(sur, dN, n_steps=n_steps, repeat=2)
        row = {"N": int(N), "free_tip_max_error_of_L": max(r["error"] for r in ft),
               "blocked_error_90kA_m": bf[-1]["error"], "physics_steps_per_s": sp["physics_steps_per_s"],
               "python_loop_steps_per_s": sp["python_loop_steps_per_s"], "surrogate_update_us": sp["surrogate_update_us"]}
        rows.append(row)
        if log:
            log(f"  N = {N:3d}: free tip {100 * row['free_tip_max_error_of_L']:.3f} % of L, blocked force "
                f"{100 * row['blocked_error_90kA_m']:+.1f} %, {row['physics_steps_per_s']:,.0f} steps/s, update "
                f"{row['surrogate_update_us']:.0f} us")
    return rows
