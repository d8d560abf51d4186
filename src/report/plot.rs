//! SVG charts (plotters' SVG backend): x–y charts of lines, markers and bars, optionally on a
//! log y axis, and horizontal value ± error charts. Each returns the `<svg>` text.

use super::ReportError;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
pub use plotters::style::RGBColor;

/// How a series is drawn.
#[derive(Clone, Copy, Debug)]
pub enum Kind {
    Line,
    Markers(u32),
    LineMarkers,
    /// Bars of this width (x units) from the bottom of the y range.
    Bars(f64),
}

#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub color: RGBColor,
    pub kind: Kind,
    pub points: Vec<(f64, f64)>,
}

impl Series {
    pub fn new(name: impl Into<String>, color: RGBColor, kind: Kind, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            color,
            kind,
            points,
        }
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

/// Draws an x–y chart (a log y axis gets plotters' decade ticks).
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
    let mut svg = String::new();
    if c.log_y {
        let (y0, y1) = if y0 <= y1 {
            (y0 / 1.6, y1 * 1.6)
        } else {
            (0.1, 10.0)
        };
        let yc: LogCoord<f64> = (y0..y1).log_scale().into();
        render(c, &mut svg, x0..x1, yc, y0, &pts)?;
    } else {
        let (y0, y1) = if c.y_zero {
            (0.0f64.min(y0), padded(y0, y1, 0.06).1.max(0.0))
        } else {
            padded(y0, y1, 0.06)
        };
        let yc: RangedCoordf64 = (y0..y1).into();
        render(c, &mut svg, x0..x1, yc, y0, &pts)?;
    }
    Ok(svg)
}

/// The drawing of [`xy`] on a y coordinate `yc` whose bottom is `base`.
fn render<Y: Ranged<ValueType = f64> + ValueFormatter<f64>>(
    c: &Chart,
    svg: &mut String,
    xr: std::ops::Range<f64>,
    yc: Y,
    base: f64,
    pts: &dyn Fn(&Series) -> Vec<(f64, f64)>,
) -> Result<(), ReportError> {
    let root = SVGBackend::with_string(svg, c.size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| chart_err(&c.title, e))?;
    let mut ch = ChartBuilder::on(&root)
        .caption(&c.title, ("sans-serif", 15))
        .margin(8)
        .x_label_area_size(38)
        .y_label_area_size(62)
        .build_cartesian_2d(xr, yc)
        .map_err(|e| chart_err(&c.title, e))?;
    let names = c.x_names.clone();
    let xfmt = move |v: &f64| -> String {
        if names.is_empty() {
            num(*v)
        } else if (v - v.round()).abs() < 1e-6 && v.round() >= 0.0 {
            names.get(v.round() as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    let n_x = if c.x_names.is_empty() {
        8
    } else {
        c.x_names.len() + 1
    };
    ch.configure_mesh()
        .x_desc(&c.x_desc)
        .y_desc(&c.y_desc)
        .x_labels(n_x)
        .y_labels(8)
        .x_label_formatter(&xfmt)
        .y_label_formatter(&|v: &f64| num(*v))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| chart_err(&c.title, e))?;
    for s in &c.series {
        let color = s.color;
        let p = pts(s);
        let anno = match s.kind {
            Kind::Line => ch.draw_series(LineSeries::new(p, color.stroke_width(2))),
            Kind::LineMarkers => {
                ch.draw_series(LineSeries::new(p.clone(), color.stroke_width(2)))
                    .map_err(|e| chart_err(&c.title, e))?;
                ch.draw_series(p.into_iter().map(|q| Circle::new(q, 3, color.filled())))
            }
            Kind::Markers(r) => ch.draw_series(p.into_iter().map(|q| Circle::new(q, r, color.filled()))),
            Kind::Bars(w) => ch.draw_series(
                p.into_iter()
                    .map(|(x, y)| Rectangle::new([(x - w / 2.0, base), (x + w / 2.0, y)], color.filled())),
            ),
        }
        .map_err(|e| chart_err(&c.title, e))?;
        if !s.name.is_empty() {
            anno.label(s.name.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
        }
    }
    if c.series.iter().any(|s| !s.name.is_empty()) {
        ch.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(200, 200, 200))
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(|e| chart_err(&c.title, e))?;
    }
    root.present().map_err(|e| chart_err(&c.title, e))?;
    Ok(())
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
