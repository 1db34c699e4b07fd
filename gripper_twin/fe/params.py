"""Plain parameter records of the FE model, in the paper's dimensionless units (h = 1, G_MAE = 1).

Every record validates itself on construction and names the offending parameter and its range.
Defaults are the paper's §3 values; the garbled line "c̄0 = c0, and Gε = 0.283·10⁻³" is read as
c̄0 = c0·G_MAE = 0.283·10⁻³ (see README, "Choices where the paper is ambiguous").
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

from ..errors import ParameterError, check_range


@dataclass(frozen=True)
class NiTiParams:
    """Titanium nickelide (SMA) layer, eq. (1)–(5). Moduli and c0 scaled by G_MAE; temperatures in K."""

    E_A: float = 8.4e4      # Young's modulus, austenite
    E_M: float = 2.8e4      # Young's modulus, martensite
    nu: float = 0.3         # Poisson's ratio (both phases)
    Ms: float = 313.0       # martensite start (K)
    Mf: float = 293.0       # martensite finish (K)
    As: float = 323.0       # austenite start (K)
    Af: float = 343.0       # austenite finish (K)
    kappa: float = 0.0      # eq. (2): K per unit (dimensionless) stress intensity
    beta: float = 1.17e-3   # eq. (3): volumetric phase strain coefficient
    a0: float = 0.718       # eq. (3)/(4)
    c0: float = 0.283e-3    # eq. (3): deviatoric coefficient, 1 / (unit dimensionless stress)

    def __post_init__(self):
        check_range("E_A", self.E_A, 0, None, lo_open=True)
        check_range("E_M", self.E_M, 0, None, lo_open=True)
        check_range("nu", self.nu, -1, 0.5, lo_open=True, hi_open=True)
        for n in ("Ms", "Mf", "As", "Af"):
            check_range(n, getattr(self, n), 0, None, lo_open=True, unit="K")
        if not self.Mf < self.Ms:
            raise ParameterError(f"Mf = {self.Mf} K must be below Ms = {self.Ms} K (allowed: 0 < Mf < Ms)")
        if not self.As < self.Af:
            raise ParameterError(f"As = {self.As} K must be below Af = {self.Af} K (allowed: 0 < As < Af)")
        # the heating branch of eq. (1) must lie above the cooling branch, or heating above Af does not give
        # austenite (Af < Ms) and phi chatters between the branches on heating (As < Mf)
        if not self.Ms <= self.Af:
            raise ParameterError(f"Af = {self.Af} K must not be below Ms = {self.Ms} K (allowed: Mf <= As, Ms <= Af)")
        if not self.Mf <= self.As:
            raise ParameterError(f"As = {self.As} K must not be below Mf = {self.Mf} K (allowed: Mf <= As, Ms <= Af)")
        check_range("kappa", self.kappa, 0, None)
        check_range("beta", self.beta, -0.1, 0.1)
        check_range("a0", self.a0, 0, 10, lo_open=True)
        check_range("c0", self.c0, 0, 1.0)


@dataclass(frozen=True)
class MAEParams:
    """Magnetoactive elastomer layer, eq. (6)–(8). G = 1 by the choice of units.

    law: "svk" (the paper's Hooke law on the Green–Lagrange strain) or "neohooke" (same small-strain moduli).
    magnetization: "linear" (the paper's R = g + ½(∇uᵀ − ∇u)), "zhao" (Zhao et al. 2019's ideal hard-magnetic
    energy −B·(F M_r), a dead first Piola stress) or "polar" (M_r rotated by the polar rotation of F; 2-D:
    forms.polar_magnet, 3-D: fe.polar3d).
    """

    lam: float = 100.0       # Lamé parameter / G_MAE
    G: float = 1.0           # shear modulus / G_MAE (1 by definition of the units)
    Mr: float = 0.275        # remanent magnetization, dimensionless
    law: str = "svk"
    magnetization: str = "linear"
    Mr_angle: float = 0.0    # direction of M_r from the finger axis (+x) toward +y, radians

    def __post_init__(self):
        check_range("lam_MAE", self.lam, -2.0 / 3.0 * self.G, 1e7, lo_open=True)
        check_range("G_MAE", self.G, 0, None, lo_open=True)
        check_range("Mr", self.Mr, -10, 10)
        if self.law not in ("svk", "neohooke"):
            raise ParameterError(f"MAE law = {self.law!r}; allowed: 'svk', 'neohooke'")
        if self.magnetization not in ("linear", "zhao", "polar"):
            raise ParameterError(f"magnetization = {self.magnetization!r}; allowed: 'linear', 'zhao', 'polar'")
        check_range("Mr_angle", self.Mr_angle, -6.3, 6.3, unit="rad")


@dataclass(frozen=True)
class Geometry:
    """Bi-layer cantilever: length and NiTi thickness in units of the total thickness h (= 1)."""

    length: float = 10.0    # l / h
    h_N: float = 0.1        # NiTi thickness / h, 0 <= h_N < 1 (0: pure MAE)
    width: float | None = None  # finger width / h; None: plane strain (infinitely wide)

    def __post_init__(self):
        check_range("length", self.length, 0.5, 1000)
        check_range("h_N", self.h_N, 0.0, 1.0, hi_open=True)
        if self.width is not None:
            check_range("width", self.width, 0.0, 1000.0, lo_open=True)

    @property
    def thickness(self) -> float:
        return 1.0


#: SolverSettings.formulation: the MAE's volumetric treatment in 3-D (README "The 3-D finger"); "auto" is the
#: measured faster one per MAE law (gripper_twin.fe.mixed3d.AUTO_MIXED_LAWS), "displacement" in 2-D
FORMULATIONS = ("auto", "displacement", "mixed")


@dataclass(frozen=True)
class SolverSettings:
    """Discretisation and Newton settings.

    order: 1 or 2 (P1/P2 triangles; 3-D: 2 only); mesh: a level name of :data:`gripper_twin.fe.mesh.MESH_LEVELS`
    or an explicit (nx, nN, nM) tuple (3-D: :data:`gripper_twin.fe.mesh3d.MESH_LEVELS_3D` or (nx, nN, nM, nz)); integrator: "exp-trapezoid" (2nd order) or "exp-euler" (1st order)
    for eq. (3); linear_solver: "auto", "superlu", "pardiso". formulation: the 3-D MAE's "mixed" (u, p) form
    (element-condensed discontinuous pressure, :mod:`gripper_twin.fe.mixed3d`), "displacement", or "auto" (by law).
    """

    order: int = 2
    mesh: object = "medium"      # the 'default' accuracy preset (bench accuracy: < 1 % tip error)
    pattern: str = "diag"       # "diag" (2 triangles per cell) or "x" (4, mirror-symmetric)
    integrator: str = "exp-trapezoid"
    linear_solver: str = "auto"
    max_newton: int = 25
    rtol: float = 1e-9          # residual tolerance relative to the step's reference force
    utol: float = 1e-9          # increment tolerance, in h, relative to (1 + max|u|)
    max_cuts: int = 12          # step halvings before giving up
    max_growth: int = 2         # after a cut, sub-steps grow back by this factor on success
    extrapolate: bool = True    # with predictor = "extrapolate": extrapolate the previous increment
    predictor: str = "tangent"  # "tangent" (Euler–Newton, converged tangent), "extrapolate", "none" (fe/predictor.py)
    update: str = "rotation"    # "rotation": increments completed by their finite rotation (fe/rotation_update.py, 2-D); "linear"
    threads: int | None = 1     # BLAS/MKL threads while the solver runs (None: as configured; see linsolve)
    dimension: int = 2          # 2: plane strain; 3: finite-width finger (needs Geometry.width)
    formulation: str = "auto"   # 3-D MAE: "mixed" (u, p) (fe/mixed3d.py), "displacement", "auto" (by law)

    def __post_init__(self):
        if self.dimension not in (2, 3):
            raise ParameterError(f"dimension = {self.dimension!r}; allowed: 2, 3")
        if self.formulation not in FORMULATIONS:
            raise ParameterError(f"formulation = {self.formulation!r}; allowed: {', '.join(map(repr, FORMULATIONS))}")
        if self.formulation == "mixed" and self.dimension != 3:
            raise ParameterError("formulation = 'mixed' is implemented for the 3-D finger only (dimension = 3); "
                                 "allowed with dimension = 2: 'displacement'")
        if self.order not in (1, 2):
            raise ParameterError(f"order = {self.order!r}; allowed: 1, 2")
        if self.pattern not in ("diag", "x"):
            raise ParameterError(f"pattern = {self.pattern!r}; allowed: 'diag', 'x'")
        if self.integrator not in ("exp-trapezoid", "exp-euler"):
            raise ParameterError(f"integrator = {self.integrator!r}; allowed: 'exp-trapezoid', 'exp-euler'")
        if self.predictor not in ("tangent", "extrapolate", "none"):
            raise ParameterError(f"predictor = {self.predictor!r}; allowed: 'tangent', 'extrapolate', 'none'")
        if self.update not in ("rotation", "linear"):
            raise ParameterError(f"update = {self.update!r}; allowed: 'rotation', 'linear'")
        if self.linear_solver not in ("auto", "superlu", "pardiso"):
            raise ParameterError(f"linear_solver = {self.linear_solver!r}; allowed: 'auto', 'superlu', 'pardiso'")
        for name, lo, hi in (("max_newton", 2, 1000), ("max_cuts", 0, 40)):
            v = getattr(self, name)
            check_range(name, v, lo, hi)
            if isinstance(v, bool) or int(v) != v:
                raise ParameterError(f"{name} = {v!r} must be an integer in the allowed range [{lo}, {hi}]")
        if self.threads is not None:
            check_range("threads", self.threads, 1, 1024)
            if isinstance(self.threads, bool) or int(self.threads) != self.threads:
                raise ParameterError(f"threads = {self.threads!r} must be an integer in the allowed range [1, 1024] or None")
        check_range("max_growth", self.max_growth, 1, 64)  # 0 would stall the step size (endless loop)
        check_range("rtol", self.rtol, 0, 1e-2, lo_open=True)
        check_range("utol", self.utol, 0, 1e-2, lo_open=True)
        # late imports: the mesh modules import this one; an unknown level or a bad tuple fails here, not at the run
        if self.dimension == 3:
            from .mesh3d import MeshSpec3D

            MeshSpec3D.from_level(self.mesh)
        else:
            from .mesh import MeshSpec

            MeshSpec.from_level(self.mesh)


@dataclass(frozen=True)
class Model:
    """Everything that defines one cantilever: geometry, both materials and solver settings."""

    geometry: Geometry = field(default_factory=Geometry)
    niti: NiTiParams = field(default_factory=NiTiParams)
    mae: MAEParams = field(default_factory=MAEParams)
    solver: SolverSettings = field(default_factory=SolverSettings)

    def to_dict(self) -> dict:
        return asdict(self)
