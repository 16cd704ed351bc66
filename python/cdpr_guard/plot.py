"""matplotlib figures in the style of the thesis (Agg-safe; every function returns the figure).

- :func:`wrench_polygon`: available wrench set of a planar problem with the WEC segment
  along a direction (Fig. 3.3).
- :func:`force_map`: capacity margin / WEC over the workspace of a planar robot, optionally
  after a cable failure (Fig. 4.3).
- :func:`recovery_path`: an elliptical recovery path in 3-D with anchors, failure and landing
  points (Figs. 5.9-5.10), or in the plane for planar robots.
- :func:`tension_profile`: feed-forward tensions of a plan over time (Figs. 5.13-5.14).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from cdpr_guard._native import EllipsePlan, Robot, capacity_margin, wec

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["force_map", "recovery_path", "tension_profile", "wrench_polygon", "zonotope_vertices"]

Array = npt.NDArray[np.float64]


def _axes(ax: Axes | None, projection: str | None = None) -> tuple[Figure, Axes]:
    import matplotlib.pyplot as plt

    if ax is not None:
        fig = ax.get_figure()
        assert fig is not None
        return fig, ax  # type: ignore[return-value]
    fig = plt.figure(figsize=(6.4, 5.2))
    return fig, fig.add_subplot(111, projection=projection)


def zonotope_vertices(structure_matrix: Array, tau_min: Any, tau_max: Any, external_wrench: Any = None) -> Array:
    """Vertices (counter-clockwise, shape (k, 2)) of the 2-D available wrench set
    ``{S tau + w_ext : tau_min <= tau <= tau_max}``: convex hull of the box corners."""
    s = np.asarray(structure_matrix, dtype=np.float64)
    n, m = s.shape
    if n != 2:
        raise ValueError("zonotope_vertices draws planar (2 x m) problems")
    lo = np.broadcast_to(np.asarray(tau_min, dtype=np.float64), (m,))
    hi = np.broadcast_to(np.asarray(tau_max, dtype=np.float64), (m,))
    corners = np.array([[(hi[i] if (k >> i) & 1 else lo[i]) for i in range(m)] for k in range(1 << m)])
    pts = corners @ s.T
    if external_wrench is not None:
        pts = pts + np.asarray(external_wrench, dtype=np.float64)
    pts = np.unique(np.round(pts, 12), axis=0)
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def cross(o: Array, a: Array, b: Array) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    lower: list[Array] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[Array] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def wrench_polygon(
    structure_matrix: Array,
    tau_min: Any,
    tau_max: Any,
    direction: Any,
    external_wrench: Any = None,
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """Fig. 3.3: the available wrench polygon and the WEC segment along ``direction``."""
    fig, ax = _axes(ax)
    v = zonotope_vertices(structure_matrix, tau_min, tau_max, external_wrench)
    closed = np.vstack([v, v[:1]])
    ax.fill(closed[:, 0], closed[:, 1], alpha=0.25, color="tab:blue", label="available wrench set")
    ax.plot(closed[:, 0], closed[:, 1], color="tab:blue", lw=1.2)
    d = np.asarray(direction, dtype=np.float64)
    res = wec(structure_matrix, tau_min, tau_max, d, external_wrench)
    u = d / np.linalg.norm(d)
    if res.status != "infeasible":
        seg = np.outer([res.lambda_min, res.lambda_max], d)
        ax.plot(seg[:, 0], seg[:, 1], color="tab:red", lw=2.5, label="WEC segment")
        ax.plot(*seg[1], "o", color="tab:red")
        ax.annotate(r"$\lambda_{max} d$", seg[1], textcoords="offset points", xytext=(6, 6))
        ax.annotate(r"$\lambda_{min} d$", seg[0], textcoords="offset points", xytext=(6, -12))
    r = float(np.max(np.abs(v))) * 1.15
    ax.plot([-r * u[0], r * u[0]], [-r * u[1], r * u[1]], ls="--", color="gray", lw=0.8, label="direction d")
    ax.plot(0, 0, "k+", ms=10)
    ax.set_xlabel("$f_x$ [N]")
    ax.set_ylabel("$f_y$ [N]")
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or f"WEC: lambda in [{res.lambda_min:.1f}, {res.lambda_max:.1f}] N")
    return fig


def _point_structure(robot: Robot, p: Array, cables: list[int]) -> Array:
    a = robot.anchors_in_world[cables, : robot.dof]
    dv = a - p
    return (dv / np.linalg.norm(dv, axis=1, keepdims=True)).T


def force_map(
    robot: Robot,
    broken_cable: int | None = None,
    tension_max: float | None = None,
    quantity: str = "margin",
    direction: Any = None,
    grid: int = 60,
    ax: Axes | None = None,
) -> Figure:
    """Fig. 4.3: a map over the collision box of a planar point-mass robot.

    ``quantity="margin"``: capacity margin of static equilibrium (N) with the intact cables;
    ``quantity="wec"``: ``lambda_max`` along ``direction`` (N). ``tension_max`` caps every
    cable's upper limit (the after-failure safety cap). Infeasible poses are masked.
    """
    if robot.dof != 2 or robot.motion != "planar_point_mass":
        raise ValueError("force_map draws planar point-mass robots")
    cables = [i for i in range(robot.n_cables) if i != broken_cable]
    lo_all = robot.tension_min[cables]
    hi_all = robot.tension_max[cables]
    if tension_max is not None:
        hi_all = np.minimum(hi_all, tension_max)
    w_ext = robot.mass_kg * robot.gravity[:2]
    bmin, bmax = robot.collision_box
    eps = 1e-3 * (bmax[:2] - bmin[:2])
    xs = np.linspace(bmin[0] + eps[0], bmax[0] - eps[0], grid)
    ys = np.linspace(bmin[1] + eps[1], bmax[1] - eps[1], grid)
    z = np.full((grid, grid), np.nan)
    for iy, y in enumerate(ys):
        for ix, x in enumerate(xs):
            s = _point_structure(robot, np.array([x, y]), cables)
            if quantity == "margin":
                r = capacity_margin(s, lo_all, hi_all, None, w_ext)
                z[iy, ix] = r.margin if r.feasible else np.nan
            else:
                d = np.asarray(direction if direction is not None else [1.0, 0.0], dtype=np.float64)
                w = wec(s, lo_all, hi_all, d, w_ext)
                z[iy, ix] = w.lambda_max if w.status == "feasible" else np.nan
    fig, ax = _axes(ax)
    cs = ax.contourf(xs, ys, z, levels=20, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="capacity margin [N]" if quantity == "margin" else r"$\lambda_{max}$ [N]")
    a = robot.anchors_in_world
    ax.plot(a[:, 0], a[:, 1], "ks", ms=7)
    for i, (x, y) in enumerate(a[:, :2]):
        ax.annotate(f"{i}" + (" (broken)" if i == broken_cable else ""), (x, y), textcoords="offset points", xytext=(5, 5))
    for name, p in robot.safe_points.items():
        ax.plot(p[0], p[1], "r*", ms=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    what = "margin" if quantity == "margin" else "WEC"
    ax.set_title(f"{robot.name}: {what}" + (f", cable {broken_cable} broken" if broken_cable is not None else ""))
    return fig


def recovery_path(
    plan: EllipsePlan,
    robot: Robot | None = None,
    n: int = 800,
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """Figs. 5.9-5.10: the recovery path (3-D for spatial robots, x-y for planar ones) with the
    failure point, the landing point and the anchors."""
    t = np.linspace(0.0, plan.duration, n)
    p, _, _ = plan.sample(t)
    spatial = plan.dim == 3
    fig, ax = _axes(ax, "3d" if spatial else None)
    k = slice(None) if spatial else slice(0, 2)
    ax.plot(*p[:, k].T, color="tab:blue", lw=1.5, label="recovery path")
    ax.plot(*p[0, k], "o", color="tab:red", label="failure point")
    ax.plot(*plan.center[k], "*", color="tab:green", ms=12, label="landing point $p_c$")
    if plan.brake_duration > 0:
        pb, _, _ = plan.sample(np.array([plan.brake_duration]))
        ax.plot(*pb[0, k], "^", color="tab:orange", label="end of braking")
    if robot is not None:
        a = robot.anchors_in_world
        ax.plot(*a[:, k].T, "ks", ms=6, label="anchors")
    labels = ["x [m]", "y [m]", "z [m]"]
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    if spatial:
        ax.set_zlabel(labels[2])  # type: ignore[attr-defined]
    else:
        ax.set_aspect("equal")
    ax.legend(fontsize=8)
    ax.set_title(title or f"elliptical recovery, T = {plan.duration:.2f} s, omega = {plan.omega:.3f} rad/s")
    return fig


def tension_profile(
    plan: EllipsePlan,
    tension_max: float | None = None,
    n: int = 1500,
    ax: Axes | None = None,
    title: str | None = None,
    cable_names: list[str] | None = None,
) -> Figure:
    """Figs. 5.13-5.14: the feed-forward tensions of the intact cables over the plan."""
    t = np.linspace(0.0, plan.duration, n)
    tau = plan.tensions(t)
    fig, ax = _axes(ax)
    for i in range(tau.shape[1]):
        if np.all(tau[:, i] == 0.0):
            continue
        name = cable_names[i] if cable_names else f"cable {i}"
        ax.plot(t, tau[:, i], lw=1.3, label=name)
    if tension_max is not None:
        ax.axhline(tension_max, color="k", ls="--", lw=0.8, label=r"$\tau_{max}$")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tension [N]")
    ax.legend(fontsize=8)
    ax.set_title(title or "feed-forward tensions")
    return fig
