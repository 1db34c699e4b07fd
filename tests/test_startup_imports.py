"""What an FE run imports: the command layer and a 2-D ``program`` import neither gymnasium, mujoco, rerun nor
scipy.spatial (start-up time, issue 17), and ``import gripper_twin`` still registers the gymnasium ids once
gymnasium is imported (before or after it)."""
from __future__ import annotations

import subprocess
import sys

import numpy as np


def _run(code: str) -> str:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


def test_fe_program_imports_no_env_sim_or_replay_library():
    code = ("import sys\nfrom gripper_twin.cli import main\n"
            "assert main(['program', '--mesh', '6,1,2', '--steps', '1']) == 0\n"
            "print(sorted(m for m in ('gymnasium', 'mujoco', 'rerun', 'scipy.spatial', 'scipy.special') if m in sys.modules))")
    assert _run(code) == "[]"


def test_ids_are_registered_whether_gymnasium_comes_first_or_later():
    ids = "print(sorted(k for k in gymnasium.registry if k.startswith('GripperTwin/')))"
    expected = "['GripperTwin/Grasp-v0', 'GripperTwin/GraspSwitch-v0']"
    assert _run(f"import gripper_twin, sys\nassert 'gymnasium' not in sys.modules\nimport gymnasium\n{ids}") == expected
    assert _run(f"import gymnasium, gripper_twin\n{ids}") == expected
    assert _run(f"import gripper_twin\nfrom gymnasium import spaces\nimport gymnasium\n{ids}") == expected


def test_probe_matrix_matches_scikit_fem_and_interpolates_linear_fields_exactly():
    """fe.solver.probe_matrix (all elements tested) = scikit-fem's probes (KD-tree finder), and it gives the
    exact value of a linear field (P2 interpolates it exactly) at random points and on the end face."""
    from gripper_twin.fe import Cantilever, Model, SolverSettings
    from gripper_twin.fe.solver import probe_matrix

    c = Cantilever(Model(solver=SolverSettings(mesh=(10, 2, 3))))
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform([0.0, 0.0], [10.0, 1.0], (20, 2)).T,
                        [[10.0 - 1e-10] * 3, [0.5, 1e-10, 1.0 - 1e-10]]], axis=1)
    P = probe_matrix(c.basis, x)
    assert abs(P - c.basis.probes(x).tocsr()).max() < 1e-14
    d = c.basis.doflocs
    f = 2.0 * d[0] - 3.0 * d[1] + 0.5
    assert np.abs(P @ f - (2.0 * x[0] - 3.0 * x[1] + 0.5)).max() < 1e-12
