//! What the optimizer is doing, for whoever runs it (issue 13): the command line turns
//! these events into a progress bar and, under `--verbose`, one line per iteration.
//! The optimizer only calls [`Observer::emit`]; it never prints.

use std::sync::Arc;

use crate::scp::IterationRecord;

/// The `--verbose` line of an SCvx iteration of surrogate-calibration pass `pass`
/// (0-based), whose objective is in units of `fuel_unit_kg`.
pub fn iteration_line(pass: usize, r: &IterationRecord, fuel_unit_kg: f64) -> String {
    format!(
        "pass {} iteration {:>3}: fuel {:.4} kg, worst violation {:.2e}, trust radius {:.3e}, step {}",
        pass + 1,
        r.iteration,
        r.objective * fuel_unit_kg,
        r.max_violation,
        r.trust_radius,
        if r.accepted { "accepted" } else { "rejected" }
    )
}

/// What the optimizer reports.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A multi-start of `count` starts begins.
    Starts { count: usize },
    /// Start `index` (0-based) begins, every burn moved by `offset_orbits`.
    Start { index: usize, offset_orbits: f64 },
    /// A trade study over (at least) `count` target altitudes begins.
    TradePoints { count: usize },
    /// Trade point `index` (0-based) begins.
    TradePoint { index: usize, target_alt_km: f64 },
    /// An iteration of surrogate-calibration pass `pass` (0-based) finished; its
    /// objective is fuel in units of [`FUEL_UNIT_KG`].
    Iteration {
        pass: usize,
        record: IterationRecord,
        /// The fuel unit of the record's objective, kg.
        fuel_unit_kg: f64,
    },
    /// A named phase begins (verification, products).
    Phase(String),
}

/// The receiver of [`Event`]s; the default ignores them.
#[derive(Clone, Default)]
pub struct Observer(Option<Arc<dyn Fn(&Event) + Send + Sync>>);

impl Observer {
    /// An observer calling `f` on every event.
    pub fn new(f: impl Fn(&Event) + Send + Sync + 'static) -> Self {
        Self(Some(Arc::new(f)))
    }

    /// Report an event.
    pub fn emit(&self, event: &Event) {
        if let Some(f) = &self.0 {
            f(event);
        }
    }
}

impl std::fmt::Debug for Observer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "Observer(..)"
        } else {
            "Observer(none)"
        })
    }
}
