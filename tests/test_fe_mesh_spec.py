"""MeshSpec.from_level: the one parser of mesh levels, "nx,nN,nM" strings (the CLI's --mesh) and tuples."""
from __future__ import annotations

import pytest

from gripper_twin.errors import ParameterError
from gripper_twin.fe import SolverSettings
from gripper_twin.fe.mesh import MESH_LEVELS, MeshSpec


def test_string_tuple_and_level_agree():
    assert MeshSpec.from_level("40,3,6") == MeshSpec.from_level((40, 3, 6)) == MeshSpec.from_level("default")
    assert MeshSpec.from_level(" 20, 2 ,4") == MeshSpec(*MESH_LEVELS["coarse"])
    assert SolverSettings(mesh="20,2,4").mesh == "20,2,4"  # validated at construction, parsed where used


@pytest.mark.parametrize("value, words", [
    ("12,x,3", ("mesh", "nx,nN,nM", "'12,x,3'")),
    ("12,2", ("mesh", "(nx, nN, nM)")),
    ("12,2,3,4", ("mesh", "(nx, nN, nM)")),
    ("0,2,3", ("nx", "[1, 2000]")),
    ("12,0,3", ("nN", "[1, 2000]")),
    ("ultra", ("mesh", "coarse", "xxfine", "(nx, nN, nM)")),
    ((12, 2), ("mesh", "(nx, nN, nM)")),
])
def test_bad_mesh_names_the_parameter_and_what_is_allowed(value, words):
    with pytest.raises(ParameterError) as e:
        MeshSpec.from_level(value)
    msg = str(e.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg


@pytest.mark.parametrize("h_N", [5e-324, 1e-300, 1e-9])
def test_a_niti_layer_too_thin_to_mesh_is_refused(h_N):
    from gripper_twin.fe import Cantilever, Geometry, Model

    with pytest.raises(ParameterError, match=r"h_N = .* too thin to mesh; allowed: 0 \(pure MAE\) or \[1e-06, 1\)"):
        Cantilever(Model(geometry=Geometry(h_N=h_N), solver=SolverSettings(mesh=(4, 1, 2))))
