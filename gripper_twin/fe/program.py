"""Load programs: sequences of segments that ramp field, temperature, tip loads and constraints.

Each segment ramps linearly, over ``steps`` load steps, from the state the previous segment left to the
targets it names; quantities it does not name stay as they are. The paper's program (Fig. 3) is
:func:`paper_program`. Programs load from TOML or JSON (:func:`load_program`), in the dimensionless units or
with SI keys (``field_kA_m`` / ``field_mT``, ``field_angle_deg``, ``temperature_K``) converted by the model's
:class:`~gripper_twin.units.Scales`.
"""
from __future__ import annotations

import difflib
import json
import math
import tomllib
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from ..errors import ParameterError, check_range
from ..units import MU0, PAPER_SCALES, Scales

THETA_HOT = 313.0     # K, paper: field applied at Ms (austenite)
THETA_COLD = 293.0    # K, paper: cooled to Mf (martensite)
THETA_HEATED = 353.0  # K, above Af = 343 K: full reverse transformation


@dataclass(frozen=True)
class Segment:
    """One ramp of the load program (dimensionless units).

    H: field magnitude target; field_angle: direction of H0 in degrees from +x (paper: 90, along y);
    Theta: temperature target (K); tip_force: (fx, fy) total force per unit width on the end face;
    tip_moment: moment per unit width on the end face; tip_displacement: (ux, uy) rigid translation of the
    end face relative to its position at the segment start (the face is then held);
    hold: names of boundary patches fixed where they are at the segment start ("contact": the top (MAE)
    surface over the last ``contact_length`` of the finger; "tip": the end face).
    """

    name: str
    steps: int = 10
    H: float | None = None
    field_angle: float | None = None
    Theta: float | None = None
    tip_force: tuple[float, float] | None = None
    tip_moment: float | None = None
    tip_displacement: tuple[float, float] | None = None
    hold: tuple[str, ...] = ()
    contact_length: float = 1.0

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"segment name must be a non-empty string, got {self.name!r}")
        try:
            bad_steps = isinstance(self.steps, bool) or int(self.steps) != self.steps or not 1 <= self.steps <= 100000
        except (TypeError, ValueError, OverflowError):  # None, "abc", nan, inf
            bad_steps = True
        if bad_steps:
            raise ParameterError(f"segment {self.name!r}: steps = {self.steps!r} is outside the allowed range [1, 100000]")
        if self.H is not None:
            check_range(f"segment {self.name!r}: H", self.H, -10.0, 10.0)
        if self.field_angle is not None:
            check_range(f"segment {self.name!r}: field_angle", self.field_angle, -360, 360, unit="deg")
        if self.Theta is not None:
            check_range(f"segment {self.name!r}: Theta", self.Theta, 1.0, 2000.0, unit="K")
        for nm in ("tip_force", "tip_displacement"):
            v = getattr(self, nm)
            if v is not None:
                if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") or len(v) != 2:
                    raise ParameterError(f"segment {self.name!r}: {nm} must be a pair (x, y), got {v!r}")
                for c, x in zip("xy", v):
                    check_range(f"segment {self.name!r}: {nm}_{c}", x, -1e6, 1e6)
                object.__setattr__(self, nm, (float(v[0]), float(v[1])))
        if self.tip_moment is not None:
            check_range(f"segment {self.name!r}: tip_moment", self.tip_moment, -1e6, 1e6)
        allowed = ("contact", "tip")
        if not isinstance(self.hold, (str, tuple, list)):
            raise ParameterError(f"segment {self.name!r}: hold = {self.hold!r}; allowed: a list of 'contact', 'tip'")
        hold = (self.hold,) if isinstance(self.hold, str) else tuple(self.hold)
        for hname in hold:
            if hname not in allowed:
                raise ParameterError(f"segment {self.name!r}: hold = {hname!r}; allowed: {', '.join(allowed)}")
        object.__setattr__(self, "hold", hold)
        check_range(f"segment {self.name!r}: contact_length", self.contact_length, 0.0, 1000.0, lo_open=True)


@dataclass(frozen=True)
class LoadState:
    """The load at one instant."""

    H: float = 0.0
    field_angle: float = 90.0
    Theta: float = THETA_HOT
    tip_force: tuple[float, float] = (0.0, 0.0)
    tip_moment: float = 0.0

    @property
    def Hx(self) -> float:
        return self.H * math.cos(math.radians(self.field_angle))

    @property
    def Hy(self) -> float:
        return self.H * math.sin(math.radians(self.field_angle))

    def to_dict(self):
        return asdict(self)


def ramp(a: LoadState, seg: Segment, s: float) -> LoadState:
    """Load at fraction s ∈ [0, 1] of segment ``seg`` starting from ``a``."""

    def lerp(x0, x1):
        if x1 is None:
            return x0
        return x1 if s >= 1.0 else x0 + s * (x1 - x0)

    tf = a.tip_force if seg.tip_force is None else tuple(lerp(x0, x1) for x0, x1 in zip(a.tip_force, seg.tip_force))
    return LoadState(H=lerp(a.H, seg.H), field_angle=lerp(a.field_angle, seg.field_angle),
                     Theta=lerp(a.Theta, seg.Theta), tip_force=tf, tip_moment=lerp(a.tip_moment, seg.tip_moment))


@dataclass(frozen=True)
class Program:
    segments: tuple[Segment, ...]
    initial: LoadState = field(default_factory=LoadState)

    def __post_init__(self):
        if not self.segments:
            raise ParameterError("a program needs at least one segment")
        names = [s.name for s in self.segments]
        if len(set(names)) != len(names):
            raise ParameterError(f"segment names must be unique, got {names}")
        a = self.initial  # same ranges as the segments' targets
        check_range("initial H", a.H, -10.0, 10.0)
        check_range("initial field_angle", a.field_angle, -360, 360, unit="deg")
        check_range("initial Theta", a.Theta, 1.0, 2000.0, unit="K")
        if isinstance(a.tip_force, (str, bytes)) or not hasattr(a.tip_force, "__len__") or len(a.tip_force) != 2:
            raise ParameterError(f"initial tip_force must be a pair (x, y), got {a.tip_force!r}")
        for c, x in zip("xy", a.tip_force):
            check_range(f"initial tip_force_{c}", x, -1e6, 1e6)
        check_range("initial tip_moment", a.tip_moment, -1e6, 1e6)

    def with_steps(self, steps: int) -> "Program":
        return replace(self, segments=tuple(replace(s, steps=steps) for s in self.segments))

    def to_dict(self):
        return {"initial": asdict(self.initial), "segments": [asdict(s) for s in self.segments]}


def paper_program(H: float = 0.1, steps: int = 10, heat: bool = False, field_angle: float = 90.0,
                  field_steps: int | None = None) -> Program:
    """Fig. 3: field 0 → H at 313 K, cool to 293 K in field, field H → 0 at 293 K (optionally heat to 353 K).

    ``steps`` load steps for the temperature stages; ``field_steps`` (default: ``steps``) for the two field
    ramps. At constant temperature nothing transforms, so the field ramps are path independent: their step
    count only has to let Newton converge (step cutting takes over when it is too small).
    """
    fs = steps if field_steps is None else field_steps
    segs = [Segment("field_on", fs, H=H, field_angle=field_angle),
            Segment("cooled", steps, Theta=THETA_COLD),
            Segment("field_off", fs, H=0.0)]
    if heat:
        segs.append(Segment("heated", steps, Theta=THETA_HEATED))
    return Program(tuple(segs), LoadState(H=0.0, field_angle=field_angle, Theta=THETA_HOT))


# SI alternatives of the dimensionless keys (exactly one form per quantity): key -> (dimensionless key, unit)
_SI_KEYS = {"field_kA_m": ("H", "kA/m"), "field_mT": ("H", "mT"), "field_angle_deg": ("field_angle", "deg"),
            "temperature_K": ("Theta", "K"), "tip_displacement_mm": ("tip_displacement", "mm"),
            "contact_length_mm": ("contact_length", "mm"),
            "tip_force_N_per_m": ("tip_force", "N/m"), "tip_force_N": ("tip_force", "N"),
            "tip_moment_N_m_per_m": ("tip_moment", "N m/m"), "tip_moment_N_m": ("tip_moment", "N m")}
_NO_UNIT = {"field": "H", "temperature": "Theta"}  # a quantity named without its unit
_SEG_KEYS = {f for f in Segment.__dataclass_fields__} | set(_SI_KEYS)
_INIT_KEYS = {f for f in LoadState.__dataclass_fields__} | {k for k, (d, _) in _SI_KEYS.items()
                                                              if d in LoadState.__dataclass_fields__}


def _unknown(where: str, bad: set, allowed: set) -> ParameterError:
    k = sorted(bad)[0]
    if k in _NO_UNIT:
        alts = [_NO_UNIT[k]] + [s for s, (d, _) in _SI_KEYS.items() if d == _NO_UNIT[k] and s in allowed]
        return ParameterError(f"{where}: {k!r} has no unit; allowed: {', '.join(repr(a) for a in alts)} "
                              f"(the first dimensionless)")
    near = difflib.get_close_matches(k, sorted(allowed), n=1, cutoff=0.6)
    hint = f"did you mean {near[0]!r}? " if near else ""
    return ParameterError(f"unknown keys in {where}: {sorted(bad)}; {hint}allowed: {sorted(allowed)}")


def _from_si(where: str, t: dict, scales: Scales, width_m: float | None) -> dict:
    """``t`` with its SI keys replaced by the dimensionless ones (lengths / h, fields / sqrt(G/mu0), forces per
    unit width / (G h), moments per unit width / (G h²); a total force or moment is divided by ``width_m``)."""
    out = {k: v for k, v in t.items() if k not in _SI_KEYS}
    for dim in {d for d, _ in _SI_KEYS.values()}:
        given = [k for k in (dim, *(s for s, (d, _) in _SI_KEYS.items() if d == dim)) if k in t]
        if len(given) > 1:
            raise ParameterError(f"{where}: {' and '.join(given)} given; give exactly one of them")
    H1 = scales.field_A_per_m  # A/m
    lim_kA = float(f"{10 * H1 / 1e3:.6g}")  # |H| <= 10 (Segment), rounded for the message
    for k, v in t.items():
        if k not in _SI_KEYS:
            continue
        name = f"{where}: {k}"
        if k == "field_kA_m":
            out["H"] = check_range(name, v, -lim_kA, lim_kA, unit="kA/m", strict=True) * 1e3 / H1
        elif k == "field_mT":  # B = mu0 H
            lim = float(f"{lim_kA * 1e3 * MU0 * 1e3:.6g}")
            out["H"] = check_range(name, v, -lim, lim, unit="mT", strict=True) * 1e-3 / MU0 / H1
        elif k == "field_angle_deg":  # from the finger axis (+x): the same number as field_angle
            out["field_angle"] = check_range(name, v, -360, 360, unit="deg", strict=True)
        elif k == "temperature_K":
            out["Theta"] = check_range(name, v, 1.0, 2000.0, unit="K", strict=True)
        elif k == "tip_displacement_mm":
            if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") or len(v) != 2:
                raise ParameterError(f"{name} must be a pair [x, y] in mm, got {v!r}")
            lim = float(f"{scales.length_to_mm(1e6):.6g}")
            out["tip_displacement"] = tuple(scales.length_from_mm(check_range(f"{name}_{c}", x, -lim, lim, unit="mm", strict=True))
                                            for c, x in zip("xy", v))
        elif k == "contact_length_mm":
            lim = float(f"{scales.length_to_mm(1000.0):.6g}")
            out["contact_length"] = scales.length_from_mm(check_range(name, v, 0.0, lim, lo_open=True, unit="mm", strict=True))
        elif k.startswith(("tip_force_", "tip_moment_")):
            per_width = k.endswith("_per_m")
            if not per_width and width_m is None:
                raise ParameterError(f"{name}: a total force or moment needs the finger's width (geometry.width_mm "
                                     f"of the model file); for plane strain give {k}_per_m (per unit width)")
            w = 1.0 if per_width else width_m
            unit = _SI_KEYS[k][1]
            if k.startswith("tip_moment_"):
                one = scales.G_MAE_Pa * scales.h_m ** 2 * w   # N m/m (or N m) of one dimensionless moment
                lim = float(f"{1e6 * one:.6g}")
                out["tip_moment"] = check_range(name, v, -lim, lim, unit=unit, strict=True) / one
                continue
            if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") or len(v) != 2:
                raise ParameterError(f"{name} must be a pair [x, y] in {unit}, got {v!r}")
            one = scales.G_MAE_Pa * scales.h_m * w            # N/m (or N) of one dimensionless force per width
            lim = float(f"{1e6 * one:.6g}")
            out["tip_force"] = tuple(check_range(f"{name}_{c}", x, -lim, lim, unit=unit, strict=True) / one
                                     for c, x in zip("xy", v))
    return out


def program_from_dict(d: dict, scales: Scales = PAPER_SCALES, width_m: float | None = None) -> Program:
    """A :class:`Program` from parsed TOML/JSON: keys of :class:`Segment` / :class:`LoadState`, or SI ones.

    SI keys (converted with ``scales``): ``field_kA_m`` or ``field_mT`` (B = mu0 H) for H, ``field_angle_deg``
    (from the finger axis) for field_angle, ``temperature_K`` for Theta, ``tip_force_N_per_m`` /
    ``tip_moment_N_m_per_m`` (per unit width) or ``tip_force_N`` / ``tip_moment_N_m`` (the finger's total: needs
    ``width_m``) for tip_force / tip_moment, and in segments ``tip_displacement_mm`` and ``contact_length_mm``.
    Exactly one form per quantity.
    """
    if not isinstance(d, dict):
        raise ParameterError(f"a program must be a table with keys 'initial', 'segments', got {type(d).__name__}")
    unknown = set(d) - {"initial", "segments"}
    if unknown:
        raise ParameterError(f"unknown program keys {sorted(unknown)}; allowed: 'initial', 'segments'")
    init = d.get("initial", {})
    if not isinstance(init, dict):
        raise ParameterError(f"'initial' must be a table of {sorted(_INIT_KEYS)}, got {init!r}")
    if not isinstance(d.get("segments", []), list) or not all(isinstance(s, dict) for s in d.get("segments", [])):
        raise ParameterError(f"'segments' must be a list of tables ([[segments]] in TOML), got {d.get('segments')!r}")
    bad = set(init) - _INIT_KEYS
    if bad:
        raise _unknown("'initial'", bad, _INIT_KEYS)
    segs = []
    for i, s in enumerate(d.get("segments", [])):
        where = f"segment {s['name']!r} ({i})" if isinstance(s.get("name"), str) else f"segment {i}"
        bad = set(s) - _SEG_KEYS
        if bad:
            raise _unknown(where, bad, _SEG_KEYS)
        if "name" not in s:
            raise ParameterError(f"segment {i} has no 'name'")
        s = _from_si(where, s, scales, width_m)
        for k in ("tip_force", "tip_displacement"):
            if isinstance(s.get(k), list):
                s[k] = tuple(s[k])
        if "hold" in s:
            s["hold"] = (s["hold"],) if isinstance(s["hold"], str) else tuple(s["hold"]) if isinstance(s["hold"], list) else s["hold"]
        segs.append(Segment(**s))
    init = _from_si("initial", init, scales, width_m)
    if isinstance(init.get("tip_force"), list):
        init = dict(init, tip_force=tuple(init["tip_force"]))
    return Program(tuple(segs), LoadState(**init))


def load_program(path, scales: Scales = PAPER_SCALES, width_m: float | None = None) -> Program:
    """Read a program from a .toml or .json file (keys as in :func:`program_from_dict`; SI keys use ``scales``
    and, for total tip forces and moments in N and N m, the finger's width ``width_m``)."""
    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"program file {str(p)!r} does not exist")
    text = p.read_text()
    try:
        d = tomllib.loads(text) if p.suffix == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as e:
        raise ParameterError(f"cannot parse program file {str(p)!r}: {e}") from None
    return program_from_dict(d, scales, width_m)
