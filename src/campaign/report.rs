//! What `apsis evaluate` reports, as data: the paper's Table 2 columns per burn,
//! totals, the mean perigee/apogee history, constraint violations and the
//! end-of-life margin. The Markdown, CSV and SVG renderings of it are
//! [`crate::report::campaign`]'s.

use serde::{Deserialize, Serialize};

use crate::apsides::ApsisSummary;
use crate::eol::EolReport;
use crate::schema::campaign::{BandConfig, BurnReference};

use crate::apsides::OrbitSummary;

/// One burn, with the columns of the paper's Table 2 and more.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BurnReport {
    /// 1-based index in the campaign.
    pub index: usize,
    /// Label.
    pub name: String,
    /// `"PR"`, `"PL"`, `"AR"` or `"AL"`.
    #[serde(rename = "type")]
    pub burn_type: String,
    /// Ignition, UTC.
    pub start_utc: String,
    /// Apsis the burn is centred on, UTC.
    pub centre_utc: String,
    /// The same, days since the campaign's initial epoch.
    pub centre_elapsed_days: f64,
    /// Cut-off, UTC.
    pub end_utc: String,
    /// Burn duration, s.
    pub duration_s: f64,
    /// Fuel used, kg.
    pub fuel_kg: f64,
    /// Finite-burn delta-V `int |F/m| dt`, m/s.
    #[serde(rename = "delta_v_ms")]
    pub delta_v_m_s: f64,
    /// Time average of the raw thrust of one jet (before scale factor), N.
    pub mean_thrust_per_jet_n: f64,
    /// Post-burn mean perigee altitude, km.
    pub post_perigee_alt_km: f64,
    /// Post-burn mean apogee altitude, km.
    pub post_apogee_alt_km: f64,
    /// Pre-burn mean perigee altitude (at the apsis the burn is centred on), km.
    pub pre_perigee_alt_km: f64,
    /// Pre-burn mean apogee altitude, km.
    pub pre_apogee_alt_km: f64,
    /// `"perigee"` or `"apogee"`: the altitude the burn type controls; `"duration"`
    /// for a fixed-duration burn.
    pub controlled: String,
    /// Goal on the controlled altitude, km (None: fixed duration).
    pub goal_alt_km: Option<f64>,
    /// What the targeter was given: the controlled altitude, or the equivalent
    /// semi-major axis near circular (see [`super::targeter_goal`]).
    pub targeted: String,
    /// Expected value of the other altitude, km (reported, not controlled).
    pub expected_other_alt_km: Option<f64>,
    /// Tank pressure at ignition, kPa.
    pub tank_pressure_start_kpa: f64,
    /// Tank pressure at cut-off, kPa.
    pub tank_pressure_end_kpa: f64,
    /// Fuel left after the burn, kg.
    pub fuel_remaining_kg: f64,
    /// Total mass after the burn, kg.
    pub mass_after_kg: f64,
    /// Impulsive delta-V that seeded the design, m/s (None for fixed burns).
    #[serde(rename = "impulsive_delta_v_ms")]
    pub impulsive_delta_v_m_s: Option<f64>,
    /// `"fixed-duration"`, `"converged"`, or the targeter's status message.
    pub status: String,
    /// Targeter iterations (0 for fixed burns).
    pub iterations: usize,
    /// How the apsis was found (None for a burn at a fixed ignition epoch).
    pub apsis: Option<ApsisSummary>,
    /// Published values for comparison, when the problem file gives them.
    pub reference: Option<BurnReference>,
    /// Thrust history file written for this burn (relative to the output folder).
    pub thrust_history_file: Option<String>,
    /// The orbit at cut-off in full: state, osculating and mean elements.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub post_burn: Option<PostBurnOrbit>,
}

/// Six orbital elements, km and degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ElementsReport {
    /// Semi-major axis, km.
    pub sma_km: f64,
    /// Eccentricity.
    pub ecc: f64,
    /// Inclination, deg (EME2000).
    pub inc_deg: f64,
    /// Right ascension of the ascending node, deg.
    pub raan_deg: f64,
    /// Argument of perigee, deg.
    pub argp_deg: f64,
    /// True anomaly (osculating) or mean anomaly (mean elements), deg.
    pub anomaly_deg: f64,
}

/// The orbit at a burn's cut-off (issue 11 item 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PostBurnOrbit {
    /// Cut-off epoch, UTC, to the microsecond.
    pub epoch_utc: String,
    /// Position, EME2000, km.
    pub position_km: [f64; 3],
    /// Velocity, EME2000, km/s.
    pub velocity_kms: [f64; 3],
    /// Total mass, kg.
    pub mass_kg: f64,
    /// Osculating Keplerian elements (mu = 398600.4415 km^3/s^2), anomaly = true anomaly.
    pub osculating: ElementsReport,
    /// Brouwer-Lyddane mean elements (GMAT `BrouwerMeanShort`), anomaly = mean anomaly.
    pub mean: ElementsReport,
}

impl PostBurnOrbit {
    /// From the state at cut-off and its mean elements.
    pub fn new(
        state: &crate::SpacecraftState,
        mean: &crate::elements::mean::MeanElements,
    ) -> crate::Result<Self> {
        let osc = crate::elements::kepler::KeplerianElements::from_cartesian(
            &state.position_km,
            &state.velocity_kms,
            crate::constants::MU_EARTH_KM3S2,
        )?;
        let (r, v) = (state.position_km, state.velocity_kms);
        Ok(Self {
            epoch_utc: crate::time::format_iso_utc_us(state.epoch),
            position_km: [r.x, r.y, r.z],
            velocity_kms: [v.x, v.y, v.z],
            mass_kg: state.mass_kg,
            osculating: ElementsReport {
                sma_km: osc.sma_km,
                ecc: osc.ecc,
                inc_deg: osc.inc_rad.to_degrees(),
                raan_deg: osc.raan_rad.to_degrees(),
                argp_deg: osc.argp_rad.to_degrees(),
                anomaly_deg: osc.ta_rad.to_degrees(),
            },
            mean: ElementsReport {
                sma_km: mean.sma_km,
                ecc: mean.ecc,
                inc_deg: mean.inc_rad.to_degrees(),
                raan_deg: mean.raan_rad.to_degrees(),
                argp_deg: mean.argp_rad.to_degrees(),
                anomaly_deg: mean.mean_anomaly_rad.to_degrees(),
            },
        })
    }

    /// CSV header of [`Self::csv_fields`].
    pub const CSV_HEADER: &'static str = "end_epoch_utc_us,end_x_km,end_y_km,end_z_km,end_vx_kms,end_vy_kms,end_vz_kms,end_mass_kg,osc_sma_km,osc_ecc,osc_inc_deg,osc_raan_deg,osc_argp_deg,osc_ta_deg,mean_sma_km,mean_ecc,mean_inc_deg,mean_raan_deg,mean_argp_deg,mean_ma_deg";

    /// The fields as CSV (full double precision for the state).
    pub fn csv_fields(&self) -> String {
        let e = |x: &ElementsReport| {
            format!(
                "{:.6},{:.9},{:.6},{:.6},{:.6},{:.6}",
                x.sma_km, x.ecc, x.inc_deg, x.raan_deg, x.argp_deg, x.anomaly_deg
            )
        };
        let (r, v) = (self.position_km, self.velocity_kms);
        format!(
            "{},{:.9},{:.9},{:.9},{:.12},{:.12},{:.12},{:.6},{},{}",
            self.epoch_utc,
            r[0],
            r[1],
            r[2],
            v[0],
            v[1],
            v[2],
            self.mass_kg,
            e(&self.osculating),
            e(&self.mean)
        )
    }
}

/// A sample of the mean perigee/apogee history.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HistoryPoint {
    /// Days since the campaign's initial epoch.
    pub elapsed_days: f64,
    /// Mean perigee altitude, km.
    pub perigee_alt_km: f64,
    /// Mean apogee altitude, km.
    pub apogee_alt_km: f64,
    /// Burns completed before this sample.
    pub burns_done: usize,
}

/// An orbit outside the science band.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BandViolation {
    /// The burn whose post-burn orbit (or following coast) violates the band; None
    /// for the initial orbit and the coast before the first burn.
    pub burn: Option<usize>,
    /// Its name, or `"initial orbit"`.
    pub burn_name: String,
    /// `"band minimum"` (mean perigee below `min_alt_km`) or `"band maximum"` (mean
    /// apogee above `max_alt_km`).
    pub constraint: String,
    /// Where: `"post-burn orbit"` or `"coast"`.
    pub phase: String,
    /// First epoch of the violation, UTC.
    pub epoch_utc: String,
    /// Worst altitude reached, km.
    pub altitude_km: f64,
    /// The limit, km.
    pub limit_km: f64,
}

/// Any other constraint the campaign breaks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConstraintViolation {
    /// The burn responsible (None: the campaign as a whole).
    pub burn: Option<usize>,
    /// Its name.
    pub burn_name: String,
    /// `"end-of-life reserve"`, `"goal"`, `"checkout interval"`, ...
    pub constraint: String,
    /// What happened, with the numbers.
    pub message: String,
}

/// The whole campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignReport {
    /// Problem name.
    pub name: Option<String>,
    /// Problem file.
    pub problem_file: String,
    /// Force models of the propagation.
    pub force_models: Vec<String>,
    /// Propulsion summary (jets, scale factor and convention, Isp, g0, thruster model).
    pub propulsion: String,
    /// Modelling assumptions, one a line.
    pub assumptions: Vec<String>,
    /// Initial orbit.
    pub initial_orbit: OrbitSummary,
    /// One entry per burn, in order.
    pub burns: Vec<BurnReport>,
    /// Sum of the burns' fuel, kg.
    pub total_fuel_kg: f64,
    /// Sum of the burns' finite-burn delta-V, m/s.
    #[serde(rename = "total_delta_v_ms")]
    pub total_delta_v_m_s: f64,
    /// Sum of burn durations, s.
    pub total_burn_duration_s: f64,
    /// Fuel left after the campaign, kg.
    pub fuel_remaining_kg: f64,
    /// Tank pressure after the campaign, kPa.
    pub tank_pressure_final_kpa: f64,
    /// Final orbit, after the final coast.
    pub final_orbit: OrbitSummary,
    /// Difference between the burn-by-burn design run and one continuous replay of
    /// the whole campaign at the final epoch, m.
    pub replay_difference_m: f64,
    /// Science band.
    pub band: BandConfig,
    /// Orbits outside the band.
    pub band_violations: Vec<BandViolation>,
    /// Other broken constraints (reserve, goals, checkout).
    pub constraint_violations: Vec<ConstraintViolation>,
    /// Warnings that are not violations.
    pub warnings: Vec<String>,
    /// End-of-life model from the final orbit.
    pub eol: Option<EolReport>,
    /// Mean perigee/apogee history.
    pub history: Vec<HistoryPoint>,
    /// Wall-clock time of the evaluation, s.
    // Timings are in the run log (`run.log`), not in the results: a re-run on the
    // same inputs leaves the results byte for byte unchanged.
    #[serde(skip_serializing, default)]
    pub wall_time_s: f64,
}

impl CampaignReport {
    /// True when no band, reserve or goal constraint is broken.
    pub fn feasible(&self) -> bool {
        self.band_violations.is_empty() && self.constraint_violations.is_empty()
    }
}
