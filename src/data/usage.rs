//! What a run's Earth orientation and space weather rest on, for its reports.
//!
//! [`DataUsage`] is built where the models are loaded (`ModelLibrary::load`) over the
//! run span and noted in a process-wide record ([`note`]); the report writers of the
//! command line read it back with [`current`] and render it with
//! [`DataUsage::markdown`] (text, Markdown, HTML) or serialize it (JSON), so every
//! report carries the same section from one place. Several loads in one process (the
//! optimizer, Monte Carlo) merge: the widest span and the union of the flags.

use std::sync::Mutex;

use serde::Serialize;

use crate::data::store::DaySpan;

/// The inputs of one run: spans of the files and which kinds of rows the run used.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DataUsage {
    /// Run span, UTC ISO (first and last epoch of the models' use).
    pub run_start_utc: String,
    /// End of the run span.
    pub run_end_utc: String,
    /// Earth orientation.
    pub eop: Option<SourceUsage>,
    /// F10.7 / Kp for the atmosphere.
    pub space_weather: Option<SourceUsage>,
    /// True when the run used predicted EOP.
    pub predicted_eop: bool,
    /// True when the run used EOP extrapolated past the end of the table (fallback).
    pub extrapolated_eop: bool,
    /// True when the run used daily-predicted F10.7 / Ap.
    pub daily_predicted_space_weather: bool,
    /// True when the run used monthly-predicted F10.7 (and the monthly Kp level).
    pub monthly_predicted_space_weather: bool,
    /// Warnings (fallbacks, runs past the end of the data).
    pub warnings: Vec<String>,
}

/// One input source.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SourceUsage {
    /// The file(s), or `constant` / `none`.
    pub source: String,
    /// Spans of the source by provenance (`observed`, `predicted`, ...).
    pub spans: Vec<(String, DaySpan)>,
    /// Provenances of the rows the run read.
    pub used: Vec<String>,
    /// Note (a fallback, the monthly Kp level...).
    pub note: Option<String>,
}

static CURRENT: Mutex<Option<DataUsage>> = Mutex::new(None);

/// Record the usage of one model load (merged with earlier loads in this process).
pub fn note(usage: &DataUsage) {
    let mut guard = CURRENT.lock().unwrap_or_else(|p| p.into_inner());
    *guard = Some(match guard.take() {
        None => usage.clone(),
        Some(old) => old.merged(usage),
    });
}

/// Forget the usage recorded so far: a program that runs several commands in one
/// process (the Python package) starts each one as the command line's fresh process.
pub fn reset() {
    *CURRENT.lock().unwrap_or_else(|p| p.into_inner()) = None;
}

/// The usage recorded so far in this process, if any model was loaded.
pub fn current() -> Option<DataUsage> {
    CURRENT.lock().unwrap_or_else(|p| p.into_inner()).clone()
}

fn merge_lists(a: &mut Vec<String>, b: &[String]) {
    for x in b {
        if !a.contains(x) {
            a.push(x.clone());
        }
    }
}

impl DataUsage {
    /// The union of two usages (widest span: ISO strings sort as time).
    pub fn merged(mut self, other: &DataUsage) -> Self {
        if other.run_start_utc < self.run_start_utc {
            self.run_start_utc = other.run_start_utc.clone();
        }
        if other.run_end_utc > self.run_end_utc {
            self.run_end_utc = other.run_end_utc.clone();
        }
        for (mine, theirs) in [
            (&mut self.eop, &other.eop),
            (&mut self.space_weather, &other.space_weather),
        ] {
            match (mine.as_mut(), theirs) {
                (Some(m), Some(t)) => merge_lists(&mut m.used, &t.used),
                (None, Some(t)) => *mine = Some(t.clone()),
                _ => {}
            }
        }
        self.predicted_eop |= other.predicted_eop;
        self.extrapolated_eop |= other.extrapolated_eop;
        self.daily_predicted_space_weather |= other.daily_predicted_space_weather;
        self.monthly_predicted_space_weather |= other.monthly_predicted_space_weather;
        merge_lists(&mut self.warnings, &other.warnings);
        self
    }

    /// True when any input of the run is a prediction or a fallback.
    pub fn rests_on_predictions(&self) -> bool {
        self.predicted_eop
            || self.extrapolated_eop
            || self.daily_predicted_space_weather
            || self.monthly_predicted_space_weather
            || !self.warnings.is_empty()
    }

    /// One-line summary of the flags.
    pub fn flags_line(&self) -> String {
        let yes = |b: bool| if b { "yes" } else { "no" };
        format!(
            "predicted EOP: {}; extrapolated EOP: {}; daily-predicted F10.7/Ap: {}; monthly-predicted F10.7/Ap: {}",
            yes(self.predicted_eop),
            yes(self.extrapolated_eop),
            yes(self.daily_predicted_space_weather),
            yes(self.monthly_predicted_space_weather)
        )
    }

    /// The "Data spans and predictions" section, as Markdown.
    pub fn markdown(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::from("## Data spans and predictions\n\n");
        let _ = writeln!(
            s,
            "Run span {} to {} UTC; {}.\n",
            self.run_start_utc,
            self.run_end_utc,
            self.flags_line()
        );
        let _ = writeln!(s, "| input | source | spans | used by the run |");
        let _ = writeln!(s, "|---|---|---|---|");
        for (name, src) in [("EOP", &self.eop), ("space weather", &self.space_weather)] {
            if let Some(u) = src {
                let spans: Vec<String> =
                    u.spans.iter().map(|(k, sp)| format!("{k} {sp}")).collect();
                let mut used = u.used.join(", ");
                if let Some(n) = &u.note {
                    used = format!("{used} ({n})");
                }
                let _ = writeln!(
                    s,
                    "| {name} | {} | {} | {} |",
                    u.source,
                    spans.join("; "),
                    used
                );
            }
        }
        for w in &self.warnings {
            let _ = writeln!(s, "\n**Warning:** {w}");
        }
        s
    }
}

/// The recorded usage as a Markdown section (empty when nothing was loaded).
pub fn section_markdown() -> String {
    current().map(|u| u.markdown()).unwrap_or_default()
}

/// Appends the recorded usage to a Markdown summary (no change when nothing was loaded).
pub fn with_markdown(markdown: &str) -> String {
    match current() {
        Some(u) => format!("{}\n\n{}", markdown.trim_end(), u.markdown()),
        None => markdown.to_string(),
    }
}

/// Adds the recorded usage to a JSON object as `data_usage` (other values unchanged).
pub fn with_json(mut value: serde_json::Value) -> serde_json::Value {
    if let (Some(u), Some(map)) = (current(), value.as_object_mut()) {
        if let Ok(v) = serde_json::to_value(u) {
            map.insert("data_usage".into(), v);
        }
    }
    value
}
