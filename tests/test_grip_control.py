"""The grip controller (gripper_twin.env.grip_control) on constructed observations, its file, its refusals."""
from types import SimpleNamespace

import numpy as np
import pytest

from gripper_twin.env.grasp import Schedule
from gripper_twin.env.grip_control import GripController, GripParams, load_grip_controller, save_grip_controller
from gripper_twin.errors import ParameterError

SCH = Schedule()
DT = 0.02


def fake_env(discrete=False):
    space = SimpleNamespace() if discrete else SimpleNamespace(low=np.array([-1.0]))
    env = SimpleNamespace(dt=DT, schedule=SCH, action_space=space)
    env.unwrapped = env
    return env


def obs(t_s, F=(0.0, 0.0), base=0.0, z=0.0, vz=0.0, limit=1.0, field=0.0):
    o = np.zeros(16)
    o[4:6] = F
    o[12] = field
    o[8], o[11], o[13], o[14], o[15] = z, vz, base, t_s / SCH.duration, limit
    return o


def test_closing_rises_at_the_approach_rate_then_regulates_the_force():
    c = GripController()
    c.reset(fake_env())
    for k in range(4):
        u = float(c(obs(k * DT))[0])
    assert u == pytest.approx(4 * 1.5 * DT)                 # 4 steps at 1.5 /s before contact
    u1 = float(c(obs(5 * DT, F=(0.3, 0.2), limit=1.0))[0])  # in contact: u += gain (0.55·limit − F) dt
    assert u1 - u == pytest.approx(6.0 * (0.55 - 0.3) * DT)


@pytest.mark.parametrize("limit, target", [(1.0, 0.6), (3.0, 1.7)])
def test_closing_target_with_an_absolute_offset_and_a_cap(limit, target):
    """target = min(fraction·limit + offset_N, cap·limit): 0.5 + 0.2 capped at 0.6 N, or 1.5 + 0.2 < 1.8 N."""
    c = GripController(fraction=0.5, offset_N=0.2, cap=0.6)
    c.reset(fake_env())
    c(obs(0.0))
    u = c.u
    c(obs(DT, F=(0.3, 0.1), limit=limit))
    assert c.u - u == pytest.approx(6.0 * (target - 0.3) * DT)


def test_slip_raises_the_field_once_per_new_maximum_and_the_guard_lowers_it():
    c = GripController(ceiling=5.0)     # a ceiling far above: it does not bind here
    c.reset(fake_env())
    c(obs(0.3, F=(0.05, 0.05)))            # contact at u = 0
    c(obs(0.38, F=(0.5, 0.5)))             # closing ends with F = 0.5 N
    u0 = c.u
    t = SCH.edges[0] + DT
    c(obs(t, F=(0.5, 0.5), base=2e-3, z=2e-3))       # lifted, no lag
    assert c.u == pytest.approx(u0)
    c(obs(t + DT, F=(0.5, 0.5), base=4e-3, z=2e-3))  # lag 2 mm: filtered 1 mm, 0.7 mm beyond s0 = 0.3 mm
    assert c.u == pytest.approx(u0 + 100.0 * 0.7e-3)
    u1 = c.u
    c(obs(t + 2 * DT, F=(0.5, 0.5), base=4e-3, z=2e-3))   # the same lag: filtered 1.5 mm, a new maximum
    assert c.u == pytest.approx(u1 + 100.0 * 0.5e-3)
    u2 = c.u
    c(obs(t + 3 * DT, F=(0.5, 0.5), base=4e-3, z=4e-3))   # lag gone: the field stays (no pull-back)
    assert c.u == pytest.approx(u2)
    c(obs(t + 4 * DT, F=(0.95, 0.5), base=4e-3, z=4e-3))  # above 0.85 × limit: u −= 1.0·(0.95 − 0.85)
    assert c.u == pytest.approx(u2 - 0.1)


def test_field_ceiling_is_the_closing_line_extrapolated_to_ceiling_times_the_limit():
    c = GripController(ceiling=0.9, slip_gain=1e4)
    c.reset(fake_env())
    c.u = 0.4
    c(obs(0.2, F=(0.06, 0.0)))              # first contact at u = 0.4 (then the integral step)
    c.u = 0.6
    c(obs(0.38, F=(0.5, 0.4)))              # end of closing: u = 0.6 + 6 (0.55 − 0.5) dt, F = 0.5 N
    uc = c.u
    c(obs(SCH.edges[0] + DT, F=(0.5, 0.5), base=5e-3, z=0.0))   # a 5 mm lag asks for far more field
    assert c.u == pytest.approx(uc + (uc - 0.4) * (0.9 * 1.0 / 0.5 - 1.0))


def test_release_at_the_release_phase_and_before_touchdown():
    c = GripController()
    c.reset(fake_env())
    assert float(c(obs(SCH.edges[3] + 1e-3))[0]) == pytest.approx(-0.3)
    c.reset(fake_env())
    assert float(c(obs(SCH.edges[2] + 0.1, F=(0.5, 0.5), base=5e-3, z=2.5e-3))[0]) == pytest.approx(-0.3)
    c.reset(fake_env())
    assert float(c(obs(SCH.edges[2] + 0.1, F=(0.5, 0.5), base=9e-3, z=8e-3))[0]) > 0.0


@pytest.mark.parametrize("delay, slew", [(0, None), (2, 0.1), (1, 0.05)])
def test_action_delay_and_slew_limit_are_identified_from_the_applied_command(delay, slew):
    """A driver that applies the command of `delay` steps ago, at most `slew` per step (the env's rule), in
    front of a fast approach (0.2 per step, no contact): the controller recovers both from entry 12."""
    c = GripController(approach_rate=10.0)
    c.reset(fake_env())
    sent, applied = [], 0.0
    for k in range(12):
        sent.append(float(c(obs(k * DT, field=applied))[0]))
        target = sent[k - delay] if k >= delay else 0.0
        applied = target if slew is None else min(max(target, applied - slew), applied + slew)
    assert c.delay == delay
    assert (c.slew is None) if slew is None else c.slew == pytest.approx(slew)


def test_release_leads_touchdown_by_the_delay_plus_the_slew_limited_fall():
    """Delay 2 steps, slew 0.1 per step, applied field 0.8, contact at 0.3: the field needs 2 + 5 = 7 steps to
    open, so the release comes at the first lowering step k with h((k + 7) dt) < 3 mm, h the cosine profile
    h(t) = (L/2)(1 − cos(π (1 − (t − t₃)/T_lower))) (closed form, not the env's function)."""
    t3, T, L = SCH.edges[2], SCH.lower_s, SCH.lift_m
    h = lambda t: L / 2 * (1 - np.cos(np.pi * (1 - (t - t3) / T))) if t < t3 + T else 0.0  # noqa: E731
    n_steps = round(SCH.duration / DT)
    k_rel = next(k for k in range(round(t3 / DT), n_steps) if h((k + 7) * DT) < 3e-3)
    for k, released in ((k_rel - 1, False), (k_rel, True)):
        c = GripController()
        c.reset(fake_env())
        c.delay, c.slew, c.u_contact, c.u = 2, 0.1, 0.3, 0.8
        u = float(c(obs(k * DT, F=(0.5, 0.5), base=h(k * DT), z=h(k * DT), field=0.8))[0])
        assert (u == pytest.approx(-0.3)) is released, (k, u)


def test_refusals_are_one_line(tmp_path):
    for kw, name in ((dict(fraction=1.5), "fraction"), (dict(s0=-1.0), "s0"), (dict(bogus=1.0), "bogus")):
        with pytest.raises(ParameterError, match=name) as e:
            GripController(**kw)
        assert "\n" not in str(e.value)
    with pytest.raises(ParameterError, match="continuous"):
        GripController().reset(fake_env(discrete=True))
    bad = tmp_path / "x.json"
    bad.write_text('{"kind": "other"}')
    with pytest.raises(ParameterError, match="not a grip controller"):
        load_grip_controller(bad)


def test_file_round_trip_and_the_shipped_default(tmp_path):
    p = GripParams(fraction=0.6, slip_gain=50.0)
    c = load_grip_controller(save_grip_controller(tmp_path / "c.json", p, meta={"note": "test"}))
    assert c.p == p
    from gripper_twin.env.baselines import load_policy

    shipped = load_policy("shipped")
    assert isinstance(shipped, GripController) and load_policy("grip").p == shipped.p
