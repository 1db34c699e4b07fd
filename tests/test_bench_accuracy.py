"""``gripper-twin bench accuracy --quick``: structure of the JSON, convergence with mesh and steps.

The full ``bench accuracy`` is a benchmark (tens of minutes), not a test; ``--quick`` takes well under two
minutes on two cores. Timings are not asserted (shared machines); only accuracy trends and structure.
"""
import json
import math

import pytest

from gripper_twin.bench.accuracy_numerics import observed_order, pareto_front, richardson
from gripper_twin.bench.scaling import fit_exponent
from gripper_twin.cli import main


def test_richardson_and_observed_order_exact_on_a_power_law():
    u = lambda n: 3.0 + 0.7 * n ** -2.0  # noqa: E731
    p = observed_order((5, 10, 20), (u(5), u(10), u(20)))
    assert p == pytest.approx(2.0, rel=1e-9)
    assert richardson(10, u(10), 20, u(20), p) == pytest.approx(3.0, rel=1e-12)
    p = observed_order((4, 6, 11), (u(4), u(6), u(11)))  # general ratios
    assert p == pytest.approx(2.0, rel=1e-9)
    assert observed_order((2, 4, 8), (1.0, 2.0, 1.5)) is None  # not monotone


def test_pareto_front_and_fit():
    pts = [(1.0, 0.5), (2.0, 0.1), (1.5, 0.6), (3.0, 0.1), (4.0, 0.01), (0.5, 0.9)]
    assert pareto_front(pts) == [5, 0, 1, 4]
    b, a, r2 = fit_exponent([100, 1000, 10000], [2.0, 2.0 * 10 ** 1.5, 2.0 * 10 ** 3.0])
    assert b == pytest.approx(1.5) and a == pytest.approx(2.0 / 100 ** 1.5) and r2 == pytest.approx(1.0)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "acc.json"
    png = out.with_suffix(".png")
    assert main(["bench", "accuracy", "--quick", "--json", str(out), "--plot", str(png)]) == 0
    assert png.stat().st_size > 10_000
    return json.loads(out.read_text())


def test_quick_structure(quick):
    for k in ("design", "reference", "mesh_convergence", "configs", "pareto_front", "recommended_default", "presets",
              "step_order", "memory_method", "time_metric"):
        assert k in quick, k
    assert set(quick["presets"]) == {"draft", "default", "fine"}
    ref = quick["reference"]
    assert ref["steps"][1] == 2 * ref["steps"][0]
    assert all(math.isfinite(ref["tip_uy"][s]) and ref["tip_uy"][s] > 0 for s in ("cooled", "field_off"))
    assert 0.0 <= ref["mesh_uncertainty"] < 0.05
    ok = [c for c in quick["configs"] if c["status"] == "ok"]
    assert len(ok) >= 8
    for c in ok:
        for k in ("dofs", "newton_iterations", "wall_s", "cpu_s", "peak_rss_mib", "rel_error", "max_error", "timing"):
            assert k in c, (c["key"], k)
        assert c["dofs"] > 0 and c["newton_iterations"] > 0 and c["wall_s"] > 0 and c["peak_rss_mib"] >= 0
    # the front is non-dominated and sorted: time up, error down
    front = [next(c for c in ok if c["key"] == k) for k in quick["pareto_front"]]
    assert front and all(a["time_s"] <= b["time_s"] and a["max_error"] > b["max_error"] for a, b in zip(front, front[1:]))
    for name, p in quick["presets"].items():
        if p["config"]:
            assert p["robust_error"] < p["target_error"]
            assert p["config"] in quick["pareto_front_robust"]
    assert quick["recommended_default"]["config"] == quick["presets"]["default"]["config"]
    # P1 locks: far worse than P2 at comparable dofs
    p1 = [c for c in ok if c["order"] == 1]
    assert p1 and min(c["max_error"] for c in p1) > 0.1


def test_quick_error_decreases_with_mesh_refinement_p2(quick):
    ok = {c["key"]: c for c in quick["configs"] if c["status"] == "ok"}
    sweep = [c for c in ok.values() if "mesh-P2" in c["sweeps"]]
    sweep.sort(key=lambda c: c["dofs"])
    assert len(sweep) >= 3
    errs = [c["max_error"] for c in sweep]
    assert all(a > b for a, b in zip(errs, errs[1:])), errs
    mesh_only = [max(c["mesh_error"].values()) for c in sweep]
    assert all(a > b for a, b in zip(mesh_only, mesh_only[1:])), mesh_only
    assert mesh_only[-1] == 0.0  # the finest level is the reference mesh


def test_quick_error_decreases_with_steps(quick):
    # step error against the step-extrapolated value on the same mesh (the total error against the fine-mesh
    # reference can grow with the steps: the step error and the mesh error of a coarse mesh have opposite signs)
    sweep = [c for c in quick["configs"] if c["status"] == "ok" and "steps" in c["sweeps"]]
    sweep.sort(key=lambda c: c["steps"])
    assert len(sweep) >= 3
    errs = [max(c["step_error"].values()) for c in sweep]
    assert all(a > b for a, b in zip(errs, errs[1:])), errs
    p = quick["step_order"]["p_used"]
    assert 1.5 < p < 2.5  # the exp-trapezoid integrator is second order
