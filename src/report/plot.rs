//! SVG plots for reports, drawn with `plotters` into a `String` (no files, no
//! fonts needed: the SVG names a generic `sans-serif` family and the viewer
//! renders it).
//!
//! - [`altitude_history_svg`]: perigee and apogee altitude (km) against time (days)
//!   with the science altitude band shaded, its minimum and maximum dashed in two
//!   colours (the paper's 450-575 km, Section 2.3) and a dashed vertical marker at
//!   each burn. Every plot keeps its legend in a column to the right of the data.
//! - [`campaign_altitude_svg`]: the same over a whole campaign, with a second panel
//!   zoomed on the burns' window (hours), each burn labelled, so burns an hour apart
//!   are told apart on a run of days.
//! - [`deorbit_svg`]: the end-of-life perigee and apogee after each deorbit burn,
//!   with each burn's goal perigee.
//! - [`convergence_svg`]: an optimizer's objective (linear) and maximum constraint
//!   violation (logarithmic) per iteration.
//! - [`xy_plot_svg`]: generic lines and scatter points.
//!
//! Input is checked (equal lengths, finite numbers, at least one point) and every
//! problem is an [`ApsisError`], never a panic.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::{ApsisError, Result};

/// Pixel size of every plot.
const SIZE_PX: (u32, u32) = (900, 520);
/// Violations at or below zero are drawn at this floor on the log axis.
pub const VIOLATION_FLOOR: f64 = 1e-16;

/// An altitude band to shade, km.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AltitudeBand {
    /// Lower edge, km.
    pub low_km: f64,
    /// Upper edge, km.
    pub high_km: f64,
}

/// How a series of [`xy_plot_svg`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// Joined by straight segments.
    Line,
    /// One dot per point.
    Scatter,
}

/// A named series of points.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates (same length).
    pub y: Vec<f64>,
    /// Line or scatter.
    pub style: SeriesStyle,
}

/// Most points a plot draws per series: a screen is about 2000 pixels wide, and a
/// 1 ms ephemeris over an hour drew 3.6 million into a 54 MB SVG (issue 28 item 5).
pub const MAX_PLOT_POINTS: usize = 4000;

/// The indices of `n` samples a plot draws: every k-th, `k = ceil(n / MAX_PLOT_POINTS)`,
/// and always the last, so the span is kept and the count is at most
/// `MAX_PLOT_POINTS + 1`. The series plotted (mean altitudes, histories, convergence)
/// are smooth on that scale.
pub fn plot_indices(n: usize) -> Vec<usize> {
    let k = n.div_ceil(MAX_PLOT_POINTS).max(1);
    let mut idx: Vec<usize> = (0..n).step_by(k).collect();
    if n > 0 && idx.last() != Some(&(n - 1)) {
        idx.push(n - 1);
    }
    idx
}

/// `v` at [`plot_indices`]`(v.len())`.
fn thin(v: &[f64]) -> Vec<f64> {
    plot_indices(v.len()).into_iter().map(|i| v[i]).collect()
}

fn plot_error(e: impl std::fmt::Display) -> ApsisError {
    ApsisError::Model {
        model: "plot".into(),
        reason: e.to_string(),
    }
}

fn check(what: &str, values: &[f64], expected_len: usize) -> Result<()> {
    if values.len() != expected_len {
        return Err(ApsisError::invalid(
            "plot",
            what,
            format!("{} values", values.len()),
            format!("needs {expected_len}, one per time or x value"),
        ));
    }
    if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(ApsisError::invalid(
            "plot",
            format!("{what}[{i}]"),
            v,
            "must be finite",
        ));
    }
    Ok(())
}

/// `[min, max]` of the values, padded by 5 % (or by 1 when flat).
fn padded_range(values: impl Iterator<Item = f64>) -> Result<(f64, f64)> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(ApsisError::invalid(
            "plot",
            "data",
            "empty",
            "needs at least one point",
        ));
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        1.0_f64.max(0.05 * lo.abs())
    };
    Ok((lo - pad, hi + pad))
}

/// Draw into a fresh SVG string.
fn render_svg(draw: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<()>) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE_PX).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        draw(&root)?;
        root.present().map_err(plot_error)?;
    }
    Ok(svg)
}

const PERIGEE_COLOR: RGBColor = RGBColor(31, 119, 180);
const APOGEE_COLOR: RGBColor = RGBColor(214, 39, 40);
const BAND_COLOR: RGBColor = RGBColor(44, 160, 44);
const BAND_MIN_COLOR: RGBColor = RGBColor(255, 127, 14);
const BAND_MAX_COLOR: RGBColor = RGBColor(148, 103, 189);
const BURN_COLOR: RGBColor = RGBColor(110, 110, 110);

/// Width of the legend column on the right of a plot, px: the legend sits beside
/// the data, never over it.
const LEGEND_PX: u32 = 200;

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
enum Mark {
    Line(RGBColor),
    Dashed(RGBColor),
    Fill(RGBColor),
    Dot(RGBColor),
}

/// The plot and legend areas of a figure.
fn split_legend<'b>(
    root: &DrawingArea<SVGBackend<'b>, Shift>,
) -> (
    DrawingArea<SVGBackend<'b>, Shift>,
    DrawingArea<SVGBackend<'b>, Shift>,
) {
    root.split_horizontally(SIZE_PX.0 - LEGEND_PX)
}

/// Draw the legend entries top-down in their own column.
fn draw_legend(area: &DrawingArea<SVGBackend, Shift>, entries: &[(String, Mark)]) -> Result<()> {
    let style = ("sans-serif", 14).into_font().color(&BLACK);
    for (i, (label, mark)) in entries.iter().enumerate() {
        let y = 70 + 26 * i as i32;
        let (x0, x1) = (6, 34);
        match *mark {
            Mark::Line(c) => area
                .draw(&PathElement::new(vec![(x0, y), (x1, y)], c.stroke_width(2)))
                .map_err(plot_error)?,
            Mark::Dashed(c) => {
                for k in 0..3 {
                    let a = x0 + 10 * k;
                    area.draw(&PathElement::new(
                        vec![(a, y), (a + 6, y)],
                        c.stroke_width(2),
                    ))
                    .map_err(plot_error)?;
                }
            }
            Mark::Fill(c) => area
                .draw(&Rectangle::new(
                    [(x0, y - 6), (x1, y + 6)],
                    c.mix(0.3).filled(),
                ))
                .map_err(plot_error)?,
            Mark::Dot(c) => area
                .draw(&Circle::new(((x0 + x1) / 2, y), 4, c.filled()))
                .map_err(plot_error)?,
        }
        area.draw(&Text::new(label.as_str(), (x1 + 8, y - 8), style.clone()))
            .map_err(plot_error)?;
    }
    Ok(())
}

/// Perigee and apogee altitude against time, with the band and the burns.
/// `time_days` is elapsed time (days), `burn_days` the burn epochs on the same
/// axis.
pub fn altitude_history_svg(
    title: &str,
    time_days: &[f64],
    perigee_km: &[f64],
    apogee_km: &[f64],
    band: Option<AltitudeBand>,
    burn_days: &[f64],
) -> Result<String> {
    check("time_days", time_days, time_days.len())?;
    check("perigee_km", perigee_km, time_days.len())?;
    check("apogee_km", apogee_km, time_days.len())?;
    check("burn_days", burn_days, burn_days.len())?;
    let (time_days, perigee_km, apogee_km) = (
        &thin(time_days)[..],
        &thin(perigee_km)[..],
        &thin(apogee_km)[..],
    );
    if let Some(b) = band {
        check_band(b)?;
    }
    let (t0, t1) = padded_range(time_days.iter().chain(burn_days).copied())?;
    let band_edges = band.map(|b| [b.low_km, b.high_km]).unwrap_or_default();
    let (h0, h1) = padded_range(
        perigee_km.iter().chain(apogee_km).copied().chain(
            band_edges
                .into_iter()
                .take(if band.is_some() { 2 } else { 0 }),
        ),
    )?;
    render_svg(|root| {
        let (plot_area, legend_area) = split_legend(root);
        let mut legend = Vec::new();
        let mut chart = ChartBuilder::on(&plot_area)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(t0..t1, h0..h1)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc("time (days)")
            .y_desc("altitude (km)")
            .light_line_style(WHITE.mix(0.0))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(plot_error)?;
        if let Some(b) = band {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(t0, b.low_km), (t1, b.high_km)],
                    BAND_COLOR.mix(0.10).filled(),
                )))
                .map_err(plot_error)?;
            legend.push(("science band".to_string(), Mark::Fill(BAND_COLOR)));
            draw_band_edges(&mut chart, b, (t0, t1), (h0, h1), &mut legend)?;
        }
        for (label, values, color) in [
            ("mean apogee", apogee_km, APOGEE_COLOR),
            ("mean perigee", perigee_km, PERIGEE_COLOR),
        ] {
            chart
                .draw_series(LineSeries::new(
                    time_days.iter().copied().zip(values.iter().copied()),
                    color.stroke_width(2),
                ))
                .map_err(plot_error)?;
            legend.push((label.to_string(), Mark::Line(color)));
        }
        draw_burn_lines(&mut chart, burn_days, (h0, h1), &mut legend)?;
        draw_legend(&legend_area, &legend)
    })
}

/// Refuse a band [`altitude_history_svg`] cannot draw: its edges finite, low < high.
fn check_band(b: AltitudeBand) -> Result<()> {
    if !(b.low_km.is_finite() && b.high_km.is_finite() && b.low_km < b.high_km) {
        return Err(ApsisError::invalid(
            "plot",
            "band",
            format!("{} to {} km", b.low_km, b.high_km),
            "needs finite edges, low < high",
        ));
    }
    Ok(())
}

/// Each burn of [`altitude_history_svg`] a dashed vertical line across the altitude
/// range `h`, one legend entry for them all.
fn draw_burn_lines(
    chart: &mut ChartContext<
        SVGBackend,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    burn_days: &[f64],
    h: (f64, f64),
    legend: &mut Vec<(String, Mark)>,
) -> Result<()> {
    let (h0, h1) = h;
    for t in burn_days {
        chart
            .draw_series(DashedLineSeries::new(
                [(*t, h0), (*t, h1)],
                4,
                4,
                BURN_COLOR.stroke_width(1),
            ))
            .map_err(plot_error)?;
    }
    if !burn_days.is_empty() {
        legend.push(("burn".to_string(), Mark::Dashed(BURN_COLOR)));
    }
    Ok(())
}

/// A burn marked on [`campaign_altitude_svg`]: its centre (days from the start of the
/// plot's time axis) and a short label (`1 PR`).
#[derive(Debug, Clone, PartialEq)]
pub struct BurnMark {
    /// Centre, days.
    pub day: f64,
    /// Label drawn beside the marker.
    pub label: String,
}

/// Pixel size of [`campaign_altitude_svg`]: two panels of the usual height.
const CAMPAIGN_SIZE_PX: (u32, u32) = (900, 900);

/// Perigee and apogee altitude over a campaign: on top the whole run (days), below
/// the window of the burns (hours from the start, padded by a quarter of the window
/// and at least half an hour each side) with every burn dashed and labelled.
pub fn campaign_altitude_svg(
    title: &str,
    time_days: &[f64],
    perigee_km: &[f64],
    apogee_km: &[f64],
    band: Option<AltitudeBand>,
    burns: &[BurnMark],
) -> Result<String> {
    let burn_days: Vec<f64> = burns.iter().map(|b| b.day).collect();
    check("time_days", time_days, time_days.len())?;
    check("perigee_km", perigee_km, time_days.len())?;
    check("apogee_km", apogee_km, time_days.len())?;
    check("burn days", &burn_days, burn_days.len())?;
    let (first, last) = burn_days
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| {
            (lo.min(*d), hi.max(*d))
        });
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, CAMPAIGN_SIZE_PX).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let (top, bottom) = root.split_vertically(CAMPAIGN_SIZE_PX.1 / 2);
        let whole = AltitudePanel {
            title,
            x_desc: "time (days)",
            x_per_day: 1.0,
            window_days: None,
            labels: false,
        };
        whole.draw(&top, time_days, perigee_km, apogee_km, band, burns)?;
        if first.is_finite() {
            let pad = (0.25 * (last - first)).max(0.5 / 24.0);
            let window = AltitudePanel {
                title: "The burns (hours from the start)",
                x_desc: "time (hours)",
                x_per_day: 24.0,
                window_days: Some((first - pad, last + pad)),
                labels: true,
            };
            window.draw(&bottom, time_days, perigee_km, apogee_km, band, burns)?;
        }
        root.present().map_err(plot_error)?;
    }
    Ok(svg)
}

/// The band's maximum and minimum as dashed lines across `t`, each in the legend;
/// an edge outside the altitude range `h` is left out.
fn draw_band_edges(
    chart: &mut ChartContext<
        SVGBackend,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    b: AltitudeBand,
    t: (f64, f64),
    h: (f64, f64),
    legend: &mut Vec<(String, Mark)>,
) -> Result<()> {
    for (edge, name, color) in [
        (b.high_km, "band maximum", BAND_MAX_COLOR),
        (b.low_km, "band minimum", BAND_MIN_COLOR),
    ] {
        if edge >= h.0 && edge <= h.1 {
            chart
                .draw_series(DashedLineSeries::new(
                    [(t.0, edge), (t.1, edge)],
                    8,
                    5,
                    color.stroke_width(2),
                ))
                .map_err(plot_error)?;
            legend.push((format!("{name} {edge} km"), Mark::Dashed(color)));
        }
    }
    Ok(())
}

/// One panel of [`campaign_altitude_svg`].
struct AltitudePanel<'t> {
    title: &'t str,
    x_desc: &'t str,
    /// Axis units per day (1 for days, 24 for hours).
    x_per_day: f64,
    /// The panel's time window, days (`None`: the whole run).
    window_days: Option<(f64, f64)>,
    /// Whether each burn carries its label.
    labels: bool,
}

/// The samples of one [`AltitudePanel`] (time in the panel's units, perigee, apogee)
/// and its time and altitude ranges.
struct PanelFrame {
    samples: Vec<(f64, f64, f64)>,
    t: (f64, f64),
    h: (f64, f64),
}

impl AltitudePanel<'_> {
    /// Whether day `d` is inside the panel's window (always, for the whole run).
    fn inside(&self, d: f64) -> bool {
        self.window_days.is_none_or(|(a, b)| d >= a && d <= b)
    }

    /// The samples inside the window in axis units; the time range the window's (or
    /// the run's and the burns', padded), the altitude range the samples' (padded).
    fn frame(
        &self,
        time_days: &[f64],
        perigee_km: &[f64],
        apogee_km: &[f64],
        burns: &[BurnMark],
    ) -> Result<PanelFrame> {
        let k = self.x_per_day;
        let samples: Vec<(f64, f64, f64)> = time_days
            .iter()
            .zip(perigee_km.iter().zip(apogee_km))
            .filter(|(t, _)| self.inside(**t))
            .map(|(t, (p, a))| (t * k, *p, *a))
            .collect();
        let t = match self.window_days {
            Some((a, b)) => (a * k, b * k),
            None => padded_range(
                time_days
                    .iter()
                    .chain(burns.iter().map(|b| &b.day))
                    .map(|t| t * k),
            )?,
        };
        let h = padded_range(samples.iter().flat_map(|s| [s.1, s.2]))?;
        Ok(PanelFrame { samples, t, h })
    }

    fn draw(
        &self,
        area: &DrawingArea<SVGBackend, Shift>,
        time_days: &[f64],
        perigee_km: &[f64],
        apogee_km: &[f64],
        band: Option<AltitudeBand>,
        burns: &[BurnMark],
    ) -> Result<()> {
        let PanelFrame {
            samples,
            t: (t0, t1),
            h: (h0, h1),
        } = self.frame(time_days, perigee_km, apogee_km, burns)?;
        let (plot_area, legend_area) = area.split_horizontally(SIZE_PX.0 - LEGEND_PX);
        let mut chart = ChartBuilder::on(&plot_area)
            .caption(self.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(t0..t1, h0..h1)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc(self.x_desc)
            .y_desc("altitude (km)")
            .light_line_style(WHITE.mix(0.0))
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 16))
            .x_label_formatter(&|v| tick_label(*v, t1 - t0))
            .y_label_formatter(&|v| tick_label(*v, h1 - h0))
            .draw()
            .map_err(plot_error)?;
        let mut legend = Vec::new();
        if let Some(b) = band {
            draw_band_edges(&mut chart, b, (t0, t1), (h0, h1), &mut legend)?;
        }
        for (label, column, color) in [
            ("mean apogee", 2, APOGEE_COLOR),
            ("mean perigee", 1, PERIGEE_COLOR),
        ] {
            let points = samples
                .iter()
                .map(|s| (s.0, if column == 1 { s.1 } else { s.2 }));
            chart
                .draw_series(LineSeries::new(points, color.stroke_width(2)))
                .map_err(plot_error)?;
            legend.push((label.to_string(), Mark::Line(color)));
        }
        self.draw_burns(&mut chart, burns, (h0, h1))?;
        if !burns.is_empty() {
            legend.push(("burn (centre)".to_string(), Mark::Dashed(BURN_COLOR)));
        }
        draw_legend(&legend_area, &legend)
    }

    /// Each burn inside the window dashed across the altitude range `h`, labelled at
    /// one of two alternating heights when the panel carries labels.
    fn draw_burns(
        &self,
        chart: &mut ChartContext<
            SVGBackend,
            Cartesian2d<
                plotters::coord::types::RangedCoordf64,
                plotters::coord::types::RangedCoordf64,
            >,
        >,
        burns: &[BurnMark],
        h: (f64, f64),
    ) -> Result<()> {
        let (h0, h1) = h;
        let k = self.x_per_day;
        let font = ("sans-serif", 15).into_font().color(&BLACK);
        for (i, b) in burns.iter().filter(|b| self.inside(b.day)).enumerate() {
            let t = b.day * k;
            chart
                .draw_series(DashedLineSeries::new(
                    [(t, h0), (t, h1)],
                    4,
                    4,
                    BURN_COLOR.stroke_width(1),
                ))
                .map_err(plot_error)?;
            if self.labels {
                // Labels alternate between two heights so neighbours do not collide.
                let y = h1 - (h1 - h0) * if i % 2 == 0 { 0.04 } else { 0.10 };
                chart
                    .draw_series(std::iter::once(Text::new(
                        b.label.clone(),
                        (t, y),
                        font.clone(),
                    )))
                    .map_err(plot_error)?;
            }
        }
        Ok(())
    }
}

/// A tick label in the fewest decimals that hold the tick's value to a millionth of
/// the axis `span` (ticks sit on round values: 0.2, 1, 1500), and zero written `0`,
/// never `-0.0`.
pub fn tick_label(v: f64, span: f64) -> String {
    let tolerance = (span.abs() * 1e-6).max(f64::MIN_POSITIVE);
    let decimals = (0..=12)
        .find(|d| {
            let scale = 10f64.powi(*d);
            ((v * scale).round() / scale - v).abs() <= tolerance
        })
        .unwrap_or(12) as usize;
    let text = format!("{v:.decimals$}");
    if text.parse::<f64>() == Ok(0.0) {
        "0".into()
    } else {
        text
    }
}

/// One deorbit burn on [`deorbit_svg`]: ignition and cut-off (hours from the start
/// orbit's epoch), the mean perigee and apogee after it and its goal perigee, km.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeorbitStep {
    /// Ignition, hours.
    pub ignition_h: f64,
    /// Cut-off, hours.
    pub cutoff_h: f64,
    /// Mean perigee altitude after, km.
    pub perigee_km: f64,
    /// Mean apogee altitude after, km.
    pub apogee_km: f64,
    /// Goal mean perigee altitude, km.
    pub goal_perigee_km: f64,
}

/// The deorbit of the end of life: mean perigee and apogee altitude (km) as steps,
/// held between burns and changed across each (from ignition to cut-off), against
/// hours from the start orbit `start_km` = (perigee, apogee); each burn's goal
/// perigee a dot at its cut-off.
pub fn deorbit_svg(title: &str, start_km: (f64, f64), steps: &[DeorbitStep]) -> Result<String> {
    let (mut x, mut perigee, mut apogee) = (vec![0.0], vec![start_km.0], vec![start_km.1]);
    for s in steps {
        x.extend([s.ignition_h, s.cutoff_h]);
        perigee.extend([*perigee.last().unwrap_or(&start_km.0), s.perigee_km]);
        apogee.extend([*apogee.last().unwrap_or(&start_km.1), s.apogee_km]);
    }
    let series = [
        Series {
            label: "mean apogee".into(),
            x: x.clone(),
            y: apogee,
            style: SeriesStyle::Line,
        },
        Series {
            label: "mean perigee".into(),
            x,
            y: perigee,
            style: SeriesStyle::Line,
        },
        Series {
            label: "goal perigee of each burn".into(),
            x: steps.iter().map(|s| s.cutoff_h).collect(),
            y: steps.iter().map(|s| s.goal_perigee_km).collect(),
            style: SeriesStyle::Scatter,
        },
    ];
    xy_plot_svg(
        title,
        "time from the end-of-life start orbit (hours)",
        "altitude (km)",
        &series,
    )
}

/// Objective (top, linear) and maximum constraint violation (bottom, log) per
/// iteration (numbered from 1, as in the iteration log). Violations <= 0 are drawn at [`VIOLATION_FLOOR`].
pub fn convergence_svg(title: &str, objective: &[f64], max_violation: &[f64]) -> Result<String> {
    check("objective", objective, objective.len())?;
    check("max_violation", max_violation, objective.len())?;
    let violation: Vec<f64> = max_violation
        .iter()
        .map(|v| v.max(VIOLATION_FLOOR))
        .collect();
    let n = objective.len();
    if n == 0 {
        return Err(ApsisError::invalid(
            "plot",
            "objective",
            "empty",
            "needs at least one iteration",
        ));
    }
    // Iterations are numbered from 1, as in the iteration log.
    let (i0, i1) = padded_range([1.0, n as f64].into_iter())?;
    let (f0, f1) = padded_range(objective.iter().copied())?;
    let (v_min, v_max) = violation
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| {
            (lo.min(*v), hi.max(*v))
        });
    // A decade of room on each side keeps the end points off the frame.
    let (v0, v1) = (v_min / 10.0, v_max * 10.0);
    render_svg(|root| {
        let root = root.titled(title, ("sans-serif", 22)).map_err(plot_error)?;
        let (upper, lower) = root.split_vertically(SIZE_PX.1 / 2 - 20);
        draw_objective_panel(&upper, (i0, i1), (f0, f1), objective)?;
        draw_violation_panel(&lower, (i0, i1), (v0, v1), &violation)
    })
}

/// The upper panel of [`convergence_svg`]: the objective per iteration, a line with
/// a dot at each iteration, on the iteration range `i` and the objective range `f`.
fn draw_objective_panel(
    upper: &DrawingArea<SVGBackend, Shift>,
    i: (f64, f64),
    f: (f64, f64),
    objective: &[f64],
) -> Result<()> {
    let ((i0, i1), (f0, f1), n) = (i, f, objective.len());
    let mut top = ChartBuilder::on(upper)
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(75)
        .build_cartesian_2d(i0..i1, f0..f1)
        .map_err(plot_error)?;
    top.configure_mesh()
        .y_desc("objective")
        .x_label_formatter(&integer_label)
        .light_line_style(WHITE.mix(0.0))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .draw()
        .map_err(plot_error)?;
    let points = || (1..=n).map(|i| i as f64);
    top.draw_series(LineSeries::new(
        points().zip(objective.iter().copied()),
        PERIGEE_COLOR.stroke_width(2),
    ))
    .map_err(plot_error)?;
    top.draw_series(
        points()
            .zip(objective.iter().copied())
            .map(|p| Circle::new(p, 3, PERIGEE_COLOR.filled())),
    )
    .map_err(plot_error)?;
    Ok(())
}

/// The lower panel of [`convergence_svg`]: the maximum violation per iteration (already
/// floored at [`VIOLATION_FLOOR`]) on a log axis over `v`, a line with a dot each.
fn draw_violation_panel(
    lower: &DrawingArea<SVGBackend, Shift>,
    i: (f64, f64),
    v: (f64, f64),
    violation: &[f64],
) -> Result<()> {
    let ((i0, i1), (v0, v1), n) = (i, v, violation.len());
    let points = || (1..=n).map(|i| i as f64);
    let mut bottom = ChartBuilder::on(lower)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(75)
        .build_cartesian_2d(i0..i1, (v0..v1).log_scale())
        .map_err(plot_error)?;
    bottom
        .configure_mesh()
        .x_desc("iteration")
        .x_label_formatter(&integer_label)
        .y_desc("max violation")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .light_line_style(WHITE.mix(0.0))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .draw()
        .map_err(plot_error)?;
    bottom
        .draw_series(LineSeries::new(
            points().zip(violation.iter().copied()),
            APOGEE_COLOR.stroke_width(2),
        ))
        .map_err(plot_error)?;
    bottom
        .draw_series(
            points()
                .zip(violation.iter().copied())
                .map(|p| Circle::new(p, 3, APOGEE_COLOR.filled())),
        )
        .map_err(plot_error)?;
    Ok(())
}

/// Iteration numbers only at whole values.
fn integer_label(v: &f64) -> String {
    if v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        String::new()
    }
}

/// Palette of [`xy_plot_svg`] (Tableau 10).
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// Generic x-y plot of lines and scatter series with a legend.
pub fn xy_plot_svg(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> Result<String> {
    for s in series {
        check(&format!("{}.x", s.label), &s.x, s.x.len())?;
        check(&format!("{}.y", s.label), &s.y, s.x.len())?;
    }
    let thinned: Vec<Series> = series
        .iter()
        .map(|s| Series {
            label: s.label.clone(),
            x: thin(&s.x),
            y: thin(&s.y),
            style: s.style,
        })
        .collect();
    let series = &thinned[..];
    let (x0, x1) = padded_range(series.iter().flat_map(|s| s.x.iter().copied()))?;
    let (y0, y1) = padded_range(series.iter().flat_map(|s| s.y.iter().copied()))?;
    render_svg(|root| {
        let (plot_area, legend_area) = split_legend(root);
        let mut chart = ChartBuilder::on(&plot_area)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .light_line_style(WHITE.mix(0.0))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .x_label_formatter(&|v| tick_label(*v, x1 - x0))
            .y_label_formatter(&|v| tick_label(*v, y1 - y0))
            .draw()
            .map_err(plot_error)?;
        let mut legend = Vec::new();
        for (i, s) in series.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let points = s.x.iter().copied().zip(s.y.iter().copied());
            match s.style {
                SeriesStyle::Line => {
                    chart
                        .draw_series(LineSeries::new(points, color.stroke_width(2)))
                        .map_err(plot_error)?;
                    legend.push((s.label.clone(), Mark::Line(color)));
                }
                SeriesStyle::Scatter => {
                    chart
                        .draw_series(points.map(|p| Circle::new(p, 3, color.filled())))
                        .map_err(plot_error)?;
                    legend.push((s.label.clone(), Mark::Dot(color)));
                }
            }
        }
        draw_legend(&legend_area, &legend)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panel_frame_keeps_the_window_in_axis_units() {
        // The burns' window (days 1 to 2) in hours: the time range is the window
        // times 24, only the sample inside it is kept, and the altitude range is its
        // perigee to apogee padded by 5 % of the spread (5 km) each side.
        let panel = AltitudePanel {
            title: "",
            x_desc: "",
            x_per_day: 24.0,
            window_days: Some((1.0, 2.0)),
            labels: true,
        };
        let burns = [BurnMark {
            day: 1.5,
            label: "1 PR".into(),
        }];
        let f = panel
            .frame(
                &[0.5, 1.5, 2.5],
                &[400.0, 410.0, 420.0],
                &[500.0, 510.0, 520.0],
                &burns,
            )
            .unwrap();
        assert_eq!(f.samples, vec![(36.0, 410.0, 510.0)]);
        assert_eq!(f.t, (24.0, 48.0));
        assert_eq!(f.h, (405.0, 515.0));
        // The whole run (days): the time range spans the samples and the burns,
        // padded by 5 % of 0 to 3 days.
        let whole = AltitudePanel {
            window_days: None,
            x_per_day: 1.0,
            ..panel
        };
        let burns = [BurnMark {
            day: 3.0,
            label: String::new(),
        }];
        let f = whole
            .frame(&[0.0, 1.0, 2.0], &[400.0; 3], &[500.0; 3], &burns)
            .unwrap();
        assert_eq!(f.samples.len(), 3);
        assert!((f.t.0 + 0.15).abs() < 1e-12 && (f.t.1 - 3.15).abs() < 1e-12);
    }

    /// Check that an SVG document is well formed as XML: every tag is closed in
    /// order, quotes are balanced, and there is one root `<svg>`.
    fn assert_well_formed(svg: &str) {
        let mut stack: Vec<String> = Vec::new();
        let mut rest = svg;
        let mut roots = 0;
        while let Some(open) = rest.find('<') {
            rest = &rest[open + 1..];
            // Find the end of the tag outside quoted attribute values.
            let mut quote = None;
            let end = rest
                .char_indices()
                .find(|&(_, c)| match quote {
                    Some(q) if c == q => {
                        quote = None;
                        false
                    }
                    Some(_) => false,
                    None if c == '"' || c == '\'' => {
                        quote = Some(c);
                        false
                    }
                    None => c == '>',
                })
                .map(|(i, _)| i)
                .expect("unterminated tag");
            let tag = &rest[..end];
            rest = &rest[end + 1..];
            if tag.starts_with('?') || tag.starts_with('!') {
                continue;
            }
            if let Some(name) = tag.strip_prefix('/') {
                assert_eq!(
                    stack.pop().as_deref(),
                    Some(name.trim()),
                    "mismatched </{name}>"
                );
                continue;
            }
            let name = tag
                .split_whitespace()
                .next()
                .unwrap_or("")
                .trim_end_matches('/')
                .to_string();
            if stack.is_empty() {
                assert_eq!(name, "svg");
                roots += 1;
            }
            if !tag.ends_with('/') {
                stack.push(name);
            }
        }
        assert!(stack.is_empty(), "unclosed {stack:?}");
        assert_eq!(roots, 1);
    }

    /// A campaign-like history: 10 days, 3 burns raising perigee from 506 km.
    fn history() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..=200).map(|i| i as f64 * 0.05).collect();
        let perigee = t
            .iter()
            .map(|d| 506.0 + 20.0 * (d / 10.0) + 2.0 * (6.0 * d).sin())
            .collect();
        let apogee = t.iter().map(|d| 526.0 + 37.0 * (d / 10.0)).collect();
        (t, perigee, apogee)
    }

    #[test]
    fn altitude_history_is_well_formed_and_labelled() {
        let (t, p, a) = history();
        let band = AltitudeBand {
            low_km: 450.0,
            high_km: 575.0,
        };
        let svg = altitude_history_svg(
            "Fermi orbit raise",
            &t,
            &p,
            &a,
            Some(band),
            &[1.0, 4.5, 8.0],
        )
        .unwrap();
        assert_well_formed(&svg);
        for text in [
            "Fermi orbit raise",
            "time (days)",
            "altitude (km)",
            "perigee",
            "apogee",
            "burn",
            "science band",
            "band minimum 450 km",
            "band maximum 575 km",
        ] {
            assert!(svg.contains(text), "{text} missing");
        }
        // The band's minimum and maximum are drawn in two different colours.
        let upper = svg.to_uppercase();
        assert!(upper.contains("#FF7F0E") && upper.contains("#9467BD"));
        // Two polylines (perigee, apogee), the shaded band rectangle with opacity.
        assert!(svg.matches("<polyline").count() >= 2);
        assert!(svg.contains("opacity=\"0.1\""));
    }

    #[test]
    fn convergence_plot_uses_a_log_axis_for_the_violation() {
        let objective = [30.0, 26.0, 24.5, 24.1, 24.03, 24.026];
        let violation = [1.0, 1e-2, 1e-4, 1e-7, 1e-10, 0.0];
        let svg = convergence_svg("SCP convergence", &objective, &violation).unwrap();
        assert_well_formed(&svg);
        // Log axis labels span the decades down to the floor's neighbourhood.
        assert!(svg.contains("1e0") || svg.contains("1e1"));
        assert!(svg.contains("1e-10") || svg.contains("1e-9"));
        assert!(svg.contains("max violation") && svg.contains("objective"));
    }

    #[test]
    fn generic_plot_draws_lines_and_points() {
        let series = [
            Series {
                label: "model".into(),
                x: vec![0.0, 1.0, 2.0],
                y: vec![0.0, 1.0, 4.0],
                style: SeriesStyle::Line,
            },
            Series {
                label: "GMAT".into(),
                x: vec![0.0, 1.0, 2.0],
                y: vec![0.1, 0.9, 4.1],
                style: SeriesStyle::Scatter,
            },
        ];
        let svg = xy_plot_svg("check", "x", "y", &series).unwrap();
        assert_well_formed(&svg);
        assert!(svg.matches("<circle").count() >= 3);
    }

    /// Issue 28 item 9: a campaign's burns, an hour apart on a run of days, get a
    /// panel of their own in hours with each burn labelled, and ticks never read
    /// "-0.0".
    #[test]
    fn campaign_altitude_plot_has_a_burn_window_panel() {
        let (t, p, a) = history();
        let burns: Vec<BurnMark> = [0.03, 0.09, 0.15]
            .iter()
            .enumerate()
            .map(|(i, d)| BurnMark {
                day: *d,
                label: format!("{} PR", i + 1),
            })
            .collect();
        let band = AltitudeBand {
            low_km: 450.0,
            high_km: 575.0,
        };
        let svg = campaign_altitude_svg("Campaign", &t, &p, &a, Some(band), &burns).unwrap();
        assert_well_formed(&svg);
        for label in [
            "The burns (hours from the start)",
            "time (hours)",
            "time (days)",
            "1 PR",
            "2 PR",
            "3 PR",
        ] {
            assert!(svg.contains(label), "{label}");
        }
        // Tick labels: the decimals of the axis step, zero as "0".
        assert_eq!(tick_label(-1e-12, 2.0), "0");
        assert_eq!(tick_label(-1e-9, 2.0), "0");
        assert_eq!(tick_label(1.25, 2.0), "1.25");
        assert_eq!(tick_label(0.2 + 1e-15, 1.3), "0.2");
        assert_eq!(tick_label(1500.0, 5000.0), "1500");
        assert_eq!(tick_label(-0.0, 0.001), "0");
        // Without burns, the second panel is left empty, not an error.
        assert!(campaign_altitude_svg("Campaign", &t, &p, &a, None, &[]).is_ok());
    }

    #[test]
    fn deorbit_plot_marks_each_goal() {
        let steps: Vec<DeorbitStep> = [
            (1.0, 350.0, 551.8),
            (7.3, 250.0, 550.3),
            (13.4, 150.0, 548.4),
            (19.5, 50.0, 540.1),
        ]
        .iter()
        .map(|&(t, p, a)| DeorbitStep {
            ignition_h: t - 0.3,
            cutoff_h: t,
            perigee_km: p,
            apogee_km: a,
            goal_perigee_km: p,
        })
        .collect();
        let svg = deorbit_svg("Deorbit", (562.2, 563.6), &steps).unwrap();
        assert_well_formed(&svg);
        assert!(svg.contains("goal perigee of each burn") && svg.contains("mean apogee"));
        // One dot per goal (plotters writes a <circle> for each), plus the legend's.
        assert_eq!(svg.matches("<circle").count(), 4 + 1);
        let bad = DeorbitStep {
            perigee_km: f64::NAN,
            ..steps[0]
        };
        assert!(deorbit_svg("D", (562.2, 563.6), &[bad]).is_err());
    }

    #[test]
    fn bad_input_is_an_error() {
        let (t, p, a) = history();
        assert!(
            altitude_history_svg("x", &t, &p[1..], &a, None, &[]).is_err(),
            "length"
        );
        let mut bad = p.clone();
        bad[3] = f64::NAN;
        assert!(
            altitude_history_svg("x", &t, &bad, &a, None, &[]).is_err(),
            "NaN"
        );
        let band = AltitudeBand {
            low_km: 575.0,
            high_km: 450.0,
        };
        assert!(
            altitude_history_svg("x", &t, &p, &a, Some(band), &[]).is_err(),
            "band"
        );
        assert!(
            altitude_history_svg("x", &[], &[], &[], None, &[]).is_err(),
            "empty"
        );
        assert!(convergence_svg("x", &[], &[]).is_err(), "empty");
        assert!(xy_plot_svg("x", "x", "y", &[]).is_err(), "no series");
    }

    /// Writes the three plots to $APSIS_PLOT_DIR for a look (run by hand:
    /// `APSIS_PLOT_DIR=/tmp/plots cargo test --lib plot::tests::write_samples -- --ignored`).
    #[test]
    #[ignore]
    fn write_samples() {
        let dir = std::path::PathBuf::from(std::env::var("APSIS_PLOT_DIR").unwrap());
        let (t, p, a) = history();
        let band = AltitudeBand {
            low_km: 450.0,
            high_km: 575.0,
        };
        let svg = altitude_history_svg(
            "Fermi orbit raise",
            &t,
            &p,
            &a,
            Some(band),
            &[1.0, 4.5, 8.0],
        )
        .unwrap();
        std::fs::write(dir.join("altitude.svg"), svg).unwrap();
        let svg = convergence_svg(
            "SCP convergence",
            &[30.0, 26.0, 24.5, 24.1, 24.03, 24.026],
            &[1.0, 1e-2, 1e-4, 1e-7, 1e-10, 0.0],
        )
        .unwrap();
        std::fs::write(dir.join("convergence.svg"), svg).unwrap();
    }
}
