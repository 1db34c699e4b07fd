"""Element residuals and tangents of the variational equation (7)/(8), batched over a group of elements.

Internal virtual work ∫ S : δE dV (total Lagrangian, plane strain) with the consistent tangent
    K = ∫ Bᵀ D B dV + ∫ ∇N S ∇Nᵀ dV (geometric part),
plus, for the finite-rotation magnetic option, the energy W(θ(F)) of :mod:`.mae`.
The paper's linear magnetic term is a dead load (a constant vector, :func:`magnetic_couple_vector`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kinematics as kin
from . import mae
from .assembly import ElementGroup


@dataclass
class Hooke:
    """S = λ tr(E) g + 2G E + S0 with per-quadrature-point λ, G (ne, nq) and prestress S0 (ne, nq, 3)."""

    lam: np.ndarray
    G: np.ndarray
    S0: np.ndarray | None = None


@dataclass
class NeoHooke:
    lam: float
    G: float


@dataclass
class PolarMagnet:
    """Magnetic energy with the magnetization rotated by the polar rotation of F (dimensionless Mr, H)."""

    Mr: float
    Hx: float
    Hy: float


@dataclass
class Kinematics:
    F: np.ndarray
    E: np.ndarray
    detF: np.ndarray


def group_kinematics(g: ElementGroup, u: np.ndarray) -> Kinematics:
    ue = u[g.edofs].reshape(g.n_elements, -1, 2)
    Hu = kin.displacement_gradient(ue, g.dN)
    F = kin.deformation_gradient(Hu)
    return Kinematics(F=F, E=kin.green_lagrange(Hu), detF=kin.det2(F))


def stress_and_tangent(law, k: Kinematics):
    """(S_voigt, S33, D) at the quadrature points for a constitutive law record."""
    if isinstance(law, Hooke):
        S, S33 = mae.svk_stress(k.E, law.lam, law.G)
        if law.S0 is not None:
            S = S + law.S0[..., :3]
        return S, S33, mae.hooke_voigt_tangent(law.lam, law.G)
    if isinstance(law, NeoHooke):
        return mae.neohooke_stress_tangent(k.F, law.lam, law.G)
    raise TypeError(f"unknown law {law!r}")


def element_residual_tangent(g: ElementGroup, k: Kinematics, law, magnet: PolarMagnet | None = None,
                             want_tangent: bool = True):
    """((residual, |terms|) element vectors (ne, m), tangent matrices (ne, m, m) or None).

    |terms| = Σ_q W |B|ᵀ|S| bounds the magnitude of what the residual sums, so eps·|terms| is its
    round-off floor.
    """
    S, _, D = stress_and_tangent(law, k)
    B = kin.strain_matrix(k.F, g.dN)                      # (ne, nq, 3, m)
    BW = B * g.W[:, :, None, None]
    ne, nq, _, m = B.shape
    BWf = BW.reshape(ne, nq * 3, m)
    re = np.matmul(S.reshape(ne, 1, nq * 3), BWf)[:, 0, :]
    # size of the summed terms, for the residual's round-off floor
    re_abs = np.matmul(np.abs(S).reshape(ne, 1, nq * 3), np.abs(BWf))[:, 0, :]
    if magnet is not None:
        Ga, Gb = kin.rotation_gradients(g.dN)
        Wa, Wb, Waa, Wab, Wbb = mae.polar_magnetic_energy_derivatives(k.F, magnet.Mr, magnet.Hx, magnet.Hy)
        re += np.einsum("eqm,eq->em", Ga, Wa * g.W) + np.einsum("eqm,eq->em", Gb, Wb * g.W)
    if not want_tangent:
        return (re, re_abs), None
    DB = D @ B
    ke = np.matmul(BW.reshape(ne, nq * 3, m).transpose(0, 2, 1), DB.reshape(ne, nq * 3, m))
    # geometric stiffness: Σ_q W ∇N_a · S · ∇N_b, on both components
    S2 = np.empty(S.shape[:2] + (2, 2))
    S2[..., 0, 0], S2[..., 1, 1] = S[..., 0], S[..., 1]
    S2[..., 0, 1] = S2[..., 1, 0] = S[..., 2]
    nb = m // 2
    SN = np.einsum("eqjl,eqbl->eqjb", S2, g.dN)            # (ne, nq, 2, nb)
    dNW = g.dN * g.W[:, :, None, None]
    kg = np.matmul(dNW.transpose(0, 2, 1, 3).reshape(ne, nb, nq * 2), SN.reshape(ne, nq * 2, nb))
    ke4 = ke.reshape(ne, nb, 2, nb, 2)
    ke4[:, :, 0, :, 0] += kg
    ke4[:, :, 1, :, 1] += kg
    if magnet is not None:
        GaW = Ga * g.W[..., None]
        GbW = Gb * g.W[..., None]
        ke += np.einsum("eqm,eqn->emn", GaW * Waa[..., None], Ga)
        ke += np.einsum("eqm,eqn->emn", GbW * Wbb[..., None], Gb)
        cross = np.einsum("eqm,eqn->emn", GaW * Wab[..., None], Gb)
        ke += cross + cross.transpose(0, 2, 1)
    return (re, re_abs), ke


def magnetic_couple_vector(g: ElementGroup, ndof: int) -> np.ndarray:
    """∫ δω dV over the group, ω = ½(∂u_y/∂x − ∂u_x/∂y): the paper's −∫ δR·M_r·H0 dV per unit M̄r·H̄0,y.

    With R = g + ½(∇uᵀ − ∇u) the magnetic term is linear in u (a dead body couple c = M̄r·H̄_y).
    """
    ne = g.n_elements
    nb = g.dN.shape[2]
    fe = np.empty((ne, nb, 2))
    fe[..., 0] = -0.5 * np.einsum("eqa,eq->ea", g.dN[..., 1], g.W)
    fe[..., 1] = 0.5 * np.einsum("eqa,eq->ea", g.dN[..., 0], g.W)
    return np.bincount(g.edofs.ravel(), weights=fe.ravel(), minlength=ndof)
