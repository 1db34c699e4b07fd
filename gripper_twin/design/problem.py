"""A design question in SI units: target, unknown(s), constraints, finger dimensions and FE settings.

:class:`DesignProblem` validates itself on construction and converts to the dimensionless quantities the FE
solver and the surrogate use (lengths in h, fields in sqrt(G_MAE/μ0), forces per width in G_MAE·h). Nothing
dimensionless crosses the public boundary except the NiTi thickness fraction h_N = h_N/h (given and reported
next to its value in mm).

Targets (``target``):

* ``"residual"``: tip deflection u_y after the programming protocol (paper Fig. 3: field on at 313 K, cool to
  293 K, field off), the 'field_off' stage; mm.
* ``"in_field"``: tip deflection in the programming field after cooling, the 'cooled' stage (Fig. 7's blue
  curve); mm.
* ``"stroke"``: working stroke of the programmed finger at the operating field H_op,
  tip(H_op) − tip(0) (paper §4, "the difference in free-end movement before and after magnetic field
  removal"); mm.
* ``"force"``: blocked grip force at the operating field H_op on the end face (paper §4,
  :func:`gripper_twin.fe.grip.grip_force`), for the finger's width; N.

Unknowns (``unknown``): ``"field"`` (programming field), ``"hN"`` (NiTi thickness fraction) or ``"both"``.
``value=None`` (or ``"max"``) asks for the design that maximises the target (Fig. 7).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

from ..errors import ParameterError, check_range
from ..fe.params import Geometry, MAEParams, Model, NiTiParams, SolverSettings
from ..fe.presets import accuracy_preset
from ..units import Scales

TARGETS = ("residual", "in_field", "stroke", "force")
UNKNOWNS = ("field", "hN", "both")
TARGET_UNITS = {"residual": "mm", "in_field": "mm", "stroke": "mm", "force": "N"}
TARGET_LABELS = {
    "residual": "residual tip deflection (field off)",
    "in_field": "tip deflection in the programming field (cooled)",
    "stroke": "working stroke tip(H_op) − tip(0)",
    "force": "blocked grip force",
}
_ALIASES = {"in-field": "in_field", "infield": "in_field", "bend": "residual", "grip": "force", "h_N": "hN",
            "hn": "hN", "thickness": "hN"}


def normalise_target(name: str) -> str:
    t = _ALIASES.get(name, name)
    if t not in TARGETS:
        raise ParameterError(f"target = {name!r}; allowed: {', '.join(TARGETS)} (or 'in-field')")
    return t


def normalise_unknown(name: str) -> str:
    u = _ALIASES.get(name, name)
    if u not in UNKNOWNS:
        raise ParameterError(f"unknown = {name!r}; allowed: {', '.join(UNKNOWNS)}")
    return u


@dataclass(frozen=True)
class DesignProblem:
    """One design query. SI in: mm, kA/m, MPa, N; ``h_N`` and ``hN_bounds`` are fractions of the thickness.

    target, value, unit : what to reach (``value`` in mm or N; ``None``/``"max"``: maximise it).
    unknown             : ``"field"``, ``"hN"`` or ``"both"``.
    max_field_kA_m      : largest field available, for programming and operation.
    max_phase_strain    : upper limit on the NiTi axial phase strain e_ph,xx (fraction, 0.016 = 1.6 %): the
                          pointwise maximum over the NiTi quadrature points and the whole load history
                          (mesh dependent near the clamped corner, see the README).
    max_stress_MPa      : upper limit on the NiTi von Mises stress intensity (MPa) over the load history.
    length_mm, thickness_mm, width_mm : finger length l, total thickness h and out-of-plane width.
    dimension           : 2 (plane strain: the FE per unit width, a force is "per width × width_mm") or 3 (every
                          FE run is the finite-width 3-D finger of width ``width_mm``, :func:`gripper_twin.fe.
                          make_finger`; its force has no assumed width).
    G_MAE_MPa           : MAE shear modulus (sets the SI scales; paper: 1 MPa).
    h_N                 : NiTi fraction when it is not the unknown (paper: 0.1).
    H_program_kA_m      : programming field when it is not the unknown (default: ``max_field_kA_m``).
    H_op_kA_m           : operating field of the stroke and force targets (default: the programming field,
                          as in the paper's §4: 90 kA/m for programming and gripping).
    hN_bounds           : search interval of h_N (fractions).
    field_min_kA_m      : lower end of the programming-field search interval.
    accuracy, mesh, order, steps, field_steps : FE settings (default: the 'default' accuracy preset).
    niti, mae           : material parameters (default: the paper's).
    use_surrogate       : "auto" (when the shipped surrogate covers the question), True (require it) or False.
    rtol                : relative tolerance on the target that the FE verification must meet.
    n_scan              : points of the coarse scan (default 4 for the field, 9 for h_N; both: 4 × 7 grid).
    xatol_hN            : h_N tolerance of the maximisation (the paper sweep's: 1e-3).
    """

    target: str = "residual"
    value: float | None = None
    unknown: str = "field"
    unit: str | None = None
    max_field_kA_m: float = 150.0
    max_phase_strain: float | None = None
    max_stress_MPa: float | None = None
    length_mm: float = 50.0
    thickness_mm: float = 5.0
    width_mm: float = 10.0
    G_MAE_MPa: float = 1.0
    h_N: float = 0.1
    H_program_kA_m: float | None = None
    H_op_kA_m: float | None = None
    hN_bounds: tuple = (0.02, 0.4)
    field_min_kA_m: float = 0.0
    accuracy: str = "default"
    mesh: object = None
    order: int | None = None
    steps: int | None = None
    field_steps: int | None = None
    niti: NiTiParams = field(default_factory=NiTiParams)
    mae: MAEParams = field(default_factory=MAEParams)
    use_surrogate: object = "auto"
    rtol: float = 0.005
    n_scan: int | None = None
    xatol_hN: float = 1e-3
    dimension: int = 2

    def __post_init__(self):
        if self.dimension not in (2, 3) or isinstance(self.dimension, bool):
            raise ParameterError(f"dimension = {self.dimension!r}; allowed: 2 (plane strain), 3 (finite width)")
        object.__setattr__(self, "target", normalise_target(self.target))
        object.__setattr__(self, "unknown", normalise_unknown(self.unknown))
        v = self.value
        if isinstance(v, str):
            if v.strip().lower() not in ("max", "maximum", "maximise", "maximize"):
                raise ParameterError(f"value = {v!r}; give a number (mm or N) or 'max'")
            v = None
        if v is not None:
            v = check_range(f"value ({TARGET_LABELS[self.target]})", v, 0.0, 1e6, lo_open=True,
                            unit=TARGET_UNITS[self.target])
        object.__setattr__(self, "value", v)
        if self.unit is not None and self.unit != TARGET_UNITS[self.target]:
            raise ParameterError(f"unit = {self.unit!r} does not fit target {self.target!r}; allowed: "
                                 f"{TARGET_UNITS[self.target]!r}")
        check_range("max_field_kA_m", self.max_field_kA_m, 0.0, 5000.0, lo_open=True, unit="kA/m")
        check_range("field_min_kA_m", self.field_min_kA_m, 0.0, self.max_field_kA_m, hi_open=True, unit="kA/m")
        if self.max_phase_strain is not None:
            check_range("max_phase_strain", self.max_phase_strain, 0.0, 0.2, lo_open=True)
        if self.max_stress_MPa is not None:
            check_range("max_stress_MPa", self.max_stress_MPa, 0.0, 1e6, lo_open=True, unit="MPa")
        check_range("length_mm", self.length_mm, 0.0, 1e5, lo_open=True, unit="mm")
        check_range("thickness_mm", self.thickness_mm, 0.0, 1e4, lo_open=True, unit="mm")
        check_range("width_mm", self.width_mm, 0.0, 1e5, lo_open=True, unit="mm")
        check_range("G_MAE_MPa", self.G_MAE_MPa, 0.0, 1e6, lo_open=True, unit="MPa")
        ratio = self.length_mm / self.thickness_mm
        check_range("length_mm / thickness_mm", ratio, 0.5, 1000)
        if self.unknown == "field":
            if self.H_program_kA_m is not None:
                raise ParameterError("H_program_kA_m is the unknown (unknown='field'); leave it unset "
                                     "(the search runs over [field_min_kA_m, max_field_kA_m])")
            Geometry(length=ratio, h_N=self.h_N)  # validates h_N
        elif self.H_program_kA_m is not None:
            check_range("H_program_kA_m", self.H_program_kA_m, 0.0, self.max_field_kA_m, unit="kA/m")
        if self.H_op_kA_m is not None:
            check_range("H_op_kA_m", self.H_op_kA_m, -self.max_field_kA_m, self.max_field_kA_m, unit="kA/m")
            if self.H_op_kA_m == 0.0 and self.target in ("stroke", "force"):
                raise ParameterError(f"H_op_kA_m = 0: the {self.target} at zero operating field is zero")
        elif self.target in ("stroke", "force") and self.unknown != "field" and self.H_program_kA_m == 0.0:
            raise ParameterError("H_op_kA_m defaults to the programming field, which is 0 here; set H_op_kA_m")
        b = self.hN_bounds
        if isinstance(b, (str, bytes)) or not hasattr(b, "__len__") or len(b) != 2:
            raise ParameterError(f"hN_bounds must be a pair (lo, hi), got {b!r}")
        lo = check_range("hN_bounds[0]", b[0], 0.0, 1.0, lo_open=True, hi_open=True)
        hi = check_range("hN_bounds[1]", b[1], 0.0, 1.0, lo_open=True, hi_open=True)
        if not lo < hi:
            raise ParameterError(f"hN_bounds = {b!r}: the lower bound must be below the upper bound")
        object.__setattr__(self, "hN_bounds", (lo, hi))
        accuracy_preset(self.accuracy)  # validates
        if self.use_surrogate not in ("auto", True, False):
            raise ParameterError(f"use_surrogate = {self.use_surrogate!r}; allowed: 'auto', True, False")
        check_range("rtol", self.rtol, 0.0, 0.2, lo_open=True)
        check_range("xatol_hN", self.xatol_hN, 0.0, 0.05, lo_open=True)
        if self.n_scan is not None:
            check_range("n_scan", self.n_scan, 2, 200)
            if int(self.n_scan) != self.n_scan:
                raise ParameterError(f"n_scan = {self.n_scan!r} must be an integer in [2, 200]")
        for name in ("steps", "field_steps"):
            s = getattr(self, name)
            if s is not None and (isinstance(s, bool) or int(s) != s or not 1 <= s <= 10000):
                raise ParameterError(f"{name} = {s!r} is outside the allowed range [1, 10000]")
        self.model_for(self.hN_bounds[0] if self.unknown != "field" else self.h_N)  # validates FE settings

    # ------------------------------------------------------------------ derived, dimensionless
    @property
    def scales(self) -> Scales:
        return Scales(G_MAE_Pa=self.G_MAE_MPa * 1e6, h_m=self.thickness_mm * 1e-3)

    @property
    def length(self) -> float:
        """l / h."""
        return self.length_mm / self.thickness_mm

    @property
    def maximise(self) -> bool:
        return self.value is None

    @property
    def H_max(self) -> float:
        return self.scales.field_from_kA_m(self.max_field_kA_m)

    @property
    def H_min(self) -> float:
        return self.scales.field_from_kA_m(self.field_min_kA_m)

    @property
    def H_program_fixed(self) -> float:
        """Programming field (dimensionless) when it is not the unknown."""
        kA = self.max_field_kA_m if self.H_program_kA_m is None else self.H_program_kA_m
        return self.scales.field_from_kA_m(kA)

    def H_op(self, H_program: float) -> float:
        """Operating field (dimensionless) of the stroke and force targets for a programming field."""
        return H_program if self.H_op_kA_m is None else self.scales.field_from_kA_m(self.H_op_kA_m)

    @property
    def fe_steps(self) -> tuple[int, int]:
        p = accuracy_preset(self.accuracy)
        steps = p.steps if self.steps is None else int(self.steps)
        fsteps = (p.field_steps if self.steps is None else int(self.steps)) if self.field_steps is None \
            else int(self.field_steps)
        return steps, fsteps

    def model_for(self, h_N: float) -> Model:
        p = accuracy_preset(self.accuracy)
        mesh = p.mesh if self.mesh is None else self.mesh
        if isinstance(mesh, str) and "," in mesh:
            try:
                mesh = tuple(int(v) for v in mesh.split(","))
            except ValueError:
                raise ParameterError(f"mesh = {self.mesh!r}: expected a level name or nx,nN,nM integers") from None
        if isinstance(mesh, list):
            mesh = tuple(mesh)
        return Model(geometry=Geometry(length=self.length, h_N=float(h_N), width=self.width), niti=self.niti,
                     mae=self.mae, solver=SolverSettings(order=self.order or p.order, mesh=mesh,
                                                         dimension=self.dimension))

    @property
    def width(self) -> float | None:
        """Finger width / h of a 3-D problem (None in 2-D: plane strain, the width only converts forces)."""
        return self.width_mm / self.thickness_mm if self.dimension == 3 else None

    # ------------------------------------------------------------------ SI conversions of the target
    def to_si(self, v: float) -> float:
        """Dimensionless target value (h, or force per width in G·h) → mm or N."""
        if self.target == "force":
            return self.scales.force_to_N(v, self.width_mm * 1e-3)
        return self.scales.length_to_mm(v)

    @property
    def unit_si(self) -> str:
        return TARGET_UNITS[self.target]

    @property
    def constraints(self) -> dict:
        c = {}
        if self.max_phase_strain is not None:
            c["phase_strain"] = self.max_phase_strain
        if self.max_stress_MPa is not None:
            c["stress_MPa"] = self.max_stress_MPa
        return c

    def describe_constraints(self) -> str:
        parts = [f"field <= {self.max_field_kA_m:g} kA/m"]
        if self.max_phase_strain is not None:
            parts.append(f"e_ph,xx <= {100 * self.max_phase_strain:g} %")
        if self.max_stress_MPa is not None:
            parts.append(f"NiTi stress intensity <= {self.max_stress_MPa:g} MPa")
        if self.unknown in ("hN", "both"):
            parts.append(f"h_N in [{self.hN_bounds[0]:g}, {self.hN_bounds[1]:g}]")
        return ", ".join(parts)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["mesh"] = list(self.mesh) if isinstance(self.mesh, tuple) else self.mesh
        return d

    def with_(self, **kw) -> "DesignProblem":
        return replace(self, **kw)
