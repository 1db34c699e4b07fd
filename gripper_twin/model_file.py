"""SI model files: one TOML file describes one finger; reading it gives the dimensionless model and its scales.

A model file (``models/paper_finger/model.toml`` is the paper's finger)::

    [geometry]
    length_mm = 50.0
    thickness_mm = 5.0            # total, NiTi + MAE: the length unit h
    niti_thickness_mm = 0.5       # 0: pure MAE
    width_mm = 10.0               # leave out for plane strain
    [mae]
    shear_modulus_kPa = 1000.0    # or shear_modulus_MPa: the stress unit G_MAE
    lame_kPa = 100000.0           # or bulk_modulus_kPa / bulk_modulus_MPa / lame_MPa / poisson (exactly one)
    remanent_magnetization_kA_m = 245.3   # or remanent_flux_density_mT (B_r = mu0 M_r)
    magnetization_angle_deg = 0.0 # from the finger axis toward the MAE side
    law = "svk"                   # "svk" | "neohooke"
    magnetization = "linear"      # "linear" | "zhao" | "polar"
    [niti]                        # optional: the paper's values (MPa, K) by default
    [solver]                      # optional
    dimension = 2                 # 2 (plane strain) | 3 (needs width_mm)
    accuracy = "default"          # draft | default | fine; explicit mesh / order / steps / field_steps win
    formulation = "auto"          # 3-D MAE: "auto" (mixed for neohooke) | "mixed" (u, p) | "displacement"
    update = "rotation"           # 2-D Newton increments: "rotation" (finite-rotation completion) | "linear"

Scales (``units.Scales``): h = thickness_mm, G = the MAE shear modulus; the dimensionless model follows the
paper's eq. (8): lengths / h, stresses and moduli / G, fields and M_r · sqrt(mu0 / G). NiTi moduli are given
in MPa (absolute, so Ē = E / G), c0 in 1/MPa (c̄0 = c0 · G) and kappa in K/MPa (κ̄ = κ · G).

Every bad entry raises a one-line :class:`ParameterError` naming the key (``geometry.width_mm``), the value
and what is allowed; unknown keys are refused with the nearest valid one; a quantity without its unit
(``length = 50``) is refused with the unit keys it could be.
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .errors import ParameterError
from .fe.params import Geometry, MAEParams, Model, NiTiParams, SolverSettings
from .fe.presets import ACCURACY_PRESETS
from .io import read_toml
from .toml_text import toml_dumps
from .units import MU0, PAPER_SCALES, Scales

MAE_LAWS = ("svk", "neohooke")
MAGNETIZATIONS = ("linear", "zhao", "polar")
LINEAR_SOLVERS = ("auto", "superlu", "pardiso")

# NiTi keys: file key -> (NiTiParams field, SI unit, how the dimensionless value scales with G in MPa)
#   "stress": value_MPa / G_MPa;  "compliance": value_per_MPa * G_MPa;  None: unchanged (K or dimensionless)
_NITI = {
    "E_A_MPa": ("E_A", "MPa", "stress"), "E_M_MPa": ("E_M", "MPa", "stress"), "nu": ("nu", "", None),
    "Ms_K": ("Ms", "K", None), "Mf_K": ("Mf", "K", None), "As_K": ("As", "K", None), "Af_K": ("Af", "K", None),
    "kappa_K_per_MPa": ("kappa", "K/MPa", "compliance"), "beta": ("beta", "", None), "a0": ("a0", "", None),
    "c0_per_MPa": ("c0", "1/MPa", "compliance"),
}
# solver settings passed through to SolverSettings as they are (validated there)
_SOLVER_EXTRA = ("pattern", "integrator", "max_newton", "rtol", "utol", "max_cuts", "max_growth",
                 "extrapolate", "threads", "formulation", "update")

# the keys of each table; a tuple inside the list: alternatives of one quantity (exactly one may be given)
SCHEMA: dict[str, list] = {
    "geometry": ["length_mm", "thickness_mm", "niti_thickness_mm", "width_mm"],
    "mae": [("shear_modulus_kPa", "shear_modulus_MPa"),
            ("bulk_modulus_kPa", "bulk_modulus_MPa", "lame_kPa", "lame_MPa", "poisson"),
            ("remanent_magnetization_kA_m", "remanent_flux_density_mT"),
            "magnetization_angle_deg", "law", "magnetization"],
    "niti": list(_NITI),
    "solver": ["dimension", "accuracy", "mesh", "order", "steps", "field_steps", "linear_solver", *_SOLVER_EXTRA],
}
TOP_LEVEL = ("name", "description")      # optional strings
FREE_TABLES = ("provenance", "bounds")  # [provenance]: free-form, as given; [bounds]: fit ranges of numeric keys
REQUIRED = ("geometry.length_mm", "geometry.thickness_mm", "geometry.niti_thickness_mm", "mae.shear_modulus_kPa",
            "mae.bulk_modulus_kPa", "mae.remanent_magnetization_kA_m")  # each stands for its group
_UNITS = ("_kA_m", "_K_per_MPa", "_per_MPa", "_mm", "_kPa", "_MPa", "_mT", "_deg", "_K")


def _groups(section: str) -> list[tuple[str, ...]]:
    return [g if isinstance(g, tuple) else (g,) for g in SCHEMA[section]]


def _keys(section: str) -> list[str]:
    return [k for g in _groups(section) for k in g]


def _group_of(section: str, key: str) -> tuple[str, ...]:
    return next(g for g in _groups(section) if key in g)


MODEL_KEYS: tuple[str, ...] = tuple(f"{s}.{k}" for s in SCHEMA for k in _keys(s))
"""Every valid ``table.key`` of a model file."""
NUMERIC_KEYS: tuple[str, ...] = tuple(k for k in MODEL_KEYS if k.startswith(("geometry.", "mae.", "niti."))
                                      and k not in ("mae.law", "mae.magnetization"))
"""The real-valued material and geometry keys (those a calibration can fit, see :func:`si_values`)."""


def _base(key: str) -> str:
    for u in _UNITS:
        if key.endswith(u):
            return key[: -len(u)]
    return key


def _unknown_key(section: str, key: str) -> ParameterError:
    """The refusal of an unknown key: a quantity without its unit, a key of another table, or the nearest key."""
    keys = _keys(section)
    unit_keys = [k for k in keys if k != _base(k) and (key == _base(k) or key.startswith(_base(k) + "_"))]
    if unit_keys:
        what = "has no unit" if any(key == _base(k) for k in unit_keys) else "has a unit not accepted here"
        return ParameterError(f"{section}.{key} {what}; write it as {' or '.join(unit_keys)}")
    elsewhere = [s for s in SCHEMA if s != section and key in _keys(s)]
    if elsewhere:
        return ParameterError(f"{section}.{key}: unknown key in [{section}]; it belongs in [{elsewhere[0]}]")
    near = difflib.get_close_matches(key, keys, n=1, cutoff=0.5)
    hint = f"did you mean {section}.{near[0]}? " if near else ""
    return ParameterError(f"{section}.{key}: unknown key; {hint}allowed: {', '.join(keys)}")


def _range_text(lo, hi, lo_open, hi_open, unit):
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    f = lambda v: f"{v:.6g}" if isinstance(v, float) else str(v)  # noqa: E731
    return f"{left}{'-inf' if lo is None else f(lo)}, {'inf' if hi is None else f(hi)}{right}" + (f" {unit}" if unit else "")


def _number(key, value, lo=None, hi=None, *, lo_open=False, hi_open=False, unit="", note=""):
    """A finite real number in the range, else a one-line error naming ``key``; returns a float."""
    rng = _range_text(lo, hi, lo_open, hi_open, unit) + (f" ({note})" if note else "")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{key} must be a number in the allowed range {rng}, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{key} must be a finite number in the allowed range {rng}, got {value!r}")
    ok = (lo is None or (v > lo if lo_open else v >= lo)) and (hi is None or (v < hi if hi_open else v <= hi))
    if not ok:
        raise ParameterError(f"{key} = {value!r} is outside the allowed range {rng}")
    return v


def _integer(key, value, allowed: tuple | None = None, lo=None, hi=None) -> int:
    rng = ", ".join(map(str, allowed)) if allowed else f"an integer in {_range_text(lo, hi, False, False, '')}"
    if isinstance(value, bool) or not isinstance(value, int) or (allowed and value not in allowed) or \
            (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ParameterError(f"{key} = {value!r}; allowed: {rng}")
    return value


def _choice(key, value, allowed) -> str:
    if value not in allowed:
        raise ParameterError(f"{key} = {value!r}; allowed: {', '.join(repr(a) for a in allowed)}")
    return value


@dataclass(frozen=True)
class ModelFile:
    """What a model file says: the dimensionless model, its SI scales, the program step counts, the SI input.

    model: :class:`gripper_twin.fe.params.Model` (paper units); scales: h = total thickness, G = MAE shear
    modulus; steps / field_steps: load steps of the temperature stages / field ramps (from ``solver.accuracy``
    or explicit); si: the file's tables as given (after overrides), for provenance and echo; provenance: the
    free-form ``[provenance]`` table; bounds: ``{"mae.shear_modulus_kPa": (lo, hi), ...}`` from the
    ``[bounds]`` table (e.g. ``mae.shear_modulus_kPa = [500.0, 2000.0]``), each containing the model's value;
    path: the file read (None when built from a dict).
    """

    model: Model
    scales: Scales
    steps: int
    field_steps: int
    si: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)
    bounds: dict = field(default_factory=dict)
    name: str = ""
    description: str = ""
    path: str | None = None

    def summary(self) -> str:
        """One line for a command's echo, in SI: name, length, thickness, NiTi, width, G_MAE, M_r, dimension."""
        g, h_mm = self.model.geometry, self.scales.h_m * 1e3
        width = "plane strain" if g.width is None else f"width {g.width * h_mm:.4g} mm"
        dim = f"{self.model.solver.dimension}-D" + (" plane strain" if self.model.solver.dimension == 2 else "")
        return (f"{self.name or self.path or 'model'}: length {g.length * h_mm:.4g} mm, thickness {h_mm:.4g} mm "
                f"(NiTi {g.h_N * h_mm:.4g} mm), {width}, G_MAE {self.scales.G_MAE_Pa / 1e3:.4g} kPa, "
                f"M_r {self.scales.field_to_kA_m(self.model.mae.Mr):.4g} kA/m, {self.model.mae.law}, {dim}")

    @property
    def width_m(self) -> float | None:
        """The finger's width in m (None: plane strain), e.g. for ``load_program(..., width_m=mf.width_m)``."""
        w = self.model.geometry.width
        return None if w is None else w * self.scales.h_m


def _check_tables(d: dict, required: bool = True) -> None:
    if not isinstance(d, dict):
        raise ParameterError(f"a model file must be a table of [{'], ['.join(SCHEMA)}], got {type(d).__name__}")
    for k, v in d.items():
        if k in SCHEMA or k in FREE_TABLES:
            if not isinstance(v, dict):
                raise ParameterError(f"{k} must be a table ([{k}]), got {v!r}")
        elif k in TOP_LEVEL:
            if not isinstance(v, str):
                raise ParameterError(f"{k} must be a string, got {v!r}")
        else:
            inner = [s for s in SCHEMA if k in _keys(s)]
            if inner:
                raise ParameterError(f"{k}: not a top-level key; it belongs in [{inner[0]}]")
            near = difflib.get_close_matches(k, [*SCHEMA, *FREE_TABLES, *TOP_LEVEL], n=1, cutoff=0.5)
            hint = f"did you mean {near[0]}? " if near else ""
            raise ParameterError(f"{k}: unknown table or key; {hint}allowed: [{'], ['.join([*SCHEMA, *FREE_TABLES])}], "
                                 f"{', '.join(TOP_LEVEL)}")
    for s in SCHEMA:
        t = d.get(s, {})
        for k in t:
            if k not in _keys(s):
                raise _unknown_key(s, k)
        for g in _groups(s):
            given = [k for k in g if k in t]
            if len(given) > 1:
                raise ParameterError(f"{s}: {' and '.join(f'{s}.{k}' for k in given)} given; give exactly one of "
                                     f"{', '.join(g)}")
            if required and not given and f"{s}.{g[0]}" in REQUIRED:
                raise ParameterError(f"{s}.{g[0]} is missing" + (f" (or give one of {', '.join(g[1:])})" if len(g) > 1 else ""))


def apply_overrides(tables: dict, overrides: dict | None) -> dict:
    """A deep copy of ``tables`` with ``{"table.key": value}`` set (None: removed, e.g. width -> plane strain).

    Setting one alternative of a quantity removes the others (``mae.poisson`` replaces ``mae.lame_kPa``).
    """
    out = copy.deepcopy(tables)
    for dotted, v in (overrides or {}).items():
        s, _, k = dotted.partition(".")
        if s not in SCHEMA or not k:
            raise ParameterError(f"override {dotted!r}: expected table.key with table one of {', '.join(SCHEMA)}")
        if k not in _keys(s):
            raise _unknown_key(s, k)
        t = out.setdefault(s, {})
        for alt in _group_of(s, k):
            t.pop(alt, None)
        if v is not None:
            t[k] = v
    return out


def _geometry(g: dict) -> tuple[Geometry, float]:
    t = _number("geometry.thickness_mm", g["thickness_mm"], 0.0, None, lo_open=True, unit="mm")
    L = _number("geometry.length_mm", g["length_mm"], 0.5 * t, 1000 * t, unit="mm", note="0.5 to 1000 x thickness_mm")
    hN = _number("geometry.niti_thickness_mm", g["niti_thickness_mm"], 0.0, t, hi_open=True, unit="mm",
                 note="0: pure MAE; below thickness_mm, the total")
    w = None
    if "width_mm" in g:
        w = _number("geometry.width_mm", g["width_mm"], 0.0, 1000 * t, lo_open=True, unit="mm",
                    note="leave out for plane strain")
    return Geometry(length=L / t, h_N=hN / t, width=None if w is None else w / t), t


def _shear_modulus_Pa(m: dict) -> float:
    if "shear_modulus_kPa" in m:
        return 1e3 * _number("mae.shear_modulus_kPa", m["shear_modulus_kPa"], 0.0, None, lo_open=True, unit="kPa")
    return 1e6 * _number("mae.shear_modulus_MPa", m["shear_modulus_MPa"], 0.0, None, lo_open=True, unit="MPa")


def _lam_bar(m: dict, G_Pa: float) -> float:
    """Dimensionless Lamé parameter λ/G from whichever of bulk modulus, Lamé parameter, Poisson's ratio is given."""
    top = 1e7  # MAEParams: λ/G <= 1e7
    for key, to_Pa in (("bulk_modulus_kPa", 1e3), ("bulk_modulus_MPa", 1e6)):
        if key in m:
            unit = key.rsplit("_", 1)[1]
            K = _number(f"mae.{key}", m[key], 0.0, (top + 2 / 3) * G_Pa / to_Pa, lo_open=True, unit=unit)
            return K * to_Pa / G_Pa - 2.0 / 3.0
    for key, to_Pa in (("lame_kPa", 1e3), ("lame_MPa", 1e6)):
        if key in m:
            unit = key.rsplit("_", 1)[1]
            lam = _number(f"mae.{key}", m[key], -2 / 3 * G_Pa / to_Pa, top * G_Pa / to_Pa, lo_open=True, unit=unit,
                          note="-2/3 to 1e7 x shear modulus")
            return lam * to_Pa / G_Pa
    nu = _number("mae.poisson", m["poisson"], -1.0, 0.5, lo_open=True, hi_open=True)
    return 2 * nu / (1 - 2 * nu)


def _mae(m: dict, scales: Scales) -> MAEParams:
    unit_field = scales.field_A_per_m  # A/m of one dimensionless field / magnetization unit
    if "remanent_magnetization_kA_m" in m:
        top = 10 * unit_field / 1e3
        Mr = _number("mae.remanent_magnetization_kA_m", m["remanent_magnetization_kA_m"], -top, top, unit="kA/m",
                     note="+-10 sqrt(G/mu0)") * 1e3 / unit_field
    else:
        top = 10 * unit_field * MU0 * 1e3
        Mr = _number("mae.remanent_flux_density_mT", m["remanent_flux_density_mT"], -top, top, unit="mT",
                     note="+-10 sqrt(mu0 G)") * 1e-3 / MU0 / unit_field
    ang = _number("mae.magnetization_angle_deg", m.get("magnetization_angle_deg", 0.0), -360.0, 360.0, unit="deg")
    law = _choice("mae.law", m.get("law", "svk"), MAE_LAWS)
    mag = _choice("mae.magnetization", m.get("magnetization", "linear"), MAGNETIZATIONS)
    return _build("mae", MAEParams, lam=_lam_bar(m, scales.G_MAE_Pa), G=1.0, Mr=Mr, law=law, magnetization=mag,
                  Mr_angle=math.radians(ang))


def niti_to_si(niti: NiTiParams, scales: Scales) -> dict:
    """The NiTi parameters in the file's units (MPa, K, 1/MPa, K/MPa) for the stress unit ``scales.G_MAE_Pa``."""
    G_MPa = scales.G_MAE_Pa / 1e6
    conv = {"stress": G_MPa, "compliance": 1.0 / G_MPa, None: 1.0}
    return {k: getattr(niti, f) * conv[how] for k, (f, _, how) in _NITI.items()}


PAPER_NITI_SI: dict = niti_to_si(NiTiParams(), PAPER_SCALES)
"""The paper's §3 NiTi values in MPa / K (its dimensionless values times G_MAE = 1 MPa): the [niti] defaults."""


def _niti(n: dict, scales: Scales) -> NiTiParams:
    G_MPa = scales.G_MAE_Pa / 1e6
    v = {k: n.get(k, PAPER_NITI_SI[k]) for k in _NITI}
    pos = dict(lo=0.0, lo_open=True)
    ranges = {"E_A_MPa": pos, "E_M_MPa": pos, "nu": dict(lo=-1.0, hi=0.5, lo_open=True, hi_open=True),
              "Ms_K": pos, "Mf_K": pos, "As_K": pos, "Af_K": pos, "kappa_K_per_MPa": dict(lo=0.0),
              "beta": dict(lo=-0.1, hi=0.1), "a0": dict(lo=0.0, hi=10.0, lo_open=True),
              "c0_per_MPa": dict(lo=0.0, hi=1.0 / G_MPa)}
    for k in _NITI:
        v[k] = _number(f"niti.{k}", v[k], unit=_NITI[k][1], **ranges[k])
    for a, b, rule in (("Mf_K", "Ms_K", "<"), ("As_K", "Af_K", "<"), ("Ms_K", "Af_K", "<="), ("Mf_K", "As_K", "<=")):
        if not (v[a] < v[b] if rule == "<" else v[a] <= v[b]):
            raise ParameterError(f"niti.{a} = {v[a]:g} K and niti.{b} = {v[b]:g} K; allowed: {a} {rule} {b} "
                                 "(Mf < Ms <= Af, Mf <= As < Af)")
    conv = {"stress": 1.0 / G_MPa, "compliance": G_MPa, None: 1.0}
    return _build("niti", NiTiParams, **{f: v[k] * conv[how] for k, (f, _, how) in _NITI.items()})


def _solver(s: dict, geometry: Geometry) -> tuple[SolverSettings, int, int]:
    preset = ACCURACY_PRESETS[_choice("solver.accuracy", s.get("accuracy", "default"), tuple(ACCURACY_PRESETS))]
    dim = _integer("solver.dimension", s.get("dimension", 2), (2, 3))
    if dim == 3 and geometry.width is None:
        raise ParameterError("solver.dimension = 3 needs geometry.width_mm (a 3-D finger has a finite width; "
                             "leave width_mm out only for plane strain, dimension = 2)")
    order = _integer("solver.order", s.get("order", preset.order), (1, 2))
    mesh = s.get("mesh", preset.mesh)
    if isinstance(mesh, list):
        mesh = tuple(mesh)
    steps = _integer("solver.steps", s.get("steps", preset.steps), lo=1, hi=100000)
    field_steps = _integer("solver.field_steps", s.get("field_steps", preset.field_steps), lo=1, hi=100000)
    ls = _choice("solver.linear_solver", s.get("linear_solver", "auto"), LINEAR_SOLVERS)
    extra = {k: s[k] for k in _SOLVER_EXTRA if k in s}
    return _build("solver", SolverSettings, dimension=dim, order=order, mesh=mesh, linear_solver=ls, **extra), steps, field_steps


def _build(section, cls, **kw):
    """Construct a params record; its own validation message gets the table name in front."""
    try:
        return cls(**kw)
    except ParameterError as e:
        raise ParameterError(f"{section}.{e}") from None


def model_from_tables(tables: dict, overrides: dict | None = None, *, path: str | None = None) -> ModelFile:
    """The :class:`ModelFile` of parsed TOML tables, after ``overrides`` ({"geometry.width_mm": 12.0, ...})."""
    _check_tables(tables, required=False)
    d = apply_overrides(tables, overrides)
    _check_tables(d)
    geometry, t_mm = _geometry(d["geometry"])
    G_Pa = _shear_modulus_Pa(d["mae"])
    scales = Scales(G_MAE_Pa=G_Pa, h_m=t_mm * 1e-3)
    mae = _mae(d["mae"], scales)
    niti = _niti(d.get("niti", {}), scales)
    solver, steps, field_steps = _solver(d.get("solver", {}), geometry)
    model = Model(geometry=geometry, niti=niti, mae=mae, solver=solver)
    si = {s: dict(d[s]) for s in SCHEMA if s in d}
    bounds = _bounds(d["bounds"], si_values(model, scales)) if d.get("bounds") else {}
    return ModelFile(model=model, scales=scales, steps=steps, field_steps=field_steps, si=si,
                     provenance=copy.deepcopy(d.get("provenance", {})), bounds=bounds, name=d.get("name", ""),
                     description=d.get("description", ""), path=path)


def _bounds(b: dict, values: dict) -> dict:
    """``[bounds]`` ({table: {key: [lo, hi]}}) as {"table.key": (lo, hi)}; each must contain the model's value."""
    out = {}
    for sec, t in b.items():
        if sec not in SCHEMA or not isinstance(t, dict):
            raise ParameterError(f"bounds.{sec}: expected bounds of numeric keys, e.g. bounds.mae.shear_modulus_kPa "
                                 f"= [lo, hi]; allowed tables: geometry, mae, niti")
        for k, v in t.items():
            dotted = f"{sec}.{k}"
            if dotted not in NUMERIC_KEYS:
                if k not in _keys(sec):
                    raise ParameterError(f"bounds.{_unknown_key(sec, k)}")
                raise ParameterError(f"bounds.{dotted}: not a number that can be fitted; allowed: numeric keys of "
                                     "[geometry], [mae], [niti]")
            if not isinstance(v, list) or len(v) != 2:
                raise ParameterError(f"bounds.{dotted} must be a pair [lo, hi], got {v!r}")
            lo = _number(f"bounds.{dotted} lower", v[0])
            hi = _number(f"bounds.{dotted} upper", v[1])
            if not lo < hi:
                raise ParameterError(f"bounds.{dotted} = {v!r}: the lower bound must be below the upper one")
            if not lo <= values[dotted] <= hi:
                raise ParameterError(f"bounds.{dotted} = {v!r} excludes the model's value {values[dotted]:.6g}")
            out[dotted] = (lo, hi)
    return out


def si_values(model: Model, scales: Scales) -> dict:
    """Every numeric key (:data:`NUMERIC_KEYS`, all alternatives) of ``model`` at ``scales``, as {"table.key": value}."""
    t = model_to_tables(model, scales)
    out = {f"{s}.{k}": v for s in ("geometry", "mae", "niti") for k, v in t[s].items() if f"{s}.{k}" in NUMERIC_KEYS}
    G_kPa, lam = scales.G_MAE_Pa / 1e3, model.mae.lam
    out.update({"mae.shear_modulus_MPa": G_kPa / 1e3, "mae.bulk_modulus_kPa": (lam + 2 / 3) * G_kPa,
                "mae.bulk_modulus_MPa": (lam + 2 / 3) * G_kPa / 1e3, "mae.lame_MPa": lam * G_kPa / 1e3,
                "mae.poisson": lam / (2 * (lam + 1)),  # nu = lambda / (2 (lambda + G)), G = 1
                "mae.remanent_flux_density_mT": MU0 * scales.field_to_kA_m(model.mae.Mr) * 1e6})
    if "geometry.width_mm" not in out:
        out["geometry.width_mm"] = math.inf  # plane strain: infinitely wide
    return {k: out[k] for k in NUMERIC_KEYS}


def load_model_file(path, overrides: dict | None = None) -> ModelFile:
    """Read an SI model file (TOML). ``overrides``: {"table.key": value} applied on top (None removes a key)."""
    p = Path(path)
    d = read_toml(p, "model file")
    try:
        return model_from_tables(d, overrides, path=str(p))
    except ParameterError as e:
        raise ParameterError(f"{p.name}: {e}") from None


def model_to_tables(model: Model, scales: Scales, *, steps: int | None = None, field_steps: int | None = None) -> dict:
    """The SI tables of a model file for ``model`` at ``scales`` (reading them back gives the same model).

    Written keys: geometry in mm, MAE shear modulus and Lamé parameter in kPa, M_r in kA/m, NiTi in MPa / K,
    the solver's dimension, order, mesh, linear solver and any other setting that differs from its default.
    """
    g, mae, s = model.geometry, model.mae, model.solver
    if mae.G != 1.0:
        raise ParameterError(f"mae.G = {mae.G!r}: a model file needs G_MAE = 1 (the shear modulus is the stress unit)")
    h_mm = scales.h_m * 1e3
    geometry = {"length_mm": g.length * h_mm, "thickness_mm": h_mm, "niti_thickness_mm": g.h_N * h_mm}
    if g.width is not None:
        geometry["width_mm"] = g.width * h_mm
    G_kPa = scales.G_MAE_Pa / 1e3
    mae_t = {"shear_modulus_kPa": G_kPa, "lame_kPa": mae.lam * G_kPa,
             "remanent_magnetization_kA_m": scales.field_to_kA_m(mae.Mr),
             "magnetization_angle_deg": math.degrees(mae.Mr_angle), "law": mae.law, "magnetization": mae.magnetization}
    solver = {"dimension": s.dimension, "order": s.order,
              "mesh": list(s.mesh) if isinstance(s.mesh, tuple) else s.mesh, "linear_solver": s.linear_solver}
    if not isinstance(solver["mesh"], (str, list)):
        raise ParameterError(f"solver.mesh = {s.mesh!r}: a model file takes a level name or [nx, nN, nM]")
    default = SolverSettings()
    for k in _SOLVER_EXTRA:
        v = getattr(s, k)
        if v != getattr(default, k):
            if v is None:
                raise ParameterError(f"solver.{k} = None cannot be written to a model file")
            solver[k] = v
    if steps is not None:
        solver["steps"] = steps
    if field_steps is not None:
        solver["field_steps"] = field_steps
    return {"geometry": geometry, "mae": mae_t, "niti": niti_to_si(model.niti, scales), "solver": solver}


_COMMENTS = {
    "geometry": "lengths in mm; thickness_mm is the total (NiTi + MAE) and the length unit h",
    "mae": "magnetoactive elastomer; the shear modulus is the stress unit G",
    "niti": "titanium nickelide layer, eq. (1)-(5): moduli in MPa, temperatures in K",
    "solver": "dimension 2: plane strain; 3: finite width (needs geometry.width_mm)",
}


def model_file_text(model: Model, scales: Scales, *, steps: int | None = None, field_steps: int | None = None,
                    name: str = "", description: str = "", provenance: dict | None = None, bounds: dict | None = None,
                    header: str = "", like: dict | None = None) -> str:
    """TOML text of a model file (see :func:`model_to_tables`); ``header`` becomes leading comment lines.

    ``bounds``: {"table.key": (lo, hi)} as in :attr:`ModelFile.bounds`; ``provenance``: a table of strings,
    numbers and sub-tables (e.g. data file hashes, residual, date); ``like``: the SI tables of a file
    (:attr:`ModelFile.si`) whose forms to keep (``poisson`` rather than ``lame_kPa``, MPa rather than kPa).
    """
    d = {}
    if name:
        d["name"] = name
    if description:
        d["description"] = description
    d.update(model_to_tables(model, scales, steps=steps, field_steps=field_steps))
    if like:
        values = si_values(model, scales)
        for g in _groups("mae"):
            used = [k for k in g if k in like.get("mae", {})]
            if len(g) > 1 and used:
                t = d["mae"]
                at = next(i for i, k in enumerate(t) if k in g)
                items = [(k, v) for k, v in t.items() if k not in g]
                items.insert(at, (used[0], values[f"mae.{used[0]}"]))
                d["mae"] = dict(items)
    if bounds:
        d["bounds"] = {}
        for dotted, (lo, hi) in bounds.items():
            sec, _, k = dotted.partition(".")
            d["bounds"].setdefault(sec, {})[k] = [float(lo), float(hi)]
    if provenance:
        d["provenance"] = provenance
    text = toml_dumps(d, comments=_COMMENTS, header=header)
    model_from_tables(tomllib.loads(text))  # what is written must read back (refuse before touching the file)
    return text


def write_model_file(path, model: Model, scales: Scales, **kw) -> Path:
    """Write a model file atomically (temporary file + rename: never half-written); returns the path.

    Keyword arguments as :func:`model_file_text` (steps, field_steps, name, description, provenance, bounds,
    header, like).
    """
    from .io import atomic_write_text

    text = model_file_text(model, scales, **kw)
    p = Path(path)
    atomic_write_text(p, text)
    return p


__all__ = ["ModelFile", "load_model_file", "model_from_tables", "apply_overrides", "model_to_tables",
           "model_file_text", "write_model_file", "niti_to_si", "PAPER_NITI_SI", "MODEL_KEYS", "NUMERIC_KEYS", "SCHEMA", "si_values",
           "finger_mismatch", "field_differences"]


# dimensionless model field -> the model-file key it comes from (for mismatch messages)
_FILE_KEYS = {"geometry.length": "geometry.length_mm", "geometry.h_N": "geometry.niti_thickness_mm",
              "mae.lam": "mae.lame_kPa", "mae.G": "mae.shear_modulus_kPa", "mae.Mr": "mae.remanent_magnetization_kA_m",
              "mae.Mr_angle": "mae.magnetization_angle_deg", "mae.law": "mae.law",
              "mae.magnetization": "mae.magnetization"}


def field_differences(a, b, prefix: str, rtol: float = 1e-6, skip=()) -> list[tuple[str, object, object]]:
    """(``prefix.field``, value of ``a``, value of ``b``) for every field of the dataclass ``a`` (not in ``skip``)
    where ``b`` differs: numbers beyond ``rtol`` (absolute 1e-12), other values by equality."""
    out = []
    for f in dataclasses.fields(a):
        if f.name in skip:
            continue
        va, vb = getattr(a, f.name), getattr(b, f.name)
        num = isinstance(va, (int, float)) and isinstance(vb, (int, float))
        if not (math.isclose(va, vb, rel_tol=rtol, abs_tol=1e-12) if num else va == vb):
            out.append((f"{prefix}.{f.name}", va, vb))
    return out


def finger_mismatch(model, h_N: float, length: float, niti, mae, rtol: float = 1e-6) -> str | None:
    """The first model-file key where ``model`` (dimensionless) differs from a finger built for (h_N, length,
    niti, mae) — e.g. a surrogate table's design — as ``"key (file a, built for b)"``; None if they agree."""
    niti_keys = {f: k for k, (f, _, _) in _NITI.items()}
    diff = [(k, a, b) for k, a, b in (("geometry.length", model.geometry.length, length),
                                      ("geometry.h_N", model.geometry.h_N, h_N))
            if not math.isclose(a, b, rel_tol=rtol, abs_tol=1e-12)]
    diff += field_differences(model.mae, mae, "mae", rtol) + field_differences(model.niti, niti, "niti", rtol)
    if not diff:
        return None
    k, a, b = diff[0]
    key = _FILE_KEYS.get(k) or (f"niti.{niti_keys[k[5:]]}" if k.startswith("niti.") and k[5:] in niti_keys else k)
    return f"{key} (dimensionless {k}: model file {a!r}, built for {b!r})"
