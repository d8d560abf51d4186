//! The axes' ticks: padded ranges, 1-2-5 linear ticks, log ticks labelled whatever the range
//! (linear ones within about a decade), whole-number ticks for counts, and their labels; an
//! `Axis` wrapper gives plotters these ticks instead of its own.

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::prelude::*;

/// A range around `lo..hi` with a margin (a unit range around a single value).
pub(super) fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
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
pub(super) fn clean(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// A step of 1, 2 or 5 × 10^k near `span / target`, at least 1 on a whole-number axis.
pub(super) fn nice_step(span: f64, target: usize, integer: bool) -> f64 {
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
pub(super) fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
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
pub(super) struct Axis<R> {
    pub(super) inner: R,
    pub(super) ticks: Ticks,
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
pub(super) const TARGET_TICKS: usize = 6;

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
