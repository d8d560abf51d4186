//! SVG charts (plotters' SVG backend): x–y charts of lines, markers and bars, optionally on a
//! log y axis, and horizontal value ± error charts. Each returns the `<svg>` text.
//!
//! The ticks are ours, not plotters': every axis gets labelled ticks whatever its range (a
//! log axis within one decade too), whole-number axes only whole-number ticks, and legends
//! sit in a strip above the plot, never on the data.

use super::ReportError;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, ValueFormatter};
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

/// A range around `lo..hi` with a margin (a unit range around a single value).
fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    // No finite data (lo > hi when nothing was seen): a unit range, never an unbounded one.
    if !lo.is_finite() || !hi.is_finite() || lo > hi {
        return (0.0, 1.0);
    }
    if (hi - lo).abs() < 1e-300 {
        let d = if lo.abs() > 0.0 { lo.abs() * 0.1 } else { 1.0 };
        return (lo - d, hi + d);
    }
    let m = (hi - lo) * frac;
    (lo - m, hi + m)
}

/// Three significant digits, without noise for round numbers.
pub fn num(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.2e}")
    }
}

/// Tick values without floating-point dust (0.30000000000000004 → 0.3): 12 significant digits.
fn clean(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// A step of 1, 2 or 5 × 10^k near `span / target`, at least 1 on a whole-number axis.
fn nice_step(span: f64, target: usize, integer: bool) -> f64 {
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let m = raw / mag;
    let step = mag
        * if m <= 1.0 {
            1.0
        } else if m <= 2.0 {
            2.0
        } else if m <= 5.0 {
            5.0
        } else {
            10.0
        };
    if integer { step.max(1.0) } else { step }
}

/// The multiples of `step` within `lo..=hi`.
fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let (k0, k1) = (
        (lo / step - 1e-9).ceil() as i64,
        (hi / step + 1e-9).floor() as i64,
    );
    (k0..=k1).map(|k| clean(k as f64 * step)).collect()
}

/// The ticks of an axis: labelled ones (with a grid line) and grid-only ones.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ticks {
    pub labelled: Vec<f64>,
    pub grid: Vec<f64>,
}

/// A coordinate `R` with our ticks instead of its own.
struct Axis<R> {
    inner: R,
    ticks: Ticks,
}

impl<R: Ranged<ValueType = f64>> Ranged for Axis<R> {
    type ValueType = f64;
    type FormatOption = DefaultFormatting;

    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.ticks.grid.clone()
        } else {
            self.ticks.labelled.clone()
        }
    }

    fn axis_pixel_range(&self, limit: (i32, i32)) -> std::ops::Range<i32> {
        self.inner.axis_pixel_range(limit)
    }
}

/// How many labelled ticks a linear axis aims at.
const TARGET_TICKS: usize = 6;

/// The ticks of a linear axis over `lo..hi`: multiples of a 1, 2 or 5 × 10^k step, at least
/// three where the range allows; on a whole-number axis (`integer`: iterations,
/// generations, counts) whole numbers only, never 0.5.
pub fn linear_ticks(lo: f64, hi: f64, integer: bool) -> Ticks {
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return Ticks::default();
    }
    let mut step = nice_step(hi - lo, TARGET_TICKS, integer);
    let mut labelled = multiples(lo, hi, step);
    if labelled.len() < 3 && step > 1.0 || labelled.len() < 3 && !integer {
        step = nice_step(hi - lo, 2 * TARGET_TICKS, integer);
        labelled = multiples(lo, hi, step);
    }
    // Grid lines between the labels: a fifth or a half of the step, whole numbers only on a
    // whole-number axis.
    let sub = [step / 5.0, step / 2.0]
        .into_iter()
        .find(|s| !integer || (*s >= 1.0 && s.fract() == 0.0));
    let grid = sub.map(|s| multiples(lo, hi, s)).unwrap_or_default();
    Ticks { labelled, grid }
}

/// The ticks of a log axis over `lo..hi` (`lo > 0`): labelled ticks whatever the range. Over
/// a few decades 1-2-5 ticks (0.1, 0.2, 0.5, 1, …), over many every decade (or every k-th);
/// within about one decade, where the 1-2-5 ticks would leave fewer than three labels, the
/// linear axis's ticks on the log scale. Whole numbers only on a whole-number axis.
pub fn log_ticks(lo: f64, hi: f64, integer: bool) -> Ticks {
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo) {
        return Ticks::default();
    }
    let (e0, e1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let within = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9) && (!integer || v.fract() == 0.0);
    let of = |ms: &[f64], stride: i32| -> Vec<f64> {
        (e0..=e1)
            .filter(|e| e.rem_euclid(stride) == 0)
            .flat_map(|e| ms.iter().map(move |m| clean(m * 10f64.powi(e))))
            .filter(|v| within(*v))
            .collect()
    };
    let decades = (hi / lo).log10();
    let fine: Vec<f64> = (1..10).map(f64::from).collect();
    let grid = if decades <= 5.0 {
        of(&fine, 1)
    } else {
        of(&[1.0], 1)
    };
    let t125 = of(&[1.0, 2.0, 5.0], 1);
    if (3..=10).contains(&t125.len()) {
        return Ticks { labelled: t125, grid };
    }
    if t125.len() > 10 {
        let stride = ((decades / 8.0).ceil() as i32).max(1);
        return Ticks {
            labelled: of(&[1.0], stride),
            grid: of(&[1.0], 1),
        };
    }
    let lin = linear_ticks(lo, hi, integer);
    if lin.labelled.len() > t125.len() {
        lin
    } else {
        Ticks { labelled: t125, grid }
    }
}

/// The ticks of a categorical axis of `n` names at 0, 1, …: every name, or every k-th when
/// there are too many to read.
pub fn category_ticks(n: usize) -> Ticks {
    let stride = n.div_ceil(14).max(1);
    Ticks {
        labelled: (0..n).step_by(stride).map(|k| k as f64).collect(),
        grid: Vec::new(),
    }
}

/// A tick's label: the shortest form of a tick value (0.02, 2.5, 1e-4, 2.5e-6).
pub fn tick_label(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if (1e-3..1e6).contains(&a) {
        let digits = (6 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.5e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.')
        } else {
            m
        };
        format!("{m}e{e}")
    }
}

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
mod tests {
    use super::*;

    #[test]
    fn numbers_and_an_svg() {
        assert_eq!(num(0.12870), "0.129");
        assert_eq!(num(3.1615), "3.16");
        assert_eq!(num(250.0), "250");
        assert_eq!(num(1.2e-5), "1.20e-5");
        let mut c = Chart::new("t", "x", "y");
        c.series.push(Series::new(
            "a",
            color(0),
            Kind::LineMarkers,
            vec![(0.0, 1.0), (1.0, 2.0), (2.0, 1.5)],
        ));
        let svg = xy(&c).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("<polyline") && svg.contains(">\nt\n<"));
        let log = Chart {
            log_y: true,
            ..c.clone()
        };
        assert!(xy(&log).unwrap().contains("<circle"));
        let e = value_errors(
            "p",
            "mm",
            &["a".into(), "b".into()],
            &[1.0, -2.0],
            &[0.1, f64::NAN],
            color(1),
        )
        .unwrap();
        assert!(e.contains(">\na\n<") && e.contains(">\nb\n<"));
    }

    /// The `<text>` contents of an SVG (plotters writes `>\nTEXT\n</text>`).
    fn texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| t.split_once('>').map(|x| x.1))
            .filter_map(|t| t.split("</text>").next())
            .map(|t| t.trim().to_string())
            .collect()
    }

    /// The attribute `name` of an SVG element's text, as a number.
    fn attr(el: &str, name: &str) -> Option<f64> {
        el.split(&format!(" {name}=\""))
            .nth(1)?
            .split('"')
            .next()?
            .parse()
            .ok()
    }

    #[test]
    fn a_log_axis_within_one_decade_gets_labelled_ticks() {
        // The user's real set: ΔP from 1.2 to 0.9 mm over the iterations, the axis padded by
        // 1.6 either side: 1-2-5 ticks would leave the single label 1; linear ticks instead.
        let t = log_ticks(0.9 / 1.6, 1.2 * 1.6, false);
        assert_eq!(t.labelled, vec![0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8]);
        // 0.5–4 mm residuals: 1-2-5 ticks.
        assert_eq!(
            log_ticks(0.5 / 1.6, 4.0 * 1.6, false).labelled,
            vec![0.5, 1.0, 2.0, 5.0]
        );
        // Many decades: every other decade.
        assert_eq!(
            log_ticks(1e-6, 1e3, false).labelled,
            vec![1e-6, 1e-4, 0.01, 1.0, 100.0]
        );
        // Any range, however narrow or wide, gets at least three labelled ticks inside it.
        let mut lo = 1.3e-7;
        while lo < 1e4 {
            for ratio in [1.001, 1.05, 1.3, 2.0, 3.9, 9.9, 10.1, 30.0, 1e3, 1e5, 1e9] {
                let hi = lo * ratio;
                let t = log_ticks(lo, hi, false);
                assert!(
                    t.labelled.len() >= 3 && t.labelled.len() <= 12,
                    "{lo}..{hi}: {:?}",
                    t.labelled
                );
                assert!(
                    t.labelled
                        .iter()
                        .all(|v| *v >= lo * 0.999_999 && *v <= hi * 1.000_001)
                );
                let labels: Vec<String> = t.labelled.iter().map(|v| tick_label(*v)).collect();
                let mut distinct = labels.clone();
                distinct.dedup();
                assert_eq!(distinct.len(), labels.len(), "{lo}..{hi}: labels {labels:?}");
            }
            lo *= 3.7;
        }
    }

    #[test]
    fn whole_number_axes_get_whole_number_ticks_only() {
        // Iterations 0–3, the x range padded by 2 %: 0, 1, 2, 3 — never 0.5 or 1.5.
        assert_eq!(linear_ticks(-0.06, 3.06, true).labelled, vec![0.0, 1.0, 2.0, 3.0]);
        assert!(linear_ticks(-0.06, 3.06, true).grid.is_empty());
        // Two iterations: 0 and 1, where a real-valued axis has fractions.
        assert_eq!(linear_ticks(-0.02, 1.02, true).labelled, vec![0.0, 1.0]);
        assert!(linear_ticks(-0.02, 1.02, false).labelled.contains(&0.2));
        for (lo, hi) in [(0.0, 1.06), (-0.2, 7.3), (0.0, 17.9), (-2.0, 101.0), (0.0, 3.4e4)] {
            let t = linear_ticks(lo, hi, true);
            assert!(!t.labelled.is_empty(), "{lo}..{hi}");
            for v in t.labelled.iter().chain(&t.grid) {
                assert_eq!(v.fract(), 0.0, "{lo}..{hi}: tick {v}");
            }
        }
        // Counts on a log axis (quarantined rows): 1-2-5 whole numbers.
        let t = log_ticks(13.0, 900.0, true);
        assert_eq!(t.labelled, vec![20.0, 50.0, 100.0, 200.0, 500.0]);
        assert!(t.grid.iter().all(|v| v.fract() == 0.0));
        // An iteration axis in a drawn chart: whole-number labels only.
        let mut c = Chart::new("ΔP per iteration", "iteration", "ΔP (mm)");
        c.log_y = true;
        c.x_integer = true;
        c.series.push(Series::new(
            "main",
            color(0),
            Kind::LineMarkers,
            vec![(0.0, 1.2), (1.0, 0.95), (2.0, 0.91), (3.0, 0.905)],
        ));
        let t = texts(&xy(&c).unwrap());
        for want in ["0", "1", "2", "3", "0.8", "1.2"] {
            assert!(t.iter().any(|x| x == want), "label {want} missing: {t:?}");
        }
        assert!(!t.iter().any(|x| x == "0.5" || x == "1.5" || x == "2.5"), "{t:?}");
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(1e-4), "1e-4");
        assert_eq!(tick_label(2.5e-6), "2.5e-6");
        assert_eq!(tick_label(0.02), "0.02");
        assert_eq!(tick_label(0.1 + 0.2), "0.3");
        assert_eq!(tick_label(0.0368), "0.0368");
        assert_eq!(tick_label(250.0), "250");
        assert_eq!(tick_label(-1.5), "-1.5");
    }

    #[test]
    fn the_legend_sits_above_the_plot_not_on_the_data() {
        // Markers up to the top right corner, where the legend used to be drawn.
        let mut c = Chart::new("joint coverage", "joint", "q (deg)");
        c.x_names = vec!["q1".into(), "q2".into()];
        let pts: Vec<(f64, f64)> = (0..40).map(|k| ((k % 2) as f64, k as f64)).collect();
        c.series
            .push(Series::new("pool", GREY, Kind::Markers(2), pts.clone()));
        c.series
            .push(Series::new("selected (20)", color(1), Kind::Markers(3), pts));
        let svg = xy(&c).unwrap();
        let top_mark = svg
            .split("<circle")
            .skip(1)
            .filter_map(|e| Some(attr(e, "cy")? - attr(e, "r")?))
            .fold(f64::MAX, f64::min);
        for name in ["pool", "selected (20)"] {
            let el = svg
                .split("<text")
                .find(|e| e.contains(&format!(">\n{name}\n<")))
                .unwrap_or_else(|| panic!("legend entry {name} missing"));
            let y = attr(el, "y").unwrap();
            assert!(
                y < top_mark,
                "legend {name} at y {y} is on the data (top mark {top_mark})"
            );
        }
        // A legend that does not fit one row flows into more, and the chart grows by them.
        let mut wide = c.clone();
        for k in 0..6 {
            wide.series.push(Series::new(
                format!("a long series name {k}"),
                color(k),
                Kind::Line,
                vec![(0.0, 1.0), (1.0, 2.0)],
            ));
        }
        assert!(legend_rows(&wide, 440 - 2 * MARGIN).len() >= 3);
        let h = |svg: &str| attr(svg, "height").unwrap();
        assert!(h(&xy(&wide).unwrap()) > h(&svg));
    }

    #[test]
    fn a_chart_with_nothing_to_draw_still_renders() {
        // Every value non-positive on a log axis (ΔR of a point kind): no points survive; the
        // ranges must stay bounded (an unbounded x range made plotters loop forever).
        let mut c = Chart::new("empty", "x", "y");
        c.log_y = true;
        c.series.push(Series::new(
            "z",
            color(0),
            Kind::LineMarkers,
            vec![(0.0, 0.0), (1.0, f64::NAN)],
        ));
        assert!(xy(&c).unwrap().starts_with("<svg"));
        c.log_y = false;
        c.series[0].points.clear();
        assert!(xy(&c).unwrap().starts_with("<svg"));
    }
}
