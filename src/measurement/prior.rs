//! What a calibration estimates and what it may assume: named **candidate models** (subsets
//! of the identifiable parameters, as FIGAROH's calibration levels) and a Gaussian **prior**
//! on the parameters' change from the start, for maximum-a-posteriori (MAP) least squares.
//!
//! MAP: with x the parameters' total change from the starting estimate (the sum of the
//! steps δ of eq. 8), the solver minimises
//!   ‖r(x)‖² + λ Σ_k (x_k / σ_k)²,
//! r the kind's weighted residuals. Gauss–Newton on the augmented system
//!   [ J ; √λ diag(1/σ) ] δ = [ r ; −√λ x/σ ]
//! gives the step. With λ = σ_e², the variance of one residual row, this is the MAP estimate
//! under a prior x_k ~ N(0, σ_k²) and row errors ~ N(0, σ_e²): λ = 1e-6 says "rows err by
//! about 1 mm (1 mrad)". λ = 0 is the paper's plain least squares (no prior rows at all).
//!
//! Default σ per block, and why:
//! - **base** (frame 0: where the robot stands in the measurement frame) and **tool** (the
//!   last frame: the T-Mac / nest mounting) are loose, 0.1 m / 0.1 rad: a registration leaves
//!   them centimetres and degrees off, and nothing but the data knows them.
//! - **link geometry** (the frames between joints) is tighter, 10 mm / 10 mrad. Machined
//!   parts are within a millimetre of their drawings, but a calibration's link parameters
//!   also absorb what the geometry cannot model exactly (gravity deflection and gear errors
//!   that vary smoothly over the poses), and that part generalises to poses not measured: on
//!   the simulated sessions with real-sized unmodelled errors (`poecal bench accuracy`) a
//!   2 mm / 2 mrad prior made every MAP fit worse than plain least squares, 10 mm / 10 mrad at
//!   λ = 1e-6 better on 15, 20 and 30 poses.
//! - **marker offsets** (markers kind) are loose, 0.1 m: placed by hand.
//! - **joint compliances** (with inertias, [`crate::model::compliance`]) 1e-3 rad/(N·m): the
//!   top of what geared arms show (1e-4 … 1e-3 on a humanoid's harmonic drives), so the prior
//!   keeps a compliance the data do not support near zero without holding back one they do;
//!   a prismatic joint's 1e-5 m/N (a lift under tens of kilograms gives by tenths of a
//!   millimetre, not by metres).

use super::{MeasurementKind, Unknowns};
use crate::model::Model;
use nalgebra::DVector;

/// A named candidate model: which parameters a calibration estimates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Candidate {
    /// Base and tool frames only (all six components of each that the kind can see).
    BaseTool,
    /// Joint offsets (the rotation about each joint's axis, ωz of the frame before it) plus
    /// base and tool: joints 2 to n−1 (joint 1's offset is the base's ωz, the last joint's
    /// commutes with the tool frame's).
    OffsetsBaseTool,
    /// The full identifiable set (the paper's).
    #[default]
    Full,
}

impl Candidate {
    pub const ALL: [Candidate; 3] = [Candidate::BaseTool, Candidate::OffsetsBaseTool, Candidate::Full];

    pub fn name(&self) -> &'static str {
        match self {
            Candidate::BaseTool => "base_tool",
            Candidate::OffsetsBaseTool => "offsets_base_tool",
            Candidate::Full => "full",
        }
    }

    /// The unknowns of this candidate for `kind` (for `full`: [`Unknowns::for_kind`]; the
    /// others keep the kind's restrictions on the tool frame and its marker offsets, and
    /// only the columns the kind can identify on this robot together:
    /// [`super::identifiable::identifiable_subset`]).
    pub fn unknowns(&self, model: &Model, kind: MeasurementKind, n_markers: usize) -> Unknowns {
        let mut unk = Unknowns::for_kind(model, kind, n_markers);
        if *self == Candidate::Full {
            return unk;
        }
        let n = model.n_joints();
        let tool_ok = |c: usize| kind.get().identifies_tool_component(c);
        let mut cols: Vec<(usize, usize)> = (0..6).map(|c| (0, c)).collect();
        if *self == Candidate::OffsetsBaseTool {
            // Joint 1's offset is the base's ωz; the last joint's is the tool's (it commutes).
            cols.extend((1..n.saturating_sub(1)).map(|f| (f, 5)));
        }
        cols.extend((0..6).filter(|c| tool_ok(*c)).map(|c| (n, c)));
        // Base and tool first: a joint offset that duplicates one of theirs is the one dropped.
        cols.sort_by_key(|&(f, c)| (f != 0 && f != n, f, c));
        unk.frames.columns = super::identifiable::identifiable_subset(model, kind, n_markers, &cols);
        unk
    }
}

impl std::str::FromStr for Candidate {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Candidate::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown candidate model '{s}': base_tool, offsets_base_tool or full"))
    }
}

impl std::fmt::Display for Candidate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A Gaussian prior on the parameters' change from the start, and its strength λ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prior {
    /// Strength λ (the variance of one weighted residual row: m², rad² for unit weights).
    pub lambda: f64,
    /// 1σ of the base frame's translation (m) and rotation (rad) components.
    pub base_m: f64,
    pub base_rad: f64,
    /// 1σ of the tool frame.
    pub tool_m: f64,
    pub tool_rad: f64,
    /// 1σ of the link frames in between.
    pub link_m: f64,
    pub link_rad: f64,
    /// 1σ of each marker offset coordinate (m).
    pub marker_m: f64,
    /// 1σ of each revolute joint's compliance (rad/(N·m)).
    pub compliance: f64,
    /// 1σ of each prismatic joint's compliance (m/N).
    pub compliance_m_per_n: f64,
}

impl Default for Prior {
    /// λ = 0 (off) and the documented σ (see the module docs).
    fn default() -> Self {
        Prior {
            lambda: 0.0,
            base_m: 0.1,
            base_rad: 0.1,
            tool_m: 0.1,
            tool_rad: 0.1,
            link_m: 0.01,
            link_rad: 0.01,
            marker_m: 0.1,
            compliance: 1e-3,
            compliance_m_per_n: 1e-5,
        }
    }
}

impl Prior {
    /// Whether the prior adds rows (λ > 0).
    pub fn is_on(&self) -> bool {
        self.lambda > 0.0
    }

    /// σ_k of each unknown.
    pub fn sigmas(&self, model: &Model, unk: &Unknowns) -> Vec<f64> {
        let n = model.n_joints();
        let mut s: Vec<f64> = unk
            .frames
            .columns
            .iter()
            .map(|&(f, c)| {
                let (m, r) = if f == 0 {
                    (self.base_m, self.base_rad)
                } else if f == n {
                    (self.tool_m, self.tool_rad)
                } else {
                    (self.link_m, self.link_rad)
                };
                if c < 3 { m } else { r }
            })
            .collect();
        s.extend(unk.compliance.iter().map(|&i| match model.joints[i].kind {
            crate::model::JointKind::Revolute => self.compliance,
            crate::model::JointKind::Prismatic => self.compliance_m_per_n,
        }));
        s.extend(std::iter::repeat_n(self.marker_m, 3 * unk.n_markers));
        s
    }

    /// The prior rows' weights √λ / σ_k (None when off).
    pub fn weights(&self, model: &Model, unk: &Unknowns) -> Option<DVector<f64>> {
        self.is_on().then(|| {
            let sl = self.lambda.sqrt();
            DVector::from_iterator(unk.len(), self.sigmas(model, unk).into_iter().map(|s| sl / s))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pa10() -> Model {
        Model::from_toml_str(include_str!("../../datasets/models/pa10.toml"), "pa10").unwrap()
    }

    #[test]
    fn candidates_nest_and_respect_the_kind() {
        let m = pa10();
        let k = crate::measurement::kinds::POSE;
        let bt = Candidate::BaseTool.unknowns(&m, k, 0);
        let ob = Candidate::OffsetsBaseTool.unknowns(&m, k, 0);
        let full = Candidate::Full.unknowns(&m, k, 0);
        assert_eq!((bt.len(), ob.len(), full.len()), (12, 17, 34));
        assert!(bt.frames.columns.iter().all(|c| ob.frames.columns.contains(c)));
        let pt = Candidate::BaseTool.unknowns(&m, crate::measurement::kinds::POINT, 1);
        assert_eq!(pt.len(), 9);
        let mk = Candidate::OffsetsBaseTool.unknowns(&m, crate::measurement::kinds::MARKERS, 3);
        assert!(mk.frames.columns.iter().all(|&(f, _)| f != 7));
        assert_eq!(mk.len(), 6 + 5 + 9);
        assert_eq!(
            "Offsets_Base_Tool".parse::<Candidate>(),
            Ok(Candidate::OffsetsBaseTool)
        );
        assert!("links".parse::<Candidate>().unwrap_err().contains("base_tool"));
    }

    #[test]
    fn prior_weights_follow_the_blocks() {
        let m = pa10();
        let unk = Candidate::Full.unknowns(&m, crate::measurement::kinds::POSE, 0);
        assert!(Prior::default().weights(&m, &unk).is_none());
        let p = Prior {
            lambda: 1e-6,
            ..Prior::default()
        };
        let w = p.weights(&m, &unk).unwrap();
        for (k, &(f, _)) in unk.frames.columns.iter().enumerate() {
            let want = if f == 0 || f == 7 { 1e-3 / 0.1 } else { 1e-3 / 0.01 };
            assert!((w[k] - want).abs() < 1e-12);
        }
    }
}
