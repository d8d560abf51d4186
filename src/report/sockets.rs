//! A socket run's section (issue 38): per fixture position and socket, the consistency of
//! the nominal and calibrated models (the RMS distance of the predicted ball centres from
//! their mean) and the distortion of the known distances, on the positions the calibration
//! saw and those held out; the cross-validated settings; the estimated unknowns.

use super::ReportError;
use super::folder::{Folder, load};
use super::html::Page;
use super::plot::{self, CALIBRATED, Chart, Kind, NOMINAL, Series};
use crate::table::codec::columns::{SocketCrossValidation, SocketParameters, SocketVerification};

/// Whether the folder holds a socket run.
pub fn is_socket_run(f: &Folder) -> bool {
    f.one("socket_verification").is_some()
}

pub fn sections(p: &mut Page, f: &Folder) -> Result<(), ReportError> {
    let Some(e) = f.one("socket_verification") else {
        return Ok(());
    };
    let v: SocketVerification = load(&e.path)?;
    p.h2(
        "sockets",
        "Socket calibration: consistency and distortion per fixture position",
    );
    p.note(
        "Consistency: the RMS distance of a socket's predicted ball centres from their mean (0 for a perfect model and no play). \
         Distortion: the predicted distance between two sockets' means minus the known one. Held-out positions were used by \
         neither the fit nor its cross-validation.",
    );
    fixtures(p, &v);
    sockets_chart(p, &v)?;
    if let Some(e) = f.one("socket_cross_validation") {
        settings(p, &load(&e.path)?);
    }
    if let Some(e) = f.one("socket_parameters") {
        unknowns(p, &load(&e.path)?);
    }
    Ok(())
}

/// The row of `v` for (set, fixture, model, item).
fn find(v: &SocketVerification, set: &str, fixture: &str, model: &str, item: &str) -> Option<usize> {
    (0..v.model.len())
        .find(|&k| v.set[k] == set && v.fixture[k] == fixture && v.model[k] == model && v.item[k] == item)
}

/// Per set and fixture position: configurations, consistency and |distortion| of both models.
fn fixtures(p: &mut Page, v: &SocketVerification) {
    let mut keys: Vec<(String, String)> = Vec::new();
    for k in 0..v.model.len() {
        let key = (v.set[k].clone(), v.fixture[k].clone());
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    let dist = |set: &str, fixture: &str, model: &str| {
        (0..v.model.len())
            .filter(|&k| {
                v.set[k] == set
                    && v.fixture[k] == fixture
                    && v.model[k] == model
                    && v.metric[k] == "distortion"
            })
            .map(|k| v.value_m[k].abs())
            .fold(f64::NAN, f64::max)
    };
    let mm = |x: f64| {
        if x.is_finite() {
            format!("{:.4}", x * 1e3)
        } else {
            "–".into()
        }
    };
    let mut rows = Vec::new();
    for (set, fixture) in &keys {
        let (Some(n), Some(c)) = (
            find(v, set, fixture, "nominal", "all"),
            find(v, set, fixture, "calibrated", "all"),
        ) else {
            continue;
        };
        // A calibration worse than the nominal model on a position is flagged.
        let worse = v.value_m[c] > v.value_m[n];
        rows.push((
            worse,
            vec![
                set.replace('_', " "),
                fixture.clone(),
                v.n[n].to_string(),
                mm(v.value_m[n]),
                mm(v.value_m[c]),
                mm(dist(set, fixture, "nominal")),
                mm(dist(set, fixture, "calibrated")),
            ],
        ));
    }
    if rows.iter().any(|r| r.0) {
        p.warn("the calibration is less consistent than the nominal model on a fixture position (red row)");
    }
    p.table(
        &[
            "set",
            "fixture",
            "configurations",
            "consistency nominal (mm)",
            "consistency calibrated (mm)",
            "|distortion| nominal (mm)",
            "|distortion| calibrated (mm)",
        ],
        &rows,
        2,
    );
}

/// Per socket: nominal against calibrated consistency, log scale.
fn sockets_chart(p: &mut Page, v: &SocketVerification) -> Result<(), ReportError> {
    let sockets: Vec<usize> = (0..v.model.len())
        .filter(|&k| v.model[k] == "nominal" && v.metric[k] == "consistency_rms" && v.item[k] != "all")
        .collect();
    let mut c = Chart::new(
        "consistency per socket (log scale)",
        "",
        "RMS about the socket's mean (mm)",
    );
    c.log_y = true;
    c.x_names = sockets
        .iter()
        .map(|&k| {
            format!(
                "{}{}/{}",
                if v.set[k] == "held_out" { "held out " } else { "" },
                v.fixture[k],
                v.item[k]
            )
        })
        .collect();
    c.size = (760, 320);
    for (j, (model, colour)) in [("nominal", NOMINAL), ("calibrated", CALIBRATED)]
        .into_iter()
        .enumerate()
    {
        let pts = sockets
            .iter()
            .enumerate()
            .filter_map(|(x, &k)| {
                find(v, &v.set[k], &v.fixture[k], model, &v.item[k])
                    .map(|i| (x as f64 - 0.2 + 0.4 * j as f64, v.value_m[i] * 1e3))
            })
            .collect();
        c.series
            .push(Series::new(model, colour, Kind::Bars(0.35), pts).labelled());
    }
    p.figures(vec![plot::xy(&c)?]);
    Ok(())
}

/// The cross-validated settings, each with its held-out consistency.
fn settings(p: &mut Page, cv: &SocketCrossValidation) {
    let mut seen = Vec::new();
    let mut rows = Vec::new();
    for k in 0..cv.candidate.len() {
        let key = (cv.candidate[k].clone(), cv.lambda[k].to_bits(), cv.compliance[k]);
        if seen.contains(&key) {
            continue;
        }
        seen.push(key);
        rows.push((
            false,
            vec![
                cv.candidate[k].clone(),
                format!("{:.0e}", cv.lambda[k]),
                if cv.compliance[k] { "yes" } else { "no" }.into(),
                format!("{:.4}", cv.heldout_rms_m[k] * 1e3),
                if cv.chosen[k] { "chosen" } else { "" }.into(),
            ],
        ));
    }
    let mut held: Vec<&str> = Vec::new();
    for h in &cv.held_out {
        if !held.contains(&h.as_str()) {
            held.push(h);
        }
    }
    p.folded_table(
        &format!(
            "cross-validation: {} settings, folds holding out {}",
            rows.len(),
            held.join(", ")
        ),
        &["candidate", "λ", "compliance", "held-out consistency (mm)", ""],
        &rows,
        3,
    );
}

/// Every estimated unknown with its 1σ.
fn unknowns(p: &mut Page, t: &SocketParameters) {
    let rows: Vec<(bool, Vec<String>)> = (0..t.name.len())
        .map(|k| {
            (
                false,
                vec![
                    t.name[k].clone(),
                    format!("{:.6e}", t.value[k]),
                    format!("{:.2e}", t.std[k]),
                ],
            )
        })
        .collect();
    p.folded_table(
        &format!("the {} estimated unknowns with 1σ", rows.len()),
        &["unknown", "estimate (m, rad, rad/(N·m))", "1σ"],
        &rows,
        1,
    );
}
