//! Epochs and time scales.
//!
//! Every epoch in apsis is a [`hifitime::Epoch`]; this module only adds what the
//! project needs on top of it:
//!
//! - parsing the two textual forms found in problem files and GMAT outputs:
//!   GMAT's `UTCGregorian` (`07 Aug 2022 04:36:09.000`) and ISO 8601
//!   (`2022-08-07T04:36:09.000`, optional `Z`, optional ` UTC`/` TAI`/` TT`/` TDB` suffix;
//!   UTC when no scale is given);
//! - formatting back to those forms in UTC with correctly rounded milliseconds;
//! - the day counts used by the Earth-orientation and atmosphere models:
//!   UTC Modified Julian Date, Julian centuries of TT since J2000.0, and GMAT's
//!   `ModJulian` count (Julian Date minus 2430000.0, GMAT `GmatTimeConstants::JD_JAN_5_1941`)
//!   in UTC and in A.1.
//!
//! Leap seconds come from hifitime's built-in table (IERS Bulletin C), so
//! TT - UTC = 32.184 s + (TAI - UTC), which is 69.184 s throughout 2017-2026.
//!
//! A.1 is the atomic time scale of the USNO that GMAT uses as its internal epoch:
//! A.1 = TAI + 0.0343817 s (GMAT `GmatTimeConstants::A1_TAI_OFFSET`).

use hifitime::{Duration, Epoch, TimeScale, Unit};

use crate::{ApsisError, Result};

/// Offset of GMAT's ModJulian day count from the Julian Date: `ModJulian = JD - 2430000.0`
/// (GMAT `GmatTimeConstants::JD_JAN_5_1941`; day 0 is 1941-01-05 12:00).
pub const GMAT_MODJULIAN_OFFSET_JD: f64 = 2_430_000.0;

/// A.1 minus TAI, seconds (GMAT `GmatTimeConstants::A1_TAI_OFFSET`).
pub const A1_MINUS_TAI_S: f64 = 0.034_381_7;

/// Offset of the Modified Julian Date from the Julian Date, days.
pub const MJD_OFFSET_JD: f64 = 2_400_000.5;

/// GMAT ModJulian minus MJD, days: `2400000.5 - 2430000.0`.
const GMAT_MODJULIAN_MINUS_MJD_DAYS: f64 = MJD_OFFSET_JD - GMAT_MODJULIAN_OFFSET_JD;

/// MJD of hifitime's reference epoch 1900-01-01T00:00:00 (the origin of `to_utc_duration`).
const MJD_J1900_DAYS: i64 = 15_020;

const NANOS_PER_DAY: i128 = 86_400_000_000_000;

const MONTHS: [&str; 12] = [
    "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
];

/// Parses an epoch written as GMAT `UTCGregorian` or as ISO 8601.
///
/// Accepted forms (fractional seconds have up to 9 digits, and are optional):
/// - `07 Aug 2022 04:36:09.000` (GMAT; always UTC, the month is an English abbreviation);
/// - `2022-08-07T04:36:09.000`, with an optional trailing `Z`, and/or an optional
///   scale suffix ` UTC`, ` TAI`, ` TT` or ` TDB` (default UTC). A space may replace the `T`.
///
/// Errors name the whole value and say what is wrong with it.
pub fn parse_epoch(s: &str) -> Result<Epoch> {
    let text = s.trim();
    let bad = |reason: &str| ApsisError::invalid("epoch", "epoch", format!("\"{s}\""), reason);
    if text.is_empty() {
        return Err(bad("empty epoch"));
    }
    let first_is_year = text.len() >= 5
        && text.as_bytes()[..4].iter().all(u8::is_ascii_digit)
        && text.as_bytes()[4] == b'-';
    let fields = if first_is_year {
        parse_iso_fields(text).map_err(|r| bad(&r))?
    } else {
        parse_gmat_fields(text).map_err(|r| bad(&r))?
    };
    fields.to_epoch().map_err(|r| bad(&r))
}

/// Calendar fields of a parsed epoch, before hifitime validates them.
struct CalendarFields {
    year: i32,
    month: u8,
    day: u8,
    hour: u8,
    minute: u8,
    second: u8,
    nanos: u32,
    scale: TimeScale,
}

impl CalendarFields {
    fn to_epoch(&self) -> std::result::Result<Epoch, String> {
        if self.hour > 23 || self.minute > 59 || self.second > 60 {
            return Err("hour, minute or second out of range".into());
        }
        if !(1..=12).contains(&self.month) {
            return Err(format!("month {} does not exist (1 to 12)", self.month));
        }
        let days = days_in_month(self.year, self.month);
        if self.day == 0 || self.day > days {
            return Err(format!(
                "not a valid calendar date: {} {} has days 1 to {days}, not {}",
                MONTHS[usize::from(self.month - 1)],
                self.year,
                self.day
            ));
        }
        Epoch::maybe_from_gregorian(
            self.year,
            self.month,
            self.day,
            self.hour,
            self.minute,
            self.second,
            self.nanos,
            self.scale,
        )
        .map_err(|_| "not a valid calendar date and time".to_string())
    }
}

/// Days in a month of the proleptic Gregorian calendar.
fn days_in_month(year: i32, month: u8) -> u8 {
    let leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
    match month {
        2 if leap => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

/// `YYYY-MM-DDTHH:MM:SS[.fff][Z][ SCALE]`.
fn parse_iso_fields(text: &str) -> std::result::Result<CalendarFields, String> {
    // Split off an optional time-scale suffix.
    let (body, suffix_scale) = match text.rsplit_once(' ') {
        Some((head, tail)) if tail.chars().all(|c| c.is_ascii_alphabetic()) => {
            (head.trim_end(), Some(scale_from_name(tail)?))
        }
        _ => (text, None),
    };
    let (body, zulu) = match body.strip_suffix('Z') {
        Some(b) => (b, true),
        None => (body, false),
    };
    if zulu && suffix_scale.is_some_and(|s| s != TimeScale::UTC) {
        return Err("a trailing `Z` means UTC and contradicts the scale suffix".into());
    }
    let scale = suffix_scale.unwrap_or(TimeScale::UTC);
    let (date, time) = body
        .split_once(['T', ' '])
        .ok_or("expected `YYYY-MM-DDTHH:MM:SS[.fff]`")?;
    let mut date_parts = date.split('-');
    let year = parse_int(date_parts.next(), "year", 4)?;
    let month = parse_int(date_parts.next(), "month", 2)?;
    let day = parse_int(date_parts.next(), "day", 2)?;
    if date_parts.next().is_some() {
        return Err("too many `-` in the date".into());
    }
    let (hour, minute, second, nanos) = parse_clock(time)?;
    Ok(CalendarFields {
        year: year as i32,
        month: to_u8(month, "month")?,
        day: to_u8(day, "day")?,
        hour,
        minute,
        second,
        nanos,
        scale,
    })
}

/// `DD Mon YYYY HH:MM:SS[.fff]` (GMAT UTCGregorian).
fn parse_gmat_fields(text: &str) -> std::result::Result<CalendarFields, String> {
    let mut parts = text.split_whitespace();
    let (Some(day), Some(month), Some(year), Some(time), None) = (
        parts.next(),
        parts.next(),
        parts.next(),
        parts.next(),
        parts.next(),
    ) else {
        return Err(
            "expected GMAT `DD Mon YYYY HH:MM:SS.sss` or ISO 8601 `YYYY-MM-DDTHH:MM:SS.sss`".into(),
        );
    };
    let month_index = MONTHS
        .iter()
        .position(|m| m.eq_ignore_ascii_case(month))
        .ok_or_else(|| format!("unknown month `{month}` (expected Jan..Dec)"))?;
    let day = parse_int(Some(day), "day", 2)?;
    let year = parse_int(Some(year), "year", 4)?;
    let (hour, minute, second, nanos) = parse_clock(time)?;
    Ok(CalendarFields {
        year: year as i32,
        month: month_index as u8 + 1,
        day: to_u8(day, "day")?,
        hour,
        minute,
        second,
        nanos,
        scale: TimeScale::UTC,
    })
}

/// `HH:MM:SS[.fffffffff]` to (hour, minute, second, nanoseconds).
fn parse_clock(time: &str) -> std::result::Result<(u8, u8, u8, u32), String> {
    let mut parts = time.split(':');
    let hour = parse_int(parts.next(), "hour", 2)?;
    let minute = parse_int(parts.next(), "minute", 2)?;
    let sec_text = parts.next().ok_or("missing seconds")?;
    if parts.next().is_some() {
        return Err("too many `:` in the time".into());
    }
    let (whole, frac) = match sec_text.split_once('.') {
        Some((w, f)) => (w, f),
        None => (sec_text, ""),
    };
    let second = parse_int(Some(whole), "second", 2)?;
    if frac.len() > 9 || !frac.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!("fraction of second `{frac}` must be 0 to 9 digits"));
    }
    let nanos = if frac.is_empty() {
        0
    } else {
        let digits: u32 = frac.parse().map_err(|_| "bad fraction of second")?;
        digits * 10u32.pow(9 - frac.len() as u32)
    };
    Ok((
        to_u8(hour, "hour")?,
        to_u8(minute, "minute")?,
        to_u8(second, "second")?,
        nanos,
    ))
}

fn parse_int(
    part: Option<&str>,
    what: &str,
    max_digits: usize,
) -> std::result::Result<u32, String> {
    let p = part.ok_or_else(|| format!("missing {what}"))?;
    if p.is_empty() || p.len() > max_digits || !p.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!(
            "{what} `{p}` is not a number of at most {max_digits} digits"
        ));
    }
    p.parse()
        .map_err(|_| format!("{what} `{p}` is not a number"))
}

fn to_u8(v: u32, what: &str) -> std::result::Result<u8, String> {
    u8::try_from(v).map_err(|_| format!("{what} {v} out of range"))
}

fn scale_from_name(name: &str) -> std::result::Result<TimeScale, String> {
    match name {
        "UTC" => Ok(TimeScale::UTC),
        "TAI" => Ok(TimeScale::TAI),
        "TT" => Ok(TimeScale::TT),
        "TDB" => Ok(TimeScale::TDB),
        other => Err(format!(
            "unknown time scale `{other}` (expected UTC, TAI, TT or TDB)"
        )),
    }
}

/// UTC calendar fields rounded to the nearest millisecond (half away from zero).
fn utc_fields_millis(e: Epoch) -> (i32, u8, u8, u8, u8, u8, u32) {
    let rounded = e.to_time_scale(TimeScale::UTC).round(Unit::Millisecond * 1);
    rounded.to_gregorian_utc()
}

/// ISO 8601 in UTC with millisecond precision: `2022-08-08T10:36:09.000`.
pub fn format_iso_utc(e: Epoch) -> String {
    let (y, mo, d, h, mi, s, ns) = utc_fields_millis(e);
    format!(
        "{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{:03}",
        ns / 1_000_000
    )
}

/// ISO 8601 in UTC with microsecond precision: `2022-08-07T05:14:26.400000`.
pub fn format_iso_utc_us(e: Epoch) -> String {
    let rounded = e.to_time_scale(TimeScale::UTC).round(Unit::Microsecond * 1);
    let (y, mo, d, h, mi, s, ns) = rounded.to_gregorian_utc();
    format!(
        "{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{:06}",
        ns / 1_000
    )
}

/// GMAT UTCGregorian with millisecond precision: `08 Aug 2022 10:36:09.000`.
pub fn format_gmat_utc(e: Epoch) -> String {
    let (y, mo, d, h, mi, s, ns) = utc_fields_millis(e);
    format!(
        "{d:02} {} {y:04} {h:02}:{mi:02}:{s:02}.{:03}",
        MONTHS[usize::from(mo) - 1],
        ns / 1_000_000
    )
}

/// UTC as a whole Modified Julian Day and the seconds elapsed in that day, without the
/// rounding of a single `f64` day count (used where sub-microsecond time matters).
pub fn utc_mjd_day_and_seconds(e: Epoch) -> (i64, f64) {
    let ns = e.to_utc_duration().total_nanoseconds();
    let day = ns.div_euclid(NANOS_PER_DAY);
    let rem_ns = ns.rem_euclid(NANOS_PER_DAY);
    (MJD_J1900_DAYS + day as i64, rem_ns as f64 * 1e-9)
}

/// UTC Modified Julian Date, days.
pub fn utc_mjd(e: Epoch) -> f64 {
    let (day, sec) = utc_mjd_day_and_seconds(e);
    day as f64 + sec / 86_400.0
}

/// Julian centuries of TT elapsed since J2000.0 (2000-01-01T12:00:00 TT): the time
/// argument of the IAU-1976 precession and IAU-1980 nutation series.
pub fn tt_julian_centuries_j2000(e: Epoch) -> f64 {
    e.to_tt_centuries_j2k()
}

/// TT minus UTC at `e`, seconds (32.184 s plus the leap seconds).
pub fn tt_minus_utc_s(e: Epoch) -> f64 {
    (e.to_tt_duration() - e.to_utc_duration()).to_seconds()
}

/// GMAT's UTC ModJulian (UTC Julian Date minus 2430000.0), days.
pub fn utc_modjulian_gmat(e: Epoch) -> f64 {
    let (day, sec) = utc_mjd_day_and_seconds(e);
    (day as f64 + GMAT_MODJULIAN_MINUS_MJD_DAYS) + sec / 86_400.0
}

/// GMAT's A.1 ModJulian (A.1 Julian Date minus 2430000.0), days: GMAT's internal epoch.
pub fn a1_modjulian_gmat(e: Epoch) -> f64 {
    let ns = e.to_tai_duration().total_nanoseconds();
    let day = ns.div_euclid(NANOS_PER_DAY);
    let sec = ns.rem_euclid(NANOS_PER_DAY) as f64 * 1e-9 + A1_MINUS_TAI_S;
    ((MJD_J1900_DAYS + day as i64) as f64 + GMAT_MODJULIAN_MINUS_MJD_DAYS) + sec / 86_400.0
}

/// The epoch of a GMAT UTC ModJulian day count.
pub fn epoch_from_utc_modjulian_gmat(days: f64) -> Result<Epoch> {
    check_finite(days, "utc_modjulian_gmat")?;
    let mjd = days - GMAT_MODJULIAN_MINUS_MJD_DAYS;
    Ok(Epoch::from_mjd_utc(mjd))
}

/// The epoch of a GMAT A.1 ModJulian day count.
pub fn epoch_from_a1_modjulian_gmat(days: f64) -> Result<Epoch> {
    check_finite(days, "a1_modjulian_gmat")?;
    let tai_mjd = days - GMAT_MODJULIAN_MINUS_MJD_DAYS;
    Ok(Epoch::from_mjd_tai(tai_mjd) - Duration::from_seconds(A1_MINUS_TAI_S))
}

fn check_finite(v: f64, field: &str) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ApsisError::invalid(
            "epoch",
            field,
            v,
            "not a finite number",
        ))
    }
}

#[cfg(test)]
// Reference values are copied verbatim from the tools' outputs.
#[allow(clippy::excessive_precision)]
mod tests {
    use super::*;

    /// GMAT prints ModJulian to 10 decimals in the finite-burn CSV; half a unit of that digit.
    const GMAT_CSV_10DP_TOL_DAYS: f64 = 5.1e-11;
    /// An f64 near 3e4 days resolves 3.6e-12 day; allow a few units of that.
    const MODJULIAN_F64_TOL_DAYS: f64 = 2e-11;

    fn ep(s: &str) -> Epoch {
        parse_epoch(s).unwrap()
    }

    #[test]
    fn gmat_and_iso_forms_agree() {
        let a = ep("07 Aug 2022 04:36:09.000");
        let b = ep("2022-08-07T04:36:09.000");
        let c = ep("2022-08-07T04:36:09Z");
        let d = ep("2022-08-07T04:36:09.000 UTC");
        let e = ep("2022-08-07 04:36:09");
        assert_eq!(a, b);
        assert_eq!(a, c);
        assert_eq!(a, d);
        assert_eq!(a, e);
    }

    #[test]
    fn scale_suffixes_shift_by_the_known_offsets() {
        // TT - UTC = 32.184 s + 37 leap seconds in 2022 (IERS Bulletin C 64).
        let utc = ep("2022-08-07T04:36:09.000");
        let tt = ep("2022-08-07T04:36:09.000 TT");
        let tai = ep("2022-08-07T04:36:09.000 TAI");
        assert!(((utc - tt).to_seconds() - 69.184).abs() < 1e-9);
        assert!(((utc - tai).to_seconds() - 37.0).abs() < 1e-9);
        // TDB - TT is periodic with amplitude 1.657 ms (Fairhead & Bretagnon).
        let tdb = ep("2022-08-07T04:36:09.000 TDB");
        assert!(((tt - tdb).to_seconds()).abs() < 1.7e-3);
    }

    #[test]
    fn tt_minus_utc_on_the_appendix_a_epoch() {
        // 37 leap seconds since 2017-01-01 (IERS Bulletin C) + 32.184 s.
        let e = ep("07 Aug 2022 04:36:09.000");
        assert!((tt_minus_utc_s(e) - 69.184).abs() < 1e-9);
    }

    #[test]
    fn leap_second_2016_is_counted() {
        // A leap second was inserted at 2016-12-31T23:59:60 UTC (IERS Bulletin C 52).
        let before = ep("2016-12-31T23:59:59");
        let after = ep("2017-01-01T00:00:00");
        // Elapsed physical time is a TAI difference (a UTC-scale subtraction ignores leaps).
        let elapsed = after.to_tai_duration() - before.to_tai_duration();
        assert!((elapsed.to_seconds() - 2.0).abs() < 1e-9);
        assert!((tt_minus_utc_s(before) - 68.184).abs() < 1e-9);
        assert!((tt_minus_utc_s(after) - 69.184).abs() < 1e-9);
    }

    #[test]
    fn formats_round_trip_and_round_to_the_millisecond() {
        let e = ep("2022-08-08T10:36:09.000");
        assert_eq!(format_iso_utc(e), "2022-08-08T10:36:09.000");
        assert_eq!(format_gmat_utc(e), "08 Aug 2022 10:36:09.000");
        assert_eq!(ep(&format_gmat_utc(e)), e);
        assert_eq!(ep(&format_iso_utc(e)), e);
        // 0.9996 s rounds up across the minute, hour and day boundaries.
        let late = ep("2022-12-31T23:59:59.9996");
        assert_eq!(format_iso_utc(late), "2023-01-01T00:00:00.000");
        let early = ep("2022-08-07T04:36:09.0004");
        assert_eq!(format_gmat_utc(early), "07 Aug 2022 04:36:09.000");
        let half = ep("2022-08-07T04:36:09.0125");
        assert_eq!(format_iso_utc(half), "2022-08-07T04:36:09.013");
        // An epoch held in TT prints in UTC.
        let tt = ep("2022-08-07T04:37:18.184 TT");
        assert_eq!(format_iso_utc(tt), "2022-08-07T04:36:09.000");
    }

    #[test]
    fn utc_mjd_of_the_appendix_a_epoch() {
        // 2022-08-07 is MJD 59798 (IERS C04 row "2022 8 7 0 59798.00"); 04:36:09 = 16569 s.
        let e = ep("2022-08-07T04:36:09");
        let (day, sec) = utc_mjd_day_and_seconds(e);
        assert_eq!(day, 59_798);
        assert!((sec - 16_569.0).abs() < 1e-9);
        assert!((utc_mjd(e) - (59_798.0 + 16_569.0 / 86_400.0)).abs() < 1e-10);
    }

    #[test]
    fn tt_centuries_closed_form() {
        // J2000.0 is 2000-01-01T12:00:00 TT, so 2000-01-01T11:58:55.816 UTC (TT-UTC = 64.184 s).
        let j2000 = ep("2000-01-01T12:00:00 TT");
        assert!(tt_julian_centuries_j2000(j2000).abs() < 1e-15);
        let later = ep("2100-01-01T12:00:00 TT"); // 36525 days later
        assert!((tt_julian_centuries_j2000(later) - 1.0).abs() < 1e-14);
    }

    #[test]
    fn gmat_utc_modjulian_matches_the_finite_burn_csv() {
        // /work/shared/reference/gmat_appendix_a_finite_burn.csv, column utc_modjulian_gmat.
        let rows = [
            ("07 Aug 2022 04:36:09.000", 29798.6917708333),
            ("07 Aug 2022 05:11:09.000", 29798.7160763889),
            ("07 Aug 2022 05:14:26.400", 29798.7183611111), // burn start + 197.4 s
            ("08 Aug 2022 11:21:30.809", 29799.9732732523),
        ];
        for (text, gmat) in rows {
            let got = utc_modjulian_gmat(ep(text));
            assert!(
                (got - gmat).abs() < GMAT_CSV_10DP_TOL_DAYS,
                "{text}: {got} vs GMAT {gmat}"
            );
        }
    }

    #[test]
    fn gmat_a1_modjulian_matches_the_jr_sun_table() {
        // /work/shared/reference/jacchia_roberts/jr_sun_positions.csv,
        // columns epoch_a1_modjulian_gmat and epoch_utc_modjulian_gmat.
        let rows = [
            (
                "2022-08-07T04:36:09.000Z",
                29798.692199472010543,
                29798.691770833334886,
            ),
            (
                "2023-03-15T12:00:00.000Z",
                30019.000428638675658,
                30019.000000000000000,
            ),
        ];
        for (text, a1, utc) in rows {
            let e = ep(text);
            assert!((a1_modjulian_gmat(e) - a1).abs() < MODJULIAN_F64_TOL_DAYS);
            assert!((utc_modjulian_gmat(e) - utc).abs() < MODJULIAN_F64_TOL_DAYS);
            // And back: within 2 us (the f64 day count resolves 0.3 us).
            let back_a1 = epoch_from_a1_modjulian_gmat(a1).unwrap();
            let back_utc = epoch_from_utc_modjulian_gmat(utc).unwrap();
            assert!((back_a1 - e).abs().to_seconds() < 2e-6);
            assert!((back_utc - e).abs().to_seconds() < 2e-6);
        }
    }

    #[test]
    fn bad_epochs_are_errors_naming_the_value() {
        for bad in [
            "",
            "07 Aug 2022",
            "07 Foo 2022 04:36:09.000",
            "2022-13-07T04:36:09",
            "2022-02-30T04:36:09",
            "2022-08-07T25:36:09",
            "2022-08-07T04:36:09.0000000001",
            "2022-08-07T04:36:09Z TT",
            "2022-08-07T04:36:09 GPS",
            "2022-08-07T04:36",
            "2022-08-07T04:36:09.x",
            "32 Aug 2022 04:36:09.000",
        ] {
            let err = parse_epoch(bad).expect_err(bad).to_string();
            assert!(err.contains(&format!("\"{bad}\"")), "{err}");
        }
        assert!(epoch_from_utc_modjulian_gmat(f64::NAN).is_err());
    }

    proptest::proptest! {
        #[test]
        fn parser_never_panics(s in "\\PC{0,40}") {
            let _ = parse_epoch(&s);
        }

        #[test]
        fn iso_round_trips_at_the_millisecond(
            y in 1972i32..2100, mo in 1u8..=12, d in 1u8..=28,
            h in 0u8..24, mi in 0u8..60, sec in 0u8..60, millis in 0u32..1000,
        ) {
            let text = format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{sec:02}.{millis:03}");
            let e = parse_epoch(&text).unwrap();
            proptest::prop_assert_eq!(format_iso_utc(e), text);
            proptest::prop_assert_eq!(parse_epoch(&format_gmat_utc(e)).unwrap(), e);
        }
    }
}
