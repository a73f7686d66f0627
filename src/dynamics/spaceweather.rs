//! Solar flux and geomagnetic indices for the atmosphere models.
//!
//! Two sources, as in GMAT's `HistoricWeatherSource` / `PredictedWeatherSource`:
//! - [`FluxSource::Constant`]: fixed F10.7, F10.7A and Kp (GMAT's `ConstantFluxAndGeoMag`,
//!   defaults F10.7 = F10.7A = 150 sfu, Kp = 3).
//! - [`FluxSource::Cssi`]: a CelesTrak / CSSI space-weather file (`SW-All.txt`, format
//!   v1.2, <https://celestrak.org/SpaceData/SpaceWx-format.php>), read by
//!   [`CssiSpaceWeather`] from its `BEGIN OBSERVED` and `BEGIN DAILY_PREDICTED`
//!   sections (the monthly sections are skipped).
//!
//! ## Fixed columns of a v1.2 data line (1-based, `FORMAT(I4,I3,I3,I5,I3,8I3,I4,8I4,I4,F4.1,I2,I4,F6.1,I2,5F6.1)`)
//! | columns | field | used |
//! |---|---|---|
//! | 1-4, 6-7, 9-10 | year, month, day (UTC date) | yes |
//! | 19-42 | eight 3-hourly Kp x 10 (00-03 UT ... 21-24 UT) | yes, divided by 10 |
//! | 47-78 | eight 3-hourly ap | yes |
//! | 79-82 | daily Ap (mean of the eight ap) | yes |
//! | 93-98 | F10.7 adjusted to 1 AU | kept |
//! | 113-118 | F10.7 observed | yes |
//! | 119-124 | 81-day centred average of observed F10.7 | yes |
//! | 125-130 | 81-day last (trailing) average of observed F10.7 | kept |
//!
//! ## How GMAT's Jacchia-Roberts reads the file
//! `JacchiaRobertsAtmosphere::JacchiaRoberts` calls `SolarFluxReader::GetInputs` and
//! `SolarFluxReader::PrepareKpData` (GMAT `src/base/solarsys/SolarFluxReader.cpp`) with
//! the UTC epoch `t` (days). With `D` the UTC day containing `t` and `frac` the fraction
//! of that day already elapsed:
//! - the *detected day* is `D`, or `D - 1` when `frac < 8/24` (F10.7 is measured at
//!   20:00 UT, 17:00 UT before 1991-05-31 12:00 UT; GMAT shifts by that offset);
//! - **F10.7 = observed F10.7 of the day before the detected day** (`GetHistoricDailyFlux`:
//!   "The daily F10.7 comes from the previous day");
//! - **F10.7A = observed 81-day centred average of the detected day**;
//! - **Kp = the 3-hourly Kp of the bin containing `t - 6.7 h`** ("per Vallado and
//!   Finkleman"), taken from the previous day's record when `t - 6.7 h` falls before 0 UT.
//!
//! Observed (not adjusted) fluxes are used. No interpolation is applied for JR
//! (`PrepareKpData` has none; the F10.7 interpolation is only in `PrepareApData`, for MSISE).
//! GMAT does this lookup with its JR day count, which lags true UTC by 11 s (12 s from
//! late 2023) because `A1Mjd::ToUtcMjd` uses an analytic leap-second fit (see
//! `jacchia_roberts::jr_utc_mjd_gmat_days`); the JR model of apsis does the same through
//! [`CssiSpaceWeather::jacchia_roberts_indices_at_mjd_utc`], while
//! [`CssiSpaceWeather::jacchia_roberts_indices`] uses true UTC.
//! The same rule is applied in the daily-predicted section (`PrepareKpData`'s predict
//! branch uses `FillRecord` for the same days). Where GMAT would silently clamp to the
//! first or last record (with a warning), apsis returns [`ApsisError::OutOfCoverage`].
//! The resulting exospheric temperature is `Tc = 379 + 3.24 F10.7A + 1.3 (F10.7 - F10.7A)`
//! (see [`crate::dynamics::drag::jacchia_roberts`]).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use hifitime::Epoch;

use crate::{ApsisError, Result};

/// Solar and geomagnetic inputs of the Jacchia-Roberts model at one epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluxIndices {
    /// Daily 10.7 cm solar radio flux, solar flux units (1e-22 W m^-2 Hz^-1).
    pub f107_sfu: f64,
    /// 81-day centred average of F10.7, sfu.
    pub f107a_sfu: f64,
    /// Planetary geomagnetic index Kp, in [0, 9].
    pub kp: f64,
}

impl FluxIndices {
    /// GMAT's `ConstantFluxAndGeoMag` defaults: `F107 = 150`, `F107A = 150`, `MagneticIndex = 3`.
    pub const GMAT_DEFAULTS: FluxIndices = FluxIndices {
        f107_sfu: 150.0,
        f107a_sfu: 150.0,
        kp: 3.0,
    };

    /// Checks the ranges: both fluxes finite and positive, Kp in [0, 9].
    ///
    /// Unlike GMAT (which silently keeps the previous value when given F10.7 <= 0 or
    /// Kp <= 0), Kp = 0 is accepted and used as given, and bad values are an error.
    pub fn validate(&self, context: &str) -> Result<()> {
        let positive = |name: &str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ApsisError::invalid(
                    context,
                    name,
                    v,
                    "must be finite and > 0 sfu",
                ))
            }
        };
        positive("f107_sfu", self.f107_sfu)?;
        positive("f107a_sfu", self.f107a_sfu)?;
        if !(0.0..=9.0).contains(&self.kp) {
            return Err(ApsisError::invalid(
                context,
                "kp",
                self.kp,
                "must be in [0, 9]",
            ));
        }
        Ok(())
    }
}

/// Which section of the CSSI file a record came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CssiSection {
    /// `BEGIN OBSERVED` ... `END OBSERVED`.
    Observed,
    /// `BEGIN DAILY_PREDICTED` ... `END DAILY_PREDICTED`.
    DailyPredicted,
}

/// One daily record (one line) of a CSSI space-weather file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpaceWeatherDay {
    /// Modified Julian Date of 0 h UTC of this day.
    pub mjd_utc: i64,
    /// Calendar year, month, day (UTC).
    pub year: i32,
    pub month: u32,
    pub day: u32,
    /// 3-hourly Kp for 00-03 UT, ..., 21-24 UT. The file holds 10 Kp rounded to an
    /// integer (33 for 3+); like GMAT, the value is divided by 10 (3.3, not 3.333).
    pub kp: [f64; 8],
    /// 3-hourly ap for the same bins.
    pub ap: [f64; 8],
    /// Daily Ap (average of the eight ap).
    pub ap_daily: f64,
    /// F10.7 adjusted to 1 AU, sfu.
    pub f107_adjusted_sfu: f64,
    /// F10.7 observed, sfu.
    pub f107_observed_sfu: f64,
    /// 81-day centred average of the observed F10.7, sfu.
    pub f107_observed_ctr81_sfu: f64,
    /// 81-day trailing average of the observed F10.7, sfu.
    pub f107_observed_lst81_sfu: f64,
    /// Observed or daily-predicted section.
    pub section: CssiSection,
}

/// A parsed CSSI space-weather file (observed and daily-predicted days).
///
/// The days are consecutive (checked at parse time), so a lookup is an index
/// computation without search or allocation.
#[derive(Debug, Clone)]
pub struct CssiSpaceWeather {
    path: PathBuf,
    days: Vec<SpaceWeatherDay>,
}

/// F10.7 is measured at 20:00 UT from 1991-05-31 12:00 UT (GMAT `f107RefEpoch` = 18408.0
/// in JD - 2430000, i.e. MJD 48407.5), at 17:00 UT before (`SolarFluxReader::PrepareKpData`).
const F107_STATION_MOVE_MJD_UTC: f64 = 48_407.5;
/// GMAT's offset into the day before which the previous day's record holds the flux.
const F107_OFFSET_AFTER_MOVE_DAY: f64 = 8.0 / 24.0;
const F107_OFFSET_BEFORE_MOVE_DAY: f64 = 5.0 / 24.0;
/// Kp lag used for JR (Vallado and Finkleman, as in GMAT's `PrepareKpData`), days.
const KP_LAG_DAY: f64 = 6.7 / 24.0;

/// Last column (1-based) needed from a data line.
const LINE_MIN_CHARS: usize = 130;

impl CssiSpaceWeather {
    /// Reads and parses a CSSI v1.2 space-weather file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ApsisError::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses the text of a CSSI v1.2 file; `path` is used in error messages only.
    pub fn parse(text: &str, path: impl Into<PathBuf>) -> Result<Self> {
        let path = path.into();
        let mut parser = Parser {
            path: &path,
            days: Vec::with_capacity(4096),
            section: None,
            seen_datatype: false,
            declared_observed: None,
            declared_predicted: None,
            count_observed: 0,
            count_predicted: 0,
        };
        for (index, line) in text.lines().enumerate() {
            parser.line(index + 1, line)?;
        }
        parser.finish()?;
        Ok(Self {
            days: parser.days,
            path,
        })
    }

    /// The file this was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// All daily records, observed then daily-predicted, one per consecutive day.
    pub fn days(&self) -> &[SpaceWeatherDay] {
        &self.days
    }

    /// First record (the parser guarantees at least one).
    pub fn first_day(&self) -> &SpaceWeatherDay {
        &self.days[0]
    }

    /// Last record.
    pub fn last_day(&self) -> &SpaceWeatherDay {
        &self.days[self.days.len() - 1]
    }

    /// The record of the UTC calendar date `year-month-day`.
    pub fn day(&self, year: i32, month: u32, day: u32) -> Result<&SpaceWeatherDay> {
        let mjd = mjd_from_civil(year, month, day);
        self.day_by_mjd(mjd).ok_or_else(|| {
            self.out_of_coverage(
                format!("{year:04}-{month:02}-{day:02}"),
                "daily records".into(),
                (
                    self.first_day().mjd_utc as f64,
                    self.last_day().mjd_utc as f64 + 1.0,
                ),
            )
        })
    }

    /// The record of the UTC day containing `epoch`.
    pub fn day_containing(&self, epoch: Epoch) -> Result<&SpaceWeatherDay> {
        let t = epoch.to_mjd_utc_days();
        self.day_by_mjd(t.floor() as i64).ok_or_else(|| {
            self.out_of_coverage(
                epoch.to_string(),
                "daily records".into(),
                (
                    self.first_day().mjd_utc as f64,
                    self.last_day().mjd_utc as f64 + 1.0,
                ),
            )
        })
    }

    /// The 3-hourly Kp of the bin containing `epoch` (no lag).
    pub fn kp_3h(&self, epoch: Epoch) -> Result<f64> {
        let day = self.day_containing(epoch)?;
        Ok(day.kp[bin_3h(epoch.to_mjd_utc_days(), day.mjd_utc)])
    }

    /// The 3-hourly ap of the bin containing `epoch` (no lag).
    pub fn ap_3h(&self, epoch: Epoch) -> Result<f64> {
        let day = self.day_containing(epoch)?;
        Ok(day.ap[bin_3h(epoch.to_mjd_utc_days(), day.mjd_utc)])
    }

    /// F10.7, F10.7A and Kp as GMAT's Jacchia-Roberts takes them from a CSSI file at
    /// `epoch` (module docs: previous day's observed F10.7, centred 81-day average of the
    /// detected day, Kp 6.7 h earlier), with `epoch` converted to true UTC.
    pub fn jacchia_roberts_indices(&self, epoch: Epoch) -> Result<FluxIndices> {
        self.jacchia_roberts_indices_at_mjd_utc(epoch.to_mjd_utc_days(), epoch)
    }

    /// As [`Self::jacchia_roberts_indices`] at a given UTC MJD (days); `epoch` only names
    /// the request in an [`ApsisError::OutOfCoverage`] error. The JR model passes GMAT's
    /// own UTC day count here (see `jacchia_roberts::jr_utc_mjd_gmat_days`).
    pub fn jacchia_roberts_indices_at_mjd_utc(
        &self,
        t_mjd_utc: f64,
        epoch: Epoch,
    ) -> Result<FluxIndices> {
        self.lookup_jacchia_roberts(t_mjd_utc).ok_or_else(|| {
            self.out_of_coverage(
                epoch.to_string(),
                "Jacchia-Roberts inputs (previous-day F10.7, Kp 6.7 h earlier)".into(),
                self.jacchia_roberts_coverage_mjd_utc(),
            )
        })
    }

    /// Switching functions of [`Self::jacchia_roberts_indices_at_mjd_utc`] at UTC MJD
    /// `t_mjd_utc`: `sin(pi (t - offset))`, zero when the detected day (and with it
    /// F10.7 and F10.7A) changes, and `sin(8 pi (t - 6.7 h))`, zero when Kp enters its
    /// next 3-hour bin. The propagator ends its steps on their zeros
    /// (`ForceModel::switching_functions`), so no step straddles a jump of the density.
    pub fn jacchia_roberts_switches(t_mjd_utc: f64) -> [f64; 2] {
        let offset = if t_mjd_utc < F107_STATION_MOVE_MJD_UTC {
            F107_OFFSET_BEFORE_MOVE_DAY
        } else {
            F107_OFFSET_AFTER_MOVE_DAY
        };
        // Reduced modulo 2 first so the sine's argument stays small (and exact at the
        // zeros); sin(pi x) is continuous across the even integers where the reduction wraps.
        let wave = |x: f64| (std::f64::consts::PI * x.rem_euclid(2.0)).sin();
        [
            wave(t_mjd_utc - offset),
            wave(8.0 * (t_mjd_utc - KP_LAG_DAY)),
        ]
    }

    /// UTC MJD interval `[start, end)` over which [`Self::jacchia_roberts_indices`] has
    /// all the records it needs.
    pub fn jacchia_roberts_coverage_mjd_utc(&self) -> (f64, f64) {
        let first = self.first_day().mjd_utc as f64;
        let offset = if first + 1.0 < F107_STATION_MOVE_MJD_UTC {
            F107_OFFSET_BEFORE_MOVE_DAY
        } else {
            F107_OFFSET_AFTER_MOVE_DAY
        };
        (first + 1.0 + offset, self.last_day().mjd_utc as f64 + 1.0)
    }

    /// Hot-path lookup: `None` when a needed record is missing.
    fn lookup_jacchia_roberts(&self, t_mjd_utc: f64) -> Option<FluxIndices> {
        if !t_mjd_utc.is_finite() {
            return None;
        }
        let day_mjd = t_mjd_utc.floor();
        let frac_day = t_mjd_utc - day_mjd;
        let offset = if t_mjd_utc < F107_STATION_MOVE_MJD_UTC {
            F107_OFFSET_BEFORE_MOVE_DAY
        } else {
            F107_OFFSET_AFTER_MOVE_DAY
        };
        let detected_mjd = day_mjd as i64 - i64::from(frac_day < offset);
        let detected = self.day_by_mjd(detected_mjd)?;
        let previous = self.day_by_mjd(detected_mjd - 1)?;
        // The record containing the current epoch must exist too (end of coverage).
        self.day_by_mjd(day_mjd as i64)?;

        let t_kp = t_mjd_utc - KP_LAG_DAY;
        let kp_day = self.day_by_mjd(t_kp.floor() as i64)?;
        let kp = kp_day.kp[bin_3h(t_kp, kp_day.mjd_utc)];

        Some(FluxIndices {
            f107_sfu: previous.f107_observed_sfu,
            f107a_sfu: detected.f107_observed_ctr81_sfu,
            kp,
        })
    }

    fn day_by_mjd(&self, mjd: i64) -> Option<&SpaceWeatherDay> {
        let index = mjd.checked_sub(self.days[0].mjd_utc)?;
        usize::try_from(index).ok().and_then(|i| self.days.get(i))
    }

    fn out_of_coverage(&self, epoch: String, what: String, range_mjd: (f64, f64)) -> ApsisError {
        ApsisError::OutOfCoverage {
            what: format!("CSSI space-weather file {} ({what})", self.path.display()),
            epoch,
            start: format!("MJD {} UTC", range_mjd.0),
            end: format!("MJD {} UTC", range_mjd.1),
        }
    }
}

/// Index of the 3-hour bin of `t_mjd_utc` within the day starting at `day_mjd`.
fn bin_3h(t_mjd_utc: f64, day_mjd: i64) -> usize {
    let bin = ((t_mjd_utc - day_mjd as f64) * 8.0).floor();
    bin.clamp(0.0, 7.0) as usize
}

/// Line-by-line state of the CSSI reader.
struct Parser<'a> {
    path: &'a Path,
    days: Vec<SpaceWeatherDay>,
    section: Option<CssiSection>,
    seen_datatype: bool,
    declared_observed: Option<(usize, usize)>,
    declared_predicted: Option<(usize, usize)>,
    count_observed: usize,
    count_predicted: usize,
}

impl Parser<'_> {
    fn err(&self, line_no: usize, message: impl Into<String>) -> ApsisError {
        ApsisError::parse(self.path, line_no, message)
    }

    fn line(&mut self, line_no: usize, raw: &str) -> Result<()> {
        let line = raw.trim_end();
        let keyword = line.trim();
        if keyword.is_empty() || keyword.starts_with('#') {
            return Ok(());
        }
        let upper = keyword.to_ascii_uppercase();
        if upper.starts_with("DATATYPE") {
            if !upper.contains("CSSISPACEWEATHER") {
                return Err(self.err(
                    line_no,
                    format!("unknown DATATYPE `{keyword}`, expected CssiSpaceWeather"),
                ));
            }
            self.seen_datatype = true;
            return Ok(());
        }
        if let Some(rest) = upper.strip_prefix("NUM_OBSERVED_POINTS") {
            self.declared_observed = Some((line_no, self.count(line_no, rest)?));
            return Ok(());
        }
        if let Some(rest) = upper.strip_prefix("NUM_DAILY_PREDICTED_POINTS") {
            self.declared_predicted = Some((line_no, self.count(line_no, rest)?));
            return Ok(());
        }
        match upper.as_str() {
            "BEGIN OBSERVED" => return self.begin(line_no, Some(CssiSection::Observed)),
            "BEGIN DAILY_PREDICTED" => {
                return self.begin(line_no, Some(CssiSection::DailyPredicted))
            }
            "END OBSERVED" | "END DAILY_PREDICTED" => {
                self.section = None;
                return Ok(());
            }
            _ => {}
        }
        if upper.starts_with("BEGIN ") {
            // Monthly sections: skipped until their END line.
            return self.begin(line_no, None);
        }
        match self.section {
            Some(section) => {
                let day = self.data_line(line_no, line, section)?;
                self.push(line_no, day)
            }
            // Header keywords (VERSION, UPDATED, ...) and monthly rows are not needed.
            None => Ok(()),
        }
    }

    fn count(&self, line_no: usize, rest: &str) -> Result<usize> {
        rest.trim()
            .parse()
            .map_err(|_| self.err(line_no, format!("bad point count `{}`", rest.trim())))
    }

    fn begin(&mut self, line_no: usize, section: Option<CssiSection>) -> Result<()> {
        if !self.seen_datatype {
            return Err(self.err(
                line_no,
                "section starts before the `DATATYPE CssiSpaceWeather` header: not a CSSI space-weather file",
            ));
        }
        if section == Some(CssiSection::DailyPredicted) && self.count_observed == 0 {
            return Err(self.err(line_no, "DAILY_PREDICTED section before any OBSERVED data"));
        }
        self.section = section;
        Ok(())
    }

    fn push(&mut self, line_no: usize, day: SpaceWeatherDay) -> Result<()> {
        if let Some(last) = self.days.last() {
            if day.mjd_utc != last.mjd_utc + 1 {
                return Err(self.err(
                    line_no,
                    format!(
                        "date {:04}-{:02}-{:02} does not follow {:04}-{:02}-{:02}: daily records must be consecutive",
                        day.year, day.month, day.day, last.year, last.month, last.day
                    ),
                ));
            }
        }
        match day.section {
            CssiSection::Observed => self.count_observed += 1,
            CssiSection::DailyPredicted => self.count_predicted += 1,
        }
        self.days.push(day);
        Ok(())
    }

    fn finish(&self) -> Result<()> {
        if self.count_observed == 0 {
            return Err(self.err(0, "no data lines in a `BEGIN OBSERVED` section"));
        }
        for (declared, counted, name) in [
            (
                self.declared_observed,
                self.count_observed,
                "NUM_OBSERVED_POINTS",
            ),
            (
                self.declared_predicted,
                self.count_predicted,
                "NUM_DAILY_PREDICTED_POINTS",
            ),
        ] {
            if let Some((line_no, n)) = declared {
                if n != counted {
                    return Err(self.err(
                        line_no,
                        format!("{name} = {n} but the section has {counted} lines"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Parses one fixed-column v1.2 data line.
    fn data_line(
        &self,
        line_no: usize,
        line: &str,
        section: CssiSection,
    ) -> Result<SpaceWeatherDay> {
        if !line.is_ascii() {
            return Err(self.err(line_no, "data line contains non-ASCII characters"));
        }
        if line.len() < LINE_MIN_CHARS {
            return Err(self.err(
                line_no,
                format!(
                    "data line has {} characters, a CSSI v1.2 line has {LINE_MIN_CHARS} fixed columns",
                    line.len()
                ),
            ));
        }
        let field = |name: &str, first_col: usize, last_col: usize| -> Result<f64> {
            let text = line[first_col - 1..last_col].trim();
            let value: f64 = text.parse().map_err(|_| {
                self.err(line_no, format!("field `{name}` (columns {first_col}-{last_col}) = `{text}` is not a number"))
            })?;
            if !value.is_finite() {
                return Err(self.err(line_no, format!("field `{name}` = `{text}` is not finite")));
            }
            Ok(value)
        };
        let integer = |name: &str, first_col: usize, last_col: usize| -> Result<i64> {
            let text = line[first_col - 1..last_col].trim();
            text.parse().map_err(|_| {
                self.err(line_no, format!("field `{name}` (columns {first_col}-{last_col}) = `{text}` is not an integer"))
            })
        };
        let year = integer("year", 1, 4)?;
        let month = integer("month", 5, 7)?;
        let day = integer("day", 8, 10)?;
        if !(1..=12).contains(&month) || day < 1 || day > days_in_month(year, month) {
            return Err(self.err(
                line_no,
                format!("invalid date {year:04}-{month:02}-{day:02}"),
            ));
        }
        let (year, month, day) = (year as i32, month as u32, day as u32);

        let mut kp = [0.0; 8];
        let mut ap = [0.0; 8];
        for i in 0..8 {
            let kp10 = integer("Kp", 19 + 3 * i, 21 + 3 * i)?;
            if !(0..=90).contains(&kp10) {
                return Err(self.err(
                    line_no,
                    format!("field `Kp` #{} = {kp10}: 10 Kp must be in [0, 90]", i + 1),
                ));
            }
            kp[i] = kp10 as f64 / 10.0;
            let ap_i = integer("Ap", 47 + 4 * i, 50 + 4 * i)?;
            if !(0..=400).contains(&ap_i) {
                return Err(self.err(
                    line_no,
                    format!("field `Ap` #{} = {ap_i}: must be in [0, 400]", i + 1),
                ));
            }
            ap[i] = ap_i as f64;
        }
        let ap_daily = integer("Avg", 79, 82)? as f64;
        let positive_flux = |name: &str, first: usize, last: usize| -> Result<f64> {
            let v = field(name, first, last)?;
            if v <= 0.0 {
                return Err(self.err(
                    line_no,
                    format!("field `{name}` (columns {first}-{last}) = {v}: must be > 0 sfu"),
                ));
            }
            Ok(v)
        };
        Ok(SpaceWeatherDay {
            mjd_utc: mjd_from_civil(year, month, day),
            year,
            month,
            day,
            kp,
            ap,
            ap_daily,
            f107_adjusted_sfu: positive_flux("Adj F10.7", 93, 98)?,
            f107_observed_sfu: positive_flux("Obs F10.7", 113, 118)?,
            f107_observed_ctr81_sfu: positive_flux("Obs Ctr81", 119, 124)?,
            f107_observed_lst81_sfu: positive_flux("Obs Lst81", 125, 130)?,
            section,
        })
    }
}

fn days_in_month(year: i64, month: i64) -> i64 {
    match month {
        4 | 6 | 9 | 11 => 30,
        2 if (year % 4 == 0 && year % 100 != 0) || year % 400 == 0 => 29,
        2 => 28,
        _ => 31,
    }
}

/// Modified Julian Date of 0 h of a proleptic Gregorian date (H. Hinnant's
/// `days_from_civil`, shifted from the Unix epoch, MJD 40587).
fn mjd_from_civil(year: i32, month: u32, day: u32) -> i64 {
    let y = i64::from(year) - i64::from(month <= 2);
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let m = i64::from(month);
    let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + i64::from(day) - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468 + 40_587
}

/// Where the atmosphere takes F10.7, F10.7A and Kp from.
#[derive(Debug, Clone)]
pub enum FluxSource {
    /// The same values at every epoch (GMAT `ConstantFluxAndGeoMag`).
    Constant(FluxIndices),
    /// A CSSI space-weather file, read with GMAT's JR rule (module docs).
    Cssi(Arc<CssiSpaceWeather>),
}

impl FluxSource {
    /// GMAT's defaults: constant F10.7 = 150, F10.7A = 150, Kp = 3.
    pub fn gmat_defaults() -> Self {
        Self::Constant(FluxIndices::GMAT_DEFAULTS)
    }

    /// A validated constant source.
    pub fn constant(f107_sfu: f64, f107a_sfu: f64, kp: f64) -> Result<Self> {
        let indices = FluxIndices {
            f107_sfu,
            f107a_sfu,
            kp,
        };
        indices.validate("constant flux source")?;
        Ok(Self::Constant(indices))
    }

    /// Number of switching functions of this source: 2 for a CSSI file (the daily flux
    /// and the 3-hourly Kp steps), 0 for constants.
    pub fn switching_function_count(&self) -> usize {
        match self {
            Self::Constant(_) => 0,
            Self::Cssi(_) => 2,
        }
    }

    /// Appends this source's switching functions at UTC MJD `t_mjd_utc`
    /// ([`CssiSpaceWeather::jacchia_roberts_switches`]).
    pub fn switching_functions(&self, t_mjd_utc: f64, out: &mut Vec<f64>) {
        if let Self::Cssi(_) = self {
            out.extend(CssiSpaceWeather::jacchia_roberts_switches(t_mjd_utc));
        }
    }

    /// The Jacchia-Roberts inputs at `epoch`.
    pub fn jacchia_roberts_indices(&self, epoch: Epoch) -> Result<FluxIndices> {
        match self {
            Self::Constant(indices) => Ok(*indices),
            Self::Cssi(file) => file.jacchia_roberts_indices(epoch),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mjd_from_civil_known_dates() {
        // MJD 0 = 1858-11-17; J2000 day 2000-01-01 = MJD 51544 (IAU definitions).
        assert_eq!(mjd_from_civil(1858, 11, 17), 0);
        assert_eq!(mjd_from_civil(2000, 1, 1), 51_544);
        // 2022-08-07 = MJD 59798 (jr_sun_positions.csv: UTC ModJulian 29798.69 = MJD - 29999.5).
        assert_eq!(mjd_from_civil(2022, 8, 7), 59_798);
    }

    #[test]
    fn jacchia_roberts_switches_change_sign_where_the_indices_step() {
        // After the 1991 station move the detected day turns at 8 h UTC; Kp bins of
        // t - 6.7 h turn at 6.7 h + k 3 h. The functions change sign there, nowhere else.
        let day = 60_000.0;
        let at = |h: f64| CssiSpaceWeather::jacchia_roberts_switches(day + h / 24.0);
        let eps_h = 1e-6;
        assert!(at(8.0 - eps_h)[0] * at(8.0 + eps_h)[0] < 0.0);
        assert!(at(6.7 - eps_h)[1] * at(6.7 + eps_h)[1] < 0.0);
        assert!(at(9.7 - eps_h)[1] * at(9.7 + eps_h)[1] < 0.0);
        assert!(at(7.0)[1] * at(9.6)[1] > 0.0);
        assert!(at(8.5)[0] * at(31.9)[0] > 0.0);
    }

    #[test]
    fn bins() {
        assert_eq!(bin_3h(100.0, 100), 0);
        assert_eq!(bin_3h(100.124, 100), 0);
        assert_eq!(bin_3h(100.126, 100), 1);
        assert_eq!(bin_3h(100.9999, 100), 7);
    }
}
