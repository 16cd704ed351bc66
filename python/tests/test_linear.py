"""Linear recovery: per-cycle tensions within the after-failure limits, the closed loop
comes to rest, bit for bit vs Rust."""

from __future__ import annotations

import numpy as np
from conftest import bits, config, same_bits, unbits
from hypothesis import given, settings
from hypothesis import strategies as st

import cdpr_guard as cg

SQUARE = cg.Robot.from_toml(config("planar_square_4"))


@given(st.integers(0, 3), st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.sampled_from([None, 50.0]))
@settings(max_examples=60, deadline=None)
def test_step_tensions_within_after_failure_limits(broken: int, x: float, y: float, vx: float, vy: float, cap: float | None) -> None:
    lr = cg.LinearRecovery(SQUARE, broken, tension_max_after=cap)
    lo, hi = lr.tension_min_after, lr.tension_max_after
    assert hi[broken] == 0.0 and lo[broken] == 0.0
    if cap is not None:
        assert np.all(hi <= cap)
    pos, vel = np.array([x, y]), np.array([vx, vy])
    for _ in range(5):
        tau = lr.step(pos, vel)
        assert tau.shape == (4,) and tau[broken] == 0.0
        assert np.all(tau >= lo - 1e-9) and np.all(tau <= hi + 1e-9)
        assert lr.phase in ("connecting_path", "straight_line", "hold", "infeasible")
        # Euler step of the rigid platform under the commanded tensions
        acc = (SQUARE.structure_matrix(pos) @ tau) / SQUARE.mass_kg
        vel = vel + 1e-3 * acc
        pos = pos + 1e-3 * vel


def test_closed_loop_comes_to_rest() -> None:
    lr = cg.LinearRecovery(SQUARE, 0)
    tr = lr.run(SQUARE, [0.2, 0.1], [0.3, 0.2], 3.0)
    assert tr["phase"][0] == "connecting_path" and tr["phase"][-1] == "hold"
    assert {"connecting_path", "straight_line", "hold"} <= set(tr["phase"])
    assert np.linalg.norm(tr["twist"][-1]) < 1e-3
    assert np.all(tr["tension"][:, 0] == 0.0)
    # at rest the true tensions balance (zero gravity plane): S tau = 0
    s = SQUARE.structure_matrix(tr["pose"][-1])
    assert np.linalg.norm(s @ tr["tension"][-1]) < 0.5
    # after the connecting path the platform heads for the safe point along a line: with the
    # elastic cables of the simulator the drift off that line stays below 10 % of the travel
    ph = list(tr["phase"])
    k, kh = ph.index("straight_line"), ph.index("hold")
    p0 = tr["pose"][k]
    d = (lr.safe_point[:2] - p0) / np.linalg.norm(lr.safe_point[:2] - p0)
    rel = tr["pose"][k:kh] - p0
    drift = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0])
    travel = float(np.linalg.norm(tr["pose"][kh] - p0))
    assert travel > 0.1 and float(np.max(drift)) < 0.1 * travel
    assert np.linalg.norm(tr["pose"][-1] - lr.safe_point[:2]) < np.linalg.norm(tr["pose"][0] - lr.safe_point[:2])


def test_bit_for_bit_against_rust(reference) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(5)
    states = [(rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.5, 0.5, 2)) for _ in range(40)]
    reqs = []
    for broken, cap in ((0, None), (2, 40.0)):
        reqs.append({"fn": "linear", "config": config("planar_square_4"), "broken": [broken], "safe_point": None,
                     "tension_max_after": None if cap is None else bits(cap),
                     "states": [{"pose": bits(p), "twist": bits(v)} for p, v in states]})
    for (broken, cap), ref in zip(((0, None), (2, 40.0)), reference(reqs)):
        lr = cg.LinearRecovery(SQUARE, broken, tension_max_after=cap)
        got = np.concatenate([lr.step(p, v) for p, v in states])
        assert same_bits(got, unbits(ref["tau"]))
        assert same_bits(lr.tension_max_after, unbits(ref["tension_max_after"]))
