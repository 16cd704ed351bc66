"""Figs. 5.9/5.10-like: elliptical recovery of the stadium camera (thesis 5.5) after cable 3
(A4) breaks at p_f = (84.26, -57.48, -13.53) m, v_f = (6.35, -3.53, -0.79) m/s, with the
heuristic and barycenter landing points; Fig. 5.13-like tensions of the heuristic plan."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from _common import CONFIGS, out_dir

import cdpr_guard as cg
from cdpr_guard import plot

out = out_dir(__doc__ or "")
robot = cg.Robot.from_toml(CONFIGS / "stadium_camera.toml")
planner = cg.EllipsePlanner(robot, 3)
p_f = np.array([84.26, -57.48, -13.53])
v_f = np.array([6.35, -3.53, -0.79])
lim = planner.limits(p_f, v_f)
print(f"v_f,max = {lim.v_f_max:.3f} m/s, |v_f| = {np.linalg.norm(v_f):.3f} m/s, z_max = {lim.z_max:.3f} m")

fig = plt.figure(figsize=(13, 5.5))
for k, strategy in enumerate(["heuristic", "barycenter"]):
    plan = planner.plan(p_f, v_f, strategy=strategy)
    rep = plan.verify(1e-3)
    print(f"{strategy:10s}: p_c = {np.round(plan.center, 2)}, T = {plan.duration:.2f} s, omega = {plan.omega:.4f} rad/s, "
          f"verified = {rep.passed}, tensions in [{rep.min_tension:.1f}, {rep.max_tension:.1f}] N")
    ax = fig.add_subplot(1, 2, k + 1, projection="3d")
    plot.recovery_path(plan, robot, ax=ax, title=f"Fig. 5.{9 + k}: {strategy}, T = {plan.duration:.2f} s")
fig.tight_layout()
fig.savefig(out / "fig5_9_5_10_stadium_recovery.png", dpi=110)

plan = planner.plan(p_f, v_f, strategy="heuristic")
fig2 = plot.tension_profile(plan, tension_max=None, cable_names=robot.cable_names,
                            title="Fig. 5.13: tensions of the intact cables (heuristic landing point)")
fig2.savefig(out / "fig5_13_tensions.png", dpi=110)
exact = planner.plan(p_f, v_f, strategy="heuristic", exact_time=True)
print(f"exact minimum time: {exact.duration:.2f} s (conservative {plan.duration:.2f} s)")
print(f"wrote {out / 'fig5_9_5_10_stadium_recovery.png'} and {out / 'fig5_13_tensions.png'}")
