//! The campaign as an [`ScpProblem`] for the SCvx engine ([`crate::scp`]): the variables of
//! a plan with fixed slots over the [`CampaignModel`] (module docs of [`super::problem`]:
//! the evaluation and the segment cache), with the loop's Jacobian ([`super::jacobian`]),
//! the gate on each candidate ([`super::verify`]) and the reserve's cone
//! ([`super::robust`]). It sits above all of them, so that none of them needs it.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use super::model::{fd_step_duration_min, CampaignModel, FD_STEP_OFFSET_ORBITS};
use super::plan::{Plan, DURATION_UNIT_S};
use super::problem::{BurnRecord, CampaignRun};
use crate::scp::{Evaluation, LinearConstraint, ScpProblem};
use crate::Result;

/// Entries kept in the segment cache before it is cleared.
const CACHE_CAPACITY: usize = 4096;

use crate::schema::optimizer::JacobianMethod;

/// Segment results by key: the fingerprint of the plan's slots and initial state, then
/// the bits of the variables up to the segment's burn. Problems over the same
/// [`CampaignModel`] propagation (any target, reserve or surrogate: those enter
/// [`CampaignModel::finish`] only) may share one ([`CampaignProblem::share_cache`]).
pub type SegmentCache = Mutex<HashMap<Vec<u64>, Arc<BurnRecord>>>;

/// The campaign as an [`ScpProblem`]: the variables of a [`Plan`] with fixed slots.
#[derive(Debug)]
pub struct CampaignProblem {
    /// The model.
    pub model: CampaignModel,
    /// The plan whose slots are fixed (its variables are the start point).
    pub plan: Plan,
    /// Largest trust radius of the engine: sets the offset scale so that one trust step
    /// is at most `max_offset_step_orbits`.
    pub trust_radius_max: f64,
    /// Largest offset step, orbits (default 1/8).
    pub max_offset_step_orbits: f64,
    /// Bound on the offsets, orbits (default 1/4).
    pub max_offset_orbits: f64,
    /// Finite-difference step of the durations, minutes ([`fd_step_duration_min`]).
    pub fd_step_duration_min: f64,
    /// How candidates are verified before the engine accepts them ([`super::verify`]);
    /// `None`: not verified.
    pub verification: Option<super::verify::VerifySettings>,
    /// How the loop's Jacobians are computed ([`super::jacobian`]).
    pub jacobian: JacobianMethod,
    cache: Arc<SegmentCache>,
    /// First word of every cache key ([`SegmentCache`]).
    fingerprint: u64,
    /// Segment propagations done (cache misses).
    pub segments_propagated: std::sync::atomic::AtomicUsize,
    /// Segment results reused.
    pub segments_reused: std::sync::atomic::AtomicUsize,
}

impl CampaignProblem {
    /// A problem over `plan`'s variables.
    pub fn new(
        model: CampaignModel,
        plan: Plan,
        trust_radius_max: f64,
        max_offset_step_orbits: f64,
    ) -> Self {
        // The problem's own thrust-to-mass; 0.2 s of burn if it cannot be computed (the
        // evaluation will then report why).
        let fd_step = fd_step_duration_min(&model).unwrap_or(0.2 / DURATION_UNIT_S);
        let fingerprint = {
            use std::hash::{Hash, Hasher};
            let mut h = std::collections::hash_map::DefaultHasher::new();
            format!("{:?}{:?}", plan.slots, model.initial).hash(&mut h);
            h.finish()
        };
        Self {
            model,
            plan,
            trust_radius_max,
            max_offset_step_orbits,
            max_offset_orbits: 0.25,
            fd_step_duration_min: fd_step,
            verification: None,
            jacobian: JacobianMethod::default(),
            cache: Arc::new(Mutex::new(HashMap::new())),
            fingerprint,
            segments_propagated: Default::default(),
            segments_reused: Default::default(),
        }
    }

    /// The segment cache, to share with a problem over the same propagation.
    pub fn segment_cache(&self) -> Arc<SegmentCache> {
        self.cache.clone()
    }

    /// Uses `cache` (another problem's, [`Self::segment_cache`]) from now on. Only for a
    /// problem whose model propagates alike (the same setup, any target or reserve: e.g.
    /// a later surrogate pass, or the re-optimization to the hand design's orbit); the
    /// keys tell plans of different slots or initial states apart.
    pub fn share_cache(&mut self, cache: Arc<SegmentCache>) {
        self.cache = cache;
    }

    /// Simulates `p`, reusing cached segments.
    pub fn run(&self, p: &[f64]) -> Result<CampaignRun> {
        use std::sync::atomic::Ordering::Relaxed;
        let plan = self.plan.with_vector(p);
        let key_bits: Vec<u64> = std::iter::once(self.fingerprint)
            .chain(p.iter().map(|v| v.to_bits()))
            .collect();
        let mut burns: Vec<BurnRecord> = Vec::with_capacity(plan.len());
        for k in 0..plan.len() {
            let key = &key_bits[..2 * k + 3];
            let hit = self.cache.lock().ok().and_then(|c| c.get(key).cloned());
            let record = match hit {
                Some(r) => {
                    self.segments_reused.fetch_add(1, Relaxed);
                    (*r).clone()
                }
                None => {
                    let from = burns
                        .last()
                        .and_then(|b| b.end_state)
                        .unwrap_or(self.model.initial);
                    let r = self.model.segment(&plan, k, &from)?;
                    self.segments_propagated.fetch_add(1, Relaxed);
                    if let Ok(mut c) = self.cache.lock() {
                        if c.len() >= CACHE_CAPACITY {
                            c.clear();
                        }
                        c.insert(key.to_vec(), Arc::new(r.clone()));
                    }
                    r
                }
            };
            burns.push(record);
        }
        self.model.finish(&plan, burns)
    }
}

impl ScpProblem for CampaignProblem {
    fn n_vars(&self) -> usize {
        2 * self.plan.len()
    }
    fn n_equalities(&self) -> usize {
        if self.model.target.is_circular() {
            3
        } else {
            2
        }
    }
    fn n_inequalities(&self) -> usize {
        2 * self.plan.len() + 1
    }
    fn evaluate(&self, p: &[f64]) -> Result<Evaluation> {
        let run = self.run(p)?;
        Ok(self.model.evaluation(&run))
    }
    fn jacobian(&self, p: &[f64], _value: &Evaluation) -> Option<Result<crate::scp::Jacobian>> {
        match self.jacobian {
            JacobianMethod::FiniteDifferences => None,
            JacobianMethod::Variational => Some(self.run(p).and_then(|run| {
                super::jacobian::variational_jacobian(&self.model, &self.plan.with_vector(p), &run)
            })),
        }
    }
    fn verify(&self, p: &[f64], _value: &Evaluation) -> Option<Result<crate::scp::Verdict>> {
        let settings = self.verification.as_ref()?;
        let plan = self.plan.with_vector(p);
        Some(
            super::verify::verify_iterate(&self.model, settings, &plan, || self.run(p))
                .map(|v| v.verdict()),
        )
    }
    fn scales(&self) -> Vec<f64> {
        let offset_scale = self.max_offset_step_orbits / self.trust_radius_max;
        (0..self.plan.len())
            .flat_map(|_| [offset_scale, 1.0])
            .collect()
    }
    fn fd_steps(&self) -> Vec<f64> {
        (0..self.plan.len())
            .flat_map(|_| [FD_STEP_OFFSET_ORBITS, self.fd_step_duration_min])
            .collect()
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let lower = self
            .plan
            .slots
            .iter()
            .flat_map(|s| [-self.max_offset_orbits, s.min_duration_s / DURATION_UNIT_S])
            .collect();
        let upper = self
            .plan
            .slots
            .iter()
            .flat_map(|s| [self.max_offset_orbits, s.max_duration_s / DURATION_UNIT_S])
            .collect();
        (lower, upper)
    }
    fn linear_constraints(&self) -> Vec<LinearConstraint> {
        self.model.linear_constraints(&self.plan.slots)
    }
    fn variable_names(&self) -> Vec<String> {
        self.plan
            .slots
            .iter()
            .flat_map(|s| {
                [
                    format!(
                        "{} offset from the {} (orbits)",
                        s.name,
                        crate::schema::campaign::burn_apsis(s.burn_type).name()
                    ),
                    format!("{} duration (min)", s.name),
                ]
            })
            .collect()
    }
    fn equality_names(&self) -> Vec<String> {
        self.model.constraint_names(&self.plan.slots).0
    }
    fn inequality_names(&self) -> Vec<String> {
        self.model.constraint_names(&self.plan.slots).1
    }
    fn cone_dimensions(&self) -> Vec<(usize, usize)> {
        match &self.model.reserve.chance {
            Some(c) => vec![(2 * self.plan.len(), c.n_sources(self.plan.len()))],
            None => Vec::new(),
        }
    }
    /// The reserve row's cone: `g = (reserve - mean + z ||c||) / F`, so the vector is
    /// `z c / F` and its Jacobian `z (dc/dp) / F` ([`super::robust`]).
    fn cone_terms(
        &self,
        p: &[f64],
        _value: &Evaluation,
    ) -> Option<Result<Vec<crate::scp::ConeTerm>>> {
        let chance = self.model.reserve.chance.as_ref()?;
        let f = chance.z / self.model.scaling.fuel_unit_kg;
        Some((|| {
            let run = self.run(p)?;
            let lc = chance.of_run(&run, &self.model.reserve)?;
            let jac = chance.jacobian(&run, &self.model.reserve)?;
            Ok(vec![crate::scp::ConeTerm {
                inequality: 2 * self.plan.len(),
                vector: lc.contributions_kg.iter().map(|c| f * c).collect(),
                jacobian: jac * f,
            }])
        })())
    }
}
