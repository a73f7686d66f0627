//! SVG plots of Monte Carlo results (plotters, SVG backend): a histogram of a scalar
//! outcome, SMA against eccentricity (the paper's Figure 4), and RIC component
//! scatter plots (Figure 5). Each function renders to a string and writes the file
//! atomically, so a failed plot never leaves a partial file.
//!
//! Made to be read embedded in a report page at about two thirds of their size:
//! counts on integer ticks, a histogram's legend in head room above the tallest bar
//! and on the side away from it, fonts sized for the scaled-down RIC figure, RIC
//! velocities in m/s, and tick labels with the decimals their axis needs (never
//! `-0.0`, [`super::plot::tick_label`]).

use std::ops::Range;
use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::plot::tick_label;
use crate::files::atomic::write_atomic_str;
use crate::mc::stats::{summarize, RicOffset};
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
    let (width, counts) = bin_counts(values, &x_range, bins);
    let peak = counts.iter().copied().max().unwrap_or(1).max(1);
    // Head room for the legend: the bars use the lower 70 % of the height, the legend
    // (two or three lines at the top) the rest, on the side away from the peak bar.
    let y_max = f64::from(peak) / 0.7;
    let legend_at = legend_side(&counts, peak);
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 28))
            .margin(15)
            .x_label_area_size(55)
            .y_label_area_size(75)
            .build_cartesian_2d(x_range.clone(), 0.0..y_max)
            .map_err(|e| plot_err(path, e))?;
        let span = x_range.end - x_range.start;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("trials")
            .label_style(("sans-serif", 20))
            .axis_desc_style(("sans-serif", 22))
            .x_label_formatter(&|v| tick_label(*v, span))
            .y_label_formatter(&|v| count_tick(*v))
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
        let std = crate::mc::stats::std_dev(values).unwrap_or(0.0);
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
            draw_marker(&mut chart, path, &m, &x_range, y_max)?;
        }
        chart
            .configure_series_labels()
            .position(legend_at)
            .label_font(("sans-serif", 20))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| plot_err(path, e))?;
        root.present().map_err(|e| plot_err(path, e))?;
    }
    write_atomic_str(path, &svg)
}

/// Draw a histogram's marker: a solid black line at its value, named in the legend
/// (drawn invisibly, and named as off scale, outside `x_range`: [`marker_line`]).
fn draw_marker(
    chart: &mut ChartContext<'_, SVGBackend<'_>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    path: &Path,
    m: &Marker<'_>,
    x_range: &Range<f64>,
    y_max: f64,
) -> Result<()> {
    let (on_scale, at, label) = marker_line(m, x_range);
    let style = if on_scale {
        BLACK.stroke_width(2)
    } else {
        BLACK.mix(0.0).stroke_width(0)
    };
    chart
        .draw_series(LineSeries::new([(at, 0.0), (at, y_max)], style))
        .map_err(|e| plot_err(path, e))?
        .label(label)
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    Ok(())
}

/// The bin width of `bins` equal bins over `x_range`, and each bin's count of
/// `values` (a value on the upper edge counts in the last bin).
fn bin_counts(values: &[f64], x_range: &Range<f64>, bins: usize) -> (f64, Vec<u32>) {
    let width = (x_range.end - x_range.start) / bins as f64;
    let mut counts = vec![0u32; bins];
    for v in values {
        let k = (((v - x_range.start) / width) as usize).min(bins - 1);
        counts[k] += 1;
    }
    (width, counts)
}

/// The legend's corner: the side away from the first bin holding the `peak` count.
fn legend_side(counts: &[u32], peak: u32) -> SeriesLabelPosition {
    let peak_bin = counts.iter().position(|c| *c == peak).unwrap_or(0);
    if 2 * peak_bin < counts.len() {
        SeriesLabelPosition::UpperRight
    } else {
        SeriesLabelPosition::UpperLeft
    }
}

/// A count axis tick's label: counts are whole numbers, so a tick between two is left
/// unlabelled.
fn count_tick(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{:.0}", v.round())
    } else {
        String::new()
    }
}

/// Where a marker's line goes and its legend text: `(on scale, x, label)`; a marker
/// outside `x_range` is drawn invisibly at its start and named as off scale, with
/// its side.
fn marker_line(m: &Marker<'_>, x_range: &Range<f64>) -> (bool, f64, String) {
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
    (on_scale, at, label)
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
    let (xs, ys) = (xr.end - xr.start, yr.end - yr.start);
    // Sizes for a figure shown at about two thirds of its width (module docs).
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 32))
        .margin(14)
        .x_label_area_size(72)
        .y_label_area_size(125)
        .build_cartesian_2d(xr, yr)
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc(labels.0)
        .y_desc(labels.1)
        .label_style(("sans-serif", 28))
        .axis_desc_style(("sans-serif", 30))
        .x_labels(4)
        .y_labels(5)
        .x_label_formatter(&|v| tick_label(*v, xs))
        .y_label_formatter(&|v| tick_label(*v, ys))
        .draw()
        .map_err(|e| plot_err(path, e))?;
    chart
        .draw_series(
            points
                .iter()
                .map(|&(x, y)| Circle::new((x, y), 3, BLUE.mix(0.6).filled())),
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
/// R-I, R-C, I-C (m/s: the offsets are metres per second) on the bottom row, from
/// `(dr_ric_km, dv_ric_kms)` offsets.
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
            .titled(title, ("sans-serif", 30))
            .map_err(|e| plot_err(path, e))?;
        let panels = root.split_evenly((2, 3));
        for (k, panel) in panels.iter().enumerate() {
            let (a, b, la, lb) = PAIRS[k % 3];
            let velocity = k >= 3;
            let points: Vec<(f64, f64)> = offsets
                .iter()
                .map(|(r, v)| {
                    if velocity {
                        // km/s to m/s.
                        (1e3 * v[a], 1e3 * v[b])
                    } else {
                        (r[a], r[b])
                    }
                })
                .collect();
            let unit = if velocity { "m/s" } else { "km" };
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

    /// Ten values 0.5, 1.5, ..., 9.5 over [0, 10) in 5 bins of width 2 fall two per
    /// bin; a value on the upper edge (10) goes into the last bin.
    #[test]
    fn bins_count_by_hand() {
        let mut v: Vec<f64> = (0..10).map(|k| k as f64 + 0.5).collect();
        let (w, c) = bin_counts(&v, &(0.0..10.0), 5);
        assert_eq!(w, 2.0);
        assert_eq!(c, vec![2, 2, 2, 2, 2]);
        v.push(10.0);
        assert_eq!(bin_counts(&v, &(0.0..10.0), 5).1, vec![2, 2, 2, 2, 3]);
        assert!(matches!(
            legend_side(&[1, 5, 1, 1], 5),
            SeriesLabelPosition::UpperRight
        ));
        assert!(matches!(
            legend_side(&[1, 1, 5, 1], 5),
            SeriesLabelPosition::UpperLeft
        ));
    }

    #[test]
    fn count_ticks_and_off_scale_markers() {
        assert_eq!(count_tick(3.0), "3");
        assert_eq!(count_tick(2.5), "");
        let m = Marker {
            value: 12.0,
            label: "goal",
        };
        assert_eq!(
            marker_line(&m, &(0.0..10.0)),
            (false, 0.0, "goal (off scale, right)".to_string())
        );
        let m = Marker {
            value: 4.0,
            label: "goal",
        };
        assert_eq!(
            marker_line(&m, &(0.0..10.0)),
            (true, 4.0, "goal".to_string())
        );
    }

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

    /// The numbers of `<text>` elements of an SVG (tick labels and the like).
    fn texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let body = &t[t.find('>')? + 1..];
                Some(body[..body.find("</text>")?].trim().to_string())
            })
            .collect()
    }

    /// `(x, y, width, height)` of the `<rect>` elements whose attributes contain `needle`.
    fn rects(svg: &str, needle: &str) -> Vec<(f64, f64, f64, f64)> {
        let attr = |t: &str, name: &str| -> Option<f64> {
            let i = t.find(&format!(" {name}=\""))? + name.len() + 3;
            t[i..i + t[i..].find('"')?].parse().ok()
        };
        svg.split("<rect")
            .skip(1)
            .filter_map(|t| {
                let t = &t[..t.find('>')?];
                t.contains(needle).then_some((
                    attr(t, "x")?,
                    attr(t, "y")?,
                    attr(t, "width")?,
                    attr(t, "height")?,
                ))
            })
            .collect()
    }

    /// Issue 28 item 9: the legend box never covers a bar, wherever the peak is, and
    /// the count axis is labelled in whole numbers.
    #[test]
    fn histogram_legend_clears_the_bars_and_counts_are_integers() {
        let dir = tempfile::tempdir().unwrap();
        // Peak on the left, on the right, and in the middle (a normal-like sample).
        let left: Vec<f64> = (0..300).map(|i| ((i % 17) as f64).powi(2)).collect();
        let right: Vec<f64> = left.iter().map(|v| -v).collect();
        let middle: Vec<f64> = (0..300)
            .map(|i| ((i as f64 + 0.5) / 300.0 * 6.0 - 3.0).tanh())
            .collect();
        for (name, values) in [("left", left), ("right", right), ("middle", middle)] {
            let p = dir.path().join(format!("{name}.svg"));
            let m = Marker {
                value: values[3],
                label: "target",
            };
            histogram_svg(&p, name, "x (km)", &values, 20, Some(m)).unwrap();
            let svg = std::fs::read_to_string(&p).unwrap();
            // Bars are the half-transparent blue rectangles; the legend box the
            // white one with a border (plotters' SVG attributes).
            let bars = rects(&svg, "opacity=\"0.5\" fill=\"#0000FF\"");
            assert_eq!(bars.len(), 20, "{name}");
            let legend: Vec<_> = rects(&svg, "opacity=\"0.85\" fill=\"#FFFFFF\"");
            assert_eq!(legend.len(), 1, "{name}: one legend box");
            let (lx, ly, lw, lh) = legend[0];
            for (bx, by, bw, bh) in &bars {
                let overlaps = bx < &(lx + lw) && lx < bx + bw && by < &(ly + lh) && ly < by + bh;
                assert!(
                    !overlaps,
                    "{name}: the legend {:?} covers a bar {:?}",
                    legend[0],
                    (bx, by, bw, bh)
                );
            }
            // Every tick label of the count axis is a whole number ("100", not "100.0").
            let labels = texts(&svg);
            assert!(labels.iter().any(|t| t == "0"), "{name}: {labels:?}");
            assert!(
                !labels.iter().any(|t| t.ends_with(".0")),
                "{name}: {labels:?}"
            );
        }
    }

    /// Issue 28 item 9: the RIC figure gives velocities in m/s, no tick reads "-0.0"
    /// or "-0", and its fonts stay readable at the page's scale: the 1500 px figure is
    /// shown about 1000 px wide, so its smallest text, at least 18 px in the SVG, reads
    /// as 12 px (plotters writes a font of size n as n / 1.55 px).
    #[test]
    fn ric_figure_in_m_s_without_negative_zero() {
        let dir = tempfile::tempdir().unwrap();
        // Offsets symmetric about zero, where "-0.0" ticks appeared.
        let offs: Vec<_> = (0..60)
            .map(|i| {
                let x = (i as f64 - 29.5) / 10.0;
                (
                    Vector3::new(0.1 * x, 30.0 * x, -0.05 * x),
                    Vector3::new(1e-4 * x, -2e-4 * x, 5e-5 * x),
                )
            })
            .collect();
        let r = dir.path().join("r.svg");
        ric_scatter_svg(&r, "RIC", &offs).unwrap();
        let svg = std::fs::read_to_string(&r).unwrap();
        let labels = texts(&svg);
        assert!(labels.iter().any(|t| t.contains("(m/s)")), "{labels:?}");
        assert!(!labels.iter().any(|t| t.contains("km/s")), "{labels:?}");
        assert!(
            !labels
                .iter()
                .any(|t| t == "-0.0" || t == "-0" || t == "-0.00"),
            "{labels:?}"
        );
        assert!(
            labels.iter().any(|t| t == "0"),
            "zero is labelled: {labels:?}"
        );
        // The smallest font in the figure.
        let smallest = svg
            .split("font-size=\"")
            .skip(1)
            .filter_map(|t| t[..t.find('"')?].parse::<f64>().ok())
            .fold(f64::INFINITY, f64::min);
        assert!(smallest >= 18.0, "smallest font {smallest} px");
    }
}
