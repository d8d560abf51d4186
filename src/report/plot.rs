//! SVG charts (plotters' SVG backend): x–y charts of lines, markers and bars, optionally on a
//! log y axis, and horizontal value ± error charts. Each returns the `<svg>` text.
//!
//! The ticks are ours, not plotters': every axis gets labelled ticks whatever its range (a
//! log axis within one decade too), whole-number axes only whole-number ticks, and legends
//! sit in a strip above the plot, never on the data.

use super::ReportError;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
pub use plotters::style::RGBColor;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// How a series is drawn.
#[derive(Clone, Copy, Debug)]
pub enum Kind {
    Line,
    Markers(u32),
    LineMarkers,
    /// Bars of this width (x units) from the bottom of the y range.
    Bars(f64),
    /// A dashed line (a reference level).
    Dashed,
}

#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub color: RGBColor,
    pub kind: Kind,
    pub points: Vec<(f64, f64)>,
    /// Write each point's value above it (bars).
    pub labels: bool,
}

impl Series {
    pub fn new(name: impl Into<String>, color: RGBColor, kind: Kind, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            color,
            kind,
            points,
            labels: false,
        }
    }

    /// The series with each value written above its point.
    pub fn labelled(mut self) -> Self {
        self.labels = true;
        self
    }
}

/// An x–y chart.
#[derive(Clone, Debug)]
pub struct Chart {
    pub title: String,
    pub x_desc: String,
    pub y_desc: String,
    pub series: Vec<Series>,
    pub log_y: bool,
    /// Start the (linear) y axis at zero.
    pub y_zero: bool,
    /// Names of the integer x positions 0, 1, … (categorical x axis), empty for numbers.
    pub x_names: Vec<String>,
    /// The x values are whole numbers (iterations, generations, counts): whole-number ticks.
    pub x_integer: bool,
    /// The y values are whole numbers (counts): whole-number ticks.
    pub y_integer: bool,
    /// Width and height of the plot with its title (a legend adds its rows).
    pub size: (u32, u32),
}

impl Chart {
    pub fn new(title: impl Into<String>, x_desc: impl Into<String>, y_desc: impl Into<String>) -> Self {
        Chart {
            title: title.into(),
            x_desc: x_desc.into(),
            y_desc: y_desc.into(),
            series: Vec::new(),
            log_y: false,
            y_zero: false,
            x_names: Vec::new(),
            x_integer: false,
            y_integer: false,
            size: (440, 300),
        }
    }
}

/// The palette: distinct colours for series and runs.
pub fn color(k: usize) -> RGBColor {
    const P: [(u8, u8, u8); 8] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (23, 190, 207),
    ];
    let (r, g, b) = P[k % P.len()];
    RGBColor(r, g, b)
}

pub const NOMINAL: RGBColor = RGBColor(214, 39, 40);
pub const CALIBRATED: RGBColor = RGBColor(44, 160, 44);
/// The frames-only model (base and tool frames fitted, links as given).
pub const FRAMES_ONLY: RGBColor = RGBColor(235, 150, 0);
pub const GREY: RGBColor = RGBColor(170, 170, 170);

fn chart_err(title: &str, e: impl std::fmt::Display) -> ReportError {
    ReportError::Chart {
        chart: title.to_string(),
        message: e.to_string(),
    }
}

mod ticks;
use ticks::{Axis, padded};
pub use ticks::{Ticks, category_ticks, linear_ticks, log_ticks, num, tick_label};

/// The approximate width in pixels of `s` in a sans-serif font of plotters size `size`
/// (which the SVG backend writes as `size / 1.24` px).
fn text_width(s: &str, size: f64) -> i32 {
    (s.chars().count() as f64 * size / 1.24 * 0.54).ceil() as i32
}

/// Legend layout: the named series flowed into rows that fit `width` pixels, each row
/// centred; each entry is (series index, x offset of the entry).
fn legend_rows(c: &Chart, width: i32) -> Vec<Vec<(usize, i32)>> {
    let mut rows: Vec<(Vec<(usize, i32)>, i32)> = Vec::new();
    for (k, s) in c.series.iter().enumerate().filter(|(_, s)| !s.name.is_empty()) {
        let w = LEGEND_SWATCH + 5 + text_width(&s.name, LEGEND_FONT) + 16;
        match rows.last_mut() {
            Some((row, x)) if *x + w <= width => {
                row.push((k, *x));
                *x += w;
            }
            _ => rows.push((vec![(k, 0)], w)),
        }
    }
    rows.into_iter()
        .map(|(row, used)| {
            let shift = ((width - used) / 2).max(0);
            row.into_iter().map(|(k, x)| (k, x + shift)).collect()
        })
        .collect()
}

const LEGEND_FONT: f64 = 14.0;
/// Tick labels and axis names.
const LABEL_FONT: u32 = 13;
const LEGEND_SWATCH: i32 = 16;
const LEGEND_ROW: i32 = 17;
/// Pixel widths of the label areas left of and below the plot.
const Y_LABELS: i32 = 62;
const X_LABELS: i32 = 38;
const MARGIN: i32 = 8;

/// Draws an x–y chart. Each axis gets labelled ticks whatever its range ([`linear_ticks`],
/// [`log_ticks`], [`category_ticks`]); the legend is a strip between the title and the
/// plot, where it covers no data.
pub fn xy(c: &Chart) -> Result<String, ReportError> {
    let pts = |s: &Series| -> Vec<(f64, f64)> {
        s.points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite() && (!c.log_y || p.1 > 0.0))
            .copied()
            .collect()
    };
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for s in &c.series {
        let w = if let Kind::Bars(w) = s.kind { w / 2.0 } else { 0.0 };
        for (x, y) in pts(s) {
            x0 = x0.min(x - w);
            x1 = x1.max(x + w);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if !c.x_names.is_empty() {
        x0 = x0.min(-0.5);
        x1 = x1.max(c.x_names.len() as f64 - 0.5);
    }
    let (x0, x1) = padded(x0, x1, if c.x_names.is_empty() { 0.02 } else { 0.0 });
    let xt = if !c.x_names.is_empty() {
        category_ticks(c.x_names.len())
    } else {
        linear_ticks(x0, x1, c.x_integer)
    };
    // Value labels above bars need room at the top.
    let labels = c.series.iter().any(|s| s.labels);
    let mut svg = String::new();
    if c.log_y {
        let top = if labels { 3.0 } else { 1.6 };
        let (y0, y1) = if y0 <= y1 {
            (y0 / 1.6, y1 * top)
        } else {
            (0.1, 10.0)
        };
        let yt = log_ticks(y0, y1, c.y_integer);
        let yc = Axis {
            inner: LogCoord::from((y0..y1).log_scale()),
            ticks: yt,
        };
        render(c, &mut svg, x0..x1, xt, yc, y0, &pts)?;
    } else {
        let pad = if labels { 0.14 } else { 0.06 };
        let (y0, y1) = if c.y_zero {
            (0.0f64.min(y0), padded(y0, y1, pad).1.max(0.0))
        } else {
            padded(y0, y1, pad)
        };
        let yt = linear_ticks(y0, y1, c.y_integer);
        let yc = Axis {
            inner: RangedCoordf64::from(y0..y1),
            ticks: yt,
        };
        render(c, &mut svg, x0..x1, xt, yc, y0, &pts)?;
    }
    Ok(svg)
}

/// The drawing of [`xy`] on x range `xr` with ticks `xt` and a y coordinate `yc` whose
/// bottom is `base`.
fn render<Y: Ranged<ValueType = f64> + ValueFormatter<f64>>(
    c: &Chart,
    svg: &mut String,
    xr: std::ops::Range<f64>,
    xt: Ticks,
    yc: Y,
    base: f64,
    pts: &dyn Fn(&Series) -> Vec<(f64, f64)>,
) -> Result<(), ReportError> {
    let err = |e: &dyn std::fmt::Display| chart_err(&c.title, e);
    let legend = legend_rows(c, c.size.0 as i32 - 2 * MARGIN);
    let legend_h = if legend.is_empty() {
        0
    } else {
        legend.len() as i32 * LEGEND_ROW + 4
    };
    let size = (c.size.0, c.size.1 + legend_h as u32);
    let root = SVGBackend::with_string(svg, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let area = root
        .margin(MARGIN, MARGIN, MARGIN, MARGIN)
        .titled(&c.title, ("sans-serif", 15))
        .map_err(|e| err(&e))?;
    let (key, plot_area) = area.split_vertically(legend_h);
    for (r, row) in legend.iter().enumerate() {
        let y = r as i32 * LEGEND_ROW + 2;
        for &(k, x) in row {
            legend_entry(&key, &c.series[k], (x, y)).map_err(|e| err(&e))?;
        }
    }
    let mut ch = ChartBuilder::on(&plot_area)
        .margin_top(6)
        .margin_right(10)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS - MARGIN)
        .build_cartesian_2d(
            Axis {
                inner: RangedCoordf64::from(xr),
                ticks: xt,
            },
            yc,
        )
        .map_err(|e| err(&e))?;
    let names = c.x_names.clone();
    let xfmt = move |v: &f64| -> String {
        if names.is_empty() {
            tick_label(*v)
        } else if (v - v.round()).abs() < 1e-6 && v.round() >= 0.0 {
            names.get(v.round() as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    ch.configure_mesh()
        .x_desc(&c.x_desc)
        .y_desc(&c.y_desc)
        .x_label_formatter(&xfmt)
        .y_label_formatter(&|v: &f64| tick_label(*v))
        .label_style(("sans-serif", LABEL_FONT))
        .axis_desc_style(("sans-serif", LABEL_FONT))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| err(&e))?;
    for s in &c.series {
        let color = s.color;
        let p = pts(s);
        match s.kind {
            Kind::Line => ch
                .draw_series(LineSeries::new(p.clone(), color.stroke_width(2)))
                .map(|_| ()),
            Kind::Dashed => ch
                .draw_series(DashedLineSeries::new(
                    p.clone(),
                    7,
                    4,
                    color.stroke_width(2).into(),
                ))
                .map(|_| ()),
            Kind::LineMarkers => {
                ch.draw_series(LineSeries::new(p.clone(), color.stroke_width(2)))
                    .map_err(|e| err(&e))?;
                ch.draw_series(p.iter().map(|q| Circle::new(*q, 3, color.filled())))
                    .map(|_| ())
            }
            Kind::Markers(r) => ch
                .draw_series(p.iter().map(|q| Circle::new(*q, r, color.filled())))
                .map(|_| ()),
            Kind::Bars(w) => ch
                .draw_series(
                    p.iter().map(|&(x, y)| {
                        Rectangle::new([(x - w / 2.0, base), (x + w / 2.0, y)], color.filled())
                    }),
                )
                .map(|_| ()),
        }
        .map_err(|e| err(&e))?;
        if s.labels {
            let font = ("sans-serif", 11)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Bottom));
            ch.draw_series(p.iter().map(|&(x, y)| Text::new(num(y), (x, y), font.clone())))
                .map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// One legend entry at pixel `(x, y)` of the legend strip: a swatch drawn as the series is
/// (line, dashed line, marker, bar) and its name.
fn legend_entry<DB: DrawingBackend>(
    key: &DrawingArea<DB, plotters::coord::Shift>,
    s: &Series,
    (x, y): (i32, i32),
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (cl, mid, w) = (s.color, y + 7, LEGEND_SWATCH);
    match s.kind {
        Kind::Line => key.draw(&PathElement::new(
            vec![(x, mid), (x + w, mid)],
            cl.stroke_width(2),
        ))?,
        Kind::Dashed => {
            for (a, b) in [(0, 5), (w - 5, w)] {
                key.draw(&PathElement::new(
                    vec![(x + a, mid), (x + b, mid)],
                    cl.stroke_width(2),
                ))?;
            }
        }
        Kind::LineMarkers => {
            key.draw(&PathElement::new(
                vec![(x, mid), (x + w, mid)],
                cl.stroke_width(2),
            ))?;
            key.draw(&Circle::new((x + w / 2, mid), 3, cl.filled()))?;
        }
        Kind::Markers(_) => key.draw(&Circle::new((x + w / 2, mid), 4, cl.filled()))?,
        Kind::Bars(_) => key.draw(&Rectangle::new(
            [(x + 2, y + 2), (x + w - 2, y + 12)],
            cl.filled(),
        ))?,
    }
    key.draw(&Text::new(
        s.name.clone(),
        (x + w + 6, y + 1),
        ("sans-serif", LEGEND_FONT)
            .into_font()
            .color(&RGBColor(40, 40, 40)),
    ))
}

/// Horizontal bars of `values` with `± errs` error bars, one row per name (top to bottom).
pub fn value_errors(
    title: &str,
    x_desc: &str,
    names: &[String],
    values: &[f64],
    errs: &[f64],
    color: RGBColor,
) -> Result<String, ReportError> {
    let n = names.len() as i32;
    let mut lo = 0.0f64;
    let mut hi = 0.0f64;
    for (v, e) in values.iter().zip(errs) {
        let e = if e.is_finite() { *e } else { 0.0 };
        lo = lo.min(v - e);
        hi = hi.max(v + e);
    }
    let (lo, hi) = padded(lo, hi, 0.08);
    let height = (60 + 16 * n.max(1)) as u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (440, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| chart_err(title, e))?;
        let mut ch = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(80)
            .build_cartesian_2d(lo..hi, -1..n)
            .map_err(|e| chart_err(title, e))?;
        let rows = names.to_vec();
        let yfmt = move |k: &i32| {
            let i = n - 1 - *k;
            if (0..n).contains(&i) {
                rows[i as usize].clone()
            } else {
                String::new()
            }
        };
        ch.configure_mesh()
            .x_desc(x_desc)
            .y_labels((n + 1) as usize)
            .y_label_formatter(&yfmt)
            .x_label_formatter(&|v: &f64| num(*v))
            .label_style(("sans-serif", 11))
            .light_line_style(RGBColor(240, 240, 240))
            .draw()
            .map_err(|e| chart_err(title, e))?;
        ch.draw_series((0..n).map(|i| {
            let k = n - 1 - i;
            let v = values[i as usize];
            PathElement::new(vec![(0.0, k), (v, k)], color.stroke_width(9))
        }))
        .map_err(|e| chart_err(title, e))?;
        ch.draw_series((0..n).filter(|i| errs[*i as usize].is_finite()).map(|i| {
            let (v, e) = (values[i as usize], errs[i as usize]);
            ErrorBar::new_horizontal(n - 1 - i, v - e, v, v + e, BLACK.stroke_width(1), 6)
        }))
        .map_err(|e| chart_err(title, e))?;
        root.present().map_err(|e| chart_err(title, e))?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests;
