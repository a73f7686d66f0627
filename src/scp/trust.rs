//! Trust-region update of SCvx (Mao, Szmuk & Acikmese 2018, Algorithm 1, steps 9-17).
//!
//! With `rho = (J_old - J_new) / (J_old - L_new)` the ratio of actual to predicted decrease of
//! the merit function and thresholds `rho_reject < rho_shrink < rho_grow`:
//!
//! | rho                         | step     | radius                 |
//! |-----------------------------|----------|------------------------|
//! | `rho < rho_reject`          | rejected | `r / shrink_factor`    |
//! | `rho_reject <= rho < rho_shrink` | accepted | `r / shrink_factor` |
//! | `rho_shrink <= rho < rho_grow`   | accepted | `r`                |
//! | `rho >= rho_grow`           | accepted | `r * growth_factor`    |
//!
//! The grown radius is capped at `trust_radius_max`. A failed evaluation or a failed
//! subproblem counts as a rejection.

use super::ScpSettings;
use serde::{Deserialize, Serialize};

/// What the trust-region rule did with a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TrustDecision {
    /// Step rejected, radius shrunk (poor ratio, failed evaluation or failed subproblem).
    RejectShrink,
    /// Step accepted, radius shrunk (model barely predicts the decrease).
    AcceptShrink,
    /// Step accepted, radius kept.
    Accept,
    /// Step accepted, radius grown (model predicts well).
    AcceptGrow,
}

impl TrustDecision {
    /// Applies the rule of the module table to `rho`. A NaN ratio is a rejection.
    pub fn from_rho(rho: f64, settings: &ScpSettings) -> Self {
        if rho.is_nan() || rho < settings.rho_reject {
            Self::RejectShrink
        } else if rho < settings.rho_shrink {
            Self::AcceptShrink
        } else if rho < settings.rho_grow {
            Self::Accept
        } else {
            Self::AcceptGrow
        }
    }

    /// Whether the candidate becomes the new iterate.
    pub fn accepted(self) -> bool {
        !matches!(self, Self::RejectShrink)
    }

    /// New trust radius from the current one `radius`.
    pub fn next_radius(self, radius: f64, settings: &ScpSettings) -> f64 {
        match self {
            Self::RejectShrink | Self::AcceptShrink => radius / settings.shrink_factor,
            Self::Accept => radius,
            Self::AcceptGrow => (radius * settings.growth_factor).min(settings.trust_radius_max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rule stated in the design notes (/work/shared/design/scp.md): reject and halve if
    /// rho < 0; accept and halve if rho < 0.1; accept if rho < 0.7; accept and double if
    /// rho >= 0.7 (bounded).
    #[test]
    fn rule_of_the_design_notes() {
        let s = ScpSettings::default();
        let cases = [
            (-1.0, TrustDecision::RejectShrink, 0.5),
            (-1e-12, TrustDecision::RejectShrink, 0.5),
            (f64::NAN, TrustDecision::RejectShrink, 0.5),
            (0.0, TrustDecision::AcceptShrink, 0.5),
            (0.099, TrustDecision::AcceptShrink, 0.5),
            (0.1, TrustDecision::Accept, 1.0),
            (0.699, TrustDecision::Accept, 1.0),
            (0.7, TrustDecision::AcceptGrow, 2.0),
            (1.3, TrustDecision::AcceptGrow, 2.0),
        ];
        for (rho, decision, radius) in cases {
            let d = TrustDecision::from_rho(rho, &s);
            assert_eq!(d, decision, "rho = {rho}");
            assert_eq!(d.next_radius(1.0, &s), radius, "rho = {rho}");
            assert_eq!(d.accepted(), decision != TrustDecision::RejectShrink);
        }
        // Growth is bounded by trust_radius_max (4 by default).
        assert_eq!(TrustDecision::AcceptGrow.next_radius(3.0, &s), 4.0);
    }
}
