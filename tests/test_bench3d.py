"""The 3-D benchmarks' arithmetic (Richardson with non-uniform ratios, mesh scaling) and their CLI options."""
from __future__ import annotations

import subprocess
import sys

import pytest

from gripper_twin.bench.accuracy3d import richardson_nonuniform
from gripper_twin.bench.scaling3d import scaled_mesh3


@pytest.mark.parametrize("p", [1.0, 1.7, 3.0])
def test_richardson_with_nonuniform_ratios_recovers_limit_and_order(p):
    h = (0.31, 0.2, 0.117)                 # ratios 1.55 and 1.71, as the 3-D levels' N^(-1/3)
    T = [2.5 - 0.8 * x ** p for x in h]
    T_inf, p_obs = richardson_nonuniform(h, T)
    assert p_obs == pytest.approx(p, rel=1e-8)
    assert T_inf == pytest.approx(2.5, rel=1e-10)


def test_richardson_refuses_non_monotone_sequences():
    assert richardson_nonuniform((0.3, 0.2, 0.1), (1.0, 1.1, 1.05)) == (None, None)


def test_scaled_meshes_grow_every_direction():
    assert scaled_mesh3(1.0) == (10, 1, 2, 1)
    assert scaled_mesh3(2.0) == (20, 2, 4, 2)
    assert scaled_mesh3(0.5) == (5, 1, 1, 1)


@pytest.mark.parametrize("argv, key", [
    (["bench", "accuracy", "--dim", "3", "--plot", "x.png"], "--plot"),
    (["bench", "accuracy", "--dim", "3", "--from-json", "x.json"], "--from-json"),
    (["bench", "scaling", "--dim", "3", "--scales", "1,20"], "--scales"),
    (["bench", "scaling", "--dim", "4"], "--dim"),
])
def test_dim3_options_refused_in_one_line(argv, key):
    p = subprocess.run([sys.executable, "-m", "gripper_twin.cli", *argv], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert key in p.stderr and len(p.stderr.strip().splitlines()) <= 2 and "Traceback" not in p.stderr
