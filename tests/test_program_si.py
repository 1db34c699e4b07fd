"""SI keys of program files and SI fields of result JSON.

An SI program file must give the same Program as its dimensionless twin; the twin's numbers are computed here
from the paper's eq. (8) scaling (H̄ = H·sqrt(mu0/G), x̄ = x/h) and B = mu0·H, independently of units.py.
"""
from __future__ import annotations

import math
import textwrap

import pytest
from tree_support import assert_close_tree

from gripper_twin.errors import ParameterError
from gripper_twin.fe.program import load_program, paper_program, program_from_dict
from gripper_twin.io import data_path
from gripper_twin.units import PAPER_SCALES, Scales

MU0 = 4e-7 * math.pi
G, H_M = 5e5, 2e-3          # a non-paper finger: G_MAE = 0.5 MPa, h = 2 mm
SCALES = Scales(G_MAE_Pa=G, h_m=H_M)
WIDTH = 6e-3                # m, for total tip forces in N

SI = textwrap.dedent("""\
    [initial]
    field_kA_m = 0.0
    field_angle_deg = 90.0
    temperature_K = 313.0

    [[segments]]
    name = "field_on"
    steps = 3
    field_kA_m = 60.0

    [[segments]]
    name = "cooled"
    steps = 4
    temperature_K = 293.0
    field_angle_deg = 80.0

    [[segments]]
    name = "push"
    steps = 2
    field_mT = 50.0
    tip_displacement_mm = [0.0, -1.5]
    contact_length_mm = 3.0
    hold = ["contact"]

    [[segments]]
    name = "load"
    tip_force_N = [0.0, 0.02]
    tip_moment_N_m_per_m = 0.1
    """)


def _twin() -> str:
    Hbar = lambda H_A_m: H_A_m * math.sqrt(MU0 / G)  # noqa: E731
    return textwrap.dedent(f"""\
        [initial]
        H = 0.0
        field_angle = 90.0
        Theta = 313.0

        [[segments]]
        name = "field_on"
        steps = 3
        H = {Hbar(60e3)!r}

        [[segments]]
        name = "cooled"
        steps = 4
        Theta = 293.0
        field_angle = 80.0

        [[segments]]
        name = "push"
        steps = 2
        H = {Hbar(50e-3 / MU0)!r}
        tip_displacement = [0.0, {-1.5e-3 / H_M!r}]
        contact_length = {3e-3 / H_M!r}
        hold = ["contact"]

        [[segments]]
        name = "load"
        tip_force = [0.0, {0.02 / WIDTH / (G * H_M)!r}]
        tip_moment = {0.1 / (G * H_M ** 2)!r}
        """)


def _close(a, b, rel=1e-12):
    assert_close_tree(a, b, rel, abs_tol=1e-15)


def _same(a, b):
    _close(a.to_dict(), b.to_dict())


def test_si_program_equals_its_dimensionless_twin(tmp_path):
    si, twin = tmp_path / "si.toml", tmp_path / "twin.toml"
    si.write_text(SI)
    twin.write_text(_twin())
    _same(load_program(si, scales=SCALES, width_m=WIDTH), load_program(twin))
    # the width comes with the model file; a total force without one is refused
    with pytest.raises(ParameterError, match=r"segment 'load' \(3\): tip_force_N: .* needs the finger's width"):
        load_program(si, scales=SCALES)


def test_shipped_si_program_is_the_paper_program():
    """envs/programs/paper_heat_si.toml (89.2062 kA/m, K) at the paper's scales is its dimensionless twin
    paper_heat.toml (H = 0.1: 0.1 sqrt(G/mu0) = 89.20621 kA/m at G = 1 MPa, written to 6 digits)."""
    assert 0.1 * math.sqrt(1e6 / MU0) / 1e3 == pytest.approx(89.2062, abs=1e-4)
    si = load_program(data_path("envs", "programs", "paper_heat_si.toml"))  # default scales: PAPER_SCALES
    _close(si.to_dict(), load_program(data_path("envs", "programs", "paper_heat.toml")).to_dict(), rel=1e-6)


BAD = [
    ("field twice", {"name": "a", "H": 0.1, "field_kA_m": 50.0}, ("segment 'a' (0)", "H and field_kA_m", "exactly one")),
    ("kA/m and mT", {"name": "a", "field_mT": 10.0, "field_kA_m": 50.0}, ("field_kA_m and field_mT", "exactly one")),
    ("temperature twice", {"name": "a", "Theta": 300.0, "temperature_K": 300.0}, ("Theta and temperature_K", "exactly one")),
    ("angle twice", {"name": "a", "field_angle": 90.0, "field_angle_deg": 90.0}, ("field_angle and field_angle_deg",)),
    ("field without unit", {"name": "a", "field": 50.0}, ("'field' has no unit", "'H'", "'field_kA_m'", "'field_mT'")),
    ("temperature without unit", {"name": "a", "temperature": 300.0}, ("'temperature' has no unit", "'temperature_K'")),
    ("misspelt key", {"name": "a", "feild_kA_m": 50.0}, ("feild_kA_m", "did you mean 'field_kA_m'", "allowed")),
    ("field non-numeric", {"name": "a", "field_kA_m": "strong"}, ("field_kA_m", "[-6307.83, 6307.83] kA/m", "'strong'")),
    ("field a numeric string", {"name": "a", "field_mT": "50"}, ("field_mT", "mT", "number")),
    ("field NaN", {"name": "a", "field_kA_m": math.nan}, ("field_kA_m", "finite", "kA/m")),
    ("field too strong", {"name": "a", "field_kA_m": 7000.0}, ("field_kA_m", "[-6307.83, 6307.83] kA/m")),
    ("temperature zero", {"name": "a", "temperature_K": 0.0}, ("temperature_K", "[1.0, 2000.0] K")),
    ("angle out of range", {"name": "a", "field_angle_deg": 720.0}, ("field_angle_deg", "[-360, 360] deg")),
    ("tip displacement not a pair", {"name": "a", "tip_displacement_mm": 1.0}, ("tip_displacement_mm", "pair")),
    ("force both ways", {"name": "a", "tip_force": [0.0, 1.0], "tip_force_N_per_m": [0.0, 1.0]},
     ("tip_force and tip_force_N_per_m", "exactly one")),
    ("force not a pair", {"name": "a", "tip_force_N_per_m": 3.0}, ("tip_force_N_per_m", "pair [x, y] in N/m")),
    ("force non-numeric", {"name": "a", "tip_force_N_per_m": [0.0, "x"]}, ("tip_force_N_per_m_y", "[-1000000000.0, 1000000000.0] N/m")),
    ("moment NaN", {"name": "a", "tip_moment_N_m_per_m": math.nan}, ("tip_moment_N_m_per_m", "finite", "N m/m")),
    ("contact length zero", {"name": "a", "contact_length_mm": 0.0}, ("contact_length_mm", "(0.0, 2000.0] mm")),
]


@pytest.mark.parametrize("seg,needles", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_si_segment_one_line(seg, needles):
    with pytest.raises(ParameterError) as ei:
        program_from_dict({"segments": [seg]}, SCALES)
    msg = str(ei.value)
    assert "\n" not in msg
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"


def test_bad_si_initial_one_line():
    with pytest.raises(ParameterError, match=r"initial: H and field_mT given"):
        program_from_dict({"initial": {"H": 0.0, "field_mT": 1.0}, "segments": [{"name": "a"}]})
    with pytest.raises(ParameterError, match=r"'initial'.*tip_displacement_mm"):  # segments only
        program_from_dict({"initial": {"tip_displacement_mm": [0.0, 1.0]}, "segments": [{"name": "a"}]})


def test_result_json_stages_in_si():
    """Stage tip displacements in mm (x h) and rotation in degrees, next to the dimensionless values."""
    from gripper_twin.fe.params import Model
    from gripper_twin.fe.results import ProgramResult, StepRecord

    rec = StepRecord(stage="cooled", step=3, H=0.1, field_angle=90.0, Theta=293.0, tip_ux=-0.5, tip_uy=2.0,
                     tip_rotation=0.3, max_phase_strain_xx=0.01, max_stress_intensity=10.0, mean_phase_fraction=0.5,
                     newton_iterations=4, residual=1e-10, cuts=0, min_detF=0.9, min_stretch_mae=0.8)
    res = ProgramResult(model=Model(), program=paper_program(), history=[rec], stages={"cooled": rec}, reactions={},
                        fields=None, final_state=None)
    st = res.to_dict(scales=SCALES)["stages"][0]
    assert (st["tip_ux"], st["tip_uy"], st["tip_rotation"]) == (-0.5, 2.0, 0.3)
    assert st["tip_ux_mm"] == pytest.approx(-0.5 * 2.0) and st["tip_uy_mm"] == pytest.approx(2.0 * 2.0)
    assert st["tip_rotation_deg"] == pytest.approx(0.3 * 180 / math.pi)
    assert st["H_kA_m"] == pytest.approx(0.1 * math.sqrt(G / MU0) / 1e3)
    assert res.to_dict()["stages"][0]["tip_uy_mm"] == pytest.approx(2.0 * 5.0)  # default: the paper's h = 5 mm
    plain = res.to_dict(scales=None)
    assert "tip_uy_mm" not in plain["stages"][0] and plain["scales"] is None
    assert res.to_dict(scales=PAPER_SCALES)["scales"]["h_mm"] == pytest.approx(5.0)


def test_si_chain_end_to_end_against_euler_bernoulli(tmp_path):
    """A pure-MAE finger from an SI model file, a small field from an SI program file, the tip in mm from the
    result JSON, against Euler–Bernoulli in SI: a uniform body couple c = mu0 M_r H (N/m²) on a plane-strain
    strip of thickness t bends it like a distributed moment m = c t per unit length: w(L) = m L³ / (3 E' I),
    I = t³/12, E' = 2G / (1 − ν) (plane strain). FE is stiffer by the clamp boundary layer, O(t/L)
    (tests/test_fe_physics.py: −0.67 % at L/t = 30; measured here −0.52 %), so the bound is −3 % … 0."""
    from gripper_twin.fe import Cantilever
    from gripper_twin.model_file import load_model_file

    G_Pa, nu, t, L, M, H = 5e5, 0.45, 2e-3, 40e-3, 100e3, 40.0   # Pa, -, m, m, A/m, A/m
    (tmp_path / "finger.toml").write_text(textwrap.dedent(f"""\
        [geometry]
        length_mm = {L * 1e3}
        thickness_mm = {t * 1e3}
        niti_thickness_mm = 0.0
        [mae]
        shear_modulus_kPa = {G_Pa / 1e3}
        poisson = {nu}
        remanent_magnetization_kA_m = {M / 1e3}
        [solver]
        mesh = [80, 2, 4]
        """))
    (tmp_path / "prog.toml").write_text(textwrap.dedent(f"""\
        [initial]
        field_angle_deg = 90.0
        [[segments]]
        name = "field_on"
        steps = 1
        field_kA_m = {H / 1e3}
        """))
    mf = load_model_file(tmp_path / "finger.toml")
    prog = load_program(tmp_path / "prog.toml", scales=mf.scales)
    stage = Cantilever(mf.model).run(prog).to_dict(scales=mf.scales)["stages"][0]
    c = MU0 * M * H
    w_mm = 4 * c * L ** 3 / (2 * G_Pa / (1 - nu) * t ** 2) * 1e3
    assert 0.002 < w_mm / (L * 1e3) < 0.02  # small deflection: geometric nonlinearity < 0.1 %
    err = stage["tip_uy_mm"] / w_mm - 1.0
    assert -0.03 < err < 0.0, err
