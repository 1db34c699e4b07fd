"""Calibration (issue 19): recovery of known parameters, identifiability, bad input, the CLI round trip.

Expected values come from the parameters that generated the synthetic data (and, for the many-trial
recovery, from the Euler–Bernoulli closed form of a magnetised beam), never from the calibration's output.
"""
from __future__ import annotations

import math
import numpy as np
import pytest

from gripper_twin.calibrate import calibrate
from gripper_twin.calibrate.data import Dataset, read_csv, write_csv
from gripper_twin.calibrate.experiment import experiment_for
from gripper_twin.calibrate.fit import fit
from gripper_twin.calibrate.forward import ForwardModel
from gripper_twin.calibrate.parameters import Parameter, parameters
from gripper_twin.calibrate.report import analyse
from gripper_twin.errors import ParameterError
from gripper_twin.io import data_path
from gripper_twin.model_file import load_model_file, write_model_file
from gripper_twin.units import MU0

PAPER = str(data_path("models", "paper_finger", "model.toml"))
TINY = {"geometry.niti_thickness_mm": 0.0, "solver.mesh": "10,1,2", "solver.order": 2}   # pure MAE, P2, 20 cells
G_TRUE, MR_TRUE = 1000.0, 245.3171      # kPa, kA/m: the paper finger's (model.toml)
FIELDS = np.array([2.0, 4.0, 6.0, 8.0])  # kA/m


def _pure_mae():
    return load_model_file(PAPER, TINY)


def _synthetic(mf, values, x, response="tip_deflection_mm", noise=0.02, seed=0, program=None):
    d = Dataset("synthetic.csv", "field", response, np.asarray(x, float), np.ones(len(x)), None, "0")
    y = ForwardModel(mf, [experiment_for(d, program)]).predict(values)[0]
    s = noise * np.abs(y) + 1e-12
    rng = np.random.default_rng(seed)
    return Dataset("synthetic.csv", "field", response, d.x, y + s * rng.standard_normal(len(y)), s, "0")


# ------------------------------------------------------------------ closed form: many trials are affordable


class _EulerBernoulli:
    """Plane-strain Euler–Bernoulli pure-MAE cantilever (linear regime): a uniform magnetic couple
    c = mu0 M_r H per volume gives w = c h L³ / (3 E'I) = 4 c L³ / (E' h²); a tip force per width f gives
    w = f L³ / (3 E'I) = 4 f L³ / (E' h³); E' = 2 G / (1 - nu) (plane strain, E = 2 G (1 + nu))."""

    L, h, nu = 0.05, 0.005, 0.495

    def __init__(self, experiments):
        self.experiments = experiments   # [(data, kind)] with kind "field" (x in kA/m) or "force" (x in N/m)
        self.runs = 0

    def predict(self, values):
        G = values["mae.shear_modulus_kPa"] * 1e3
        Mr = values["mae.remanent_magnetization_kA_m"] * 1e3
        Ep = 2 * G / (1 - self.nu)
        out = []
        for e in self.experiments:
            if e.kind == "field":
                out.append(4 * MU0 * Mr * e.data.x * 1e3 * self.L ** 3 / (Ep * self.h ** 2) * 1e3)
            else:
                out.append(4 * e.data.x * self.L ** 3 / (Ep * self.h ** 3) * 1e3)
        return out


class _Exp:
    def __init__(self, data, kind):
        self.data, self.kind = data, kind


def _eb_trial(seed, noise=0.03):
    rng = np.random.default_rng(seed)
    truth = {"mae.shear_modulus_kPa": G_TRUE, "mae.remanent_magnetization_kA_m": MR_TRUE}
    xs = {"field": np.linspace(1, 12, 12), "force": np.array([0.5, 1.0, 1.5])}
    exps = [_Exp(Dataset(k, "field", "tip_deflection_mm", x, np.ones(len(x)), None, ""), k) for k, x in xs.items()]
    ys = _EulerBernoulli(exps).predict(truth)
    exps = [_Exp(Dataset(e.kind, "field", "tip_deflection_mm", e.data.x, y * (1 + noise * rng.standard_normal(len(y))),
                         noise * np.abs(y), ""), e.kind) for e, y in zip(exps, ys)]
    params = [Parameter("mae.shear_modulus_kPa", 700.0, 300.0, 3000.0),
              Parameter("mae.remanent_magnetization_kA_m", 300.0, 80.0, 800.0)]
    rep = analyse(fit(_EulerBernoulli(exps), params))
    return truth, rep


def test_recovery_closed_form_trials():
    """100 seeded trials, 3 % noise: each true value inside its 95 % interval in >= 90 % of the trials.
    (100 rather than 50: with an exact 95 % coverage, 50 trials fall below 90 % with probability 0.12 and
    100 with 0.03; seeds 0-49 alone give 44/50 and 45/50, 300 trials 95.3 % and 94.3 %.)"""
    hits = {"mae.shear_modulus_kPa": 0, "mae.remanent_magnetization_kA_m": 0}
    for seed in range(100):
        truth, rep = _eb_trial(seed)
        assert rep.identifiable
        for k in hits:
            lo, hi = rep.intervals[k]
            hits[k] += lo <= truth[k] <= hi
    assert min(hits.values()) >= 90, hits


def test_field_sweep_alone_names_the_ratio_closed_form():
    """Without the force data only M_r / G is identifiable: one combination with exponents (-1, +1)."""
    truth = {"mae.shear_modulus_kPa": G_TRUE, "mae.remanent_magnetization_kA_m": MR_TRUE}
    x = np.linspace(1, 12, 12)
    e = _Exp(Dataset("f", "field", "tip_deflection_mm", x, np.ones(12), None, ""), "field")
    y = _EulerBernoulli([e]).predict(truth)[0] * (1 + 0.02 * np.random.default_rng(1).standard_normal(12))
    e = _Exp(Dataset("f", "field", "tip_deflection_mm", x, y, 0.02 * np.abs(y), ""), "field")
    params = [Parameter("mae.shear_modulus_kPa", 700.0, 300.0, 3000.0),
              Parameter("mae.remanent_magnetization_kA_m", 300.0, 80.0, 800.0)]
    rep = analyse(fit(_EulerBernoulli([e]), params))
    assert not rep.identifiable and len(rep.combinations) == 1
    c = rep.combinations[0]
    assert c.exponents == {"mae.shear_modulus_kPa": -1.0, "mae.remanent_magnetization_kA_m": 1.0}
    assert c.lo <= MR_TRUE / G_TRUE <= c.hi and abs(c.value / (MR_TRUE / G_TRUE) - 1) < 0.03


# ------------------------------------------------------------------ the FE forward model


def test_fe_identifiability_pure_mae_sweep():
    """FE, pure-MAE beam, field sweep, fitting (G, M_r) from a wrong start: only M_r / G, at its true value."""
    mf = _pure_mae()
    d = _synthetic(mf, {}, FIELDS, noise=0.01, seed=2)
    mf0 = load_model_file(PAPER, {**TINY, "mae.shear_modulus_kPa": 800.0, "mae.remanent_magnetization_kA_m": 300.0})
    cal = calibrate(mf0, [d], ["mae.shear_modulus_kPa", "mae.remanent_magnetization_kA_m"])
    rep = cal.report
    assert not rep.identifiable and rep.intervals["mae.shear_modulus_kPa"] is None
    (c,) = rep.combinations
    assert c.exponents == {"mae.shear_modulus_kPa": -1.0, "mae.remanent_magnetization_kA_m": 1.0}
    assert c.lo <= MR_TRUE / G_TRUE <= c.hi
    # the written values keep the start's unidentified direction (G M_r) and the fitted ratio
    v = cal.values
    assert math.isclose(v["mae.remanent_magnetization_kA_m"] / v["mae.shear_modulus_kPa"], c.value, rel_tol=1e-6)
    assert math.isclose(v["mae.remanent_magnetization_kA_m"] * v["mae.shear_modulus_kPa"], 800.0 * 300.0, rel_tol=1e-3)


def test_fe_mass_loaded_program_separates_G_and_Mr(tmp_path):
    """A dead weight on the tip (zero field), then the field: G and M_r both identifiable, truth inside."""
    prog = tmp_path / "loaded.toml"
    prog.write_text('[initial]\nfield_angle_deg = 90.0\ntemperature_K = 313.0\n'
                    '[[segments]]\nname = "weight"\nsteps = 1\ntip_force_N = [0.0, 0.05]\n'
                    + "".join(f'[[segments]]\nname = "f{i}"\nsteps = 1\nfield_kA_m = {h}\n' for i, h in enumerate(FIELDS)))
    mf = _pure_mae()
    x = np.r_[0.0, FIELDS]
    d = _synthetic(mf, {}, x, noise=0.01, seed=4, program=str(prog))
    mf0 = load_model_file(PAPER, {**TINY, "mae.shear_modulus_kPa": 800.0, "mae.remanent_magnetization_kA_m": 300.0})
    cal = calibrate(mf0, [d], ["mae.shear_modulus_kPa", "mae.remanent_magnetization_kA_m"], program=str(prog))
    assert cal.report.identifiable
    for k, t in (("mae.shear_modulus_kPa", G_TRUE), ("mae.remanent_magnetization_kA_m", MR_TRUE)):
        lo, hi = cal.report.intervals[k]
        assert lo <= t <= hi, (k, lo, hi)


def test_fe_recovery_trials():
    """FE, 5 seeded trials with 2 % noise, fitting M_r: the true value inside the 95 % interval in all but at most
    one (binomial: P(>= 4 of 5 | 95 %) = 0.98)."""
    mf = _pure_mae()
    hits = 0
    mf0 = load_model_file(PAPER, {**TINY, "mae.remanent_magnetization_kA_m": 180.0})
    for seed in range(5):
        d = _synthetic(mf, {}, FIELDS, noise=0.02, seed=10 + seed)
        rep = calibrate(mf0, [d], ["mae.remanent_magnetization_kA_m"]).report
        lo, hi = rep.intervals["mae.remanent_magnetization_kA_m"]
        hits += lo <= MR_TRUE <= hi
    assert hits >= 4


# ------------------------------------------------------------------ data files and bad input


def test_csv_units_and_mT(tmp_path):
    p = tmp_path / "b.csv"
    p.write_text("field_mT, tip_rotation_deg, sigma\n# comment\n1.2566370614359172, 3.0, 0.1\n")
    d = read_csv(p)
    assert d.input == "field" and d.response == "tip_rotation_deg"
    assert math.isclose(d.x[0], 1.0, rel_tol=1e-12)   # B = mu0 H: 1.2566 mT <-> 1 kA/m
    assert len(d.sha256) == 64


class _Run:
    def __init__(self, returncode, stderr):
        self.returncode, self.stderr = returncode, stderr


def _cli(capsys, *args):
    """``gripper-twin calibrate ARGS`` in this process (the entry point main(); its exit status and stderr)."""
    from gripper_twin.cli import main

    capsys.readouterr()
    rc = main(["calibrate", *args])
    return _Run(rc, capsys.readouterr().err)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    t = tmp_path_factory.mktemp("cal")
    mf = _pure_mae()
    write_model_file(t / "m.toml", mf.model, mf.scales, steps=mf.steps, field_steps=mf.field_steps, name="mae")
    write_model_file(t / "bad_bounds.toml", mf.model, mf.scales, name="mae")
    txt = (t / "bad_bounds.toml").read_text() + "\n[bounds.mae]\nshear_modulus_kPa = [2000.0, 3000.0]\n"
    (t / "bad_bounds.toml").write_text(txt)
    good = t / "good.csv"
    d = _synthetic(mf, {"mae.remanent_magnetization_kA_m": 200.0}, FIELDS, noise=0.02, seed=7)
    write_csv(good, "field_kA_m", d.x, "tip_deflection_mm", d.y, d.sigma)
    (t / "nounit.csv").write_text("field, tip_deflection_mm\n1, 2\n")
    (t / "unknown.csv").write_text("field_kA_m, bend_mm\n1, 2\n")
    (t / "nan.csv").write_text("field_kA_m, tip_deflection_mm\n1, 2\n2, nan\n")
    return t


@pytest.mark.parametrize("case, args, words", [
    ("no unit", ["--data", "nounit.csv", "--fit", "mae.shear_modulus_kPa"], "has no unit"),
    ("unknown column", ["--data", "unknown.csv", "--fit", "mae.shear_modulus_kPa"], "unknown column"),
    ("nan row", ["--data", "nan.csv", "--fit", "mae.shear_modulus_kPa"], "NaN"),
    ("unknown key", ["--data", "good.csv", "--fit", "mae.shear_modulus"], "not a model-file key"),
    ("not numeric", ["--data", "good.csv", "--fit", "mae.law"], "not a finite number"),
])
def test_bad_input_one_line_exit_2(files, capsys, case, args, words):
    args = [a if not a.endswith(".csv") else str(files / a) for a in args]
    r = _cli(capsys, "--model", str(files / "m.toml"), *args)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], r.stderr


def test_bounds_excluding_start(files, capsys):
    r = _cli(capsys, "--model", str(files / "bad_bounds.toml"), "--data", str(files / "good.csv"), "--fit", "mae.shear_modulus_kPa")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "excludes" in r.stderr
    mf = _pure_mae()
    with pytest.raises(ParameterError, match="exclude the start"):
        parameters(mf, ["mae.shear_modulus_kPa"], {"mae.shear_modulus_kPa": (10.0, 20.0)})


def test_cli_round_trip(files, tmp_path, capsys):
    """Calibrate M_r (truth 200 kA/m) from the paper's 245; the written file reads back, other commands accept it."""
    out, js = tmp_path / "cal.toml", tmp_path / "cal.json"
    r = _cli(capsys, "--model", str(files / "m.toml"), "--data", str(files / "good.csv"), "--fit",
             "mae.remanent_magnetization_kA_m", "--out", str(out), "--json", str(js))
    assert r.returncode == 0, r.stderr
    mf = load_model_file(out)
    assert abs(mf.scales.field_to_kA_m(mf.model.mae.Mr) / 200.0 - 1) < 0.05
    assert mf.provenance["data"]["good.csv"] == read_csv(files / "good.csv").sha256
    lo, hi = mf.provenance["ci95"]["mae__remanent_magnetization_kA_m"]
    assert lo <= 200.0 <= hi


def test_cli_method_trf(files, tmp_path, capsys):
    """--method trf (SciPy least_squares, finite differences) recovers the truth (200 kA/m) as the default does."""
    out = tmp_path / "cal_trf.toml"
    r = _cli(capsys, "--model", str(files / "m.toml"), "--data", str(files / "good.csv"), "--fit",
             "mae.remanent_magnetization_kA_m", "--method", "trf", "--out", str(out))
    assert r.returncode == 0, r.stderr
    lo, hi = load_model_file(out).provenance["ci95"]["mae__remanent_magnetization_kA_m"]
    assert lo <= 200.0 <= hi
    with pytest.raises(SystemExit) as e:
        _cli(capsys, "--model", str(files / "m.toml"), "--data", str(files / "good.csv"), "--fit",
             "mae.remanent_magnetization_kA_m", "--method", "lm")
    assert e.value.code == 2 and "--method" in capsys.readouterr().err

def test_fe_prediction_upper_half():
    """Calibrate M_r on the lower half of a sweep (large, nonlinear deflections), predict the upper half: the
    noise-free truth of the upper half lies between the predictions at the ends of the 95 % interval."""
    mf = load_model_file(PAPER, {**TINY, "mae.remanent_magnetization_kA_m": 180.0})
    truth = {"mae.remanent_magnetization_kA_m": MR_TRUE}
    x = np.linspace(3.0, 18.0, 6)
    full = _synthetic(mf, truth, x, noise=0.02, seed=21)
    lower = Dataset("lower.csv", "field", full.response, x[:3], full.y[:3], full.sigma[:3], "0")
    rep = calibrate(mf, [lower], ["mae.remanent_magnetization_kA_m"]).report
    lo, hi = rep.intervals["mae.remanent_magnetization_kA_m"]
    upper = Dataset("upper.csv", "field", full.response, x[3:], full.y[3:], None, "0")
    fm = ForwardModel(mf, [experiment_for(upper)])
    exact = fm.predict(truth)[0]
    p_lo, p_hi = (fm.predict({"mae.remanent_magnetization_kA_m": v})[0] for v in (lo, hi))
    assert np.all(p_lo <= exact) and np.all(exact <= p_hi)
    assert exact[-1] / 50.0 > 0.3   # the upper half is well outside the linear regime (tip deflection > 0.3 L)


# ------------------------------------------------------------------ the optimiser and its Jacobian (round 4)


BILAYER_TINY = {"solver.mesh": "10,1,2", "solver.order": 2}   # the paper finger with its NiTi layer, 20 cells


def _params(mf, keys):
    from gripper_twin.calibrate.parameters import parameters

    return parameters(mf, keys)


@pytest.mark.parametrize("response, dimension", [("tip_deflection_mm", 2), ("tip_rotation_deg", 2),
                                                 ("tip_deflection_mm", 3)])
def test_tangent_sensitivities_match_finite_differences(response, dimension):
    """The direct sensitivities (one back-substitution with the FE tangent per parameter) equal central
    differences of whole FE runs, for the MAE modulus (which also changes the field unit), M_r and the NiTi
    modulus, on the bi-layer finger (2-D, and the 3-D finger on one row of elements)."""
    from gripper_twin.calibrate.parameters import held_with

    over = BILAYER_TINY if dimension == 2 else {"solver.dimension": 3, "solver.mesh": "10,1,2,1"}
    mf = load_model_file(PAPER, over)
    keys = ["mae.shear_modulus_kPa", "mae.remanent_magnetization_kA_m", "niti.E_A_MPa"][:3 if dimension == 2 else 2]
    fields = np.array([40.0, 120.0]) if dimension == 2 else np.array([120.0])
    d = Dataset("d.csv", "field", response, fields, np.ones(len(fields)), None, "0")
    fm = ForwardModel(mf, [experiment_for(d)], held_with(mf, keys))
    ps = _params(mf, keys)
    x0 = np.array([p.to_x(p.start) for p in ps])
    runs = fm.runs
    (pred,), (J,) = fm.predict_and_jacobian(ps, x0)
    assert fm.runs - runs == 1            # the Jacobian came without extra FE runs
    h = 1e-3
    for j in range(len(ps)):
        ends = []
        for sgn in (1, -1):
            xj = x0.copy()
            xj[j] += sgn * h
            ends.append(fm.predict({p.key: p.from_x(v) for p, v in zip(ps, xj)})[0])
        fd = (ends[0] - ends[1]) / (2 * h)
        assert np.allclose(J[:, j], fd, rtol=1e-5, atol=1e-8 * np.abs(fd).max()), (keys[j], J[:, j], fd)


def test_sensitivities_fall_back_to_differences_when_the_niti_transforms(tmp_path):
    """Cooling through M_s makes the run path dependent: the tangent's sensitivities do not apply and the
    Jacobian comes from whole runs (it still equals central differences)."""
    from gripper_twin.calibrate import sensitivity

    prog = tmp_path / "cool.toml"
    prog.write_text('[initial]\nfield_angle_deg = 90.0\ntemperature_K = 313.0\n'
                    '[[segments]]\nname = "field"\nsteps = 1\nfield_kA_m = 40.0\n'
                    '[[segments]]\nname = "cool"\nsteps = 2\ntemperature_K = 300.0\n')
    mf = load_model_file(PAPER, BILAYER_TINY)
    d = Dataset("d.csv", "temperature", "tip_deflection_mm", np.array([313.0, 300.0]), np.ones(2), None, "0")
    exp = experiment_for(d, str(prog))
    fm = ForwardModel(mf, [exp])
    ps = _params(mf, ["mae.remanent_magnetization_kA_m"])
    x0 = np.array([ps[0].to_x(ps[0].start)])
    solver = fm._solver(mf.model)
    from gripper_twin.calibrate.experiment import build_program

    res = solver.run(build_program(exp, mf.scales, mf.width_m), keep_states=True)
    assert not sensitivity.applicable(res, exp, solver.initial_state().niti)
    (pred,), (J,) = fm.predict_and_jacobian(ps, x0)
    h = 1e-3
    ends = [fm.predict({ps[0].key: ps[0].from_x(x0[0] + s * h)})[0] for s in (1, -1)]
    assert np.allclose(J[:, 0], (ends[0] - ends[1]) / (2 * h), rtol=1e-3)


class _LinearLog:
    """pred = A @ ln(values) + b: a linear least-squares problem in the fit coordinates (log space)."""

    def __init__(self, A, b, y, keys):
        self.A, self.b, self.keys = A, b, keys
        self.experiments = [_Exp(Dataset("l", "field", "tip_deflection_mm", np.arange(len(y), dtype=float), y,
                                         np.ones(len(y)), ""), "field")]
        self.runs = 0

    def predict(self, values):
        self.runs += 1
        return [self.A @ np.log([values[k] for k in self.keys]) + self.b]


def test_gauss_newton_solves_a_linear_problem_in_one_step_and_keeps_the_null_direction():
    """Linear in the fit coordinates: the optimum is numpy's least-squares solution after one step; with two
    equal columns the direction (1, -1) is not identifiable, the fit keeps the start's component along it and
    the report names the product of the two."""
    rng = np.random.default_rng(3)
    keys = ["mae.shear_modulus_kPa", "mae.remanent_magnetization_kA_m"]
    A = rng.standard_normal((8, 2))
    y = A @ np.log([700.0, 300.0]) + 0.1 * rng.standard_normal(8)
    params = [Parameter(keys[0], 1000.0, 100.0, 10000.0), Parameter(keys[1], 200.0, 20.0, 2000.0)]
    fr = fit(_LinearLog(A, 0.0, y, keys), params)
    assert np.allclose(fr.x, np.linalg.lstsq(A, y, rcond=None)[0], rtol=0, atol=1e-6)
    assert fr.nfev == 2
    A2 = np.c_[A[:, 0], A[:, 0]]
    y = A2 @ np.log([700.0, 300.0]) + 0.1 * rng.standard_normal(8)
    fr = fit(_LinearLog(A2, 0.0, y, keys), params)
    x0 = np.log([1000.0, 200.0])
    assert abs((fr.x - x0) @ np.array([1.0, -1.0])) < 1e-9   # no step along the null direction
    rep = analyse(fr)
    assert not rep.identifiable and len(rep.combinations) == 1 and len(rep.unidentified_bounds) == 1
    c = rep.combinations[0]
    assert c.exponents == {keys[0]: 1.0, keys[1]: 1.0}
    ls = np.linalg.lstsq(A[:, :1], y, rcond=None)[0][0]      # the fitted ln(G M_r)
    assert math.isclose(math.log(c.value), ls, abs_tol=1e-6)
    assert rep.unidentified_bounds[0]["half_width_95"] > rep.unidentified_bounds[0]["box"]


def test_bilayer_sweep_converges_in_few_evaluations():
    """The speed benchmark's case on a coarse mesh: the bi-layer finger, 12 fields, fitting (G, M_r). At 313 K the
    NiTi carries the bending and G is practically unidentifiable: the fit takes at most 5 forward evaluations
    (FE runs, each with its Jacobian) instead of walking the flat direction, names one combination, and its
    interval contains the combination's value at the parameters that generated the data."""
    mf = load_model_file(PAPER, BILAYER_TINY)
    truth = {"mae.shear_modulus_kPa": 1200.0, "mae.remanent_magnetization_kA_m": 220.0}
    d = _synthetic(mf, truth, np.linspace(10, 120, 12), noise=0.02, seed=1)
    cal = calibrate(mf, [d], list(truth))
    assert cal.fit.nfev <= 5 and cal.fit.runs <= 5, (cal.fit.nfev, cal.fit.runs)
    rep = cal.report
    assert not rep.identifiable and len(rep.combinations) == 1
    c = rep.combinations[0]
    value = math.prod(truth[k] ** e for k, e in c.exponents.items())
    assert c.lo <= value <= c.hi and c.exponents["mae.remanent_magnetization_kA_m"] == 1.0
    assert rep.unidentified_bounds[0]["half_width_95"] > rep.unidentified_bounds[0]["box"]


def test_recovery_benchmark_few_trials():
    """The FE recovery benchmark (python -m gripper_twin.calibrate.benchmark recovery), 4 trials on a coarse mesh,
    a dead weight then 4 fields, 1-5 % noise: G and M_r inside their 95 % intervals in at least 3 of 4 trials each
    (P >= 0.986 each at the nominal coverage)."""
    from gripper_twin.calibrate.benchmark import recovery

    r = recovery(4, mesh="10,1,2", fields=[10.0, 25.0, 40.0, 60.0])
    assert min(r["hits"].values()) >= 3, r


def test_reused_finger_matches_a_fresh_one():
    """The forward model keeps one finger (mesh, patterns, PARDISO analyses) across parameter sets without
    releasing its factorisations (the earlier workaround for an MKL crash, fixed in linsolve's thread handling):
    alternating parameter sets give the predictions of a finger built fresh for each."""
    mf = load_model_file(PAPER, BILAYER_TINY)
    d = Dataset("d.csv", "field", "tip_deflection_mm", np.array([30.0, 90.0]), np.ones(2), None, "0")
    fm = ForwardModel(mf, [experiment_for(d)])
    sets = [{"mae.shear_modulus_kPa": g, "mae.remanent_magnetization_kA_m": m} for g, m in
            ((1000.0, 245.0), (2500.0, 120.0), (1000.0, 245.0), (600.0, 400.0))]
    reused = [fm.predict(v)[0] for v in sets]
    assert len(fm._solvers) == 1
    for v, y in zip(sets, reused):
        fresh = ForwardModel(mf, [experiment_for(d)]).predict(v)[0]
        assert np.allclose(y, fresh, rtol=1e-7, atol=0), (v, y, fresh)
    assert np.allclose(reused[0], reused[2], rtol=1e-7, atol=0)


def test_robust_loss_discounts_an_outlier_closed_form():
    """soft_l1 (iteratively reweighted Gauss-Newton): one data point 30 % off (10 sigma) pulls the linear fit of
    (G, M_r) away from the generating values; the robust fit stays within 3 % of them."""
    truth = {"mae.shear_modulus_kPa": G_TRUE, "mae.remanent_magnetization_kA_m": MR_TRUE}
    xs = {"field": np.linspace(1, 12, 12), "force": np.array([0.5, 1.0, 1.5])}
    exps = [_Exp(Dataset(k, "field", "tip_deflection_mm", x, np.ones(len(x)), None, ""), k) for k, x in xs.items()]
    ys = _EulerBernoulli(exps).predict(truth)
    rng = np.random.default_rng(0)
    noisy = [y * (1 + 0.01 * rng.standard_normal(len(y))) for y in ys]
    noisy[0][5] *= 1.3
    exps = [_Exp(Dataset(e.kind, "field", "tip_deflection_mm", e.data.x, y, 0.03 * np.abs(y0), ""), e.kind)
            for e, y, y0 in zip(exps, noisy, ys)]
    params = [Parameter("mae.shear_modulus_kPa", 700.0, 300.0, 3000.0),
              Parameter("mae.remanent_magnetization_kA_m", 300.0, 80.0, 800.0)]
    err = {}
    for loss in ("linear", "soft_l1"):
        fr = fit(_EulerBernoulli(exps), params, loss=loss)
        err[loss] = max(abs(fr.values[k] / truth[k] - 1) for k in truth)
    assert err["soft_l1"] < 0.03 and err["soft_l1"] < 0.5 * err["linear"], err


def test_forward_failures_along_every_step_raise_one_line():
    """A forward model that fails (ConvergenceError) at every point but the start: the fit refuses loudly instead
    of returning the start as a minimum."""
    from gripper_twin.errors import ConvergenceError

    keys = ["mae.shear_modulus_kPa", "mae.remanent_magnetization_kA_m"]
    A = np.random.default_rng(0).standard_normal((6, 2))
    model = _LinearLog(A, 0.0, A @ np.log([700.0, 300.0]), keys)
    start = np.log([1000.0, 200.0])
    good = model.predict

    def predict(values):
        if not np.allclose(np.log([values[k] for k in keys]), start, rtol=0, atol=1e-3):
            raise ConvergenceError("Newton failed in segment 'p3'")
        return good(values)

    model.predict = predict
    params = [Parameter(keys[0], 1000.0, 100.0, 10000.0), Parameter(keys[1], 200.0, 20.0, 2000.0)]
    with pytest.raises(ConvergenceError, match="no point along the step") as e:
        fit(model, params)
    assert "\n" not in str(e.value) and "Newton failed" in str(e.value)
