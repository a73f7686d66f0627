//! DOP853: the adaptive Dormand-Prince Runge-Kutta method of order 8 with error
//! estimators of orders 5 and 3 and a dense output of order 7.
//!
//! Reference: E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary Differential
//! Equations I: Nonstiff Problems*, 2nd ed., Springer 1993: section II.4 (step-size
//! control, eq. 4.13 for the new step), II.5 (the 8(5,3) pair, p. 181 and the error
//! norm of p. 255), II.6 (dense output of order 7, p. 194) and the authors' Fortran
//! code `dop853.f` (subroutines `DP86CO`, `HINIT`, `CONTD8`).
//!
//! The problem is `dx/dt = f(t, x)` with `t` in seconds since an arbitrary origin
//! chosen by the caller (the propagator counts from its start epoch) and
//! `x` in [`SVector<f64, N>`]. The right-hand side may fail: its error aborts the
//! step and is returned unchanged.
//!
//! # Use
//! - [`Dop853::integrate_to`] lands exactly on a final time.
//! - [`Dop853::step`] takes one accepted step (never past a limit), so the caller can
//!   stop at events or at a discontinuity (a burn start), then call
//!   [`Dop853::restart`] with the new right-hand side.
//! - [`Dop853::steps`] is the same as an iterator.
//! - [`Dop853::dense_output`] gives the order-7 interpolant of the last step.
//! - [`Dop853::integrate_with_events`] locates sign changes of event functions
//!   (see [`super::events`]).
//!
//! A step costs 12 evaluations of `f` (the 13th of the tableau, `f(t+h, x_new)`,
//! is reused as the first stage of the next step); a rejected step 11; the dense
//! output 3 more, computed only when asked for.

use nalgebra::SVector;

use super::events::{locate_root, Event, EventOccurrence, EventSolution, StopReason};
use super::options::IntegratorOptions;
use super::tableau::{A, B, BHH, C, D, E5, STAGES_DENSE};
use crate::{ApsisError, Result};

/// Counters of the work done since the integrator was created.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct IntegratorStats {
    /// Evaluations of the right-hand side (force-model calls).
    pub rhs_evaluations: u64,
    /// Accepted steps.
    pub accepted_steps: u64,
    /// Rejected step attempts.
    pub rejected_steps: u64,
}

impl IntegratorStats {
    /// Add the work counted in `other` (another integrator of the same propagation).
    pub fn add(&mut self, other: &IntegratorStats) {
        self.rhs_evaluations += other.rhs_evaluations;
        self.accepted_steps += other.accepted_steps;
        self.rejected_steps += other.rejected_steps;
    }
}

/// What one accepted step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Time at the start of the step, s.
    pub t_start_s: f64,
    /// Time at the end of the step, s.
    pub t_end_s: f64,
    /// Whether the step was shortened to land exactly on the requested limit.
    pub reached_limit: bool,
}

/// The order-7 interpolant of one step, valid on `[t_start_s, t_start_s + h_s]`
/// (Hairer's `CONTD8`):
///
/// ```text
/// s = (t - t0)/h, s1 = 1 - s
/// x(t) = r0 + s (r1 + s1 (r2 + s (r3 + s1 (r4 + s (r5 + s1 (r6 + s r7))))))
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DenseOutput<const N: usize> {
    t_start_s: f64,
    h_s: f64,
    r: [SVector<f64, N>; 8],
}

impl<const N: usize> DenseOutput<N> {
    /// Start of the step, s.
    pub fn t_start_s(&self) -> f64 {
        self.t_start_s
    }

    /// End of the step, s.
    pub fn t_end_s(&self) -> f64 {
        self.t_start_s + self.h_s
    }

    /// Whether `t_s` lies in the step (either end included).
    pub fn contains(&self, t_s: f64) -> bool {
        let s = (t_s - self.t_start_s) / self.h_s;
        (0.0..=1.0).contains(&s)
    }

    /// State at `t_s`. Outside the step this extrapolates the polynomial (and
    /// loses accuracy quickly); use [`Self::contains`] to check.
    pub fn eval(&self, t_s: f64) -> SVector<f64, N> {
        let s = (t_s - self.t_start_s) / self.h_s;
        let s1 = 1.0 - s;
        let r = &self.r;
        let conpar = r[4] + (r[5] + (r[6] + r[7] * s) * s1) * s;
        r[0] + (r[1] + (r[2] + (r[3] + conpar * s1) * s) * s1) * s
    }
}

/// The DOP853 stepper. It does not own the right-hand side: every call that
/// evaluates it takes `rhs`, so the caller may switch models between steps (after a
/// [`Self::restart`], which re-evaluates the derivative at the switching time).
#[derive(Debug, Clone)]
pub struct Dop853<const N: usize> {
    opts: IntegratorOptions<N>,
    /// Current time and state, and the derivative there.
    t_s: f64,
    x: SVector<f64, N>,
    f: SVector<f64, N>,
    /// Signed next step; 0 when it must be estimated (start or restart).
    h_next_s: f64,
    fac_old: f64,
    last_rejected: bool,
    /// Last accepted step: its start, its length, the state at its start and the
    /// stage derivatives (k[0] = f at the start, k[12] = f at the end).
    t_prev_s: f64,
    h_prev_s: f64,
    x_prev: SVector<f64, N>,
    k: [SVector<f64, N>; STAGES_DENSE],
    has_step: bool,
    dense: Option<DenseOutput<N>>,
    stats: IntegratorStats,
}

/// Hairer's `HINIT` uses the order of the method in its step estimate.
const ORDER: f64 = 8.0;
/// Step-size exponent of the 8th-order controller (`EXPO1 = 1/8 - 0.2 BETA`).
const EXPO_BASE: f64 = 1.0 / 8.0;

impl<const N: usize> Dop853<N> {
    /// Start at `(t0_s, x0)`: validates the options and evaluates `f(t0, x0)`.
    pub fn new<F>(
        rhs: &mut F,
        t0_s: f64,
        x0: SVector<f64, N>,
        opts: IntegratorOptions<N>,
    ) -> Result<Self>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>>,
    {
        opts.validate()?;
        let mut me = Self {
            opts,
            t_s: t0_s,
            x: x0,
            f: SVector::zeros(),
            h_next_s: 0.0,
            fac_old: 1e-4,
            last_rejected: false,
            t_prev_s: t0_s,
            h_prev_s: 0.0,
            x_prev: x0,
            k: [SVector::zeros(); STAGES_DENSE],
            has_step: false,
            dense: None,
            stats: IntegratorStats::default(),
        };
        me.restart(rhs, t0_s, x0)?;
        Ok(me)
    }

    /// Restart at `(t_s, x)`, forgetting the step history: use it after a
    /// discontinuity of the right-hand side or of the state (burn start, impulse).
    pub fn restart<F>(&mut self, rhs: &mut F, t_s: f64, x: SVector<f64, N>) -> Result<()>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>>,
    {
        if !t_s.is_finite() {
            return Err(ApsisError::invalid(
                "integrator",
                "t_s",
                t_s,
                "must be finite",
            ));
        }
        check_finite(t_s, &x, "initial state")?;
        self.t_s = t_s;
        self.x = x;
        self.f = self.eval(rhs, t_s, &x)?;
        self.h_next_s = 0.0;
        self.fac_old = 1e-4;
        self.last_rejected = false;
        self.has_step = false;
        self.dense = None;
        Ok(())
    }

    /// Current time, s.
    pub fn t_s(&self) -> f64 {
        self.t_s
    }

    /// Current state.
    pub fn state(&self) -> &SVector<f64, N> {
        &self.x
    }

    /// Derivative at the current time.
    pub fn derivative(&self) -> &SVector<f64, N> {
        &self.f
    }

    /// Options in use.
    pub fn options(&self) -> &IntegratorOptions<N> {
        &self.opts
    }

    /// Work counters.
    pub fn stats(&self) -> IntegratorStats {
        self.stats
    }

    /// The step size the controller proposes next (signed), s; 0 before the first step.
    pub fn next_step_s(&self) -> f64 {
        self.h_next_s
    }

    /// Integrate to exactly `t_end_s` (forward or backward) and return the state there.
    pub fn integrate_to<F>(&mut self, rhs: &mut F, t_end_s: f64) -> Result<SVector<f64, N>>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>>,
    {
        let mut attempts = 0usize;
        while self.t_s != t_end_s {
            self.step(rhs, t_end_s)?;
            attempts += 1;
            if attempts > self.opts.max_steps {
                return Err(self.failure("too many steps"));
            }
        }
        Ok(self.x)
    }

    /// Iterate over accepted steps until `t_end_s` is reached.
    pub fn steps<'a, F>(&'a mut self, rhs: &'a mut F, t_end_s: f64) -> Steps<'a, N, F>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>>,
    {
        Steps {
            integrator: self,
            rhs,
            t_end_s,
            done: false,
        }
    }

    /// Take one accepted step towards `t_limit_s`, never past it. A step that would
    /// end within 1 % of its length of the limit is stretched or shortened to land
    /// exactly on it (Hairer's rule), and then [`Self::t_s`] equals `t_limit_s` exactly.
    pub fn step<F>(&mut self, rhs: &mut F, t_limit_s: f64) -> Result<StepReport>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>>,
    {
        let remaining = t_limit_s - self.t_s;
        if !remaining.is_finite() || remaining == 0.0 {
            return Err(ApsisError::invalid(
                "integrator step",
                "t_limit_s",
                t_limit_s,
                "must be finite and differ from the current time",
            ));
        }
        let dir = remaining.signum();
        if self.h_next_s == 0.0 || self.h_next_s.signum() != dir {
            self.h_next_s = match self.opts.initial_step_s {
                Some(h) => dir * h.min(self.opts.max_step_s),
                None => self.initial_step(rhs, dir)?,
            };
        }
        let mut h = dir * self.h_next_s.abs().min(self.opts.max_step_s);
        let mut attempts = 0usize;
        loop {
            attempts += 1;
            if attempts > self.opts.max_steps {
                return Err(self.failure("too many rejected step attempts"));
            }
            let last = (self.t_s + 1.01 * h - t_limit_s) * dir >= 0.0;
            if last {
                h = t_limit_s - self.t_s;
            } else if h.abs() < self.opts.min_step_s {
                return Err(self.failure(&format!(
                    "step {:e} s below min_step_s {:e} s",
                    h.abs(),
                    self.opts.min_step_s
                )));
            }
            let (x_new, err) = self.attempt(rhs, h)?;
            let expo = EXPO_BASE - 0.2 * self.opts.beta;
            let fac11 = err.powf(expo);
            if err <= 1.0 {
                // Accepted: step-size proposal of eq. (4.13) with PI stabilisation.
                let fac = fac11 / self.fac_old.powf(self.opts.beta);
                let fac = (fac / self.opts.safety)
                    .clamp(1.0 / self.opts.max_factor, 1.0 / self.opts.min_factor);
                let mut h_new = h / fac;
                self.fac_old = err.max(1e-4);
                let t_new = if last { t_limit_s } else { self.t_s + h };
                let f_new = self.eval(rhs, t_new, &x_new)?;
                check_finite(t_new, &f_new, "derivative")?;
                if self.last_rejected {
                    h_new = dir * h_new.abs().min(h.abs());
                } else if last {
                    // Do not let one short step that landed on a limit shrink the next one.
                    h_new = dir * h_new.abs().max(self.h_next_s.abs());
                }
                self.last_rejected = false;
                self.stats.accepted_steps += 1;
                self.k[12] = f_new;
                self.t_prev_s = self.t_s;
                self.h_prev_s = t_new - self.t_s;
                self.x_prev = self.x;
                self.t_s = t_new;
                self.x = x_new;
                self.f = f_new;
                self.h_next_s = dir * h_new.abs().min(self.opts.max_step_s);
                self.has_step = true;
                self.dense = None;
                return Ok(StepReport {
                    t_start_s: self.t_prev_s,
                    t_end_s: t_new,
                    reached_limit: last,
                });
            }
            // Rejected: shrink, at most by 1/min_factor.
            self.stats.rejected_steps += 1;
            self.last_rejected = true;
            let shrink = if fac11.is_finite() {
                (fac11 / self.opts.safety).min(1.0 / self.opts.min_factor)
            } else {
                1.0 / self.opts.min_factor
            };
            h /= shrink;
        }
    }

    /// The order-7 interpolant of the last accepted step (3 extra evaluations of
    /// `rhs` the first time it is asked for after each step).
    pub fn dense_output<F>(&mut self, rhs: &mut F) -> Result<&DenseOutput<N>>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>>,
    {
        if !self.has_step {
            return Err(ApsisError::Numerical(
                "dense output requested before any accepted step".into(),
            ));
        }
        if self.dense.is_none() {
            let h = self.h_prev_s;
            // The three extra stages of Hairer p. 194 (tableau rows 13..=15).
            for (i, &c) in C.iter().enumerate().skip(13) {
                let y = self.stage_state(&self.x_prev, i, h);
                self.k[i] = self.eval(rhs, self.t_prev_s + c * h, &y)?;
            }
            let ydiff = self.x - self.x_prev;
            let bspl = self.k[0] * h - ydiff;
            let mut r = [SVector::zeros(); 8];
            r[0] = self.x_prev;
            r[1] = ydiff;
            r[2] = bspl;
            r[3] = ydiff - self.k[12] * h - bspl;
            for (m, row) in D.iter().enumerate() {
                let mut acc = SVector::<f64, N>::zeros();
                for &(j, d) in row {
                    acc.axpy(d, &self.k[j], 1.0);
                }
                r[4 + m] = acc * h;
            }
            self.dense = Some(DenseOutput {
                t_start_s: self.t_prev_s,
                h_s: h,
                r,
            });
        }
        // Just filled when it was empty.
        self.dense
            .as_ref()
            .ok_or_else(|| ApsisError::Numerical("dense output unavailable".into()))
    }

    /// Integrate to `t_end_s`, locating the sign changes of `events` on the dense
    /// output. Stops at the first terminal event (the state there comes from a
    /// full-accuracy step landing exactly on the event time, not from the
    /// interpolant) or at `t_end_s`.
    ///
    /// Roots closer than twice an event's tolerance to the time at which this call
    /// starts are ignored, so that a call resumed at a terminal event does not find
    /// the same event again. A sign change is seen only when `g` differs in sign at
    /// the two ends of a step: two roots inside one step (at most `max_step_s`) are
    /// missed, which for apsides and altitude crossings of a LEO orbit (period about
    /// 95 min, max step 300 s) cannot happen.
    pub fn integrate_with_events<F>(
        &mut self,
        rhs: &mut F,
        t_end_s: f64,
        events: &mut [Event<'_, N>],
    ) -> Result<EventSolution<N>>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>>,
    {
        let t_start_s = self.t_s;
        let mut occurrences = Vec::new();
        let mut g_prev: Vec<f64> = Vec::with_capacity(events.len());
        for ev in events.iter_mut() {
            g_prev.push(ev.value(self.t_s, &self.x)?);
        }
        while self.t_s != t_end_s {
            let report = self.step(rhs, t_end_s)?;
            // Earliest terminal root in this step, and every root found.
            let mut found: Vec<(f64, usize, bool)> = Vec::new();
            for (i, ev) in events.iter_mut().enumerate() {
                let g_new = ev.value(report.t_end_s, &self.x)?;
                let forward = report.t_end_s > report.t_start_s;
                if let Some(rising) = ev.direction.crosses(g_prev[i], g_new, forward) {
                    let dense = *self.dense_output(rhs)?;
                    let tolerance_s = ev.tolerance_s;
                    let t_root = locate_root(
                        |t| ev.value(t, &dense.eval(t)),
                        report.t_start_s,
                        g_prev[i],
                        report.t_end_s,
                        g_new,
                        tolerance_s,
                    )?;
                    if (t_root - t_start_s).abs() > 2.0 * tolerance_s {
                        found.push((t_root, i, rising));
                    }
                }
                g_prev[i] = g_new;
            }
            if found.is_empty() {
                continue;
            }
            found.sort_by(|a, b| ((a.0 - t_start_s).abs()).total_cmp(&(b.0 - t_start_s).abs()));
            let terminal = found.iter().position(|&(_, i, _)| events[i].terminal);
            let keep = terminal.map_or(found.len(), |p| p + 1);
            let dense = *self.dense_output(rhs)?;
            for &(t, i, rising) in &found[..keep] {
                occurrences.push(EventOccurrence {
                    event_index: i,
                    label: events[i].label.clone(),
                    t_s: t,
                    state: dense.eval(t),
                    rising,
                });
            }
            if let Some(p) = terminal {
                let (t_event, i, _) = found[p];
                self.rewind_to(rhs, t_event)?;
                if let Some(last) = occurrences.last_mut() {
                    last.state = self.x;
                }
                return Ok(EventSolution {
                    t_s: self.t_s,
                    state: self.x,
                    events: occurrences,
                    stop: StopReason::Terminal { event_index: i },
                });
            }
        }
        Ok(EventSolution {
            t_s: self.t_s,
            state: self.x,
            events: occurrences,
            stop: StopReason::ReachedEnd,
        })
    }

    /// Forget the last accepted step: back to its start, state and derivative, with
    /// that step's length as the next proposal. The propagator uses it when a
    /// force-model switch (a shadow boundary) lies inside the step, to redo the step
    /// so that it ends exactly on the switch. The work already done stays counted.
    pub fn undo_step(&mut self) -> Result<()> {
        if !self.has_step {
            return Err(ApsisError::Numerical(
                "undo_step called without an accepted step to undo".into(),
            ));
        }
        self.t_s = self.t_prev_s;
        self.x = self.x_prev;
        self.f = self.k[0];
        self.h_next_s = self.h_prev_s;
        self.last_rejected = false;
        self.has_step = false;
        self.dense = None;
        Ok(())
    }

    /// Re-evaluate the derivative at the current state as the right-hand side gives it at
    /// `t_eval_s`, keeping the step-size history. The propagator calls it on a jump of the
    /// right-hand side located at the current time (to within `t_eval_s - t`), so the next
    /// step starts from the far side of the jump. Invalidates nothing of the last step.
    pub fn reevaluate_derivative<F>(&mut self, rhs: &mut F, t_eval_s: f64) -> Result<()>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>>,
    {
        let x = self.x;
        let f = self.eval(rhs, t_eval_s, &x)?;
        check_finite(t_eval_s, &f, "derivative")?;
        self.f = f;
        Ok(())
    }

    /// Go back to the start of the last step and integrate exactly to `t_s`
    /// (inside that step), so the state at an event has the integrator's accuracy.
    fn rewind_to<F>(&mut self, rhs: &mut F, t_s: f64) -> Result<()>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>>,
    {
        self.t_s = self.t_prev_s;
        self.x = self.x_prev;
        self.f = self.k[0];
        self.h_next_s = self.h_prev_s;
        self.last_rejected = false;
        if self.t_s != t_s {
            self.integrate_to(rhs, t_s)?;
        }
        Ok(())
    }

    /// One step attempt of length `h` from the current state: the 8th-order
    /// solution and Hairer's error norm (p. 255), which blends the 5th- and
    /// 3rd-order estimates as `err5^2 / sqrt(err5^2 + 0.01 err3^2)`.
    fn attempt<F>(&mut self, rhs: &mut F, h: f64) -> Result<(SVector<f64, N>, f64)>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>>,
    {
        self.k[0] = self.f;
        for (i, &c) in C.iter().enumerate().take(12).skip(1) {
            let y = self.stage_state(&self.x, i, h);
            self.k[i] = self.eval(rhs, self.t_s + c * h, &y)?;
        }
        let mut incr = SVector::<f64, N>::zeros();
        for &(j, b) in B {
            incr.axpy(b, &self.k[j], 1.0);
        }
        let x_new = self.x + incr * h;
        let mut err3 = incr;
        for &(j, b) in &BHH {
            err3.axpy(-b, &self.k[j], 1.0);
        }
        let mut err5 = SVector::<f64, N>::zeros();
        for &(j, e) in &E5 {
            err5.axpy(e, &self.k[j], 1.0);
        }
        let (mut sum5, mut sum3) = (0.0, 0.0);
        for i in 0..N {
            let sk = self.opts.atol[i] + self.opts.rtol * self.x[i].abs().max(x_new[i].abs());
            sum5 += (err5[i] / sk).powi(2);
            sum3 += (err3[i] / sk).powi(2);
        }
        let mut deno = sum5 + 0.01 * sum3;
        if deno <= 0.0 {
            deno = 1.0;
        }
        let err = h.abs() * sum5 * (1.0 / (N as f64 * deno)).sqrt();
        // A non-finite error (state blew up) is treated as a rejection.
        let err = if err.is_finite() { err } else { f64::INFINITY };
        Ok((x_new, err))
    }

    /// `x0 + h * sum_j A[i][j] k_j`.
    fn stage_state(&self, x0: &SVector<f64, N>, i: usize, h: f64) -> SVector<f64, N> {
        let mut y = *x0;
        for &(j, a) in A[i] {
            y.axpy(h * a, &self.k[j], 1.0);
        }
        y
    }

    /// Hairer's `HINIT`: a first step from the sizes of `x`, `f` and an estimate of
    /// the second derivative, `h = (0.01 / max(|f'|, |f|))^(1/8)`.
    fn initial_step<F>(&mut self, rhs: &mut F, dir: f64) -> Result<f64>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>>,
    {
        let (mut dnf, mut dny) = (0.0, 0.0);
        for i in 0..N {
            let sk = self.opts.atol[i] + self.opts.rtol * self.x[i].abs();
            dnf += (self.f[i] / sk).powi(2);
            dny += (self.x[i] / sk).powi(2);
        }
        let hmax = self.opts.max_step_s;
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(hmax);
        let x1 = self.x + self.f * (dir * h);
        let f1 = self.eval(rhs, self.t_s + dir * h, &x1)?;
        let mut der2 = 0.0;
        for i in 0..N {
            let sk = self.opts.atol[i] + self.opts.rtol * self.x[i].abs();
            der2 += ((f1[i] - self.f[i]) / sk).powi(2);
        }
        let der2 = der2.sqrt() / h;
        let der12 = der2.abs().max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(1.0 / ORDER)
        };
        let h = (100.0 * h).min(h1).min(hmax).max(self.opts.min_step_s);
        Ok(dir * h)
    }

    fn eval<F>(&mut self, rhs: &mut F, t_s: f64, x: &SVector<f64, N>) -> Result<SVector<f64, N>>
    where
        F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>>,
    {
        self.stats.rhs_evaluations += 1;
        rhs(t_s, x)
    }

    fn failure(&self, reason: &str) -> ApsisError {
        ApsisError::Integration {
            t_s: self.t_s,
            reason: reason.to_string(),
        }
    }
}

fn check_finite<const N: usize>(t_s: f64, x: &SVector<f64, N>, what: &str) -> Result<()> {
    if x.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ApsisError::Integration {
            t_s,
            reason: format!("non-finite {what}: {:?}", x.as_slice()),
        })
    }
}

/// Iterator over accepted steps, from [`Dop853::steps`]. Ends after the step that
/// reaches the final time, or after the first error.
pub struct Steps<'a, const N: usize, F> {
    integrator: &'a mut Dop853<N>,
    rhs: &'a mut F,
    t_end_s: f64,
    done: bool,
}

impl<const N: usize, F> Steps<'_, N, F> {
    /// The integrator, e.g. to read its state or dense output between steps.
    pub fn integrator(&mut self) -> &mut Dop853<N> {
        self.integrator
    }
}

impl<const N: usize, F> Iterator for Steps<'_, N, F>
where
    F: FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>>,
{
    type Item = Result<StepReport>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done || self.integrator.t_s == self.t_end_s {
            return None;
        }
        let r = self.integrator.step(self.rhs, self.t_end_s);
        self.done = r.is_err();
        Some(r)
    }
}
