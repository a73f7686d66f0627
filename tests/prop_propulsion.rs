//! Property tests of the propulsion model and the thrust history reader.

use std::path::Path;

use apsis::formats::thrust_history::ThrustHistory;
use apsis::propulsion::{simulate_burn, PropulsionConfig, PropulsionSystem, ThrusterConfig};
use proptest::prelude::*;

fn blow_down_system() -> PropulsionSystem {
    // A pressure-dependent thrust (C1 + C2 P) so that thrust and flow change as the
    // tank blows down.
    let config = PropulsionConfig {
        thruster: ThrusterConfig::GmatPolynomial {
            thrust_coefficients: vec![6.0, 0.01],
            isp_coefficients: vec![200.0, 0.01],
        },
        ..PropulsionConfig::fermi_gmat_reference(1004.0)
    };
    PropulsionSystem::new(&config).unwrap()
}

proptest! {
    /// Mass never increases and the tank pressure never rises during a burn; the
    /// delta-V lies between the rocket equation at the final and initial exhaust
    /// velocities (c falls monotonically with the pressure here).
    #[test]
    fn burns_only_consume(duration_s in 0.5f64..2000.0, fuel0 in 50.0f64..353.5) {
        let system = blow_down_system();
        let dry = 4002.5;
        let m0 = dry + fuel0;
        match simulate_burn(&system, m0, dry, duration_s) {
            Ok(s) => {
                prop_assert!(s.mass_final_kg <= s.mass_initial_kg);
                prop_assert!(s.pressure_final_kpa <= s.pressure_initial_kpa);
                let c0 = system.performance(fuel0).unwrap().exhaust_velocity_m_s();
                let c1 = system.performance(s.mass_final_kg - dry).unwrap().exhaust_velocity_m_s();
                let ln = (s.mass_initial_kg / s.mass_final_kg).ln();
                prop_assert!(s.delta_v_m_s <= c0 * ln * (1.0 + 1e-12));
                prop_assert!(s.delta_v_m_s >= c1 * ln * (1.0 - 1e-12));
            }
            // Running the tank dry is a reported error, never a panic or NaN.
            Err(e) => prop_assert!(e.to_string().contains("fuel")),
        }
    }

    /// The reader returns an error, never panics, on arbitrary text.
    #[test]
    fn reader_never_panics(text in "\\PC{0,400}") {
        let _ = ThrustHistory::parse(&text, Path::new("fuzz.thrust"));
    }

    /// Nor on lines shaped like a thrust file with random tokens.
    #[test]
    fn reader_never_panics_on_near_misses(
        tokens in proptest::collection::vec(
            prop_oneof![
                Just("BeginThrust {A}".to_string()),
                Just("EndThrust {A}".to_string()),
                Just("Start_Epoch = 01 Jan 2010 00:00:00.000".to_string()),
                Just("ModelThrustAndMassRate".to_string()),
                Just("ModelAccelOnly".to_string()),
                "[0-9. eE+-]{0,30}",
                "[A-Za-z_]{1,12} = [A-Za-z0-9 :.]{0,24}",
            ],
            0..20,
        )
    ) {
        let _ = ThrustHistory::parse(&tokens.join("\n"), Path::new("fuzz.thrust"));
    }
}
