//! Every robot description in `configs/robots/` loads and is physically sane.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![allow(clippy::needless_range_loop, clippy::float_cmp, clippy::cast_lossless)]

use cdpr_model::Robot;
use std::path::PathBuf;

fn robot_files() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("configs/robots");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_robot_file_loads_and_is_sane() {
    let files = robot_files();
    assert!(
        files.len() >= 6,
        "expected the thesis robots, found {files:?}"
    );
    let mut hashes = Vec::new();
    for f in &files {
        let r = Robot::from_toml_path(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let stem = f.file_stem().unwrap().to_str().unwrap();
        assert_eq!(r.name(), stem, "robot name must equal the file stem");
        assert!(r.mass_kg() > 0.0);
        assert!(r.n_cables() >= r.dof() && r.n_cables() <= cdpr_model::MAX_CABLES);
        let g = r.gravity_in_world_m_s2().norm();
        assert!(g == 0.0 || (g - 9.81).abs() < 0.01, "{stem}: |g| = {g}");
        if r.motion().is_planar() {
            assert_eq!(r.gravity_in_world_m_s2().z, 0.0);
        }
        let bx = r.collision_box();
        for c in r.cables() {
            if let Some(t) = c.counterweight_tension_n(g) {
                // a counterweight: a constant tension m3 |g| (both limits), no winch
                assert!(t > 0.0 && c.tension_min_n == t && c.tension_max_n == t);
                assert!(c.encoder_counts_per_rev == 0 && c.axial_stiffness_n > 0.0);
                continue;
            }
            assert!(0.0 <= c.tension_min_n && c.tension_min_n < c.tension_max_n);
            assert!(c.drum_radius_m > 0.0 && c.drum_radius_m < 1.0);
            assert!(c.winch_inertia_kg_m2 > 0.0 && c.axial_stiffness_n > 0.0);
            // the weight is carried by less than the sum of the maximum tensions
            assert!(r.mass_kg() * g < c.tension_max_n * r.n_cables() as f64);
            // attachments lie within 1 m of the reference point of the platform
            assert!(c.attachment_in_platform.norm() < 1.0);
        }
        // the home pose and every safe point are inside the box and away from every anchor
        let mut points = vec![nalgebra::Vector3::from_iterator(
            r.home_pose()
                .iter()
                .copied()
                .take(3)
                .chain([0.0; 3])
                .take(3),
        )];
        if r.motion().point_dim() == 2 {
            points[0].z = 0.0;
        }
        points.extend(r.safe_points().iter().map(|p| p.position_in_world));
        for p in &points {
            assert!(bx.contains(p.as_slice()), "{stem}: {p:?} outside box");
            for c in r.cables() {
                assert!(
                    (c.anchor_in_world - p).norm() > 1e-3,
                    "{stem}: point on an anchor"
                );
            }
        }
        // the weight is statically balanced at the home pose within every cable's limits
        let mut ik = cdpr_model::kinematics::Kinematics::new(&r);
        ik.update(r.home_pose()).unwrap();
        let gw = r.gravity_in_world_m_s2() * r.mass_kg();
        let mut w = vec![0.0; r.dof()];
        for k in 0..r.motion().point_dim() {
            w[k] = -gw[k];
        }
        let mut tau = vec![0.0; r.n_cables()];
        let st = cdpr_model::tension::distribute_tensions(&r, &ik, &w, &mut tau).unwrap();
        assert_eq!(
            st,
            cdpr_model::tension::DistributionStatus::Feasible,
            "{stem}: home pose not statically feasible"
        );
        hashes.push(r.config_hash());
        // the hash is stable: loading twice gives the same value
        assert_eq!(
            Robot::from_toml_path(f).unwrap().config_hash(),
            r.config_hash()
        );
    }
    let mut dedup = hashes.clone();
    dedup.sort_unstable();
    dedup.dedup();
    assert_eq!(
        dedup.len(),
        hashes.len(),
        "config hashes must differ between robots"
    );
}
