//! The `[campaign]` table of a problem file: an ordered list of burns with goals
//! and placement rules, the science altitude band and the execution settings.
//!
//! The initial orbit, spacecraft, propulsion system and force model are the
//! problem's own `[initial_state]` (a Cartesian state, osculating elements, or
//! mean perigee x apogee altitudes with inclination and epoch), `[spacecraft]`,
//! `[propulsion]` and `[force_model]` tables.
//!
//! ```toml
//! [campaign]
//! checkout_interval_s = 86400.0      # cut-off to next ignition, at least
//! band = { min_alt_km = 450.0, max_alt_km = 575.0 }
//!
//! [[campaign.burns]]
//! type = "PR"                        # PR/PL centred on apogee, AR/AL on perigee
//! duration_s = 10.0                  # a fixed-duration burn ...
//!
//! [[campaign.burns]]
//! type = "AR"
//! apogee_alt_km = 563.0              # ... or a goal: the altitude the type controls
//! perigee_alt_km = 526.0             # the other one is reported against this
//! not_before = "2022-08-10T00:00:00 UTC"
//! ```

use serde::{Deserialize, Serialize};

use crate::check::limits;
use crate::check::Limits;
use crate::propulsion::burn::BurnType;
use crate::schema::target::CorrectorSettings;
use crate::{ApsisError, Result};

/// Which altitude a burn type controls, and at which apsis it is centred.
///
/// A posigrade or retrograde burn changes the orbit's energy most efficiently
/// opposite the apsis it moves: a periapsis change is made at apoapsis and an
/// apoapsis change at periapsis (paper, Section 2.3).
use crate::orbit_measure::Apsis;

/// The altitude a burn type controls (the other is left to follow).
pub fn controlled_apsis(burn_type: BurnType) -> Apsis {
    match burn_type {
        BurnType::PeriapsisRaise | BurnType::PeriapsisLower => Apsis::Perigee,
        BurnType::ApoapsisRaise | BurnType::ApoapsisLower => Apsis::Apogee,
    }
}

/// The apsis a burn of this type is centred on: opposite the one it controls.
pub fn burn_apsis(burn_type: BurnType) -> Apsis {
    controlled_apsis(burn_type).opposite()
}

/// Short name (`"PR"`, ...) of a burn type, as in the paper's Table 2.
pub fn burn_type_code(burn_type: BurnType) -> &'static str {
    match burn_type {
        BurnType::ApoapsisRaise => "AR",
        BurnType::ApoapsisLower => "AL",
        BurnType::PeriapsisRaise => "PR",
        BurnType::PeriapsisLower => "PL",
    }
}

/// How the apsis a burn is centred on is located (see the `campaign` module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ApsisDefinition {
    /// Where the Brouwer-Lyddane mean anomaly is 0 (perigee) or pi (apogee).
    #[default]
    Mean,
    /// Where the osculating `r . v` changes sign.
    Osculating,
}

fn default_goal_elements() -> crate::schema::target::ElementKind {
    crate::schema::target::ElementKind::Measured
}

/// One burn of the campaign; a `[[campaign.burns]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BurnSpec {
    /// Label for reports (default `burn N`).
    #[serde(default)]
    pub name: Option<String>,
    /// Burn type, `"AR"`, `"AL"`, `"PR"` or `"PL"`: sets the direction (raises `+V`,
    /// lowerings `-V`), the apsis the burn is centred on (PR/PL on apogee, AR/AL on
    /// perigee) and the altitude it controls (PR/PL perigee, AR/AL apogee). Required.
    #[serde(rename = "type")]
    pub burn_type: BurnType,
    /// Fixed burn duration, s, > 0. Give this, or the goal altitude the type
    /// controls. Default: none.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Post-burn mean perigee altitude, km: the goal of a PR/PL burn, the expected
    /// value (reported, not controlled) of an AR/AL burn. >= 0. Default: none.
    #[serde(default)]
    pub perigee_alt_km: Option<f64>,
    /// Post-burn mean apogee altitude, km: the goal of an AR/AL burn, the expected
    /// value (reported) of a PR/PL burn. >= the perigee goal. Default: none.
    #[serde(default)]
    pub apogee_alt_km: Option<f64>,
    /// Earliest ignition, UTC (GMAT or ISO form; default none).
    #[serde(default)]
    pub not_before: Option<String>,
    /// Least wait from this burn's cut-off to the next ignition (its checkout period), s.
    /// Default: `campaign.checkout_interval_s`.
    #[serde(default)]
    pub wait_after_s: Option<f64>,
    /// Ignition epoch of a burn taken from an operations plan (GMAT or ISO form, UTC unless
    /// suffixed): the burn starts exactly then and lasts `duration_s` (required with it);
    /// no apsis is sought and no goal is targeted. Default none (the burn is centred on the
    /// apsis its type requires).
    #[serde(default)]
    pub ignition_epoch: Option<String>,
    /// Thrust direction of a burn at `ignition_epoch`, in VNB (velocity, normal, binormal;
    /// any non-zero length). Default: the type's, `+V` for raises and `-V` for lowerings.
    #[serde(default)]
    pub direction_vnb: Option<[f64; 3]>,
    /// Published values to compare against, for reports only (default none).
    #[serde(default)]
    pub reference: Option<BurnReference>,
}

/// Published figures of a burn (for example the paper's Table 2 row), echoed beside
/// the computed ones in reports. Never an input to the design.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BurnReference {
    /// Burn duration, s.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Fuel used, kg.
    #[serde(default)]
    pub fuel_kg: Option<f64>,
    /// Finite-burn delta-V, m/s.
    #[serde(default)]
    #[serde(rename = "delta_v_ms")]
    pub delta_v_m_s: Option<f64>,
    /// Mean thrust per jet, N.
    #[serde(default)]
    pub mean_thrust_per_jet_n: Option<f64>,
    /// Post-burn perigee altitude, km.
    #[serde(default)]
    pub post_perigee_alt_km: Option<f64>,
    /// Post-burn apogee altitude, km.
    #[serde(default)]
    pub post_apogee_alt_km: Option<f64>,
}

impl BurnSpec {
    /// The goal on the controlled altitude, km (None for a fixed-duration burn).
    pub fn controlled_goal_km(&self) -> Option<f64> {
        if self.duration_s.is_some() {
            return None;
        }
        match controlled_apsis(self.burn_type) {
            Apsis::Perigee => self.perigee_alt_km,
            Apsis::Apogee => self.apogee_alt_km,
        }
    }

    /// The expected value of the altitude the burn does not control, km.
    pub fn uncontrolled_goal_km(&self) -> Option<f64> {
        match controlled_apsis(self.burn_type) {
            Apsis::Perigee => self.apogee_alt_km,
            Apsis::Apogee => self.perigee_alt_km,
        }
    }
}

/// The science altitude band (paper, Section 2.3: 450-575 km).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BandConfig {
    /// Lowest allowed mean perigee altitude, km (default 450).
    #[serde(default = "default_band_min")]
    pub min_alt_km: f64,
    /// Highest allowed mean apogee altitude, km (default 575).
    #[serde(default = "default_band_max")]
    pub max_alt_km: f64,
}

impl Default for BandConfig {
    fn default() -> Self {
        Self {
            min_alt_km: default_band_min(),
            max_alt_km: default_band_max(),
        }
    }
}

fn default_band_min() -> f64 {
    450.0
}
fn default_band_max() -> f64 {
    575.0
}

/// The `[campaign]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignConfig {
    /// The burns, in execution order (at least one). Required.
    pub burns: Vec<BurnSpec>,
    /// Least time from one burn's cut-off to the next burn's ignition, s, >= 0
    /// (default 86400: a day of checkout).
    #[serde(default = "default_checkout")]
    pub checkout_interval_s: f64,
    /// Coast after the last burn before the final orbit is taken, s, >= 0 (default:
    /// the checkout interval).
    #[serde(default)]
    pub final_coast_s: Option<f64>,
    /// Science altitude band the mean perigee and apogee must stay in.
    #[serde(default)]
    pub band: BandConfig,
    /// How the burn apsis is found, `mean` or `osculating` (default `mean`).
    #[serde(default)]
    pub apsis: ApsisDefinition,
    /// How goals and post-burn orbits are read: `measured` (default, the orbit measure of
    /// `crate::orbit_measure`, as the optimizer reads them) or `mean` (Brouwer-Lyddane mean
    /// elements at cut-off, GMAT's `BrouwerMeanShort`: the paper's own convention, for
    /// reproducing its Table 2).
    #[serde(default = "default_goal_elements")]
    pub goal_elements: crate::schema::target::ElementKind,
    /// Tolerance on the controlled altitude goal, km, > 0 (default 0.01).
    #[serde(default = "default_alt_tol")]
    pub altitude_tolerance_km: f64,
    /// Spacing of the perigee/apogee history, s, > 0 (default 300).
    #[serde(default = "default_history_step")]
    pub history_step_s: f64,
    /// Spacing of the thrust-history samples, s, > 0 (default 1).
    #[serde(default = "default_thrust_step")]
    pub thrust_sample_step_s: f64,
    /// Run the end-of-life model from the final orbit (default true; the `[eol]`
    /// table, or its defaults).
    #[serde(default = "yes")]
    pub include_eol: bool,
    /// Targeter settings (default: the targeter's defaults).
    #[serde(default)]
    pub targeter: Option<CorrectorSettings>,
}

fn default_checkout() -> f64 {
    86400.0
}
fn default_alt_tol() -> f64 {
    0.01
}
fn default_history_step() -> f64 {
    300.0
}
fn default_thrust_step() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}

/// The apsis search's window for a burn placed at the next apsis: two orbits of a low
/// Earth orbit (about 95 min each, rounded up), so the burn's apsis lies inside it.
pub const APSIS_SEARCH_BOUND_S: f64 = 12000.0;

/// The duration assumed, for a span bound, of a burn sized by its goal (its length is
/// known only once it is designed): 50 min, a generous figure for one burn of a
/// hydrazine blow-down system.
pub const ASSUMED_BURN_S: f64 = 3000.0;

/// The most time one burn placed at the next apsis can take from the previous cut-off
/// to its own: its least wait, the apsis search window ([`APSIS_SEARCH_BOUND_S`]) and
/// its duration. The one bound of the campaign's run length, used by
/// [`CampaignConfig::end_bound`] and the campaign Monte Carlo's plan bound.
pub fn placed_burn_span_s(wait_s: f64, duration_s: f64) -> f64 {
    wait_s + APSIS_SEARCH_BOUND_S + duration_s
}

impl CampaignConfig {
    /// A bound on when a run of these burns from `start` ends, for the models' span:
    /// every burn waiting its checkout plus two orbits, from its `not_before` or its
    /// `ignition_epoch` when later (so a plan past the data's end is refused when the
    /// models load, before any coast: issue 28 item 3), then the final coast and
    /// `tail_s` (the end of life's span).
    pub fn end_bound(
        &self,
        ctx: &str,
        start: hifitime::Epoch,
        tail_s: f64,
    ) -> Result<hifitime::Epoch> {
        use hifitime::Duration;
        let mut t = start;
        for (i, b) in self.burns.iter().enumerate() {
            for (key, text) in [
                ("not_before", &b.not_before),
                ("ignition_epoch", &b.ignition_epoch),
            ] {
                if let Some(text) = text {
                    let e = crate::time::parse_epoch(text).map_err(|e| {
                        ApsisError::invalid(
                            ctx,
                            format!("campaign.burns[{i}].{key}"),
                            text,
                            e.to_string(),
                        )
                    })?;
                    t = t.max(e);
                }
            }
            t += Duration::from_seconds(placed_burn_span_s(
                self.wait_after_s(i),
                b.duration_s.unwrap_or(ASSUMED_BURN_S),
            ));
        }
        Ok(t + Duration::from_seconds(
            self.final_coast_s.unwrap_or(self.checkout_interval_s) + tail_s,
        ))
    }

    /// Range and consistency checks; `ctx` names the file.
    pub fn validate(&self, ctx: &str) -> Result<()> {
        if self.burns.is_empty() {
            return Err(ApsisError::invalid(
                ctx,
                "campaign.burns",
                0,
                "give at least one burn",
            ));
        }
        COAST_S.check(
            ctx,
            "campaign.checkout_interval_s",
            self.checkout_interval_s,
        )?;
        COAST_S.check_opt(ctx, "campaign.final_coast_s", self.final_coast_s)?;
        if self.goal_elements == crate::schema::target::ElementKind::Osculating {
            return Err(ApsisError::invalid(
                ctx,
                "campaign.goal_elements",
                "osculating",
                "campaign goals are mean altitudes: \"measured\" (default) or \"mean\"",
            ));
        }
        limits::ALTITUDE_KM.check(ctx, "campaign.band.min_alt_km", self.band.min_alt_km)?;
        limits::ALTITUDE_KM.check(ctx, "campaign.band.max_alt_km", self.band.max_alt_km)?;
        if self.band.max_alt_km <= self.band.min_alt_km {
            return Err(ApsisError::invalid(
                ctx,
                "campaign.band.max_alt_km",
                self.band.max_alt_km,
                format!("must exceed min_alt_km {}", self.band.min_alt_km),
            ));
        }
        TOLERANCE_KM.check(
            ctx,
            "campaign.altitude_tolerance_km",
            self.altitude_tolerance_km,
        )?;
        SAMPLE_STEP_S.check(ctx, "campaign.history_step_s", self.history_step_s)?;
        SAMPLE_STEP_S.check(
            ctx,
            "campaign.thrust_sample_step_s",
            self.thrust_sample_step_s,
        )?;
        if let Some(s) = &self.targeter {
            s.validate_at(ctx, "campaign.targeter")?;
        }
        for (i, b) in self.burns.iter().enumerate() {
            validate_burn(ctx, i, b)?;
            COAST_S.check_opt(
                ctx,
                &format!("campaign.burns[{i}].wait_after_s"),
                b.wait_after_s,
            )?;
        }
        Ok(())
    }

    /// Least wait after burn `i`'s cut-off, s: its `wait_after_s`, else the checkout interval.
    pub fn wait_after_s(&self, i: usize) -> f64 {
        self.burns
            .get(i)
            .and_then(|b| b.wait_after_s)
            .unwrap_or(self.checkout_interval_s)
    }
}

/// Published reference figures: any finite number (they are only printed).
const REFERENCE: Limits = Limits::closed(-1e9, 1e9, "");
/// Coasts between burns and after the last one: up to a year.
const COAST_S: Limits = Limits::closed(0.0, 366.0 * 86400.0, "s");
/// Sampling steps of the histories.
const SAMPLE_STEP_S: Limits = Limits::above(0.0, 86400.0, "s");
/// Tolerance on an altitude goal.
const TOLERANCE_KM: Limits = Limits::above(0.0, 100.0, "km");
/// One burn's duration (Fermi's longest Table 2 burn is 209 s; the tank check of
/// `Problem::validate` bounds the sum by the fuel).
pub const BURN_DURATION_S: Limits = Limits::above(0.0, 86400.0, "s");

fn validate_burn(ctx: &str, i: usize, b: &BurnSpec) -> Result<()> {
    // First, so a plan burn missing its duration is told so (not asked for a goal).
    validate_fixed_epoch(ctx, i, b)?;
    let field = |f: &str| format!("campaign.burns[{i}].{f}");
    limits::ALTITUDE_KM.check_opt(ctx, &field("perigee_alt_km"), b.perigee_alt_km)?;
    limits::ALTITUDE_KM.check_opt(ctx, &field("apogee_alt_km"), b.apogee_alt_km)?;
    if let Some(r) = &b.reference {
        // Echoed in reports beside the computed values: a NaN here would print.
        for (name, v) in [
            ("duration_s", r.duration_s),
            ("fuel_kg", r.fuel_kg),
            ("delta_v_ms", r.delta_v_m_s),
            ("mean_thrust_per_jet_n", r.mean_thrust_per_jet_n),
            ("post_perigee_alt_km", r.post_perigee_alt_km),
            ("post_apogee_alt_km", r.post_apogee_alt_km),
        ] {
            REFERENCE.check_opt(ctx, &field(&format!("reference.{name}")), v)?;
        }
    }
    if let (Some(p), Some(a)) = (b.perigee_alt_km, b.apogee_alt_km) {
        if a < p {
            return Err(ApsisError::invalid(
                ctx,
                field("apogee_alt_km"),
                a,
                format!("below the perigee goal {p}"),
            ));
        }
    }
    match b.duration_s {
        Some(d) => BURN_DURATION_S.check(ctx, &field("duration_s"), d)?,
        None => {
            if b.controlled_goal_km().is_none() {
                let which = controlled_apsis(b.burn_type).name();
                return Err(ApsisError::invalid(
                    ctx,
                    field(&format!("{which}_alt_km")),
                    "missing",
                    format!(
                        "a burn of type {} controls the {which} altitude: give {which}_alt_km or duration_s",
                        burn_type_code(b.burn_type)
                    ),
                ));
            }
        }
    }
    if let Some(e) = &b.not_before {
        crate::time::parse_epoch(e)
            .map_err(|err| ApsisError::invalid(ctx, field("not_before"), e, err.to_string()))?;
    }
    Ok(())
}

/// A burn from an operations plan: ignition epoch, duration, direction.
fn validate_fixed_epoch(ctx: &str, i: usize, b: &BurnSpec) -> Result<()> {
    let field = |f: &str| format!("campaign.burns[{i}].{f}");
    let Some(e) = &b.ignition_epoch else {
        if let Some(v) = b.direction_vnb {
            return Err(ApsisError::invalid(
                ctx,
                field("direction_vnb"),
                format!("{v:?}"),
                "only a burn at an ignition_epoch takes a direction; an apsis burn thrusts along its type's",
            ));
        }
        return Ok(());
    };
    crate::time::parse_epoch(e)
        .map_err(|err| ApsisError::invalid(ctx, field("ignition_epoch"), e, err.to_string()))?;
    if b.duration_s.is_none() {
        return Err(ApsisError::invalid(
            ctx,
            field("duration_s"),
            "missing",
            "a burn at an ignition_epoch needs its duration_s",
        ));
    }
    if b.not_before.is_some() {
        return Err(ApsisError::invalid(
            ctx,
            field("not_before"),
            b.not_before.as_deref().unwrap_or_default(),
            "a burn at an ignition_epoch already has its time; drop not_before",
        ));
    }
    if let Some(v) = b.direction_vnb {
        crate::propulsion::burn::ThrustDirection::new(
            crate::propulsion::burn::LocalFrame::Vnb,
            nalgebra::Vector3::from(v),
        )
        .map_err(|_| {
            ApsisError::invalid(
                ctx,
                field("direction_vnb"),
                format!("{v:?}"),
                "must be finite and non-zero",
            )
        })?;
    }
    Ok(())
}

impl BurnSpec {
    /// The thrust direction: `direction_vnb` when given, else the type's.
    pub fn thrust_direction(&self) -> Result<crate::propulsion::burn::ThrustDirection> {
        match self.direction_vnb {
            Some(v) => crate::propulsion::burn::ThrustDirection::new(
                crate::propulsion::burn::LocalFrame::Vnb,
                nalgebra::Vector3::from(v),
            ),
            None => Ok(self.burn_type.direction()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> std::result::Result<CampaignConfig, String> {
        let c: CampaignConfig = toml::from_str(text).map_err(|e| e.to_string())?;
        c.validate("test.toml").map_err(|e| e.to_string())?;
        Ok(c)
    }

    #[test]
    fn burn_types_place_and_control_opposite_apsides() {
        assert_eq!(burn_apsis(BurnType::PeriapsisRaise), Apsis::Apogee);
        assert_eq!(burn_apsis(BurnType::PeriapsisLower), Apsis::Apogee);
        assert_eq!(burn_apsis(BurnType::ApoapsisRaise), Apsis::Perigee);
        assert_eq!(burn_apsis(BurnType::ApoapsisLower), Apsis::Perigee);
    }

    #[test]
    fn schema_defaults_and_goals() {
        let c = parse(
            r#"
            [[burns]]
            type = "PR"
            duration_s = 10.0
            [[burns]]
            type = "AR"
            perigee_alt_km = 526.0
            apogee_alt_km = 563.0
            "#,
        )
        .unwrap();
        assert_eq!(c.checkout_interval_s, 86400.0);
        assert_eq!(
            c.band,
            BandConfig {
                min_alt_km: 450.0,
                max_alt_km: 575.0
            }
        );
        assert_eq!(c.burns[0].controlled_goal_km(), None);
        assert_eq!(c.burns[1].controlled_goal_km(), Some(563.0));
        assert_eq!(c.burns[1].uncontrolled_goal_km(), Some(526.0));
    }

    #[test]
    fn bad_campaigns_name_the_field() {
        let missing = parse("[[burns]]\ntype = \"PR\"\napogee_alt_km = 560.0\n").unwrap_err();
        assert!(
            missing.contains("campaign.burns[0].perigee_alt_km"),
            "{missing}"
        );
        let typo = parse("[[burns]]\ntype = \"PR\"\nduraton_s = 1.0\n").unwrap_err();
        assert!(typo.contains("duraton_s"), "{typo}");
        let band = parse("band = { min_alt_km = 500.0, max_alt_km = 400.0 }\n[[burns]]\ntype = \"PR\"\nduration_s = 1.0\n")
            .unwrap_err();
        assert!(band.contains("campaign.band.max_alt_km"), "{band}");
        let kind = parse("[[burns]]\ntype = \"XR\"\nduration_s = 1.0\n").unwrap_err();
        assert!(kind.contains("XR"), "{kind}");
        let neg = parse("[[burns]]\ntype = \"PR\"\nduration_s = -1.0\n").unwrap_err();
        assert!(neg.contains("campaign.burns[0].duration_s"), "{neg}");
        let no_d = parse("[[burns]]\ntype = \"AR\"\nignition_epoch = \"2022-08-07T05:11:09\"\n")
            .unwrap_err();
        assert!(no_d.contains("campaign.burns[0].duration_s"), "{no_d}");
        let bad_e =
            parse("[[burns]]\ntype = \"AR\"\nduration_s = 1.0\nignition_epoch = \"soon\"\n")
                .unwrap_err();
        assert!(
            bad_e.contains("campaign.burns[0].ignition_epoch"),
            "{bad_e}"
        );
        let zero = parse("[[burns]]\ntype = \"AR\"\nduration_s = 1.0\nignition_epoch = \"2022-08-07T05:11:09\"\ndirection_vnb = [0.0, 0.0, 0.0]\n").unwrap_err();
        assert!(zero.contains("campaign.burns[0].direction_vnb"), "{zero}");
        let stray =
            parse("[[burns]]\ntype = \"AR\"\nduration_s = 1.0\ndirection_vnb = [1.0, 0.0, 0.0]\n")
                .unwrap_err();
        assert!(stray.contains("campaign.burns[0].direction_vnb"), "{stray}");
    }
}
