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

    def matrix(self, element_matrices: list[np.ndarray]) -> sp.csr_matrix:
        vals = np.concatenate([ke.ravel()[k] for ke, k in zip(element_matrices, self.keep)])
        data = np.bincount(self.slot, weights=vals, minlength=self.nnz)
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.nfree, self.nfree))


def assemble_vector(groups: list[ElementGroup], element_vectors: list[np.ndarray], ndof: int) -> np.ndarray:
    out = np.zeros(ndof)
    for g, re in zip(groups, element_vectors):
        out += np.bincount(g.edofs.ravel(), weights=re.ravel(), minlength=ndof)
    return out
