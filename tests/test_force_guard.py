"""The force guard's rule (gripper_twin/scenes/force_guard.py) on a plant with a closed-form response.

Plant: the grip force of a finger that touches at H_c and then presses in proportion to the field,
F = k·max(H − H_c, 0), reached at once (no lag). On it the rule's promises are exact: the ramp stops at the
field before the step that crossed trigger·limit, and a correction scales H by target·limit/F, which puts F
at or below target·limit because H_c ≥ 0.
"""
import pytest

from gripper_twin.scenes.force_guard import ForceGuard

K, HC = 0.01, 10.0          # N per kA/m, kA/m


def plant(H):
    return K * max(H - HC, 0.0)


def test_ramp_stops_below_the_limit_and_the_guard_arms():
    g = ForceGuard(dt=1e-3)
    g.start_phase(sets_field=True, limit_N=0.3)
    H, H_before = 0.0, 0.0
    for _ in range(200):                        # ramp 0.5 kA/m per step
        if not g.took_over:
            H_before, H = H, H + 0.5
        new = g.observe(plant(H), H, H_before)
        if new is not None:
            H = new
    assert g.took_over and g.limit_N == 0.3
    assert plant(H) <= 0.95 * 0.3               # stopped at the last field below the trigger
    assert H == pytest.approx(HC + 0.95 * 0.3 / K, abs=0.5 + 1e-9)


def test_correction_aims_at_target_and_waits_its_cooldown():
    g = ForceGuard(dt=1e-3, cooldown_s=0.005)
    g.start_phase(sets_field=False, limit_N=None)
    g.limit_N, g.took_over = 0.3, True           # armed, carried over from an earlier phase
    H = HC + 0.31 / K                            # the object shifted: F = 0.31 N > 0.285 N
    new = g.observe(plant(H), H, H)
    assert new == pytest.approx(H * 0.9 * 0.3 / 0.31)
    assert plant(new) <= 0.9 * 0.3               # H_c >= 0: scaling H never leaves F above the aim
    # within the cooldown a force that is not above the corrected one is left alone ...
    assert all(g.observe(0.29, new, new) is None for _ in range(3))
    # ... but a force still rising above it is corrected at once
    assert g.observe(0.32, new, new) is not None


def test_a_phase_that_sets_a_field_disarms_a_carried_guard():
    g = ForceGuard(dt=1e-3)
    g.start_phase(sets_field=True, limit_N=0.3)
    assert g.limit_N == 0.3
    g.start_phase(sets_field=False, limit_N=None)    # e.g. release: keeps guarding
    assert g.limit_N == 0.3 and not g.took_over
    g.start_phase(sets_field=True, limit_N=None)     # a new field without a limit: the promise ends
    assert g.limit_N is None and g.observe(10.0, 50.0, 49.0) is None
