//! End-of-life margins, constraint breaches, and the choice of apsis.
//!
//! References: the paper (`shared/seed/000_8a8619d57601a00c.txt`) Section 2.3 (9 kg
//! reserve, "approximately 10 % of the fuel used for the largest deorbit burn",
//! band 450-575 km); closed forms (vis-viva, rocket equation, the tangential-burn
//! apsis law) for the physics checks.

use std::path::Path;

use apsis::apsides::next_apsis;
use apsis::campaign::evaluate;
use apsis::commands::eol::run_eol;
use apsis::constants::MU_EARTH_KM3S2;
use apsis::elements::mean::mean_elements;
use apsis::orbit_measure::Apsis;
use apsis::propulsion::burn::BurnType;
use apsis::propulsion::thruster::{PropulsionSystem, ScaleConvention};
use apsis::scenario::Scenario;
use apsis::schema::campaign::{ApsisDefinition, BurnSpec};
use apsis::schema::problem::Problem;
use apsis::targeter::scheduled_burn;
use hifitime::Duration;

fn table2_problem() -> Problem {
    Problem::from_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/fermi-2022-table2.toml"),
    )
    .expect("the Table 2 problem parses")
}

/// The Table 2 problem asking `apsis eol` for the budget from the unraised initial orbit
/// with the full tank (`eol.fuel_kg`; without it a problem with a campaign gets its
/// margin after the campaign, as `apsis evaluate` reports it).
fn unraised_problem() -> Problem {
    let mut p = table2_problem();
    let tank_kg = p.propulsion.as_ref().unwrap().tank.fuel_mass_kg;
    p.eol.get_or_insert_with(Default::default).fuel_kg = Some(tank_kg);
    p
}

/// Margin from the unraised 506 x 526 km orbit with the full tank, under both
/// conventions. The paper's reserve is "approximately 10 %" of the largest deorbit
/// burn: from the 2022 orbit the largest (first, 526 -> 350 km) burn should take
/// close to 90 kg; 8-12 % brackets "approximately".
#[test]
fn eol_margin_from_unraised_orbit() {
    const FRACTION_LOW: f64 = 0.08;
    const FRACTION_HIGH: f64 = 0.12;
    let tmp = tempfile::tempdir().unwrap();
    let mut out = Vec::new();
    for convention in [ScaleConvention::ScaleBoth, ScaleConvention::Gmat] {
        let mut p = unraised_problem();
        p.propulsion.as_mut().unwrap().convention = convention;
        let e = run_eol(&p, tmp.path()).expect("eol runs");
        eprintln!(
            "unraised 506x526, {convention:?}: fuel {:.2} kg, burns {:?}, total {:.2}, largest {:.2} ({:.1} % of it is 9 kg), margin {:.2}, met {}",
            e.fuel_available_kg,
            e.deorbit_burns.iter().map(|b| (b.fuel_kg * 100.0).round() / 100.0).collect::<Vec<_>>(),
            e.deorbit_fuel_kg,
            e.largest_deorbit_burn_kg,
            100.0 * e.reserve_fraction_of_largest,
            e.margin_kg,
            e.reserve_met
        );
        for b in &e.deorbit_burns {
            eprintln!("  step {}: {}", b.step, b.status);
        }
        for b in &e.deorbit_burns {
            assert!(!b.estimated && b.status == "converged", "{b:?}");
            assert!(
                (b.post_perigee_alt_km - b.goal_perigee_alt_km).abs() < 0.5,
                "{b:?}"
            );
        }
        // Into the test's temporary folder: `cargo test` leaves results/ alone.
        let results = tmp.path();
        let name = format!(
            "eol-unraised-{}.md",
            if convention == ScaleConvention::Gmat {
                "gmat"
            } else {
                "scale_both"
            }
        );
        std::fs::write(results.join(name), apsis::report::eol::markdown(&e)).unwrap();
        out.push(e);
    }
    let both = &out[0];
    assert!(both.reserve_met);
    assert!(
        (FRACTION_LOW..FRACTION_HIGH).contains(&both.reserve_fraction_of_largest),
        "9 kg is {:.3} of the largest burn {:.2} kg",
        both.reserve_fraction_of_largest,
        both.largest_deorbit_burn_kg
    );
    assert!(tmp.path().join("eol.json").exists());
}

/// Each deorbit burn against the impulsive closed form: the finite burn's delta-V
/// exceeds the vis-viva impulsive delta-V between its own pre- and post-burn mean
/// orbits (finite-arc loss, never a gain), by less than 5 % for arcs of up to a
/// quarter orbit (a burn of half-width phi loses about 1 - sin(phi)/phi: 0.6 % at
/// 22 deg, 2.5 % at 40 deg). The fuel obeys the rocket equation to 2 % (the
/// exhaust velocity is constant with a constant Isp; drag during the burn adds to
/// the delta-V the targeter must supply).
#[test]
fn deorbit_burns_obey_vis_viva_and_rocket_equation() {
    const LOSS_MAX: f64 = 0.05;
    const ROCKET_REL: f64 = 0.02;
    let p = unraised_problem();
    let tmp = tempfile::tempdir().unwrap();
    let e = run_eol(&p, tmp.path()).expect("eol runs");
    let system = PropulsionSystem::new(p.propulsion.as_ref().unwrap()).unwrap();
    let perf = system.performance(300.0).unwrap();
    let c_m_s = perf.thrust_n / perf.mass_flow_kg_s;
    let mut mass = p.spacecraft.total_mass_kg;
    let mut pre_perigee = e.start_orbit.perigee_alt_km;
    for b in &e.deorbit_burns {
        let r = |h: f64| apsis::constants::R_EARTH_KM + h;
        let ra = r(b.post_apogee_alt_km);
        let v = |rp: f64| (MU_EARTH_KM3S2 * 2.0 * rp / (ra * (ra + rp))).sqrt();
        let dv_imp = (v(r(pre_perigee)) - v(r(b.post_perigee_alt_km))) * 1e3;
        let loss = b.delta_v_m_s / dv_imp - 1.0;
        let rocket = mass * (1.0 - (-b.delta_v_m_s / c_m_s).exp());
        eprintln!(
            "step {}: dV {:.3} m/s, impulsive {:.3} m/s (loss {:.2} %), fuel {:.3} kg, rocket eq {:.3} kg, {:.0} s at {:.2} N/jet",
            b.step, b.delta_v_m_s, dv_imp, 100.0 * loss, b.fuel_kg, rocket, b.duration_s, b.mean_thrust_per_jet_n
        );
        assert!(
            loss > -0.005 && loss < LOSS_MAX,
            "step {} loss {loss}",
            b.step
        );
        assert!(
            (b.fuel_kg / rocket - 1.0).abs() < ROCKET_REL,
            "step {}",
            b.step
        );
        mass -= b.fuel_kg;
        pre_perigee = b.post_perigee_alt_km;
    }
}

/// A campaign that leaves the band, and one that eats the reserve, are reported
/// with the burn and the constraint named.
#[test]
fn breaches_name_burn_and_constraint() {
    // One AR burn to a 580 km apogee: above the 575 km band maximum.
    let mut p = table2_problem();
    let c = p.campaign.as_mut().unwrap();
    c.burns = vec![BurnSpec {
        name: Some("too high".into()),
        burn_type: BurnType::ApoapsisRaise,
        duration_s: None,
        perigee_alt_km: None,
        apogee_alt_km: Some(580.0),
        not_before: None,
        wait_after_s: None,
        ignition_epoch: None,
        direction_vnb: None,
        reference: None,
    }];
    c.final_coast_s = Some(6000.0);
    c.include_eol = false;
    let r = evaluate(&p).expect("campaign runs").0;
    assert!(!r.feasible());
    let v = r
        .band_violations
        .iter()
        .find(|v| {
            v.burn == Some(1) && v.constraint == "band maximum" && v.phase == "post-burn orbit"
        })
        .expect("band maximum violation named on burn 1");
    assert_eq!(v.burn_name, "too high");
    assert!(
        (v.altitude_km - 580.0).abs() < 0.5 && v.limit_km == 575.0,
        "{v:?}"
    );
    eprintln!("band breach: {v:?}");

    // The Table 2 campaign with 5 kg of unusable residual: the ~10 kg margin drops
    // below 9 kg; the fuel first falls short after burn 5.
    let mut p = table2_problem();
    p.eol.as_mut().unwrap().unusable_residual_kg = 5.0;
    let r = evaluate(&p).expect("campaign runs").0;
    let e = r.eol.as_ref().unwrap();
    assert!(
        !e.reserve_met && e.margin_kg < 9.0,
        "margin {}",
        e.margin_kg
    );
    let v = r
        .constraint_violations
        .iter()
        .find(|v| v.constraint == "end-of-life reserve")
        .expect("reserve violation");
    assert_eq!(v.burn, Some(5), "{v:?}");
    eprintln!("reserve breach: {v:?}");
}

/// Why the mean apsis. A tangential burn at true anomaly `nu` changes the far apsis
/// and leaks into the near one by `d r_near / d r_far = (1 + cos nu') / (1 - cos nu')`
/// (`nu'` from the burn apsis): zero when the burn is centred on the apsis. Under J2
/// (alone here, so the effect is J2's) the osculating `r . v = 0` points carry the
/// short-period radial oscillation (amplitude about 0.3 km at 25.6 deg), which is
/// small beside `a e` = 10 km on the 506 x 526 km orbit but not beside the 3.5 km of
/// a 526 x 527 km one (after circularisation). The mean apsis must keep the leak
/// under 2 % (the 20 s arc and mean-element noise) in both cases; the osculating
/// offsets are printed for the record.
#[test]
fn mean_apsis_is_where_a_tangential_burn_moves_only_the_far_apsis() {
    const MEAN_RATIO_MAX: f64 = 0.02;
    for (hp, ha) in [(506.0, 526.0), (526.0, 527.0)] {
        let mut p = table2_problem();
        p.force_model.gravity.degree = 2;
        p.force_model.gravity.order = 0;
        p.force_model.third_bodies.clear();
        p.force_model.srp = None;
        p.force_model.drag = None;
        let a = p.initial_state.apsides.as_mut().unwrap();
        a.perigee_alt_km = hp;
        a.apogee_alt_km = ha;
        let initial = apsis::scenario::initial_state(&p).unwrap();
        let end = initial.epoch + Duration::from_days(1.0);
        let sc = Scenario::new(p.clone(), end).unwrap();
        let prop = sc.propagator().unwrap();
        let system =
            std::sync::Arc::new(PropulsionSystem::new(p.propulsion.as_ref().unwrap()).unwrap());
        let dry = p.dry_mass_kg().unwrap();
        let mut worst = [0.0_f64; 2];
        let mut offsets = Vec::new();
        for k in 0..8 {
            let after = sc.initial.epoch + Duration::from_seconds(k as f64 * 5700.0);
            let mut epochs = Vec::new();
            for (j, def) in [ApsisDefinition::Mean, ApsisDefinition::Osculating]
                .into_iter()
                .enumerate()
            {
                // An apogee raise at perigee: the leak goes into the perigee.
                let fix = next_apsis(&prop, &sc.initial, Apsis::Perigee, after, def).unwrap();
                let d = 20.0;
                let sb = scheduled_burn(
                    system.clone(),
                    dry,
                    BurnType::ApoapsisRaise.direction(),
                    fix.epoch - Duration::from_seconds(d / 2.0),
                    d,
                );
                let pre = apsis::orbit_measure::coast(&prop, &sc.initial, sb.start).unwrap();
                let out = prop.propagate(&pre, sb.end(), &[sb], None).unwrap();
                let m0 = mean_elements(&pre.position_km, &pre.velocity_kms).unwrap();
                let m1 = mean_elements(&out.final_state.position_km, &out.final_state.velocity_kms)
                    .unwrap();
                let dhp = m1.perigee_altitude_km() - m0.perigee_altitude_km();
                let dha = m1.apogee_altitude_km() - m0.apogee_altitude_km();
                worst[j] = worst[j].max((dhp / dha).abs());
                epochs.push(fix.epoch);
            }
            offsets.push(((epochs[1] - epochs[0]).to_seconds() * 10.0).round() / 10.0);
        }
        eprintln!("{hp} x {ha} km: osculating minus mean perigee epoch, s: {offsets:?}");
        eprintln!(
            "  worst |d perigee / d apogee|: mean {:.4}, osculating {:.4}",
            worst[0], worst[1]
        );
        assert!(
            worst[0] < MEAN_RATIO_MAX,
            "{hp} x {ha}: mean apsis leak {}",
            worst[0]
        );
    }
}
