"""Linear recovery of the planar square robot after cable 0 breaks, closed loop on the
simulator: path to the safe point and commanded tensions (Figs. 4.6-4.7-like)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from _common import CONFIGS, out_dir

import cdpr_guard as cg

out = out_dir(__doc__ or "")
robot = cg.Robot.from_toml(CONFIGS / "planar_square_4.toml")
lr = cg.LinearRecovery(robot, 0)
tr = lr.run(robot, [0.2, 0.1], [0.3, 0.2], 3.0)
fig, (a, b) = plt.subplots(1, 2, figsize=(12, 5))
phases = np.array(tr["phase"])
for ph, c in (("connecting_path", "tab:orange"), ("straight_line", "tab:blue"), ("hold", "tab:green")):
    k = phases == ph
    a.plot(tr["pose"][k, 0], tr["pose"][k, 1], ".", ms=2, color=c, label=ph)
a.plot(*lr.safe_point[:2], "r*", ms=12, label="safe point")
an = robot.anchors_in_world
a.plot(an[:, 0], an[:, 1], "ks")
a.set_aspect("equal")
a.legend(fontsize=8)
a.set_title("path after cable 0 breaks")
for i in range(robot.n_cables):
    b.plot(tr["t"], tr["commanded"][:, i], label=f"cable {i}")
b.set_xlabel("t [s]")
b.set_ylabel("commanded tension [N]")
b.legend(fontsize=8)
fig.tight_layout()
fig.savefig(out / "linear_recovery_closed_loop.png", dpi=110)
print(f"final pose {tr['pose'][-1]}, speed {np.linalg.norm(tr['twist'][-1]):.2e} m/s, phase {tr['phase'][-1]}")
print(f"wrote {out / 'linear_recovery_closed_loop.png'}")
