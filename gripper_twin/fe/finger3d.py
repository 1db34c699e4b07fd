"""The finite-width bi-layer finger in 3-D: the same model, program interface and Newton loop as the 2-D
:class:`~.solver.Cantilever` (a subclass: it replaces the discretisation and inherits ``solve_step`` and ``run``).

Coordinates in h: clamp at x = 0, NiTi 0 <= y <= h_N, MAE above, width along z. By default a half model
0 <= z <= w/2 with the symmetry condition u_z = 0 on the mid-width plane z = 0; ``half=False`` meshes the full
width. ``side_uz=True`` also imposes u_z = 0 on the side face(s): the plane-strain limit of the 2-D model.
The tip is the centre of the end face (x = l, y = h/2, z = 0). Loads and reactions are per unit width, as in
2-D: a tip force f is a uniform traction f/h on the end face, a reaction is the clamp's total force / width.
"""
from __future__ import annotations

import math
import time

import numpy as np
from skfem import CellBasis, ElementHex2, ElementHexS2, ElementTetP2, FacetBasis, LinearForm

from ..errors import ParameterError
from . import forms, forms3d, mixed3d, niti, polar3d
from .assembly import make_group
from .kinematics import from6, principal_stretch_min3, to6
from .corotation import NodalRotations
from .krylov import LaggedKrylovSolver
from .linsolve import LinearSolveError
from .linsolve3d import make_solver3d
from .mesh import niti_elements
from .mesh3d import make_mesh3d
from .params import Model
from .program import LoadState
from .results import NodalFields
from .scatter3d import GatherScatter
from .solver import Cantilever, SolverState

#: quadrature order per element: 3×3×3 Gauss for the 27- and 20-node hexahedra, 2×2×2 for the reduced-integration
#: 20-node one ("hex20r", Abaqus' C3D20R), 4 points for the P2 tetrahedron
INTORDER = {"hex2": 5, "hex20": 5, "hex20r": 3, "tet2": 2}
ELEMENT_CLASSES = {"hex2": ElementHex2, "hex20": ElementHexS2, "hex20r": ElementHexS2, "tet2": ElementTetP2}


#: weight of a NiTi element against an MAE one in the nodal rotations of the co-rotated preconditioner
NITI_ROTATION_WEIGHT = 1e3

#: Newton's linear solves of the 3-D finger (Finger3D(linear=...))
LINEAR_MODES = ("auto", "direct", "krylov")
#: linear = "auto" takes the lagged Krylov solve from this many dofs on (measured, README "Speed" of the
#: 3-D finger: direct faster at 3.9k dofs, a tie at 16k, Krylov with co-rotation faster at 50k)
AUTO_KRYLOV_DOFS = 30_000

#: Finger3D(clamp_integration=...): the quadrature of the MAE's thin cells at the clamp for "hex20r"
CLAMP_INTEGRATIONS = ("auto", "reduced", "full")
#: "auto" integrates the MAE cells shorter along x than this (in h) fully (3×3×3, as "hex20"): under the compressed
#: clamped corner such cells invert with 2×2×2 points (README "The 3-D finger", clamped corner); every mesh
#: level's cells are longer (xxfine's clamp cell: 0.074 h), so the levels keep 2×2×2 points everywhere
FULL_CLAMP_BELOW = 0.07


def _vector_dofs3(scalar_dofs: np.ndarray) -> np.ndarray:
    return np.stack([3 * scalar_dofs, 3 * scalar_dofs + 1, 3 * scalar_dofs + 2], axis=1).ravel()


class Finger3D(Cantilever):
    """The discretised 3-D finger of one :class:`~.params.Model` (``model.geometry.width`` required).

    element: "hex20r" (20-node serendipity hexahedra with 2×2×2 Gauss points, default: the cheapest for a given
    tip error, README), "hex20" (the same, 3×3×3 points), "hex2" (27-node hexahedra) or "tet2" (10-node
    tetrahedra) on the same structured grid.

    linear: how Newton's linear systems are solved: "direct" (a factorisation per Newton iteration, as in
    2-D), "krylov" (:class:`~.krylov.LaggedKrylovSolver`: CG preconditioned by the factorisation of an
    earlier tangent) or "auto" (default: "krylov" from :data:`AUTO_KRYLOV_DOFS` dofs on, else "direct";
    measured, README). inertia (krylov only):
    "step" factorises the converged tangent of every load step (exact inertia in every record, and the
    preconditioner of the next step), "lazy" refactorises only when CG slows down (records then carry
    negative_pivots = −1 unless that step ended on a factorisation). corotate (krylov only): the lagged
    factorisation turned with the nodal rotations of the finger (:mod:`~.corotation`).
    """

    dim = 3

    def __init__(self, model: Model | None = None, *, element: str = "hex20r", half: bool = True,
                 side_uz: bool = False, linear: str = "auto", inertia: str = "step", pressure: str | None = None,
                 clamp_integration: str = "auto", corotate: bool = True):
        self.model = model = model or Model()
        s, geo = model.solver, model.geometry
        if geo.width is None:
            raise ParameterError("the 3-D finger needs a width: Geometry.width (in h) must be a number > 0 "
                                 "(None means plane strain: use the 2-D Cantilever, dimension = 2)")
        if s.order != 2:
            raise ParameterError(f"order = {s.order!r}: the 3-D finger has quadratic elements only (order = 2)")
        if linear not in LINEAR_MODES:
            raise ParameterError(f"linear = {linear!r}; allowed: {', '.join(map(repr, LINEAR_MODES))}")
        if inertia not in ("step", "lazy"):
            raise ParameterError(f"inertia = {inertia!r}; allowed: 'step', 'lazy'")
        if clamp_integration not in CLAMP_INTEGRATIONS:
            raise ParameterError(f"clamp_integration = {clamp_integration!r}; allowed: "
                                 f"{', '.join(map(repr, CLAMP_INTEGRATIONS))}")
        self.element, self.half, self.side_uz = element, half, side_uz
        self.inertia_check, self.corotate = inertia, bool(corotate)
        self.mesh, self.mesh_spec = make_mesh3d(geo, s.mesh, element, half)
        el = ELEMENT_CLASSES[element]()
        self.basis = CellBasis(self.mesh, el, intorder=INTORDER[element])
        self.ndof = 3 * self.basis.N
        self.linear = linear if linear != "auto" else ("krylov" if self.ndof >= AUTO_KRYLOV_DOFS else "direct")
        is_niti = niti_elements(self.mesh, geo.h_N)
        # element groups in the component-major layout of the 3-D forms (forms3d.make_group3)
        self.g_niti = forms3d.make_group3(self.basis, np.flatnonzero(is_niti))
        mae = np.flatnonzero(~is_niti)
        self.formulation = mixed3d.resolved_formulation(model)
        clamp = self._full_clamp_column(mae, element, clamp_integration)
        #: the MAE's thin cells at the clamp, fully integrated (None: all in g_mae; see CLAMP_INTEGRATIONS)
        self.g_mae_clamp = None if clamp is None else forms3d.make_group3(
            CellBasis(self.mesh, el, intorder=INTORDER["hex20"]), mae[clamp])
        self.g_mae = forms3d.make_group3(self.basis, mae if clamp is None else mae[~clamp])
        self.groups = [g for g in (self.g_niti, self.g_mae, self.g_mae_clamp) if g is not None and g.n_elements]
        self.nq = self.basis.X.shape[1]
        self.mixed = mixed3d.for_finger(model, self.g_mae, self.basis.X, element, pressure)  # None: displacement
        self.gradient_vectors = (forms.dead_gradient_vectors(make_group(self.basis, mae), self.ndof)
                                 if mae.size else None)   # (interleaved layout; all MAE cells, exact either way)
        L, w = geo.length, geo.width
        self.width_modelled = 0.5 * w if half else w
        tip_facets = self.mesh.facets_satisfying(lambda x: np.isclose(x[0], L))
        fb = FacetBasis(self.mesh, el, facets=tip_facets, intorder=INTORDER[element])

        @LinearForm
        def unit(v, w_):
            return v

        @LinearForm
        def moment(v, w_):  # t_x = −12 m (y − ½)/h³: a moment m per unit width about the face's mid-line
            return -12.0 * (w_.x[1] - 0.5) * v

        # loads per unit width: the traction integrates to (modelled width) × (load per unit width)
        scalar = unit.assemble(fb) / self.width_modelled
        self.tip_force_vectors = np.zeros((2, self.ndof))
        self.tip_force_vectors[0, 0::3] = scalar
        self.tip_force_vectors[1, 1::3] = scalar
        self.tip_moment_vector = np.zeros(self.ndof)
        self.tip_moment_vector[0::3] = moment.assemble(fb) / self.width_modelled
        d = self.basis.doflocs
        self.clamp_dofs = _vector_dofs3(np.flatnonzero(np.isclose(d[0], 0.0)))
        self.tip_dofs = _vector_dofs3(np.flatnonzero(np.isclose(d[0], L)))
        uz = np.zeros(d.shape[1], dtype=bool)
        if half:
            uz |= np.isclose(d[2], 0.0)
        if side_uz:
            uz |= np.isclose(np.abs(d[2]), 0.5 * w)
        self.uz_dofs = 3 * np.flatnonzero(uz) + 2
        self.support_dofs = np.union1d(self.clamp_dofs, self.uz_dofs)
        eps = 1e-10
        zc = eps if half else 0.0
        pts = np.array([[L - eps] * 3, [0.5, eps, 1.0 - eps], [zc] * 3])
        #: probe matrix (3 × scalar dofs): end-face centre, bottom and top of the mid-width line (x = l, z = 0)
        self.tip_probe = self.basis.probes(pts).tocsr()
        self._init_solver_caches()
        self._rotations, self._mean_F = None, {}
        self._last_tangent = None   # the tangent of the last assembly (at a converged u after newton())

    def _full_clamp_column(self, mae: np.ndarray, element: str, mode: str):
        """Mask over ``mae`` of the cells to integrate fully (3×3×3), or None. Only "hex20r" in the displacement
        formulation: "auto" takes the MAE cells shorter along x than :data:`FULL_CLAMP_BELOW` (the graded mesh's
        columns nearest the clamp; none on the mesh levels), "full" those and at least the first column.
        Measured (README): at the end of cooling the SVK MAE at the clamped top corner is compressed to principal
        stretches 0.3–0.5; with 2×2×2 points such thin cells there invert (cooling fails), with 3×3×3 the same
        meshes converge with a positive definite tangent."""
        if element != "hex20r" or self.formulation != "displacement" or mode == "reduced" or not mae.size:
            return None
        xe = self.mesh.p[0, self.mesh.t[:, mae]]
        thin = xe.max(axis=0) - xe.min(axis=0) < FULL_CLAMP_BELOW
        if mode == "full":
            thin |= xe.min(axis=0) == 0.0
        return thin if thin.any() else None

    # ------------------------------------------------------------------ dof sets and outputs
    def contact_dofs(self, contact_length: float) -> np.ndarray:
        """Vector dofs of the top (MAE) surface over the last ``contact_length`` of the finger."""
        L = self.model.geometry.length
        d = self.basis.doflocs
        return _vector_dofs3(np.flatnonzero(np.isclose(d[1], 1.0) & (d[0] >= L - contact_length - 1e-12)))

    def tip_kinematics(self, u: np.ndarray):
        """(ux, uy, rotation) at the centre of the end face (mid-thickness, mid-width); the rotation is that of
        the bottom→top chord of the end face in the mid-width plane."""
        ux = self.tip_probe @ u[0::3]
        uy = self.tip_probe @ u[1::3]
        dx = ux[2] - ux[1]
        dy = 1.0 + uy[2] - uy[1]
        return float(ux[0]), float(uy[0]), float(math.atan2(-dx, dy))

    def initial_state(self) -> SolverState:
        return SolverState(np.zeros(self.ndof), niti.NiTiState.initial((self.g_niti.n_elements, self.nq), ncomp=6),
                           LoadState())

    # ------------------------------------------------------------------ linear solves
    def uses_krylov(self) -> bool:
        return self.linear == "krylov"

    def linear_solver(self, c):
        """The (cached) linear solver of constraint set ``c``: the direct one of ``model.solver.linear_solver``
        with the 3-D ordering (:func:`.linsolve3d.make_solver3d`), or the lagged Krylov solver around it
        (``linear``)."""
        if c.key not in self._linsolvers:
            direct = make_solver3d(self.model.solver.linear_solver)
            self._linsolvers[c.key] = LaggedKrylovSolver(direct) if self.uses_krylov() else direct
        return self._linsolvers[c.key]

    def scatter(self, c) -> GatherScatter:
        """The (cached) pattern and scatter map of the tangent on the free dofs of ``c`` (:mod:`.scatter3d`)."""
        sc = self._scatter_cache.get(c.key)
        if sc is None:
            sc = self._scatter_cache[c.key] = GatherScatter(self.groups, ~c.fixed,
                                                            upper=self.linear_solver(c).wants_upper)
        return sc

    def residual_and_tangent(self, u, laws, f_ext, scatter, want_noise: bool = True):
        self._mean_F = {}
        r, K, diag = super().residual_and_tangent(u, laws, f_ext, scatter, want_noise)
        if K is not None:
            self._last_tangent = K
            if self.corotate and self.uses_krylov() and all(id(g) in self._mean_F for g in self.groups):
                self._set_frame(scatter)
        return r, K, diag

    def _set_frame(self, scatter):
        """Give the Krylov solver of ``scatter``'s constraint set the nodal rotations of the tangent just
        assembled (:mod:`.corotation`)."""
        if self._rotations is None:
            self._rotations = NodalRotations(self.groups, [NITI_ROTATION_WEIGHT if g is self.g_niti else 1.0
                                                           for g in self.groups], self.ndof // 3)
        t0 = time.perf_counter()
        R = self._rotations.rotations([self._mean_F[id(g)] for g in self.groups])
        for key, sc in self._scatter_cache.items():
            solver = self._linsolvers.get(key)
            if sc is scatter and hasattr(solver, "set_frame"):
                solver.set_frame(R, sc.free)   # (indices of the free dofs)
        self.counters.timing["solve"] += time.perf_counter() - t0

    def solve_step(self, a, load, c, s, predictor=None):
        """:meth:`Cantilever.solve_step`; with the Krylov solver and ``inertia="step"`` the tangent at the
        converged state is then factorised: its inertia goes into ``info["negative_pivots"]``, and it
        preconditions the next step (module :mod:`.krylov`)."""
        self._last_tangent = None
        if self.mixed is not None:   # the pressure's Newton state lives within the step (module mixed3d)
            k = forms3d.group_kinematics3(self.g_mae, a.u)
            self.mixed.start(k.F, k.detF, self.g_mae)
        try:
            state, info = super().solve_step(a, load, c, s, predictor)
        finally:
            if self.mixed is not None:
                self.mixed.stop()
        solver = self.linear_solver(c)
        if isinstance(solver, LaggedKrylovSolver) and self.inertia_check == "step" and self._last_tangent is not None:
            t0 = time.perf_counter()
            try:
                solver.factor_now(self._last_tangent, upper=self.scatter(c).upper)
                info["negative_pivots"] = solver.negative_pivots()
            except LinearSolveError:      # a singular converged tangent: a limit point; say "not known"
                info["negative_pivots"] = -1
            self.counters.factorizations += 1
            self.counters.timing["solve"] += time.perf_counter() - t0
        return state, info

    # ------------------------------------------------------------------ laws and loads for a step
    def laws(self, coeffs: niti.StepCoefficients | None, load: LoadState):
        mae_p = self.model.mae
        laws = []
        if self.g_niti.n_elements:
            laws.append((self.g_niti, forms3d.Hooke3(coeffs.lam, coeffs.G, from6(coeffs.T0)), None))
        law = self.mae_elastic_law()
        magnet = (polar3d.PolarMagnet3(forms.magnetization_vector(mae_p.Mr, mae_p.Mr_angle, 3),
                                       np.array([load.Hx, load.Hy, 0.0])) if mae_p.magnetization == "polar" else None)
        if self.g_mae.n_elements:
            laws.append((self.g_mae, self.mixed or law, magnet))
        if self.g_mae_clamp is not None and self.g_mae_clamp.n_elements:
            laws.append((self.g_mae_clamp, law, magnet))
        return laws

    def mae_elastic_law(self):
        """The MAE's hyperelastic law (displacement form): SVK or neo-Hooke of ``model.mae``."""
        mae_p = self.model.mae
        return forms3d.Hooke3(mae_p.lam, mae_p.G) if mae_p.law == "svk" else forms3d.NeoHooke3(mae_p.lam, mae_p.G)

    def magnetic_force(self, load: LoadState) -> np.ndarray:
        """The dead magnetic load (``linear`` or ``zhao``) for the field of ``load``, per unit width."""
        mae_p = self.model.mae
        if self.gradient_vectors is None or mae_p.magnetization == "polar":   # polar: in the forms (polar3d)
            return np.zeros(self.ndof)
        M = forms.magnetization_vector(mae_p.Mr, mae_p.Mr_angle, 3)
        H = np.array([load.Hx, load.Hy, 0.0])
        return forms.magnetic_dead_load(mae_p.magnetization, self.gradient_vectors, M, H) / self.width_modelled

    def external_force(self, load: LoadState) -> np.ndarray:
        f = self.tip_force_vectors[0] * load.tip_force[0] + self.tip_force_vectors[1] * load.tip_force[1]
        return f + self.tip_moment_vector * load.tip_moment + self.magnetic_force(load)

    # the element kernels of the 3-D solid (the residual/tangent loop itself is Cantilever's)
    def group_kinematics(self, g, u):
        """F, E, det F at the quadrature points of group ``g`` (3-D); the element means of F are kept for
        the co-rotated preconditioner."""
        k = forms3d.group_kinematics3(g, u)
        if self.corotate and self.uses_krylov():
            self._mean_F[id(g)] = k.F.mean(axis=1)
        return k

    @staticmethod
    def principal_stretch_min(F):
        return principal_stretch_min3(F)

    def element_terms(self, g, k, law, magnet, want_tangent: bool, want_abs: bool):
        """((residual, |terms|), tangent) element arrays of group ``g``, per unit width of the finger."""
        w = self.width_modelled
        if isinstance(law, mixed3d.MixedLaw):
            (re, re_abs), ke = law.element_terms(g, k.F, k.detF, want_tangent=want_tangent, want_abs=want_abs)
            re, re_abs, ke = re / w, None if re_abs is None else re_abs / w, None if ke is None else ke / w
        else:
            (re, re_abs), ke = forms3d.element_residual_tangent3(g, k, law, want_tangent=want_tangent,
                                                                 want_abs=want_abs, scale=1.0 / w)
        if magnet is not None:   # the polar magnet's energy (gripper_twin.fe.polar3d)
            (rm, rm_abs), km = polar3d.element_terms(g, k.F, magnet, want_tangent, want_abs)
            re, re_abs = re + rm / w, None if re_abs is None else re_abs + rm_abs / w
            ke = None if ke is None else ke.reshape(km.shape) + km / w   # (ne, 3·nb, 3·nb), whatever ke's layout
        return (re, re_abs), ke

    def niti_strain(self, u: np.ndarray) -> np.ndarray:
        """Green–Lagrange strain of the NiTi group, 6 components (ne, nq, 6)."""
        return to6(forms3d.group_kinematics3(self.g_niti, u).E)

    # ------------------------------------------------------------------ stresses and fields
    def stress_fields(self, state: SolverState):
        out = {}
        if self.g_niti.n_elements:
            lam, G = niti.reuss_moduli(self.model.niti, state.niti.phi)
            Ee = self.niti_strain(state.u) - state.niti.e_ph
            T = (lam * niti.trace(Ee))[..., None] * niti.IDENTITY6 + 2 * G[..., None] * Ee
            out["niti_sigma_i"] = niti.stress_intensity(T)
            out["niti_e_xx"] = state.niti.e_ph[..., 0]
        if self.g_mae.n_elements:
            k = forms3d.group_kinematics3(self.g_mae, state.u)
            law = self.mae_elastic_law()
            S = self.mixed.second_piola(self.g_mae, k.F, k.detF) if self.mixed else forms3d.second_piola3(law, k)
            out["mae_sigma_i"] = niti.stress_intensity(to6(S))
        if self.g_mae_clamp is not None:
            k = forms3d.group_kinematics3(self.g_mae_clamp, state.u)
            out["mae_clamp_sigma_i"] = niti.stress_intensity(to6(forms3d.second_piola3(self.mae_elastic_law(), k)))
        return out

    def nodal_fields(self, state: SolverState) -> NodalFields:
        """The fields on the mid-width plane z = 0 (half model; the nearest node plane for the full width), as
        triangles in x–y: the 2-D view that the plots and replays read."""
        m = self.mesh
        z = m.p[2]
        z0 = z[np.argmin(np.abs(z))]
        on = np.isclose(z, z0)
        idx = np.full(m.p.shape[1], -1)
        idx[on] = np.arange(np.count_nonzero(on))
        sf = self.stress_fields(state)
        ne = m.t.shape[1]
        si = np.zeros(ne)
        exx = np.zeros(ne)
        if self.g_niti.n_elements:
            si[self.g_niti.elements] = sf["niti_sigma_i"].mean(axis=1)
            exx[self.g_niti.elements] = sf["niti_e_xx"].mean(axis=1)
        if self.g_mae.n_elements:
            si[self.g_mae.elements] = sf["mae_sigma_i"].mean(axis=1)
        if self.g_mae_clamp is not None:
            si[self.g_mae_clamp.elements] = sf["mae_clamp_sigma_i"].mean(axis=1)
        nv = m.p.shape[1]
        cnt = np.maximum(np.bincount(m.t.ravel(), minlength=nv), 1)
        nvert = m.t.shape[0]
        to_nodes = lambda v: np.bincount(m.t.ravel(), np.repeat(v[None, :], nvert, 0).ravel(), minlength=nv) / cnt  # noqa: E731
        # faces of the cells on the plane: for hexahedra the 4 vertices with z = z0 (a quad → 2 triangles)
        tris, is_niti_tri = [], []
        niti_mask = np.isin(np.arange(ne), self.g_niti.elements)
        for e in range(ne):
            vs = [v for v in m.t[:, e] if on[v]]
            if len(vs) < 3:
                continue
            vs = np.array(vs)
            c = m.p[:2, vs].mean(axis=1)
            ang = np.arctan2(m.p[1, vs] - c[1], m.p[0, vs] - c[0])
            vs = vs[np.argsort(ang)]
            for j in range(1, len(vs) - 1):
                tris.append(idx[[vs[0], vs[j], vs[j + 1]]])
                is_niti_tri.append(niti_mask[e])
        nvu = np.flatnonzero(on)
        u = state.u
        return NodalFields(points=m.p[:2, nvu].T.copy(), triangles=np.array(tris, dtype=np.int64),
                           displacement=np.stack([u[3 * nvu], u[3 * nvu + 1]], axis=1),
                           stress_intensity=to_nodes(si)[nvu], phase_strain_xx=to_nodes(exx)[nvu],
                           is_niti=np.array(is_niti_tri, dtype=bool))


def make_finger(model: Model | None = None, **kw):
    """The 2-D :class:`~.solver.Cantilever` or the 3-D :class:`Finger3D` by ``model.solver.dimension``."""
    model = model or Model()
    if model.solver.dimension == 3:
        return Finger3D(model, **kw)
    if kw:
        raise ParameterError(f"options {sorted(kw)} apply to the 3-D finger only (solver dimension = 3)")
    return Cantilever(model)
