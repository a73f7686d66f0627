//! Pieces shared by the CCSDS Orbit Data Message readers and writers (OPM, OCM):
//! the Key-Value Notation (KVN) line, CCSDS time codes and number formatting.
//!
//! KVN (CCSDS 502.0-B-3, section 7.4) is one `KEYWORD = value [units]` per line;
//! `COMMENT` lines carry free text; blank lines are ignored. Epochs are the CCSDS
//! ASCII time codes A and B (CCSDS 301.0-B-4 section 3.5): `YYYY-MM-DDThh:mm:ss[.d..d][Z]`
//! or `YYYY-DDDThh:mm:ss[.d..d][Z]`, here always in UTC.

use hifitime::{Epoch, TimeScale};

/// One non-blank KVN line, split into its parts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum KvnLine<'a> {
    /// `COMMENT text`.
    Comment(&'a str),
    /// `KEYWORD = value [units]`.
    Pair {
        keyword: &'a str,
        value: &'a str,
        units: Option<&'a str>,
    },
    /// A block delimiter or data line without `=` (`META_START`, a data row...).
    Bare(&'a str),
}

/// Split a trimmed, non-empty KVN line. The units are the trailing `[...]`, if any.
pub(crate) fn split_kvn(line: &str) -> KvnLine<'_> {
    if line == "COMMENT" {
        return KvnLine::Comment("");
    }
    if let Some(text) = line.strip_prefix("COMMENT ") {
        return KvnLine::Comment(text.trim());
    }
    let Some((keyword, rest)) = line.split_once('=') else {
        return KvnLine::Bare(line);
    };
    let rest = rest.trim();
    let (value, units) = match (rest.strip_suffix(']'), rest.rfind('[')) {
        (Some(_), Some(open)) => (
            rest[..open].trim(),
            Some(rest[open + 1..rest.len() - 1].trim()),
        ),
        _ => (rest, None),
    };
    KvnLine::Pair {
        keyword: keyword.trim(),
        value,
        units,
    }
}

/// Parse a CCSDS ASCII time code (A: calendar, B: day of year) as UTC.
/// Fractions beyond the nanosecond are refused rather than silently rounded.
pub(crate) fn parse_ccsds_utc(text: &str) -> std::result::Result<Epoch, String> {
    let form = "expected `YYYY-MM-DDThh:mm:ss[.fff]` or `YYYY-DDDThh:mm:ss[.fff]`";
    let text = text.strip_suffix('Z').unwrap_or(text);
    let (date, time) = text
        .split_once('T')
        .ok_or_else(|| format!("no `T` between date and time ({form})"))?;
    let digits = |s: &str, n: usize, what: &str| -> std::result::Result<u32, String> {
        if s.len() != n || !s.bytes().all(|b| b.is_ascii_digit()) {
            return Err(format!("bad {what} `{s}` ({form})"));
        }
        s.parse::<u32>()
            .map_err(|_| format!("bad {what} `{s}` ({form})"))
    };
    let parts: Vec<&str> = date.split('-').collect();
    let (year, month, day, day_of_year) = match parts[..] {
        [y, m, d] => (
            digits(y, 4, "year")?,
            digits(m, 2, "month")?,
            digits(d, 2, "day")?,
            None,
        ),
        [y, doy] => (
            digits(y, 4, "year")?,
            1,
            1,
            Some(digits(doy, 3, "day of year")?),
        ),
        _ => return Err(format!("bad date `{date}` ({form})")),
    };
    let hms: Vec<&str> = time.split(':').collect();
    let [hour, minute, seconds] = hms[..] else {
        return Err(format!("bad time `{time}` ({form})"));
    };
    let (whole, fraction) = seconds.split_once('.').unwrap_or((seconds, ""));
    if fraction.len() > 9 || !fraction.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!(
            "bad seconds `{seconds}` (at most 9 decimals; {form})"
        ));
    }
    let nanos = if fraction.is_empty() {
        0
    } else {
        fraction.parse::<u32>().map_err(|_| form.to_string())?
            * 10u32.pow(9 - fraction.len() as u32)
    };
    let narrow = |v: u32| u8::try_from(v).map_err(|_| form.to_string());
    let year = i32::try_from(year).map_err(|_| form.to_string())?;
    // Day-of-year form: turn the day number into a calendar month and day.
    let (month, day) = match day_of_year {
        None => (month, day),
        Some(doy) => month_and_day(year, doy)?,
    };
    Epoch::maybe_from_gregorian_utc(
        year,
        narrow(month)?,
        narrow(day)?,
        narrow(digits(hour, 2, "hour")?)?,
        narrow(digits(minute, 2, "minute")?)?,
        narrow(digits(whole, 2, "seconds")?)?,
        nanos,
    )
    .map_err(|e| format!("{e} ({form})"))
}

/// Calendar month and day of day-of-year `doy` (1-based) in `year`.
fn month_and_day(year: i32, doy: u32) -> std::result::Result<(u32, u32), String> {
    let february = if is_leap(year) { 29 } else { 28 };
    let lengths = [31, february, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31];
    let mut remaining = doy;
    for (index, length) in lengths.iter().enumerate() {
        if (1..=*length).contains(&remaining) {
            return Ok((index as u32 + 1, remaining));
        }
        remaining = remaining.saturating_sub(*length);
        if remaining == 0 {
            break;
        }
    }
    let days: u32 = lengths.iter().sum();
    Err(format!("day of year {doy} outside 1..={days}"))
}

fn is_leap(year: i32) -> bool {
    (year % 4 == 0 && year % 100 != 0) || year % 400 == 0
}

/// CCSDS ASCII time code A in UTC, `YYYY-MM-DDThh:mm:ss.fff`, with as many
/// decimals (3 to 9) as needed to read back to the same nanosecond.
pub(crate) fn format_ccsds_utc(epoch: Epoch) -> String {
    let (y, mo, d, h, mi, s, ns) = epoch.to_time_scale(TimeScale::UTC).to_gregorian_utc();
    let mut fraction = format!("{ns:09}");
    while fraction.len() > 3 && fraction.ends_with('0') {
        fraction.pop();
    }
    format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{fraction}")
}

/// Shortest text that reads back to the same f64; exponent form for very small
/// or very large magnitudes (KVN allows `e` exponents).
pub(crate) fn format_number(x: f64) -> String {
    let magnitude = x.abs();
    if x == 0.0 || (1e-4..1e12).contains(&magnitude) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A finite f64 from KVN text, or why not.
pub(crate) fn parse_number(text: &str) -> std::result::Result<f64, String> {
    if text.is_empty() {
        return Err("no value".into());
    }
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("`{text}` is not finite")),
        Err(_) => Err(format!("`{text}` is not a number")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kvn_lines_split_into_keyword_value_and_units() {
        assert_eq!(
            split_kvn("X = 6655.9942 [km]"),
            KvnLine::Pair {
                keyword: "X",
                value: "6655.9942",
                units: Some("km")
            }
        );
        assert_eq!(
            split_kvn("OBJECT_NAME = EUTELSAT W4"),
            KvnLine::Pair {
                keyword: "OBJECT_NAME",
                value: "EUTELSAT W4",
                units: None
            }
        );
        assert_eq!(split_kvn("COMMENT  hello"), KvnLine::Comment("hello"));
        assert_eq!(split_kvn("META_START"), KvnLine::Bare("META_START"));
    }

    #[test]
    fn calendar_and_day_of_year_forms_agree() {
        // 2022-08-07 is day 219 of 2022 (31+28+31+30+31+30+31 = 212, + 7).
        let a = parse_ccsds_utc("2022-08-07T04:36:09.000").unwrap();
        let b = parse_ccsds_utc("2022-219T04:36:09Z").unwrap();
        assert_eq!(a, b);
        assert_eq!(a, Epoch::from_gregorian_utc(2022, 8, 7, 4, 36, 9, 0));
        // Leap year: 2020-12-31 is day 366.
        assert_eq!(
            parse_ccsds_utc("2020-366T00:00:00").unwrap(),
            Epoch::from_gregorian_utc(2020, 12, 31, 0, 0, 0, 0)
        );
        assert!(parse_ccsds_utc("2022-366T00:00:00").is_err());
    }

    #[test]
    fn epochs_round_trip_to_the_nanosecond() {
        let e = Epoch::from_gregorian_utc(2022, 8, 7, 5, 11, 9, 123_456_789);
        assert_eq!(format_ccsds_utc(e), "2022-08-07T05:11:09.123456789");
        assert_eq!(parse_ccsds_utc(&format_ccsds_utc(e)).unwrap(), e);
        let whole = Epoch::from_gregorian_utc(2022, 8, 7, 5, 11, 9, 0);
        assert_eq!(format_ccsds_utc(whole), "2022-08-07T05:11:09.000");
    }

    #[test]
    fn malformed_epochs_are_refused() {
        for bad in [
            "2022-08-07 04:36:09",
            "2022-8-07T04:36:09",
            "2022-08-07T04:36",
            "2022-08-07T04:36:09.1234567891",
            "2022-13-07T04:36:09",
            "2022-08-07T25:00:00",
        ] {
            assert!(parse_ccsds_utc(bad).is_err(), "{bad} accepted");
        }
    }

    #[test]
    fn numbers_round_trip() {
        for x in [1.08099e-05, -1368.95, 8.24577e-13, 0.0, 4356.0, 1e15] {
            assert_eq!(parse_number(&format_number(x)).unwrap(), x);
        }
        assert!(parse_number("NaN").is_err());
        assert!(parse_number("inf").is_err());
        assert!(parse_number("").is_err());
    }
}
