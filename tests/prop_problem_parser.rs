//! Property tests: the problem-file parser never panics, whatever it is fed, and
//! every rejection is an error that names the file (issue 7).

use std::path::Path;

use apsis::schema::problem::Problem;
use proptest::prelude::*;

const GOOD: &str = include_str!("../problems/fermi-2022-appendix-a.toml");

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, .. ProptestConfig::default() })]

    /// Arbitrary text: parse or refuse, never panic; errors name the file.
    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,400}") {
        if let Err(e) = Problem::from_str_with_path(&text, Path::new("fuzz.toml")) {
            prop_assert!(e.to_string().contains("fuzz.toml"), "{e}");
        }
    }

    /// Near misses of a valid file: one byte replaced, or a line cut short.
    #[test]
    fn mutated_valid_file_never_panics(pos in 0usize..GOOD.len(), byte in any::<u8>(), cut in 0usize..GOOD.len()) {
        let mut bytes = GOOD.as_bytes().to_vec();
        bytes[pos] = byte;
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let _ = Problem::from_str_with_path(&text, Path::new("fuzz.toml"));
        let cut_text = &GOOD[..GOOD.floor_char_boundary_compat(cut)];
        if let Err(e) = Problem::from_str_with_path(cut_text, Path::new("fuzz.toml")) {
            prop_assert!(e.to_string().contains("fuzz.toml"), "{e}");
        }
    }

    /// Any number in any numeric field: finite or not, the parser answers without panicking,
    /// and a non-finite value is always refused.
    #[test]
    fn any_number_in_any_field(field in 0usize..6, value in prop_oneof![any::<f64>(), Just(f64::NAN), Just(f64::INFINITY), Just(-f64::INFINITY)]) {
        let keys = ["total_mass_kg = 4356.0", "cd = 2.1", "cr = 0.75", "drag_area_m2 = 14.18", "srp_area_m2 = 14.18", "output_step_s = 60.0"];
        let key = keys[field].split(" = ").next().unwrap();
        let v = if value.is_nan() { "nan".to_string() } else if value.is_infinite() { if value > 0.0 { "inf".into() } else { "-inf".into() } } else { format!("{value:?}") };
        let text = GOOD.replace(keys[field], &format!("{key} = {v}"));
        let r = Problem::from_str_with_path(&text, Path::new("fuzz.toml"));
        if !value.is_finite() {
            prop_assert!(r.is_err(), "non-finite {key} accepted");
        }
    }
}

/// `str::floor_char_boundary` is unstable; this is the same for our ASCII-only file.
trait FloorCharBoundary {
    fn floor_char_boundary_compat(&self, i: usize) -> usize;
}

impl FloorCharBoundary for str {
    fn floor_char_boundary_compat(&self, mut i: usize) -> usize {
        i = i.min(self.len());
        while !self.is_char_boundary(i) {
            i -= 1;
        }
        i
    }
}
