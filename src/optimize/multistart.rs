//! Several starts of the same problem ([`optimize_multistart`]): the seed moved by whole
//! fractions of an orbit, the best run kept (converged and least fuel first).

use serde::{Deserialize, Serialize};

use super::plan::Plan;
use super::status::status_name;
use super::*;
use crate::scp::ScpStatus;
use crate::{ApsisError, Result};

/// One start of a multi-start run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartSummary {
    /// Offset added to every burn of the seed, orbits.
    pub offset_orbits: f64,
    /// How it ended.
    pub status: String,
    /// Fuel, kg.
    pub fuel_kg: f64,
    /// Largest violation at its end.
    pub max_violation: f64,
    /// Iterations.
    pub iterations: usize,
    /// Whether it is the one kept.
    pub kept: bool,
}

/// The order of starts, least first: converged before not, then least fuel (converged)
/// or least violation (not converged). Ties keep the earlier start.
pub(super) fn rank(converged: bool, fuel_kg: f64, max_violation: f64) -> (bool, f64) {
    (!converged, if converged { fuel_kg } else { max_violation })
}

/// Runs [`optimize`] from the seed moved by each of `config.multi_start_offsets_orbits`
/// and keeps the converged run of least fuel (else the least violated one).
pub fn optimize_multistart(setup: &Setup, seed: &Plan) -> Result<(Optimized, Vec<StartSummary>)> {
    let mut best: Option<(usize, Optimized)> = None;
    let mut starts = Vec::new();
    let key = |o: &Optimized| {
        rank(
            matches!(o.status, ScpStatus::Converged),
            o.run.total_fuel_kg,
            o.outcome.max_violation,
        )
    };
    let offsets = &setup.config.multi_start_offsets_orbits;
    setup.observer.emit(&progress::Event::Starts {
        count: offsets.len(),
    });
    for (i, &shift) in offsets.iter().enumerate() {
        setup.observer.emit(&progress::Event::Start {
            index: i,
            offset_orbits: shift,
        });
        let start = seed::perturbed(seed, shift, 1.0);
        let o = optimize(setup, &start)?;
        starts.push(StartSummary {
            offset_orbits: shift,
            status: status_name(&o.status).into(),
            fuel_kg: o.run.total_fuel_kg,
            max_violation: o.outcome.max_violation,
            iterations: o.outcome.iterations.len(),
            kept: false,
        });
        let better = best.as_ref().is_none_or(|(_, b)| key(&o) < key(b));
        if better {
            best = Some((i, o));
        }
    }
    let (i, mut o) = best.ok_or_else(|| {
        ApsisError::invalid("optimizer", "multi_start_offsets_orbits", "[]", "no start")
    })?;
    starts[i].kept = true;
    if starts.len() < 2 {
        return Ok((o, starts));
    }
    o.statement = format!(
        "{} (best of {} starts: {})",
        o.statement,
        starts.len(),
        starts
            .iter()
            .map(|s| format!(
                "{:+.3} orbit -> {} {:.4} kg",
                s.offset_orbits, s.status, s.fuel_kg
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok((o, starts))
}

#[cfg(test)]
mod tests {
    use super::rank;

    #[test]
    fn a_converged_start_beats_any_unconverged_one() {
        // Even with more fuel and whatever the other's violation.
        assert!(rank(true, 60.0, 0.0) < rank(false, 40.0, 1e-9));
        assert!(rank(true, 51.40, 0.0) < rank(true, 51.45, 0.0));
        assert!(rank(false, 99.0, 1e-3) < rank(false, 10.0, 1e-2));
        // A tie is not "better": the earlier start is kept.
        assert!(rank(true, 51.4, 0.0) >= rank(true, 51.4, 0.0));
    }
}
