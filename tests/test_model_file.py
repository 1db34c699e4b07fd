"""SI model files: the shipped paper finger is the default model, SI conversions against closed forms, round trip,
overrides, and one-line refusals of bad files. No FE runs; the file runs in well under a second.

Expected values come from the paper's dimensionless §3 parameters (fe.params defaults) and from textbook
relations between elastic constants (λ = 2Gν/(1 − 2ν), K = λ + 2G/3) and B = μ0·H, written out here
independently of gripper_twin.model_file.
"""
from __future__ import annotations

import math
import os
import textwrap
import tomllib
from dataclasses import asdict, replace

import pytest
from tree_support import assert_close_tree

from gripper_twin.errors import ParameterError
from gripper_twin.fe.params import Geometry, MAEParams, Model, NiTiParams, SolverSettings
from gripper_twin.model_file import (MODEL_KEYS, NUMERIC_KEYS, load_model_file, model_file_text, model_from_tables,
                                     si_values, write_model_file)
from gripper_twin.io import data_path
from gripper_twin.units import PAPER_SCALES, Scales

PAPER_FILE = data_path("models", "paper_finger", "model.toml")
MU0 = 4e-7 * math.pi

BASE = textwrap.dedent("""\
    [geometry]
    length_mm = 40.0
    thickness_mm = 2.0
    niti_thickness_mm = 0.3
    width_mm = 6.0
    [mae]
    shear_modulus_kPa = 500.0
    poisson = 0.45
    remanent_magnetization_kA_m = 100.0
    """)


def _close(a, b, rel=1e-12):
    assert_close_tree(a, b, rel, abs_tol=1e-300)


def _tables(text=BASE, **edits):
    d = tomllib.loads(text)
    for dotted, v in edits.items():
        s, k = dotted.split("__")
        d.setdefault(s, {})[k] = v
    return d


def test_paper_file_is_the_default_model_at_the_paper_scales():
    mf = load_model_file(PAPER_FILE)
    assert mf.scales == PAPER_SCALES
    expected = replace(Model(), geometry=Geometry(width=10.0 / 5.0))  # the file states a 10 mm width, h = 5 mm
    _close(asdict(mf.model), asdict(expected), rel=1e-6)  # M_r is written to 7 digits (245.3171 kA/m)
    assert mf.model.mae.Mr == pytest.approx(0.275, rel=1e-6)
    # M_r in SI, independently: 0.275 · sqrt(G/mu0) with G = 1 MPa
    assert mf.si["mae"]["remanent_magnetization_kA_m"] == pytest.approx(0.275 * math.sqrt(1e6 / MU0) / 1e3, rel=1e-6)
    assert (mf.steps, mf.field_steps) == (10, 2)  # accuracy "default" (fe/presets.py)
    assert mf.name == "paper_finger"
    assert mf.width_m == pytest.approx(0.010)
    assert mf.summary() == ("paper_finger: length 50 mm, thickness 5 mm (NiTi 0.5 mm), width 10 mm, G_MAE 1000 kPa, "
                            "M_r 245.3 kA/m, svk, 2-D plane strain")


def test_si_conversion_against_closed_forms():
    G, h, nu = 500e3, 2e-3, 0.45
    mf = model_from_tables(_tables())
    assert mf.scales == Scales(G_MAE_Pa=G, h_m=h)
    g = mf.model.geometry
    assert (g.length, g.h_N, g.width) == pytest.approx((20.0, 0.15, 3.0), rel=1e-14)
    lam = 2 * G * nu / (1 - 2 * nu)
    assert mf.model.mae.lam == pytest.approx(lam / G, rel=1e-12)
    assert mf.model.mae.Mr == pytest.approx(100e3 * math.sqrt(MU0 / G), rel=1e-12)
    # the paper's NiTi in MPa, divided by this file's G = 0.5 MPa; c0 (1/MPa) multiplied by it
    assert mf.model.niti.E_A == pytest.approx(8.4e4 / 0.5, rel=1e-14)
    assert mf.model.niti.c0 == pytest.approx(0.283e-3 * 0.5, rel=1e-14)
    assert mf.model.niti.Ms == 313.0
    # the same material given by its bulk modulus or its Lamé parameter, in kPa or MPa
    K = lam + 2 * G / 3
    for key, v in (("bulk_modulus_kPa", K / 1e3), ("bulk_modulus_MPa", K / 1e6), ("lame_kPa", lam / 1e3),
                   ("lame_MPa", lam / 1e6)):
        d = _tables()
        del d["mae"]["poisson"]
        d["mae"][key] = v
        assert model_from_tables(d).model.mae.lam == pytest.approx(lam / G, rel=1e-12), key
    # remanence as a flux density B_r = mu0 M_r, shear modulus in MPa
    d = _tables()
    del d["mae"]["remanent_magnetization_kA_m"], d["mae"]["shear_modulus_kPa"]
    d["mae"].update(remanent_flux_density_mT=MU0 * 100e3 * 1e3, shear_modulus_MPa=0.5)
    assert model_from_tables(d).model.mae.Mr == pytest.approx(mf.model.mae.Mr, rel=1e-12)
    # magnetization angle in degrees from the finger axis -> radians; choices pass through
    d = _tables(mae__magnetization_angle_deg=30.0, mae__law="neohooke", mae__magnetization="polar")
    mae = model_from_tables(d).model.mae
    assert (mae.Mr_angle, mae.law, mae.magnetization) == (pytest.approx(math.pi / 6), "neohooke", "polar")


def test_solver_table_presets_and_explicit_settings():
    mf = model_from_tables(_tables(solver__accuracy="draft"))
    assert (mf.model.solver.order, mf.model.solver.mesh, mf.steps, mf.field_steps) == (2, "coarse", 4, 1)
    mf = model_from_tables(_tables(solver__accuracy="draft", solver__mesh=[12, 2, 3], solver__steps=7,
                                   solver__order=1, solver__linear_solver="superlu", solver__dimension=3))
    s = mf.model.solver
    assert (s.order, s.mesh, s.linear_solver, s.dimension, mf.steps, mf.field_steps) == (1, (12, 2, 3), "superlu", 3, 7, 1)


def test_round_trip_file_model_file_model(tmp_path):
    d = _tables(mae__law="neohooke", mae__magnetization="polar", mae__magnetization_angle_deg=-20.0,
                niti__a0=0.5, niti__kappa_K_per_MPa=2.0, niti__Af_K=350.0, solver__mesh=[30, 2, 5], solver__steps=6,
                solver__dimension=3, solver__max_newton=40, solver__extrapolate=False)
    d["provenance"] = {"date": "2026-12-18", "residual": 0.012, "data": {"sweep.csv": "ab12"}}
    d["bounds"] = {"mae": {"shear_modulus_kPa": [200.0, 900.0]}, "niti": {"a0": [0.1, 2.0]}}
    first = model_from_tables(d)
    assert first.bounds == {"mae.shear_modulus_kPa": (200.0, 900.0), "niti.a0": (0.1, 2.0)}
    p = write_model_file(tmp_path / "m.toml", first.model, first.scales, steps=first.steps,
                         field_steps=first.field_steps, provenance=first.provenance, bounds=first.bounds,
                         header="round trip")
    second = load_model_file(p)
    _close(asdict(second.model), asdict(first.model))
    assert second.scales.h_m == pytest.approx(first.scales.h_m, rel=1e-15)
    assert second.scales.G_MAE_Pa == pytest.approx(first.scales.G_MAE_Pa, rel=1e-15)
    assert (second.steps, second.field_steps, second.provenance) == (6, 2, d["provenance"])
    assert second.bounds == first.bounds
    assert p.read_text().startswith("# round trip\n")
    # the paper's default model, written from Python and read back
    third = load_model_file(write_model_file(tmp_path / "paper.toml", Model(), PAPER_SCALES))
    _close(asdict(third.model), asdict(Model()))


def test_writer_keeps_the_forms_of_the_source_file():
    d = _tables()
    del d["mae"]["shear_modulus_kPa"], d["mae"]["remanent_magnetization_kA_m"]
    d["mae"].update(shear_modulus_MPa=0.5, remanent_flux_density_mT=120.0)
    mf = model_from_tables(d)
    back = tomllib.loads(model_file_text(mf.model, mf.scales, like=mf.si))
    assert back["mae"]["poisson"] == pytest.approx(0.45, rel=1e-12)
    assert back["mae"]["shear_modulus_MPa"] == pytest.approx(0.5, rel=1e-15)
    assert back["mae"]["remanent_flux_density_mT"] == pytest.approx(120.0, rel=1e-12)
    assert not {"lame_kPa", "shear_modulus_kPa", "remanent_magnetization_kA_m"} & set(back["mae"])
    _close(asdict(model_from_tables(back).model), asdict(mf.model))


def test_si_values_of_every_alternative():
    """All numeric keys of a model, each alternative by its textbook relation (G = 0.5 MPa, nu = 0.45)."""
    mf = model_from_tables(_tables())
    v = si_values(mf.model, mf.scales)
    assert tuple(v) == NUMERIC_KEYS
    G, nu = 500e3, 0.45
    lam = 2 * G * nu / (1 - 2 * nu)
    assert v["mae.poisson"] == pytest.approx(nu, rel=1e-12)
    assert v["mae.bulk_modulus_kPa"] == pytest.approx(2 * G * (1 + nu) / (3 * (1 - 2 * nu)) / 1e3, rel=1e-12)
    assert v["mae.lame_MPa"] == pytest.approx(lam / 1e6, rel=1e-12)
    assert v["mae.remanent_flux_density_mT"] == pytest.approx(MU0 * 100e3 * 1e3, rel=1e-12)
    assert (v["geometry.width_mm"], v["niti.E_A_MPa"]) == pytest.approx((6.0, 8.4e4), rel=1e-12)
    d = _tables()
    del d["geometry"]["width_mm"]
    assert si_values(model_from_tables(d).model, mf.scales)["geometry.width_mm"] == math.inf  # plane strain


def test_overrides():
    d = _tables()
    assert model_from_tables(d, {"geometry.width_mm": 12.0}).model.geometry.width == pytest.approx(6.0)
    assert model_from_tables(d, {"geometry.width_mm": None}).model.geometry.width is None  # plane strain
    assert model_from_tables(d, {"solver.dimension": 3}).model.solver.dimension == 3
    # an alternative replaces the file's form of the same quantity
    lam = model_from_tables(d, {"mae.lame_kPa": 2000.0}).model.mae.lam
    assert lam == pytest.approx(2000.0 / 500.0)
    with pytest.raises(ParameterError, match=r"solver.dimension = 3 needs geometry.width_mm"):
        model_from_tables(d, {"geometry.width_mm": None, "solver.dimension": 3})
    with pytest.raises(ParameterError, match=r"did you mean geometry.width_mm"):
        model_from_tables(d, {"geometry.widht_mm": 3.0})
    assert d == _tables()  # the caller's tables are not modified


def test_every_key_is_documented_in_the_paper_file_or_the_schema():
    text = PAPER_FILE.read_text()
    for k in ("geometry.length_mm", "geometry.width_mm", "mae.lame_kPa", "niti.c0_per_MPa", "solver.accuracy"):
        assert k in MODEL_KEYS and k.split(".")[1] in text


# bad files: (id, edit of BASE -> text, substrings of the one-line message: the key, then what is allowed)
def _set(section, key, value):
    return lambda d: d.setdefault(section, {}).__setitem__(key, value)


def _del(section, key):
    return lambda d: d[section].pop(key)


BAD = [
    ("width zero", [_set("geometry", "width_mm", 0.0)], ("geometry.width_mm", "(0, 2000] mm")),
    ("width negative", [_set("geometry", "width_mm", -3.0)], ("geometry.width_mm", "(0, 2000] mm")),
    ("width NaN", [_set("geometry", "width_mm", math.nan)], ("geometry.width_mm", "finite", "(0, 2000] mm")),
    ("width infinite", [_set("geometry", "width_mm", math.inf)], ("geometry.width_mm", "(0, 2000] mm")),
    ("width a string", [_set("geometry", "width_mm", "6")], ("geometry.width_mm", "number", "(0, 2000] mm")),
    ("width a bool", [_set("geometry", "width_mm", True)], ("geometry.width_mm", "number")),
    ("thickness zero", [_set("geometry", "thickness_mm", 0.0)], ("geometry.thickness_mm", "(0, inf) mm")),
    ("length too short", [_set("geometry", "length_mm", 0.5)], ("geometry.length_mm", "[1, 2000] mm")),
    ("NiTi as thick as the finger", [_set("geometry", "niti_thickness_mm", 2.0)], ("geometry.niti_thickness_mm", "[0, 2) mm")),
    ("misspelt key", [_del("geometry", "length_mm"), _set("geometry", "lenght_mm", 40.0)],
     ("geometry.lenght_mm", "did you mean geometry.length_mm")),
    ("unknown key", [_set("mae", "colour", "red")], ("mae.colour", "unknown key", "allowed", "shear_modulus_kPa")),
    ("key in the wrong table", [_set("mae", "width_mm", 5.0)], ("mae.width_mm", "[geometry]")),
    ("value without its unit", [_del("geometry", "length_mm"), _set("geometry", "length", 40.0)],
     ("geometry.length", "no unit", "length_mm")),
    ("modulus without its unit", [_del("mae", "shear_modulus_kPa"), _set("mae", "shear_modulus", 500.0)],
     ("mae.shear_modulus", "no unit", "shear_modulus_kPa or shear_modulus_MPa")),
    ("unit not accepted", [_del("geometry", "length_mm"), _set("geometry", "length_cm", 4.0)],
     ("geometry.length_cm", "unit not accepted", "length_mm")),
    ("bulk modulus and Poisson's ratio", [_set("mae", "bulk_modulus_kPa", 5000.0)],
     ("mae.bulk_modulus_kPa and mae.poisson", "exactly one", "lame_kPa")),
    ("shear modulus twice", [_set("mae", "shear_modulus_MPa", 0.5)], ("shear_modulus_kPa", "shear_modulus_MPa", "exactly one")),
    ("no compressibility", [_del("mae", "poisson")], ("mae.bulk_modulus_kPa is missing", "poisson")),
    ("no thickness", [_del("geometry", "thickness_mm")], ("geometry.thickness_mm is missing",)),
    ("Poisson's ratio 0.5", [_set("mae", "poisson", 0.5)], ("mae.poisson", "(-1, 0.5)")),
    ("negative shear modulus", [_set("mae", "shear_modulus_kPa", -1.0)], ("mae.shear_modulus_kPa", "(0, inf) kPa")),
    ("remanence non-numeric", [_set("mae", "remanent_magnetization_kA_m", "strong")],
     ("mae.remanent_magnetization_kA_m", f"[-{10 * math.sqrt(500e3 / MU0) / 1e3:.6g}, {10 * math.sqrt(500e3 / MU0) / 1e3:.6g}] kA/m")),
    ("unknown law", [_set("mae", "law", "mooney")], ("mae.law", "'svk', 'neohooke'")),
    ("unknown magnetization", [_set("mae", "magnetization", "rotating")], ("mae.magnetization", "'linear', 'zhao', 'polar'")),
    ("angle out of range", [_set("mae", "magnetization_angle_deg", 400.0)], ("mae.magnetization_angle_deg", "[-360, 360] deg")),
    ("Mf above Ms", [_set("niti", "Mf_K", 320.0)], ("niti.Mf_K", "niti.Ms_K", "Mf_K < Ms_K")),
    ("NiTi modulus NaN", [_set("niti", "E_A_MPa", math.nan)], ("niti.E_A_MPa", "(0, inf) MPa")),
    ("c0 too large for this G", [_set("niti", "c0_per_MPa", 3.0)], ("niti.c0_per_MPa", "[0, 2] 1/MPa")),
    ("NiTi modulus in GPa", [_set("niti", "E_A_GPa", 84.0)], ("niti.E_A_GPa", "unit not accepted", "E_A_MPa")),
    ("dimension 4", [_set("solver", "dimension", 4)], ("solver.dimension", "2, 3")),
    ("dimension 3 without width", [_del("geometry", "width_mm"), _set("solver", "dimension", 3)],
     ("solver.dimension = 3", "geometry.width_mm")),
    ("steps zero", [_set("solver", "steps", 0)], ("solver.steps", "[1, 100000]")),
    ("steps non-integer", [_set("solver", "steps", 2.5)], ("solver.steps", "integer")),
    ("unknown accuracy", [_set("solver", "accuracy", "ultra")], ("solver.accuracy", "'draft'", "'fine'")),
    ("unknown mesh level", [_set("solver", "mesh", "ultra")], ("solver.mesh", "coarse")),
    ("bad solver extra", [_set("solver", "max_newton", 1)], ("solver.max_newton", "[2, 1000]")),
    ("unknown table", [lambda d: d.__setitem__("geometri", {"length_mm": 1.0})], ("geometri", "did you mean geometry")),
    ("table not a table", [lambda d: d.__setitem__("niti", 3)], ("niti", "table")),
    ("bounds exclude the value", [lambda d: d.__setitem__("bounds", {"mae": {"shear_modulus_kPa": [600.0, 900.0]}})],
     ("bounds.mae.shear_modulus_kPa", "excludes the model's value 500")),
    ("bounds inverted", [lambda d: d.__setitem__("bounds", {"niti": {"a0": [2.0, 0.1]}})], ("bounds.niti.a0", "lower bound")),
    ("bounds of a choice", [lambda d: d.__setitem__("bounds", {"mae": {"law": [0.0, 1.0]}})], ("bounds.mae.law", "numeric keys")),
    ("bounds of a misspelt key", [lambda d: d.__setitem__("bounds", {"mae": {"shear_modulus_kpa": [1.0, 1e3]}})],
     ("bounds.mae.shear_modulus_kpa", "write it as shear_modulus_kPa")),
    ("bounds not a pair", [lambda d: d.__setitem__("bounds", {"niti": {"a0": 0.5}})], ("bounds.niti.a0", "pair [lo, hi]")),
]


def _render(d: dict) -> str:
    from gripper_twin.toml_text import toml_dumps

    return toml_dumps(d)


@pytest.mark.parametrize("edits,needles", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_model_file_one_line(tmp_path, edits, needles):
    d = tomllib.loads(BASE)
    for e in edits:
        e(d)
    path = tmp_path / "finger.toml"
    try:
        path.write_text(_render(d))
    except ValueError:  # NaN and inf cannot be written by our writer: write them as TOML literals
        text = _render({s: ({k: (0.0 if isinstance(v, float) and not math.isfinite(v) else v) for k, v in t.items()}
                            if isinstance(t, dict) else t) for s, t in d.items()})
        bad = [(k, v) for t in d.values() if isinstance(t, dict) for k, v in t.items()
               if isinstance(v, float) and not math.isfinite(v)]
        for k, v in bad:
            text = text.replace(f"{k} = 0.0", f"{k} = {'nan' if math.isnan(v) else 'inf'}")
        path.write_text(text)
    with pytest.raises(ParameterError) as ei:
        load_model_file(path)
    msg = str(ei.value)
    assert "\n" not in msg
    assert msg.startswith("finger.toml: ")
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"


def test_toml_syntax_error_names_file_and_line(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[geometry]\nlength_mm = 40.0\nthickness_mm = = 2\n")
    with pytest.raises(ParameterError) as ei:
        load_model_file(p)
    msg = str(ei.value)
    assert "\n" not in msg and "broken.toml" in msg and "line 3" in msg
    with pytest.raises(ParameterError, match="does not exist"):
        load_model_file(tmp_path / "missing.toml")


def test_nothing_half_written(tmp_path, monkeypatch):
    p = tmp_path / "m.toml"
    p.write_text("old contents\n")
    # a model the file format cannot hold (threads = None) is refused before the file is touched
    with pytest.raises(ParameterError, match="solver.threads"):
        write_model_file(p, replace(Model(), solver=SolverSettings(threads=None)), PAPER_SCALES)
    # a failure while writing leaves the old file and no temporary file
    import gripper_twin.io as io

    def fail(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(io.os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        write_model_file(p, Model(), PAPER_SCALES)
    assert p.read_text() == "old contents\n"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["m.toml"]
    monkeypatch.undo()
    # a normal write gives a normal file: mode 0o666 filtered by the umask, like open(path, "w")
    umask = os.umask(0o022)
    os.umask(umask)
    q = write_model_file(tmp_path / "new.toml", Model(), PAPER_SCALES)
    assert q.stat().st_mode & 0o777 == 0o666 & ~umask


def test_written_text_reads_back_for_any_valid_model():
    m = Model(geometry=Geometry(length=7.5, h_N=0.0, width=0.25), niti=NiTiParams(beta=-1e-3, c0=0.0),
              mae=MAEParams(lam=3.0, Mr=-0.4, Mr_angle=-0.2), solver=SolverSettings(mesh=(8, 1, 2), order=1))
    s = Scales(G_MAE_Pa=2.5e5, h_m=1.2e-3)
    back = model_from_tables(tomllib.loads(model_file_text(m, s)))
    _close(asdict(back.model), asdict(m))


def _models():
    from hypothesis import strategies as st

    f = lambda lo, hi: st.floats(lo, hi, allow_nan=False, allow_infinity=False)  # noqa: E731

    @st.composite
    def build(draw):
        Mf = draw(f(150.0, 300.0))
        Ms, As = Mf + draw(f(0.5, 50.0)), Mf + draw(f(0.0, 50.0))
        Af = max(Ms, As) + draw(f(0.5, 50.0))
        niti = NiTiParams(E_A=draw(f(1.0, 1e6)), E_M=draw(f(1.0, 1e6)), nu=draw(f(-0.9, 0.49)), Ms=Ms, Mf=Mf,
                          As=As, Af=Af, kappa=draw(f(0.0, 10.0)), beta=draw(f(-0.09, 0.09)), a0=draw(f(0.01, 9.9)),
                          c0=draw(f(0.0, 0.99)))
        geo = Geometry(length=draw(f(0.6, 900.0)), h_N=draw(st.one_of(st.just(0.0), f(0.0, 0.98))),
                       width=draw(st.one_of(st.none(), f(0.01, 900.0))))
        mae = MAEParams(lam=draw(f(-0.6, 1e6)), Mr=draw(f(-9.9, 9.9)), Mr_angle=draw(f(-6.2, 6.2)),
                        law=draw(st.sampled_from(("svk", "neohooke"))),
                        magnetization=draw(st.sampled_from(("linear", "polar"))))
        scales = Scales(G_MAE_Pa=draw(f(1e3, 1e8)), h_m=draw(f(1e-4, 0.1)))
        return Model(geometry=geo, niti=niti, mae=mae), scales

    return build()


def test_round_trip_of_random_models():
    """Any valid model at any scales (inside its ranges, away from the bounds by more than rounding) is written
    and read back equal to 1e-12."""
    from hypothesis import given, settings

    @settings(max_examples=25, deadline=None)
    @given(_models())
    def check(ms):
        m, s = ms
        back = model_from_tables(tomllib.loads(model_file_text(m, s)))
        _close(asdict(back.model), asdict(m), rel=1e-11)
        assert back.scales.G_MAE_Pa == pytest.approx(s.G_MAE_Pa, rel=1e-15)
        assert back.scales.h_m == pytest.approx(s.h_m, rel=1e-15)

    check()
