"""Fig. 4.3-like: capacity margin of static equilibrium over the planar square robot's
workspace, before and after cable 0 breaks (tension cap 70 N), with the safe points."""

from __future__ import annotations

import matplotlib.pyplot as plt
from _common import CONFIGS, out_dir

import cdpr_guard as cg
from cdpr_guard import plot

out = out_dir(__doc__ or "")
robot = cg.Robot.from_toml(CONFIGS / "planar_square_4_ch4.toml")
fig, axes = plt.subplots(1, 2, figsize=(12, 5))
plot.force_map(robot, None, quantity="wec", direction=[1.0, 0.0], grid=70, ax=axes[0])
plot.force_map(robot, 0, quantity="wec", direction=[1.0, 0.0], grid=70, ax=axes[1])
fig.suptitle("Fig. 4.3: force exertable along +x (WEC lambda_max), intact vs cable 0 broken")
fig.tight_layout()
fig.savefig(out / "fig4_3_force_map.png", dpi=110)
fig2 = plot.force_map(robot, 0, quantity="margin", grid=70)
fig2.savefig(out / "fig4_3_margin_cable0.png", dpi=110)
print(f"wrote {out / 'fig4_3_force_map.png'} and {out / 'fig4_3_margin_cable0.png'}")
