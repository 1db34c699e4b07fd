"""Packaging: the explicit package list, the shipped data found through the package, the license, the bounds.

The wheel itself (built, installed alone into a fresh venv, run from another folder) is checked by ``.ci/run``.
"""
from __future__ import annotations

import tomllib
from importlib import metadata
from pathlib import Path

import pytest

import gripper_twin
from gripper_twin.io import data_path

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())


def test_package_list_matches_the_folders():
    st = PYPROJECT["tool"]["setuptools"]
    on_disk = {".".join(p.parent.relative_to(REPO).parts) for p in (REPO / "gripper_twin").rglob("__init__.py")}
    data = set(st["package-dir"])
    assert set(st["packages"]) == on_disk | data, "pyproject packages vs gripper_twin/**/__init__.py"
    for pkg, folder in st["package-dir"].items():
        assert (REPO / folder).is_dir() and pkg.startswith("gripper_twin.data.")
        assert data_path(pkg.rsplit(".", 1)[1]) == (REPO / folder), "data_path finds the top-level folder in a checkout"


def test_shipped_files_are_found_through_data_path():
    from gripper_twin.env.baselines import trained_policy_path
    from gripper_twin.surrogate import default_table_path

    assert default_table_path().is_file() and default_table_path().is_relative_to(data_path("models"))
    assert trained_policy_path().is_file()
    assert data_path("envs", "paper_gripper.toml").is_file()
    with pytest.raises(ValueError, match="allowed: models, envs"):
        data_path("weights")


def test_license_file_is_the_declared_one():
    assert PYPROJECT["project"]["license"] == "MIT"
    assert (REPO / "LICENSE").read_text().startswith("MIT License")
    assert gripper_twin.__version__ == PYPROJECT["project"]["version"]


def test_installed_dependencies_meet_the_lower_bounds():
    # the bounds are the versions the suite runs with: what is installed here must satisfy them
    def parse(v):
        return tuple(int(x) for x in v.split("+")[0].split(".")[:3] if x.isdigit())

    for req in PYPROJECT["project"]["dependencies"]:
        spec = req.split(";")[0].strip()
        name, _, rest = spec.partition(">=")
        lo = rest.split(",")[0]
        try:
            have = metadata.version(name)
        except metadata.PackageNotFoundError:
            if "platform_machine" in req:
                continue           # pypardiso: x86-64 only
            raise
        assert parse(have) >= parse(lo), f"{name} {have} < {lo}"


def test_mujoco_bound_has_the_discrete_integrator():
    import mujoco

    from gripper_twin.sim.design import GripperDesign

    # the gripper's default integrator exists in the installed MuJoCo (`discrete` is not in 3.3)
    assert hasattr(mujoco.mjtIntegrator, "mjINT_" + GripperDesign().integrator.upper())
    lo = next(r for r in PYPROJECT["project"]["dependencies"] if r.startswith("mujoco"))
    assert int(lo.split(">=")[1].split(".")[0]) >= 4
