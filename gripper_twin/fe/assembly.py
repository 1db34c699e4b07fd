"""Vectorised assembly with cached sparsity patterns and scatter maps.

scikit-fem provides the mesh, the basis values at quadrature points and the dof numbering; the element
vectors and matrices are computed here as batched array operations (see :mod:`.kinematics`) and scattered
into a CSR matrix whose pattern and scatter map are computed once per set of constrained dofs.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from skfem import CellBasis


@dataclass
class ElementGroup:
    """A set of elements sharing one constitutive law.

    dN (ne, nq, nb, d) reference shape-function gradients, W (ne, nq) quadrature weights × |J|,
    edofs (ne, d·nb) interleaved vector dofs, xq (ne, nq, d) quadrature point coordinates (d = 2 or 3; the
    cached products below are the plane-strain forms', :mod:`.forms3d` keeps its own).
    """

    elements: np.ndarray
    dN: np.ndarray
    W: np.ndarray
    edofs: np.ndarray
    xq: np.ndarray
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_elements(self) -> int:
        return len(self.elements)

    @property
    def affine(self) -> "AffineMap | None":
        """The group's :class:`AffineMap` (None if its elements are not affine or not plane)."""
        if "affine" not in self._cache:
            self._cache["affine"] = affine_map(self.dN, self.W, self.edofs)
        return self._cache["affine"]

    @property
    def dNW_rows(self) -> np.ndarray:
        """(ne, nb, nq·2): W·∂N_a/∂X_j with rows a and columns (q, j), for the residual Σ_q W P ∇N_a."""
        if "dNW_rows" not in self._cache:
            ne, nq, nb, _ = self.dN.shape
            dNW = self.dN * self.W[:, :, None, None]
            self._cache["dNW_rows"] = np.ascontiguousarray(dNW.transpose(0, 2, 1, 3).reshape(ne, nb, nq * 2))
        return self._cache["dNW_rows"]

    @property
    def dNW_rows_abs(self) -> np.ndarray:
        if "dNW_rows_abs" not in self._cache:
            self._cache["dNW_rows_abs"] = np.abs(self.dNW_rows)
        return self._cache["dNW_rows_abs"]

    @property
    def grad_products(self) -> np.ndarray:
        """(ne, nq·3, nb·nb): the reference products ∂₀N_a ∂₀N_b, ∂₁N_a ∂₁N_b, ∂₀N_a ∂₁N_b + ∂₁N_a ∂₀N_b per point,
        from which the geometric and the b-weighted parts of the tangent are contracted (:mod:`.forms`)."""
        if "grad_products" not in self._cache:
            ne, nq, nb, _ = self.dN.shape
            n0, n1 = self.dN[..., 0], self.dN[..., 1]
            p = np.empty((ne, nq, 3, nb, nb))
            p[:, :, 0] = n0[..., :, None] * n0[..., None, :]
            p[:, :, 1] = n1[..., :, None] * n1[..., None, :]
            p[:, :, 2] = n0[..., :, None] * n1[..., None, :] + n1[..., :, None] * n0[..., None, :]
            self._cache["grad_products"] = p.reshape(ne, nq * 3, nb * nb)
        return self._cache["grad_products"]


@dataclass(frozen=True)
class AffineMap:
    """The gradients of an affine (straight-sided) group as reference gradients times a 2×2 map per element:
    dN[e, q, a, J] = Σ_M R[q, a, M] T[e, M, J] (R: the gradients of the group's first element, T_e = the
    inverse Jacobian of element e times the Jacobian of the first one).

    Component-first ("structure of arrays") layouts for the kernels of :mod:`.forms`, quadrature points as
    (q, e) with the element index innermost: T (2, 2, ne) [M, J, e], g = T Tᵀ (2, 2, ne) [M, N, e],
    Wt (nq, ne) the weights, Rg (nb, 2·nq) [a, (M, q)] (kinematics and residual), Pt (nb·nb, 4·nq)
    [(a, b), (M, N, q)] = R[q, a, M] R[q, b, N] (tangent), idx (2, nb, ne) [i, a, e] the vector dofs.
    """

    T: np.ndarray
    g: np.ndarray
    Wt: np.ndarray
    Rg: np.ndarray
    Pt: np.ndarray
    idx: np.ndarray


def affine_map(dN: np.ndarray, W: np.ndarray, edofs: np.ndarray, rtol: float = 1e-13) -> AffineMap | None:
    """The :class:`AffineMap` of plane (d = 2) gradients dN (ne, nq, nb, 2), or None when they are not one
    (curved elements, 3-D, or a reconstruction error above ``rtol`` × max|dN|)."""
    ne, nq, nb, d = dN.shape
    if d != 2 or ne == 0:
        return None
    R = dN[0]                                                        # (nq, nb, 2)
    Rf = R.reshape(nq * nb, 2)
    T = np.einsum("Mr,erJ->eMJ", np.linalg.pinv(Rf), dN.reshape(ne, nq * nb, 2))
    err = np.abs(np.einsum("rM,eMJ->erJ", Rf, T) - dN.reshape(ne, nq * nb, 2)).max()
    if not err <= rtol * np.abs(dN).max():
        return None
    Ts = np.ascontiguousarray(T.transpose(1, 2, 0))                  # [M, J, e]
    g = np.einsum("MJe,NJe->MNe", Ts, Ts)
    Rg = np.ascontiguousarray(R.transpose(1, 2, 0).reshape(nb, 2 * nq))   # [a, (M, q)]
    Pt = np.einsum("qaM,qbN->abMNq", R, R).reshape(nb * nb, 4 * nq)
    idx = np.ascontiguousarray(edofs.reshape(ne, nb, 2).transpose(2, 1, 0))
    return AffineMap(T=Ts, g=g, Wt=np.ascontiguousarray(W.T), Rg=Rg, Pt=np.ascontiguousarray(Pt), idx=idx)


def make_group(basis: CellBasis, elements: np.ndarray) -> ElementGroup:
    """The group of ``elements`` of a scalar basis in d = 2 or 3 dimensions: dN (ne, nq, nb, d), W (ne, nq),
    vector dofs interleaved (node a, component i) ↦ d·a + i, edofs (ne, d·nb), xq (ne, nq, d)."""
    d = basis.mesh.dim()
    nb = len(basis.basis)
    grads = np.stack([basis.basis[a][0].grad for a in range(nb)], axis=0)  # (nb, d, NE, nq)
    dN = np.ascontiguousarray(grads[:, :, elements, :].transpose(2, 3, 0, 1))  # (ne, nq, nb, d)
    W = np.ascontiguousarray(basis.dx[elements])
    sd = basis.element_dofs[:, elements].T  # (ne, nb) scalar dofs
    edofs = np.stack([d * sd + i for i in range(d)], axis=-1).reshape(len(elements), d * nb)
    xq = np.stack([basis.mapping.F(basis.X)[c][elements] for c in range(d)], axis=-1)
    return ElementGroup(elements=elements, dN=dN, W=W, edofs=edofs, xq=xq)


class ReducedScatter:
    """CSR pattern of the stiffness restricted to free dofs, and the map element entry → CSR slot.

    ``upper=True`` keeps only the upper triangle (for symmetric solvers that read that).
    """

    def __init__(self, groups: list[ElementGroup], free_mask: np.ndarray, upper: bool = False):
        ndof = free_mask.size
        ridx = np.full(ndof, -1, dtype=np.int64)
        free = np.flatnonzero(free_mask)
        ridx[free] = np.arange(free.size)
        self.free = free
        self.nfree = free.size
        keep_list, key_list = [], []
        for g in groups:
            m = g.edofs.shape[1]
            r = ridx[g.edofs][:, :, None]
            c = ridx[g.edofs][:, None, :]
            rr = np.broadcast_to(r, (g.n_elements, m, m)).ravel()
            cc = np.broadcast_to(c, (g.n_elements, m, m)).ravel()
            keep = (rr >= 0) & (cc >= 0)
            if upper:  # the matrix is symmetric: keep the upper triangle only
                keep &= rr <= cc
            keep_list.append(keep)
            key_list.append(rr[keep] * self.nfree + cc[keep])
        self.keep = keep_list
        keys = np.concatenate(key_list)
        uniq, inv = np.unique(keys, return_inverse=True)
        self.slot = inv
        rows = uniq // self.nfree
        self.indices = (uniq % self.nfree).astype(np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=self.nfree))]).astype(np.int32)
        self.nnz = uniq.size
        self.upper = upper
        self._offsets: dict = {}

    def _values(self, i: int, ke: np.ndarray) -> np.ndarray:
        """The kept entries of group ``i``'s element matrices, in the order of the standard layout (ne, m, m).

        ``ke``: that layout, contiguous, or any axis permutation of a contiguous array with the logical shape
        (ne, m, m) or (ne, nb, d, nb, d) (the kernels of :mod:`.forms` return such views to avoid a copy):
        then the entries are gathered from its storage by offsets computed once per layout."""
        keep = self.keep[i]
        if ke.flags.c_contiguous:
            return ke.reshape(-1)[keep]
        key = (i, ke.shape, ke.strides)
        off = self._offsets.get(key)
        if off is None:
            idx = np.unravel_index(np.flatnonzero(keep), ke.shape)
            off = sum(j * (st // ke.itemsize) for j, st in zip(idx, ke.strides))
            if ke.size != keep.size or min(ke.strides) <= 0 or off.max() >= ke.size:
                raise ValueError("ReducedScatter: element matrices must be a permuted view of a contiguous array")
            self._offsets[key] = off
        flat = np.lib.stride_tricks.as_strided(ke, shape=(ke.size,), strides=(ke.itemsize,))
        return flat[off]

    def matrix(self, element_matrices: list[np.ndarray]) -> sp.csr_matrix:
        vals = np.concatenate([self._values(i, ke) for i, ke in enumerate(element_matrices)])
        data = np.bincount(self.slot, weights=vals, minlength=self.nnz)
        K = sp.csr_matrix((data, self.indices, self.indptr), shape=(self.nfree, self.nfree))
        K.has_sorted_indices = True   # by construction (sorted keys): spares the O(nnz) check of sort_indices()
        return K


def assemble_vector(groups: list[ElementGroup], element_vectors: list[np.ndarray], ndof: int) -> np.ndarray:
    out = np.zeros(ndof)
    for g, re in zip(groups, element_vectors):
        out += np.bincount(g.edofs.ravel(), weights=re.ravel(), minlength=ndof)
    return out
