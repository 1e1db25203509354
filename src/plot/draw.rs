//! The figures, drawn on any plotters backend (PNG in memory, SVG string).
//! Each function takes plain data; loading is in `super`.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

/// A drawing failure of any backend, as text.
pub type DrawResult = Result<(), String>;

fn e<E: std::fmt::Debug>(err: E) -> String {
    format!("{err:?}")
}

/// Axis range with a little headroom; never empty.
pub fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        lo.abs().max(1e-12) * 0.1
    };
    (lo - pad, hi + pad)
}

/// Numbers on axes: short, in scientific form when tiny or huge.
pub fn tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

/// One tick format for a whole axis (so 8e4 and 1.8e5 do not mix styles);
/// a tick within rounding of zero (a mesh step's sum) prints as `0`.
fn axis_ticks(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let m = lo.abs().max(hi.abs());
    let sci = m >= 1e5 || (m > 0.0 && m < 1e-2);
    move |v: &f64| {
        let v = &if v.abs() <= 1e-9 * m { 0.0 } else { *v };
        if sci && *v != 0.0 {
            format!("{v:.2e}")
        } else {
            tick(*v)
        }
    }
}

const FONT: &str = "sans-serif";

/// A line to draw: points, colour, width, dashes, a marker at each point,
/// legend label (none: not in the legend).
pub struct Line {
    pub points: Vec<(f64, f64)>,
    pub color: RGBColor,
    pub width: u32,
    pub dashed: bool,
    pub markers: bool,
    pub label: Option<String>,
}

/// A shaded band between two curves on the same x.
pub struct Band {
    pub x: Vec<f64>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub color: RGBColor,
    pub label: String,
}

/// Lines (and optional bands) on linear axes, or log-y when `log_y`.
pub struct LineChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub bands: Vec<Band>,
    pub lines: Vec<Line>,
    pub log_y: bool,
}

fn dashed(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    // Short runs of points, every other run drawn; a line of few points is
    // first divided so that it has dashes at all.
    let per = (300 / points.len().max(2)).max(1);
    let mut dense = Vec::with_capacity(points.len() * per);
    for w in points.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        dense.extend((0..per).map(|k| {
            let a = k as f64 / per as f64;
            (x0 + a * (x1 - x0), y0 + a * (y1 - y0))
        }));
    }
    dense.extend(points.last());
    dense
        .chunks(6)
        .enumerate()
        .filter(|(i, _)| i % 2 == 0)
        .map(|(_, c)| c.to_vec())
        .collect()
}

/// Draws a [`LineChart`].
pub fn line_chart<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, c: &LineChart) -> DrawResult {
    root.fill(&WHITE).map_err(e)?;
    let xs = c
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.0))
        .chain(c.bands.iter().flat_map(|b| b.x.iter().copied()));
    let (x0, x1) = {
        let (lo, hi) = range(xs);
        // No headroom on x: the window is the data.
        let pad = 0.05 / 1.1 * (hi - lo);
        (lo + pad, hi - pad)
    };
    let ys: Vec<f64> = c
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.1))
        .chain(
            c.bands
                .iter()
                .flat_map(|b| b.lower.iter().chain(&b.upper).copied()),
        )
        .collect();
    let titled = root
        .titled(&c.title, (FONT, title_size(&c.title)))
        .map_err(e)?;
    let mut builder = ChartBuilder::on(&titled);
    builder
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(90);
    if c.log_y {
        let pos: Vec<f64> = ys.iter().copied().filter(|v| *v > 0.0).collect();
        let hi = pos.iter().copied().fold(f64::MIN_POSITIVE, f64::max);
        let lo = pos.iter().copied().fold(hi, f64::min).max(hi * 1e-8);
        let mut chart = builder
            .build_cartesian_2d(x0..x1, (lo * 0.8..hi * 1.25).log_scale())
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(&c.x_label)
            .y_desc(&c.y_label)
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .draw()
            .map_err(e)?;
        for l in &c.lines {
            let pts: Vec<(f64, f64)> = l.points.iter().copied().filter(|p| p.1 > 0.0).collect();
            let style = ShapeStyle::from(&l.color).stroke_width(l.width);
            let s = chart.draw_series(LineSeries::new(pts, style)).map_err(e)?;
            if let Some(label) = &l.label {
                let col = l.color;
                let w = l.width;
                s.label(label).legend(move |(x, y)| {
                    PathElement::new(
                        vec![(x, y), (x + 24, y)],
                        ShapeStyle::from(&col).stroke_width(w),
                    )
                });
            }
        }
        chart
            .configure_series_labels()
            .label_font((FONT, 15))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(
                legend_corner(c, (x0, x1), (lo * 0.8, hi * 1.25), true)
                    .unwrap_or(SeriesLabelPosition::UpperRight),
            )
            .draw()
            .map_err(e)?;
        return root.present().map_err(e);
    }
    let (y0, y1) = range(ys.into_iter());
    let corner = legend_corner(c, (x0, x1), (y0, y1), false);
    let (w, _) = titled.dim_in_pixel();
    let (main, panel) = titled.split_horizontally(if corner.is_some() {
        w
    } else {
        w.saturating_sub(SIDE_LEGEND)
    });
    let mut builder = ChartBuilder::on(&main);
    builder
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(90);
    let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(e)?;
    let (xt, yt) = (axis_ticks(x0, x1), axis_ticks(y0, y1));
    chart
        .configure_mesh()
        .x_desc(&c.x_label)
        .y_desc(&c.y_label)
        .x_label_formatter(&xt)
        .y_label_formatter(&yt)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .draw()
        .map_err(e)?;
    for b in &c.bands {
        let mut poly: Vec<(f64, f64)> = b.x.iter().copied().zip(b.upper.iter().copied()).collect();
        poly.extend(b.x.iter().copied().zip(b.lower.iter().copied()).rev());
        let col = b.color;
        chart
            .draw_series(std::iter::once(Polygon::new(poly, col.mix(0.25).filled())))
            .map_err(e)?
            .label(&b.label)
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 24, y + 6)], col.mix(0.25).filled())
            });
    }
    for l in &c.lines {
        let style = ShapeStyle::from(&l.color).stroke_width(l.width);
        let s = if l.dashed {
            chart
                .draw_series(
                    dashed(&l.points)
                        .into_iter()
                        .map(|seg| PathElement::new(seg, style)),
                )
                .map_err(e)?
        } else {
            chart
                .draw_series(LineSeries::new(l.points.iter().copied(), style))
                .map_err(e)?
        };
        if let Some(label) = &l.label {
            let (col, w, d, m) = (l.color, l.width, l.dashed, l.markers);
            s.label(label).legend(move |(x, y)| {
                let st = ShapeStyle::from(&col).stroke_width(w);
                let path = if d {
                    PathElement::new(vec![(x, y), (x + 9, y)], st)
                } else {
                    PathElement::new(vec![(x, y), (x + 24, y)], st)
                };
                let alpha = if m { 1.0 } else { 0.0 };
                let dot = Circle::new((x + 12, y), 3, col.mix(alpha).filled());
                EmptyElement::at((0, 0)) + path + dot
            });
        }
        if l.markers {
            let col = l.color;
            chart
                .draw_series(l.points.iter().map(|&p| Circle::new(p, 3, col.filled())))
                .map_err(e)?;
        }
    }
    match corner {
        Some(corner) => chart
            .configure_series_labels()
            .label_font((FONT, 15))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(corner)
            .draw()
            .map_err(e)?,
        None => side_legend(&panel, c)?,
    }
    root.present().map_err(e)
}

/// Width of the legend panel beside a chart whose corners all hold data, px.
const SIDE_LEGEND: u32 = 250;

/// A title's font size: smaller for a long title, so it fits the figure.
fn title_size(title: &str) -> u32 {
    let n = title.chars().count().max(1) as u32;
    (22 * 80 / n).clamp(13, 22)
}

/// The legend drawn in its own panel (right of the chart): a swatch and
/// the label of each band and labelled line, one per row.
fn side_legend<DB: DrawingBackend>(panel: &DrawingArea<DB, Shift>, c: &LineChart) -> DrawResult {
    let mut y = 40;
    for b in &c.bands {
        let col = b.color.mix(0.25);
        panel
            .draw(&Rectangle::new([(4, y - 6), (28, y + 6)], col.filled()))
            .map_err(e)?;
        panel
            .draw(&Text::new(b.label.as_str(), (34, y - 8), (FONT, 14)))
            .map_err(e)?;
        y += 20;
    }
    for l in c.lines.iter().filter(|l| l.label.is_some()) {
        let st = ShapeStyle::from(&l.color).stroke_width(l.width);
        let segs: Vec<[(i32, i32); 2]> = if l.dashed {
            vec![[(4, y), (11, y)], [(15, y), (21, y)], [(25, y), (28, y)]]
        } else {
            vec![[(4, y), (28, y)]]
        };
        for seg in segs {
            panel.draw(&PathElement::new(seg.to_vec(), st)).map_err(e)?;
        }
        if l.markers {
            panel
                .draw(&Circle::new((16, y), 3, l.color.filled()))
                .map_err(e)?;
        }
        let label = l.label.as_deref().unwrap_or_default();
        panel
            .draw(&Text::new(label, (34, y - 8), (FONT, 14)))
            .map_err(e)?;
        y += 20;
    }
    Ok(())
}

/// Where the legend goes: the corner of the plot area whose box for the
/// legend covers the fewest data points (ties: upper right); none when
/// every corner would hide data on linear axes (the legend then goes in a
/// panel beside the chart).
fn legend_corner(
    c: &LineChart,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    log_y: bool,
) -> Option<SeriesLabelPosition> {
    let entries = c.lines.iter().filter(|l| l.label.is_some()).count() + c.bands.len();
    // The legend's share of the plot area (about 20 px per entry of ~430).
    let (w, h) = (0.4, (0.045 * entries as f64 + 0.03).min(0.9));
    let fy = |y: f64| {
        if log_y {
            (y.max(f64::MIN_POSITIVE).ln() - y0.ln()) / (y1.ln() - y0.ln())
        } else {
            (y - y0) / (y1 - y0)
        }
    };
    let points =
        c.lines
            .iter()
            .flat_map(|l| l.points.iter().copied())
            .chain(c.bands.iter().flat_map(|b| {
                b.x.iter()
                    .copied()
                    .zip(b.upper.iter().copied())
                    .chain(b.x.iter().copied().zip(b.lower.iter().copied()))
            }));
    let mut counts = [0usize; 4];
    for (x, y) in points {
        let (u, v) = ((x - x0) / (x1 - x0), fy(y));
        let (right, left, top, bottom) = (u > 1.0 - w, u < w, v > 1.0 - h, v < h);
        counts[0] += (right && top) as usize;
        counts[1] += (left && top) as usize;
        counts[2] += (right && bottom) as usize;
        counts[3] += (left && bottom) as usize;
    }
    let best = (0..4).min_by_key(|&i| counts[i]).unwrap_or(0);
    if counts[best] > 0 && !log_y && entries > 0 {
        return None;
    }
    Some(
        [
            SeriesLabelPosition::UpperRight,
            SeriesLabelPosition::UpperLeft,
            SeriesLabelPosition::LowerRight,
            SeriesLabelPosition::LowerLeft,
        ][best]
            .clone(),
    )
}

/// A time–frequency map of `log10 S`, with a colour bar.
#[derive(Clone)]
pub struct HeatMap {
    pub title: String,
    pub t: Vec<f64>,
    pub f: Vec<f64>,
    /// `s[i_t * f.len() + i_f]`, unit²/Hz.
    pub s: Vec<f64>,
    pub unit: String,
    /// Colour range in decades below the maximum.
    pub decades: f64,
}

fn edges(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    if n == 1 {
        return vec![c[0] - 0.5, c[0] + 0.5];
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(c[0] - 0.5 * (c[1] - c[0]));
    for k in 1..n {
        e.push(0.5 * (c[k - 1] + c[k]));
    }
    e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
    e
}

/// Draws a [`HeatMap`].
pub fn heat_map<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, h: &HeatMap) -> DrawResult {
    root.fill(&WHITE).map_err(e)?;
    let titled = root
        .titled(&h.title, (FONT, title_size(&h.title)))
        .map_err(e)?;
    let (w, _) = titled.dim_in_pixel();
    let (main, bar) = titled.split_horizontally(w.saturating_sub(130));
    let max =
        h.s.iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
    let top = if max > 0.0 { max.log10() } else { 0.0 };
    let bottom = top - h.decades;
    let level = |v: f64| {
        if v > 0.0 {
            v.log10().clamp(bottom, top)
        } else {
            bottom
        }
    };
    let (te, fe) = (edges(&h.t), edges(&h.f));
    let mut chart = ChartBuilder::on(&main)
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(te[0]..te[te.len() - 1], fe[0]..fe[fe.len() - 1])
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("t (s)")
        .y_desc("f (Hz)")
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .draw()
        .map_err(e)?;
    let nf = h.f.len();
    chart
        .draw_series((0..h.t.len()).flat_map(|i| {
            let (te, fe) = (&te, &fe);
            (0..nf).map(move |j| {
                let c = ViridisRGB.get_color_normalized(level(h.s[i * nf + j]), bottom, top);
                Rectangle::new([(te[i], fe[j]), (te[i + 1], fe[j + 1])], c.filled())
            })
        }))
        .map_err(e)?;
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(15)
        .margin_bottom(65)
        .margin_right(10)
        .y_label_area_size(0)
        .right_y_label_area_size(75)
        .build_cartesian_2d(0.0..1.0, bottom..top)
        .map_err(e)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(format!("log10 S ({})", h.unit))
        .y_label_formatter(&|v| format!("{v:.1}"))
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(e)?;
    let steps = 120;
    cb.draw_series((0..steps).map(|k| {
        let a = bottom + (top - bottom) * k as f64 / steps as f64;
        let b = bottom + (top - bottom) * (k + 1) as f64 / steps as f64;
        let c = ViridisRGB.get_color_normalized(0.5 * (a + b), bottom, top);
        Rectangle::new([(0.0, a), (1.0, b)], c.filled())
    }))
    .map_err(e)?;
    root.present().map_err(e)
}
