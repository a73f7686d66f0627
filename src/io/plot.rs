//! SVG plots for reports, drawn with `plotters` into a `String` (no files, no
//! fonts needed: the SVG names a generic `sans-serif` family and the viewer
//! renders it).
//!
//! - [`altitude_history_svg`]: perigee and apogee altitude (km) against time (days)
//!   with the science altitude band shaded, its minimum and maximum dashed in two
//!   colours (the paper's 450-575 km, Section 2.3) and a dashed vertical marker at
//!   each burn. Every plot keeps its legend in a column to the right of the data.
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
    let (time_days, perigee_km, apogee_km) = (&thin(time_days)[..], &thin(perigee_km)[..], &thin(apogee_km)[..]);
    if let Some(b) = band {
        if !(b.low_km.is_finite() && b.high_km.is_finite() && b.low_km < b.high_km) {
            return Err(ApsisError::invalid(
                "plot",
                "band",
                format!("{} to {} km", b.low_km, b.high_km),
                "needs finite edges, low < high",
            ));
        }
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
            for (edge, name, color) in [
                (b.high_km, "band maximum", BAND_MAX_COLOR),
                (b.low_km, "band minimum", BAND_MIN_COLOR),
            ] {
                chart
                    .draw_series(DashedLineSeries::new(
                        [(t0, edge), (t1, edge)],
                        8,
                        5,
                        color.stroke_width(2),
                    ))
                    .map_err(plot_error)?;
                legend.push((format!("{name} {edge} km"), Mark::Dashed(color)));
            }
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
        draw_legend(&legend_area, &legend)
    })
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
        let mut top = ChartBuilder::on(&upper)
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
        let mut bottom = ChartBuilder::on(&lower)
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
    })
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
