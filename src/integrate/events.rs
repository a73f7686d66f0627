//! Events: scalar functions `g(t, x)` whose sign changes the integrator locates.
//!
//! After each accepted step the integrator compares the sign of `g` at the two ends
//! of the step; on a change it finds the root of `g(t, x_dense(t))` on the step's
//! order-7 dense output with Brent's method (R. P. Brent, *Algorithms for
//! Minimization without Derivatives*, Prentice-Hall 1973, ch. 4, the `zeroin`
//! algorithm), to [`DEFAULT_EVENT_TOLERANCE_S`] unless told otherwise. The root
//! search costs no force evaluations.
//!
//! # Standard events (state layout `x = (r_km, v_kms, ...)`, EME2000)
//! - Apsides: `g = r . v` (km^2/s), which is `r dr/dt`. The radius decreases before
//!   periapsis and increases after it, so **periapsis is a rising zero of r . v** and
//!   **apoapsis a falling zero** ([`Event::periapsis`], [`Event::apoapsis`],
//!   [`Event::apsis`] for both).
//! - Altitude crossing: `g = |r| - R_EARTH_KM - h` (spherical altitude above the
//!   equatorial radius); rising when climbing through `h` ([`Event::altitude_km`]).
//! - An epoch: `g = t - t_target`, rising ([`Event::epoch`]). To stop at an epoch,
//!   [`super::dop853::Dop853::integrate_to`] is simpler and exact; the event exists
//!   so an epoch can be one stop condition among several.

use nalgebra::SVector;

use crate::constants::R_EARTH_KM;
use crate::{ApsisError, Result};

/// Default accuracy of the located event time, s.
pub const DEFAULT_EVENT_TOLERANCE_S: f64 = 1e-6;

/// Which sign changes of `g` count, with `t` increasing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Crossing {
    /// `g` goes from negative to non-negative as time increases.
    Rising,
    /// `g` goes from positive to non-positive as time increases.
    Falling,
    /// Either.
    Either,
}

impl Crossing {
    /// Given `g` at the start and end of a step (in integration order) and the
    /// direction of integration, whether this crossing counts, and if so whether `g`
    /// rises with time. A start value of exactly zero is never a crossing (the root
    /// was at the previous step end, or at the start of the integration).
    pub fn crosses(self, g_start: f64, g_end: f64, forward: bool) -> Option<bool> {
        if g_start == 0.0 {
            return None;
        }
        let changed = g_end == 0.0 || (g_start < 0.0) != (g_end < 0.0);
        if !changed {
            return None;
        }
        let rising = (g_end > g_start) == forward;
        match (self, rising) {
            (Crossing::Either, r) => Some(r),
            (Crossing::Rising, true) => Some(true),
            (Crossing::Falling, false) => Some(false),
            _ => None,
        }
    }
}

type EventFn<'a, const N: usize> = Box<dyn FnMut(f64, &SVector<f64, N>) -> f64 + 'a>;

/// A stop or report condition: the zero of `g(t_s, x)`.
pub struct Event<'a, const N: usize> {
    /// Name used in reports.
    pub label: String,
    /// Which sign changes count.
    pub direction: Crossing,
    /// Whether the integration stops at the first occurrence.
    pub terminal: bool,
    /// Accuracy of the located time, s.
    pub tolerance_s: f64,
    g: EventFn<'a, N>,
}

impl<const N: usize> std::fmt::Debug for Event<'_, N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Event")
            .field("label", &self.label)
            .field("direction", &self.direction)
            .field("terminal", &self.terminal)
            .field("tolerance_s", &self.tolerance_s)
            .finish_non_exhaustive()
    }
}

impl<'a, const N: usize> Event<'a, N> {
    /// An event from any function `g(t_s, x)`.
    pub fn new(
        label: impl Into<String>,
        direction: Crossing,
        terminal: bool,
        g: impl FnMut(f64, &SVector<f64, N>) -> f64 + 'a,
    ) -> Self {
        Self {
            label: label.into(),
            direction,
            terminal,
            tolerance_s: DEFAULT_EVENT_TOLERANCE_S,
            g: Box::new(g),
        }
    }

    /// Same event with another time tolerance.
    pub fn with_tolerance_s(mut self, tolerance_s: f64) -> Self {
        self.tolerance_s = tolerance_s;
        self
    }

    /// Periapsis: rising zero of `r . v`.
    pub fn periapsis(terminal: bool) -> Result<Self> {
        require_position_velocity::<N>("periapsis event")?;
        Ok(Self::new(
            "periapsis",
            Crossing::Rising,
            terminal,
            radial_velocity_km2s,
        ))
    }

    /// Apoapsis: falling zero of `r . v`.
    pub fn apoapsis(terminal: bool) -> Result<Self> {
        require_position_velocity::<N>("apoapsis event")?;
        Ok(Self::new(
            "apoapsis",
            Crossing::Falling,
            terminal,
            radial_velocity_km2s,
        ))
    }

    /// Either apsis; [`EventOccurrence::rising`] is `true` at periapsis.
    pub fn apsis(terminal: bool) -> Result<Self> {
        require_position_velocity::<N>("apsis event")?;
        Ok(Self::new(
            "apsis",
            Crossing::Either,
            terminal,
            radial_velocity_km2s,
        ))
    }

    /// Crossing of the spherical altitude `altitude_km` above `R_EARTH_KM`.
    pub fn altitude_km(altitude_km: f64, direction: Crossing, terminal: bool) -> Result<Self> {
        require_position_velocity::<N>("altitude event")?;
        if !altitude_km.is_finite() {
            return Err(ApsisError::invalid(
                "altitude event",
                "altitude_km",
                altitude_km,
                "must be finite",
            ));
        }
        Ok(Self::new(
            format!("altitude {altitude_km} km"),
            direction,
            terminal,
            move |_t, x: &SVector<f64, N>| {
                (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt() - R_EARTH_KM - altitude_km
            },
        ))
    }

    /// The time `t_target_s` (terminal).
    pub fn epoch(t_target_s: f64) -> Result<Self> {
        if !t_target_s.is_finite() {
            return Err(ApsisError::invalid(
                "epoch event",
                "t_target_s",
                t_target_s,
                "must be finite",
            ));
        }
        Ok(Self::new("epoch", Crossing::Either, true, move |t, _x| {
            t - t_target_s
        }))
    }

    /// `g(t_s, x)`, refusing NaN.
    pub fn value(&mut self, t_s: f64, x: &SVector<f64, N>) -> Result<f64> {
        let g = (self.g)(t_s, x);
        if g.is_nan() {
            return Err(ApsisError::Numerical(format!(
                "event `{}` returned NaN at t = {t_s} s",
                self.label
            )));
        }
        Ok(g)
    }
}

fn radial_velocity_km2s<const N: usize>(_t: f64, x: &SVector<f64, N>) -> f64 {
    x[0] * x[3] + x[1] * x[4] + x[2] * x[5]
}

fn require_position_velocity<const N: usize>(context: &str) -> Result<()> {
    if N < 6 {
        return Err(ApsisError::invalid(
            context,
            "state dimension",
            N,
            "needs at least position and velocity (6 components)",
        ));
    }
    Ok(())
}

/// One located event.
#[derive(Debug, Clone, PartialEq)]
pub struct EventOccurrence<const N: usize> {
    /// Index of the event in the slice given to the integrator.
    pub event_index: usize,
    /// Its label.
    pub label: String,
    /// Time of the root, s.
    pub t_s: f64,
    /// State at the root: from the dense output for a non-terminal event, from a
    /// full step landing on the root for the terminal one.
    pub state: SVector<f64, N>,
    /// Whether `g` rises with time there (for [`Event::apsis`]: periapsis).
    pub rising: bool,
}

/// Why [`super::dop853::Dop853::integrate_with_events`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The final time was reached.
    ReachedEnd,
    /// A terminal event occurred.
    Terminal {
        /// Index of the event in the slice.
        event_index: usize,
    },
}

/// Result of an integration with events.
#[derive(Debug, Clone, PartialEq)]
pub struct EventSolution<const N: usize> {
    /// Final time, s.
    pub t_s: f64,
    /// Final state.
    pub state: SVector<f64, N>,
    /// Events in chronological order.
    pub events: Vec<EventOccurrence<N>>,
    /// Why it stopped.
    pub stop: StopReason,
}

/// Most iterations of the root search; Brent's method needs about
/// `log2(step / tol)` bisections at worst, 30 for a 300 s step to 1e-6 s.
const MAX_ROOT_ITERATIONS: usize = 200;

/// Brent's root finder on `[a, b]`, given `g(a)` and `g(b)` of opposite signs (or
/// one of them zero). Works with `a > b` too.
pub fn locate_root(
    mut g: impl FnMut(f64) -> Result<f64>,
    a: f64,
    ga: f64,
    b: f64,
    gb: f64,
    tolerance: f64,
) -> Result<f64> {
    if ga == 0.0 {
        return Ok(a);
    }
    if gb == 0.0 {
        return Ok(b);
    }
    if (ga < 0.0) == (gb < 0.0) {
        return Err(ApsisError::Numerical(format!(
            "root not bracketed: g({a}) = {ga}, g({b}) = {gb}"
        )));
    }
    let (mut a, mut fa, mut b, mut fb) = (a, ga, b, gb);
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..MAX_ROOT_ITERATIONS {
        if (fb < 0.0) == (fc < 0.0) {
            // Keep the root between b and c.
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tolerance;
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb == 0.0 {
            return Ok(b);
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            // Inverse quadratic interpolation, or secant when only two points.
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            }
            p = p.abs();
            let min1 = 3.0 * xm * q - (tol1 * q).abs();
            let min2 = (e * q).abs();
            if 2.0 * p < min1.min(min2) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            // Bisection.
            d = xm;
            e = d;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        fb = g(b)?;
    }
    Err(ApsisError::Numerical(format!(
        "root search did not converge in {MAX_ROOT_ITERATIONS} iterations near t = {b}"
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Requested and expected accuracy of the root.
    const ROOT_TOL: f64 = 1e-10;

    #[test]
    fn brent_finds_cosine_root() {
        // cos has its root at pi/2 (closed form).
        let t = locate_root(|t| Ok(t.cos()), 1.0, 1f64.cos(), 2.0, 2f64.cos(), ROOT_TOL).unwrap();
        assert!((t - std::f64::consts::FRAC_PI_2).abs() < ROOT_TOL);
        // Reversed interval (backward integration).
        let t = locate_root(|t| Ok(t.cos()), 2.0, 2f64.cos(), 1.0, 1f64.cos(), ROOT_TOL).unwrap();
        assert!((t - std::f64::consts::FRAC_PI_2).abs() < ROOT_TOL);
    }

    #[test]
    fn brent_refuses_unbracketed() {
        assert!(locate_root(|t| Ok(t * t + 1.0), -1.0, 2.0, 1.0, 2.0, ROOT_TOL).is_err());
    }

    #[test]
    fn crossing_directions() {
        assert_eq!(Crossing::Rising.crosses(-1.0, 1.0, true), Some(true));
        assert_eq!(Crossing::Rising.crosses(1.0, -1.0, true), None);
        assert_eq!(Crossing::Falling.crosses(1.0, -1.0, true), Some(false));
        // Backward in time: g going from -1 (later) to +1 (earlier) falls with time.
        assert_eq!(Crossing::Falling.crosses(-1.0, 1.0, false), Some(false));
        assert_eq!(Crossing::Either.crosses(0.0, 1.0, true), None);
        assert_eq!(Crossing::Either.crosses(1.0, 0.0, true), Some(false));
    }

    #[test]
    fn standard_events_need_six_components() {
        assert!(Event::<3>::periapsis(true).is_err());
        assert!(Event::<6>::periapsis(true).is_ok());
    }
}
