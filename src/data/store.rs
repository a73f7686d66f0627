//! Where the EOP and space-weather files come from.
//!
//! Two places, in this order:
//! 1. the folder named by the environment variable [`ENV_DATA_DIR`] (`APSIS_DATA_DIR`),
//!    if it is set and holds the file under its standard name ([`DataKind::file_name`]);
//!    `apsis data update` writes there;
//! 2. the bundled `data/` folder (trimmed copies with provenance in `data/README.md`).
//!
//! The user folder is used only when named explicitly, so a run never changes because
//! of a file left in a home folder; every report lists the files used with their
//! SHA-256. A problem file's own `eop_file` / `space_weather_file` overrides both.
//!
//! The default Earth orientation is the bundled IERS 20 C04 series (the measured past,
//! to 2026-10-09) continued by `finals2000A.all` (IERS Rapid Service / USNO: the
//! Bulletin A values, observed to about a month before the file's date and then
//! predicted for a year); see [`default_eop`].

use std::path::{Path, PathBuf};

use crate::dynamics::spaceweather::{CssiSection, CssiSpaceWeather};
use crate::files::paths::bundled_data;
use crate::frames::eop::{EopProvenance, EopTable};
use crate::Result;

/// Environment variable naming the folder of updated data files.
use crate::files::paths::ENV_DATA_DIR;

/// The bundled IERS 20 C04 extract (observed EOP).
pub const BUNDLED_EOP_C04: &str = "eop/eopc04_20.2019-12-01_to_end.txt";
/// The bundled `finals2000A.all` extract (observed then predicted EOP).
pub const BUNDLED_EOP_FINALS: &str = "eop/finals2000A.2019-12-01_to_end.all";
/// The bundled CelesTrak `SW-All.csv` extract (observed, daily- and monthly-predicted).
pub const BUNDLED_SPACE_WEATHER: &str = "space_weather/SW-All.2019-12-01_to_end.csv";

/// The files `apsis data update` maintains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DataKind {
    /// IERS `finals2000A.all`.
    EopFinals,
    /// CelesTrak `SW-All.csv`.
    SpaceWeather,
}

impl DataKind {
    /// Both kinds.
    pub const ALL: [DataKind; 2] = [DataKind::EopFinals, DataKind::SpaceWeather];

    /// The standard file name (as published, and in the user folder).
    pub fn file_name(self) -> &'static str {
        match self {
            Self::EopFinals => "finals2000A.all",
            Self::SpaceWeather => "SW-All.csv",
        }
    }

    /// The public HTTPS source.
    pub fn url(self) -> &'static str {
        match self {
            Self::EopFinals => "https://datacenter.iers.org/data/9/finals2000A.all",
            Self::SpaceWeather => "https://celestrak.org/SpaceData/SW-All.csv",
        }
    }

    /// The bundled copy.
    pub fn bundled(self) -> PathBuf {
        bundled_data(match self {
            Self::EopFinals => BUNDLED_EOP_FINALS,
            Self::SpaceWeather => BUNDLED_SPACE_WEATHER,
        })
    }

    /// The file a run uses by default: the user folder's copy if there is one, else
    /// the bundled one.
    pub fn default_path(self) -> PathBuf {
        user_data_dir()
            .map(|d| d.join(self.file_name()))
            .filter(|p| p.is_file())
            .unwrap_or_else(|| self.bundled())
    }
}

/// The folder named by `APSIS_DATA_DIR`, if set and not empty.
pub fn user_data_dir() -> Option<PathBuf> {
    std::env::var_os(ENV_DATA_DIR)
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
}

/// The default Earth orientation table and the files it was read from: the bundled
/// C04 continued by the default `finals2000A.all`.
pub fn default_eop() -> Result<(EopTable, Vec<PathBuf>)> {
    let c04 = bundled_data(BUNDLED_EOP_C04);
    let finals = DataKind::EopFinals.default_path();
    let table = EopTable::from_c04_file(&c04)?.continued_by(&EopTable::from_file(&finals)?)?;
    Ok((table, vec![c04, finals]))
}

/// A span of UTC days, as ISO dates.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DaySpan {
    /// First day (UTC date).
    pub first: String,
    /// Last day (UTC date).
    pub last: String,
}

impl DaySpan {
    /// From UTC MJDs at 0 h.
    pub fn from_mjd(first: f64, last: f64) -> Self {
        Self {
            first: iso_date(first),
            last: iso_date(last),
        }
    }
}

impl std::fmt::Display for DaySpan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} to {}", self.first, self.last)
    }
}

/// The UTC date of an MJD.
pub fn iso_date(mjd_utc: f64) -> String {
    let e = hifitime::Epoch::from_mjd_utc(mjd_utc.floor());
    let (y, m, d, ..) = e.to_gregorian_utc();
    format!("{y:04}-{m:02}-{d:02}")
}

/// The spans of one EOP table by provenance.
pub fn eop_spans(t: &EopTable) -> Vec<(EopProvenance, DaySpan)> {
    [
        EopProvenance::Observed,
        EopProvenance::Predicted,
        EopProvenance::Extrapolated,
    ]
    .into_iter()
    .filter_map(|k| t.span_utc_mjd(k).map(|(a, b)| (k, DaySpan::from_mjd(a, b))))
    .collect()
}

/// The spans of one space-weather file by provenance.
pub fn space_weather_spans(sw: &CssiSpaceWeather) -> Vec<(CssiSection, DaySpan)> {
    [
        CssiSection::Observed,
        CssiSection::DailyPredicted,
        CssiSection::MonthlyPredicted,
    ]
    .into_iter()
    .filter_map(|k| {
        sw.span_mjd_utc(k)
            .map(|(a, b)| (k, DaySpan::from_mjd(a as f64, b as f64)))
    })
    .collect()
}

/// One line of `apsis data status`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FileStatus {
    /// What the file is.
    pub what: String,
    /// Where it is.
    pub path: String,
    /// `bundled`, `user` (the `APSIS_DATA_DIR` folder) or `missing`.
    pub origin: String,
    /// Spans by provenance (`observed`, `predicted`, ...).
    pub spans: Vec<(String, DaySpan)>,
    /// Days from the end of the observed span to today (the file's age).
    pub observed_age_days: Option<i64>,
    /// Parse error, if any.
    pub error: Option<String>,
}

/// The status of every data file a default run may read.
pub fn status(today_mjd_utc: f64) -> Vec<FileStatus> {
    let mut out = Vec::new();
    let c04 = bundled_data(BUNDLED_EOP_C04);
    out.push(eop_status(
        "EOP (IERS 20 C04)",
        &c04,
        "bundled",
        today_mjd_utc,
    ));
    for kind in DataKind::ALL {
        let path = kind.default_path();
        let origin = if path == kind.bundled() {
            "bundled"
        } else {
            "user"
        };
        out.push(match kind {
            DataKind::EopFinals => eop_status("EOP (finals2000A)", &path, origin, today_mjd_utc),
            DataKind::SpaceWeather => {
                let mut s = FileStatus {
                    what: "space weather (SW-All.csv)".into(),
                    path: path.display().to_string(),
                    origin: origin.into(),
                    spans: Vec::new(),
                    observed_age_days: None,
                    error: None,
                };
                match CssiSpaceWeather::from_file(&path) {
                    Ok(sw) => {
                        s.observed_age_days = sw
                            .span_mjd_utc(CssiSection::Observed)
                            .map(|(_, last)| (today_mjd_utc.floor() as i64) - last);
                        s.spans = space_weather_spans(&sw)
                            .into_iter()
                            .map(|(k, span)| (k.label().to_string(), span))
                            .collect();
                    }
                    Err(e) => s.error = Some(e.to_string()),
                }
                s
            }
        });
    }
    out
}

fn eop_status(what: &str, path: &Path, origin: &str, today_mjd_utc: f64) -> FileStatus {
    let mut s = FileStatus {
        what: what.into(),
        path: path.display().to_string(),
        origin: origin.into(),
        spans: Vec::new(),
        observed_age_days: None,
        error: None,
    };
    match EopTable::from_file(path) {
        Ok(t) => {
            s.observed_age_days = t
                .span_utc_mjd(EopProvenance::Observed)
                .map(|(_, last)| (today_mjd_utc.floor() - last) as i64);
            s.spans = eop_spans(&t)
                .into_iter()
                .map(|(k, span)| (k.label().to_string(), span))
                .collect();
        }
        Err(e) => s.error = Some(e.to_string()),
    }
    s
}

/// `apsis data status` as text.
pub fn status_text(files: &[FileStatus]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    match user_data_dir() {
        Some(d) => {
            let _ = writeln!(s, "{ENV_DATA_DIR} = {}", d.display());
        }
        None => {
            let _ = writeln!(s, "{ENV_DATA_DIR} not set: bundled data only");
        }
    }
    for f in files {
        let _ = writeln!(s, "{} [{}]: {}", f.what, f.origin, f.path);
        if let Some(e) = &f.error {
            let _ = writeln!(s, "  error: {e}");
        }
        for (k, span) in &f.spans {
            let _ = writeln!(s, "  {k:<18} {span}");
        }
        if let Some(age) = f.observed_age_days {
            let _ = writeln!(s, "  age: observed data end {age} days before today");
        }
    }
    s
}
