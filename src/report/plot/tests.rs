//! The charts' ticks, legends and SVG output.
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
