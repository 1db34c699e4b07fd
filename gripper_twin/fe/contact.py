"""Frictional contact of the finger's MAE face and end face with a rigid obstacle (2-D, augmented Lagrangian).

Node-to-rigid-surface contact integrated at Gauss–Lobatto points of the contact facets (FacetBasis): the
top (MAE, inner) surface y = 1 and the end face x = l. At a face point X with current position x = X + u(X)
the obstacle (:mod:`.obstacles`) gives the gap g(x), its outward normal n and tangent t = (−n_y, n_x).
Per load step the multipliers (nominal tractions, force per reference length) λ_N ≥ 0 and λ_T are held
while Newton solves, and updated between solves (Uzawa, Alart & Curnier / Simo & Laursen 1992):

    p = max(0, λ_N − ε_N g)                                   (1) normal pressure
    τ_trial = λ_T − ε_T t·(x − x_prev),  τ = μ λ_N tanh(τ_trial / (μ λ_N))                     (2)

(x_prev: the point's position at the last converged step). (2) is a smooth (regularised) return map:
τ ≈ τ_trial (stick) well below the slip bound μ λ_N, τ → ±μ λ_N (slip) above it; being smooth, the
stick/slip transition cannot make Newton cycle between two states, as a sharp return map did (measured:
a two-state cycle in the end-face grip). "Sticking" points are reported as those with |τ_trial| ≤ μ λ_N.
Penalties are per point, ε = ``penalty``·G_cell (the shear modulus of the cell under the point: NiTi ≈ 10⁴
MAE), so that the augmentations contract at the same rate on both layers. ``bonded``: a tie (g = g_0 of
the placement, no slip from the placement; bilateral), the held-patch limit. The traction on the finger
p n + τ t enters the residual as −∫ N (p n + τ t) ds and the tangent as ∫ N N D ds with D = ε_N n⊗n − p ∂n/∂x (active
points) + ε_T (dτ/dτ_trial) t⊗t: exact for the normal part, for the tangential part exact on flat faces
(the derivative of t on a curved obstacle is left out). Friction uses the slip bound μ λ_N of the previous
Uzawa iterate (a Tresca problem per solve, with a symmetric tangent); the Uzawa fixed point is Coulomb's law.

A step is accepted when the largest penetration max(−g) over the active points is ≤ ``tol`` (stated in h),
no point that carries pressure stands more than ``tol`` off the obstacle (max g over p > 0: the complementarity
g·p = 0 of the converged multipliers; without this check a held multiplier pushed a face point that had slid
0.05 h away from a cylinder, and the force of the grip depended on the load steps)
(bonded: |g − g_0| and the slip from the placement ≤ ``tol``) and, with friction, the multipliers have
settled (μ|Δλ_N| and |Δλ_T| ≤ 10⁻³ of the largest pressure).
Path following (:mod:`.contact_solver`): a step whose contact status jumps (all contact lost, or the force
centroid moving along the face by more than ``jump_s``) is cut until it is 2^−``jump_cuts`` of the nominal step;
a jump that survives that is a snap of the quasi-static path (a limit point), accepted and counted.
Chatter: p in (1) is a continuous, piecewise-linear function of u, so a point leaving the patch takes its
force to zero continuously (semi-smooth Newton) instead of switching a constraint; the multipliers change
only between converged solves, so one solve cannot cycle between active sets. At the kink p_trial = 0 either
one-sided derivative is a valid (generalised) Jacobian; points within ``tol`` of touching (p_trial > −ε_N·tol)
take the contact side in the first assembly of a solve, so that a predictor arriving just outside the
obstacle does not step through it with the contact-free tangent (later iterations use the exact side, so
quadratic convergence is kept). Active-set changes per step are counted and reported.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from skfem import ElementTriP1, ElementTriP2, FacetBasis

from ..errors import ParameterError, check_range

FACES = ("top", "tip")
#: Gauss–Lobatto rules on [−1, 1] (points, weights); exact to degree 2n − 3, and the facet ends are points, so a
#: corner of the finger (top face / end face) is always sampled
LOBATTO = {
    3: ([-1.0, 0.0, 1.0], [1 / 3, 4 / 3, 1 / 3]),
    4: ([-1.0, -5 ** -0.5, 5 ** -0.5, 1.0], [1 / 6, 5 / 6, 5 / 6, 1 / 6]),
    5: ([-1.0, -(3 / 7) ** 0.5, 0.0, (3 / 7) ** 0.5, 1.0], [0.1, 49 / 90, 32 / 45, 49 / 90, 0.1]),
}


MAX_POINTS = 33


def _lobatto(n: int):
    """The n-point Gauss–Lobatto rule on [−1, 1]: the ends and the roots of P'_{n−1}, weights 2/(n(n−1)P_{n−1}²)."""
    if n in LOBATTO:
        return np.asarray(LOBATTO[n][0]), np.asarray(LOBATTO[n][1])
    from numpy.polynomial import legendre as leg

    c = np.zeros(n)
    c[-1] = 1.0                                   # P_{n−1}
    x = np.concatenate([[-1.0], np.sort(leg.legroots(leg.legder(c)).real), [1.0]])
    return x, 2.0 / (n * (n - 1) * leg.legval(x, c) ** 2)


def lobatto_facet_rule(n: int):
    """(points (1, n), weights (n,)) of the n-point Gauss–Lobatto rule on the reference facet [0, 1]."""
    x, w = _lobatto(n)
    return 0.5 * (np.asarray(x)[None, :] + 1.0), 0.5 * np.asarray(w)


@dataclass(frozen=True)
class ContactSettings:
    """penalty ε_N and ε_T (traction per unit gap, in units of the shear modulus of the cell under the point per h:
    ε = penalty·G_cell), penetration tolerance ``tol`` (h),
    Coulomb coefficient ``mu`` (0: frictionless), ``max_uzawa`` augmentations per step, contact ``faces``."""

    penalty: float = 10.0            # × G_cell / h: ≈ 10× the cell's own stiffness, onsets need no step cuts
    penalty_t: float | None = None   # None: = penalty
    tol: float = 1.0e-3
    mu: float = 0.0
    max_uzawa: int = 30
    faces: tuple[str, ...] = FACES
    bonded: bool = False             # tied (bilateral, no slip): the held-patch limit of grip.py, for checks
    points: int = 5                  # Gauss–Lobatto points per facet (the ends included)
    jump_s: float = 0.5              # h: a force-centroid move along the face per step above this is a jump
    jump_cuts: int = 5               # a jump is cut until the step is 2^-jump_cuts of the nominal one (0: off)

    def __post_init__(self):
        check_range("contact penalty", self.penalty, 0.0, 1e9, lo_open=True)
        if self.penalty_t is not None:
            check_range("contact penalty_t", self.penalty_t, 0.0, 1e9, lo_open=True)
        check_range("contact tol (penetration, h)", self.tol, 0.0, 1.0, lo_open=True)
        check_range("friction coefficient mu", self.mu, 0.0, 100.0)
        check_range("max_uzawa", self.max_uzawa, 1, 1000)
        check_range("contact jump_s (h)", self.jump_s, 0.0, 1e6, lo_open=True)
        if (isinstance(self.jump_cuts, bool) or not isinstance(self.jump_cuts, (int, np.integer))
                or not 0 <= self.jump_cuts <= 10):
            raise ParameterError(f"contact jump_cuts = {self.jump_cuts!r}; allowed: an integer in [0, 10]")
        if int(self.points) != self.points or not 3 <= self.points <= MAX_POINTS:
            raise ParameterError(f"contact points per facet = {self.points!r}; allowed: an integer in [3, {MAX_POINTS}]")
        faces = (self.faces,) if isinstance(self.faces, str) else tuple(self.faces)
        if not faces or any(f not in FACES for f in faces):
            raise ParameterError(f"contact faces = {self.faces!r}; allowed: a non-empty subset of {FACES}")
        object.__setattr__(self, "faces", faces)

    @property
    def eps_t(self) -> float:
        return self.penalty if self.penalty_t is None else self.penalty_t


@dataclass
class ContactHistory:
    """Per face quadrature point (nf, nq): multipliers λ_N, λ_T and positions x_prev (nf, nq, 2) of the last
    converged step; ``active`` (bool) of that step."""

    lam_n: np.ndarray
    lam_t: np.ndarray
    x_prev: np.ndarray
    active: np.ndarray
    g0: np.ndarray | float = 0.0    # bonded: the gap at placement (the tie holds g = g0)
    eps_scale: np.ndarray | float = 1.0  # per point factor on the normal penalty (raised where Uzawa overshoots)

    def copy(self) -> "ContactHistory":
        c = lambda v: v.copy() if isinstance(v, np.ndarray) else v  # noqa: E731
        return ContactHistory(self.lam_n.copy(), self.lam_t.copy(), self.x_prev.copy(), self.active.copy(),
                              c(self.g0), c(self.eps_scale))


def contact_facets(mesh, length: float, faces=FACES) -> np.ndarray:
    """The mesh facets of the contact ``faces`` (2-D or 3-D mesh in h): top y = 1, tip (end face) x = ``length``.
    ParameterError (one line) when none is found."""
    sel = []
    if "top" in faces:
        sel.append(mesh.facets_satisfying(lambda x: np.isclose(x[1], 1.0)))
    if "tip" in faces:
        sel.append(mesh.facets_satisfying(lambda x: np.isclose(x[0], length)))
    facets = np.unique(np.concatenate(sel)) if sel else np.zeros(0, dtype=np.int64)
    if facets.size == 0:
        raise ParameterError(f"contact faces {tuple(faces)}: no mesh facets found")
    return facets


class ContactSurface:
    """The contact faces of a cantilever: shape values at the face quadrature points.

    N (nf, nq, nb) cell shape functions at the points, edofs (nf, 2·nb) interleaved vector dofs of the
    adjacent cell, W (nf, nq) weights × reference length, X (nf, nq, 2) reference positions, s (nf, nq) the
    arc length along the contact surface from the clamp (top face: s = x; end face: s = l + (1 − y))."""

    def __init__(self, mesh, order: int, length: float, faces=FACES, points: int = 5, cell_modulus=None):
        element = ElementTriP2() if order == 2 else ElementTriP1()
        facets = contact_facets(mesh, length, faces)
        fb = FacetBasis(mesh, element, facets=facets, quadrature=lobatto_facet_rule(points))
        nb = len(fb.basis)
        self.N = np.ascontiguousarray(np.stack([np.asarray(fb.basis[a][0]) for a in range(nb)], axis=-1))  # (nf, nq, nb)
        sd = fb.element_dofs.T  # (nf, nb)
        self.edofs = np.stack([2 * sd, 2 * sd + 1], axis=-1).reshape(len(facets), 2 * nb)
        self.W = np.asarray(fb.dx)
        X = np.asarray(fb.global_coordinates())  # (2, nf, nq)
        self.X = np.ascontiguousarray(np.moveaxis(X, 0, -1))
        on_tip = np.isclose(self.X[..., 0], length) & (self.X[..., 1] < 1.0 - 1e-12)
        self.s = np.where(on_tip, length + (1.0 - self.X[..., 1]), self.X[..., 0])
        self.length = length
        #: shear modulus of the cell under each point (G_MAE = 1; NiTi ≈ 10⁴): the penalty scales with it
        cm = np.ones(mesh.t.shape[1]) if cell_modulus is None else np.asarray(cell_modulus, float)
        self.modulus = np.broadcast_to(cm[np.asarray(fb.tind)][:, None], self.W.shape).copy()

    def positions(self, u: np.ndarray) -> np.ndarray:
        ue = u[self.edofs].reshape(self.edofs.shape[0], -1, 2)  # (nf, nb, 2)
        return self.X + np.einsum("fqa,fai->fqi", self.N, ue)

    def initial_history(self) -> ContactHistory:
        z = np.zeros(self.W.shape)
        return ContactHistory(z.copy(), z.copy(), self.X.copy(), np.zeros(self.W.shape, dtype=bool))


@dataclass
class ContactPoints:
    """The contact law (1), (2) evaluated at the face points of one displacement."""

    x: np.ndarray
    g: np.ndarray
    n: np.ndarray
    t: np.ndarray
    p: np.ndarray
    tau: np.ndarray
    active: np.ndarray
    stick: np.ndarray
    Hn: np.ndarray = field(repr=False, default=None)
    near: np.ndarray = field(repr=False, default=None)
    dtau: np.ndarray = field(repr=False, default=None)
    eps_scale: np.ndarray | float = field(repr=False, default=1.0)   # ContactHistory.eps_scale of the evaluation


class FaceContact:
    """Contact of a :class:`ContactSurface` with one rigid obstacle: residual, tangent, multiplier updates."""

    def __init__(self, surface: ContactSurface, obstacle, settings: ContactSettings):
        self.surface = surface
        self.obstacle = obstacle
        self.settings = settings
        self._slots: dict = {}

    def evaluate(self, u: np.ndarray, hist: ContactHistory, lam_n: np.ndarray, lam_t: np.ndarray,
                 first: bool = False) -> ContactPoints:
        """The contact law at displacement u; ``first``: the first assembly of a solve (tangent band, module doc)."""
        st = self.settings
        x = self.surface.positions(u)
        g, n, Hn = self.obstacle.gap(x)
        if st.bonded:
            g = g - hist.g0
        t = np.stack([-n[..., 1], n[..., 0]], axis=-1)
        eps_n = st.penalty * self.surface.modulus * hist.eps_scale
        eps_t = st.eps_t * self.surface.modulus
        p_trial = lam_n - eps_n * g
        active = p_trial > 0.0 if not st.bonded else np.ones(g.shape, dtype=bool)
        p = np.where(active, p_trial, 0.0)
        near = (p_trial > -eps_n * st.tol) if first else active
        if st.bonded:
            slip = np.einsum("fqi,fqi->fq", t, x - hist.x_prev)
            tau = lam_t - eps_t * slip
            stick = active
            dtau = np.ones(g.shape)
        elif st.mu > 0.0:
            slip = np.einsum("fqi,fqi->fq", t, x - hist.x_prev)
            tau_trial = np.where(active, lam_t - eps_t * slip, 0.0)
            bound = st.mu * np.maximum(lam_n, 0.0)
            has = active & (bound > 0.0)                          # no slip bound yet: frictionless
            th = np.tanh(tau_trial / np.where(has, bound, 1.0))
            tau = np.where(has, bound * th, 0.0)
            dtau = np.where(has, 1.0 - th * th, 0.0)              # dτ/dτ_trial
            stick = active & (np.abs(tau_trial) <= bound)
        else:
            stick = np.zeros_like(active)
            tau = np.zeros_like(p)
            dtau = tau
        return ContactPoints(x=x, g=g, n=n, t=t, p=p, tau=tau, active=active, stick=stick, Hn=Hn, near=near,
                             dtau=dtau, eps_scale=hist.eps_scale)

    def element_terms(self, cp: ContactPoints, want_tangent: bool):
        """Element residual vectors (nf, m), their |terms| and tangent matrices (nf, m, m) (or None)."""
        S = self.surface
        nf, nq, nb = S.N.shape
        trac = cp.p[..., None] * cp.n + cp.tau[..., None] * cp.t          # on the finger (nf, nq, 2)
        NW = S.N * S.W[..., None]                                           # (nf, nq, nb)
        re = -np.einsum("fqa,fqi->fai", NW, trac).reshape(nf, 2 * nb)
        re_abs = np.einsum("fqa,fqi->fai", np.abs(NW), np.abs(trac)).reshape(nf, 2 * nb)
        if not want_tangent:
            return re, re_abs, None
        st = self.settings
        nn = cp.n[..., :, None] * cp.n[..., None, :]
        eps_n = (st.penalty * S.modulus * cp.eps_scale)[..., None, None]
        D = np.where(cp.near[..., None, None], eps_n * nn - cp.p[..., None, None] * cp.Hn, 0.0)
        if st.mu > 0.0 or st.bonded:
            tt = cp.t[..., :, None] * cp.t[..., None, :]
            D = D + (st.eps_t * S.modulus * cp.dtau)[..., None, None] * tt
        # K[(a,i),(b,j)] = Σ_q W N_a N_b D_ij
        ke = np.einsum("fqa,fqb,fqij->faibj", NW, S.N, D).reshape(nf, 2 * nb, 2 * nb)
        return re, re_abs, ke

    def add_to(self, u, hist, lam_n, lam_t, r: np.ndarray, K, scatter, ndof: int, first: bool = False):
        """Add the contact residual to r (in place) and the tangent to K (CSR on ``scatter.free``, in place).

        Returns (contact points, ‖|terms|‖ for the round-off floor)."""
        cp = self.evaluate(u, hist, lam_n, lam_t, first)
        re, re_abs, ke = self.element_terms(cp, K is not None)
        ed = self.surface.edofs
        r += np.bincount(ed.ravel(), weights=re.ravel(), minlength=ndof)
        absn = float(np.linalg.norm(np.bincount(ed.ravel(), weights=re_abs.ravel(), minlength=ndof)))
        if K is not None:
            keep, slot = self._slot_map(scatter, K)
            K.data += np.bincount(slot, weights=ke.ravel()[keep], minlength=K.data.size)
        return cp, absn

    def _slot_map(self, scatter, K):
        """Entries of the face element matrices → slots of the CSR data of the free-dof tangent (cached per
        pattern; every face pair of dofs belongs to one cell, so it is already in the pattern)."""
        key = id(scatter)
        hit = self._slots.get(key)
        if hit is not None and hit[0] is scatter:
            return hit[1], hit[2]
        ndof_full = int(max(scatter.free.max(), self.surface.edofs.max())) + 1
        ridx = np.full(ndof_full, -1, dtype=np.int64)
        ridx[scatter.free] = np.arange(scatter.nfree)
        ed = self.surface.edofs
        m = ed.shape[1]
        rr = np.broadcast_to(ridx[ed][:, :, None], (ed.shape[0], m, m)).ravel()
        cc = np.broadcast_to(ridx[ed][:, None, :], (ed.shape[0], m, m)).ravel()
        keep = (rr >= 0) & (cc >= 0)
        if scatter.upper:
            keep &= rr <= cc
        n = scatter.nfree
        rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(K.indptr))
        keys = rows * n + K.indices
        want = rr[keep] * n + cc[keep]
        slot = np.searchsorted(keys, want)
        if np.any(slot >= keys.size) or np.any(keys[np.minimum(slot, keys.size - 1)] != want):
            raise RuntimeError("contact tangent entry outside the tangent's sparsity pattern")
        self._slots[key] = (scatter, keep, slot)
        return keep, slot

    # ------------------------------------------------------------------ multipliers and outputs
    def penetration(self, cp: ContactPoints, hist: ContactHistory | None = None) -> float:
        """Largest penetration max(−g) over the active points (0 if none), in h; bonded: the largest |g| and
        tangential drift |t·(x − x_prev)| from ``hist``."""
        if self.settings.bonded:
            drift = 0.0 if hist is None else float(np.abs(np.einsum("fqi,fqi->fq", cp.t, cp.x - hist.x_prev)).max())
            return max(float(np.abs(cp.g).max()), drift)
        return float(np.max(-cp.g[cp.active], initial=0.0))

    def separation(self, cp: ContactPoints) -> float:
        """Largest gap g > 0 of a point that carries pressure (p > 0), in h (0 if none; bonded: 0, the tie's |g| is
        its penetration): the complementarity residual of the multipliers held in the last solve."""
        if self.settings.bonded:
            return 0.0
        return float(np.max(cp.g[cp.p > 0.0], initial=0.0))

    def centroid(self, pressure: np.ndarray):
        """(Σ W p, the p-weighted arc length s (h) or None) of a pressure field on the face points."""
        w = self.surface.W * pressure
        tot = float(w.sum())
        return tot, (float((w * self.surface.s).sum() / tot) if tot > 0.0 else None)

    def resultant(self, cp: ContactPoints) -> tuple[np.ndarray, np.ndarray]:
        """(normal, tangential) force vectors (per unit width) that the finger exerts on the obstacle."""
        W = self.surface.W[..., None]
        return (-(W * cp.p[..., None] * cp.n).sum(axis=(0, 1)), -(W * cp.tau[..., None] * cp.t).sum(axis=(0, 1)))

    def patch(self, cp: ContactPoints):
        """(s_start, s_end) of the active points along the contact surface (h), or None."""
        if not cp.active.any():
            return None
        s = self.surface.s[cp.active]
        return float(s.min()), float(s.max())

    def pressure_profile(self, cp: ContactPoints):
        """(s, p) of the face points sorted by s (nominal pressure, force per reference length)."""
        s = self.surface.s.ravel()
        o = np.argsort(s, kind="stable")
        return s[o], cp.p.ravel()[o]
