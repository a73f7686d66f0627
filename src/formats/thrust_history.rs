//! GMAT thrust history files (the `ThrustHistoryFile` resource, GMAT R2022a and
//! later), written for the operations team once a burn is designed (paper,
//! Section 2.4) and read back.
//!
//! Format, from the GMAT R2026a help page `ThrustHistoryFile` and the reader
//! `ThrustHistoryFile::ReadData` (`plugins/ThrustFilePlugin`):
//!
//! ```text
//! BeginThrust {Burn1}
//! Start_Epoch = 07 Aug 2022 05:11:09.000
//! Thrust_Vector_Coordinate_System = EarthMJ2000Eq
//! Thrust_Vector_Interpolation_Method = Linear
//! Mass_Flow_Rate_Interpolation_Method = Linear
//! ModelThrustAndMassRate
//! 0.0    149.1 -96.2 31.3   0.1217
//! 197.4  149.0 -96.3 31.4   0.1217
//! EndThrust {Burn1}
//! ```
//!
//! * A file holds one or more segments, `BeginThrust {name}` ... `EndThrust {name}`;
//!   the name is the `ThrustSegment` resource of the GMAT script.
//! * Header keywords: `Start_Epoch` (UTC Gregorian, `DD Mon YYYY HH:MM:SS.sss`),
//!   `Thrust_Vector_Coordinate_System` (default `EarthMJ2000Eq`),
//!   `Thrust_Vector_Interpolation_Method` and `Mass_Flow_Rate_Interpolation_Method`
//!   (`None`, `Linear` or `CubicSpline`; default `None`, which holds each record's
//!   value until the next record).
//! * Then one of `ModelThrustOnly`, `ModelThrustAndMassRate`, `ModelAccelOnly`,
//!   `ModelAccelAndMassRate`, and the data lines: seconds from `Start_Epoch`
//!   (non-negative), three vector components (thrust in N, or acceleration in
//!   m/s^2), and with `...MassRate` the mass flow rate in kg/s (positive: mass
//!   decreases).
//! * GMAT needs at least two records per segment and refuses overlapping segments
//!   and repeated names.
//!
//! The reader here is stricter than GMAT's (which skips what it does not recognise):
//! every line must be one of the above, and each error names the file, the line
//! and the field.

use std::fmt::Write as _;
use std::path::Path;

use hifitime::{Duration, Epoch, TimeScale};
use nalgebra::Vector3;

use crate::{ApsisError, Result};

/// Header keyword of the segment start epoch.
const KEY_START_EPOCH: &str = "Start_Epoch";
/// Header keyword of the coordinate system of the vectors.
const KEY_COORDINATE_SYSTEM: &str = "Thrust_Vector_Coordinate_System";
/// Header keyword of the vector interpolation.
const KEY_THRUST_INTERPOLATION: &str = "Thrust_Vector_Interpolation_Method";
/// Header keyword of the mass flow interpolation.
const KEY_MASS_INTERPOLATION: &str = "Mass_Flow_Rate_Interpolation_Method";
/// GMAT's default (and apsis') coordinate system for the vectors.
pub const EARTH_MJ2000_EQ: &str = "EarthMJ2000Eq";

const MONTHS: [&str; 12] = [
    "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
];

/// What the data lines of a segment hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThrustDataModel {
    /// Thrust vector, N (`ModelThrustOnly`).
    ThrustOnly,
    /// Thrust vector, N, and mass flow, kg/s (`ModelThrustAndMassRate`).
    ThrustAndMassRate,
    /// Acceleration vector, m/s^2 (`ModelAccelOnly`).
    AccelOnly,
    /// Acceleration vector, m/s^2, and mass flow, kg/s (`ModelAccelAndMassRate`).
    AccelAndMassRate,
}

impl ThrustDataModel {
    const ALL: [Self; 4] = [
        Self::ThrustOnly,
        Self::ThrustAndMassRate,
        Self::AccelOnly,
        Self::AccelAndMassRate,
    ];

    /// The GMAT keyword.
    pub fn keyword(self) -> &'static str {
        match self {
            Self::ThrustOnly => "ModelThrustOnly",
            Self::ThrustAndMassRate => "ModelThrustAndMassRate",
            Self::AccelOnly => "ModelAccelOnly",
            Self::AccelAndMassRate => "ModelAccelAndMassRate",
        }
    }

    /// Whether the data lines carry a mass flow rate.
    pub fn has_mass_rate(self) -> bool {
        matches!(self, Self::ThrustAndMassRate | Self::AccelAndMassRate)
    }

    /// Whether the vectors are thrust (N) rather than acceleration (m/s^2).
    pub fn is_thrust(self) -> bool {
        matches!(self, Self::ThrustOnly | Self::ThrustAndMassRate)
    }

    fn field_names(self) -> [&'static str; 5] {
        if self.is_thrust() {
            [
                "time_s",
                "thrust_x_n",
                "thrust_y_n",
                "thrust_z_n",
                "mass_flow_kg_s",
            ]
        } else {
            [
                "time_s",
                "accel_x_m_s2",
                "accel_y_m_s2",
                "accel_z_m_s2",
                "mass_flow_kg_s",
            ]
        }
    }
}

/// Interpolation between records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// Each record's value holds until the next record (GMAT's default).
    None,
    /// Linear between records.
    Linear,
    /// GMAT's cubic spline (read and written; not evaluated by apsis).
    CubicSpline,
}

impl Interpolation {
    /// The GMAT keyword.
    pub fn keyword(self) -> &'static str {
        match self {
            Self::None => "None",
            Self::Linear => "Linear",
            Self::CubicSpline => "CubicSpline",
        }
    }

    fn parse(text: &str) -> Option<Self> {
        [Self::None, Self::Linear, Self::CubicSpline]
            .into_iter()
            .find(|m| m.keyword() == text)
    }
}

/// One record of a segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustPoint {
    /// Seconds from the segment's start epoch, s (>= 0).
    pub time_s: f64,
    /// Thrust, N, or acceleration, m/s^2 (see [`ThrustDataModel`]), in the
    /// segment's coordinate system.
    pub vector: Vector3<f64>,
    /// Mass flow rate, kg/s, positive when mass decreases; 0 and not written when
    /// the model has no mass rate.
    pub mass_flow_kg_s: f64,
}

/// A sample of a burn at an absolute epoch, for [`ThrustSegment::from_samples`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustSample {
    /// Epoch of the sample.
    pub epoch: Epoch,
    /// Thrust (N) or acceleration (m/s^2) in the segment's coordinate system.
    pub vector: Vector3<f64>,
    /// Mass flow rate, kg/s (positive when mass decreases).
    pub mass_flow_kg_s: f64,
}

/// One `BeginThrust` ... `EndThrust` block.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrustSegment {
    /// Segment name (the GMAT `ThrustSegment` resource): a letter, then letters,
    /// digits or underscores.
    pub name: String,
    /// Reference epoch of the record times (written in UTC).
    pub start_epoch: Epoch,
    /// Coordinate system of the vectors, for example [`EARTH_MJ2000_EQ`].
    pub coordinate_system: String,
    /// Interpolation of the vectors.
    pub thrust_interpolation: Interpolation,
    /// Interpolation of the mass flow rate.
    pub mass_flow_interpolation: Interpolation,
    /// What the records hold.
    pub model: ThrustDataModel,
    /// The records, time-ordered.
    pub points: Vec<ThrustPoint>,
}

impl ThrustSegment {
    /// Build an EarthMJ2000Eq segment from time-ordered samples. The start epoch is
    /// the first sample's epoch truncated to a whole UTC millisecond (the precision
    /// of GMAT's Gregorian epochs); record times are measured from it.
    pub fn from_samples(
        name: &str,
        model: ThrustDataModel,
        interpolation: Interpolation,
        samples: &[ThrustSample],
    ) -> Result<Self> {
        let first = samples.first().ok_or_else(|| {
            ApsisError::invalid("thrust segment", "samples", 0, "needs at least 2 samples")
        })?;
        let start_epoch = whole_utc_millisecond(first.epoch);
        let points = samples
            .iter()
            .map(|s| ThrustPoint {
                time_s: (s.epoch - start_epoch).to_seconds(),
                vector: s.vector,
                mass_flow_kg_s: if model.has_mass_rate() {
                    s.mass_flow_kg_s
                } else {
                    0.0
                },
            })
            .collect();
        let segment = Self {
            name: name.to_string(),
            start_epoch,
            coordinate_system: EARTH_MJ2000_EQ.to_string(),
            thrust_interpolation: interpolation,
            mass_flow_interpolation: interpolation,
            model,
            points,
        };
        segment.validate()?;
        Ok(segment)
    }

    /// Epoch of the last record.
    pub fn end_epoch(&self) -> Epoch {
        let last_s = self.points.last().map_or(0.0, |p| p.time_s);
        self.start_epoch + Duration::from_seconds(last_s)
    }

    /// Vector and mass flow at `epoch` as GMAT applies them: `None` outside the
    /// segment; stair-steps or linear interpolation inside. Cubic splines are not
    /// evaluated (an error).
    pub fn value_at(&self, epoch: Epoch) -> Result<Option<(Vector3<f64>, f64)>> {
        let t_s = (epoch - self.start_epoch).to_seconds();
        let pts = &self.points;
        let (Some(first), Some(last)) = (pts.first(), pts.last()) else {
            return Ok(None);
        };
        if t_s < first.time_s || t_s > last.time_s {
            return Ok(None);
        }
        // Interval [i, i+1] holding t (the last interval for t = t_last).
        let i = pts
            .partition_point(|p| p.time_s <= t_s)
            .clamp(1, pts.len() - 1)
            - 1;
        let (a, b) = (&pts[i], &pts[i + 1]);
        let w = if b.time_s > a.time_s {
            (t_s - a.time_s) / (b.time_s - a.time_s)
        } else {
            0.0
        };
        let vector = match self.thrust_interpolation {
            Interpolation::None => a.vector,
            Interpolation::Linear => a.vector + (b.vector - a.vector) * w,
            Interpolation::CubicSpline => return Err(spline_unsupported(&self.name)),
        };
        let mass_flow = match self.mass_flow_interpolation {
            Interpolation::None => a.mass_flow_kg_s,
            Interpolation::Linear => a.mass_flow_kg_s + (b.mass_flow_kg_s - a.mass_flow_kg_s) * w,
            Interpolation::CubicSpline => return Err(spline_unsupported(&self.name)),
        };
        Ok(Some((vector, mass_flow)))
    }

    /// Check the segment as GMAT would: a valid name and coordinate system, at
    /// least 2 records, finite values, times >= 0 and non-decreasing.
    pub fn validate(&self) -> Result<()> {
        let context = format!("thrust segment `{}`", self.name);
        if !is_identifier(&self.name) {
            return Err(ApsisError::invalid(
                &context,
                "name",
                &self.name,
                "must be a letter followed by letters, digits or underscores",
            ));
        }
        if !is_identifier(&self.coordinate_system) {
            return Err(ApsisError::invalid(
                &context,
                "coordinate_system",
                &self.coordinate_system,
                "must be a GMAT coordinate system name",
            ));
        }
        if self.points.len() < 2 {
            return Err(ApsisError::invalid(
                &context,
                "points",
                self.points.len(),
                "GMAT needs at least 2 records per segment",
            ));
        }
        let mut previous_s = 0.0;
        for (i, p) in self.points.iter().enumerate() {
            let values = [
                p.time_s,
                p.vector.x,
                p.vector.y,
                p.vector.z,
                p.mass_flow_kg_s,
            ];
            for (value, field) in values.iter().zip(self.model.field_names()) {
                if !value.is_finite() {
                    return Err(ApsisError::invalid(
                        &context,
                        format!("points[{i}].{field}"),
                        value,
                        "must be finite",
                    ));
                }
            }
            if p.time_s < previous_s {
                return Err(ApsisError::invalid(
                    &context,
                    format!("points[{i}].time_s"),
                    p.time_s,
                    format!("must be >= 0 and >= the previous time {previous_s} s"),
                ));
            }
            previous_s = p.time_s;
        }
        Ok(())
    }
}

fn spline_unsupported(name: &str) -> ApsisError {
    ApsisError::Model {
        model: "thrust history".into(),
        reason: format!("segment `{name}`: CubicSpline interpolation is not evaluated by apsis"),
    }
}

/// A GMAT thrust history file: one or more segments.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ThrustHistory {
    /// The segments, in file order.
    pub segments: Vec<ThrustSegment>,
}

impl ThrustHistory {
    /// Check every segment, and that names are unique and segments do not overlap
    /// in time (GMAT applies one segment at a time).
    pub fn validate(&self) -> Result<()> {
        if self.segments.is_empty() {
            return Err(ApsisError::invalid(
                "thrust history",
                "segments",
                0,
                "needs at least one segment",
            ));
        }
        for (i, s) in self.segments.iter().enumerate() {
            s.validate()?;
            for other in &self.segments[..i] {
                if other.name == s.name {
                    return Err(ApsisError::invalid(
                        "thrust history",
                        "name",
                        &s.name,
                        "segment names must be unique",
                    ));
                }
                if s.start_epoch < other.end_epoch() && other.start_epoch < s.end_epoch() {
                    return Err(ApsisError::invalid(
                        "thrust history",
                        "start_epoch",
                        format_gmat_utc(s.start_epoch),
                        format!("segment `{}` overlaps segment `{}`", s.name, other.name),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The file text. The start epoch is written to the millisecond in UTC; any
    /// sub-millisecond part is moved into the record times, so the absolute times
    /// of the records are kept.
    pub fn to_gmat_string(&self) -> Result<String> {
        self.validate()?;
        let mut out = String::new();
        for s in &self.segments {
            let start = whole_utc_millisecond(s.start_epoch);
            let shift_s = (s.start_epoch - start).to_seconds();
            // Writing to a String cannot fail.
            let _ = writeln!(out, "BeginThrust {{{}}}", s.name);
            let _ = writeln!(out, "{KEY_START_EPOCH} = {}", format_gmat_utc(start));
            let _ = writeln!(out, "{KEY_COORDINATE_SYSTEM} = {}", s.coordinate_system);
            let _ = writeln!(
                out,
                "{KEY_THRUST_INTERPOLATION} = {}",
                s.thrust_interpolation.keyword()
            );
            let _ = writeln!(
                out,
                "{KEY_MASS_INTERPOLATION} = {}",
                s.mass_flow_interpolation.keyword()
            );
            let _ = writeln!(out, "{}", s.model.keyword());
            for p in &s.points {
                let _ = write!(
                    out,
                    "{} {} {} {}",
                    number(p.time_s + shift_s),
                    number(p.vector.x),
                    number(p.vector.y),
                    number(p.vector.z)
                );
                if s.model.has_mass_rate() {
                    let _ = write!(out, " {}", number(p.mass_flow_kg_s));
                }
                out.push('\n');
            }
            let _ = writeln!(out, "EndThrust {{{}}}", s.name);
        }
        Ok(out)
    }

    /// Write the file.
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = self.to_gmat_string()?;
        std::fs::write(path, text).map_err(|e| ApsisError::io(path, e))
    }

    /// Read and validate a file.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| ApsisError::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parse file text; `path` is used in error messages only.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let mut parser = Parser {
            path,
            history: ThrustHistory::default(),
            open: None,
        };
        let mut last_line = 0;
        for (index, raw) in text.lines().enumerate() {
            last_line = index + 1;
            parser.line(last_line, raw.trim())?;
        }
        if let Some(open) = parser.open {
            return Err(ApsisError::parse(
                path,
                last_line,
                format!(
                    "segment `{}` (line {}) has no `EndThrust {{{}}}`",
                    open.segment.name, open.begin_line, open.segment.name
                ),
            ));
        }
        if parser.history.segments.is_empty() {
            return Err(ApsisError::parse(
                path,
                last_line,
                "no `BeginThrust {name}` segment in the file",
            ));
        }
        Ok(parser.history)
    }
}

/// A segment being read.
struct OpenSegment {
    segment: ThrustSegment,
    begin_line: usize,
    start_epoch_seen: bool,
    keys_seen: Vec<&'static str>,
    in_data: bool,
}

struct Parser<'a> {
    path: &'a Path,
    history: ThrustHistory,
    open: Option<OpenSegment>,
}

impl Parser<'_> {
    fn error(&self, line: usize, message: impl Into<String>) -> ApsisError {
        ApsisError::parse(self.path, line, message)
    }

    fn line(&mut self, n: usize, line: &str) -> Result<()> {
        if line.is_empty() {
            return Ok(());
        }
        match self.open.take() {
            None => self.begin(n, line),
            Some(open) if !open.in_data => self.header(n, line, open),
            Some(open) => self.data(n, line, open),
        }
    }

    fn begin(&mut self, n: usize, line: &str) -> Result<()> {
        let name = self.braced_name(n, line, "BeginThrust")?;
        self.open = Some(OpenSegment {
            segment: ThrustSegment {
                name,
                start_epoch: Epoch::from_gregorian_utc_at_midnight(2000, 1, 1),
                coordinate_system: EARTH_MJ2000_EQ.to_string(),
                thrust_interpolation: Interpolation::None,
                mass_flow_interpolation: Interpolation::None,
                model: ThrustDataModel::ThrustOnly,
                points: Vec::new(),
            },
            begin_line: n,
            start_epoch_seen: false,
            keys_seen: Vec::new(),
            in_data: false,
        });
        Ok(())
    }

    /// `keyword {name}` with a valid name.
    fn braced_name(&self, n: usize, line: &str, keyword: &str) -> Result<String> {
        let Some(rest) = line.strip_prefix(keyword) else {
            return Err(self.error(n, format!("expected `{keyword} {{name}}`, found `{line}`")));
        };
        let name = rest
            .trim()
            .strip_prefix('{')
            .and_then(|r| r.strip_suffix('}'))
            .map(str::trim)
            .ok_or_else(|| {
                self.error(
                    n,
                    format!(
                        "field `segment name` = `{}`: expected `{keyword} {{name}}`",
                        rest.trim()
                    ),
                )
            })?;
        if !is_identifier(name) {
            return Err(self.error(
                n,
                format!(
                    "field `segment name` = `{name}`: must be a letter followed by letters, \
                     digits or underscores"
                ),
            ));
        }
        Ok(name.to_string())
    }

    fn header(&mut self, n: usize, line: &str, mut open: OpenSegment) -> Result<()> {
        if let Some(model) = ThrustDataModel::ALL.iter().find(|m| m.keyword() == line) {
            if !open.start_epoch_seen {
                return Err(self.error(
                    n,
                    format!(
                        "segment `{}` has no `{KEY_START_EPOCH}` before its data",
                        open.segment.name
                    ),
                ));
            }
            open.segment.model = *model;
            open.in_data = true;
            self.open = Some(open);
            return Ok(());
        }
        let Some((key, value)) = line.split_once('=') else {
            return Err(self.error(
                n,
                format!(
                    "expected a header `Keyword = value` or a data keyword \
                     (ModelThrustOnly, ModelThrustAndMassRate, ModelAccelOnly, \
                     ModelAccelAndMassRate), found `{line}`"
                ),
            ));
        };
        let (key, value) = (key.trim(), value.trim());
        let Some(key) = [
            KEY_START_EPOCH,
            KEY_COORDINATE_SYSTEM,
            KEY_THRUST_INTERPOLATION,
            KEY_MASS_INTERPOLATION,
        ]
        .into_iter()
        .find(|k| *k == key) else {
            return Err(self.error(n, format!("unknown header keyword `{key}`")));
        };
        if open.keys_seen.contains(&key) {
            return Err(self.error(n, format!("field `{key}` is given twice")));
        }
        open.keys_seen.push(key);
        let bad = |reason: &str| self.error(n, format!("field `{key}` = `{value}`: {reason}"));
        match key {
            KEY_START_EPOCH => {
                open.segment.start_epoch = parse_gmat_utc(value).map_err(|r| bad(&r))?;
                open.start_epoch_seen = true;
            }
            KEY_COORDINATE_SYSTEM => {
                if !is_identifier(value) {
                    return Err(bad("must be a GMAT coordinate system name"));
                }
                open.segment.coordinate_system = value.to_string();
            }
            _ => {
                let method = Interpolation::parse(value)
                    .ok_or_else(|| bad("must be None, Linear or CubicSpline"))?;
                if key == KEY_THRUST_INTERPOLATION {
                    open.segment.thrust_interpolation = method;
                } else {
                    open.segment.mass_flow_interpolation = method;
                }
            }
        }
        self.open = Some(open);
        Ok(())
    }

    fn data(&mut self, n: usize, line: &str, mut open: OpenSegment) -> Result<()> {
        if line.starts_with("EndThrust") {
            let name = self.braced_name(n, line, "EndThrust")?;
            if name != open.segment.name {
                return Err(self.error(
                    n,
                    format!(
                        "field `segment name` = `{name}`: EndThrust closes `{}` (line {})",
                        open.segment.name, open.begin_line
                    ),
                ));
            }
            return self.close(n, open);
        }
        if line.starts_with("BeginThrust") {
            return Err(self.error(
                n,
                format!("segment `{}` is not closed by EndThrust", open.segment.name),
            ));
        }
        let model = open.segment.model;
        let fields = model.field_names();
        let expected = if model.has_mass_rate() { 5 } else { 4 };
        let mut values = [0.0; 5];
        let mut count = 0;
        for token in line.split_whitespace() {
            if count == expected {
                return Err(self.error(
                    n,
                    format!(
                        "{} expects {expected} numbers per line, found more",
                        model.keyword()
                    ),
                ));
            }
            values[count] = token
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    self.error(
                        n,
                        format!("field `{}` = `{token}`: not a finite number", fields[count]),
                    )
                })?;
            count += 1;
        }
        if count < expected {
            return Err(self.error(
                n,
                format!(
                    "{} expects {expected} numbers per line, found {count}",
                    model.keyword()
                ),
            ));
        }
        let previous_s = open.segment.points.last().map_or(0.0, |p| p.time_s);
        if values[0] < previous_s {
            return Err(self.error(
                n,
                format!(
                    "field `time_s` = `{}`: must be >= 0 and >= the previous time {previous_s} s",
                    values[0]
                ),
            ));
        }
        open.segment.points.push(ThrustPoint {
            time_s: values[0],
            vector: Vector3::new(values[1], values[2], values[3]),
            mass_flow_kg_s: values[4],
        });
        self.open = Some(open);
        Ok(())
    }

    fn close(&mut self, n: usize, open: OpenSegment) -> Result<()> {
        let segment = open.segment;
        if segment.points.len() < 2 {
            return Err(self.error(
                n,
                format!(
                    "segment `{}` has {} record(s); GMAT needs at least 2",
                    segment.name,
                    segment.points.len()
                ),
            ));
        }
        for other in &self.history.segments {
            if other.name == segment.name {
                return Err(self.error(n, format!("segment name `{}` is used twice", segment.name)));
            }
            if segment.start_epoch < other.end_epoch() && other.start_epoch < segment.end_epoch() {
                return Err(self.error(
                    n,
                    format!(
                        "segment `{}` overlaps segment `{}` in time",
                        segment.name, other.name
                    ),
                ));
            }
        }
        self.history.segments.push(segment);
        Ok(())
    }
}

/// GMAT script identifier: a letter, then letters, digits or underscores.
fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// `epoch` truncated to a whole millisecond of UTC.
fn whole_utc_millisecond(epoch: Epoch) -> Epoch {
    epoch
        .to_time_scale(TimeScale::UTC)
        .floor(Duration::from_milliseconds(1.0))
}

/// GMAT UTC Gregorian text, `DD Mon YYYY HH:MM:SS.sss`, truncated to the ms.
pub fn format_gmat_utc(epoch: Epoch) -> String {
    let (y, mo, d, h, mi, s, ns) = whole_utc_millisecond(epoch).to_gregorian_utc();
    format!(
        "{d:02} {} {y:04} {h:02}:{mi:02}:{s:02}.{:03}",
        MONTHS[usize::from(mo) - 1],
        ns / 1_000_000
    )
}

/// Parse GMAT UTC Gregorian text `DD Mon YYYY HH:MM:SS[.fff]` (up to 9 decimals).
pub fn parse_gmat_utc(text: &str) -> std::result::Result<Epoch, String> {
    let form = "expected UTC Gregorian `DD Mon YYYY HH:MM:SS.sss`";
    let parts: Vec<&str> = text.split_whitespace().collect();
    let [day, month, year, time] = parts[..] else {
        return Err(form.to_string());
    };
    let month = MONTHS
        .iter()
        .position(|m| *m == month)
        .ok_or_else(|| format!("unknown month `{month}` ({form})"))? as u8
        + 1;
    let int = |s: &str, what: &str| -> std::result::Result<u32, String> {
        if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) || s.len() > 4 {
            return Err(format!("bad {what} `{s}` ({form})"));
        }
        s.parse::<u32>()
            .map_err(|_| format!("bad {what} `{s}` ({form})"))
    };
    let hms: Vec<&str> = time.split(':').collect();
    let [hour, minute, seconds] = hms[..] else {
        return Err(form.to_string());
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
    let narrow = |v: u32, what: &str| u8::try_from(v).map_err(|_| format!("bad {what} ({form})"));
    let year = i32::try_from(int(year, "year")?).map_err(|_| form.to_string())?;
    Epoch::maybe_from_gregorian_utc(
        year,
        month,
        narrow(int(day, "day")?, "day")?,
        narrow(int(hour, "hour")?, "hour")?,
        narrow(int(minute, "minute")?, "minute")?,
        narrow(int(whole, "seconds")?, "seconds")?,
        nanos,
    )
    .map_err(|e| format!("{e} ({form})"))
}

/// Shortest text that reads back to the same f64; exponent form for very small or
/// large magnitudes so no line grows past GMAT's 2048-character buffer.
fn number(x: f64) -> String {
    let magnitude = x.abs();
    if x == 0.0 || (1e-4..1e15).contains(&magnitude) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn burn_start() -> Epoch {
        // Appendix A burn epoch, 07 Aug 2022 05:11:09.000 UTC.
        Epoch::from_gregorian_utc(2022, 8, 7, 5, 11, 9, 0)
    }

    fn sample_history() -> ThrustHistory {
        // A 197.4 s burn sampled every 10 s (values are arbitrary but exercise the
        // number formats: negative, small, exponent-form).
        let samples: Vec<ThrustSample> = (0..=20)
            .map(|i| {
                let t = (f64::from(i) * 10.0).min(197.4);
                ThrustSample {
                    epoch: burn_start() + Duration::from_seconds(t),
                    vector: Vector3::new(149.1 - 0.01 * t, -96.25 + 1e-7 * t, 3.1e-9 * t),
                    mass_flow_kg_s: 264.0 / (9.81 * 221.11),
                }
            })
            .collect();
        let seg = ThrustSegment::from_samples(
            "Burn1",
            ThrustDataModel::ThrustAndMassRate,
            Interpolation::Linear,
            &samples,
        )
        .unwrap();
        ThrustHistory {
            segments: vec![seg],
        }
    }

    #[test]
    fn write_read_round_trip_is_exact() {
        let history = sample_history();
        let text = history.to_gmat_string().unwrap();
        let back = ThrustHistory::parse(&text, Path::new("mem.thrust")).unwrap();
        assert_eq!(back, history);
        assert!(text.starts_with(
            "BeginThrust {Burn1}\nStart_Epoch = 07 Aug 2022 05:11:09.000\n\
             Thrust_Vector_Coordinate_System = EarthMJ2000Eq\n"
        ));
    }

    #[test]
    fn round_trip_through_a_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("burn.thrust");
        let history = sample_history();
        history.write(&path).unwrap();
        assert_eq!(ThrustHistory::read(&path).unwrap(), history);
    }

    #[test]
    fn sub_millisecond_start_is_moved_into_record_times() {
        let mut history = sample_history();
        let offset = Duration::from_microseconds(250.5);
        history.segments[0].start_epoch += offset;
        let text = history.to_gmat_string().unwrap();
        let back = ThrustHistory::parse(&text, Path::new("mem")).unwrap();
        let (a, b) = (&history.segments[0], &back.segments[0]);
        assert_eq!(b.start_epoch, burn_start());
        for (p, q) in a.points.iter().zip(&b.points) {
            let ta = a.start_epoch + Duration::from_seconds(p.time_s);
            let tb = b.start_epoch + Duration::from_seconds(q.time_s);
            // f64 seconds near 200 s carry ~3e-14 s; 1 ns is generous.
            assert!((ta - tb).abs() < Duration::from_nanoseconds(1.0));
        }
    }

    /// The first example of GMAT R2026a's `ThrustHistoryFile` help page
    /// (`ModelAccelOnly`), and the `BeginFileThrust` example (3 N for 100 s),
    /// typed by hand in GMAT's spacing.
    const GMAT_DOC_SAMPLE: &str = "BeginThrust {Segment1}
Start_Epoch = 29 Jan 2019 16:35:00.000
Thrust_Vector_Coordinate_System = EarthMJ2000Eq   
Thrust_Vector_Interpolation_Method  = None
Mass_Flow_Rate_Interpolation_Method = None
ModelAccelOnly
0.0     0.003 0.011 0.002
1.0     0.003 0.011 0.002
EndThrust {Segment1}

BeginThrust {aThrustSegment}
Start_Epoch = 01 Jan 2010 00:00:00.000
Thrust_Vector_Coordinate_System = EarthMJ2000Eq
Thrust_Vector_Interpolation_Method  = None
Mass_Flow_Rate_Interpolation_Method = None
ModelThrustAndMassRate
60.0      3.0 0.0 0.0  0.01
160.0     3.0 0.0 0.0  0.01
EndThrust {aThrustSegment}
";

    #[test]
    fn gmat_documentation_sample_parses() {
        let h = ThrustHistory::parse(GMAT_DOC_SAMPLE, Path::new("doc.thrust")).unwrap();
        assert_eq!(h.segments.len(), 2);
        let s = &h.segments[0];
        assert_eq!(s.name, "Segment1");
        assert_eq!(
            s.start_epoch,
            Epoch::from_gregorian_utc(2019, 1, 29, 16, 35, 0, 0)
        );
        assert_eq!(s.model, ThrustDataModel::AccelOnly);
        assert_eq!(s.thrust_interpolation, Interpolation::None);
        assert_eq!(s.points[1].time_s, 1.0);
        assert_eq!(s.points[0].vector, Vector3::new(0.003, 0.011, 0.002));
        let t = &h.segments[1];
        assert_eq!(t.model, ThrustDataModel::ThrustAndMassRate);
        assert_eq!(t.points[0].mass_flow_kg_s, 0.01);
        // The help page: 3 N from 60 s to 160 s after the start epoch.
        let at = |s: f64| {
            t.value_at(t.start_epoch + Duration::from_seconds(s))
                .unwrap()
        };
        assert_eq!(at(30.0), None);
        assert_eq!(at(100.0), Some((Vector3::new(3.0, 0.0, 0.0), 0.01)));
        assert_eq!(at(200.0), None);
    }

    #[test]
    fn linear_interpolation_is_linear() {
        let h = sample_history();
        let s = &h.segments[0];
        let (v, mdot) = s
            .value_at(s.start_epoch + Duration::from_seconds(15.0))
            .unwrap()
            .unwrap();
        assert!((v.x - (149.1 - 0.15)).abs() < 1e-12);
        assert!((mdot - 264.0 / (9.81 * 221.11)).abs() < 1e-15);
    }

    fn parse_error(text: &str) -> (usize, String) {
        match ThrustHistory::parse(text, Path::new("bad.thrust")) {
            Err(ApsisError::Parse {
                line,
                message,
                path,
            }) => {
                assert_eq!(path, Path::new("bad.thrust"));
                (line, message)
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    #[test]
    fn malformed_lines_are_reported_with_line_and_field() {
        let doc = GMAT_DOC_SAMPLE;
        let (line, msg) = parse_error(&doc.replace("0.0     0.003", "0.0     0.0x3"));
        assert_eq!(line, 7);
        assert!(
            msg.contains("accel_x_m_s2") && msg.contains("0.0x3"),
            "{msg}"
        );
        let (line, msg) =
            parse_error(&doc.replace("60.0      3.0 0.0 0.0  0.01", "60.0 3.0 0.0 0.0"));
        assert_eq!(line, 17);
        assert!(msg.contains("found 4"), "{msg}");
        let (line, msg) = parse_error(&doc.replace("29 Jan 2019", "29 Jax 2019"));
        assert_eq!(line, 2);
        assert!(msg.contains("Start_Epoch") && msg.contains("Jax"), "{msg}");
        let (line, msg) =
            parse_error(&doc.replace("= None\nModelAccelOnly", "= Cubic\nModelAccelOnly"));
        assert_eq!(line, 5);
        assert!(msg.contains("Mass_Flow_Rate_Interpolation_Method"), "{msg}");
        let (line, msg) = parse_error(&doc.replace("1.0     0.003", "-1.0     0.003"));
        assert_eq!(line, 8);
        assert!(msg.contains("time_s"), "{msg}");
        let (line, _) = parse_error(&doc.replace("EndThrust {Segment1}", "EndThrust {Segment2}"));
        assert_eq!(line, 9);
        let (line, _) = parse_error(&doc.replace("Thrust_Vector_Coordinate_System", "Thrust_Axes"));
        assert_eq!(line, 3);
        let (_, msg) = parse_error(&doc.replace("EndThrust {aThrustSegment}\n", ""));
        assert!(msg.contains("no `EndThrust"), "{msg}");
        let (line, msg) = parse_error(&doc.replace("aThrustSegment", "Segment1"));
        assert_eq!(line, 19);
        assert!(msg.contains("twice"), "{msg}");
        let (line, msg) =
            parse_error(&doc.replace("01 Jan 2010 00:00:00.000", "29 Jan 2019 16:34:00.000"));
        assert_eq!(line, 19);
        assert!(msg.contains("overlaps"), "{msg}");
        let (line, _) = parse_error(&doc.replace("1.0     0.003 0.011 0.002\n", ""));
        assert_eq!(line, 8);
        let (_, msg) = parse_error("");
        assert!(msg.contains("no `BeginThrust"), "{msg}");
    }

    #[test]
    fn gmat_epoch_text_round_trips() {
        let e = Epoch::from_gregorian_utc(2022, 8, 8, 11, 21, 30, 809_000_000);
        assert_eq!(format_gmat_utc(e), "08 Aug 2022 11:21:30.809");
        assert_eq!(parse_gmat_utc("08 Aug 2022 11:21:30.809").unwrap(), e);
        assert_eq!(
            parse_gmat_utc("08 Aug 2022 11:21:30").unwrap(),
            Epoch::from_gregorian_utc(2022, 8, 8, 11, 21, 30, 0)
        );
        for bad in [
            "",
            "08 Aug 2022",
            "32 Aug 2022 00:00:00.000",
            "08 Aug 2022 25:00:00",
            "08 Aug 2022 11:21:30.1234567891",
        ] {
            assert!(parse_gmat_utc(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn writer_refuses_invalid_segments() {
        let mut h = sample_history();
        h.segments[0].points.truncate(1);
        assert!(h.to_gmat_string().is_err());
        let mut h = sample_history();
        h.segments[0].name = "1bad name".into();
        assert!(h.to_gmat_string().is_err());
        let mut h = sample_history();
        h.segments[0].points[3].vector.y = f64::NAN;
        assert!(h.to_gmat_string().is_err());
        assert!(ThrustHistory::default().to_gmat_string().is_err());
    }
}
