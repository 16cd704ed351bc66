"""Bad input raises the typed exceptions (never a generic one, never a crash)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import config
from hypothesis import given, settings
from hypothesis import strategies as st

import cdpr_guard as cg

S = np.array([[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, -1.0]])


def test_hierarchy() -> None:
    for cls in (cg.ArgumentError, cg.ConfigError, cg.ModelError, cg.WecError, cg.PlanError,
                cg.RecoveryError, cg.LogError, cg.InternalError):
        assert issubclass(cls, cg.CdprGuardError)
    for cls in (cg.ShapeError, cg.DtypeError, cg.NonFiniteError):
        assert issubclass(cls, cg.ArgumentError)
    assert issubclass(cg.CdprGuardError, Exception)


def test_shape_error_names_argument_and_expected_shape() -> None:
    with pytest.raises(cg.ShapeError) as e:
        cg.wec(S, 10.0, 100.0, np.array([1.0, 0.0, 0.0]))
    msg, arg, expected, got = e.value.args
    assert arg == "direction" and expected == "shape (2,)" and got == "shape (3,)"
    assert "direction" in msg
    with pytest.raises(cg.ShapeError):
        cg.wec(S, np.ones(3), 100.0, np.array([1.0, 0.0]))
    with pytest.raises(cg.ShapeError):
        cg.wec(S[0], 1.0, 100.0, np.array([1.0, 0.0]))
    with pytest.raises(cg.ShapeError):
        cg.wec(S, 1.0, 100.0, np.array([1.0, 0.0]), external_wrench=np.zeros(3))


def test_dtype_and_type_errors() -> None:
    with pytest.raises(cg.DtypeError):
        cg.wec(S.astype(np.float32), 1.0, 100.0, np.array([1.0, 0.0]))
    with pytest.raises(cg.DtypeError):
        cg.wec(S, 1.0, 100.0, np.array([1, 0]))  # int array: no silent cast
    with pytest.raises(cg.DtypeError):
        cg.wec(S, "1", 100.0, np.array([1.0, 0.0]))
    with pytest.raises(cg.DtypeError):
        cg.wec(S, True, 100.0, np.array([1.0, 0.0]))
    with pytest.raises(cg.DtypeError):
        cg.wec(S, 1.0, 100.0, {"x": 1.0})
    with pytest.raises(cg.DtypeError):
        cg.wec(S[:, ::2], 1.0, 100.0, np.array([1.0, 0.0]))  # non-contiguous


@given(st.sampled_from([np.nan, np.inf, -np.inf]), st.integers(0, 7))
@settings(max_examples=25, deadline=None)
def test_non_finite_anywhere(bad: float, k: int) -> None:
    s = S.copy()
    s.reshape(-1)[k] = bad
    with pytest.raises(cg.NonFiniteError):
        cg.wec(s, 1.0, 100.0, np.array([1.0, 0.0]))
    with pytest.raises(cg.NonFiniteError):
        cg.capacity_margin(S, np.array([1.0, 1.0, bad, 1.0]), 100.0)
    with pytest.raises(cg.NonFiniteError):
        cg.wec(S, 1.0, 100.0, np.array([bad, 0.0]))


def test_rust_error_families() -> None:
    with pytest.raises(cg.WecError):
        cg.wec(S, 100.0, 10.0, np.array([1.0, 0.0]))  # inverted bounds
    with pytest.raises(cg.WecError):
        cg.wec(S, 1.0, 10.0, np.array([0.0, 0.0]))  # zero direction
    with pytest.raises(cg.WecError):
        cg.wec(np.ones((7, 8)), 1.0, 10.0, np.ones(7))  # n > 6
    with pytest.raises(cg.ArgumentError):
        cg.wec(S, 1.0, 10.0, np.array([1.0, 0.0]), method="simplex")
    with pytest.raises(cg.ConfigError) as e:
        cg.Robot.from_toml("/nonexistent/robot.toml")
    assert e.value.args[1] is None
    with pytest.raises(cg.ConfigError) as e:
        cg.Robot.from_toml_str('name = "x"\n', "inline")
    r = cg.Robot.from_toml(config("planar_square_4"))
    with pytest.raises(cg.ShapeError):
        r.inverse_kinematics(np.zeros(3))
    with pytest.raises(cg.NonFiniteError):
        r.structure_matrix(np.array([np.nan, 0.0]))
    with pytest.raises(cg.PlanError):
        cg.EllipsePlanner(r, 0)  # 4 planar cables: the ellipse planner needs 3
    stadium = cg.Robot.from_toml(config("stadium_camera"))
    with pytest.raises(cg.PlanError):
        cg.EllipsePlanner(stadium, 4)
    pl = cg.EllipsePlanner(stadium, 3)
    with pytest.raises(cg.ArgumentError):
        pl.plan([60.0, -40.0, -15.0], [0.0, 0.0, 0.0], strategy="fastest")
    bad = pl.plan([60.0, -40.0, 5.0], [0.0, 0.0, 0.0])  # above the anchors: an outcome
    assert not bad.feasible and bad.status == "outside_collision_box"
    with pytest.raises(cg.PlanError):
        bad.sample(0.0)
    with pytest.raises(cg.RecoveryError):
        cg.LinearRecovery(r, 9)
    lr = cg.LinearRecovery(r, 0)
    with pytest.raises(cg.NonFiniteError):
        lr.step([np.nan, 0.0], [0.0, 0.0])
    with pytest.raises(cg.ShapeError):
        lr.step([0.0, 0.0, 0.0], [0.0, 0.0])


def test_fortran_order_and_lists_equal_c_order() -> None:
    rng = np.random.default_rng(3)
    s = rng.normal(size=(3, 6))
    d = rng.normal(size=3)
    a = cg.wec(s, 1.0, 50.0, d)
    b = cg.wec(np.asfortranarray(s), 1.0, 50.0, d)
    c = cg.wec(s.tolist(), [1.0] * 6, 50.0, d.tolist())
    for r in (b, c):
        assert r.lambda_max == a.lambda_max and r.lambda_min == a.lambda_min
        assert np.array_equal(r.tau_at_max, a.tau_at_max)
