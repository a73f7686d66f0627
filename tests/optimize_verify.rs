//! The independent verification of a plan (`apsis::optimize::verify`, issue 24).

use std::path::Path;
use std::time::Instant;

use apsis::io::problem::Problem;
use apsis::optimize::{self, plan::Plan, verify};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn setup() -> optimize::Setup {
    let path = root().join("problems/fermi-2022-optimized.toml");
    optimize::setup(&Problem::from_file(&path).unwrap()).unwrap()
}

fn bundled_plan() -> Plan {
    let text =
        std::fs::read_to_string(root().join("results/fermi-2022-optimized/plan.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn explore() {
    let s = setup();
    let plan = bundled_plan();
    let (model, _) = optimize::run::calibrated_model(&s, &plan).unwrap();
    let settings = verify::VerifySettings {
        tol_feasibility: s.scp.tol_feasibility,
        corrector: Default::default(),
    };
    let t = Instant::now();
    let v = verify::verify_plan(&model, &settings, &plan).unwrap();
    println!("{:.1} s\n{}", t.elapsed().as_secs_f64(), serde_json::to_string_pretty(&v).unwrap());
}
