"""Frictional contact of the 3-D finger's MAE face and end face with a rigid obstacle (augmented Lagrangian).

The 2-D method of :mod:`.contact` on the hexahedral faces of :class:`~.finger3d.Finger3D`: node-to-rigid-surface
contact at the points of an n × n tensor Gauss–Lobatto rule on each quadrilateral face of the top (MAE, inner)
surface y = h and of the end face x = l (the face edges included, so the finger's corner edge and the side
edges are sampled). At a face point X with x = X + u(X) the obstacle (:mod:`.obstacles3d`) gives g(x), n = ∇g
and ∇n. With the multipliers held per solve and updated between solves (Uzawa, as in 2-D):

    p = max(0, λ_N − ε_N g)                                                      (1) normal pressure
    τ_trial = λ_T − ε_T P (x − x_prev),  P = I − n⊗n,
    τ = μ λ_N tanh(|τ_trial| / (μ λ_N)) τ_trial / |τ_trial|           (2) tangential traction (vector)

(2) is the 2-D smooth return map applied to the magnitude of the tangential trial traction, in its direction:
the slip bound μλ_N of the previous augmentation (Tresca per solve; the Uzawa fixed point is Coulomb's law).
The traction on the finger p n + τ enters the residual as −∫ N (p n + τ) dA / w_m (w_m: the modelled width,
the 3-D residual is per unit width, :mod:`.finger3d`) and the tangent as ∫ N N D dA / w_m with
D = ε_N n⊗n − p ∇n + ε_T [τ' e⊗e + (|τ|/|τ_trial|)(P − e⊗e)]
(e = τ_trial/|τ_trial|, τ' = dτ/d|τ_trial|;
exact for the normal part, for friction exact on flat obstacles: the derivative of P is left out).
``bonded``: a tie (g = g_0, P (x − x_placement) = 0: all three components held, bilateral), the held-patch limit.
Penalties ε = ``penalty``·G_cell (shear modulus of the cell under the point) per h, tolerance and the
semi-smooth treatment (points within ``tol`` take the contact side of the tangent in a solve's first assembly)
as in 2-D; settings are the 2-D :class:`~.contact.ContactSettings` (``points``: per face edge, n² per face).

Outputs: resultants per unit width (× the finger's width: the whole finger's force), the patch as the range of
arc length s along the contact surface (s = x on the top face, l + (h − y) on the end face, as in 2-D) and its
extent across the width, the pressure at the points.
"""
from __future__ import annotations

import numpy as np
from skfem import FacetBasis

from .contact import FACES, ContactHistory, ContactPoints, FaceContact, contact_facets, lobatto_facet_rule


def lobatto_face_rule(n: int):
    """(points (2, n²), weights (n²,)) of the n × n tensor Gauss–Lobatto rule on the reference quadrilateral
    [0, 1]² (exact for tensor polynomials of degree 2n − 3 in each variable)."""
    x, w = lobatto_facet_rule(n)
    X, Y = np.meshgrid(x[0], x[0], indexing="ij")
    return np.stack([X.ravel(), Y.ravel()]), np.outer(w, w).ravel()


class ContactSurface3D:
    """The contact faces of the 3-D finger: shape values at the face points (same attributes as the 2-D
    :class:`~.contact.ContactSurface`, vectors of 3 components): N (nf, nq, nb), edofs (nf, 3·nb), W (nf, nq)
    weights × reference area (h²), X (nf, nq, 3), s (nf, nq) arc length from the clamp, modulus (nf, nq);
    ``mirrored``: a half model (its mirror image about z = 0 is the other half)."""

    def __init__(self, basis, length: float, faces=FACES, points: int = 5, cell_modulus=None, width_modelled=1.0,
                 mirrored: bool = False):
        mesh = basis.mesh
        facets = contact_facets(mesh, length, faces)
        fb = FacetBasis(mesh, basis.elem, facets=facets, quadrature=lobatto_face_rule(points))
        nb = len(fb.basis)
        self.N = np.ascontiguousarray(np.stack([np.asarray(fb.basis[a][0]) for a in range(nb)], axis=-1))
        sd = fb.element_dofs.T   # (nf, nb) scalar dofs
        self.edofs = np.stack([3 * sd, 3 * sd + 1, 3 * sd + 2], axis=-1).reshape(len(facets), 3 * nb)
        self.W = np.asarray(fb.dx)
        self.X = np.ascontiguousarray(np.moveaxis(np.asarray(fb.global_coordinates()), 0, -1))
        on_tip = np.isclose(self.X[..., 0], length) & (self.X[..., 1] < 1.0 - 1e-12)
        self.s = np.where(on_tip, length + (1.0 - self.X[..., 1]), self.X[..., 0])
        self.z = self.X[..., 2]
        self.length = length
        self.width_modelled = float(width_modelled)
        self.mirrored = bool(mirrored)   # half model: the symmetry plane z = 0
        cm = np.ones(mesh.t.shape[1]) if cell_modulus is None else np.asarray(cell_modulus, float)
        self.modulus = np.broadcast_to(cm[np.asarray(fb.tind)][:, None], self.W.shape).copy()

    def positions(self, u: np.ndarray) -> np.ndarray:
        ue = u[self.edofs].reshape(self.edofs.shape[0], -1, 3)
        return self.X + np.einsum("fqa,fai->fqi", self.N, ue)

    def initial_history(self) -> ContactHistory:
        z = np.zeros(self.W.shape)
        return ContactHistory(z.copy(), np.zeros(self.W.shape + (3,)), self.X.copy(),
                              np.zeros(self.W.shape, dtype=bool))


class FaceContact3D(FaceContact):
    """Contact of a :class:`ContactSurface3D` with one rigid 3-D obstacle: the contact law (1), (2), residual,
    tangent, outputs. Multiplier updates and the CSR slot map are the 2-D class's."""

    def evaluate(self, u, hist: ContactHistory, lam_n, lam_t, first: bool = False) -> ContactPoints:
        st = self.settings
        S = self.surface
        x = S.positions(u)
        g, n, Hn = self.obstacle.gap(x)
        if st.bonded:
            g = g - hist.g0
        P = np.eye(3) - n[..., :, None] * n[..., None, :]
        scale = getattr(hist, "eps_scale", 1.0)    # per-point penalty factor of the 2-D solver's history, if it has one
        eps_n = st.penalty * S.modulus * scale
        eps_t = st.eps_t * S.modulus
        p_trial = lam_n - eps_n * g
        active = p_trial > 0.0 if not st.bonded else np.ones(g.shape, dtype=bool)
        p = np.where(active, p_trial, 0.0)
        near = (p_trial > -eps_n * st.tol) if first else active
        zero = np.zeros(g.shape)
        e = np.zeros(x.shape)
        if st.bonded or st.mu > 0.0:
            slip = np.einsum("fqij,fqj->fqi", P, x - hist.x_prev)
            lt = np.einsum("fqij,fqj->fqi", P, lam_t)          # the held multiplier in today's tangent plane
            tt = lt - eps_t[..., None] * slip
        if st.bonded:
            tau, stick, dmag, ratio = tt, active, np.ones(g.shape), np.ones(g.shape)
        elif st.mu > 0.0:
            tt = np.where(active[..., None], tt, 0.0)
            mag = np.linalg.norm(tt, axis=-1)
            bound = st.mu * np.maximum(lam_n, 0.0)
            has = active & (bound > 0.0)
            b = np.where(has, bound, 1.0)
            th = np.tanh(mag / b)
            e = tt / np.maximum(mag, 1e-300)[..., None]
            tmag = np.where(has, bound * th, 0.0)
            tau = tmag[..., None] * e
            dmag = np.where(has, 1.0 - th * th, 0.0)                       # dτ/d|τ_trial|
            small = mag < 1e-12 * b
            ratio = np.where(has, np.where(small, 1.0, tmag / np.maximum(mag, 1e-300)), 0.0)  # |τ|/|τ_trial|
            stick = active & (mag <= bound)
        else:
            tau, stick, dmag, ratio = np.zeros(x.shape), np.zeros_like(active), zero, zero
        cp = ContactPoints(x=x, g=g, n=n, t=e, p=p, tau=tau, active=active, stick=stick, Hn=Hn, near=near,
                           dtau=(dmag, ratio, P))
        cp.eps_scale = scale                       # the tangent's ε_N uses the same factor
        return cp

    def element_terms(self, cp: ContactPoints, want_tangent: bool):
        S, st = self.surface, self.settings
        nf, nq, nb = S.N.shape
        trac = cp.p[..., None] * cp.n + cp.tau                            # on the finger (nf, nq, 3)
        NW = S.N * (S.W / S.width_modelled)[..., None]
        re = -np.einsum("fqa,fqi->fai", NW, trac).reshape(nf, 3 * nb)
        re_abs = np.einsum("fqa,fqi->fai", np.abs(NW), np.abs(trac)).reshape(nf, 3 * nb)
        if not want_tangent:
            return re, re_abs, None
        nn = cp.n[..., :, None] * cp.n[..., None, :]
        eps_n = (st.penalty * S.modulus * getattr(cp, "eps_scale", 1.0))[..., None, None]
        D = np.where(cp.near[..., None, None], eps_n * nn - cp.p[..., None, None] * cp.Hn, 0.0)
        if st.mu > 0.0 or st.bonded:
            dmag, ratio, P = cp.dtau
            ee = cp.t[..., :, None] * cp.t[..., None, :]
            if st.bonded:
                Dt = P
            else:
                Dt = dmag[..., None, None] * ee + ratio[..., None, None] * (P - ee)
            D = D + (st.eps_t * S.modulus)[..., None, None] * Dt
        ke = np.zeros((nf, 3 * nb, 3 * nb))
        on = np.flatnonzero(np.any(D != 0.0, axis=(1, 2, 3)))     # faces with a point in (or near) contact
        if on.size:
            A = NW[on][..., :, None] * S.N[on][..., None, :]      # (f, q, a, b)
            ke[on] = np.einsum("fqab,fqij->faibj", A, D[on], optimize=True).reshape(on.size, 3 * nb, 3 * nb)
        return re, re_abs, ke

    # ------------------------------------------------------------------ outputs
    def penetration(self, cp: ContactPoints, hist: ContactHistory | None = None) -> float:
        """Largest penetration max(−g) over the active points (h); bonded: the largest |g| and tangential drift."""
        if self.settings.bonded:
            drift = 0.0
            if hist is not None:
                P = cp.dtau[2]
                drift = float(np.linalg.norm(np.einsum("fqij,fqj->fqi", P, cp.x - hist.x_prev), axis=-1).max())
            return max(float(np.abs(cp.g).max()), drift)
        return float(np.max(-cp.g[cp.active], initial=0.0))

    def resultant(self, cp: ContactPoints):
        """(normal, tangential) force vectors (3,) per unit width that the finger exerts on the obstacle
        (half model: the modelled half's force / half-width = the whole finger's force / width; its z component,
        cancelled by the mirror half, is 0)."""
        W = (self.surface.W / self.surface.width_modelled)[..., None]
        fn, ft = -(W * cp.p[..., None] * cp.n).sum(axis=(0, 1)), -(W * cp.tau).sum(axis=(0, 1))
        if self.surface.mirrored:   # the mirror half's z-force cancels this half's
            fn[2] = ft[2] = 0.0
        return fn, ft

    def patch_z(self, cp: ContactPoints):
        """(z_min, z_max) of the active points across the width (h), or None."""
        if not cp.active.any():
            return None
        z = self.surface.z[cp.active]
        return float(z.min()), float(z.max())
