//! The `[optimizer]` table of a problem file.
//!
//! ```toml
//! [optimizer]
//! target_perigee_alt_km = 563.0     # default: the template's last burn goals
//! target_apogee_alt_km = 563.0
//! calibration_min_fraction = 0.5    # calibration burns in [0.5 d, d] of their template d
//! calibration_max_fraction = 1.0    # ... or up to this multiple of d (default 1)
//! reserve_probability = 0.99        # chance-constrained reserve (needs [montecarlo])
//! max_burn_s = 900.0
//! [optimizer.scp]                   # any ScpSettings field, over the optimizer's defaults
//! max_iterations = 60
//! ```
//!
//! Everything else (start orbit, burn types and count, calibration durations, checkout
//! interval, band, EOL sequence and reserve) comes from the problem's `[initial_state]`,
//! `[campaign]` and `[eol]` tables, so an optimized problem states the same campaign as the
//! hand design it improves on.

use serde::{Deserialize, Serialize};

use crate::check::limits;
use crate::check::{finite, positive, Limits};
use crate::schema::campaign::BandConfig;
use crate::scp::{Curvature, ScpSettings};
use crate::{ApsisError, Result};

/// Smallest and largest `reserve_probability` (issue 22: (0.5, 0.99999]; the
/// chance constraint of [`super::robust`]).
pub const PROBABILITY_RANGE: (f64, f64) = (0.5, 0.99999);

/// The `[optimizer]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizerConfig {
    /// Target mean perigee altitude, km (default: the last burn's `perigee_alt_km`, or the
    /// goal of the last PR/PL burn).
    #[serde(default)]
    pub target_perigee_alt_km: Option<f64>,
    /// Target mean apogee altitude, km (default: the last burn's `apogee_alt_km`, or the
    /// goal of the last AR/AL burn).
    #[serde(default)]
    pub target_apogee_alt_km: Option<f64>,
    /// Accepted miss of each final mean apsis altitude, km (default:
    /// `campaign.altitude_tolerance_km`, else 0.01).
    #[serde(default)]
    pub target_tolerance_km: Option<f64>,
    /// Altitude band (default: `campaign.band`, else 450-575 km).
    #[serde(default)]
    pub band: Option<BandConfig>,
    /// Usable fuel required after the deorbit, kg (default: `eol.required_reserve_kg`, 9).
    #[serde(default)]
    pub reserve_kg: Option<f64>,
    /// Least time from a cut-off to the next ignition, s, when the problem has no
    /// `[campaign]` table (otherwise `campaign.checkout_interval_s`). Default 86400.
    #[serde(default)]
    pub checkout_interval_s: Option<f64>,
    /// Campaign window: the last cut-off at most this many days after the initial epoch
    /// (default: one day plus, per burn, its checkout and two orbits).
    #[serde(default)]
    pub window_days: Option<f64>,
    /// A calibration burn (fixed `duration_s` in the template) lies in
    /// `[fraction x duration_s, duration_s]` (default 0.5).
    #[serde(default = "default_calibration_fraction")]
    pub calibration_min_fraction: f64,
    /// A calibration burn may be lengthened up to `fraction x duration_s` (default 1: at
    /// most its template duration). Above 1 the optimizer may fly longer checkout burns
    /// where the information they give pays under `reserve_probability`
    /// ([`super::robust`]).
    #[serde(default = "default_calibration_max_fraction")]
    pub calibration_max_fraction: f64,
    /// Probability with which the end-of-life reserve must hold under the problem's
    /// campaign error model (`[montecarlo]`, as `apsis montecarlo --campaign` flies it),
    /// in (0.5, 0.99999]; default none: the reserve is deterministic. See
    /// [`super::robust`].
    #[serde(default)]
    pub reserve_probability: Option<f64>,
    /// Multiples of the checkout burns' template durations that
    /// `apsis optimize --calibration-trade` sweeps (default 0.5, 1, 2, 4, 8).
    #[serde(default = "default_calibration_trade_factors")]
    pub calibration_trade_factors: Vec<f64>,
    /// Longest burn, s (default 900).
    #[serde(default = "default_max_burn")]
    pub max_burn_s: f64,
    /// Largest offset of a burn centre from its apsis, orbits (default 1/4): the burn stays
    /// on the apsis' half of the orbit, so that it keeps its type (a PR burn nearer perigee
    /// than apogee would be an apogee raise).
    #[serde(default = "default_max_offset")]
    pub max_offset_orbits: f64,
    /// Starts of the optimization: the impulsive seed with every burn offset moved by each
    /// of these, orbits (default `[0]`, one start). With the final orbit measured over
    /// two orbits (no cut-off can gain from where the orbit is read), starts at 0 and
    /// -+1/8 orbit converge within 0.003 kg on the bundled problem (51.4536, 51.4529 and
    /// 51.4557 kg), so one start is the default; more remain available, the best
    /// converged run is kept and every start is reported.
    #[serde(default = "default_starts")]
    pub multi_start_offsets_orbits: Vec<f64>,
    /// Starting durations of the burns, s, one per burn in template order (default: the
    /// impulsive seed's). Each is clamped to its burn's duration limits.
    #[serde(default)]
    pub seed_durations_s: Option<Vec<f64>>,
    /// Starting offsets of the burn centres from their reference apsides, orbits, one per
    /// burn (default: 0, on the apsis). Within +-0.5 orbit; clamped to
    /// `max_offset_orbits`.
    #[serde(default)]
    pub seed_offsets_orbits: Option<Vec<f64>>,
    /// Largest step of a burn-epoch offset in one iteration, orbits (default 1/8).
    #[serde(default = "default_offset_step")]
    pub max_offset_step_orbits: f64,
    /// Polish each burn with the single-burn targeter after convergence (default true).
    #[serde(default = "yes")]
    pub polish: bool,
    /// Re-simulate every iterate in one continuous propagation and log it (default true).
    #[serde(default = "yes")]
    pub verify_iterates: bool,
    /// How the loop's Jacobians are computed: `"finite_differences"` (default, central
    /// differences of the full-model campaign) or `"variational"` (the variational
    /// equations beside the trajectory, J2-truncated gradient; `optimize::jacobian`).
    #[serde(default)]
    pub jacobian: JacobianMethod,
    /// Most re-calibrations of the deorbit surrogate against the full EOL model
    /// (default 3).
    #[serde(default = "default_surrogate_updates")]
    pub max_surrogate_updates: usize,
    /// Also optimize to the hand design's achieved final orbit, for a like-for-like fuel
    /// comparison (default true).
    #[serde(default = "yes")]
    pub compare_at_equal_orbit: bool,
    /// Trade study settings.
    #[serde(default)]
    pub trade: TradeConfig,
    /// SCvx settings over the optimizer's defaults ([`default_scp_settings`]).
    #[serde(default)]
    pub scp: Option<toml::Table>,
    /// Campaign window, revolution search and burn-count limits (`[optimizer.schedule]`).
    #[serde(default)]
    pub schedule: ScheduleConfig,
    /// Operational windows: lighting and no-burn intervals (`[optimizer.windows]`).
    #[serde(default)]
    pub windows: WindowsConfig,
}

/// The `[optimizer.trade]` table: target altitudes of the reserve trade study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TradeConfig {
    /// Lowest circular target altitude, km (default 540).
    #[serde(default = "default_trade_min")]
    pub min_alt_km: f64,
    /// Highest, km (default 575).
    #[serde(default = "default_trade_max")]
    pub max_alt_km: f64,
    /// Step, km (default 5).
    #[serde(default = "default_trade_step")]
    pub step_km: f64,
}

impl Default for TradeConfig {
    fn default() -> Self {
        Self {
            min_alt_km: default_trade_min(),
            max_alt_km: default_trade_max(),
            step_km: default_trade_step(),
        }
    }
}

fn default_calibration_fraction() -> f64 {
    0.5
}
fn default_calibration_trade_factors() -> Vec<f64> {
    vec![0.5, 1.0, 2.0, 4.0, 8.0]
}
fn default_calibration_max_fraction() -> f64 {
    1.0
}
fn default_max_burn() -> f64 {
    900.0
}
fn default_starts() -> Vec<f64> {
    vec![0.0]
}
fn default_max_offset() -> f64 {
    0.25
}
fn default_offset_step() -> f64 {
    0.125
}
fn default_surrogate_updates() -> usize {
    3
}
fn default_trade_min() -> f64 {
    540.0
}
fn default_trade_max() -> f64 {
    575.0
}
fn default_trade_step() -> f64 {
    5.0
}
fn yes() -> bool {
    true
}

impl Default for OptimizerConfig {
    fn default() -> Self {
        Self {
            target_perigee_alt_km: None,
            target_apogee_alt_km: None,
            target_tolerance_km: None,
            band: None,
            reserve_kg: None,
            checkout_interval_s: None,
            window_days: None,
            calibration_min_fraction: default_calibration_fraction(),
            calibration_max_fraction: default_calibration_max_fraction(),
            reserve_probability: None,
            calibration_trade_factors: default_calibration_trade_factors(),
            max_burn_s: default_max_burn(),
            max_offset_orbits: default_max_offset(),
            multi_start_offsets_orbits: default_starts(),
            seed_durations_s: None,
            seed_offsets_orbits: None,
            max_offset_step_orbits: default_offset_step(),
            polish: true,
            verify_iterates: true,
            jacobian: JacobianMethod::default(),
            max_surrogate_updates: default_surrogate_updates(),
            compare_at_equal_orbit: true,
            trade: TradeConfig::default(),
            scp: None,
            schedule: ScheduleConfig::default(),
            windows: WindowsConfig::default(),
        }
    }
}

/// How the optimizer's Jacobians are computed (`[optimizer] jacobian`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JacobianMethod {
    /// Central differences of the full-model campaign (20 simulations for 5 burns).
    #[default]
    FiniteDifferences,
    /// The variational equations beside the trajectory (`optimize::jacobian`).
    Variational,
}

/// The optimizer's SCvx defaults, tuned to the campaign problem's scaling (offsets in
/// eighths of an orbit, durations in minutes, residuals in the units of
/// [`super::problem::Scaling`], 10 km / 11 kg on the bundled problem):
///
/// - the plain linear SCvx subproblem: on this problem the damped-BFGS model of the
///   Lagrangian's curvature, learnt from noisy finite differences along a flat valley,
///   over-estimated the curvature and stopped at spurious stationary points from poor
///   starts (0.19 kg above the optimum), where the linear model kept stepping;
/// - trust radius at most 1 (one eighth of an orbit, one minute), starting at 0.5;
/// - penalty weight 10: the fuel unit is what a unit of semi-major axis costs, so the
///   multipliers are of order 1 on any problem (about 1.1 on the bundled one), and 10 is
///   exact for the l1 penalty with margin, and a smaller
///   weight keeps the constraint curvature from dominating the merit; at most 1e3 (a
///   hundred times the multipliers) before a persisting violation is declared infeasible,
///   beyond which the subproblem's scaling degrades (Clarabel then misreads it as unbounded);
/// - stop when the predicted decrease is below 2e-5 of the merit (about 1 g of fuel): the
///   fuel along the feasible set is flat to that level, where the finite-burn and drag
///   effects that separate plans are grams;
/// - feasibility 4e-4: with the derived altitude unit, 0.4 of the target tolerance (4 m of
///   altitude for 10 m, 4.4 g of reserve on the bundled problem), so that the final apsides
///   are met to the target tolerance with the eccentricity vector split in two components.
pub fn default_scp_settings() -> ScpSettings {
    ScpSettings {
        max_iterations: 60,
        curvature: Curvature::Linear,
        trust_radius_initial: 0.5,
        trust_radius_max: 1.0,
        trust_radius_min: 1e-6,
        penalty_weight: 10.0,
        penalty_max: 1e3,
        tol_predicted_decrease: 2e-5,
        tol_step: 1e-5,
        tol_feasibility: 4e-4,
        ..ScpSettings::default()
    }
}

impl OptimizerConfig {
    /// The SCvx settings: [`default_scp_settings`] with the `[optimizer.scp]` entries
    /// over them.
    pub fn scp_settings(&self, ctx: &str) -> Result<ScpSettings> {
        let base = default_scp_settings();
        let Some(over) = &self.scp else {
            return Ok(base);
        };
        let mut table = toml::Table::try_from(&base)
            .map_err(|e| ApsisError::invalid(ctx, "optimizer.scp", "defaults", e.to_string()))?;
        for (k, v) in over {
            table.insert(k.clone(), v.clone());
        }
        let s: ScpSettings =
            toml::Value::Table(table)
                .try_into()
                .map_err(|e: toml::de::Error| {
                    ApsisError::invalid(ctx, "optimizer.scp", "table", e.message().to_string())
                })?;
        s.validate().map_err(|e| e.in_table(ctx, "optimizer.scp"))?;
        Ok(s)
    }

    /// Range checks; `ctx` names the file.
    pub fn validate(&self, ctx: &str) -> Result<()> {
        self.validate_targets(ctx)?;
        self.validate_calibration(ctx)?;
        self.validate_burn_limits(ctx)?;
        self.validate_seeds(ctx)?;
        self.validate_trade(ctx)?;
        self.scp_settings(ctx)?;
        self.schedule.validate(ctx)?;
        self.windows.validate(ctx)?;
        Ok(())
    }

    /// The target orbit, the reserve, the checkout interval, the window and the
    /// altitude band: each a plausible range, the apogee not below the perigee.
    fn validate_targets(&self, ctx: &str) -> Result<()> {
        let alt = limits::ALTITUDE_KM;
        alt.check_opt(
            ctx,
            "optimizer.target_perigee_alt_km",
            self.target_perigee_alt_km,
        )?;
        alt.check_opt(
            ctx,
            "optimizer.target_apogee_alt_km",
            self.target_apogee_alt_km,
        )?;
        Limits::closed(0.0, 1e6, "kg").check_opt(ctx, "optimizer.reserve_kg", self.reserve_kg)?;
        if let (Some(p), Some(a)) = (self.target_perigee_alt_km, self.target_apogee_alt_km) {
            if a < p {
                return Err(ApsisError::invalid(
                    ctx,
                    "optimizer.target_apogee_alt_km",
                    a,
                    format!("below the target perigee {p} km"),
                ));
            }
        }
        if let Some(t) = self.target_tolerance_km {
            positive(ctx, "optimizer.target_tolerance_km", t)?;
        }
        if let Some(c) = self.checkout_interval_s {
            finite(ctx, "optimizer.checkout_interval_s", c)?;
            if c < 0.0 {
                return Err(ApsisError::invalid(
                    ctx,
                    "optimizer.checkout_interval_s",
                    c,
                    "must not be negative",
                ));
            }
        }
        if let Some(w) = self.window_days {
            positive(ctx, "optimizer.window_days", w)?;
        }
        if let Some(b) = &self.band {
            alt.check(ctx, "optimizer.band.min_alt_km", b.min_alt_km)?;
            alt.check(ctx, "optimizer.band.max_alt_km", b.max_alt_km)?;
            if !(b.min_alt_km.is_finite()
                && b.max_alt_km.is_finite()
                && b.max_alt_km > b.min_alt_km)
            {
                return Err(ApsisError::invalid(
                    ctx,
                    "optimizer.band",
                    format!("{} to {} km", b.min_alt_km, b.max_alt_km),
                    "needs finite limits with max_alt_km > min_alt_km",
                ));
            }
        }
        Ok(())
    }

    /// The calibration burns' duration fractions and trade factors, and the reserve's
    /// probability.
    fn validate_calibration(&self, ctx: &str) -> Result<()> {
        if !(self.calibration_min_fraction.is_finite()
            && (0.0..=1.0).contains(&self.calibration_min_fraction))
        {
            return Err(ApsisError::invalid(
                ctx,
                "optimizer.calibration_min_fraction",
                self.calibration_min_fraction,
                "must be in [0, 1]",
            ));
        }
        if !(self.calibration_max_fraction.is_finite()
            && (1.0..=1000.0).contains(&self.calibration_max_fraction))
        {
            return Err(ApsisError::invalid(
                ctx,
                "optimizer.calibration_max_fraction",
                self.calibration_max_fraction,
                "must be in [1, 1000] (a multiple of the template's duration_s)",
            ));
        }
        if self.calibration_trade_factors.is_empty() {
            return Err(ApsisError::invalid(
                ctx,
                "optimizer.calibration_trade_factors",
                "[]",
                "give at least one multiple of the checkout durations",
            ));
        }
        for (i, &f) in self.calibration_trade_factors.iter().enumerate() {
            if !(f.is_finite() && f > 0.0 && f <= 1000.0) {
                return Err(ApsisError::invalid(
                    ctx,
                    format!("optimizer.calibration_trade_factors[{i}]"),
                    f,
                    "must be in (0, 1000]",
                ));
            }
        }
        if let Some(p) = self.reserve_probability {
            let (lo, hi) = PROBABILITY_RANGE;
            if !(p.is_finite() && p > lo && p <= hi) {
                return Err(ApsisError::invalid(
                    ctx,
                    "optimizer.reserve_probability",
                    p,
                    format!("must be in ({lo}, {hi}]"),
                ));
            }
        }
        Ok(())
    }

    /// The longest burn and the ignition-offset search: its step, its reach (half an
    /// orbit at most, the revolution being fixed) and the multi-start offsets within it.
    fn validate_burn_limits(&self, ctx: &str) -> Result<()> {
        // A day of firing is far beyond any tank a LEO spacecraft carries.
        crate::check::Limits::above(0.0, 86_400.0, "s").check(
            ctx,
            "optimizer.max_burn_s",
            self.max_burn_s,
        )?;
        positive(
            ctx,
            "optimizer.max_offset_step_orbits",
            self.max_offset_step_orbits,
        )?;
        positive(ctx, "optimizer.max_offset_orbits", self.max_offset_orbits)?;
        if self.max_offset_orbits > 0.5 {
            return Err(ApsisError::invalid(
                ctx,
                "optimizer.max_offset_orbits",
                self.max_offset_orbits,
                "must be <= 0.5 orbit (the revolution is fixed)",
            ));
        }
        if self.max_offset_step_orbits > 0.25 {
            return Err(ApsisError::invalid(
                ctx,
                "optimizer.max_offset_step_orbits",
                self.max_offset_step_orbits,
                "must be <= 0.25 orbit (larger steps can jump to the neighbouring apsis' minimum)",
            ));
        }
        if self.multi_start_offsets_orbits.is_empty() {
            return Err(ApsisError::invalid(
                ctx,
                "optimizer.multi_start_offsets_orbits",
                "[]",
                "give at least one start (0 is the seed itself)",
            ));
        }
        for (i, &o) in self.multi_start_offsets_orbits.iter().enumerate() {
            if !(o.is_finite() && o.abs() <= self.max_offset_orbits) {
                return Err(ApsisError::invalid(
                    ctx,
                    format!("optimizer.multi_start_offsets_orbits[{i}]"),
                    o,
                    format!(
                        "must be finite and within max_offset_orbits = {}",
                        self.max_offset_orbits
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The user's seed durations (finite, not negative) and offsets (within half an
    /// orbit of the burn's apsis).
    fn validate_seeds(&self, ctx: &str) -> Result<()> {
        for (i, &d) in self.seed_durations_s.iter().flatten().enumerate() {
            if !(d.is_finite() && d >= 0.0) {
                return Err(ApsisError::invalid(
                    ctx,
                    format!("optimizer.seed_durations_s[{i}]"),
                    d,
                    "must be finite and >= 0 s",
                ));
            }
        }
        for (i, &o) in self.seed_offsets_orbits.iter().flatten().enumerate() {
            if !(o.is_finite() && o.abs() <= 0.5) {
                return Err(ApsisError::invalid(
                    ctx,
                    format!("optimizer.seed_offsets_orbits[{i}]"),
                    o,
                    "must be finite and within +-0.5 orbit of the burn's apsis",
                ));
            }
        }
        Ok(())
    }

    /// The `[optimizer.trade]` altitude sweep: both ends plausible altitudes, a positive
    /// step, the top not below the bottom.
    fn validate_trade(&self, ctx: &str) -> Result<()> {
        let alt = limits::ALTITUDE_KM;
        let t = &self.trade;
        alt.check(ctx, "optimizer.trade.min_alt_km", t.min_alt_km)?;
        alt.check(ctx, "optimizer.trade.max_alt_km", t.max_alt_km)?;
        Limits::above(0.0, 1e4, "km").check(ctx, "optimizer.trade.step_km", t.step_km)?;
        if t.max_alt_km < t.min_alt_km {
            return Err(ApsisError::invalid(
                ctx,
                "optimizer.trade.max_alt_km",
                t.max_alt_km,
                format!("below min_alt_km {}", t.min_alt_km),
            ));
        }
        Ok(())
    }
}

/// The `[optimizer.schedule]` table: when the campaign may fly, how far the optimizer looks
/// for a burn's revolution, and how many burns of which types it may use
/// ([`crate::optimize::schedule`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScheduleConfig {
    /// No ignition before this epoch (UTC unless suffixed; default: the initial epoch).
    #[serde(default)]
    pub not_before: Option<String>,
    /// The last cut-off at or before this epoch (default: `optimizer.window_days`).
    #[serde(default)]
    pub last_cutoff_by: Option<String>,
    /// Later revolutions tried for each burn beyond the first one its least wait allows
    /// (default 0: the least-wait revolution only). Each try is a whole SCvx run.
    #[serde(default)]
    pub revolution_search: u32,
    /// Least number of burns, calibration burns included (default: the template's count).
    #[serde(default)]
    pub min_burns: Option<usize>,
    /// Most burns, calibration burns included (default: the template's count).
    #[serde(default)]
    pub max_burns: Option<usize>,
    /// Burn types the alternatives may use after the calibration burns (default: the
    /// template's types).
    #[serde(default)]
    pub burn_types: Option<Vec<crate::propulsion::burn::BurnType>>,
    /// Least wait after each goal burn but the last of an alternative template, s
    /// (default: the longest `wait_after_s` of the template's goal burns but its last).
    #[serde(default)]
    pub intermediate_wait_s: Option<f64>,
}

/// Most burns an alternative may have: the enumeration grows as the types to this power.
pub const MAX_BURNS_LIMIT: usize = 12;

/// A parsed epoch, the error naming `key`.
pub fn epoch_key(ctx: &str, key: &str, text: &str) -> Result<hifitime::Epoch> {
    crate::time::parse_epoch(text)
        .map_err(|e| ApsisError::invalid(ctx, key, text, format!("not an epoch: {e}")))
}

impl ScheduleConfig {
    /// Range checks; `ctx` names the file.
    pub fn validate(&self, ctx: &str) -> Result<()> {
        let nb = self
            .not_before
            .as_deref()
            .map(|t| epoch_key(ctx, "optimizer.schedule.not_before", t))
            .transpose()?;
        let by = self
            .last_cutoff_by
            .as_deref()
            .map(|t| epoch_key(ctx, "optimizer.schedule.last_cutoff_by", t))
            .transpose()?;
        if let (Some(a), Some(b)) = (nb, by) {
            if b <= a {
                return Err(ApsisError::invalid(
                    ctx,
                    "optimizer.schedule.last_cutoff_by",
                    self.last_cutoff_by.as_deref().unwrap_or_default(),
                    "must be after optimizer.schedule.not_before",
                ));
            }
        }
        if self.revolution_search > 5 {
            return Err(ApsisError::invalid(
                ctx,
                "optimizer.schedule.revolution_search",
                self.revolution_search,
                "must be 0 to 5 (each revolution tried is a whole optimization)",
            ));
        }
        for (key, v) in [
            ("optimizer.schedule.min_burns", self.min_burns),
            ("optimizer.schedule.max_burns", self.max_burns),
        ] {
            if let Some(n) = v {
                if !(1..=MAX_BURNS_LIMIT).contains(&n) {
                    return Err(ApsisError::invalid(
                        ctx,
                        key,
                        n,
                        format!("must be 1 to {MAX_BURNS_LIMIT}"),
                    ));
                }
            }
        }
        if let (Some(a), Some(b)) = (self.min_burns, self.max_burns) {
            if b < a {
                return Err(ApsisError::invalid(
                    ctx,
                    "optimizer.schedule.max_burns",
                    b,
                    format!("below optimizer.schedule.min_burns = {a}"),
                ));
            }
        }
        if let Some(t) = &self.burn_types {
            if t.is_empty() {
                return Err(ApsisError::invalid(
                    ctx,
                    "optimizer.schedule.burn_types",
                    "[]",
                    "give at least one of \"PR\", \"AR\", \"PL\", \"AL\"",
                ));
            }
        }
        if let Some(w) = self.intermediate_wait_s {
            Limits::closed(0.0, 86_400.0 * 60.0, "s").check(
                ctx,
                "optimizer.schedule.intermediate_wait_s",
                w,
            )?;
        }
        Ok(())
    }
}

/// When burns may fire: `any` time, only in full `sunlight` (outside the penumbra), or only
/// in `eclipse` (inside the umbra), by the conical shadow model of
/// [`crate::dynamics::srp::conical_shadow_fraction`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Lighting {
    /// No lighting rule.
    #[default]
    Any,
    /// Shadow function 1 at every instant of the burn.
    Sunlit,
    /// Shadow function 0 at every instant of the burn.
    Eclipse,
}

/// One `quiet_before` entry: no burn in the `hours` before `epoch`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuietBefore {
    /// The listed epoch (UTC unless suffixed).
    pub epoch: String,
    /// Hours before it in which no burn may fire, h.
    pub hours: f64,
}

/// The `[optimizer.windows]` table ([`crate::optimize::windows`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindowsConfig {
    /// Lighting rule (default `any`).
    #[serde(default)]
    pub lighting: Lighting,
    /// Margin kept from every shadow edge and interval edge by the optimizer's rows, s
    /// (default 30; the check of the flown burns uses none).
    #[serde(default = "default_window_margin")]
    pub margin_s: f64,
    /// UTC intervals `[start, end]` in which no burn may fire (default none).
    #[serde(default)]
    pub no_burn_utc: Vec<[String; 2]>,
    /// No burn in the given hours before each listed epoch (default none).
    #[serde(default)]
    pub quiet_before: Vec<QuietBefore>,
    /// The seed takes the first revolution whose windows hold the burn within this offset
    /// of its apsis, orbits (default 0.02, 7 deg: a cosine loss under 0.8 %).
    #[serde(default = "default_near_apsis")]
    pub near_apsis_orbits: f64,
    /// Else, after this many revolutions that hold it at all, the one nearest its apsis
    /// (default 16, about a day in LEO).
    #[serde(default = "default_look_ahead")]
    pub look_ahead_revolutions: usize,
}

fn default_window_margin() -> f64 {
    30.0
}
fn default_near_apsis() -> f64 {
    0.02
}
fn default_look_ahead() -> usize {
    16
}

impl Default for WindowsConfig {
    fn default() -> Self {
        Self {
            lighting: Lighting::Any,
            margin_s: default_window_margin(),
            no_burn_utc: Vec::new(),
            quiet_before: Vec::new(),
            near_apsis_orbits: default_near_apsis(),
            look_ahead_revolutions: default_look_ahead(),
        }
    }
}

/// One interval in which no burn may fire.
#[derive(Debug, Clone, PartialEq)]
pub struct Forbidden {
    /// Start.
    pub start: hifitime::Epoch,
    /// End.
    pub end: hifitime::Epoch,
    /// Where it came from (`no_burn_utc[0]`, `quiet_before[1]`).
    pub label: String,
}

impl WindowsConfig {
    /// True when no rule is set.
    pub fn is_empty(&self) -> bool {
        self.lighting == Lighting::Any
            && self.no_burn_utc.is_empty()
            && self.quiet_before.is_empty()
    }

    /// The no-burn intervals of `no_burn_utc` and `quiet_before`, parsed and checked.
    pub fn forbidden(&self, ctx: &str) -> Result<Vec<Forbidden>> {
        let mut out = Vec::new();
        for (i, [a, b]) in self.no_burn_utc.iter().enumerate() {
            let key = format!("optimizer.windows.no_burn_utc[{i}]");
            let start = epoch_key(ctx, &key, a)?;
            let end = epoch_key(ctx, &key, b)?;
            if end <= start {
                return Err(ApsisError::invalid(
                    ctx,
                    key,
                    format!("[{a}, {b}]"),
                    "the end must be after the start",
                ));
            }
            out.push(Forbidden {
                start,
                end,
                label: format!("no_burn_utc[{i}]"),
            });
        }
        for (i, q) in self.quiet_before.iter().enumerate() {
            let key = format!("optimizer.windows.quiet_before[{i}]");
            let end = epoch_key(ctx, &format!("{key}.epoch"), &q.epoch)?;
            Limits::above(0.0, 24.0 * 366.0, "h").check(ctx, &format!("{key}.hours"), q.hours)?;
            out.push(Forbidden {
                start: end - hifitime::Duration::from_seconds(3600.0 * q.hours),
                end,
                label: format!("quiet_before[{i}]"),
            });
        }
        Ok(out)
    }

    /// Range checks; `ctx` names the file.
    pub fn validate(&self, ctx: &str) -> Result<()> {
        Limits::closed(0.0, 3600.0, "s").check(ctx, "optimizer.windows.margin_s", self.margin_s)?;
        Limits::closed(0.0, 0.5, "orbits").check(
            ctx,
            "optimizer.windows.near_apsis_orbits",
            self.near_apsis_orbits,
        )?;
        if !(1..=1000).contains(&self.look_ahead_revolutions) {
            return Err(ApsisError::invalid(
                ctx,
                "optimizer.windows.look_ahead_revolutions",
                self.look_ahead_revolutions,
                "must be 1 to 1000",
            ));
        }
        self.forbidden(ctx)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scp_overrides_merge_over_the_optimizer_defaults() {
        let c: OptimizerConfig = toml::from_str("[scp]\nmax_iterations = 7\n").unwrap();
        let s = c.scp_settings("t.toml").unwrap();
        assert_eq!(s.max_iterations, 7);
        // Untouched fields keep the optimizer's defaults, not the engine's.
        assert_eq!(s.penalty_weight, default_scp_settings().penalty_weight);
        assert_eq!(s.trust_radius_max, 1.0);
    }

    #[test]
    fn bad_entries_name_the_field() {
        let c: OptimizerConfig = toml::from_str("calibration_min_fraction = 1.5\n").unwrap();
        let e = c.validate("t.toml").unwrap_err().to_string();
        assert!(
            e.contains("optimizer.calibration_min_fraction") && e.contains("1.5"),
            "{e}"
        );
        let typo = toml::from_str::<OptimizerConfig>("max_burn = 3.0\n")
            .unwrap_err()
            .to_string();
        assert!(typo.contains("max_burn"), "{typo}");
        let c: OptimizerConfig = toml::from_str("[scp]\npenalty_weight = -1.0\n").unwrap();
        let e = c.validate("t.toml").unwrap_err().to_string();
        assert!(e.contains("penalty_weight"), "{e}");
    }
}
