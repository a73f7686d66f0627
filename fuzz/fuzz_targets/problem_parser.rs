//! Any bytes given to the problem-file parser and validator: it must return a value
//! or an error, never panic, and an accepted problem holds only finite numbers in the
//! keys that are range-checked (a spot check of the invariant the ranges give).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = std::path::Path::new("fuzz.toml");
    if let Ok(p) = apsis::schema::problem::Problem::from_str_with_path(text, path) {
        let sc = &p.spacecraft;
        for x in [sc.total_mass_kg, sc.cd, sc.cr, sc.drag_area_m2, sc.srp_area_m2] {
            assert!(x.is_finite(), "accepted a non-finite spacecraft value {x}");
        }
        // Building the initial state must not panic either.
        let _ = apsis::scenario::initial_state(&p);
    }
});
