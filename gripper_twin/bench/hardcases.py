"""The hard-case matrix of the FE solver: difficult inputs, each with the physics it must reproduce.

Each case (a :class:`~.hardcase_harness.HardCase`) is data: a :class:`~gripper_twin.fe.params.Model`, a
:class:`~gripper_twin.fe.program.Program`, what outcome to expect ("converge", "refuse" or "either"),
companion runs it is compared with, and a physics check (symmetry, monotone trends, analytic limits, recovery
on heating). :func:`hard_cases` builds the matrix at a :class:`Resolution`; the harness that runs and judges
the cases is :mod:`.hardcase_harness` (its names are re-exported here).

Units are the model's (lengths in h, field in sqrt(G_MAE/mu0), temperatures in K). ``quick`` uses small meshes
(seconds per case, for the test suite); ``full`` uses the paper mesh level ("default").

CLI: ``gripper-twin bench hardcases [--quick] [--json OUT] [--only NAME ...]`` (:mod:`gripper_twin.cli.bench`).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import ParameterError
from ..fe import analytic
from ..fe.mesh import MeshSpec
from ..fe.params import Geometry, MAEParams, Model, NiTiParams, SolverSettings
from ..fe.program import THETA_COLD, THETA_HOT, LoadState, Program, Segment, paper_program
from .hardcase_harness import (Check, Context, HardCase, Outcome, RefRefused, Row, execute, finite_problems,  # noqa: F401
                               markdown_table, refusal_problems, run_case, run_cases)

__all__ = ["Resolution", "QUICK", "FULL", "FINE_CORNER", "Check", "HardCase", "Row", "hard_cases", "select", "run_case",
           "run_cases", "execute", "markdown_table"]


# ------------------------------------------------------------------------------------------ resolutions

@dataclass(frozen=True)
class Resolution:
    """How finely the matrix is run. ``steps``/``field_steps``: load steps of the paper program's temperature
    stages and field ramps; ``roll_steps``: steps of the large-field ramps; ``cycles``: heating cycles;
    ``slow_refusals``: include the refusals that spend the whole step-cutting budget (tens of seconds)."""

    name: str
    mesh: object
    steps: int
    field_steps: int
    roll_steps: int
    cycles: int
    cycle_mesh: object
    slow_refusals: bool = True


QUICK = Resolution("quick", mesh=(12, 2, 3), steps=10, field_steps=2, roll_steps=40, cycles=20, cycle_mesh=(8, 2, 2),
                   slow_refusals=False)
FULL = Resolution("full", mesh="default", steps=10, field_steps=10, roll_steps=40, cycles=20, cycle_mesh="default")

#: The corner mesh on which the St Venant–Kirchhoff MAE turns an element inside out at the top clamped corner
#: (0, 1) during cooling (paper program, h_N = 0.1): strong grading toward the clamp and small MAE cells up to
#: the top surface. Found by refining the corner until det F <= 0 appeared (see NOTES, SVK instability).
FINE_CORNER = MeshSpec(nx=20, nN=2, nM=12, size_ratio=1.2, clamp_grading=80.0)


# ------------------------------------------------------------------------------------------ helpers for checks

def _rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def _stage(res, name):
    return res.stages[name]


def _unwrapped_rotation_deg(res, segment=None):
    rot = np.degrees(np.unwrap([r.tip_rotation for r in res.history]))
    if segment is None:
        return rot
    return rot[[i for i, r in enumerate(res.history) if r.stage == segment]]


def _nondecreasing(x, tol=1e-9):
    x = np.asarray(x, dtype=float)
    return bool(np.all(np.diff(x) >= -tol * max(1.0, float(np.abs(x).max(initial=0.0)))))


@functools.lru_cache(maxsize=None)
def _elastica_uy(length: float, c: float, lam: float):
    """Tip deflection of the pure-MAE hard-magnetic elastica (plane strain), α = c·A·L²/EI."""
    E, nu = analytic.mae_young_poisson(lam)
    EI, _ = analytic.bilayer_bending_stiffness(0.0, 1.0, 0.3, E, nu)
    _, y, th = analytic.magnetic_elastica(c * 1.0 * length ** 2 / EI)
    return y * length, th


def _recovered(res, stage, tol=1e-6):
    r = _stage(res, stage)
    d = math.hypot(r.tip_ux, r.tip_uy)
    return Check(f"recovers on heating ({stage})", d <= tol and r.mean_phase_fraction == 0.0,
                 f"|tip| = {d:.1e} h, mean phi = {r.mean_phase_fraction:g}")


# ------------------------------------------------------------------------------------------ the matrix

def hard_cases(res: Resolution = QUICK) -> list[HardCase]:
    """The hard-case matrix at a resolution (see the module docstring)."""
    S = SolverSettings(mesh=res.mesh)

    def model(h_N=0.1, law="svk", magnetization="linear", lam=100.0, kappa=0.0, solver=S):
        return Model(geometry=Geometry(h_N=h_N), niti=NiTiParams(kappa=kappa),
                     mae=MAEParams(law=law, magnetization=magnetization, lam=lam), solver=solver)

    def pp(**kw):
        kw.setdefault("steps", res.steps)
        kw.setdefault("field_steps", res.field_steps)
        return paper_program(**kw)

    paper = (model(), pp())
    cases: list[HardCase] = []

    # ---------------------------------------------------------------- NiTi thickness extremes
    def chk_thin(ctx):
        r = ctx.res
        on, cooled, off = (r.stages[k].tip_uy for k in ("field_on", "cooled", "field_off"))
        on0 = ctx.ref("h_N=0").stages["field_on"].tip_uy
        on1 = ctx.ref("h_N=0.1").stages["field_on"].tip_uy
        return [Check("u_y(h_N=0.1) < u_y(0.005) < u_y(0) in the field", on1 < on < on0,
                      f"field_on {on1:.4f} < {on:.4f} < {on0:.4f}"),
                Check("0 < residual < cooled", 0.0 < off < cooled, f"residual {off:.4f}, cooled {cooled:.4f}"),
                Check("fully martensitic after cooling", r.stages["cooled"].mean_phase_fraction == 1.0),
                _recovered(r, "heated")]

    cases.append(HardCase("niti_thin_0.005", "NiTi layer 0.005 h thick (aspect ratio of its cells ~ 100-300)",
                          model(h_N=0.005), pp(heat=True), check=chk_thin,
                          refs=(("h_N=0", (model(h_N=0.0), pp())), ("h_N=0.1", paper))))

    def chk_thick(ctx):
        r = ctx.res
        E, nu = analytic.mae_young_poisson(100.0)
        p = NiTiParams()
        eb = analytic.composite_beam_tip_deflection_under_couple(10.0, 0.275 * 0.1, 0.9, p.E_A, p.nu, E, nu)
        on, cooled, off = (r.stages[k].tip_uy for k in ("field_on", "cooled", "field_off"))
        return [Check("field_on = Euler-Bernoulli composite beam within 5 %", _rel(on, eb) < 0.05,
                      f"u_y {on:.4e} vs beam {eb:.4e}"),
                Check("0 < residual < cooled", 0.0 < off < cooled, f"residual {off:.3e}, cooled {cooled:.3e}"),
                _recovered(r, "heated")]

    cases.append(HardCase("niti_thick_0.9", "NiTi 0.9 h thick: MAE only 0.1 h, stiffness ratio ~1e5 across the section",
                          model(h_N=0.9), pp(heat=True), check=chk_thick))

    def chk_zero(ctx):
        r = ctx.res
        on = r.stages["field_on"]
        ey, eth = _elastica_uy(10.0, 0.275 * 0.1, 100.0)
        return [Check("field_on = hard-magnetic elastica within 3 %", _rel(on.tip_uy, ey) < 0.03,
                      f"u_y {on.tip_uy:.4f} vs elastica {ey:.4f}, rotation {math.degrees(on.tip_rotation):.1f} vs {math.degrees(eth):.1f} deg"),
                Check("cooling changes nothing without NiTi (1e-7)", _rel(r.stages["cooled"].tip_uy, on.tip_uy) <= 1e-7,
                      f"cooled - field_on = {r.stages['cooled'].tip_uy - on.tip_uy:.1e}"),
                Check("no residual deflection without NiTi", abs(r.stages["field_off"].tip_uy) <= 1e-8,
                      f"field_off u_y = {r.stages['field_off'].tip_uy:.1e}"),
                _recovered(r, "heated")]

    cases.append(HardCase("niti_zero", "h_N = 0: pure MAE, no NiTi elements, temperature stages are no-ops",
                          model(h_N=0.0), pp(heat=True), check=chk_zero))

    # ---------------------------------------------------------------- large fields and rotations
    def field_ramp(H, steps, rotate_to=None, rotate_steps=36):
        segs = [Segment("field_on", steps, H=H)]
        if rotate_to is not None:
            segs.append(Segment("rotate", rotate_steps, field_angle=rotate_to))
        return Program(tuple(segs), LoadState(H=0.0, field_angle=90.0, Theta=THETA_HOT))

    def chk_saturation(ctx, pure_mae):
        r = ctx.res
        rot = _unwrapped_rotation_deg(r)
        uy = [h.tip_uy for h in r.history]
        out = [Check("tip rotation increases with H", _nondecreasing(rot), f"final {rot[-1]:.2f} deg"),
               Check("u_y increases with H", _nondecreasing(uy)),
               Check("rotation stays below 90 deg (linearised couple ~ cos theta)", rot.max() < 90.0,
                     f"max {rot.max():.3f} deg")]
        if pure_mae:  # alpha ~ 83: the elastica's tip rotation is 89.98 deg
            out.append(Check("pure MAE saturates near 90 deg", rot[-1] > 89.0))
        if "pure" in ctx.outcomes:
            pure = ctx.ref("pure").stages["field_on"].tip_uy
            out.append(Check("thin NiTi deflects less than pure MAE", r.stages["field_on"].tip_uy < pure,
                             f"{r.stages['field_on'].tip_uy:.4f} < {pure:.4f}"))
        return out

    def refusal_beyond_svk_limit(err, outcome):
        lam = outcome.min_stretch[-1] if outcome.min_stretch else math.nan
        return [Check("SVK refuses only past its stability limit (min stretch < 1/sqrt(3))", lam < 1.0 / math.sqrt(3.0),
                      f"last converged min MAE stretch {lam:.3f}")]

    def chk_linear_saturation(ctx):
        return chk_saturation(ctx, pure_mae=ctx.res.model.geometry.h_N == 0.0)

    big = field_ramp(1.0, res.roll_steps)
    cases.append(HardCase("large_field_H1_neohooke", "pure MAE, H 0 -> 1 (alpha ~ 83): tip rotation -> 90 deg",
                          model(h_N=0.0, law="neohooke"), big, check=chk_linear_saturation))
    cases.append(HardCase("large_field_H1_svk", "same with the paper's SVK MAE: compressive stretch at the clamp "
                          "falls below 1/sqrt(3), where SVK loses stability", model(h_N=0.0), big, expect="either",
                          check=chk_linear_saturation, refusal=refusal_beyond_svk_limit))
    cases.append(HardCase("large_field_H1_thin_niti", "h_N = 0.02 in austenite, neo-Hookean MAE, H 0 -> 1",
                          model(h_N=0.02, law="neohooke"), big, check=chk_linear_saturation,
                          refs=(("pure", (model(h_N=0.0, law="neohooke"), big)),)))
    cases.append(HardCase("large_field_H1_thin_niti_svk", "h_N = 0.02 in austenite, SVK MAE, H 0 -> 1",
                          model(h_N=0.02), big, expect="either", check=chk_linear_saturation,
                          refusal=refusal_beyond_svk_limit))

    def chk_roll(target):
        def chk(ctx):
            r = ctx.res
            rot = _unwrapped_rotation_deg(r)
            rseg = _unwrapped_rotation_deg(r, "rotate")
            lag = target - rot[-1]
            return [Check(f"tip rotation passes {90 if target <= 180 else 180} deg", rot.max() > (90.0 if target <= 180 else 180.0),
                          f"final {rot[-1]:.1f} deg for a field at {target:g} deg"),
                    Check("rotation follows the field monotonically", _nondecreasing(rseg)),
                    Check("tip lags the field by 0..20 deg", 0.0 <= lag <= 20.0, f"lag {lag:.1f} deg")]
        return chk

    for target, name in ((180.0, "roll_past_90"), (225.0, "roll_past_180")):
        prog = field_ramp(0.5, res.roll_steps // 2, rotate_to=target)
        cases.append(HardCase(f"{name}_neohooke", f"pure MAE, polar magnetisation, H = 0.5, field turned 90 -> {target:g} deg",
                              model(h_N=0.0, law="neohooke", magnetization="polar"), prog, check=chk_roll(target)))

    def refusal_after_180(err, outcome):
        rot = float(np.degrees(np.unwrap(outcome.rotations)).max()) if outcome.rotations else math.nan
        return [Check("refuses only after rolling past 180 deg (snap-through of the curled beam)", rot > 180.0,
                      f"last converged tip rotation {rot:.1f} deg, field at {err.load.get('field_angle', math.nan):.1f} deg")]

    cases.append(HardCase("roll_to_270_neohooke", "field turned on to 270 deg: the clamp's magnetisation (+x) faces a field "
                          "150+ deg away, the curled beam may snap (limit point under load control)",
                          model(h_N=0.0, law="neohooke", magnetization="polar"),
                          field_ramp(0.5, res.roll_steps // 2, rotate_to=270.0), expect="either", check=chk_roll(270.0),
                          refusal=refusal_after_180))
    if res.slow_refusals:
        cases.append(HardCase("roll_past_90_svk", "same as roll_past_90 with the SVK MAE (compressive stretch < 0.5)",
                              model(h_N=0.0, magnetization="polar"), field_ramp(0.5, res.roll_steps // 2, rotate_to=180.0),
                              expect="either", check=chk_roll(180.0), refusal=refusal_beyond_svk_limit))

    # ---------------------------------------------------------------- reversed fields
    Sx = replace(S, pattern="x")

    def chk_mirror(ctx):
        a, b = ctx.ref("+H"), ctx.res
        scale = max(abs(h.tip_uy) for h in a.history)
        duy = max(abs(x.tip_uy + y.tip_uy) for x, y in zip(a.history, b.history))
        dux = max(abs(x.tip_ux - y.tip_ux) for x, y in zip(a.history, b.history))
        drot = max(abs(x.tip_rotation + y.tip_rotation) for x, y in zip(a.history, b.history))
        return [Check("u_y(-H) = -u_y(H) at every step", duy <= 1e-8 * scale, f"max |u_y(-H) + u_y(H)| = {duy:.1e}"),
                Check("u_x(-H) = u_x(H), rotation antisymmetric", dux <= 1e-8 * scale and drot <= 1e-8,
                      f"{dux:.1e}, {drot:.1e}")]

    cases.append(HardCase("reversed_field_mirror", "h_N = 0, field -0.1 on the mirror-symmetric ('x') mesh",
                          model(h_N=0.0, solver=Sx), pp(H=-0.1), check=chk_mirror,
                          refs=(("+H", (model(h_N=0.0, solver=Sx), pp(H=0.1))),)))

    def chk_reversed_bilayer(ctx):
        a, b = ctx.ref("+H"), ctx.res
        out = []
        for k in ("field_on", "cooled", "field_off"):
            up, dn = a.stages[k].tip_uy, b.stages[k].tip_uy
            out.append(Check(f"{k}: opposite sign, similar size", up > 0 > dn and 0.5 < -dn / up < 2.0,
                             f"{k} {dn:.4f} vs {up:.4f}"))
        return out

    cases.append(HardCase("reversed_field_bilayer", "h_N = 0.1, field -0.1 (no mirror symmetry: NiTi at the bottom)",
                          model(), pp(H=-0.1), check=chk_reversed_bilayer, refs=(("+H", paper),)))

    # ---------------------------------------------------------------- nearly incompressible MAE
    def chk_incompressible(lams):
        def chk(ctx):
            r = ctx.res
            ref = ctx.ref("lam=100")
            seq = [ref] + [ctx.ref(f"lam={lam:g}") for lam in lams[1:-1]] + [r]
            out = [Check("field_on within 5 % of lam = 100", _rel(r.stages["field_on"].tip_uy, ref.stages["field_on"].tip_uy) < 0.05,
                         f"{r.stages['field_on'].tip_uy:.4f} vs {ref.stages['field_on'].tip_uy:.4f}")]
            for k in ("field_on", "cooled", "field_off"):
                v = [x.stages[k].tip_uy for x in seq]
                out.append(Check(f"{k} decreases as lam grows (stiffer MAE)", all(p > q for p, q in zip(v, v[1:])),
                                 f"{k}: " + " > ".join(f"{x:.4f}" for x in v)))
            return out
        return chk

    for lams in ((100.0, 1e3), (100.0, 1e3, 1e4)):
        lam = lams[-1]
        refs = tuple((f"lam={x:g}", (model(lam=x), pp())) for x in lams[:-1])
        cases.append(HardCase(f"incompressible_lam{lam:.0e}".replace("+0", ""),
                              f"MAE lambda = {lam:g} (nu = {lam / (2 * (lam + 1)):.5f})", model(lam=lam), pp(),
                              check=chk_incompressible(lams), refs=refs))

    # ---------------------------------------------------------------- one load step per stage
    ten = (model(), paper_program(steps=10, field_steps=10, heat=True))

    def chk_one_step(ctx):
        r, ref = ctx.res, ctx.ref("10 steps")
        on1, on10 = r.stages["field_on"].tip_uy, ref.stages["field_on"].tip_uy
        c1, c10 = r.stages["cooled"].tip_uy, ref.stages["cooled"].tip_uy
        return [Check("field_on (path independent) = 10-step answer", _rel(on1, on10) < 1e-6,
                      f"{on1:.7f} vs {on10:.7f}"),
                _recovered(r, "heated", tol=1e-5), _recovered(ref, "heated"),
                # cooling is path dependent (eq. 3 integrated over one step): reported, not required
                Check("cooled (path dependent), for information", True,
                      f"cooled {c1:.4f} vs {c10:.4f} ({100 * _rel(c1, c10):.1f} %)"),
                Check("step cuts, for information", True, f"{r.cuts} cuts")]

    cases.append(HardCase("one_step_per_stage", "paper program with 1 load step per stage (step cutting must take over)",
                          model(), paper_program(steps=1, field_steps=1, heat=True), check=chk_one_step, refs=(("10 steps", ten),)))

    # ---------------------------------------------------------------- repeated cycles
    def cycles_program(n):
        segs = []
        for k in range(1, n + 1):
            p = paper_program(H=0.1, steps=10, field_steps=1, heat=True)
            if k > 1:  # back to the paper's start temperature (austenite, no field): identical cycles
                segs.append(Segment(f"reset_{k}", 1, Theta=THETA_HOT))
            segs += [replace(s, name=f"{s.name}_{k}") for s in p.segments]
        return Program(tuple(segs), paper_program().initial)

    def chk_cycles(ctx):
        r = ctx.res
        last = [i for i, h in enumerate(r.history) if i + 1 == len(r.history) or r.history[i + 1].stage != h.stage]
        heated = [r.states[i].u for i in last if r.history[i].stage.startswith("heated")]
        offs = [r.history[i].tip_uy for i in last if r.history[i].stage.startswith("field_off")]
        drift = max(float(np.abs(u - heated[0]).max()) for u in heated)
        size = max(float(np.abs(u).max()) for u in heated)
        return [Check(f"{len(heated)} cycles", len(heated) >= 20),
                Check("no drift of the recovered shape (1e-6 h)", drift <= 1e-6, f"drift {drift:.1e} h"),
                Check("recovered shape = initial (1e-6 h)", size <= 1e-6, f"max |u| {size:.1e} h"),
                Check("same programmed shape every cycle (1e-6 h)", float(np.ptp(offs)) <= 1e-6,
                      f"field_off u_y {offs[0]:.5f}, spread {float(np.ptp(offs)):.1e}")]

    cases.append(HardCase(f"heat_cycles_{res.cycles}", f"{res.cycles} programming + heating cycles chained in one program",
                          replace(model(), solver=SolverSettings(mesh=res.cycle_mesh)), cycles_program(res.cycles),
                          check=chk_cycles, keep_states=True))

    # ---------------------------------------------------------------- stress-dependent transformation temperatures
    def chk_kappa(kappa):
        def chk(ctx):
            r, ref = ctx.res, ctx.ref("kappa=0")
            phis = [h.mean_phase_fraction for h in r.history if h.stage == "cooled"]
            phis0 = [h.mean_phase_fraction for h in ref.history if h.stage == "cooled"]
            smax = max(h.max_stress_intensity for h in r.history)
            return [Check("field_on deflection >= kappa = 0 (stress-induced martensite)",
                          r.stages["field_on"].tip_uy >= ref.stages["field_on"].tip_uy * (1 - 1e-9),
                          f"{r.stages['field_on'].tip_uy:.4f} vs {ref.stages['field_on'].tip_uy:.4f}, "
                          f"mean phi in the field {r.stages['field_on'].mean_phase_fraction:.3f}"),
                    Check("phase fraction during cooling >= kappa = 0 at every step",
                          all(a >= b - 1e-12 for a, b in zip(phis, phis0))),
                    Check("fully martensitic after cooling", r.stages["cooled"].mean_phase_fraction == 1.0),
                    Check("0 < residual < cooled", 0 < r.stages["field_off"].tip_uy < r.stages["cooled"].tip_uy),
                    _recovered(r, "heated"),
                    Check("max stress intensity", True, f"{smax:.0f} (shift up to {kappa * smax:.0f} K)")]
        return chk

    base = pp()
    for kappa in (0.01, 0.1, 1.0):
        theta_heat = min(1990.0, NiTiParams().Af + 20.0 + kappa * 2000.0)  # above Af + kappa * sigma_i
        prog = Program(base.segments + (Segment("heated", res.steps, Theta=theta_heat),), base.initial)
        cases.append(HardCase(f"kappa_{kappa:g}", f"eq. (2) with kappa = {kappa:g} K per unit stress; heated to {theta_heat:.0f} K",
                              model(kappa=kappa), prog, check=chk_kappa(kappa), refs=(("kappa=0", paper),)))

    # ---------------------------------------------------------------- field changed during cooling
    def cool_ramp(H1):
        return Program((Segment("field_on", res.field_steps, H=0.1), Segment("cooled", res.steps, Theta=THETA_COLD, H=H1),
                        Segment("field_off", res.field_steps, H=0.0)), paper_program().initial)

    def chk_ramp_up(ctx):
        off = ctx.res.stages["field_off"].tip_uy
        lo, hi = ctx.ref("H=0.1").stages["field_off"].tip_uy, ctx.ref("H=0.2").stages["field_off"].tip_uy
        return [Check("residual between constant-field programs at 0.1 and 0.2", lo < off < hi, f"{lo:.4f} < {off:.4f} < {hi:.4f}")]

    def chk_ramp_down(ctx):
        off = ctx.res.stages["field_off"].tip_uy
        hi = ctx.ref("H=0.1").stages["field_off"].tip_uy
        return [Check("residual between 0 and the constant-field program", 0 < off < hi, f"0 < {off:.4f} < {hi:.4f}"),
                Check("field already off at the end of cooling", abs(ctx.res.stages["cooled"].H) <= 1e-12,
                      f"H = {ctx.res.stages['cooled'].H:.1e}")]

    cases.append(HardCase("field_up_while_cooling", "H ramped 0.1 -> 0.2 during cooling", model(), cool_ramp(0.2),
                          check=chk_ramp_up, refs=(("H=0.1", paper), ("H=0.2", (model(), pp(H=0.2))))))
    cases.append(HardCase("field_down_while_cooling", "H ramped 0.1 -> 0 during cooling", model(), cool_ramp(0.0),
                          check=chk_ramp_down, refs=(("H=0.1", paper),)))

    # ---------------------------------------------------------------- fine mesh at the clamped corner
    corner = SolverSettings(mesh=FINE_CORNER, max_cuts=4)

    def refusal_inverted(err, outcome):
        x, y = err.where if err.where else (math.nan, math.nan)
        return [Check("reason: inverted element", "inverted element" in err.reason, err.reason),
                Check("located near the top clamped corner (0, 1)", math.hypot(x, y - 1.0) < 0.1, f"at ({x:.3f}, {y:.3f})"),
                Check("message suggests the neo-Hookean MAE", "neohooke" in str(err))]

    cases.append(HardCase("svk_fine_corner", "SVK MAE on a mesh that resolves the clamped corner (max_cuts = 4)",
                          model(solver=corner), pp(), expect="refuse", refusal=refusal_inverted))

    def chk_neo_corner(ctx):
        r = ctx.res
        on = r.stages["field_on"].tip_uy
        on_svk = ctx.ref("svk quick").stages["field_on"].tip_uy
        return [Check("no inverted element", min(h.min_detF for h in r.history) > 0.0,
                      f"min det F {min(h.min_detF for h in r.history):.3f}, min stretch {min(h.min_stretch_mae for h in r.history):.3f}"),
                Check("field_on within 3 % of SVK (same small-strain moduli)", _rel(on, on_svk) < 0.03, f"{on:.4f} vs {on_svk:.4f}"),
                Check("residual deflection below SVK's (stiffer in compression)",
                      r.stages["field_off"].tip_uy < ctx.ref("svk quick").stages["field_off"].tip_uy)]

    cases.append(HardCase("neohooke_fine_corner", "neo-Hookean MAE on the same corner mesh", model(law="neohooke", solver=corner),
                          pp(), check=chk_neo_corner, refs=(("svk quick", paper),)))
    return cases


def select(cases: list[HardCase], names) -> list[HardCase]:
    if not names:
        return cases
    known = {c.name for c in cases}
    bad = [n for n in names if n not in known]
    if bad:
        raise ParameterError(f"unknown hard case(s) {bad}; allowed: {', '.join(sorted(known))}")
    return [c for c in cases if c.name in names]
