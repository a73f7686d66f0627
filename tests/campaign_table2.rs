//! The paper's Table 2 campaign (506 x 526 km to 563 x 563 km in five burns) run end
//! to end with the full force model, and its end-of-life fuel margin.
//!
//! Reference numbers: the paper (`shared/seed/000_8a8619d57601a00c.txt`), Table 2,
//! copied below. The thrust curve in `problems/fermi-2022-table2.toml` is an input
//! reconstructed from Table 2's mean-thrust column (see the file's header), so the
//! mean thrust per jet is a check of that reconstruction; the delta-V of the fixed
//! burns, the durations and delta-V of the goal burns, all fuel figures and all
//! post-burn altitudes are outputs.

use std::path::{Path, PathBuf};

use apsis::campaign::report::CampaignReport;
use apsis::campaign::{evaluate, run_evaluate};
use apsis::propulsion::thruster::ScaleConvention;
use apsis::schema::problem::Problem;

/// Paper Table 2, one row per burn: (duration s, fuel kg, finite-burn delta-V m/s,
/// mean thrust per jet N, post-burn perigee km, post-burn apogee km). Durations of
/// burns 3-5 are the table's minutes (1.18, 3.29, 3.48) times 60.
const TABLE2: [(f64, f64, f64, f64, f64, f64); 5] = [
    (10.0, 1.149, 0.580, 26.6, 508.1, 526.0),
    (20.0, 2.242, 1.131, 26.5, 512.2, 526.0),
    (70.8, 7.521, 3.800, 25.2, 526.0, 526.0),
    (197.4, 20.033, 10.155, 24.0, 526.0, 563.0),
    (208.8, 19.915, 10.142, 22.6, 563.0, 563.0),
];
/// Table 2's total fuel, kg (sum of the column).
const TABLE2_TOTAL_FUEL_KG: f64 = 50.86;

/// The tolerances: per-burn delta-V and fuel 3 %, total fuel 2 %, controlled
/// post-burn altitudes 0.5 km of the goals. Achieved (issue 24): 2.2 % (burn 1 delta-V)
/// and 2.6 % (burn 3 fuel), 0.98 % total, 0.30 km (burn 3 apogee): within 2x, and not
/// tighter, because the reference disagrees with itself by as much: Table 2's burn 1
/// delta-V and thrust differ by 2.3 % (below), and its rows give 526.0 x 526.0 km after
/// burn 3, where one burn at an apsis leaves the far side where it was.
const PER_BURN_REL: f64 = 0.03;
const TOTAL_FUEL_REL: f64 = 0.02;
const GOAL_KM: f64 = 0.5;
/// The mean thrust per jet: the table gives it to 0.1 N, half a unit of which is 0.22 %
/// of the smallest (22.6 N); 0.09 % is achieved (burn 5). 0.3 % (the 3 % was 33x).
const THRUST_REL: f64 = 0.003;
/// The fixed 10 s and 20 s burns' altitudes are outputs; the table rounds them to
/// 0.1 km and its own burn-1 delta-V and thrust disagree by 2.3 % (0.580 m/s x
/// 4355 kg / 10 s = 252.6 N applied, against 0.928 x 10 x 26.6 = 246.8 N), which is
/// 0.05 km of perigee: 0.5 km is ample and catches a wrong apsis or direction.
const FIXED_BURN_KM: f64 = 0.5;

fn problem_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/fermi-2022-table2.toml")
}

fn table2_problem() -> Problem {
    Problem::from_file(&problem_path()).expect("the Table 2 problem parses")
}

fn print_side_by_side(label: &str, r: &CampaignReport) {
    eprintln!("== {label}: total fuel {:.3} kg (paper {TABLE2_TOTAL_FUEL_KG}), total dV {:.3} m/s, fuel left {:.2} kg, wall {:.1} s",
        r.total_fuel_kg, r.total_delta_v_m_s, r.fuel_remaining_kg, r.wall_time_s);
    eprintln!(" #  type  dur(s) [paper]   fuel(kg) [paper]   dV(m/s) [paper]   F/jet(N) [paper]   hp x ha (km) [paper]   P (kPa)  status");
    for (b, p) in r.burns.iter().zip(TABLE2.iter()) {
        eprintln!(
            " {}  {}  {:7.2} [{:6.1}]  {:7.3} [{:6.3}]  {:7.3} [{:6.3}]  {:6.2} [{:4.1}]  {:6.2} x {:6.2} [{:5.1} x {:5.1}]  {:5.0}->{:5.0}  {}",
            b.index, b.burn_type, b.duration_s, p.0, b.fuel_kg, p.1, b.delta_v_m_s, p.2, b.mean_thrust_per_jet_n, p.3,
            b.post_perigee_alt_km, b.post_apogee_alt_km, p.4, p.5, b.tank_pressure_start_kpa, b.tank_pressure_end_kpa, b.status
        );
    }
    if let Some(e) = &r.eol {
        eprintln!(
            " EOL from {:.1} x {:.1}: burns {:?} kg, total {:.2}, largest {:.2}, margin {:.2} (reserve met: {})",
            e.start_orbit.perigee_alt_km,
            e.start_orbit.apogee_alt_km,
            e.deorbit_burns.iter().map(|b| (b.fuel_kg * 100.0).round() / 100.0).collect::<Vec<_>>(),
            e.deorbit_fuel_kg,
            e.largest_deorbit_burn_kg,
            e.margin_kg,
            e.reserve_met
        );
    }
    for v in &r.band_violations {
        eprintln!(" band violation: {v:?}");
    }
    for v in &r.constraint_violations {
        eprintln!(" violation: {v:?}");
    }
    for w in &r.warnings {
        eprintln!(" warning: {w}");
    }
}

/// Issue 23 item 4: a goal burn says `converged` only when its stated goals hold
/// within the campaign's tolerance on the post-burn orbit the report gives: the
/// controlled altitude always, and for a circularising burn (targeted on the goal
/// orbit's SMA) the other stated altitude too. Otherwise its status gives each miss,
/// and the misses are the report's own post-burn altitudes minus the goals. On main,
/// burn 5 said `converged` at a 562.83 km perigee for its 563 km goal.
pub fn stated_goals_are_honest(r: &CampaignReport, tolerance_km: f64) {
    for b in r.burns.iter().filter(|b| b.goal_alt_km.is_some()) {
        let mut goals = Vec::new();
        let (controlled, other) = if b.controlled == "perigee" {
            (b.post_perigee_alt_km, b.post_apogee_alt_km)
        } else {
            (b.post_apogee_alt_km, b.post_perigee_alt_km)
        };
        goals.push((controlled, b.goal_alt_km.unwrap()));
        if b.targeted.starts_with("SMA") {
            if let Some(g) = b.expected_other_alt_km {
                goals.push((other, g));
            }
        }
        let met = goals.iter().all(|(got, g)| (got - g).abs() <= tolerance_km);
        assert_eq!(
            b.status == "converged",
            met,
            "burn {}: status `{}` with goals {goals:?} (achieved, goal), tolerance {tolerance_km} km",
            b.index,
            b.status
        );
        if !met {
            for (got, g) in &goals {
                let miss = format!("miss {:+.3}", got - g);
                assert!(
                    b.status.contains(&miss),
                    "burn {}: `{miss}` not in `{}`",
                    b.index,
                    b.status
                );
            }
        }
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn table2_reproduced_with_scale_both_convention() {
    let problem = table2_problem();
    // Tests write to a temporary folder; `apsis evaluate` regenerates results/.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fermi-2022-table2");
    let r = run_evaluate(&problem, &out).expect("campaign runs");
    apsis::report::campaign::write_products(&r, &out).expect("products written");
    print_side_by_side("scale_both (Table 2 convention)", &r);
    assert_eq!(r.burns.len(), 5);
    for (b, p) in r.burns.iter().zip(TABLE2.iter()) {
        let i = b.index;
        assert!(
            rel(b.delta_v_m_s, p.2) < PER_BURN_REL,
            "burn {i} delta-V {} vs {}",
            b.delta_v_m_s,
            p.2
        );
        assert!(
            rel(b.fuel_kg, p.1) < PER_BURN_REL,
            "burn {i} fuel {} vs {}",
            b.fuel_kg,
            p.1
        );
        assert!(
            rel(b.mean_thrust_per_jet_n, p.3) < THRUST_REL,
            "burn {i} thrust {} vs {}",
            b.mean_thrust_per_jet_n,
            p.3
        );
        let (hp_tol, ha_tol) = match i {
            1 | 2 => (FIXED_BURN_KM, FIXED_BURN_KM),
            4 => (GOAL_KM, GOAL_KM),
            _ => (GOAL_KM, GOAL_KM),
        };
        assert!(
            (b.post_perigee_alt_km - p.4).abs() < hp_tol,
            "burn {i} perigee {} vs {}",
            b.post_perigee_alt_km,
            p.4
        );
        assert!(
            (b.post_apogee_alt_km - p.5).abs() < ha_tol,
            "burn {i} apogee {} vs {}",
            b.post_apogee_alt_km,
            p.5
        );
    }
    assert!(
        rel(r.total_fuel_kg, TABLE2_TOTAL_FUEL_KG) < TOTAL_FUEL_REL,
        "total fuel {}",
        r.total_fuel_kg
    );
    assert!(r.band_violations.is_empty(), "{:?}", r.band_violations);
    stated_goals_are_honest(&r, problem.campaign.as_ref().unwrap().altitude_tolerance_km);
    for f in [
        "campaign.json",
        "campaign.md",
        "burns.csv",
        "history.csv",
        "altitude.svg",
        "burn1.thf",
        "burn5.thf",
    ] {
        assert!(out.join(f).exists(), "{f} written");
    }
}

/// Whether the scale factor also cuts the mass flow (paper) or not (GMAT): the
/// delta-V, set by the orbit, must not change, and the fuel must grow by the ratio
/// of exhaust velocities, `c_both / c_gmat = (g0 Isp) / (TSF g0 Isp) = 1 / 0.928`
/// (rocket equation, same delta-V). The thrust curve is tabulated in fuel used, so
/// a burn that starts after more fuel is gone sees a slightly lower thrust: 1 % on
/// the fuel ratio covers that; 0.5 % on delta-V covers the targeter's tolerance and
/// the finite-arc difference of the slightly longer GMAT-convention burns.
#[test]
fn scale_factor_conventions_side_by_side() {
    const FUEL_RATIO_REL: f64 = 0.01;
    const DV_REL: f64 = 0.005;
    let both = evaluate(&table2_problem()).expect("campaign runs").0;
    let mut problem = table2_problem();
    problem.propulsion.as_mut().expect("propulsion").convention = ScaleConvention::Gmat;
    let gmat = evaluate(&problem).expect("campaign runs").0;
    print_side_by_side("scale_both (Table 2 convention)", &both);
    print_side_by_side("gmat (TSF on thrust only)", &gmat);
    for (b, g) in both.burns.iter().zip(&gmat.burns) {
        assert!(
            rel(g.delta_v_m_s, b.delta_v_m_s) < DV_REL,
            "burn {} dV {} vs {}",
            b.index,
            g.delta_v_m_s,
            b.delta_v_m_s
        );
        let ratio = g.fuel_kg / b.fuel_kg;
        assert!(
            rel(ratio, 1.0 / 0.928) < FUEL_RATIO_REL,
            "burn {} fuel ratio {ratio}",
            b.index
        );
    }
    // Only the paper's convention reproduces Table 2's total fuel within 2 %.
    assert!(rel(both.total_fuel_kg, TABLE2_TOTAL_FUEL_KG) < TOTAL_FUEL_REL);
    assert!(rel(gmat.total_fuel_kg, TABLE2_TOTAL_FUEL_KG) > TOTAL_FUEL_REL);
    let (eb, eg) = (both.eol.as_ref().unwrap(), gmat.eol.as_ref().unwrap());
    let md = format!(
        "# Table 2 under the two thrust-scale-factor conventions\n\n\
         | | scale_both (TSF in thrust and mass flow; what Table 2 implies) | gmat (TSF in thrust only) | paper |\n|---|---|---|---|\n\
         {}| total fuel (kg) | {:.3} | {:.3} | 50.86 |\n| fuel left (kg) | {:.2} | {:.2} | |\n\
         | deorbit fuel from the final orbit (kg) | {:.2} | {:.2} | |\n| largest deorbit burn (kg) | {:.2} | {:.2} | ~90 |\n\
         | EOL margin (kg, need 9) | {:.2} ({}) | {:.2} ({}) | >= 9 |\n",
        both.burns.iter().zip(&gmat.burns).zip(TABLE2.iter()).map(|((b, g), p)| format!(
            "| burn {} fuel (kg) / dV (m/s) | {:.3} / {:.3} | {:.3} / {:.3} | {:.3} / {:.3} |\n",
            b.index, b.fuel_kg, b.delta_v_m_s, g.fuel_kg, g.delta_v_m_s, p.1, p.2)).collect::<String>(),
        both.total_fuel_kg, gmat.total_fuel_kg, both.fuel_remaining_kg, gmat.fuel_remaining_kg,
        eb.deorbit_fuel_kg, eg.deorbit_fuel_kg, eb.largest_deorbit_burn_kg, eg.largest_deorbit_burn_kg,
        eb.margin_kg, if eb.reserve_met { "met" } else { "NOT met" }, eg.margin_kg, if eg.reserve_met { "met" } else { "NOT met" },
    );
    // The comparison is printed (`--nocapture`); results/fermi-2022-table2/conventions.md
    // keeps the committed copy, and tests leave results/ alone.
    println!("{md}");
}

/// With a day of checkout between burns (instead of consecutive apsides) the mean
/// orbit drifts between burns (J3 turns the eccentricity vector, drag and the daily
/// terms move the mean apsides by a few tenths of a km), so each burn starts from a
/// different orbit than Table 2's previous row. Shown, not held to 3 %: the total
/// must still be within the 2 %, since the same altitudes are reached.
#[test]
fn daily_checkout_variant() {
    let mut problem = table2_problem();
    problem
        .campaign
        .as_mut()
        .expect("campaign")
        .checkout_interval_s = 86400.0;
    let r = evaluate(&problem).expect("campaign runs").0;
    print_side_by_side("scale_both, 1 day checkout", &r);
    assert!(
        rel(r.total_fuel_kg, TABLE2_TOTAL_FUEL_KG) < TOTAL_FUEL_REL,
        "total {}",
        r.total_fuel_kg
    );
    // The controlled altitude is the targeter's goal, within the campaign's stated
    // tolerance (0.01 km; 0.009 km is achieved, burn 3), not the paper's 0.5 km.
    let tolerance_km = problem.campaign.as_ref().unwrap().altitude_tolerance_km;
    for b in &r.burns[2..] {
        let goal = b.goal_alt_km.unwrap();
        let got = if b.controlled == "perigee" {
            b.post_perigee_alt_km
        } else {
            b.post_apogee_alt_km
        };
        assert!(
            (got - goal).abs() <= tolerance_km,
            "burn {} {got} vs {goal}",
            b.index
        );
    }
}
