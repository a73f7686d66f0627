//! Progress on stderr while a command runs (indicatif): a spinner for one long phase,
//! the optimizer's bar over its starts or trade points, and, when stderr is not a
//! terminal (a batch job's log), plain lines instead. Hidden under `--quiet` and with
//! a machine-readable `--format`.

use super::{Common, Format};

/// A progress bar (`len` steps) or spinner (`None`) on stderr drawn with `template`;
/// hidden under `--quiet`, with a machine-readable `--format`, and when stderr is not a
/// terminal (indicatif draws nothing then).
fn stderr_bar(common: &Common, len: Option<u64>, template: &str) -> indicatif::ProgressBar {
    if common.quiet || common.format != Format::Text {
        return indicatif::ProgressBar::hidden();
    }
    let bar =
        indicatif::ProgressBar::with_draw_target(len, indicatif::ProgressDrawTarget::stderr());
    // The templates are constants; if indicatif refused one, its default style stays.
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.enable_steady_tick(std::time::Duration::from_millis(150));
    bar
}

/// A spinner with the elapsed time while a long phase runs (see [`stderr_bar`]).
pub struct Spinner(indicatif::ProgressBar);

impl Spinner {
    /// Start it with `what` as its message.
    pub fn start(common: &Common, what: &str) -> Self {
        let bar = stderr_bar(common, None, "{spinner} {msg} ({elapsed})");
        bar.set_message(what.to_string());
        Self(bar)
    }

    /// Clear it.
    pub fn finish(self) {
        self.0.finish_and_clear();
    }
}

/// The optimizer's progress on stderr: a bar over the starts (or trade points) with
/// the current iteration as its message, and with `--verbose` one line per iteration.
pub struct OptimizeProgress {
    bar: indicatif::ProgressBar,
    verbose: bool,
    /// stderr is not a terminal (a batch job, a log file): the bar draws nothing
    /// there, so each start, trade point and phase is one plain line instead.
    plain: bool,
}

impl OptimizeProgress {
    /// A hidden bar until the optimizer announces its starts.
    pub fn new(common: &Common) -> Self {
        use std::io::IsTerminal as _;
        Self {
            bar: stderr_bar(
                common,
                Some(0),
                "{prefix} [{bar:25}] {pos}/{len} {msg} ({elapsed})",
            ),
            verbose: common.verbose && !common.quiet,
            plain: !common.quiet && !std::io::stderr().is_terminal(),
        }
    }

    /// The observer the optimizer calls.
    pub fn observer(&self) -> crate::optimize::progress::Observer {
        use crate::optimize::progress::Event;
        let bar = self.bar.clone();
        let verbose = self.verbose;
        let plain = self.plain;
        let clock = std::time::Instant::now();
        // Off a terminal, iterations are summarised at most every PLAIN_EVERY_S.
        let last_iteration_line = std::sync::Mutex::new(None::<std::time::Instant>);
        crate::optimize::progress::Observer::new(move |event: &Event| {
            if plain {
                let throttled = matches!(event, Event::Iteration { .. }) && {
                    let mut last = last_iteration_line
                        .lock()
                        .unwrap_or_else(|e| e.into_inner());
                    let due = last.is_none_or(|t| t.elapsed().as_secs_f64() >= PLAIN_EVERY_S);
                    if due {
                        *last = Some(std::time::Instant::now());
                    }
                    !due
                };
                if let Some(text) = plain_progress_line(event, bar.length().unwrap_or(0)) {
                    if !throttled
                        && !(verbose && matches!(event, Event::Iteration { .. } | Event::Phase(_)))
                    {
                        eprintln!("[{:>6.1} s] {text}", clock.elapsed().as_secs_f64());
                    }
                }
            }
            match event {
                Event::Starts { count } => {
                    bar.set_prefix("optimizing, start");
                    bar.set_length(*count as u64);
                }
                Event::Start {
                    index,
                    offset_orbits,
                } => {
                    bar.set_position(*index as u64);
                    bar.set_message(format!("(burns moved {offset_orbits:+.3} orbit)"));
                }
                Event::TradePoints { count } => {
                    bar.set_prefix("trade, altitude");
                    bar.set_length(*count as u64);
                }
                Event::TradePoint {
                    index,
                    target_alt_km,
                } => {
                    if *index as u64 >= bar.length().unwrap_or(0) {
                        bar.set_length(*index as u64 + 1);
                    }
                    bar.set_position(*index as u64);
                    bar.set_message(format!("{target_alt_km:.2} km"));
                }
                Event::Iteration {
                    pass,
                    record,
                    fuel_unit_kg,
                } => {
                    let line =
                        crate::optimize::progress::iteration_line(*pass, record, *fuel_unit_kg);
                    if verbose {
                        bar.suspend(|| eprintln!("{line}"));
                    }
                    bar.set_message(line);
                }
                Event::Phase(what) => {
                    bar.set_message(what.to_string());
                    if verbose {
                        bar.suspend(|| eprintln!("{what}"));
                    }
                }
            }
        })
    }

    /// Clear the bar.
    pub fn finish(self) {
        self.bar.finish_and_clear();
    }
}

/// Off a terminal, the optimizer's iterations are summarised at most this often, s.
const PLAIN_EVERY_S: f64 = 10.0;

/// The plain stderr line of an optimizer event when stderr is not a terminal (a batch
/// job's log): every start, trade point and phase, and the iteration line (which the
/// caller throttles). `count` is the number of starts or trade points known so far.
fn plain_progress_line(event: &crate::optimize::progress::Event, count: u64) -> Option<String> {
    use crate::optimize::progress::Event;
    match event {
        Event::Starts { .. } => None,
        Event::Start {
            index,
            offset_orbits,
        } => Some(format!(
            "optimizing: start {} of {count} (burns moved {offset_orbits:+.3} orbit)",
            index + 1
        )),
        Event::TradePoints { count } => Some(format!(
            "trade: {count} target altitudes (more if the reserve is crossed)"
        )),
        Event::TradePoint {
            index,
            target_alt_km,
        } => Some(format!(
            "trade: altitude {} of {}, {target_alt_km:.2} km",
            index + 1,
            count.max(*index as u64 + 1)
        )),
        Event::Iteration {
            pass,
            record,
            fuel_unit_kg,
        } => Some(crate::optimize::progress::iteration_line(
            *pass,
            record,
            *fuel_unit_kg,
        )),
        Event::Phase(what) => Some(what.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::progress::Event;

    /// Issue 28 item 12: off a terminal (a batch job), the trade's progress is plain
    /// lines: which altitude of how many, and the phases; `Starts` alone says nothing.
    #[test]
    fn plain_progress_lines_name_the_point_and_the_count() {
        assert_eq!(
            plain_progress_line(&Event::TradePoints { count: 8 }, 0).as_deref(),
            Some("trade: 8 target altitudes (more if the reserve is crossed)")
        );
        let point = Event::TradePoint {
            index: 2,
            target_alt_km: 550.0,
        };
        assert_eq!(
            plain_progress_line(&point, 8).as_deref(),
            Some("trade: altitude 3 of 8, 550.00 km")
        );
        // A point past the announced count (the bisection near the reserve) counts itself.
        let extra = Event::TradePoint {
            index: 9,
            target_alt_km: 564.2,
        };
        assert_eq!(
            plain_progress_line(&extra, 8).as_deref(),
            Some("trade: altitude 10 of 10, 564.20 km")
        );
        let start = Event::Start {
            index: 0,
            offset_orbits: 0.25,
        };
        assert_eq!(
            plain_progress_line(&start, 3).as_deref(),
            Some("optimizing: start 1 of 3 (burns moved +0.250 orbit)")
        );
        assert_eq!(plain_progress_line(&Event::Starts { count: 3 }, 0), None);
        assert_eq!(
            plain_progress_line(&Event::Phase("verifying".into()), 0).as_deref(),
            Some("verifying")
        );
    }
}
