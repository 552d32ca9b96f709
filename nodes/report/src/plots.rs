//! The figures: a small description of panels and lines ([`Figure`]), built from a
//! [`Recording`], and one renderer for both PNG and SVG.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::font::{ensure_font, FAMILY};
use crate::recording::{PhaseSegment, Recording, Side};
use crate::summary::tracking_error;
use crate::ReportError;

/// One line of a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Legend text.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Dashed (references) or solid.
    pub dashed: bool,
    /// (t s, value) points; NaN values break the line.
    pub points: Vec<(f64, f64)>,
}

/// One panel: axes, lines, the phases shaded behind.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// Label of the value axis, with its unit.
    pub y_label: String,
    /// The lines.
    pub lines: Vec<Line>,
}

/// A figure: panels in a grid, row by row.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem, e.g. `fig10_tracking_error`.
    pub name: String,
    /// Size in pixels (PNG) or user units (SVG).
    pub size: (u32, u32),
    /// Grid columns (rows follow from the number of panels).
    pub columns: usize,
    /// The panels.
    pub panels: Vec<Panel>,
    /// Time span shown, s.
    pub t_range: (f64, f64),
    /// Task phases shaded on every panel.
    pub phases: Vec<PhaseSegment>,
}

const X_COLOR: RGBColor = RGBColor(214, 39, 40);
const Y_COLOR: RGBColor = RGBColor(44, 160, 44);
const Z_COLOR: RGBColor = RGBColor(31, 119, 180);
const AXIS_COLORS: [RGBColor; 3] = [X_COLOR, Y_COLOR, Z_COLOR];
const CHAMBER_COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// Shading of each `TaskPhase` (IDLE … DONE), light.
fn phase_color(phase: u8) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(230, 230, 230),
        RGBColor(198, 219, 239),
        RGBColor(253, 208, 162),
        RGBColor(199, 233, 192),
        RGBColor(218, 218, 235),
        RGBColor(252, 187, 161),
        RGBColor(204, 236, 230),
        RGBColor(240, 240, 240),
    ];
    C[usize::from(phase).min(C.len() - 1)]
}

/// At most about this many points per line: longer lines keep the min and max of each bucket,
/// so peaks survive.
const MAX_POINTS: usize = 2000;

fn decimate(points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    if points.len() <= MAX_POINTS {
        return points;
    }
    let bucket = points.len().div_ceil(MAX_POINTS / 2);
    let mut out = Vec::with_capacity(MAX_POINTS + 2);
    for chunk in points.chunks(bucket) {
        let valid = chunk.iter().filter(|p| !p.1.is_nan());
        let lo = valid.clone().min_by(|a, b| a.1.total_cmp(&b.1));
        let hi = valid.max_by(|a, b| a.1.total_cmp(&b.1));
        match (lo, hi) {
            (Some(lo), Some(hi)) => {
                let (a, b) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
                out.push(*a);
                if a != b {
                    out.push(*b);
                }
            }
            _ => out.push((chunk[0].0, f64::NAN)),
        }
    }
    out
}

/// Runs of the points without NaN.
fn runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    points
        .split(|p| !p.1.is_finite() || !p.0.is_finite())
        .filter(|r| !r.is_empty())
        .map(<[_]>::to_vec)
        .collect()
}

/// The analogue of the paper's Fig. 10: e = y − y_m per arm, position (mm) and orientation
/// (mrad).
pub fn fig10(rec: &Recording) -> Figure {
    let mut panels = Vec::new();
    for arm in Side::BOTH {
        let a = &rec.arms[arm.index()];
        let e: Vec<[f64; 6]> =
            a.y.iter()
                .zip(&a.y_m)
                .map(|(y, m)| tracking_error(y, m))
                .collect();
        for (offset, what, unit, names) in [
            (0, "position", "mm", ["e_x", "e_y", "e_z"]),
            (3, "orientation", "mrad", ["e_rx", "e_ry", "e_rz"]),
        ] {
            let lines = (0..3)
                .map(|i| Line {
                    label: names[i].to_string(),
                    color: AXIS_COLORS[i],
                    dashed: false,
                    points: decimate(
                        a.t.iter()
                            .zip(&e)
                            .map(|(t, e)| (*t, e[offset + i]))
                            .collect(),
                    ),
                })
                .collect();
            panels.push(Panel {
                title: format!("{} arm: e = y - y_m, {what}", arm.name()),
                y_label: format!("e ({unit})"),
                lines,
            });
        }
    }
    Figure {
        name: "fig10_tracking_error".into(),
        size: (1600, 1000),
        columns: 2,
        panels,
        t_range: (0.0, rec.end_time()),
        phases: rec.phases.clone(),
    }
}

/// The analogue of the paper's Fig. 11: each hand's force F (solid) and F* (dashed, on the
/// compliant axes) in the base frame, N.
pub fn fig11(rec: &Recording) -> Figure {
    let mut panels = Vec::new();
    for arm in Side::BOTH {
        let a = &rec.arms[arm.index()];
        let mut lines = Vec::new();
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            lines.push(Line {
                label: format!("F_{axis}"),
                color: AXIS_COLORS[i],
                dashed: false,
                points: decimate(a.t.iter().zip(&a.force).map(|(t, f)| (*t, f[i])).collect()),
            });
        }
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            if a.impedance_axis[i] {
                lines.push(Line {
                    label: format!("F*_{axis}"),
                    color: AXIS_COLORS[i],
                    dashed: true,
                    points: decimate(
                        a.t.iter()
                            .zip(&a.force_ref)
                            .map(|(t, f)| (*t, f[i]))
                            .collect(),
                    ),
                });
            }
        }
        panels.push(Panel {
            title: format!("{} hand: force on the ball (base frame)", arm.name()),
            y_label: "F (N)".into(),
            lines,
        });
    }
    Figure {
        name: "fig11_hand_forces".into(),
        size: (1400, 1000),
        columns: 1,
        panels,
        t_range: (0.0, rec.end_time()),
        phases: rec.phases.clone(),
    }
}

/// `(subsystem j, arm index)` of a chamber name `{left,right}_s{j}_p{k}`.
fn chamber_group(name: &str) -> Option<(u32, usize)> {
    let (arm, rest) = name.split_once('_')?;
    let arm = Side::from_name(arm)?.index();
    let (s, p) = rest.split_once('_')?;
    let j: u32 = s.strip_prefix('s')?.parse().ok()?;
    p.strip_prefix('p')?.parse::<u32>().ok()?;
    Some((j, arm))
}

/// The measured chamber pressures (absolute, kPa): one panel per arm and joint subsystem
/// (left arm in the left column), every chamber of that twin-cylinder group in it.
pub fn chamber_pressures(rec: &Recording) -> Figure {
    let c = &rec.chambers;
    let mut groups: BTreeMap<(u32, usize), Vec<usize>> = BTreeMap::new();
    let mut other = Vec::new();
    for (i, name) in c.names.iter().enumerate() {
        match chamber_group(name) {
            Some(key) => groups.entry(key).or_default().push(i),
            None => other.push(i),
        }
    }
    let titles = [
        "shoulder rotation (s1)",
        "actuator 1, shoulder (s2)",
        "actuator 2, elbow (s3)",
        "actuator 3, wrist (s4)",
    ];
    let mut panels: Vec<Panel> = Vec::new();
    let mut keyed: Vec<(String, Vec<usize>)> = groups
        .into_iter()
        .map(|((j, arm), idx)| {
            let what = titles
                .get((j as usize).wrapping_sub(1))
                .map_or(format!("s{j}"), |t| t.to_string());
            (format!("{} arm: {what}", Side::BOTH[arm].name()), idx)
        })
        .collect();
    if !other.is_empty() {
        keyed.push(("other chambers".into(), other));
    }
    for (title, idx) in keyed {
        let lines = idx
            .iter()
            .enumerate()
            .map(|(k, &i)| Line {
                label: c.names[i].clone(),
                color: CHAMBER_COLORS[k % CHAMBER_COLORS.len()],
                dashed: false,
                points: decimate(
                    c.t.iter()
                        .zip(&c.pressure_pa)
                        .map(|(t, p)| (*t, p[i] * 1e-3))
                        .collect(),
                ),
            })
            .collect();
        panels.push(Panel {
            title,
            y_label: "p (kPa, absolute)".into(),
            lines,
        });
    }
    Figure {
        name: "chamber_pressures".into(),
        size: (1600, 1600),
        columns: 2,
        panels,
        t_range: (0.0, rec.end_time()),
        phases: rec.phases.clone(),
    }
}

fn value_range(panel: &Panel) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for l in &panel.lines {
        for p in &l.points {
            if p.1.is_finite() {
                lo = lo.min(p.1);
                hi = hi.max(p.1);
            }
        }
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.08 * span
    } else {
        lo.abs().max(1.0) * 0.1
    };
    (lo - pad, hi + pad)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    fig: &Figure,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (t0, mut t1) = fig.t_range;
    if t1 <= t0 {
        t1 = t0 + 1.0;
    }
    let (y0, y1) = value_range(panel);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FAMILY, 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(err)?;
    let width_px = f64::from(chart.plotting_area().dim_in_pixel().0);
    for seg in &fig.phases {
        let (a, b) = (seg.start.max(t0), seg.end.min(t1));
        if b <= a {
            continue;
        }
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(a, y0), (b, y1)],
                phase_color(seg.phase).filled(),
            )))
            .map_err(err)?;
    }
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(&panel.y_label)
        .label_style((FAMILY, 14))
        .light_line_style(TRANSPARENT)
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(err)?;
    // Each phase's name at the top of its band, where it fits (the strip above the panels
    // names them all).
    let label_style = (FAMILY, 13).into_font().color(&RGBColor(80, 80, 80));
    for seg in &fig.phases {
        let (a, b) = (seg.start.max(t0), seg.end.min(t1));
        let band_px = (b - a) / (t1 - t0) * width_px;
        let (text_w, _) = area
            .estimate_text_size(&seg.label, &label_style)
            .map_err(err)?;
        if b > a && band_px >= f64::from(text_w) + 6.0 {
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((a, y1))
                        + Text::new(seg.label.clone(), (3, 3), label_style.clone()),
                ))
                .map_err(err)?;
        }
    }
    for line in &panel.lines {
        let style = ShapeStyle::from(&line.color).stroke_width(if line.dashed { 2 } else { 1 });
        let mut first = true;
        for run in runs(&line.points) {
            let drawn = if line.dashed {
                chart
                    .draw_series(DashedLineSeries::new(run, 8, 5, style))
                    .map_err(err)?
            } else {
                chart
                    .draw_series(LineSeries::new(run, style))
                    .map_err(err)?
            };
            if first {
                let dashed = line.dashed;
                drawn.label(line.label.clone()).legend(move |(x, y)| {
                    if dashed {
                        PathElement::new(vec![(x, y), (x + 7, y)], style)
                    } else {
                        PathElement::new(vec![(x, y), (x + 18, y)], style)
                    }
                });
                first = false;
            }
        }
    }
    if panel.lines.iter().any(|l| !runs(&l.points).is_empty()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 14))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// The strip above the panels: every phase of the run with its shading colour.
fn draw_phase_legend<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    phases: &[PhaseSegment],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let style = (FAMILY, 16).into_font().color(&BLACK);
    let mut seen: Vec<(u8, &str)> = Vec::new();
    for p in phases {
        if !seen.iter().any(|s| s.0 == p.phase) {
            seen.push((p.phase, &p.label));
        }
    }
    let title = if seen.is_empty() {
        "task phases: none recorded"
    } else {
        "task phases:"
    };
    let mut x = 12;
    let y = 10;
    strip.draw(&Text::new(title, (x, y), style.clone()))?;
    x += strip.estimate_text_size(title, &style)?.0 as i32 + 14;
    for (phase, label) in seen {
        strip.draw(&Rectangle::new(
            [(x, y), (x + 22, y + 16)],
            phase_color(phase).filled(),
        ))?;
        strip.draw(&Rectangle::new(
            [(x, y), (x + 22, y + 16)],
            RGBColor(150, 150, 150),
        ))?;
        x += 28;
        strip.draw(&Text::new(label.to_string(), (x, y), style.clone()))?;
        x += strip.estimate_text_size(label, &style)?.0 as i32 + 18;
    }
    Ok(())
}

fn draw_figure<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    fig: &Figure,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let (strip, body) = root.split_vertically(36);
    draw_phase_legend(&strip, &fig.phases).map_err(err)?;
    let cols = fig.columns.max(1);
    let rows = fig.panels.len().div_ceil(cols).max(1);
    let areas = body.split_evenly((rows, cols));
    for (area, panel) in areas.iter().zip(&fig.panels) {
        draw_panel(area, panel, fig)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Renders the figure as an RGB PNG.
pub fn render_png(fig: &Figure) -> Result<Vec<u8>, ReportError> {
    ensure_font()?;
    let (w, h) = fig.size;
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    draw_figure(
        BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area(),
        fig,
    )
    .map_err(|e| ReportError::Plot(format!("{}: {e}", fig.name)))?;
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder
        .write_header()
        .map_err(|e| ReportError::Plot(format!("{}: {e}", fig.name)))?;
    writer
        .write_image_data(&rgb)
        .map_err(|e| ReportError::Plot(format!("{}: {e}", fig.name)))?;
    writer
        .finish()
        .map_err(|e| ReportError::Plot(format!("{}: {e}", fig.name)))?;
    Ok(out)
}

/// Renders the figure as SVG text.
pub fn render_svg(fig: &Figure) -> Result<String, ReportError> {
    ensure_font()?;
    let mut svg = String::new();
    draw_figure(
        SVGBackend::with_string(&mut svg, fig.size).into_drawing_area(),
        fig,
    )
    .map_err(|e| ReportError::Plot(format!("{}: {e}", fig.name)))?;
    Ok(svg)
}

/// Writes `NAME.png` and `NAME.svg` into `dir`; returns their paths.
pub fn write_figure(fig: &Figure, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let png_path = dir.join(format!("{}.png", fig.name));
    let svg_path = dir.join(format!("{}.svg", fig.name));
    std::fs::write(&png_path, render_png(fig)?).map_err(|e| ReportError::io(&png_path, e))?;
    std::fs::write(&svg_path, render_svg(fig)?).map_err(|e| ReportError::io(&svg_path, e))?;
    Ok(vec![png_path, svg_path])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_the_peaks() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| {
                let t = i as f64 * 1e-3;
                (t, (t * 7.0).sin() + if i == 4321 { 5.0 } else { 0.0 })
            })
            .collect();
        let max = pts.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let min = pts.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        let d = decimate(pts);
        assert!(d.len() <= MAX_POINTS + 2);
        assert_eq!(d.iter().map(|p| p.1).fold(f64::MIN, f64::max), max);
        assert_eq!(d.iter().map(|p| p.1).fold(f64::MAX, f64::min), min);
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
    }

    #[test]
    fn chamber_names_group_by_arm_and_subsystem() {
        assert_eq!(chamber_group("left_s1_p2"), Some((1, 0)));
        assert_eq!(chamber_group("right_s4_p3"), Some((4, 1)));
        assert_eq!(chamber_group("left_c1"), None);
        assert_eq!(chamber_group("middle_s1_p1"), None);
    }
}
