"""Measurements of the mixed (u, p) MAE formulation (:mod:`gripper_twin.fe.mixed3d`) against the displacement one;
not tests (a few minutes). ``python -m gripper_twin.bench.mixed3d PART [--json OUT]``, PART one of

* ``beam``: narrow pure-MAE beam (w = h, L = 20 h, λ/G = 10³, small field, SVK, linear magnet, (40, 1, 2, 1)):
  tip / Euler–Bernoulli with E = G (3λ + 2G)/(λ + G) for hex20r displacement, hex20r mixed P1 and P0, hex27
  mixed P1 (the README's locking check);
* ``pressure``: the 12-point sweep (bench.fe3d.sweep: neo-Hooke, λ/G = 10³, (40, 1, 2, 3)) with P1 and P0
  pressure, largest tip error over the 12 points against the mixed sweep on ``--reference`` mesh;
* ``svk``: the paper's program at w = 2 h with the default 3-D settings, SVK MAE (the paper's), both formulations
  (Newton iterations, wall time, tip error against bench.fe3d.REFERENCE_PAPER_W2), and the SVK sweep at
  λ/G = 10³ on (20, 1, 2, 2).

Both formulations of a part run back to back in one process, one BLAS thread: compare within a part.
"""
from __future__ import annotations

import time

import numpy as np

from ..fe import Geometry, MAEParams, Model, Program, Segment, SolverSettings, make_finger, paper_program
from ..fe.analytic import mae_young_poisson
from ..fe.finger3d import Finger3D
from ..fe.program import LoadState
from .fe3d import REFERENCE_PAPER_W2, sweep
from .parts import run_part

LAM = 1000.0


def _beam_model(formulation, law="svk", magnetization="linear", width=1.0, mesh=(40, 1, 2, 1)):
    return Model(geometry=Geometry(length=20.0, h_N=0.0, width=width),
                 mae=MAEParams(lam=LAM, Mr=1.0, law=law, magnetization=magnetization),
                 solver=SolverSettings(dimension=3, mesh=mesh, formulation=formulation))


def beam(log=print) -> dict:
    H, L = 1e-6, 20.0
    EI = mae_young_poisson(LAM)[0] / 12.0
    rows = []
    for element, form, pressure in (("hex20r", "displacement", None), ("hex20r", "mixed", "p1"),
                                    ("hex20r", "mixed", "p0"), ("hex2", "mixed", "p1")):
        kw = {"element": element} | ({"pressure": pressure} if pressure else {})
        f = Finger3D(_beam_model(form), **kw)
        res = f.run(Program((Segment("on", 1, H=H, field_angle=90.0),), LoadState(H=0.0, field_angle=90.0)))
        rows.append({"element": element, "formulation": form, "pressure": pressure,
                     "tip_over_euler_bernoulli": res.stages["on"].tip_uy / (H * L ** 3 / (3.0 * EI))})
        log(rows[-1])
    return {"rows": rows}


def pressure(log=print, reference=(60, 2, 3, 4)) -> dict:
    E = mae_young_poisson(LAM)[0]
    H_max = 5.0 * E / 12.0 / 20.0 ** 2
    ref = sweep(log, mesh=reference, formulation="mixed")
    rows = []
    for p in ("p1", "p0"):
        m = _beam_model("mixed", law="neohooke", magnetization="zhao", width=6.0, mesh=(40, 1, 2, 3))
        t0 = time.perf_counter()
        f = Finger3D(m, pressure=p)
        res = f.run(Program((Segment("sweep", 12, H=H_max),), LoadState(H=0.0, field_angle=90.0)))
        uy = np.array([r.tip_uy for r in res.history]) / np.array(ref["tip_uy"]) - 1.0
        th = np.array([r.tip_rotation for r in res.history]) / np.array(ref["tip_rotation"]) - 1.0
        rows.append({"pressure": p, "newton": res.newton_iterations, "cuts": res.cuts,
                     "wall_s": time.perf_counter() - t0, "max_error_uy": float(np.abs(uy).max()),
                     "max_error_rotation": float(np.abs(th).max()),
                     "negative_pivots": [r.negative_pivots for r in res.history]})
        log(rows[-1])
    return {"reference_mesh": reference, "rows": rows}


def svk(log=print) -> dict:
    rows = []
    for form in ("displacement", "mixed"):
        m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=2.0), solver=SolverSettings(dimension=3, formulation=form))
        t0 = time.perf_counter()
        f = make_finger(m)
        res = f.run(paper_program(H=0.1, steps=10, field_steps=2))
        rows.append({"case": "paper program, SVK", "formulation": form, "dofs": int(f.ndof),
                     "wall_s": time.perf_counter() - t0, "newton": res.newton_iterations, "cuts": res.cuts,
                     "error": {k: res.stages[k].tip_uy / REFERENCE_PAPER_W2[k] - 1.0
                               for k in ("field_on", "cooled", "field_off")}})
        log(rows[-1])
    for form in ("displacement", "mixed"):
        o = sweep(log, mesh=(20, 1, 2, 2), law="svk", formulation=form)
        rows.append({"case": "sweep, SVK, (20, 1, 2, 2)", "formulation": form, "wall_s": o["wall_s"],
                     "newton": o["newton"], "cuts": o["cuts"]})
    return {"rows": rows}


PARTS = {"beam": beam, "pressure": pressure, "svk": svk}


def main(argv=None):
    run_part("python -m gripper_twin.bench.mixed3d", PARTS, argv)


if __name__ == "__main__":
    main()
