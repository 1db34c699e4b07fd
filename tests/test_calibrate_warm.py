"""Warm starts of the calibration's FE runs (gripper_twin/calibrate/warm.py): the same equilibria as the cold path
to the Newton tolerance, less Newton work, and the cold path where a warm start fails or does not apply."""
from __future__ import annotations

import numpy as np
import pytest

from gripper_twin.calibrate import warm
from gripper_twin.calibrate.data import Dataset
from gripper_twin.calibrate.experiment import build_program, experiment_for
from gripper_twin.calibrate.forward import ForwardModel, _values
from gripper_twin.calibrate.parameters import held_with, parameters
from gripper_twin.io import data_path
from gripper_twin.model_file import load_model_file

PAPER = str(data_path("models", "paper_finger", "model.toml"))
BILAYER_TINY = {"solver.mesh": "10,1,2", "solver.order": 2}          # the bi-layer paper finger, 20 P2 cells
FINGER3D_TINY = {"solver.dimension": 3, "solver.mesh": "10,1,2,1"}    # the 3-D finger, one row of elements
KEYS = ["mae.shear_modulus_kPa", "mae.remanent_magnetization_kA_m"]
FIELDS = np.linspace(10.0, 120.0, 6)
# two converged equilibria each within the Newton tolerance (utol = 1e-9 h relative to 1 + max|u|) of the exact one
TOL = 1e-7


def _setup(over, fields=FIELDS, response="tip_deflection_mm"):
    mf = load_model_file(PAPER, over)
    d = Dataset("d.csv", "field", response, np.asarray(fields, float), np.ones(len(fields)), None, "0")
    exp = experiment_for(d)
    ps = parameters(mf, KEYS)
    x0 = np.array([p.to_x(p.start) for p in ps])
    make = lambda w: ForwardModel(mf, [exp], held_with(mf, KEYS), warm_start=w)  # noqa: E731
    return mf, exp, ps, x0, make


def _ends(fm):
    """Segment-end dofs of the last run of ``fm`` (its seed)."""
    (seed,) = fm._last.values()
    return seed.ends


@pytest.mark.parametrize("over, fields", [(BILAYER_TINY, FIELDS), (FINGER3D_TINY, FIELDS[1::2])], ids=["2d", "3d"])
def test_warm_run_equals_the_cold_path(over, fields):
    """A Gauss–Newton-sized step (+2 % G, −1 % M_r in log space) after an evaluation with its Jacobian: the warm
    run (every field point from the previous evaluation's solution, extrapolated by the tangent sensitivities)
    gives the cold run's segment ends, predictions and tangent Jacobian to the Newton tolerance, with fewer
    Newton iterations; a second tiny step (a finite-difference probe) is warm too."""
    mf, exp, ps, x0, make = _setup(over, fields)
    x1 = x0 + np.array([0.02, -0.01])
    fw, fc = make(True), make(False)
    fw.predict_and_jacobian(ps, x0)
    fc.predict_and_jacobian(ps, x0)
    n_w, n_c = fw.newton_iterations, fc.newton_iterations
    (pw,), (Jw,) = fw.predict_and_jacobian(ps, x1)
    (pc,), (Jc,) = fc.predict_and_jacobian(ps, x1)
    assert (fw.warm_runs, fw.warm_fallbacks, fc.warm_runs) == (1, 0, 0)
    assert fw.newton_iterations - n_w < fc.newton_iterations - n_c, (fw.newton_iterations - n_w,
                                                                     fc.newton_iterations - n_c)
    uw, uc = _ends(fw), _ends(fc)
    for a, b in zip(uw, uc):
        assert np.abs(a - b).max() <= TOL * (1.0 + np.abs(b).max())
    assert np.allclose(pw, pc, rtol=TOL, atol=0)
    assert np.allclose(Jw, Jc, rtol=1e-6, atol=1e-9 * np.abs(Jc).max())
    probe = _values(ps, x1 + np.array([1e-4, 0.0]))
    assert np.allclose(fw.predict(probe)[0], fc.predict(probe)[0], rtol=TOL, atol=0)
    assert fw.warm_runs == 2


def test_a_failed_warm_start_falls_back_to_the_cold_path():
    """Seeds that Newton cannot start from (every segment end moved by 50 h: inverted elements) make every segment
    rerun by the cold path from this run's previous segment end: the cold run's predictions."""
    mf, exp, ps, x0, make = _setup(BILAYER_TINY)
    x1 = x0 + np.array([0.0005, 0.0005])
    fw, fc = make(True), make(False)
    fw.predict(_values(ps, x0))
    (key,) = fw._last
    fw._last[key] = warm.Seed([u + 50.0 for u in fw._last[key].ends], fw._last[key].values)
    pw = fw.predict(_values(ps, x1))[0]
    pc = fc.predict(_values(ps, x1))[0]
    assert (fw.warm_runs, fw.warm_fallbacks) == (1, len(FIELDS))
    assert np.allclose(pw, pc, rtol=TOL, atol=0)


def test_run_warm_falls_back_segment_by_segment():
    """One bad seed among good ones: only that segment takes the cold path; the kept states line up with the
    records (the sensitivities index them by record) and every segment end is the cold one."""
    mf, exp, ps, x0, make = _setup(BILAYER_TINY)
    fc = make(False)
    solver = fc._solver(mf.model)
    prog = build_program(exp, mf.scales, mf.width_m)
    cold = solver.run(prog, keep_states=True)
    guesses = [u.copy() for u in warm.stage_ends(cold)]
    guesses[2] = guesses[2] + np.nan
    res, fell = warm.run_warm(solver, prog, guesses)
    assert fell == 1 and len(res.states) == len(res.history)
    for a, b in zip(warm.stage_ends(res), warm.stage_ends(cold)):
        assert np.abs(a - b).max() <= TOL * (1.0 + np.abs(b).max())


def test_sweep_points_start_from_the_previous_point():
    """Within one cold run each field point starts from the previous point's converged state: the sweep (one load
    step per point) takes fewer Newton iterations than the same fields each reached in one load step from the
    undeformed finger."""
    mf, exp, ps, x0, make = _setup(BILAYER_TINY)
    fc = make(False)
    values = _values(ps, x0)
    n = fc.newton_iterations
    fc.predict(values)
    sweep = fc.newton_iterations - n
    assert all(seg.steps == 1 for seg in build_program(exp, mf.scales, mf.width_m).segments)
    alone = 0
    for h in FIELDS:
        one = ForwardModel(mf, [experiment_for(Dataset("o.csv", "field", "tip_deflection_mm", np.array([h]),
                                                       np.ones(1), None, "0"), steps=1)], warm_start=False)
        one.predict(values)
        alone += one.newton_iterations
    assert sweep < alone, (sweep, alone)


def _cooling(tmp_path):
    prog = tmp_path / "cool.toml"
    prog.write_text('[initial]\nfield_angle_deg = 90.0\ntemperature_K = 313.0\n'
                    '[[segments]]\nname = "field"\nsteps = 1\nfield_kA_m = 40.0\n'
                    '[[segments]]\nname = "cool"\nsteps = 3\ntemperature_K = 295.0\n')
    mf = load_model_file(PAPER, BILAYER_TINY)
    d = Dataset("d.csv", "temperature", "tip_deflection_mm", np.array([313.0, 295.0]), np.ones(2), None, "0")
    return mf, experiment_for(d, str(prog))


def test_path_dependent_run_warm_step_by_step_equals_cold(tmp_path):
    """Cooling through M_s transforms the NiTi (path dependent): a finite-difference probe (β + 10⁻⁴ relative) run
    warm keeps the cold path's load steps, each started from the previous run's solution at that step, and gives
    the cold run's NiTi phase fraction and tip deflection at every step to the Newton tolerance, with fewer Newton
    iterations; a 3 % change runs cold."""
    mf, exp = _cooling(tmp_path)
    assert not warm.isothermal(build_program(exp, mf.scales, mf.width_m))    # so never by segment ends
    sweep = experiment_for(Dataset("s.csv", "field", "tip_deflection_mm", FIELDS, np.ones(len(FIELDS)), None, "0"))
    assert warm.isothermal(build_program(sweep, mf.scales, mf.width_m))
    key = "niti.beta"
    b0 = load_model_file(PAPER).si["niti"]["beta"]
    fw, fc = ForwardModel(mf, [exp]), ForwardModel(mf, [exp], warm_start=False)
    fw.predict({key: b0})
    fc.predict({key: b0})
    (seed,) = fw._last.values()
    assert seed.steps and len(seed.ends) == 4
    n_w, n_c = fw.newton_iterations, fc.newton_iterations
    sw, rw, _ = fw._run(0, fw.model_file({key: b0 * (1 + 1e-4)}), {key: b0 * (1 + 1e-4)})
    sc, rc, _ = fc._run(0, fc.model_file({key: b0 * (1 + 1e-4)}), {key: b0 * (1 + 1e-4)})
    assert (fw.warm_runs, fw.warm_fallbacks) == (1, 0)
    assert fw.newton_iterations - n_w < fc.newton_iterations - n_c
    assert rc.states[-1].niti.phi.mean() > 0.1                 # it transformed
    assert len(rw.history) == len(rc.history) == 4
    for a, b in zip(rw.states, rc.states):
        assert np.abs(a.u - b.u).max() <= TOL * (1.0 + np.abs(b.u).max())
        assert np.allclose(a.niti.phi, b.niti.phi, rtol=0, atol=1e-7)
    fw.predict({key: b0 * 1.03})
    assert fw.warm_runs == 1


def test_path_dependent_failed_warm_start_runs_cold(tmp_path):
    """A seed Newton cannot start from: the stepwise run gives up and the program runs cold (the cold result)."""
    mf, exp = _cooling(tmp_path)
    key = "niti.beta"
    b0 = load_model_file(PAPER).si["niti"]["beta"]
    fw = ForwardModel(mf, [exp])
    fw.predict({key: b0})
    (k,) = fw._last
    fw._last[k] = warm.Seed([u + np.nan for u in fw._last[k].ends], fw._last[k].values, steps=True)
    y = fw.predict({key: b0 * (1 + 1e-4)})[0]
    assert (fw.warm_runs, fw.warm_fallbacks) == (1, 1)
    ref = ForwardModel(mf, [exp], warm_start=False).predict({key: b0 * (1 + 1e-4)})[0]
    assert np.allclose(y, ref, rtol=TOL, atol=0)
