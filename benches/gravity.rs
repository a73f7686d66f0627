//! One evaluation of the EGM96 field in EME2000 at the Appendix A initial state, the hot path
//! of every propagation (`cargo bench --features bench --bench gravity`).

use apsis::dynamics::gravity::{CentralTerm, SphericalHarmonicGravity};
use apsis::dynamics::{Environment, ForceModel};
use apsis::SpacecraftState;
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use hifitime::Epoch;
use nalgebra::{Matrix3, Vector3};

fn bench_gravity(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/gravity/EGM96_70.gfc");
    let epoch = Epoch::from_gregorian_utc(2022, 8, 7, 4, 36, 9, 0);
    // Orekit's EME2000 -> ITRF at that epoch (reference/appendix_a_initial_epoch.txt).
    let env = Environment {
        epoch,
        inputs_epoch: epoch,
        eme2000_to_ecef: Matrix3::new(
            0.910407214184322,
            0.413708539552610,
            -0.001987124150404,
            -0.413707614391570,
            0.910409382456710,
            0.000875288083062,
            0.002171210625166,
            0.000025219806454,
            0.999997642601413,
        ),
        earth_omega_eme2000_rad_s: Vector3::zeros(),
        sun_eme2000_km: Vector3::zeros(),
        moon_eme2000_km: Vector3::zeros(),
    };
    let state = SpacecraftState {
        epoch,
        position_km: Vector3::new(-1368.95, -6097.89, 2910.01),
        velocity_kms: Vector3::new(7.46047, -1.35143, 0.685633),
        mass_kg: 4356.0,
    };
    for n in [8, 20, 70] {
        let field = SphericalHarmonicGravity::from_file(path, n, n, CentralTerm::Included).unwrap();
        c.bench_function(&format!("EGM96 {n}x{n} acceleration in EME2000"), |b| {
            b.iter(|| field.acceleration_kms2(black_box(&env), black_box(&state)))
        });
    }
}

criterion_group! {
    name = benches;
    // Microseconds an evaluation: two seconds of samples resolve it.
    config = Criterion::default()
        .warm_up_time(std::time::Duration::from_secs(1))
        .measurement_time(std::time::Duration::from_secs(2));
    targets = bench_gravity
}
criterion_main!(benches);
