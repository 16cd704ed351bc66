"""WEC, capacity margin, zonotope and tension distribution: LP oracle, geometry, bit for bit."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import bits, matrix, same_bits, unbits
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

import cdpr_guard as cg


def problem(seed: int, n: int, m: int, with_wext: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    rng = np.random.default_rng(seed)
    s = rng.normal(size=(n, m))
    s /= np.linalg.norm(s, axis=0)
    lo = rng.uniform(0.0, 20.0, m)
    hi = lo + rng.uniform(5.0, 100.0, m)
    d = rng.normal(size=n)
    w = rng.normal(scale=5.0, size=n) if with_wext else None
    return s, lo, hi, d, w


def lp_extremes(s, lo, hi, d, w):  # type: ignore[no-untyped-def]
    """LP (3.2): max/min lambda s.t. S tau - lambda d = -w_ext, lo <= tau <= hi."""
    n, m = s.shape
    a_eq = np.hstack([s, -d[:, None]])
    b_eq = -(w if w is not None else np.zeros(n))
    bounds = [(lo[i], hi[i]) for i in range(m)] + [(None, None)]
    out = []
    for sign in (-1.0, 1.0):
        c = np.zeros(m + 1)
        c[-1] = -sign
        r = linprog(c, A_eq=a_eq, b_eq=b_eq, bounds=bounds, method="highs")
        out.append(r.x[-1] if r.status == 0 else None)
    return out[1], out[0]


@given(st.integers(0, 10_000), st.sampled_from([(2, 3), (2, 4), (3, 4), (3, 6), (4, 6), (6, 8)]), st.booleans())
@settings(max_examples=60, deadline=None)
def test_wec_matches_scipy_linprog(seed: int, size: tuple[int, int], with_wext: bool) -> None:
    s, lo, hi, d, w = problem(seed, *size, with_wext)
    lmax, lmin = lp_extremes(s, lo, hi, d, w)
    res = cg.wec(s, lo, hi, d, w)
    if lmax is None:
        assert res.status == "infeasible"
        return
    scale = float(np.sum(hi)) / float(np.linalg.norm(d))
    assert res.status in ("feasible", "origin_outside")
    assert res.lambda_max == pytest.approx(lmax, abs=1e-7 * scale)
    assert res.lambda_min == pytest.approx(lmin, abs=1e-7 * scale)
    assert (res.status == "feasible") == (lmin <= 1e-9 * scale and lmax >= -1e-9 * scale)
    if res.tensions == "found":
        we = w if w is not None else 0.0
        for lam, tau in ((res.lambda_max, res.tau_at_max), (res.lambda_min, res.tau_at_min)):
            assert np.all(tau >= lo - 1e-9) and np.all(tau <= hi + 1e-9)
            np.testing.assert_allclose(s @ tau + we, lam * d, atol=1e-7 * scale)
    # the facet walk (dual simplex over zonotope facets): same extremes, exact tensions
    fw = cg.wec(s, lo, hi, d, w, method="facet_walk")
    assert fw.status == res.status
    assert fw.lambda_max == pytest.approx(lmax, abs=1e-7 * scale)
    assert fw.lambda_min == pytest.approx(lmin, abs=1e-7 * scale)
    assert fw.tensions == "found" and fw.face_max is None
    we = w if w is not None else 0.0
    for lam, tau in ((fw.lambda_max, fw.tau_at_max), (fw.lambda_min, fw.tau_at_min)):
        assert np.all(tau >= lo) and np.all(tau <= hi)
        np.testing.assert_allclose(s @ tau + we, lam * d, atol=1e-9 * scale)
    lp = cg.wec(s, lo, hi, d, w, method="lp")
    assert lp.lambda_max == pytest.approx(lmax, abs=1e-6 * scale)
    assert lp.lambda_min == pytest.approx(lmin, abs=1e-6 * scale)


def test_scalar_and_vector_bounds_agree() -> None:
    s, _, _, d, _ = problem(1, 2, 4, False)
    a = cg.wec(s, 10.0, 70.0, d)
    b = cg.wec(s, np.full(4, 10.0), np.full(4, 70.0), d)
    assert a.lambda_max == b.lambda_max and a.lambda_min == b.lambda_min


@given(st.integers(0, 10_000), st.sampled_from([(2, 4), (3, 4), (3, 5)]))
@settings(max_examples=30, deadline=None)
def test_zonotope_contains_every_box_corner(seed: int, size: tuple[int, int]) -> None:
    s, lo, hi, _, w = problem(seed, *size, True)
    z = cg.wrench_zonotope(s, lo, hi, w)
    assert z.status == "full_dimensional"
    np.testing.assert_allclose(np.linalg.norm(z.normals, axis=1), 1.0, atol=1e-12)
    corners = np.array(list(itertools.product(*zip(lo, hi))))
    wr = corners @ s.T + w
    scale = float(np.sum(hi))
    assert np.all(wr @ z.normals.T <= z.offsets + 1e-9 * scale)
    # every half-space is supporting: some corner attains it
    gap = (z.offsets - wr @ z.normals.T).min(axis=0)
    np.testing.assert_allclose(gap, 0.0, atol=1e-8 * scale)


@given(st.integers(0, 10_000))
@settings(max_examples=30, deadline=None)
def test_capacity_margin_is_min_slack(seed: int) -> None:
    s, lo, hi, _, w = problem(seed, 2, 4, True)
    z = cg.wrench_zonotope(s, lo, hi, w)
    rng = np.random.default_rng(seed)
    w_req = rng.normal(scale=20.0, size=2)
    r = cg.capacity_margin(s, lo, hi, w_req, w)
    expected = float(np.min(z.offsets - z.normals @ w_req))
    assert r.margin == pytest.approx(expected, abs=1e-9 * np.sum(hi))
    assert r.status == ("inside" if expected >= 0 else "outside")
    tau, status, _ = cg.tension_distribution(s, lo, hi, w_req, w)
    if r.margin > 1e-6:
        assert status == "feasible"
    if status == "feasible":
        np.testing.assert_allclose(s @ tau + w, w_req, atol=1e-8 * np.sum(hi))
        assert np.all(tau >= lo - 1e-9) and np.all(tau <= hi + 1e-9)


def test_bit_for_bit_against_rust(reference) -> None:  # type: ignore[no-untyped-def]
    cases = [problem(seed, n, m, bool(seed % 2)) for seed, (n, m) in enumerate([(2, 4), (2, 3), (3, 4), (3, 6), (6, 8), (4, 5)] * 3)]
    reqs = []
    for i, (s, lo, hi, d, w) in enumerate(cases):
        common = {"S": matrix(s), "tau_min": bits(lo), "tau_max": bits(hi), "w_ext": bits(w)}
        reqs.append({"fn": "wec", **common, "d": bits(d), "method": "lp" if i % 5 == 0 else "hyperplane"})
        reqs.append({"fn": "margin", **common, "w_req": bits(d)})
        reqs.append({"fn": "zonotope", **common})
        reqs.append({"fn": "distribution", **common, "w_req": bits(d * 0.1)})
    out = iter(reference(reqs))
    for i, (s, lo, hi, d, w) in enumerate(cases):
        # Fortran order on odd cases: conversions must not change a bit
        sm = np.asfortranarray(s) if i % 2 else s
        r, ref = cg.wec(sm, lo, hi, d, w, method="lp" if i % 5 == 0 else "hyperplane"), next(out)
        assert same_bits(r.lambda_max, unbits(ref["lambda_max"])) and same_bits(r.lambda_min, unbits(ref["lambda_min"]))
        assert same_bits(r.tau_at_max, unbits(ref["tau_at_max"])) and same_bits(r.tau_at_min, unbits(ref["tau_at_min"]))
        ref = next(out)
        assert same_bits(cg.capacity_margin(sm, lo, hi, d, w).margin, unbits(ref["margin"]))
        z, ref = cg.wrench_zonotope(sm, lo, hi, w), next(out)
        assert same_bits(z.normals, unbits(ref["normals"])) and same_bits(z.offsets, unbits(ref["offsets"]))
        tau, _, _ = cg.tension_distribution(sm, lo, hi, d * 0.1, w)
        assert same_bits(tau, unbits(next(out)["tau"]))


def test_thesis_example_square() -> None:
    """Planar point mass at the centre of a 2 m square, tensions in [20, 70] N: along +x the
    two cables on the +x side pull fully, the others minimally: lambda = 2*(70-20)/sqrt(2)."""
    p = np.zeros(2)
    anchors = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    s = ((anchors - p) / np.linalg.norm(anchors - p, axis=1, keepdims=True)).T
    r = cg.wec(s, 20.0, 70.0, np.array([1.0, 0.0]))
    assert r.status == "feasible"
    assert r.lambda_max == pytest.approx(2 * 50 / np.sqrt(2), rel=1e-12)
    assert r.lambda_min == pytest.approx(-2 * 50 / np.sqrt(2), rel=1e-12)
