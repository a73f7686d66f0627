//! The apsis half of `benches/peers/side_by_side.py`: propagate the peers' speed case
//! (Appendix A state, EGM96 70x70 only, 1.25 days; `shared/peers/speed/README.md`) at
//! the integrator settings given on the command line and print, per setting, the median
//! wall time of the propagation call (set-up excluded, as for satkit), the force
//! evaluations and the final EME2000 position.
//!
//! `cargo run --release --example peer_arc -- REPS [full] [REL,ABS,MAX_STEP_S[,COAST_STEP_S] ...]`;
//! no setting means the defaults. `COAST_STEP_S` is the Störmer-Cowell coast step (the
//! default's when left out; 0 integrates the coast with DOP853 at the three other values). `full` propagates `problems/fermi-2022-appendix-a.toml`
//! instead (the whole Table 1 model of `cargo bench --features bench --bench propagate`, same state and
//! span). Output: CSV on stdout.

use std::path::Path;
use std::time::Instant;

use apsis::propagate::PropagatorSettings;
use apsis::scenario::Scenario;
use apsis::schema::problem::Problem;
use apsis::time::parse_epoch;

const PROBLEM: &str = r#"
[spacecraft]
total_mass_kg = 4356.0
cd = 2.1
drag_area_m2 = 14.18
cr = 0.75
srp_area_m2 = 14.18

[initial_state]
epoch = "07 Aug 2022 04:36:09.000"
position_km = [-1368.95, -6097.89, 2910.01]
velocity_kms = [7.46047, -1.35143, 0.685633]

[force_model]
gravity = { degree = 70, order = 70 }
"#;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let reps: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(7);
    let full = args.get(1).is_some_and(|a| a == "full");
    let mut settings: Vec<PropagatorSettings> = args
        .iter()
        .skip(if full { 2 } else { 1 })
        .map(|a| {
            let f: Vec<f64> = a
                .split(',')
                .map(|x| x.parse().expect("REL,ABS,MAX_STEP_S[,COAST_STEP_S]"))
                .collect();
            let default = PropagatorSettings::default();
            PropagatorSettings {
                rel_tol: f[0],
                abs_tol: f[1],
                max_step_s: f[2],
                coast_step_s: match f.get(3) {
                    Some(&h) if h > 0.0 => Some(h),
                    Some(_) => None,
                    None => default.coast_step_s,
                },
                ..default
            }
        })
        .collect();
    if settings.is_empty() {
        settings.push(PropagatorSettings::default());
    }
    let end = parse_epoch("2022-08-08T10:36:09.000").unwrap();
    let problem = if full {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        Problem::from_file(&root.join("problems/fermi-2022-appendix-a.toml")).unwrap()
    } else {
        Problem::from_str_with_path(PROBLEM, Path::new("peer_arc.toml")).unwrap()
    };
    let mut sc = Scenario::new(problem, end).expect("scenario builds");
    println!("rel,abs,max_step_s,coast_step_s,median_s,n_eval,x_km,y_km,z_km");
    for s in settings {
        sc.settings = s;
        let prop = sc.propagator().unwrap();
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..reps.max(1) + 1 {
            let t = Instant::now();
            let out = prop.propagate(&sc.initial, end, &[], None).unwrap();
            times.push(t.elapsed().as_secs_f64());
            last = Some(out);
        }
        times.remove(0); // warm-up
        times.sort_by(f64::total_cmp);
        let out = last.unwrap();
        let r = out.final_state.position_km;
        println!(
            "{:e},{:e},{},{},{:.4},{},{:.6},{:.6},{:.6}",
            s.rel_tol,
            s.abs_tol,
            s.max_step_s,
            s.coast_step_s.unwrap_or(0.0),
            times[times.len() / 2],
            out.stats.rhs_evaluations,
            r.x,
            r.y,
            r.z
        );
    }
}
