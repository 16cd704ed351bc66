"""Fig. 3.3-like: available wrench polygon of a planar 4-cable point mass with the WEC segment.

Planar point mass at (0.5, 0.3) m in a 2 m square (anchors at the corners), tensions in
[20, 70] N, direction of interest at 135 degrees.
"""

from __future__ import annotations

import numpy as np
from _common import out_dir

import cdpr_guard as cg
from cdpr_guard import plot

out = out_dir(__doc__ or "")
p = np.array([0.5, 0.3])
anchors = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
s = ((anchors - p) / np.linalg.norm(anchors - p, axis=1, keepdims=True)).T
d = np.array([np.cos(0.75 * np.pi), np.sin(0.75 * np.pi)])
res = cg.wec(s, 20.0, 70.0, d)
fig = plot.wrench_polygon(s, 20.0, 70.0, d, title=f"Fig. 3.3: WEC along 135 deg, lambda_max = {res.lambda_max:.2f} N")
fig.savefig(out / "fig3_3_wec_polygon.png", dpi=120)
print(f"lambda_min = {res.lambda_min:.3f} N, lambda_max = {res.lambda_max:.3f} N, tau_at_max = {res.tau_at_max}")
print(f"wrote {out / 'fig3_3_wec_polygon.png'}")
