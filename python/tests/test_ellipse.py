"""Elliptical recovery: plans verify, continuity with the failure state, inverse dynamics,
vectorised sampling, bit for bit vs Rust."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import bits, config, same_bits, unbits
from hypothesis import given, settings
from hypothesis import strategies as st

import cdpr_guard as cg

STADIUM = cg.Robot.from_toml(config("stadium_camera"))
P_F = np.array([84.26, -57.48, -13.53])
V_F = np.array([6.35, -3.53, -0.79])


@pytest.mark.parametrize("strategy", ["heuristic", "barycenter", "optimal"])
@pytest.mark.parametrize("exact_time", [False, True])
def test_thesis_failure_state_plans_verify(strategy: str, exact_time: bool) -> None:
    pl = cg.EllipsePlanner(STADIUM, 3)
    plan = pl.plan(P_F, V_F, strategy=strategy, exact_time=exact_time)
    assert plan.feasible and plan.status == "feasible"
    rep = plan.verify(1e-3)
    assert rep.passed and rep.violation == "none"
    assert 0.0 <= rep.min_tension and rep.max_tension <= 12_000.0
    # continuity with the failure state, rest at the landing point at the end
    p0, v0, _ = plan.sample(0.0)
    np.testing.assert_allclose(p0, P_F, atol=1e-9)
    np.testing.assert_allclose(v0, V_F, atol=1e-9)
    p1, v1, _ = plan.sample(plan.duration)
    np.testing.assert_allclose(p1, plan.center, atol=1e-9)
    np.testing.assert_allclose(v1, 0.0, atol=1e-9)
    # natural frequency omega = sqrt(-g / z_c) (z measured from the anchor plane z = 0)
    assert plan.omega == pytest.approx(np.sqrt(9.81 / -plan.center[2]), rel=1e-12)


def test_tensions_are_inverse_dynamics_and_sampling_is_vectorised() -> None:
    plan = cg.EllipsePlanner(STADIUM, 3).plan(P_F, V_F)
    t = np.linspace(0.0, plan.duration, 97)
    p, v, a = plan.sample(t)
    tau = plan.tensions(t)
    assert p.shape == (97, 3) and tau.shape == (97, 4)
    assert np.all(tau[:, 3] == 0.0)  # the broken cable
    for k in range(0, 97, 8):
        ps, vs, as_ = plan.sample(float(t[k]))
        assert np.array_equal(ps, p[k]) and np.array_equal(vs, v[k]) and np.array_equal(as_, a[k])
        s = STADIUM.structure_matrix(p[k])
        np.testing.assert_allclose(s @ tau[k], STADIUM.mass_kg * (a[k] - STADIUM.gravity), atol=1e-6)
        assert np.array_equal(plan.tensions(float(t[k])), tau[k])
    # velocity is the derivative of position (central differences)
    h = 1e-6
    tm = t[1:-1]
    dp = (plan.sample(tm + h)[0] - plan.sample(tm - h)[0]) / (2 * h)
    np.testing.assert_allclose(dp, v[1:-1], atol=1e-5)


@given(st.floats(0.2, 0.8), st.floats(0.2, 0.8), st.floats(-0.8, -0.35), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.integers(0, 3))
@settings(max_examples=25, deadline=None)
def test_every_returned_plan_verifies(fx: float, fy: float, fz: float, vx: float, vy: float, vz: float, broken: int) -> None:
    pl = cg.EllipsePlanner(STADIUM, broken)
    p = np.array([120.0 * fx, -80.0 * fy, 30.0 * fz])
    v = 3.0 * np.array([vx, vy, vz])
    lim = pl.limits(p, v)
    plan = pl.plan(p, v)
    if plan.feasible:
        assert plan.verify(1e-3).passed
        assert plan.report is not None and plan.report.passed
    if lim.omega_status == "feasible" and np.linalg.norm(v) <= lim.v_f_max:
        assert plan.status != "speed_too_high"


def test_limits() -> None:
    pl = cg.EllipsePlanner(STADIUM, 3)
    lim = pl.limits(P_F, V_F)
    assert lim.z_max == pl.z_max < 0.0
    assert lim.cos_beta_max == pytest.approx(30 * 9.81 / 12_000.0, rel=1e-12)  # kappa m g / tau_max (5.38)
    assert lim.omega_min is not None and lim.omega_max is not None and 0 < lim.omega_min < lim.omega_max
    assert pl.limits([60.0, -40.0, -29.0]).v_f_max >= 0.0


def test_bit_for_bit_against_rust(reference) -> None:  # type: ignore[no-untyped-def]
    cases = [(3, P_F, V_F, "heuristic", False), (3, P_F, V_F, "barycenter", True), (0, np.array([30.0, -30.0, -12.0]), np.array([1.0, 2.0, 0.5]), "optimal", False)]
    reqs = []
    ts = []
    for broken, p, v, s, ex in cases:
        plan = cg.EllipsePlanner(STADIUM, broken).plan(p, v, strategy=s, exact_time=ex)
        t = np.linspace(0.0, plan.duration * 1.1, 41)
        ts.append((plan, t))
        reqs.append({"fn": "ellipse", "config": config("stadium_camera"), "broken": broken, "p_f": bits(p), "v_f": bits(v),
                     "strategy": s, "exact_time": ex, "t": bits(t), "dt": bits(2e-3)})
    for (plan, t), ref in zip(ts, reference(reqs)):
        assert ref["status"] == "Feasible"
        assert same_bits(plan.center, unbits(ref["center"])) and same_bits(plan.duration, unbits(ref["duration"]))
        assert same_bits(plan.omega, unbits(ref["omega"])) and same_bits(plan.amplitude, unbits(ref["amplitude"]))
        p, v, a = plan.sample(t)
        assert same_bits(p, unbits(ref["p"])) and same_bits(v, unbits(ref["v"])) and same_bits(a, unbits(ref["a"]))
        assert same_bits(plan.tensions(t), unbits(ref["tau"]))
        rep = plan.verify(2e-3)
        assert same_bits(rep.min_tension, unbits(ref["min_tension"])) and rep.passed == ref["passed"]


UNEVEN = cg.Robot.from_toml(config("stadium_uneven"))
# mid-pass state of configs/scenarios/stadium_uneven_ellipse.toml (cable 3 cut at 8.8 m/s)
P_U = np.array([61.0, 39.5, 10.5])
V_U = np.array([7.81, 3.91, 0.47])
ANCHORS_U = np.array([[0.0, 0.0, 36.0], [118.0, 6.0, 44.0], [104.0, 78.0, 32.0], [10.0, 70.0, 48.0]])


def _plane(anchors: np.ndarray) -> np.ndarray:
    """[a, b, c] of z = a x + b y + c through three anchors (independent numpy solve)."""
    m = np.column_stack([anchors[:, 0], anchors[:, 1], np.ones(3)])
    return np.linalg.solve(m, anchors[:, 2])


@pytest.mark.parametrize("strategy", ["heuristic", "barycenter", "optimal"])
def test_uneven_stadium_plan_is_the_general_layout_ellipse(strategy: str) -> None:
    """Anchors at different heights, trapezoid footprint (docs/ellipse-derivation.md D.13)."""
    pl = cg.EllipsePlanner(UNEVEN, 3)
    plane = _plane(ANCHORS_U[:3])
    np.testing.assert_allclose(pl.anchor_plane(), plane, rtol=1e-12, atol=1e-12)
    plan = pl.plan(P_U, V_U, strategy=strategy)
    assert plan.feasible, plan.status
    # omega^2 = g / (depth of the centre below the plane of the intact anchors)
    c = plan.center
    depth = plane[0] * c[0] + plane[1] * c[1] + plane[2] - c[2]
    assert plan.omega == pytest.approx(np.sqrt(9.81 / depth), rel=1e-12)
    assert pl.natural_frequency(c) == pytest.approx(plan.omega, rel=1e-12)
    # independent oracle: numerical acceleration of the samples, 3x3 force balance by numpy
    t = np.linspace(0.0, plan.duration, 4001)[1:-1]
    h = 2e-3
    p, _, _ = plan.sample(t)
    acc = (plan.sample(t + h)[0] - 2.0 * p + plan.sample(t - h)[0]) / h**2
    tau = plan.tensions(t)
    for k in range(0, t.size, 50):
        u = ANCHORS_U[:3] - p[k]
        u /= np.linalg.norm(u, axis=1)[:, None]
        ref = np.linalg.solve(u.T, 45.0 * (acc[k] + np.array([0.0, 0.0, 9.81])))
        np.testing.assert_allclose(tau[k, :3], ref, rtol=1e-5, atol=0.05)
        assert tau[k, 3] == 0.0
    assert tau[:, :3].min() >= 50.0 - 1e-6 and tau[:, :3].max() <= 4000.0 + 1e-6
    assert plan.verify(1e-3).passed


def test_uneven_planner_max_duration_and_bad_input() -> None:
    assert cg.EllipsePlanner(UNEVEN, 3, max_duration=1e-3).plan(P_U, V_U).status == "no_finite_time"
    with pytest.raises(cg.ArgumentError):
        cg.EllipsePlanner(UNEVEN, 3, max_duration=-1.0)
    # a centre above the anchor plane has no natural frequency
    assert cg.EllipsePlanner(UNEVEN, 3).natural_frequency([60.0, 40.0, 60.0]) is None
