//! Off-line analysis per failure scenario (4.2.1): residual static-equilibrium
//! workspace on a grid, capacity margin (minimum force guaranteed in every
//! direction, via wec-zonotope), the default safe point (maximum capacity margin,
//! grid + local compass refinement) and the list of scenarios (each broken
//! cable, and pairs of broken cables that keep a workspace). Allocates: not for
//! the control cycle.

use crate::error::RecoveryError;
use crate::model::Model;
use crate::{MAX_CABLES, MAX_DOF};
use cdpr_model::Robot;
use wec_zonotope::{MarginStatus, WrenchZonotope};

/// Evaluates capacity margins of one failure scenario.
#[derive(Debug, Clone)]
pub struct ScenarioAnalyzer {
    model: Model,
    lo: [f64; MAX_CABLES],
    hi: [f64; MAX_CABLES],
    zono: WrenchZonotope,
    home: [f64; MAX_DOF],
    box_min: [f64; 3],
    box_max: [f64; 3],
    /// Anchors of the intact cables (world, m).
    anchors: Vec<[f64; 3]>,
}

/// The safe point of a scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafePoint {
    /// Position in world (m; z = 0 for planar robots).
    pub position_in_world_m: [f64; 3],
    /// Capacity margin there (N): the force guaranteed in every direction.
    pub capacity_margin_n: f64,
}

/// Grid of the residual workspace.
#[derive(Debug, Clone)]
pub struct ResidualWorkspace {
    /// Grid points (world, m).
    pub points: Vec<[f64; 3]>,
    /// Capacity margin at each point (N; negative outside).
    pub margin_n: Vec<f64>,
    /// Static equilibrium feasible at each point.
    pub feasible: Vec<bool>,
}

impl ResidualWorkspace {
    /// Fraction of feasible grid points.
    #[must_use]
    pub fn feasible_fraction(&self) -> f64 {
        let n = self.feasible.iter().filter(|f| **f).count();
        n as f64 / self.feasible.len().max(1) as f64
    }
}

impl ScenarioAnalyzer {
    /// Analyzer for `robot` with `broken` cables and the optional after-failure cap (N).
    pub fn new(
        robot: &Robot,
        broken: &[usize],
        tension_cap_n: Option<f64>,
    ) -> Result<Self, RecoveryError> {
        let model = Model::new(robot);
        let mut lo = [0.0; MAX_CABLES];
        let mut hi = [0.0; MAX_CABLES];
        for (i, c) in robot.cables().iter().enumerate().take(MAX_CABLES) {
            if broken.contains(&i) {
                continue;
            }
            lo[i] = c.tension_min_n;
            hi[i] = tension_cap_n.map_or(c.tension_max_n, |cap| {
                c.tension_max_n.min(cap).max(c.tension_min_n)
            });
        }
        for &b in broken {
            if b >= model.m() {
                return Err(RecoveryError::CableIndex {
                    index: b,
                    n_cables: model.m(),
                });
            }
        }
        let zono = WrenchZonotope::new(model.dof(), model.m())?;
        let mut home = [0.0; MAX_DOF];
        for (h, v) in home.iter_mut().zip(robot.home_pose()) {
            *h = *v;
        }
        let b = robot.collision_box();
        let anchors = robot
            .cables()
            .iter()
            .enumerate()
            .filter(|(i, _)| !broken.contains(i))
            .map(|(_, c)| c.anchor_in_world.into())
            .collect();
        Ok(Self {
            model,
            lo,
            hi,
            zono,
            home,
            box_min: [b.min_in_world.x, b.min_in_world.y, b.min_in_world.z],
            box_max: [b.max_in_world.x, b.max_in_world.y, b.max_in_world.z],
            anchors,
        })
    }

    fn pose(&self, p: &[f64; 3]) -> [f64; MAX_DOF] {
        let mut pose = self.home;
        let nf = self.model.n_force();
        pose[..nf].copy_from_slice(&p[..nf]);
        pose
    }

    /// Capacity margin (force components only, moment held at zero for rigid
    /// bodies) at position `p` with the home orientation, N. `None` if degenerate.
    pub fn margin(&mut self, p: &[f64; 3]) -> Option<f64> {
        let (dof, m) = (self.model.dof(), self.model.m());
        let pose = self.pose(p);
        if !self.model.update(&pose) {
            return None;
        }
        self.zono
            .compute(
                self.model.structure_matrix(),
                &self.lo[..m],
                &self.hi[..m],
                Some(self.model.w_ext()),
            )
            .ok()?;
        let mut mask = [false; MAX_DOF];
        for k in mask.iter_mut().take(self.model.n_force()) {
            *k = true;
        }
        let r = self
            .zono
            .capacity_margin_subspace(None, &mask[..dof])
            .ok()?;
        match r.status {
            MarginStatus::Degenerate { feasible } => Some(if feasible { 0.0 } else { -1.0 }),
            _ => Some(r.margin),
        }
    }

    /// Residual workspace on an `n_per_axis` grid over the collision box.
    pub fn residual_workspace(&mut self, n_per_axis: usize) -> ResidualWorkspace {
        let n = n_per_axis.max(2);
        let nf = self.model.n_force();
        let nz = if nf == 3 { n } else { 1 };
        let mut out = ResidualWorkspace {
            points: Vec::new(),
            margin_n: Vec::new(),
            feasible: Vec::new(),
        };
        for i in 0..n {
            for j in 0..n {
                for k in 0..nz {
                    let f = |a: usize, idx: usize| {
                        self.box_min[a]
                            + (self.box_max[a] - self.box_min[a]) * idx as f64 / (n - 1) as f64
                    };
                    let p = [f(0, i), f(1, j), if nf == 3 { f(2, k) } else { 0.0 }];
                    let mg = self.margin(&p).unwrap_or(-1.0);
                    out.points.push(p);
                    out.margin_n.push(mg);
                    out.feasible.push(mg >= 0.0);
                }
            }
        }
        out
    }

    /// Safe point: maximum capacity margin on the grid, refined by a pattern search
    /// over all axis and diagonal directions (step halving from the grid spacing
    /// down to 1e-4 of the box size).
    pub fn safe_point(&mut self, n_per_axis: usize) -> Option<SafePoint> {
        self.safe_point_with_clearance(n_per_axis, 0.0)
    }

    /// [`Self::safe_point`] restricted to points at least `clearance_m` from every
    /// intact cable's anchor (m). Without it, a suspended robot left with as many cables
    /// as DOF can have its maximum margin next to an anchor (the prototype with A2 cut:
    /// next to A3's anchor on the frame's side), where the cable is a few cm long, its
    /// axial stiffness `EA / L` is huge and the hold rings on a 1 kHz drive.
    pub fn safe_point_with_clearance(
        &mut self,
        n_per_axis: usize,
        clearance_m: f64,
    ) -> Option<SafePoint> {
        let nf = self.model.n_force();
        let clear = |anchors: &[[f64; 3]], q: &[f64; 3]| {
            anchors
                .iter()
                .all(|a| (0..nf).map(|k| (a[k] - q[k]).powi(2)).sum::<f64>().sqrt() >= clearance_m)
        };
        let ws = self.residual_workspace(n_per_axis);
        let (idx, _) = ws
            .margin_n
            .iter()
            .enumerate()
            .filter(|(i, m)| **m >= 0.0 && clear(&self.anchors, &ws.points[*i]))
            .max_by(|a, b| a.1.total_cmp(b.1))?;
        let mut best = ws.points[idx];
        let mut best_m = ws.margin_n[idx];
        let size = (0..nf)
            .map(|a| self.box_max[a] - self.box_min[a])
            .fold(0.0, f64::max);
        let mut step = size / (n_per_axis.max(2) - 1) as f64;
        while step > 1e-4 * size {
            let mut improved = false;
            // all 3^nf - 1 neighbour directions (the margin is a max-min: ridges run diagonally)
            let n_dirs = 3usize.pow(nf as u32);
            for code in 0..n_dirs {
                let mut q = best;
                let mut c = code;
                let mut moved = false;
                for a in 0..nf {
                    let o = (c % 3) as f64 - 1.0;
                    c /= 3;
                    if o != 0.0 {
                        moved = true;
                        q[a] = (q[a] + o * step).clamp(self.box_min[a], self.box_max[a]);
                    }
                }
                if !moved {
                    continue;
                }
                if clear(&self.anchors, &q)
                    && let Some(mq) = self.margin(&q)
                    && mq > best_m
                {
                    best = q;
                    best_m = mq;
                    improved = true;
                }
            }
            if !improved {
                step *= 0.5;
            }
        }
        Some(SafePoint {
            position_in_world_m: best,
            capacity_margin_n: best_m,
        })
    }
}

/// A failure scenario and the size of its residual workspace.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Broken cables (indices from 0).
    pub broken: Vec<usize>,
    /// Fraction of the grid inside the residual workspace.
    pub feasible_fraction: f64,
}

/// Every single-cable failure, and every two-cable failure whose residual
/// workspace is non-empty on the grid.
pub fn failure_scenarios(
    robot: &Robot,
    tension_cap_n: Option<f64>,
    n_per_axis: usize,
) -> Result<Vec<Scenario>, RecoveryError> {
    let m = robot.n_cables();
    let mut out = Vec::new();
    for i in 0..m {
        let mut a = ScenarioAnalyzer::new(robot, &[i], tension_cap_n)?;
        let f = a.residual_workspace(n_per_axis).feasible_fraction();
        out.push(Scenario {
            broken: vec![i],
            feasible_fraction: f,
        });
    }
    if m > robot.dof() + 1 || !robot.gravity_in_world_m_s2().iter().all(|g| *g == 0.0) {
        for i in 0..m {
            for j in (i + 1)..m {
                let mut a = ScenarioAnalyzer::new(robot, &[i, j], tension_cap_n)?;
                let f = a.residual_workspace(n_per_axis).feasible_fraction();
                if f > 0.0 {
                    out.push(Scenario {
                        broken: vec![i, j],
                        feasible_fraction: f,
                    });
                }
            }
        }
    }
    Ok(out)
}
