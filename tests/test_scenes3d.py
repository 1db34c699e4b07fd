"""A scene with FE programming (``programming.method = "fe"``, envs/paper_bench.toml) and the 3-D model file: the
programming run is the 3-D finger's (``Finger3D`` at the 3-D table's 10 mm width), so its programmed tip is the
3-D surrogate's (to the coarse FE mesh's error), not plane strain's (which bends ≥ 10 % less: README)."""
from __future__ import annotations

import json

from gripper_twin.cli import main
from gripper_twin.io import data_path
from gripper_twin.surrogate import Surrogate, default_table_path, load

MODEL_3D = str(data_path("models", "paper_finger_3d", "model.toml"))
SCENE = str(data_path("envs", "paper_bench.toml"))


def test_fe_programming_of_a_scene_with_the_3d_model_file_is_3d(tmp_path):
    out = tmp_path / "r.json"
    assert main(["scene", "run", SCENE, "--no-rerun", "--model", MODEL_3D, "--json", str(out)]) == 0
    p = json.loads(out.read_text())["programming"]
    assert p["method"] == "fe" and p["fe_dimension"] == 3
    fe, s3 = p["fe_tip_uy_mm"], p["surrogate_tip_uy_mm"]
    # coarse mesh, 3 steps vs the table's medium mesh, 10 steps: measured +0.3 %; the mesh levels' error ≲ 2 %
    assert abs(fe / s3 - 1.0) < 0.03, (fe, s3)
    s2 = float(Surrogate(load(default_table_path(2))).query(0.1, 1.0, 0.0, outputs=("tip",)).tip[..., 1]) * 5.0
    assert fe > 1.10 * s2, (fe, s2)
