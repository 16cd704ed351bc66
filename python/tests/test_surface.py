"""The rest of the surface: accessors against the TOML, landing selection, ellipse parameters,
linear-recovery diagnostics, WEC along a line, reset."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import config

import cdpr_guard as cg


def test_accessors_round_trip() -> None:
    text = Path(config("ipanema_8")).read_text()
    raw = tomllib.loads(text)
    r = cg.Robot.from_toml(config("ipanema_8"))
    r2 = cg.Robot.from_toml_str(text, "ipanema_8.toml")
    assert r.config_hash == r2.config_hash and r.name == raw["name"] == r2.name
    np.testing.assert_array_equal(r.inertia_kg_m2, raw["platform"]["inertia_in_platform_kg_m2"])
    np.testing.assert_array_equal(r.home_pose, raw["home_pose"])
    assert r.cable_names == [c.get("name", f"cable{i}") for i, c in enumerate(raw["cables"])]
    np.testing.assert_array_equal(r.attachments_in_platform, [c["attachment_in_platform_m"] for c in raw["cables"]])
    lo, hi = r.collision_box
    np.testing.assert_array_equal(lo, raw["collision_box"]["min_corner_in_world_m"])
    np.testing.assert_array_equal(hi, raw["collision_box"]["max_corner_in_world_m"])
    cam = cg.Robot.from_toml(config("stadium_camera"))
    sp = tomllib.loads(Path(config("stadium_camera")).read_text())["safe_points"]
    assert set(cam.safe_points) == {p["name"] for p in sp}
    for p in sp:
        np.testing.assert_array_equal(cam.safe_points[p["name"]], p["position_in_world_m"])
    assert "Robot(" in repr(r)


def test_landing_selection_matches_thesis_and_plan() -> None:
    cam = cg.Robot.from_toml(config("stadium_camera"))
    pl = cg.EllipsePlanner(cam, 3)
    p_f, v_f = np.array([84.26, -57.48, -13.53]), np.array([6.35, -3.53, -0.79])
    for strategy, name in (("heuristic", "landing_heuristic"), ("barycenter", "landing_barycenter")):
        landing, t_min, status = pl.select_landing(p_f, v_f, strategy)
        assert status == "feasible" and np.isfinite(t_min) and t_min > 0
        # thesis 5.5 landing points (stored in the config) to 0.1 m
        np.testing.assert_allclose(landing, cam.safe_points[name], atol=0.1)
        plan = pl.plan(p_f, v_f, strategy=strategy)
        assert np.array_equal(plan.center, landing)
    landing, t_min, status = pl.select_landing(p_f, v_f, "optimal")
    _, t_heur, _ = pl.select_landing(p_f, v_f, "heuristic")
    assert t_min <= t_heur + 1e-9  # the full minimisation is seeded by the heuristic


def test_ellipse_parameters_reproduce_the_failure_state() -> None:
    """p(0) - p_c = r .* sin(alpha), v(0) = omega r .* cos(alpha) in the canonical frame (5.3-5.5)."""
    cam = cg.Robot.from_toml(config("stadium_camera"))
    p_f, v_f = np.array([84.26, -57.48, -13.53]), np.array([6.35, -3.53, -0.79])
    plan = cg.EllipsePlanner(cam, 3).plan(p_f, v_f)
    rot = plan.canonical_rotation
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(rot @ (p_f - plan.center), plan.amplitude * np.sin(plan.phase), atol=1e-9)
    np.testing.assert_allclose(rot @ v_f, plan.omega * plan.amplitude * np.cos(plan.phase), atol=1e-9)
    # the anchor plane is canonical z = 0 and contains the canonical origin
    assert abs((rot @ (cam.anchors_in_world[0] - plan.canonical_origin))[2]) < 1e-9
    assert plan.brake_duration == 0.0 and plan.dim == 3
    assert "EllipsePlan(" in repr(plan)


def test_prototype_with_tension_override() -> None:
    """Thesis 7.2 runs the prototype's ellipse tests with tau_max = 200 N."""
    proto = cg.Robot.from_toml(config("prototype_2dof"))
    with pytest.raises(cg.PlanError):
        cg.EllipsePlanner(proto, 2)  # 20 N config limit: kappa m g / tau_max >= 1
    pl = cg.EllipsePlanner(proto, 2, tension_min=0.0, tension_max=200.0)
    home = proto.home_pose
    plan = pl.plan(home, [0.1, 0.0])
    if plan.feasible:
        assert plan.dim == 2 and plan.verify().passed
    with pytest.raises(cg.ArgumentError):
        cg.EllipsePlanner(proto, 2, tension_max=200.0)


def test_linear_wec_along_report_and_reset() -> None:
    sq = cg.Robot.from_toml(config("planar_square_4"))
    lr = cg.LinearRecovery(sq, 1, tension_max_after=60.0)
    pos = np.array([0.1, -0.2])
    d = np.array([-1.0, -1.0, 0.0]) / np.sqrt(2.0)
    got = lr.wec_along(pos, d)
    s = sq.structure_matrix(pos)
    ref = cg.wec(s, lr.tension_min_after, lr.tension_max_after, d[:2])
    assert got is not None
    assert got[0] == pytest.approx(ref.lambda_min, abs=1e-9) and got[1] == pytest.approx(ref.lambda_max, abs=1e-9)
    first = lr.step(pos, np.array([0.2, 0.1]))
    rep = lr.report
    assert set(rep) >= {"v_t", "v_r", "distance", "lambda_min", "lambda_max", "lambda_cmd", "in_residual_workspace"}
    assert rep["distance"] == pytest.approx(float(np.linalg.norm(lr.safe_point[:2] - pos)), rel=1e-12)
    for _ in range(20):
        lr.step(pos, np.array([0.2, 0.1]))
    lr.reset()
    assert lr.phase is None
    assert np.array_equal(lr.step(pos, np.array([0.2, 0.1])), first)
    assert lr.broken_cables == [1] and "LinearRecovery(" in repr(lr)
    with pytest.raises(cg.ArgumentError):
        cg.LinearRecovery(sq, 1, method="fastest")
    lr2 = cg.LinearRecovery(sq, [1], safe_point=[0.0, 0.0], method="quadrant")
    np.testing.assert_array_equal(lr2.safe_point, [0.0, 0.0, 0.0])
    tau = lr2.step(pos, np.array([0.2, 0.1]))
    assert tau[1] == 0.0 and np.all(tau <= sq.tension_max + 1e-12)
