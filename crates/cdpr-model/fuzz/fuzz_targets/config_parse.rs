//! Fuzz target `config_parse`: arbitrary bytes -> (lossy) UTF-8 -> `Robot::from_toml_str`.
//! Must never panic; a description that parses must satisfy the documented invariants.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match cdpr_model::Robot::from_toml_str(&text, "fuzz") {
        Ok(r) => {
            assert!(r.n_cables() >= r.dof() && r.n_cables() <= cdpr_model::MAX_CABLES);
            assert!(r.mass_kg().is_finite() && r.mass_kg() > 0.0);
            for c in r.cables() {
                if c.is_counterweight() {
                    // a counterweight: its constant tension m3 |g| in both limits, no encoder
                    assert!(c.tension_min_n > 0.0 && c.tension_min_n == c.tension_max_n);
                    assert!(c.tension_max_n.is_finite() && c.encoder_counts_per_rev == 0);
                    continue;
                }
                assert!(c.tension_min_n >= 0.0 && c.tension_min_n < c.tension_max_n);
                assert!(c.tension_max_n.is_finite());
                assert!(c.drum_radius_m.is_finite() && c.drum_radius_m > 0.0);
            }
            let b = r.collision_box();
            for k in 0..3 {
                assert!(b.min_in_world[k] <= b.max_in_world[k]);
            }
        }
        Err(e) => {
            // Display must work for every error (no panic inside formatting).
            let _ = e.to_string();
        }
    }
});
