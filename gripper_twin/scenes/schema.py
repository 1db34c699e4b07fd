"""Scene files (TOML): dataclasses and validation.

A scene names the effects it calls for, and only those are simulated (see :mod:`gripper_twin.scenes.run`)::

    [scene]      name, description (required); control_dt_s
    [effects]    magnetic, thermal, contact, gravity, large_deflection (all required, true/false)
    [gripper]    H_program, retention, segments, timestep_s, width_m, fingers, damping_ratio,
                 surrogate (table path; default: the shipped paper finger), table (a table under the object)
    [programming] method ("surrogate" | "fe"), fe_mesh, fe_steps
    [object]     optional; shape, size_m, mass_kg, friction (as gripper_twin.sim.design.ObjectSpec)
    [thermal]    tau_s (required when thermal is on), T0_K
    [[phase]]    at least one; name, duration_s (required); field_kA_m, ramp_s, T_set_K, release, release_s,
                 table_shift_m, force_limit_N (optional)
    [replay]     rerun (.rrd path, optional), every

The defaults of the optional keys are those of the dataclasses below (one source); :data:`_SCHEMA` adds
each key's type and allowed range.

Errors are :class:`~gripper_twin.errors.ParameterError` naming the file, the section, the key and, for
numbers, the allowed range.
"""
from __future__ import annotations

from dataclasses import MISSING, asdict, dataclass, field
from pathlib import Path

from ..errors import ParameterError, check_range
from ..io import read_toml

REQUIRED = object()
EFFECTS = ("magnetic", "thermal", "contact", "gravity", "large_deflection")


@dataclass(frozen=True)
class Effects:
    magnetic: bool
    thermal: bool
    contact: bool
    gravity: bool
    large_deflection: bool

    def on(self) -> list[str]:
        return [e for e in EFFECTS if getattr(self, e)]


@dataclass(frozen=True)
class GripperSection:
    H_program: float = 0.1
    retention: float = 1.0
    segments: int = 8
    timestep_s: float = 1e-3
    width_m: float = 0.010
    fingers: str = "AB"
    damping_ratio: float = 1.0
    surrogate: str | None = None
    table: bool = False              # a table under the object (it stays; see the pick-and-place scene)


@dataclass(frozen=True)
class ProgrammingSection:
    method: str = "surrogate"       # "surrogate": the table's programmed state; "fe": also run the FE programming
    fe_mesh: str = "coarse"
    fe_steps: int = 3


@dataclass(frozen=True)
class ObjectSection:
    shape: str = "box"
    size_m: tuple = (0.020, 0.020, 0.020)
    mass_kg: float = 0.010
    friction: float = 0.8


@dataclass(frozen=True)
class ThermalSection:
    tau_s: float | None = None
    T0_K: float = 293.0


@dataclass(frozen=True)
class Phase:
    name: str
    duration_s: float
    field_kA_m: float | None = None      # target field, ramped linearly from the current one over ramp_s
    ramp_s: float | None = None          # default: the whole phase
    T_set_K: float | None = None         # thermal set point (only with thermal on)
    release: bool = False                # release the object's hold weld and bring its weight in over the phase
    release_s: float | None = None       # soften the weld over this time before switching it off (default: at once)
    table_shift_m: float | None = None   # move the table (gripper.table) by this much along z over the phase (smoothstep)
    force_limit_N: float | None = None   # stop raising the field once a finger's normal force exceeds this;
    # once it has stopped the ramp it keeps guarding in the following phases (until one sets a field or a
    # limit of its own): a force above it lowers the field in proportion


@dataclass(frozen=True)
class ReplaySection:
    rerun: str | None = None
    every: int = 2


@dataclass(frozen=True)
class SceneSpec:
    name: str
    description: str
    effects: Effects
    phases: tuple
    control_dt_s: float = 5e-3
    gripper: GripperSection = field(default_factory=GripperSection)
    programming: ProgrammingSection = field(default_factory=ProgrammingSection)
    object: ObjectSection | None = None
    thermal: ThermalSection = field(default_factory=ThermalSection)
    replay: ReplaySection = field(default_factory=ReplaySection)
    path: str | None = None

    @property
    def duration_s(self) -> float:
        return float(sum(p.duration_s for p in self.phases))

    def to_dict(self) -> dict:
        return asdict(self)


# ---------------------------------------------------------------------------------------------- validation
# key -> (kind, lo, hi, unit) | (kind, choices) | (kind,); kind: "bool", "float", "int", "str", "vec", "choice".
# The defaults are the dataclasses' (a field without a default is a required key).
_SCHEMA = {
    "scene": {"name": ("str",), "description": ("str",), "control_dt_s": ("float", 1e-4, 0.1, "s")},
    "effects": {e: ("bool",) for e in EFFECTS},
    "gripper": {"H_program": ("float", 0.0, 0.2, ""), "retention": ("float", 0.0, 1.0, ""),
                "segments": ("int", 2, 200, ""), "timestep_s": ("float", 1e-5, 1e-2, "s"),
                "width_m": ("float", 1e-4, 1.0, "m"), "fingers": ("choice", ("A", "B", "AB")),
                "damping_ratio": ("float", 0.01, 100.0, ""), "surrogate": ("str",), "table": ("bool",)},
    "programming": {"method": ("choice", ("surrogate", "fe")),
                    "fe_mesh": ("choice", ("coarse", "draft", "default", "medium", "fine")),
                    "fe_steps": ("int", 1, 100, "")},
    "object": {"shape": ("choice", ("box", "sphere", "cylinder")), "size_m": ("vec", 1e-4, 1.0, "m"),
               "mass_kg": ("float", 1e-7, 100.0, "kg"), "friction": ("float", 0.0, 10.0, "")},
    "thermal": {"tau_s": ("float", 1e-4, 1e4, "s"), "T0_K": ("float", 200.0, 500.0, "K")},
    "phase": {"name": ("str",), "duration_s": ("float", 1e-3, 100.0, "s"),
              "field_kA_m": ("float", -200.0, 200.0, "kA/m"), "ramp_s": ("float", 0.0, 100.0, "s"),
              "T_set_K": ("float", 200.0, 600.0, "K"), "release": ("bool",),
              "release_s": ("float", 0.0, 10.0, "s"),
              "table_shift_m": ("float", -0.1, 0.1, "m"), "force_limit_N": ("float", 1e-6, 100.0, "N")},
    "replay": {"rerun": ("str",), "every": ("int", 1, 10000, "")},
}
_CLASSES = {"scene": SceneSpec, "effects": Effects, "gripper": GripperSection, "programming": ProgrammingSection,
            "object": ObjectSection, "thermal": ThermalSection, "phase": Phase, "replay": ReplaySection}


def _default(cls, key: str):
    """The dataclass default of ``cls.key``, or REQUIRED if it has none."""
    f = cls.__dataclass_fields__[key]
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:
        return f.default_factory()
    return REQUIRED


_TOP = {"scene", "effects", "gripper", "programming", "object", "thermal", "phase", "replay"}


def _section(where: str, sec: str, d, label: str) -> dict:
    if not isinstance(d, dict):
        raise ParameterError(f"{where}: {label} must be a table of keys, got {type(d).__name__}")
    schema = _SCHEMA[sec]
    bad = sorted(set(d) - set(schema))
    if bad:
        raise ParameterError(f"{where}: unknown key {label}.{bad[0]}; allowed keys in {label}: {', '.join(schema)}")
    out = {}
    for key, spec in schema.items():
        kind, default = spec[0], _default(_CLASSES[sec], key)
        name = f"{where}: {label}.{key}"
        if key not in d:
            if default is REQUIRED:
                raise ParameterError(f"{where}: missing required key {label}.{key}")
            out[key] = default
            continue
        v = d[key]
        if kind == "bool":
            if not isinstance(v, bool):
                raise ParameterError(f"{name} must be true or false, got {v!r}")
        elif kind == "str":
            if not isinstance(v, str) or not v:
                raise ParameterError(f"{name} must be a non-empty string, got {v!r}")
        elif kind == "choice":
            if v not in spec[1]:
                raise ParameterError(f"{name} = {v!r}; allowed: {', '.join(map(repr, spec[1]))}")
        elif kind in ("float", "int"):
            lo, hi, unit = spec[1:]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParameterError(f"{name} must be a number in the allowed range [{lo}, {hi}] {unit}".rstrip()
                                     + f", got {v!r}")
            if kind == "int" and int(v) != v:
                raise ParameterError(f"{name} must be an integer in the allowed range [{lo}, {hi}], got {v!r}")
            v = check_range(name, v, lo, hi, unit=unit)
            v = int(v) if kind == "int" else v
        elif kind == "vec":
            lo, hi, unit = spec[1:]
            if not isinstance(v, list) or not v:
                raise ParameterError(f"{name} must be a list of numbers, got {v!r}")
            v = tuple(check_range(f"{name}[{i}]", x, lo, hi, unit=unit) for i, x in enumerate(v))
        out[key] = v
    return out


def parse_scene(d: dict, where: str = "scene") -> SceneSpec:
    """A validated :class:`SceneSpec` from a parsed TOML document."""
    bad = sorted(set(d) - _TOP)
    if bad:
        raise ParameterError(f"{where}: unknown section [{bad[0]}]; allowed sections: {', '.join(sorted(_TOP))}")
    for sec in ("scene", "effects", "phase"):
        if sec not in d:
            raise ParameterError(f"{where}: missing required section [{sec}]" if sec != "phase"
                                 else f"{where}: missing required section [[phase]] (at least one phase)")
    sc = _section(where, "scene", d["scene"], "scene")
    eff = Effects(**_section(where, "effects", d["effects"], "effects"))
    gr = GripperSection(**_section(where, "gripper", d.get("gripper", {}), "gripper"))
    pr = ProgrammingSection(**_section(where, "programming", d.get("programming", {}), "programming"))
    ob = ObjectSection(**_section(where, "object", d["object"], "object")) if "object" in d else None
    th = ThermalSection(**_section(where, "thermal", d.get("thermal", {}), "thermal"))
    rp = ReplaySection(**_section(where, "replay", d.get("replay", {}), "replay"))
    raw = d["phase"]
    if not isinstance(raw, list) or not raw:
        raise ParameterError(f"{where}: [[phase]] must be a list of at least one phase table")
    phases = []
    for i, p in enumerate(raw):
        ph = Phase(**_section(where, "phase", p, f"phase[{i}]"))
        if ph.ramp_s is not None and ph.ramp_s > ph.duration_s:
            raise ParameterError(f"{where}: phase[{i}].ramp_s = {ph.ramp_s} s is outside the allowed range "
                                 f"[0, duration_s = {ph.duration_s}] s")
        if ph.table_shift_m is not None and not gr.table:
            raise ParameterError(f"{where}: phase[{i}].table_shift_m needs gripper.table = true")
        if ph.release_s is not None and not ph.release:
            raise ParameterError(f"{where}: phase[{i}].release_s needs release = true")
        if ph.release_s is not None and ph.release_s > ph.duration_s:
            raise ParameterError(f"{where}: phase[{i}].release_s = {ph.release_s} s is outside the allowed range "
                                 f"[0, duration_s = {ph.duration_s}] s")
        if (ph.release or ph.force_limit_N is not None) and ob is None:
            raise ParameterError(f"{where}: phase[{i}] ({ph.name!r}) uses release/force_limit_N but the scene has no [object]")
        if ph.force_limit_N is not None and not eff.contact:
            raise ParameterError(f"{where}: phase[{i}].force_limit_N needs effects.contact = true")
        phases.append(ph)
    if gr.table and ob is None:
        raise ParameterError(f"{where}: gripper.table = true needs an [object] to stand on it")
    if eff.thermal and th.tau_s is None:
        raise ParameterError(f"{where}: effects.thermal = true needs thermal.tau_s (thermal time constant, "
                             f"allowed range [0.0001, 10000.0] s)")
    if sc["control_dt_s"] < gr.timestep_s:
        raise ParameterError(f"{where}: scene.control_dt_s = {sc['control_dt_s']} s must be at least "
                             f"gripper.timestep_s = {gr.timestep_s} s")
    return SceneSpec(name=sc["name"], description=sc["description"], control_dt_s=sc["control_dt_s"], effects=eff,
                     phases=tuple(phases), gripper=gr, programming=pr, object=ob, thermal=th, replay=rp)


def load_scene(path) -> SceneSpec:
    p = Path(path)
    d = read_toml(p, "scene file")
    spec = parse_scene(d, where=f"scene file {p.name}")
    object.__setattr__(spec, "path", str(p))
    return spec
