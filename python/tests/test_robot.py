"""Robot accessors against the TOML, IK/S/FK physics, the simulator, bit for bit vs Rust."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import CONFIGS, bits, config, same_bits, unbits
from hypothesis import given, settings
from hypothesis import strategies as st

import cdpr_guard as cg

ALL = sorted(p.stem for p in CONFIGS.glob("*.toml"))


@pytest.mark.parametrize("name", ALL)
def test_accessors_match_toml(name: str) -> None:
    raw = tomllib.loads(Path(config(name)).read_text())
    r = cg.Robot.from_toml(config(name))
    cables = raw["cables"]
    assert r.n_cables == len(cables)
    assert r.dof == {"planar_point_mass": 2, "planar_rigid_body": 3, "spatial_point_mass": 3, "spatial_rigid_body": 6}[raw["motion"]]
    assert r.mass_kg == raw["platform"]["mass_kg"]
    a = np.array([list(c["anchor_in_world_m"]) + [0.0] * (3 - len(c["anchor_in_world_m"])) for c in cables])
    assert r.anchors_in_world.shape == (len(cables), 3)
    np.testing.assert_array_equal(r.anchors_in_world, a)
    g = list(raw["platform"]["gravity_in_world_m_s2"])
    np.testing.assert_array_equal(r.gravity, g + [0.0] * (3 - len(g)))
    # a counterweight cable's two limits are its constant tension m3 |g|
    g_norm = float(np.linalg.norm(g))
    kinds = [c.get("kind", "winch") for c in cables]
    assert r.cable_kinds == kinds
    lo = [c["counterweight_mass_kg"] * g_norm if k == "counterweight" else c["tension_min_n"] for c, k in zip(cables, kinds)]
    hi = [c["counterweight_mass_kg"] * g_norm if k == "counterweight" else c["tension_max_n"] for c, k in zip(cables, kinds)]
    np.testing.assert_allclose(r.tension_min, lo, rtol=1e-15)
    np.testing.assert_allclose(r.tension_max, hi, rtol=1e-15)
    assert r.counterweight_masses_kg == {i: c["counterweight_mass_kg"] for i, (c, k) in enumerate(zip(cables, kinds)) if k == "counterweight"}


def random_pose(r: cg.Robot, rng: np.random.Generator) -> np.ndarray:
    lo, hi = r.collision_box
    k = 2 if r.motion.startswith("planar") else 3
    p = lo[:k] + (hi[:k] - lo[:k]) * rng.uniform(0.2, 0.8, k)
    rot = rng.uniform(-0.3, 0.3, r.dof - k)
    return np.concatenate([p, rot])


@given(st.sampled_from(ALL), st.integers(0, 10_000))
@settings(max_examples=40, deadline=None)
def test_ik_lengths_units_and_structure(name: str, seed: int) -> None:
    r = cg.Robot.from_toml(config(name))
    x = random_pose(r, np.random.default_rng(seed))
    ik = r.inverse_kinematics(x)
    if r.motion.endswith("point_mass"):
        p = np.zeros(3)
        p[: r.dof] = x
        v = r.anchors_in_world - p
        np.testing.assert_allclose(ik["lengths"], np.linalg.norm(v, axis=1), rtol=1e-14)
        np.testing.assert_allclose(ik["unit_vectors"], v / np.linalg.norm(v, axis=1, keepdims=True), atol=1e-14)
        np.testing.assert_allclose(ik["structure_matrix"], ik["unit_vectors"][:, : r.dof].T, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(ik["unit_vectors"], axis=1), 1.0, atol=1e-12)
    assert np.array_equal(r.structure_matrix(x), ik["structure_matrix"])
    # S^T = -dL/dx (virtual work) for the translational rows: finite differences
    h = 1e-6
    k = 2 if r.motion.startswith("planar") else 3
    for j in range(k):
        e = np.zeros(r.dof)
        e[j] = h
        dl = (r.cable_lengths(x + e) - r.cable_lengths(x - e)) / (2 * h)
        np.testing.assert_allclose(-dl, ik["structure_matrix"][j], atol=1e-7)


@given(st.sampled_from(["planar_square_4", "stadium_camera", "spatial_cube_4", "prototype_2dof", "ipanema_8", "planar_rigid_4"]), st.integers(0, 10_000))
@settings(max_examples=30, deadline=None)
def test_fk_inverts_ik(name: str, seed: int) -> None:
    r = cg.Robot.from_toml(config(name))
    x = random_pose(r, np.random.default_rng(seed))
    lengths = r.cable_lengths(x)
    pose, status = r.forward_kinematics(lengths, hint=x + 1e-3)
    assert status in ("solved", "ambiguous")
    np.testing.assert_allclose(pose, x, atol=1e-7)
    if r.motion.endswith("point_mass"):
        sel = list(range(r.dof))
        pose, status = r.forward_kinematics(lengths, cables=sel, hint=x)
        np.testing.assert_allclose(pose, x, atol=1e-7)


def test_bit_for_bit_against_rust(reference) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(11)
    cases = []
    for name in ALL:
        r = cg.Robot.from_toml(config(name))
        for _ in range(3):
            cases.append((name, r, random_pose(r, rng)))
    reqs = []
    for name, r, x in cases:
        reqs.append({"fn": "ik", "config": config(name), "pose": bits(x)})
        reqs.append({"fn": "fk", "config": config(name), "lengths": bits(r.cable_lengths(x)), "cables": None, "hint": bits(x + 1e-3)})
    out = iter(reference(reqs))
    for name, r, x in cases:
        ik, ref = r.inverse_kinematics(x), next(out)
        assert same_bits(ik["lengths"], unbits(ref["lengths"]))
        assert same_bits(ik["structure_matrix"], unbits(ref["S"]))
        assert same_bits(ik["unit_vectors"], unbits(ref["u"]))
        pose, _ = r.forward_kinematics(r.cable_lengths(x), hint=x + 1e-3)
        assert same_bits(pose, unbits(next(out)["pose"]))


def test_simulate_hold_and_free_fall() -> None:
    r = cg.Robot.from_toml(config("stadium_camera"))
    x0 = r.home_pose
    hold = r.simulate(x0, np.zeros(3), 0.5)
    # static-equilibrium tensions hold the platform (elastic cables: tiny sag only)
    assert np.max(np.abs(hold["pose"] - x0)) < 1e-3
    np.testing.assert_allclose(r.structure_matrix(x0) @ hold["tension"][-1] + r.mass_kg * r.gravity, 0.0, atol=1e-3 * r.mass_kg * 9.81)
    fall = r.simulate(x0, np.array([1.0, 0.0, 0.0]), 0.3, cut_cables=[0, 1, 2, 3])
    t = fall["t"]
    expected = x0 + np.outer(t, [1.0, 0.0, 0.0]) + 0.5 * np.outer(t**2, r.gravity)
    np.testing.assert_allclose(fall["pose"], expected, atol=1e-9)
    assert np.all(fall["tension"] == 0.0)


def test_simulate_counterweight_hold_and_release() -> None:
    """The thesis prototype as built: A3 a hanging mass m3 (constant tension m3 |g| at rest,
    its command entry ignored). Held at home by the static tensions; cutting A3 (the release)
    leaves the two winches' constant commands pulling against the weight alone, so the
    platform starts with the acceleration (S_w tau_w + m g) / m, the counterweight's force gone.
    """
    name = "prototype_2dof_counterweight"
    raw = tomllib.loads(Path(config(name)).read_text())
    r = cg.Robot.from_toml(config(name))
    assert r.cable_kinds == ["winch", "winch", "counterweight"]
    m3 = raw["cables"][2]["counterweight_mass_kg"]
    g = np.array(raw["platform"]["gravity_in_world_m_s2"], dtype=float)
    x0 = r.home_pose
    hold = r.simulate(x0, np.zeros(2), 0.5)
    assert np.max(np.abs(hold["pose"] - x0)) < 1e-3
    # the counterweight pulls with m3 |g| along its cable (the hanging mass at rest)
    np.testing.assert_allclose(hold["tension"][-1][2], m3 * np.linalg.norm(g), rtol=2e-3)
    # static balance by hand: S tau + m g = 0 with the measured tensions
    u = r.anchors_in_world[:, :2] - x0
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    np.testing.assert_allclose(u.T @ hold["tension"][-1] + r.mass_kg * g, 0.0, atol=2e-3 * r.mass_kg * 9.81)
    # commanding A3 does nothing: the same run with another entry for it
    other = r.simulate(x0, np.zeros(2), 0.5, tensions=np.append(hold["commanded"][0][:2], 50.0))
    np.testing.assert_allclose(other["pose"], hold["pose"], atol=1e-12)
    # the release: the winches' static tensions against the weight alone
    rel = r.simulate(x0, np.zeros(2), 0.02, cut_cables=[2], tensions=hold["commanded"][0])
    t_w = hold["tension"][-1][:2]
    a0 = (u[:2].T @ t_w + r.mass_kg * g) / r.mass_kg
    k = 5  # 5 ms: before the pose moves the cable directions appreciably
    np.testing.assert_allclose(rel["pose"][k] - x0, 0.5 * a0 * rel["t"][k] ** 2, rtol=0.1, atol=1e-7)
    assert np.all(rel["tension"][1:, 2] == 0.0)


def test_simulate_python_controller() -> None:
    r = cg.Robot.from_toml(config("planar_square_4"))
    calls = []

    def ctrl(t: float, pose: np.ndarray, twist: np.ndarray) -> np.ndarray:
        calls.append(t)
        return np.array([30.0, 30.0, 30.0, 30.0])

    tr = r.simulate([0.0, 0.0], [0.0, 0.0], 0.01, controller=ctrl, control_period=1e-3)
    assert len(calls) == 10 and calls[0] == 0.0
    np.testing.assert_allclose(tr["pose"][-1], 0.0, atol=1e-9)  # symmetric pull at the centre
    with pytest.raises(cg.ShapeError):
        r.simulate([0.0, 0.0], [0.0, 0.0], 0.01, controller=lambda t, p, v: np.zeros(3))
