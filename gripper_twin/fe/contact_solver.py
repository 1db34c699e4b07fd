"""The 2-D cantilever with a rigid obstacle: Newton on the contact residual, Uzawa augmentations per load step.

:class:`ContactCantilever` is a :class:`~.solver.Cantilever` whose assemble callback
(:meth:`residual_and_tangent`) adds the contact residual and tangent of :mod:`.contact`, and whose
:meth:`solve_step` wraps the plain step in the augmented-Lagrangian loop: solve with the multipliers held,
update them (λ ← p, τ), repeat until the penetration tolerance is met (:mod:`.contact`, module doc). The
load stepping (step cuts on failure) is the solver's own: a step whose augmentations do not converge is a
:class:`~.solver.StepFailure` whose reason names the contact (obstacle, active points, penetration), so the
solver's refusal (ConvergenceError) names it too. Contact is switched on and off with ``enabled`` (the
finger is programmed without the object, then the object is placed). The linear solver is the model's ("auto":
PARDISO when MKL is found). Contact runs used SuperLU until the MKL thread-count fix of the linear solver (a
factorisation with another thread count than its analysis crashed PARDISO); re-checked since: six objects on one
reused solver and the paper-finger grip with PARDISO give the SuperLU forces to 13 digits, no crash, in 0.45–0.71×
the time (``python -m gripper_twin.bench.contact pardiso``; measured in separate processes, machine shared).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import ParameterError
from .contact import ContactHistory, ContactPoints, ContactSettings, ContactSurface, FaceContact
from .params import Model
from .solver import NOISE_FACTOR, Cantilever, SolverState, StepFailure

#: the largest factor by which an overshooting point's normal penalty is raised (×4 per overshoot)
MAX_PENALTY_SCALE = 1024.0


@dataclass
class ContactSolverState(SolverState):
    """A converged state with the contact history of its face points and the contact law evaluated there."""

    contact: ContactHistory | None = None
    points: ContactPoints | None = None
    uzawa: int = 0
    active_changes: int = 0
    jump: str = ""              # a contact jump accepted at the jump floor (a snap of the path), else ""

    def copy(self) -> "ContactSolverState":
        return ContactSolverState(self.u.copy(), self.niti.copy(), self.load,
                                  None if self.contact is None else self.contact.copy(), self.points,
                                  self.uzawa, self.active_changes, self.jump)


class ContactCantilever(Cantilever):
    """Cantilever + one rigid obstacle touching its top (MAE) face and end face."""

    _segment = None                 # (nominal steps, fraction reached) of the running segment: the jump floor

    def __init__(self, model=None, obstacle=None, settings: ContactSettings | None = None):
        model = model or Model()
        super().__init__(model)
        self.contact_settings = settings or ContactSettings()
        G_cell = np.ones(self.mesh.t.shape[1])
        if self.g_niti.n_elements:  # the NiTi cells: martensite shear modulus (the softer phase)
            p = self.model.niti
            G_cell[self.g_niti.elements] = p.E_M / (2.0 * (1.0 + p.nu))
        surface = ContactSurface(self.mesh, self.model.solver.order, self.model.geometry.length,
                                 self.contact_settings.faces, self.contact_settings.points, G_cell)
        self.contact = FaceContact(surface, None, self.contact_settings)
        self.set_obstacle(obstacle)
        self._ctx = None            # (history, λ_N, λ_T, assemblies so far) held during one Newton solve
        self.contact_log: list[dict] = []

    def set_obstacle(self, obstacle):
        self.contact.obstacle = obstacle
        self.enabled = obstacle is not None

    def check_placement(self):
        """Refuse (ParameterError) an obstacle that overlaps the clamped end of the contact faces: those points
        cannot move out of it, so no load step could meet the penetration tolerance (measured: 12 step cuts, then
        the augmented Lagrangian's refusal at zero load). Called when a run starts (:meth:`with_history`)."""
        obstacle = self.contact.obstacle
        if obstacle is None:
            return
        sf = self.contact.surface
        clamped = np.isclose(sf.X[..., 0], 0.0)
        if clamped.any():
            g = obstacle.gap(sf.X[clamped])[0]
            if float(g.min()) < -self.contact_settings.tol:
                what = obstacle.describe() if hasattr(obstacle, "describe") else repr(obstacle)
                raise ParameterError(f"object {what} overlaps the clamped end of the finger by {-float(g.min()):.3g} h "
                                     "(a clamped face point lies inside it): a body wedged into the clamp cannot be "
                                     "pushed out by the finger; place it at a gap from the clamped face (x > 0)")

    def constraints(self, seg, u_start):
        """The solver's constraints of ``seg``; also starts the segment's step bookkeeping for the jump control."""
        self._segment = None if seg is None else [int(seg.steps), 0.0]
        return super().constraints(seg, u_start)

    def _jump(self, hist, cp, x_start) -> str:
        """What jumped in the step from the converged contact ``hist`` to ``cp`` ('' if nothing): all contact
        lost, the force centroid moved by more than ``jump_s`` along the face, or a point that presses at the end
        moved by more than ``jump_s`` from ``x_start`` (its position at the step's start)."""
        cs = self.contact_settings
        if cs.bonded or cs.jump_cuts == 0:
            return ""
        f0, s0 = self.contact.centroid(hist.lam_n)
        f1, s1 = self.contact.centroid(cp.p)
        if f0 > 0.0 and f1 == 0.0:
            return f"all contact lost (the patch at s = {s0:.3g} h released)"
        if s0 is not None and s1 is not None and abs(s1 - s0) > cs.jump_s:
            return f"the force centroid moved from s = {s0:.3g} to {s1:.3g} h"
        pressed = cp.p > 0.0
        if pressed.any():  # a point pressing at the end that moved more than jump_s: it may have passed round (or
            # through) the obstacle within the step, e.g. onto the end face, without any intermediate contact
            moved = np.linalg.norm(cp.x[pressed] - x_start[pressed], axis=-1)
            if float(moved.max()) > cs.jump_s:
                return (f"a face point that presses at the step's end (s = {float(self.contact.surface.s[pressed][moved.argmax()]):.3g}"
                        f" h) moved {float(moved.max()):.3g} h within it")
        return ""

    def _jump_list(self) -> list[str]:
        """The jumps accepted at the floor since the last recorded step (created on first use: subclasses such as
        the 3-D contact finger set up their own state)."""
        if "_jumps" not in self.__dict__:
            self._jumps = []
        return self._jumps

    def _at_jump_floor(self, s: float) -> bool:
        """Whether the step ending at segment fraction ``s`` is at most 2^-jump_cuts of the nominal step."""
        if self._segment is None:
            return True
        n, s_done = self._segment
        ds = s - s_done if s > s_done else s
        return ds <= (1.0 + 1e-9) / (n * 2.0 ** self.contact_settings.jump_cuts)

    def initial_state(self) -> ContactSolverState:
        s = super().initial_state()
        return self.with_history(s)

    def with_history(self, s: SolverState) -> ContactSolverState:
        """``s`` as a ContactSolverState with an untouched contact history (x_prev = its current face positions)."""
        self.check_placement()
        h = self.contact.surface.initial_history()
        h.x_prev = self.contact.surface.positions(s.u)
        if self.contact_settings.bonded and self.contact.obstacle is not None:
            h.g0 = self.contact.obstacle.gap(h.x_prev)[0]
        return ContactSolverState(s.u.copy(), s.niti.copy(), s.load, h)

    # ------------------------------------------------------------------ the assemble callback
    def residual_and_tangent(self, u, laws, f_ext, scatter, want_noise: bool = True):
        r, K, diag = super().residual_and_tangent(u, laws, f_ext, scatter, want_noise)
        if r is None or not self.enabled or self._ctx is None:
            return r, K, diag
        hist, lam_n, lam_t, calls = self._ctx
        self._ctx = (hist, lam_n, lam_t, calls + 1)
        cp, absn = self.contact.add_to(u, hist, lam_n, lam_t, r, K, scatter, self.ndof, first=calls == 0)
        if not np.all(np.isfinite(cp.g)):
            return r * np.nan, K, diag  # Newton reports a non-finite residual
        if want_noise:
            diag["noise"] += NOISE_FACTOR * np.finfo(float).eps * absn
        return r, K, diag

    # ------------------------------------------------------------------ one load step
    def solve_step(self, a, load, c, s, predictor=None):
        if not self.enabled:
            st, info = super().solve_step(a, load, c, s, predictor)
            return self._wrap(st, a), info
        cs = self.contact_settings
        hist = a.contact if isinstance(a, ContactSolverState) and a.contact is not None else self.with_history(a).contact
        lam_n, lam_t = hist.lam_n.copy(), hist.lam_t.copy()
        pred, prev_active, changes, newton_its = predictor, hist.active, 0, 0
        touched = hist.active.copy()
        x_start = hist.x_prev if not cs.bonded else self.contact.surface.positions(a.u)
        cp, pen, g_last = None, 0.0, None
        for k in range(cs.max_uzawa):
            self._ctx = (hist, lam_n, lam_t, 0)
            try:
                base, info = super().solve_step(a, load, c, s, pred)
            except StepFailure as f:
                raise StepFailure(f"{f.reason} ({self._describe(cp, pen, k)})", f.history, f.where,
                                  f.min_stretch) from None
            finally:
                self._ctx = None
            newton_its += info["iterations"]
            cp = self.contact.evaluate(base.u, hist, lam_n, lam_t)
            pen = max(self.contact.penetration(cp, hist), self.contact.separation(cp))
            changes += int(np.count_nonzero(cp.active != prev_active))
            prev_active = cp.active
            settled = True
            if cs.mu > 0.0:  # the slip bound uses λ_N: the multipliers must have settled too
                scale = max(float(cp.p.max(initial=0.0)), 1e-12)
                dl = max(float(np.max(np.abs(cp.p - lam_n), initial=0.0)) * cs.mu,
                         float(np.max(np.abs(cp.tau - lam_t), initial=0.0)))
                settled = dl <= 1e-3 * scale
            if pen <= cs.tol and settled:
                jump = self._jump(hist, cp, x_start)
                if jump and not self._at_jump_floor(s):
                    raise StepFailure(f"contact with {self._obstacle_text()}: {jump} within one load step (the step is "
                                      "cut to follow the path)", [], None)
                if self._segment is not None:
                    self._segment[1] = s
                if jump:
                    self._jump_list().append(f"H = {load.H:.4g}: {jump}")
                info = dict(info, iterations=newton_its, uzawa=k + 1)
                new_hist = ContactHistory(cp.p.copy(), cp.tau.copy(),
                                          hist.x_prev if cs.bonded else cp.x.copy(),  # a tie holds its placement
                                          cp.active.copy(), hist.g0, hist.eps_scale)
                return ContactSolverState(base.u, base.niti, base.load, new_hist, cp, k + 1, changes, jump), info
            lam_n, lam_t = cp.p.copy(), cp.tau.copy()
            if not cs.bonded:
                # a pressed point whose gap changed sign beyond the tolerance since the last augmentation: the
                # update overshot (the finger's response there is softening, e.g. a corner sliding on a cylinder
                # toward a limit point, and λ ← p then oscillates with a factor near −1): stiffen its penalty
                if g_last is not None:
                    over = (cp.p > 0.0) & (g_last * cp.g < 0.0) & (np.abs(cp.g) > cs.tol)
                    if over.any():
                        sc = np.broadcast_to(np.asarray(hist.eps_scale, float), cp.g.shape).copy()
                        sc[over] = np.minimum(sc[over] * 4.0, MAX_PENALTY_SCALE)
                        hist = replace(hist, eps_scale=sc)
                g_last = cp.g
            if cs.mu > 0.0 and not cs.bonded:
                # a point that first touches within this step sticks from where it touched (the solve
                # without its friction let it slide), not from its position at the step start
                new = cp.active & ~touched
                if new.any():
                    hist = ContactHistory(hist.lam_n, hist.lam_t, np.where(new[..., None], cp.x, hist.x_prev),
                                          hist.active, hist.g0, hist.eps_scale)
                    touched = touched | new
            pred = base.u
        raise StepFailure(f"contact with {self._obstacle_text()}: the augmented Lagrangian did not meet the "
                          f"penetration / separation tolerance {cs.tol:.3g} h in {cs.max_uzawa} augmentations "
                          f"({self._describe(cp, pen, cs.max_uzawa)})", [], None)

    def _wrap(self, st: SolverState, a) -> ContactSolverState:
        h = a.contact if isinstance(a, ContactSolverState) and a.contact is not None else None
        out = self.with_history(st)
        if h is not None:  # contact off: no force, the points follow the finger
            out.contact.lam_n[:] = 0.0
            out.contact.lam_t[:] = 0.0
        return out

    def _obstacle_text(self) -> str:
        o = self.contact.obstacle
        return o.describe() if hasattr(o, "describe") else repr(o)

    def _describe(self, cp, pen, k) -> str:
        n_act = int(cp.active.sum()) if cp is not None else 0
        return (f"contact with {self._obstacle_text()}: {n_act} active face points, penetration or separation "
                f"{pen:.3g} h after {k} augmentations")

    def record(self, state, stage, step, info, cuts):
        rec = super().record(state, stage, step, info, cuts)
        cp = getattr(state, "points", None)
        entry = {"stage": stage, "step": step, "H": state.load.H, "uzawa": getattr(state, "uzawa", 0),
                 "newton_iterations": info["iterations"], "cuts": cuts,
                 "active_changes": getattr(state, "active_changes", 0), "jumps": list(self._jump_list())}
        self._jump_list().clear()
        if cp is not None and self.enabled:
            fn, ft = self.contact.resultant(cp)
            entry.update(force_normal=fn, force_tangential=ft, patch=self.contact.patch(cp),
                         penetration=self.contact.penetration(cp), active_points=int(cp.active.sum()),
                         sticking_points=int(cp.stick.sum()), profile=self.contact.pressure_profile(cp))
        else:
            z = np.zeros(2)
            entry.update(force_normal=z, force_tangential=z, patch=None, penetration=0.0, active_points=0,
                         sticking_points=0, profile=None)
        self.contact_log.append(entry)
        return rec
