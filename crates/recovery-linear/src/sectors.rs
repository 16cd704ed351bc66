//! Sector tables of 4.2.1: the space around the safe point is split into
//! radial sectors (planar: azimuth; spatial: azimuth x elevation bands, the
//! extension of 4.2.1 to 3-D that 4.3.2 calls "not easily expendable": here the
//! same construction on a direction grid); along straight lines to the safe point
//! (rays on a grid of directions, the sector's corner and inner rays) the WEC along
//! the direction towards the safe point gives `[lambda_min, lambda_max]` at each
//! distance (the total force along the ray, the weight included); the sector keeps
//! the conservative bounds (largest minimum, smallest maximum over its rays) per
//! distance bin. Saved as JSON stamped with the robot's config hash; loading for
//! another configuration is [`RecoveryError::StaleTable`], a missing file
//! [`RecoveryError::MissingTable`]. Off-line (allocates).

use crate::error::RecoveryError;
use crate::planner::{LinearRecovery, PlatformState};
use crate::settings::RecoverySettings;
use cdpr_model::Robot;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::path::Path;

/// Format version of the JSON file (2: spatial tables, 3-D safe point, elevation bands).
pub const SECTOR_TABLE_FORMAT: u32 = 2;

/// Conservative force bounds of one sector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sector {
    /// Start azimuth of the sector around the safe point (rad, world x axis = 0).
    pub angle_from_rad: f64,
    /// End azimuth (rad).
    pub angle_to_rad: f64,
    /// Start elevation (rad, from the world x-y plane; planar tables: 0).
    pub elevation_from_rad: f64,
    /// End elevation (rad; planar tables: 0).
    pub elevation_to_rad: f64,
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
    /// Safe point (world, m; planar: z = 0).
    pub safe_point_in_world_m: [f64; 3],
    /// Distance bin size (m).
    pub distance_step_m: f64,
    /// Number of elevation bands (1 for planar robots).
    pub n_elevation: usize,
    /// Sectors, covering the full turn (sphere): index `band * n_azimuth + azimuth`.
    pub sectors: Vec<Sector>,
}

/// Unit direction (world) of azimuth `az` and elevation `el` (planar: `el = 0`).
fn direction(az: f64, el: f64) -> [f64; 3] {
    [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()]
}

impl SectorTable {
    /// Computes the table: `n_sectors` azimuth sectors (spatial robots also
    /// `max(1, n_sectors / 2)` elevation bands of the same width), `rays_per_sector`
    /// ray intervals per sector side (the rays on the sector's edges are shared with
    /// the neighbours), distance bins of `distance_step_m` up to the collision box.
    pub fn compute(
        robot: &Robot,
        broken: &[usize],
        settings: &RecoverySettings,
        n_sectors: usize,
        rays_per_sector: usize,
        distance_step_m: f64,
    ) -> Result<Self, RecoveryError> {
        if robot.motion().is_rigid() {
            return Err(RecoveryError::Setting {
                setting: "robot",
                rule: "sector tables are for point-mass robots",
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
        let planar = robot.motion().is_planar();
        let mut planner = LinearRecovery::new(robot, broken, *settings)?;
        let mut sp = settings.safe_point_in_world_m;
        if planar {
            sp[2] = 0.0;
        }
        let bx = robot.collision_box();
        let max_d = (bx.max_in_world - bx.min_in_world).norm();
        let n_bins = (max_d / distance_step_m).ceil() as usize + 1;
        let n_el = if planar { 1 } else { (n_sectors / 2).max(1) };
        let (n_az_rays, n_el_rays) = (
            n_sectors * rays_per_sector,
            if planar {
                1
            } else {
                n_el * rays_per_sector + 1
            },
        );
        let az_step = TAU / n_az_rays as f64;
        let el_step = PI / (n_el * rays_per_sector) as f64;
        let el_of = |j: usize| {
            if planar {
                0.0
            } else {
                -FRAC_PI_2 + el_step * j as f64
            }
        };
        // per ray: WEC along the direction towards the SP at each bin (None: empty or outside)
        let mut rays: Vec<Vec<Option<(f64, f64)>>> = Vec::with_capacity(n_az_rays * n_el_rays);
        for j in 0..n_el_rays {
            for a in 0..n_az_rays {
                let u = direction(az_step * a as f64, el_of(j));
                let mut bins = vec![None; n_bins];
                for (k, b) in bins.iter_mut().enumerate().skip(1) {
                    let d = k as f64 * distance_step_m;
                    let p = [sp[0] + d * u[0], sp[1] + d * u[1], sp[2] + d * u[2]];
                    let n = if planar { 2 } else { 3 };
                    if !bx.contains(&p[..n]) {
                        break;
                    }
                    let st = PlatformState::from_slices(&p[..n], &[0.0; 3][..n])?;
                    *b = planner.wec_along(&st, &[-u[0], -u[1], -u[2]]);
                }
                rays.push(bins);
            }
        }
        let mut sectors = Vec::with_capacity(n_sectors * n_el);
        let width = TAU / n_sectors as f64;
        let band = PI / n_el as f64;
        for e in 0..n_el {
            for s in 0..n_sectors {
                let mut fmin: Vec<Option<f64>> = vec![None; n_bins];
                let mut fmax: Vec<Option<f64>> = vec![None; n_bins];
                let mut empty = vec![false; n_bins];
                let el_rays = if planar {
                    0..=0
                } else {
                    e * rays_per_sector..=(e + 1) * rays_per_sector
                };
                for j in el_rays {
                    for r in 0..=rays_per_sector {
                        let a = (s * rays_per_sector + r) % n_az_rays;
                        for (k, b) in rays[j * n_az_rays + a].iter().enumerate().skip(1) {
                            match b {
                                Some((lo, hi)) => {
                                    fmin[k] = Some(fmin[k].map_or(*lo, |v: f64| v.max(*lo)));
                                    fmax[k] = Some(fmax[k].map_or(*hi, |v: f64| v.min(*hi)));
                                }
                                None => empty[k] = true,
                            }
                        }
                    }
                }
                for k in 0..n_bins {
                    if empty[k] {
                        fmin[k] = None;
                        fmax[k] = None;
                    }
                }
                let (e0, e1) = if planar {
                    (0.0, 0.0)
                } else {
                    (
                        -FRAC_PI_2 + band * e as f64,
                        -FRAC_PI_2 + band * (e + 1) as f64,
                    )
                };
                sectors.push(Sector {
                    angle_from_rad: s as f64 * width,
                    angle_to_rad: (s + 1) as f64 * width,
                    elevation_from_rad: e0,
                    elevation_to_rad: e1,
                    force_min_n: fmin,
                    force_max_n: fmax,
                });
            }
        }
        Ok(Self {
            format: SECTOR_TABLE_FORMAT,
            robot_name: robot.name().to_string(),
            config_hash: robot.config_hash(),
            broken_cables: broken.to_vec(),
            tension_max_after_failure_n: settings.tension_max_after_failure_n,
            safe_point_in_world_m: sp,
            distance_step_m,
            n_elevation: n_el,
            sectors,
        })
    }

    /// Index of the sector containing position `p` (world, m; `[x, y]` or `[x, y, z]`).
    #[must_use]
    pub fn sector_of(&self, p: &[f64]) -> usize {
        let sp = &self.safe_point_in_world_m;
        let dx = p.first().copied().unwrap_or(0.0) - sp[0];
        let dy = p.get(1).copied().unwrap_or(0.0) - sp[1];
        let n_el = self.n_elevation.max(1);
        let n_az = (self.sectors.len() / n_el).max(1);
        let th = dy.atan2(dx).rem_euclid(TAU);
        let a = ((th / TAU * n_az as f64) as usize).min(n_az - 1);
        if n_el == 1 {
            return a;
        }
        let dz = p.get(2).copied().unwrap_or(0.0) - sp[2];
        let el = dz.atan2(dx.hypot(dy)); // [-pi/2, pi/2]
        let e = (((el + FRAC_PI_2) / PI * n_el as f64).max(0.0) as usize).min(n_el - 1);
        e * n_az + a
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

    /// Reads a table and checks it against `robot` and `broken`: a missing file is
    /// [`RecoveryError::MissingTable`], another format [`RecoveryError::TableFormat`],
    /// another configuration [`RecoveryError::StaleTable`], another failure scenario
    /// [`RecoveryError::ScenarioMismatch`].
    pub fn load(
        path: impl AsRef<Path>,
        robot: &Robot,
        broken: &[usize],
    ) -> Result<Self, RecoveryError> {
        let path = path.as_ref();
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(RecoveryError::MissingTable {
                    path: path.display().to_string(),
                });
            }
            Err(e) => return Err(e.into()),
        };
        let t: Self = serde_json::from_str(&text)?;
        t.check(robot, broken)?;
        Ok(t)
    }

    /// Checks the table against `robot` (config hash, format) and the failure scenario
    /// `broken` (same set of cables).
    pub fn check(&self, robot: &Robot, broken: &[usize]) -> Result<(), RecoveryError> {
        if self.format != SECTOR_TABLE_FORMAT {
            return Err(RecoveryError::TableFormat {
                found: self.format,
                expected: SECTOR_TABLE_FORMAT,
            });
        }
        if self.config_hash != robot.config_hash() {
            return Err(RecoveryError::StaleTable {
                table: self.config_hash,
                robot: robot.config_hash(),
            });
        }
        let mut a = self.broken_cables.clone();
        let mut b = broken.to_vec();
        a.sort_unstable();
        b.sort_unstable();
        if a != b {
            return Err(RecoveryError::ScenarioMismatch {
                table: self.broken_cables.clone(),
                requested: broken.to_vec(),
            });
        }
        Ok(())
    }
}
