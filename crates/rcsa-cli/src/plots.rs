//! Plots with plotters, each written as SVG and PNG: Bode magnitude/phase of a receptance at
//! chosen poses overlaid (the paper's Figure 6 kind), a colour map of |G| over frequency ×
//! position along one axis, and the dominant natural frequency and dynamic stiffness against
//! one axis. Text uses the embedded DejaVu Sans, so PNGs need no system fonts.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use rcsa_core::c64;

use crate::write::temporary_with_ext;

const SIZE: (u32, u32) = (1000, 700);
const FONT: &str = "sans-serif";

fn init_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is valid TrueType; a failure here would be a build problem.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// Renders `draw` to `<stem>.svg` and `<stem>.png` (temporary names, then renamed). Returns
/// the two paths.
fn both(
    stem: &Path,
    svg_draw: impl Fn(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>,
    png_draw: impl Fn(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
) -> Result<Vec<PathBuf>> {
    init_fonts();
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    let (svg_tmp, png_tmp) = (temporary_with_ext(&svg), temporary_with_ext(&png));
    let result = (|| -> Result<()> {
        {
            let root = SVGBackend::new(&svg_tmp, SIZE).into_drawing_area();
            svg_draw(&root)?;
            root.present().map_err(|e| anyhow!("{e:?}"))?;
        }
        {
            let root = BitMapBackend::new(&png_tmp, SIZE).into_drawing_area();
            png_draw(&root)?;
            root.present().map_err(|e| anyhow!("{e:?}"))?;
        }
        std::fs::rename(&svg_tmp, &svg).with_context(|| format!("cannot create {}", svg.display()))?;
        std::fs::rename(&png_tmp, &png).with_context(|| format!("cannot create {}", png.display()))?;
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&svg_tmp);
        let _ = std::fs::remove_file(&png_tmp);
    }
    result.with_context(|| format!("drawing {}", stem.display()))?;
    Ok(vec![svg, png])
}

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("{e:?}")
}

/// Bode plot of `curves` (label, G per line) on lines `hz`.
pub fn bode(stem: &Path, title: &str, hz: &[f64], curves: &[(String, Vec<c64>)]) -> Result<Vec<PathBuf>> {
    both(
        stem,
        |r| draw_bode(r, title, hz, curves),
        |r| draw_bode(r, title, hz, curves),
    )
}

fn draw_bode<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    hz: &[f64],
    curves: &[(String, Vec<c64>)],
) -> Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FONT, 24)).map_err(err)?;
    let halves = root.split_evenly((2, 1));
    let (f0, f1) = (hz[0], hz[hz.len() - 1]);
    let hi = curves
        .iter()
        .flat_map(|c| c.1.iter())
        .fold(0.0f64, |a, z| a.max(z.norm()));
    let lo = curves
        .iter()
        .flat_map(|c| c.1.iter())
        .map(|z| z.norm())
        .filter(|&v| v > 0.0)
        .fold(hi, f64::min)
        .max(hi * 1e-6);
    let (lo, hi) = if hi > 0.0 { (lo * 0.8, hi * 1.25) } else { (1e-12, 1e-6) };
    let mut mag = ChartBuilder::on(&halves[0])
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(f0..f1, (lo..hi).log_scale())
        .map_err(err)?;
    mag.configure_mesh()
        .x_desc("Frequency (Hz)")
        .y_desc("|G| (m/N)")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style((FONT, 16))
        .draw()
        .map_err(err)?;
    for (k, (label, g)) in curves.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        mag.draw_series(LineSeries::new(
            hz.iter().zip(g).map(|(&f, z)| (f, z.norm().clamp(lo, hi))),
            colour.stroke_width(2),
        ))
        .map_err(err)?
        .label(label.as_str())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2)));
    }
    mag.configure_series_labels()
        .label_font((FONT, 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    let mut phase = ChartBuilder::on(&halves[1])
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(f0..f1, -180.0..180.0)
        .map_err(err)?;
    phase
        .configure_mesh()
        .x_desc("Frequency (Hz)")
        .y_desc("Phase (°)")
        .label_style((FONT, 16))
        .draw()
        .map_err(err)?;
    for (k, (_, g)) in curves.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        phase
            .draw_series(LineSeries::new(
                hz.iter().zip(g).map(|(&f, z)| (f, z.arg().to_degrees())),
                colour.stroke_width(2),
            ))
            .map_err(err)?;
    }
    Ok(())
}

/// Colour map of log₁₀|G| over frequency (x) and the values of one axis (y).
pub fn colour_map(
    stem: &Path,
    title: &str,
    axis_label: &str,
    hz: &[f64],
    values: &[f64],
    magnitudes: &[Vec<f64>],
) -> Result<Vec<PathBuf>> {
    both(
        stem,
        |r| draw_map(r, title, axis_label, hz, values, magnitudes),
        |r| draw_map(r, title, axis_label, hz, values, magnitudes),
    )
}

fn draw_map<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    axis_label: &str,
    hz: &[f64],
    values: &[f64],
    magnitudes: &[Vec<f64>],
) -> Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FONT, 24)).map_err(err)?;
    let (plot, bar) = root.split_horizontally(SIZE.0 - 130);
    // Cell edges halfway between neighbouring values; at most 400 frequency bins (max per bin).
    let edges = |v: &[f64]| -> Vec<f64> {
        let n = v.len();
        let mut e = Vec::with_capacity(n + 1);
        e.push(if n > 1 { v[0] - 0.5 * (v[1] - v[0]) } else { v[0] - 0.5 });
        for i in 1..n {
            e.push(0.5 * (v[i - 1] + v[i]));
        }
        e.push(if n > 1 {
            v[n - 1] + 0.5 * (v[n - 1] - v[n - 2])
        } else {
            v[0] + 0.5
        });
        e
    };
    let bins = hz.len().div_ceil(400).max(1);
    let fb: Vec<(f64, f64)> = hz
        .chunks(bins)
        .map(|c| (c[0], *c.last().expect("non-empty chunk")))
        .collect();
    let ve = edges(values);
    let logs: Vec<Vec<f64>> = magnitudes
        .iter()
        .map(|m| {
            m.chunks(bins)
                .map(|c| c.iter().fold(0.0f64, |a, &b| a.max(b)).max(1e-300).log10())
                .collect()
        })
        .collect();
    let hi = logs.iter().flatten().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    let lo = logs
        .iter()
        .flatten()
        .fold(f64::INFINITY, |a, &b| a.min(b))
        .max(hi - 4.0);
    let span = (hi - lo).max(1e-12);
    let mut chart = ChartBuilder::on(&plot)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(hz[0]..hz[hz.len() - 1], ve[0]..ve[ve.len() - 1])
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("Frequency (Hz)")
        .y_desc(axis_label)
        .label_style((FONT, 16))
        .draw()
        .map_err(err)?;
    let fb = &fb;
    let ve = &ve;
    let cells = logs.iter().enumerate().flat_map(|(i, row)| {
        let (y0, y1) = (ve[i], ve[i + 1]);
        row.iter().enumerate().map(move |(j, &l)| {
            let t = ((l - lo) / span).clamp(0.0, 1.0);
            let c = ViridisRGB::get_color(t);
            let x1 = if j + 1 < fb.len() { fb[j + 1].0 } else { fb[j].1 };
            Rectangle::new([(fb[j].0, y0), (x1, y1)], c.filled())
        })
    });
    chart.draw_series(cells).map_err(err)?;
    // Colour bar: log₁₀|G| in m/N.
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(40)
        .margin_bottom(52)
        .margin_right(10)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(err)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc("log₁₀ |G| (m/N)")
        .label_style((FONT, 14))
        .draw()
        .map_err(err)?;
    let steps = 64;
    cb.draw_series((0..steps).map(|k| {
        let (a, b) = (
            lo + span * k as f64 / steps as f64,
            lo + span * (k + 1) as f64 / steps as f64,
        );
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            ViridisRGB::get_color((k as f64 + 0.5) / steps as f64).filled(),
        )
    }))
    .map_err(err)?;
    Ok(())
}

/// Dominant natural frequency (top) and dynamic stiffness (bottom) against one axis.
pub fn trend(
    stem: &Path,
    title: &str,
    axis_label: &str,
    values: &[f64],
    dominant_hz: &[Option<f64>],
    stiffness_n_per_um: &[f64],
) -> Result<Vec<PathBuf>> {
    both(
        stem,
        |r| draw_trend(r, title, axis_label, values, dominant_hz, stiffness_n_per_um),
        |r| draw_trend(r, title, axis_label, values, dominant_hz, stiffness_n_per_um),
    )
}

fn range(v: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let lo = v.clone().fold(f64::INFINITY, f64::min);
    let hi = v.fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.1).max(hi.abs() * 0.02).max(1e-9);
    (lo - pad, hi + pad)
}

fn draw_trend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    axis_label: &str,
    values: &[f64],
    dominant_hz: &[Option<f64>],
    stiffness: &[f64],
) -> Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FONT, 24)).map_err(err)?;
    let halves = root.split_evenly((2, 1));
    let (x0, x1) = range(values.iter().copied());
    let points: Vec<(f64, f64)> = values
        .iter()
        .zip(dominant_hz)
        .filter_map(|(&x, f)| f.map(|f| (x, f)))
        .collect();
    let (y0, y1) = range(points.iter().map(|p| p.1));
    let mut top = ChartBuilder::on(&halves[0])
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    top.configure_mesh()
        .x_desc(axis_label)
        .y_desc("Dominant mode (Hz)")
        .label_style((FONT, 16))
        .draw()
        .map_err(err)?;
    top.draw_series(LineSeries::new(points.iter().copied(), BLUE.stroke_width(2)))
        .map_err(err)?;
    top.draw_series(points.iter().map(|&p| Circle::new(p, 4, BLUE.filled())))
        .map_err(err)?;
    let (s0, s1) = range(stiffness.iter().copied());
    let mut bottom = ChartBuilder::on(&halves[1])
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(x0..x1, s0..s1)
        .map_err(err)?;
    bottom
        .configure_mesh()
        .x_desc(axis_label)
        .y_desc("1/max|G| (N/µm)")
        .label_style((FONT, 16))
        .draw()
        .map_err(err)?;
    let pts: Vec<(f64, f64)> = values.iter().copied().zip(stiffness.iter().copied()).collect();
    bottom
        .draw_series(LineSeries::new(pts.iter().copied(), RED.stroke_width(2)))
        .map_err(err)?;
    bottom
        .draw_series(pts.iter().map(|&p| Circle::new(p, 4, RED.filled())))
        .map_err(err)?;
    Ok(())
}
