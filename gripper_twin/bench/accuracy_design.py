"""What ``bench accuracy`` measures: one FE configuration (:class:`Config`) and the sweeps over them (:class:`Design`).

The case is the paper's Fig. 3 program at h_N = 0.1, H0 = 0.1 (see :mod:`gripper_twin.bench.accuracy`); the
measured quantity is the tip deflection after the stages :data:`STAGES`. The target errors of the presets are
those of :data:`gripper_twin.fe.presets.ACCURACY_PRESETS` (one source).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

from ..fe.presets import ACCURACY_PRESETS

STAGES = ("cooled", "field_off")
#: preset name -> relative tip-deflection error it must stay below (0.2 % would be below the reference's own
#: mesh uncertainty, 0.3 %, and not verifiable)
PRESET_TARGETS = {name: p.target_error for name, p in ACCURACY_PRESETS.items()}

@dataclass(frozen=True)
class Config:
    """One FE configuration of the paper's program: element order, mesh, load steps, linear solver, integrator."""

    order: int = 2
    mesh: object = "default"            # level name or (nx, nN, nM)
    steps: int = 10
    field_steps: int | None = None      # None: same as steps
    linear_solver: str = "superlu"
    integrator: str = "exp-trapezoid"

    @property
    def key(self) -> str:
        """Its label in the tables, e.g. ``P2/medium/n10+f2/superlu``."""
        m = self.mesh if isinstance(self.mesh, str) else "x".join(str(v) for v in self.mesh)
        k = f"P{self.order}/{m}/n{self.steps}"
        if self.field_steps is not None and self.field_steps != self.steps:
            k += f"+f{self.field_steps}"
        k += f"/{self.linear_solver}"
        if self.integrator != "exp-trapezoid":
            k += f"/{self.integrator}"
        return k

    def kwargs(self) -> dict:
        """Keyword arguments of :func:`._runner.fe_run` (picklable: the mesh as a list)."""
        d = asdict(self)
        d["mesh"] = list(self.mesh) if isinstance(self.mesh, tuple) else self.mesh
        return d


@dataclass
class Design:
    """The sweeps around a default point (see :mod:`gripper_twin.bench.accuracy`), their timeout per run."""

    mode: str
    default: Config
    steps: list[int]
    p2_levels: list
    p1_levels: list
    alt_solver_levels: list
    field_steps: list[int] = field(default_factory=list)
    field_steps_levels: list = field(default_factory=list)   # further P2 levels that get the field_steps variants
    integrators: list[str] = field(default_factory=list)
    shipped_presets: bool = True
    ref_factor: int = 2
    timeout_s: float = 1800.0

    def describe(self) -> list[str]:
        """One line per sweep, for the report."""
        d = self.default
        lines = [f"default point: {d.key}",
                 f"steps sweep (P{d.order}, mesh {d.mesh}): steps per stage = {self.steps}",
                 f"P2 mesh sweep (n{d.steps}): {', '.join(mesh_name(m) for m in self.p2_levels)}",
                 f"P1 mesh sweep (n{d.steps}): {', '.join(mesh_name(m) for m in self.p1_levels)}"]
        if self.alt_solver_levels:
            lines.append(f"other linear solver on the P2 levels: {', '.join(mesh_name(m) for m in self.alt_solver_levels)}")
        if self.field_steps:
            lines.append(f"field ramps with {self.field_steps} steps at the default point"
                         + (f" (and {self.field_steps[-1]} on {', '.join(mesh_name(m) for m in self.field_steps_levels)})"
                            if self.field_steps_levels else "") + ": path independent, so only the cost changes")
        if self.integrators:
            lines.append(f"integrator variants at the default point: {self.integrators}")
        if self.shipped_presets:
            lines.append("the shipped gripper_twin.fe.presets configurations, measured as they are")
        lines.append(f"reference: finest converging P2 level at n{d.steps} and n{self.ref_factor * d.steps}, "
                     "Richardson in the number of steps (order observed on the default mesh)")
        return lines


def mesh_name(m) -> str:
    """A mesh level name, or "nx,nN,nM"."""
    return m if isinstance(m, str) else ",".join(str(v) for v in m)


def make_design(quick: bool, primary_solver: str = "superlu", have_pardiso: bool = False) -> Design:
    """The full design, or the quick one for the tests (coarse levels, < 2 min on 2 cores)."""
    alt = None
    if have_pardiso:
        alt = "pardiso" if primary_solver == "superlu" else "superlu"
    if quick:
        # the observed step order needs n >= ~8 (below, the error is pre-asymptotic: p ~ 0.6 from 2, 4, 8)
        return Design("quick", Config(2, "coarse", 8, linear_solver=primary_solver), steps=[4, 8, 16],
                      p2_levels=["coarse", "draft", "default"], p1_levels=["default", "medium"],
                      alt_solver_levels=["coarse"] if alt else [], field_steps=[], integrators=[],
                      shipped_presets=False, timeout_s=300.0)
    return Design("full", Config(2, "default", 10, linear_solver=primary_solver), steps=[2, 5, 10, 20, 40],
                  p2_levels=["coarse", "draft", "default", "medium", "fine", "xfine", "xxfine"],
                  p1_levels=["default", "medium", "fine", "xfine", "xxfine"],
                  alt_solver_levels=["coarse", "draft", "default", "medium", "fine"] if alt else [],
                  field_steps=[1, 2], field_steps_levels=["medium", "fine"], integrators=["exp-euler"],
                  shipped_presets=True)



def mesh_cells(mesh) -> list:
    """(nx, nN, nM) of a mesh level name or an explicit triple."""
    from ..fe.mesh import MESH_LEVELS

    return list(MESH_LEVELS[mesh]) if isinstance(mesh, str) else list(mesh)
