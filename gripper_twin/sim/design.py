"""The MuJoCo gripper's design in SI units (m, kg, N, s): two bi-layer fingers, an object, a table.

Where the numbers come from (see also ``models/gripper_paper/README.md``):

* Finger length 50 mm and thickness h = 5 mm: the paper's l = 10 h with h = 0.5 cm (§4, "l_c = h = 0.5 cm").
* Width 10 mm: the paper does not state it (plane strain); 10 mm is the project's default elsewhere too
  (``gripper-twin grip-force --width-mm``). Forces scale linearly with it.
* h_N = 0.1: NiTi thickness fraction of Figs. 3–5 and §4.
* NiTi density 6450 kg/m³ (handbook value for equiatomic NiTi).
* MAE density ≈ 3000 kg/m³: an *estimate*. The paper's §4 gives 30 % (by volume) NdFeB particles for
  M_r ≈ 245 kA/m. With NdFeB at ≈ 7500 kg/m³ and a silicone matrix at ≈ 1070 kg/m³:
  0.3·7500 + 0.7·1070 ≈ 3000 kg/m³.
* G_MAE = 1 MPa (§4), which fixes the SI scale of the dimensionless FE/surrogate results.
* Friction, contact softness and the object are not from the paper: they are the scene's choices.

Geometry of the scene (world frame, z up): the base (clamp) is at height ``base_height_m``; both fingers
hang down (−z). Finger A is at x < 0 with its MAE (inner) layer facing +x, finger B is its mirror image at
x > 0 with its MAE layer facing −x. ``gap_m`` is the distance between the two inner (MAE) faces at the clamp.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields, replace

from ..errors import ParameterError, check_range

SHAPES = ("box", "sphere", "cylinder")
STIFFNESS_MODES = ("calibrated", "field-response", "tip-rotation")


@dataclass(frozen=True)
class FingerSpec:
    """One bi-layer finger (SI). NiTi is the outer layer (thickness h_N·h), MAE the inner one."""

    length_m: float = 0.050
    thickness_m: float = 0.005
    width_m: float = 0.010
    h_N: float = 0.1
    density_niti: float = 6450.0     # kg/m³, equiatomic NiTi
    density_mae: float = 3000.0      # kg/m³, estimate: 30 vol% NdFeB (7500) in silicone (1070)
    G_MAE_Pa: float = 1.0e6          # MAE shear modulus, paper §4

    def __post_init__(self):
        check_range("finger length_m", self.length_m, 1e-4, 10.0, unit="m")
        check_range("finger thickness_m", self.thickness_m, 1e-5, 1.0, unit="m")
        check_range("finger width_m", self.width_m, 1e-5, 1.0, unit="m")
        check_range("finger h_N", self.h_N, 0.0, 1.0, hi_open=True)
        check_range("density_niti", self.density_niti, 1.0, 1e5, unit="kg/m^3")
        check_range("density_mae", self.density_mae, 1.0, 1e5, unit="kg/m^3")
        check_range("G_MAE_Pa", self.G_MAE_Pa, 1.0, 1e12, unit="Pa")
        if self.length_m < 2 * self.thickness_m:
            raise ParameterError(f"finger length_m = {self.length_m} must be at least twice thickness_m = {self.thickness_m}")

    @property
    def slenderness(self) -> float:
        """l / h: must equal the surrogate's (dimensionless) finger length."""
        return self.length_m / self.thickness_m

    @property
    def mass_kg(self) -> float:
        h = self.thickness_m
        return self.length_m * self.width_m * h * (self.h_N * self.density_niti + (1 - self.h_N) * self.density_mae)


@dataclass(frozen=True)
class ObjectSpec:
    """The gripped object. ``size_m``: box (x, y, z) full edge lengths; sphere (diameter,); cylinder
    (diameter, length) with its axis along y (the fingers' width direction). ``friction``: sliding friction
    coefficient of the finger–object contact (the object's geom has priority, so its value is used).
    ``position_m``: centre in the world frame; None = between the fingertips (see :func:`resolve`)."""

    shape: str = "box"
    size_m: tuple = (0.020, 0.020, 0.020)
    mass_kg: float = 0.010
    friction: float = 0.8
    position_m: tuple | None = None

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise ParameterError(f"object shape = {self.shape!r}; allowed: {', '.join(SHAPES)}")
        size = tuple(float(v) for v in (self.size_m if hasattr(self.size_m, "__len__") else (self.size_m,)))
        need = {"box": 3, "sphere": 1, "cylinder": 2}[self.shape]
        if len(size) != need:
            raise ParameterError(f"object size_m for a {self.shape} needs {need} value(s), got {list(size)}")
        for i, v in enumerate(size):
            check_range(f"object size_m[{i}]", v, 1e-4, 1.0, unit="m")
        object.__setattr__(self, "size_m", size)
        check_range("object mass_kg", self.mass_kg, 1e-7, 100.0, unit="kg")
        check_range("object friction", self.friction, 0.0, 10.0)
        if self.position_m is not None:
            p = tuple(float(v) for v in self.position_m)
            if len(p) != 3:
                raise ParameterError(f"object position_m must be (x, y, z), got {self.position_m!r}")
            object.__setattr__(self, "position_m", p)

    @property
    def half_width_x(self) -> float:
        """Half extent along x (the closing direction)."""
        return 0.5 * self.size_m[0]

    @property
    def half_height_z(self) -> float:
        return 0.5 * (self.size_m[2] if self.shape == "box" else self.size_m[0])


@dataclass(frozen=True)
class GripperDesign:
    """Everything that defines a generated scene.

    segments      hinge-chain segments per finger (N = 8, chosen by measurement, ``gripper-twin sim bench --sweep``:
                  free-tip error 1.8 / 0.96 / 0.67 / 0.53 / 0.36 % of L for N = 4 / 6 / 8 / 10 / 16, speed falling
                  with N; with the default stiffness rule C_yy and C_θθ equal the FE's for any N and the blocked
                  force is within 5.5 % of the FE for N = 6 / 8 / 12, ``gripper-twin sim validate --segments N``)
    gap_m         inner-face distance at the clamp; None = chosen so that, programmed and without field, each
                  fingertip clears the object by ``clearance_m``
    H_program, retention   the programmed state (dimensionless, surrogate inputs)
    stiffness     "calibrated" (default: the springs carry the field's load at the programmed pose as an end
                  force plus an end moment, whose two factors are set per field so that the chain's C_yy and C_θθ
                  equal the FE's), "field-response" (the profile implied by the FE's response to the field; the
                  default before, C_yy −5.8 % at 178 kA/m; also the fallback of "calibrated") or "tip-rotation"
                  (uniform k = N / C_θθ); see :mod:`gripper_twin.sim.coupling`
    damping_ratio of the first bending mode (stiffness-proportional joint damping)
    timestep      physics step (s)
    integrator    "discrete" (default): MuJoCo 4's integrator that solves the constraints in the metric
                  M + hD + h²K, so the stiff, heavily damped hinge springs are implicit *and* consistent with the
                  contact/friction/weld forces. Under "implicitfast" the constraint forces are computed with M alone
                  and then re-integrated with M + hD: for these light segments (hD/M ≈ 10³ at h = 1 ms) friction
                  then fails to stick (a pinched object slides out at 0.06 m/s under a friction demand of 6 %).
    """

    finger: FingerSpec = field(default_factory=FingerSpec)
    segments: int = 8
    gap_m: float | None = None
    clearance_m: float = 0.5e-3
    H_program: float = 0.1
    retention: float = 1.0
    object: ObjectSpec | None = field(default_factory=ObjectSpec)
    table: bool = False
    gravity: bool = True
    timestep: float = 1.0e-3
    integrator: str = "discrete"
    stiffness: str = "calibrated"
    damping_ratio: float = 1.0
    base_height_m: float = 0.15
    contact_solref: tuple = (0.0, 1.0)          # (timeconst, dampratio); timeconst 0 = one timestep, two for a cylinder (contact_timeconst)
    contact_solimp: tuple = (0.99, 0.9999, 0.0005, 0.5, 2.0)
    fingers: str = "AB"                          # "A", "B" or "AB"
    surrogate: str | None = None                 # table path; None = the shipped paper finger

    def __post_init__(self):
        if isinstance(self.finger, dict):
            object.__setattr__(self, "finger", FingerSpec(**self.finger))
        if isinstance(self.object, dict):
            object.__setattr__(self, "object", ObjectSpec(**self.object))
        if int(self.segments) != self.segments or not 2 <= self.segments <= 200:
            raise ParameterError(f"segments = {self.segments!r} is outside the allowed range [2, 200]")
        if self.gap_m is not None:
            check_range("gap_m", self.gap_m, 0.0, 10.0, unit="m")
        check_range("clearance_m", self.clearance_m, 0.0, 1.0, unit="m")
        check_range("H_program", self.H_program, 0.0, 10.0)
        check_range("retention", self.retention, 0.0, 1.0)
        check_range("timestep", self.timestep, 1e-6, 0.05, unit="s")
        if self.integrator not in ("discrete", "implicitfast", "implicit", "Euler", "RK4"):
            raise ParameterError(f"integrator = {self.integrator!r}; allowed: discrete, implicitfast, implicit, Euler, RK4")
        if self.stiffness not in STIFFNESS_MODES:
            raise ParameterError(f"stiffness = {self.stiffness!r}; allowed: {', '.join(STIFFNESS_MODES)}")
        check_range("damping_ratio", self.damping_ratio, 0.0, 100.0)
        check_range("base_height_m", self.base_height_m, 0.0, 100.0, unit="m")
        if self.fingers not in ("A", "B", "AB"):
            raise ParameterError(f"fingers = {self.fingers!r}; allowed: 'A', 'B', 'AB'")
        object.__setattr__(self, "contact_solref", tuple(float(v) for v in self.contact_solref))
        object.__setattr__(self, "contact_solimp", tuple(float(v) for v in self.contact_solimp))
        if len(self.contact_solref) != 2 or len(self.contact_solimp) != 5:
            raise ParameterError("contact_solref needs 2 values and contact_solimp 5 (MuJoCo's solref/solimp)")
        check_range("contact_solref[0] (time constant; 0 = one timestep)", self.contact_solref[0], 0.0, 10.0, unit="s")
        check_range("contact_solref[1] (damping ratio)", self.contact_solref[1], 1e-3, 100.0)

    # ------------------------------------------------------------------ (de)serialisation
    def to_dict(self) -> dict:
        return asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_dict(cls, d: dict) -> "GripperDesign":
        d = dict(d)
        allowed = {f.name for f in fields(cls)}
        bad = set(d) - allowed
        if bad:
            raise ParameterError(f"unknown gripper design keys {sorted(bad)}; allowed: {sorted(allowed)}")
        if isinstance(d.get("finger"), dict):
            fa = {f.name for f in fields(FingerSpec)}
            bad = set(d["finger"]) - fa
            if bad:
                raise ParameterError(f"unknown finger keys {sorted(bad)}; allowed: {sorted(fa)}")
            d["finger"] = FingerSpec(**d["finger"])
        if isinstance(d.get("object"), dict):
            oa = {f.name for f in fields(ObjectSpec)}
            bad = set(d["object"]) - oa
            if bad:
                raise ParameterError(f"unknown object keys {sorted(bad)}; allowed: {sorted(oa)}")
            d["object"] = ObjectSpec(**d["object"])
        return cls(**d)

    def replace(self, **kw) -> "GripperDesign":
        return replace(self, **kw)

    @property
    def contact_timeconst(self) -> float:
        """The object contact's time constant (s): ``contact_solref[0]``, at least one timestep; 0 (default):
        one timestep for a box or a sphere, two for a cylinder.

        MuJoCo clamps a positive solref time constant at 2·timestep ("refsafe"); at 2 ms a 0.5 g sphere flung
        back into a finger by its placement weld went 3.4 mm deep (2.6 mm of it in the one step before the
        contact is found, the rest while the 2 ms reference response stopped it). The contact is therefore
        written in MuJoCo's direct form (:attr:`contact_solref_mujoco`), which is not clamped; one timestep
        keeps the tested boxes and spheres within 1.7–2.3 mm (tests/test_sim_stability.py). A cylinder keeps
        two: MuJoCo's convex collider gives it one contact point per finger geom, and at one step (or 1.25)
        that point chatters and a 20 mm cylinder slides 10 mm (3.3 mm) out of the grasp (measured with
        tests/test_sim_grasp.py's cylinder; 0.01 mm at two steps)."""
        tc = self.contact_solref[0]
        if tc <= 0:
            steps = 2.0 if self.object is not None and self.object.shape == "cylinder" else 1.0
            return steps * self.timestep
        return max(tc, self.timestep)

    @property
    def contact_solref_mujoco(self) -> tuple:
        """MuJoCo's direct solref (−stiffness, −damping) = (−1/(τ·ζ)², −2/τ) for τ = :attr:`contact_timeconst`,
        ζ = ``contact_solref[1]``: the same reference acceleration as the standard (τ, ζ) form (MuJoCo's
        mj_makeImpedance: K = 1/(d_max² τ² ζ²), B = 2/(d_max τ) for (τ, ζ); K = −solref[0]/d_max²,
        B = −solref[1]/d_max for the direct form), without the clamp at 2·timestep."""
        tc, dr = self.contact_timeconst, self.contact_solref[1]
        return (-1.0 / (tc * dr) ** 2, -2.0 / tc)


def load_design(path) -> GripperDesign:
    """A design from a JSON file (keys as in :class:`GripperDesign`; nested ``finger`` and ``object``)."""
    from pathlib import Path

    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"design file {str(p)!r} does not exist")
    try:
        d = json.loads(p.read_text())
    except json.JSONDecodeError as e:
        raise ParameterError(f"design file {str(p)!r} is not valid JSON: {e}") from None
    return GripperDesign.from_dict(d)


def neutral_axis(fe_design) -> float:
    """Height (in h, from the NiTi outer face) of the bending neutral axis of the bi-layer in martensite.

    Modulus-weighted centroid with plane-strain moduli: NiTi E_M/(1 − ν²), MAE 4G(λ + G)/(λ + 2G). The
    hinge axes of the MuJoCo chain lie on it, because the FE shows this line keeps its length to ~0.2 %
    while the mid-thickness line shortens by 3–5 % as the finger bends toward the MAE side.
    """
    n, m, hN = fe_design.niti, fe_design.mae, fe_design.h_N
    EN = n.E_M / (1 - n.nu ** 2)
    EM = 4 * m.G * (m.lam + m.G) / (m.lam + 2 * m.G)
    num = EN * hN * hN / 2 + EM * (1 - hN) * (1 + hN) / 2
    den = EN * hN + EM * (1 - hN)
    return num / den


def check_against_table(design: GripperDesign, table) -> None:
    """The SI finger must be the surrogate's finger: same l/h and h_N, and for a 3-D table the same width."""
    fd = table.spec.design
    if not math.isclose(design.finger.slenderness, fd.length, rel_tol=1e-6):
        raise ParameterError(f"finger length/thickness = {design.finger.slenderness:g} but the surrogate table was built "
                             f"for l/h = {fd.length:g}; change length_m/thickness_m or use a matching table")
    if not math.isclose(design.finger.h_N, fd.h_N, rel_tol=1e-6, abs_tol=1e-9):
        raise ParameterError(f"finger h_N = {design.finger.h_N:g} but the surrogate table was built for h_N = {fd.h_N:g}")
    fd.width_factor(design.finger.width_m, design.finger.thickness_m, "MuJoCo finger width_m")   # a 3-D table: same width
