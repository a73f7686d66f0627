//! SVG plots of Monte Carlo results (plotters, SVG backend): a histogram of a scalar
//! outcome, SMA against eccentricity (the paper's Figure 4), and RIC component
//! scatter plots (Figure 5). Each function renders to a string and writes the file
//! atomically, so a failed plot never leaves a partial file.

use std::ops::Range;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::stats::{summarize, RicOffset};
use crate::io::atomic::write_atomic_str;
use crate::{ApsisError, Result};

/// Size of a single plot, pixels.
const SIZE: (u32, u32) = (800, 600);
/// Size of the 2x3 RIC panel figure, pixels.
const RIC_SIZE: (u32, u32) = (1500, 900);

fn plot_err(path: &Path, e: impl std::fmt::Display) -> ApsisError {
    ApsisError::Model {
        model: format!("plot {}", path.display()),
        reason: e.to_string(),
    }
}

/// A range covering `values` with 5 % margins (and a unit-free width for a constant).
fn padded_range(values: impl Iterator<Item = f64> + Clone) -> Range<f64> {
    let lo = values.clone().fold(f64::INFINITY, f64::min);
    let hi = values.fold(f64::NEG_INFINITY, f64::max);
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else {
        0.5 * lo.abs().max(1e-12)
    };
    (lo - pad)..(hi + pad)
}

/// "m +- s" with the decimals that show three significant digits of `s`.
fn mean_and_sigma(mean: f64, sigma: f64) -> String {
    let decimals = if sigma > 0.0 {
        (2.0 - sigma.log10().floor()).clamp(0.0, 12.0) as usize
    } else {
        3
    };
    format!("{mean:.decimals$} +- {sigma:.decimals$} (1-sigma)")
}

fn check_finite(what: &str, values: &[f64]) -> Result<()> {
    summarize(what, values).map(|_| ())
}

/// A reference value marked on a histogram: a goal, a required level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker<'a> {
    /// Where, in the plotted unit.
    pub value: f64,
    /// What it is, for the legend (for example "target 6917 km").
    pub label: &'a str,
}

/// Histogram of `values` with `bins` equal bins. A dashed red line marks the mean and
/// a solid black line the `marker` (a target, a required level), both named in the
/// legend; a marker outside the data's range is named in the legend as off scale
/// rather than squeezing the bars.
pub fn histogram_svg(
    path: &Path,
    title: &str,
    x_label: &str,
    values: &[f64],
    bins: usize,
    marker: Option<Marker<'_>>,
) -> Result<()> {
    check_finite(title, values)?;
    if bins == 0 {
        return Err(ApsisError::invalid(title, "bins", 0, "must be >= 1"));
    }
    let x_range = padded_range(values.iter().copied());
    let width = (x_range.end - x_range.start) / bins as f64;
    let mut counts = vec![0u32; bins];
    for v in values {
        let k = (((v - x_range.start) / width) as usize).min(bins - 1);
        counts[k] += 1;
    }
    let y_max = f64::from(counts.iter().copied().max().unwrap_or(1)) * 1.1;
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x_range.clone(), 0.0..y_max)
            .map_err(|e| plot_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("trials")
            .draw()
            .map_err(|e| plot_err(path, e))?;
        chart
            .draw_series(counts.iter().enumerate().map(|(k, &c)| {
                let x0 = x_range.start + k as f64 * width;
                Rectangle::new(
                    [(x0, 0.0), (x0 + width, f64::from(c))],
                    BLUE.mix(0.5).filled(),
                )
            }))
            .map_err(|e| plot_err(path, e))?;
        let std = super::stats::std_dev(values).unwrap_or(0.0);
        chart
            .draw_series(DashedLineSeries::new(
                [(mean, 0.0), (mean, y_max)],
                6,
                4,
                RED.stroke_width(2),
            ))
            .map_err(|e| plot_err(path, e))?
            .label(format!(
                "mean {}, {} trials",
                mean_and_sigma(mean, std),
                values.len()
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        if let Some(m) = marker {
            let on_scale = x_range.contains(&m.value);
            let at = if on_scale { m.value } else { x_range.start };
            let label = if on_scale {
                m.label.to_string()
            } else {
                let side = if m.value < x_range.start {
                    "left"
                } else {
                    "right"
                };
                format!("{} (off scale, {side})", m.label)
            };
            let style = if on_scale {
                BLACK.stroke_width(2)
            } else {
                BLACK.mix(0.0).stroke_width(0)
            };
            chart
                .draw_series(LineSeries::new([(at, 0.0), (at, y_max)], style))
                .map_err(|e| plot_err(path, e))?
                .label(label)
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| plot_err(path, e))?;
        root.present().map_err(|e| plot_err(path, e))?;
    }
    write_atomic_str(path, &svg)
}

fn scatter_on(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    path: &Path,
    title: &str,
    labels: (&str, &str),
    points: &[(f64, f64)],
) -> Result<()> {
    let xr = padded_range(points.iter().map(|p| p.0));
    let yr = padded_range(points.iter().map(|p| p.1));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(xr, yr)
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc(labels.0)
        .y_desc(labels.1)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    chart
        .draw_series(
            points
                .iter()
                .map(|&(x, y)| Circle::new((x, y), 2, BLUE.mix(0.6).filled())),
        )
        .map_err(|e| plot_err(path, e))?;
    Ok(())
}

/// Scatter of osculating (or mean) SMA against eccentricity, one point per trial.
pub fn sma_ecc_scatter_svg(path: &Path, title: &str, sma_km: &[f64], ecc: &[f64]) -> Result<()> {
    check_finite("sma_km", sma_km)?;
    check_finite("ecc", ecc)?;
    if sma_km.len() != ecc.len() {
        return Err(ApsisError::invalid(
            title,
            "ecc",
            ecc.len(),
            format!("needs as many values as sma_km ({})", sma_km.len()),
        ));
    }
    let points: Vec<(f64, f64)> = sma_km.iter().copied().zip(ecc.iter().copied()).collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        scatter_on(
            &root,
            path,
            title,
            ("semi-major axis (km)", "eccentricity"),
            &points,
        )?;
        root.present().map_err(|e| plot_err(path, e))?;
    }
    write_atomic_str(path, &svg)
}

/// RIC dispersion figure: position R-I, R-C, I-C (km) on the top row and velocity
/// R-I, R-C, I-C (km/s) on the bottom row, from `(dr_ric_km, dv_ric_kms)` offsets.
pub fn ric_scatter_svg(path: &Path, title: &str, offsets: &[RicOffset]) -> Result<()> {
    if offsets.is_empty() {
        return Err(ApsisError::invalid(
            title,
            "offsets",
            "[]",
            "nothing to plot",
        ));
    }
    let flat: Vec<f64> = offsets
        .iter()
        .flat_map(|(r, v)| r.iter().chain(v.iter()).copied().collect::<Vec<_>>())
        .collect();
    check_finite("RIC offsets", &flat)?;
    const PAIRS: [(usize, usize, &str, &str); 3] = [
        (0, 1, "radial", "in-track"),
        (0, 2, "radial", "cross-track"),
        (1, 2, "in-track", "cross-track"),
    ];
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, RIC_SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let root = root
            .titled(title, ("sans-serif", 24))
            .map_err(|e| plot_err(path, e))?;
        let panels = root.split_evenly((2, 3));
        for (k, panel) in panels.iter().enumerate() {
            let (a, b, la, lb) = PAIRS[k % 3];
            let velocity = k >= 3;
            let points: Vec<(f64, f64)> = offsets
                .iter()
                .map(|(r, v)| {
                    let x = if velocity { v } else { r };
                    (x[a], x[b])
                })
                .collect();
            let unit = if velocity { "km/s" } else { "km" };
            let kind = if velocity { "velocity" } else { "position" };
            let xl = format!("{la} ({unit})");
            let yl = format!("{lb} ({unit})");
            scatter_on(
                panel,
                path,
                &format!("{kind}: {la} vs {lb}"),
                (&xl, &yl),
                &points,
            )?;
        }
        root.present().map_err(|e| plot_err(path, e))?;
    }
    write_atomic_str(path, &svg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn plots_are_written_as_svg() {
        let dir = tempfile::tempdir().unwrap();
        let v: Vec<f64> = (0..100).map(|i| 6920.0 + (i as f64 * 0.37).sin()).collect();
        let e: Vec<f64> = (0..100)
            .map(|i| 1.3e-3 + 1e-4 * (i as f64 * 0.11).cos())
            .collect();
        let h = dir.path().join("h.svg");
        let target = Marker {
            value: 6920.5,
            label: "target 6920.5 km",
        };
        histogram_svg(&h, "SMA", "SMA (km)", &v, 20, Some(target)).unwrap();
        let text = std::fs::read_to_string(&h).unwrap();
        assert!(text.contains("target 6920.5 km") && text.contains("mean 6920."));
        let far = Marker {
            value: 7000.0,
            label: "target 7000 km",
        };
        let h2 = dir.path().join("h2.svg");
        histogram_svg(&h2, "SMA", "SMA (km)", &v, 20, Some(far)).unwrap();
        let text = std::fs::read_to_string(&h2).unwrap();
        assert!(text.contains("target 7000 km (off scale, right)"));
        let s = dir.path().join("s.svg");
        sma_ecc_scatter_svg(&s, "SMA vs ECC", &v, &e).unwrap();
        let r = dir.path().join("r.svg");
        let offs: Vec<_> = (0..50)
            .map(|i| {
                let x = i as f64;
                (
                    Vector3::new(x, -x, 0.1 * x),
                    Vector3::new(1e-4 * x, 2e-4, 0.0),
                )
            })
            .collect();
        ric_scatter_svg(&r, "RIC", &offs).unwrap();
        for (p, circles) in [(&h, 0), (&s, 100), (&r, 300)] {
            let text = std::fs::read_to_string(p).unwrap();
            assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
            // One marker per point (plotters writes a <circle> for each).
            assert_eq!(text.matches("<circle").count(), circles, "{}", p.display());
        }
        // 20 bars plus the white background rectangle(s).
        let text = std::fs::read_to_string(&h).unwrap();
        assert!(text.matches("<rect").count() >= 20);
        assert!(histogram_svg(&h, "bad", "x", &[1.0, f64::NAN], 5, None).is_err());
    }
}
