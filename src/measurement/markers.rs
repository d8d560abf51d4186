//! The tool frame of a marker body. In the `markers` kind the tool frame is a gauge (any
//! change of it is undone by the offsets, see [`super::unknowns`]); tying it to the markers
//! gives it a meaning: origin at marker 1, x towards marker 2, marker 3 in the xy-plane —
//! the convention of an SMR nest ([`crate::geometry::frame_of_three_points`]), so a nest
//! calibrated as three markers and as a 6D nest pose has the same tool frame. This takes
//! three non-collinear markers; with one or two the tool frame's rotation is not fixed by
//! the markers (3 or 5 of its 6 components, [`super::unknowns::tool_components_identified`]).

use super::Estimate;
use crate::geometry::frame_of_three_points;

/// Why the tool frame cannot be tied to the markers.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LayoutError {
    #[error(
        "{0} marker(s): tying the tool frame to the markers takes 3 non-collinear ones (with fewer, only 3 or 5 of the tool frame's 6 components are fixed by them); hold the tool frame instead (marker_frame = false) or use measurement = point for one marker"
    )]
    TooFew(usize),
    #[error(
        "markers 1, 2 and 3 are collinear or coincident (offsets {0}): they do not fix the tool frame's rotation; hold the tool frame instead (marker_frame = false)"
    )]
    Collinear(String),
}

/// Re-expresses the estimate with its tool frame at the marker frame: T_{n,n+1}(0) ← T F,
/// m_j ← F⁻¹ m_j with F = frame_of_three_points(m_1, m_2, m_3). Predictions do not change.
pub fn tie_tool_to_markers(est: &mut Estimate) -> Result<(), LayoutError> {
    let m = &est.offsets;
    if m.len() < 3 {
        return Err(LayoutError::TooFew(m.len()));
    }
    let f = frame_of_three_points(&m[0], &m[1], &m[2]).ok_or_else(|| {
        LayoutError::Collinear(
            m[..3]
                .iter()
                .map(|x| format!("({:.1}, {:.1}, {:.1}) mm", x.x * 1e3, x.y * 1e3, x.z * 1e3))
                .collect::<Vec<_>>()
                .join(", "),
        )
    })?;
    let n = est.model.n_joints();
    est.model.frames[n] = est.model.frames[n] * f;
    let inv = f.inverse();
    for x in &mut est.offsets {
        *x = inv.transform_point(x);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::pa10;
    use nalgebra::Vector3;

    #[test]
    fn tying_keeps_every_prediction_and_needs_three_non_collinear_markers() {
        let model = pa10();
        let offsets = vec![
            Vector3::new(0.05, 0.01, 0.0),
            Vector3::new(-0.02, 0.05, 0.01),
            Vector3::new(-0.03, -0.04, 0.02),
            Vector3::new(0.0, 0.0, 0.08),
        ];
        let mut est = Estimate {
            model: model.clone(),
            torques: None,
            offsets: offsets.clone(),
        };
        tie_tool_to_markers(&mut est).unwrap();
        let q = crate::sim::paper_home_pose();
        let (a, b) = (model.fk_unchecked(&q).end, est.model.fk_unchecked(&q).end);
        for (m0, m1) in offsets.iter().zip(&est.offsets) {
            assert!((a.transform_point(m0) - b.transform_point(m1)).norm() < 1e-14);
        }
        assert!(
            est.offsets[0].norm() < 1e-15 && est.offsets[1].y.abs() < 1e-15 && est.offsets[2].z.abs() < 1e-15
        );
        let mut two = Estimate {
            model: model.clone(),
            torques: None,
            offsets: offsets[..2].to_vec(),
        };
        assert_eq!(tie_tool_to_markers(&mut two), Err(LayoutError::TooFew(2)));
        let mut line = Estimate {
            model,
            torques: None,
            offsets: vec![Vector3::zeros(), Vector3::x() * 0.05, Vector3::x() * 0.1],
        };
        let e = tie_tool_to_markers(&mut line).unwrap_err();
        assert!(e.to_string().contains("collinear"), "{e}");
    }
}
