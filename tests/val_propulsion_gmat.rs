//! Validation of the propulsion model against GMAT R2026a finite burns.
//!
//! Reference: `/work/shared/reference/gmat_appendix_a_finite_burn.csv` and
//! `/work/shared/peers/gmat/finite_burn.csv` / `finite_burn_summary.txt`, made by
//! the GMAT scripts `burn_10jets_dry4002.5.script` and `burn_10jets_dry4356.script`
//! (`/work/shared/peers/gmat/scripts/`): ten `ChemicalThruster`s with `C1 = 26.4`,
//! `K1 = 221.11`, `ThrustScaleFactor = 0.928`, `DutyCycle = 1`,
//! `GravitationalAccel = 9.81`, along VNB +V, fed by one `BlowDown` `ChemicalTank`
//! (353.5 kg, 2005 kPa, 20 C, 0.75 m^3, `FuelDensity = 1260`), burning 197.4 s from
//! 07 Aug 2022 05:11:09.000 UTC. The mass flow does not depend on the orbit, so the
//! mass equation is integrated on its own here.

use apsis::propulsion::{simulate_burn, PropulsionConfig, PropulsionSystem};

/// Burn duration of the GMAT scripts (`Propagate ... {Sat.ElapsedSecs = 197.4}`), s.
const BURN_S: f64 = 197.4;

/// GMAT's three runs of this same burn (10 jets with dry mass 4002.5 or 4356 kg,
/// 1 jet of 264 N) end with fuel masses 5e-8 kg apart: the stopping condition
/// lands within a few microseconds of 197.4 s. Achieved: 3.2e-8 kg (dry 4002.5 kg) and
/// 5.9e-9 kg (dry 4356 kg); 3e-7 kg, six times the reference's own spread (9x the worst;
/// the 1e-6 kg before issue 24 was 31x).
const FUEL_TOL_KG: f64 = 3e-7;
/// `finite_burn_summary.txt` prints the fuel with 6 decimals: the closed form can agree
/// with the print only to its half unit (7.4e-8 kg is achieved).
const PRINTED_FUEL_TOL_KG: f64 = 5e-7;
/// The same timing spread moves the blow-down pressure by 1.5e-7 kPa
/// (dP/dm_f is about 3.3 kPa/kg here). Achieved 1.0e-7 and 1.8e-8 kPa (10x).
const PRESSURE_TOL_KPA: f64 = 1e-6;
/// `finite_burn_summary.txt` prints the rocket-equation delta-V with 6 decimals: its
/// half unit, 5e-7 m/s (achieved 9.9e-8 and 4.0e-7 m/s; the 1e-6 before was the unit).
const DV_TOL_M_S: f64 = 5e-7;

fn gmat_system() -> PropulsionSystem {
    PropulsionSystem::new(&PropulsionConfig::fermi_gmat_reference(1260.0)).unwrap()
}

#[test]
fn val_gmat_finite_burn_10_jets_dry_4002_5() {
    let summary = simulate_burn(&gmat_system(), 4356.0, 4002.5, BURN_S).unwrap();
    eprintln!(
        "dry 4002.5 kg: fuel {:.2e} kg, mass {:.2e} kg, pressure {:.2e} kPa, dV {:.2e} m/s from GMAT",
        summary.fuel_used_kg - (353.5 - 329.474430958),
        summary.mass_final_kg - 4331.974430958,
        summary.pressure_final_kpa - 1926.739618381,
        summary.delta_v_m_s - 11.132985
    );
    // gmat_appendix_a_finite_burn.csv, row burn_end: total mass 4331.974430958 kg,
    // fuel 329.474430958 kg, pressure 1926.739618381 kPa.
    // finite_burn_summary.txt: "fuel used 24.025569 kg".
    assert!((summary.fuel_used_kg - (353.5 - 329.474430958)).abs() < FUEL_TOL_KG);
    assert!((summary.mass_final_kg - 4331.974430958).abs() < FUEL_TOL_KG);
    assert!((summary.pressure_final_kpa - 1926.739618381).abs() < PRESSURE_TOL_KPA);
    assert_eq!(summary.pressure_initial_kpa, 2005.0);
    // finite_burn_summary.txt: "dv rocket-eq (TSF*Isp*g*ln m0/m1) = 11.132985 m/s",
    // evaluated on GMAT's masses; here it is the integral of T/m dt.
    assert!((summary.delta_v_m_s - 11.132985).abs() < DV_TOL_M_S);
}

#[test]
fn val_gmat_finite_burn_10_jets_dry_4356() {
    let summary = simulate_burn(&gmat_system(), 4709.5, 4356.0, BURN_S).unwrap();
    eprintln!(
        "dry 4356 kg: mass {:.2e} kg, pressure {:.2e} kPa, dV {:.2e} m/s from GMAT",
        summary.mass_final_kg - 4685.474430920,
        summary.pressure_final_kpa - 1926.739618263,
        summary.delta_v_m_s - 10.295191
    );
    // peers/gmat/finite_burn.csv, burn_10jets_dry4356 burn_end: total mass
    // 4685.474430920 kg, pressure 1926.739618263 kPa; summary: dv 10.295191 m/s.
    assert!((summary.mass_final_kg - 4685.474430920).abs() < FUEL_TOL_KG);
    assert!((summary.pressure_final_kpa - 1926.739618263).abs() < PRESSURE_TOL_KPA);
    assert!((summary.delta_v_m_s - 10.295191).abs() < DV_TOL_M_S);
}

#[test]
fn val_gmat_fuel_use_ignores_the_thrust_scale_factor() {
    // GMAT's mass flow is DC F / (g0 Isp): the closed form 10 * 26.4 /
    // (9.81 * 221.11) * 197.4 = 24.025569 kg printed in finite_burn_summary.txt has
    // no 0.928 in it.
    let p = gmat_system().performance(353.5).unwrap();
    let closed_form_kg = 10.0 * 26.4 / (9.81 * 221.11) * BURN_S;
    eprintln!(
        "mass flow against the closed form {:.2e} kg; closed form against GMAT's print {:.2e} kg",
        p.mass_flow_kg_s * BURN_S - closed_form_kg,
        closed_form_kg - 24.025569
    );
    assert!((p.mass_flow_kg_s * BURN_S - closed_form_kg).abs() < 1e-12);
    assert!((closed_form_kg - 24.025569).abs() < PRINTED_FUEL_TOL_KG);
}
