"""Measurements of the 3-D ``polar`` magnet (``python -m gripper_twin.bench.polar3d PART``, README "The 3-D finger").

* ``wide``: the paper's program (H0 = 0.1, 10 + 2 steps) on a wide finger (w/t = 20, the default 3-D settings)
  against the 2-D finger, for the polar magnet and, in the same run, the linear one (the plane-strain limit of
  the issue: within 3 %).
* ``roll``: the 2-D hard case ``roll_past_90_neohooke`` (pure MAE, neo-Hooke, λ = 100 G, polar, H = 0.5, field
  turned 90° → 180° in 36 steps) on the 3-D finger (w = 2 h, mesh (12, 2, 3, 1)) with hex20r and hex27, free
  sides and u_z = 0 on them, and zhao with hex20r; the 2-D finger on (12, 2, 3) for reference.
* ``planestrain``: a pure-MAE strip (L = 10 h, λ = 100 G, M_r = 1) at a 45° tip rotation with u_z = 0 on both side
  faces against the 2-D finger, polar and linear, two 3-D meshes.
"""
from __future__ import annotations

import json
import math
import sys
import time

from ..fe import Geometry, MAEParams, Model, Program, Segment, SolverSettings, make_finger, paper_program
from ..fe.finger3d import Finger3D
from ..fe.program import LoadState


def wide(log=print, width=20.0, magnetizations=("polar", "linear")) -> dict:
    out = {}
    for mag in magnetizations:
        row = {}
        for dim in (2, 3):
            m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=width if dim == 3 else None),
                      mae=MAEParams(magnetization=mag), solver=SolverSettings(dimension=dim))
            t0 = time.perf_counter()
            f = make_finger(m)
            res = f.run(paper_program(H=0.1, steps=10, field_steps=2))
            row[f"{dim}d"] = {"dofs": int(f.ndof), "wall_s": time.perf_counter() - t0,
                              "newton": res.newton_iterations, "tips": {k: v.tip_uy for k, v in res.stages.items()}}
            log(mag, dim, row[f"{dim}d"])
        row["ratio_3d_2d"] = {k: row["3d"]["tips"][k] / row["2d"]["tips"][k] for k in ("field_on", "cooled", "field_off")}
        log(mag, row["ratio_3d_2d"])
        out[mag] = row
    return out


def planestrain(log=print, alpha=2.0, meshes=((20, 1, 2, 1), (28, 1, 3, 1))) -> dict:
    EI = 4.0 * (100.0 + 1.0) / (100.0 + 2.0) / 12.0     # plane-strain E' h³/12, E' = 4G(λ + G)/(λ + 2G)
    H = alpha * EI / 10.0 ** 2
    prog = Program((Segment("on", 3, H=H, field_angle=90.0),), LoadState(H=0.0, field_angle=90.0))
    out = {"H": H}
    for mag in ("polar", "linear"):
        mae = MAEParams(magnetization=mag, Mr=1.0)
        t0 = time.perf_counter()
        r2 = make_finger(Model(geometry=Geometry(length=10.0, h_N=0.0), mae=mae,
                               solver=SolverSettings(mesh="fine"))).run(prog).stages["on"]
        row = {"2d": {"tip_uy": r2.tip_uy, "rotation_deg": math.degrees(r2.tip_rotation), "wall_s": time.perf_counter() - t0}}
        for mesh in meshes:
            t0 = time.perf_counter()
            f = Finger3D(Model(geometry=Geometry(length=10.0, h_N=0.0, width=0.5), mae=mae,
                               solver=SolverSettings(dimension=3, mesh=mesh)), side_uz=True)
            r3 = f.run(prog).stages["on"]
            row[str(mesh)] = {"dofs": int(f.ndof), "tip_uy_rel": r3.tip_uy / r2.tip_uy - 1.0,
                              "rotation_rel": r3.tip_rotation / r2.tip_rotation - 1.0, "wall_s": time.perf_counter() - t0}
        log(mag, row)
        out[mag] = row
    return out


def roll(log=print) -> dict:
    import numpy as np

    from ..errors import ConvergenceError

    prog = Program((Segment("field_on", 20, H=0.5), Segment("rotate", 36, field_angle=180.0)),
                   LoadState(H=0.0, field_angle=90.0, Theta=343.0))
    cases = [("2d", "polar", None, False), ("hex20r", "polar", "hex20r", False), ("hex20r", "zhao", "hex20r", False),
             ("hex20r", "polar", "hex20r", True), ("hex2", "polar", "hex2", True), ("hex2", "polar", "hex2", False)]
    out = []
    for name, mag, element, side in cases:
        three = element is not None
        m = Model(geometry=Geometry(h_N=0.0, width=2.0 if three else None),
                  mae=MAEParams(law="neohooke", magnetization=mag),
                  solver=SolverSettings(dimension=3 if three else 2, mesh=(12, 2, 3, 1) if three else (12, 2, 3),
                                        formulation="displacement"))   # as measured (README); mixed: README "Mixed"
        f = Finger3D(m, element=element, side_uz=side) if three else make_finger(m)
        rots = []
        t0 = time.perf_counter()
        try:
            f.run(prog, on_step=lambda st, info: rots.append(f.tip_kinematics(st.u)[2]))
            err = None
        except ConvergenceError as e:
            err = str(e).splitlines()[0][:160]
        row = {"finger": name, "magnetization": mag, "side_uz": side, "converged": err is None, "error": err,
               "max_rotation_deg": float(np.degrees(np.unwrap(rots)).max()), "steps": len(rots),
               "wall_s": time.perf_counter() - t0}
        log(row)
        out.append(row)
    return out


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    parts = {"wide": wide, "planestrain": planestrain, "roll": roll}
    if not argv or argv[0] not in parts:
        print(f"usage: python -m gripper_twin.bench.polar3d {{{'|'.join(parts)}}}")
        return 2
    print(json.dumps(parts[argv[0]](), indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
