//! Sector tables of 4.2.1 for planar robots: the residual workspace is split
//! into radial sectors around the safe point; along straight lines to the safe
//! point (rays every `ray_step_rad` inside each sector) the WEC along the
//! direction towards the safe point gives `[lambda_min, lambda_max]` at each
//! distance; the sector keeps the conservative bounds (largest minimum, smallest
//! maximum over its rays) per distance bin. Saved as JSON stamped with the
//! robot's config hash; loading for another configuration is
//! [`RecoveryError::StaleTable`]. Off-line (allocates).

use crate::error::RecoveryError;
use crate::planner::{LinearRecovery, PlatformState};
use crate::settings::RecoverySettings;
use cdpr_model::Robot;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Format version of the JSON file.
pub const SECTOR_TABLE_FORMAT: u32 = 1;

/// Conservative force bounds of one sector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sector {
    /// Start angle of the sector around the safe point (rad, world x axis = 0).
    pub angle_from_rad: f64,
    /// End angle (rad).
    pub angle_to_rad: f64,
    /// Per distance bin `k` (distance `k * distance_step_m` from the safe point):
    /// the largest `lambda_min` over the sector's rays (N, force towards the SP;
    /// `None` where no ray of the sector reaches or the WEC is empty).
    pub force_min_n: Vec<Option<f64>>,
    /// Per distance bin: the smallest `lambda_max` over the rays (N).
    pub force_max_n: Vec<Option<f64>>,
}

/// Sector table of one failure scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SectorTable {
    /// Format version ([`SECTOR_TABLE_FORMAT`]).
    pub format: u32,
    /// Robot name.
    pub robot_name: String,
    /// `Robot::config_hash()` of the robot the table was computed for.
    pub config_hash: u64,
    /// Broken cables.
    pub broken_cables: Vec<usize>,
    /// After-failure cap on tau_max used (N).
    pub tension_max_after_failure_n: Option<f64>,
    /// Safe point (world, m).
    pub safe_point_in_world_m: [f64; 2],
    /// Distance bin size (m).
    pub distance_step_m: f64,
    /// Sectors, covering the full turn.
    pub sectors: Vec<Sector>,
}

impl SectorTable {
    /// Computes the table: `n_sectors` sectors, `rays_per_sector` rays each,
    /// distance bins of `distance_step_m` up to the collision box.
    pub fn compute(
        robot: &Robot,
        broken: &[usize],
        settings: &RecoverySettings,
        n_sectors: usize,
        rays_per_sector: usize,
        distance_step_m: f64,
    ) -> Result<Self, RecoveryError> {
        if !robot.motion().is_planar() || robot.motion().is_rigid() {
            return Err(RecoveryError::Setting {
                setting: "robot",
                rule: "sector tables are for planar point-mass robots",
            });
        }
        if n_sectors == 0
            || rays_per_sector == 0
            || distance_step_m.is_nan()
            || distance_step_m <= 0.0
        {
            return Err(RecoveryError::Setting {
                setting: "n_sectors/rays/distance_step",
                rule: "must be > 0",
            });
        }
        let mut planner = LinearRecovery::new(robot, broken, *settings)?;
        let sp = settings.safe_point_in_world_m;
        let bx = robot.collision_box();
        let max_d = (bx.max_in_world - bx.min_in_world).norm();
        let n_bins = (max_d / distance_step_m).ceil() as usize + 1;
        let mut sectors = Vec::with_capacity(n_sectors);
        let width = std::f64::consts::TAU / n_sectors as f64;
        for s in 0..n_sectors {
            let a0 = s as f64 * width;
            let mut fmin: Vec<Option<f64>> = vec![None; n_bins];
            let mut fmax: Vec<Option<f64>> = vec![None; n_bins];
            let mut empty = vec![false; n_bins];
            for r in 0..=rays_per_sector {
                let th = a0 + width * r as f64 / rays_per_sector as f64;
                let (c, si) = (th.cos(), th.sin());
                for k in 1..n_bins {
                    let d = k as f64 * distance_step_m;
                    let p = [sp[0] + d * c, sp[1] + d * si];
                    if !bx.contains(&p) {
                        break;
                    }
                    let st = PlatformState::from_slices(&p, &[0.0, 0.0])?;
                    // direction towards the safe point
                    match planner.wec_along(&st, &[-c, -si, 0.0]) {
                        Some((lo, hi)) => {
                            fmin[k] = Some(fmin[k].map_or(lo, |v: f64| v.max(lo)));
                            fmax[k] = Some(fmax[k].map_or(hi, |v: f64| v.min(hi)));
                        }
                        None => empty[k] = true,
                    }
                }
            }
            for k in 0..n_bins {
                if empty[k] {
                    fmin[k] = None;
                    fmax[k] = None;
                }
            }
            sectors.push(Sector {
                angle_from_rad: a0,
                angle_to_rad: a0 + width,
                force_min_n: fmin,
                force_max_n: fmax,
            });
        }
        Ok(Self {
            format: SECTOR_TABLE_FORMAT,
            robot_name: robot.name().to_string(),
            config_hash: robot.config_hash(),
            broken_cables: broken.to_vec(),
            tension_max_after_failure_n: settings.tension_max_after_failure_n,
            safe_point_in_world_m: [sp[0], sp[1]],
            distance_step_m,
            sectors,
        })
    }

    /// Index of the sector containing position `p` (world, m).
    #[must_use]
    pub fn sector_of(&self, p: &[f64]) -> usize {
        let (dx, dy) = (
            p[0] - self.safe_point_in_world_m[0],
            p[1] - self.safe_point_in_world_m[1],
        );
        let th = dy.atan2(dx).rem_euclid(std::f64::consts::TAU);
        let n = self.sectors.len().max(1);
        ((th / std::f64::consts::TAU * n as f64) as usize).min(n - 1)
    }

    /// Conservative bounds `(f_min, f_max)` (N, towards the SP) at distance `d` in
    /// sector `s`: the tighter of the two neighbouring bins. `None` if unknown.
    #[must_use]
    pub fn bounds(&self, s: usize, d: f64) -> Option<(f64, f64)> {
        let sec = self.sectors.get(s)?;
        let x = d / self.distance_step_m;
        let k0 = x.floor().max(0.0) as usize;
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        let mut any = false;
        for k in [k0, k0 + 1] {
            // bin 0 is the safe point itself: take bin 1's bounds there
            let k = k.max(1);
            let (Some(a), Some(b)) = (
                sec.force_min_n.get(k).copied().flatten(),
                sec.force_max_n.get(k).copied().flatten(),
            ) else {
                continue;
            };
            lo = lo.max(a);
            hi = hi.min(b);
            any = true;
        }
        any.then_some((lo, hi))
    }

    /// Writes the table as JSON.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), RecoveryError> {
        let text = serde_json::to_string_pretty(self)?;
        std::fs::write(path, text)?;
        Ok(())
    }

    /// Reads a table and checks it against `robot` and `broken`.
    pub fn load(
        path: impl AsRef<Path>,
        robot: &Robot,
        broken: &[usize],
    ) -> Result<Self, RecoveryError> {
        let text = std::fs::read_to_string(path)?;
        let t: Self = serde_json::from_str(&text)?;
        if t.config_hash != robot.config_hash() {
            return Err(RecoveryError::StaleTable {
                table: t.config_hash,
                robot: robot.config_hash(),
            });
        }
        let mut a = t.broken_cables.clone();
        let mut b = broken.to_vec();
        a.sort_unstable();
        b.sort_unstable();
        if a != b {
            return Err(RecoveryError::ScenarioMismatch {
                table: t.broken_cables.clone(),
                requested: broken.to_vec(),
            });
        }
        Ok(t)
    }
}
