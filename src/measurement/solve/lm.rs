//! The step of [`super::solve`]: Gauss–Newton first, a Levenberg–Marquardt trust region
//! when Gauss–Newton does not lower the cost, and the tests that say when to stop.
//!
//! On the stacked (weighted, prior-augmented) system J δ ≈ r with cost c = ‖r‖²:
//! - **Gauss–Newton** (the paper's eq. 7): δ = J⁺ r by SVD. Taken while it lowers the cost
//!   (beyond rounding: a rise of at most 1e-9 relative); near the optimum of a well-posed
//!   problem every step is, and the iteration is the paper's.
//! - **Levenberg–Marquardt** once a Gauss–Newton step fails: (JᵀJ + λ D) δ = Jᵀ r with
//!   D = diag of the largest JᵀJ diagonal seen so far per column (Moré's scaling, so the
//!   damping is invariant to the columns' units: metres, radians), λ from τ = 1e-4 of the
//!   largest D at the first failure. A step is taken when it lowers the cost; λ then follows
//!   Nielsen's rule, λ ← λ · max(1/3, 1 − (2ρ − 1)³) with ρ the gain ratio
//!   (actual over predicted reduction), and after a failure λ ← λ ν, ν ← 2ν (ν = 2 after a
//!   success). When λ falls below 1e-12 of the largest D, Gauss–Newton is tried again.
//!   Each damped step v is corrected for the curvature of the residual along it by
//!   Transtrum & Sethna's geodesic acceleration (one more residual evaluation per try):
//!   on a spherical wrist seen through one marker 92 mm from its centre (cond ≈ 1.3e5, every
//!   Gauss–Newton step overshooting) it halves the iterations of plain Levenberg–Marquardt
//!   (73 → 31, and 33 → 16 at cond 3e4: `experiment_humanoid_convergence`).
//! - **Stopping**: *converged* when the scaled gradient — the largest cosine between r and a
//!   column of J, max_k |J_kᵀ r| / (‖J_k‖ ‖r‖), Moré's gtol measure — is at most 1e-10, or
//!   when a step lowers the cost by less than 1e-14 relative, or (the paper's rule) a
//!   Gauss–Newton step changes the mean errors by less than the tolerance; *stalled* when no
//!   λ lowers the cost within 40 tries and the gradient has not vanished; *iteration cap*
//!   when `max_iterations` is reached first.

use nalgebra::{DMatrix, DVector};

/// Why an iteration ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// A stopping test was met (see the module docs); `by` names it.
    Converged { by: Test },
    /// `max_iterations` were taken before any test was met.
    IterationCap,
    /// No damping lowered the cost, yet the gradient had not vanished.
    Stalled,
}

/// The stopping test that ended a converged iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Test {
    /// The scaled gradient vanished.
    Gradient,
    /// A step lowered the cost by less than 1e-14 relative.
    Cost,
    /// A Gauss–Newton step changed the mean errors by less than the tolerance.
    Errors,
    /// No step lowers the cost and the scaled gradient is small (≤ 1e-6): a minimum to the
    /// precision of the arithmetic.
    NoDescent,
}

impl Status {
    /// `converged`, `iteration_cap` or `stalled` (the tables' and summaries' word).
    pub fn name(self) -> &'static str {
        match self {
            Status::Converged { .. } => "converged",
            Status::IterationCap => "iteration_cap",
            Status::Stalled => "stalled",
        }
    }

    pub fn is_converged(self) -> bool {
        matches!(self, Status::Converged { .. })
    }

    /// What a summary line says: "converged (gradient)", "iteration cap", "stalled".
    pub fn describe(self) -> String {
        match self {
            Status::Converged { by } => format!("converged ({})", by.name()),
            Status::IterationCap => "iteration cap reached".into(),
            Status::Stalled => "stalled: no step lowers the cost".into(),
        }
    }
}

impl Test {
    pub fn name(self) -> &'static str {
        match self {
            Test::Gradient => "gradient",
            Test::Cost => "cost",
            Test::Errors => "errors",
            Test::NoDescent => "no_descent",
        }
    }

    pub const ALL: [Test; 4] = [Test::Gradient, Test::Cost, Test::Errors, Test::NoDescent];
}

impl Status {
    /// The inverse of [`Status::name`] with [`Test::name`] (a table's `status`, `stop_test`).
    pub fn parse(status: &str, test: &str) -> Option<Status> {
        match status {
            "converged" => Test::ALL
                .into_iter()
                .find(|t| t.name() == test)
                .map(|by| Status::Converged { by }),
            "iteration_cap" => Some(Status::IterationCap),
            "stalled" => Some(Status::Stalled),
            _ => None,
        }
    }

    /// The test's name for a converged status, "" otherwise.
    pub fn test_name(self) -> &'static str {
        match self {
            Status::Converged { by } => by.name(),
            _ => "",
        }
    }
}

/// Scaled gradient below which the iteration has converged.
pub const GRADIENT_TOLERANCE: f64 = 1e-10;
/// Relative cost reduction below which an accepted step ends the iteration.
pub const COST_TOLERANCE: f64 = 1e-14;
/// Scaled gradient under which "no step lowers the cost" counts as converged.
const NO_DESCENT_GRADIENT: f64 = 1e-6;
/// Damping tries per iteration before the iteration has stalled.
const MAX_TRIES: usize = 40;

/// max_k |J_kᵀ r| / (‖J_k‖ ‖r‖): 0 at a stationary point whatever the columns' units.
pub fn scaled_gradient(h_diag: &DVector<f64>, g: &DVector<f64>, cost: f64) -> f64 {
    if cost <= 0.0 {
        return 0.0;
    }
    let rn = cost.sqrt();
    g.iter()
        .zip(h_diag.iter())
        .filter(|(_, h)| **h > 0.0)
        .map(|(g, h)| g.abs() / (h.sqrt() * rn))
        .fold(0.0, f64::max)
}

/// The damping state carried between iterations.
#[derive(Clone, Debug)]
pub struct Damping {
    /// λ; 0 = Gauss–Newton.
    pub lambda: f64,
    nu: f64,
    /// D: the largest JᵀJ diagonal seen per column.
    scale: Option<DVector<f64>>,
    pub enabled: bool,
}

/// One trial step: δ, and the reduction of the linear model it predicts.
pub struct Trial {
    pub delta: DVector<f64>,
    pub predicted: f64,
}

/// A damped step and the factor of JᵀJ + λD it was solved with (for the acceleration).
pub struct DampedTrial {
    pub trial: Trial,
    chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
}

/// The fraction h of the velocity at which the second directional derivative is taken.
pub const ACCEL_STEP: f64 = 0.1;
/// The largest ratio 2‖a‖/‖v‖ (D-scaled) of an accelerated step (Transtrum & Sethna's α).
const ACCEL_RATIO: f64 = 0.75;

impl Damping {
    pub fn new(enabled: bool) -> Self {
        Damping {
            lambda: 0.0,
            nu: 2.0,
            scale: None,
            enabled,
        }
    }

    /// Records this iteration's JᵀJ diagonal in D.
    pub fn observe(&mut self, h: &DMatrix<f64>) {
        let d = h.diagonal();
        match &mut self.scale {
            Some(s) if s.len() == d.len() => {
                for (s, x) in s.iter_mut().zip(d.iter()) {
                    *s = s.max(*x);
                }
            }
            _ => self.scale = Some(d),
        }
    }

    fn dmax(&self) -> f64 {
        self.scale
            .as_ref()
            .map_or(0.0, |s| s.iter().cloned().fold(0.0, f64::max))
    }

    /// The damped step (the velocity) v: (JᵀJ + λ D) v = Jᵀ r at the current λ (None when
    /// singular).
    pub fn damped(&self, h: &DMatrix<f64>, g: &DVector<f64>) -> Option<DampedTrial> {
        let s = self.scale.as_ref()?;
        let floor = 1e-12 * self.dmax();
        let mut hl = h.clone();
        for i in 0..h.nrows() {
            hl[(i, i)] += self.lambda * s[i].max(floor);
        }
        let chol = hl.cholesky()?;
        let delta = chol.solve(g);
        // c0 − ‖r − J δ‖² = 2 δᵀg − δᵀ JᵀJ δ
        let predicted = 2.0 * delta.dot(g) - (h * &delta).dot(&delta);
        Some(DampedTrial {
            trial: Trial { delta, predicted },
            chol,
        })
    }

    /// Geodesic acceleration (Transtrum & Sethna 2012): with the residual r(δ) ≈ r − J δ of
    /// the model moved by δ, r_vv ≈ (2/h²) (r(h v) − r(0) + h J v) is its second derivative
    /// along v,
    /// a = (JᵀJ + λD)⁻¹ Jᵀ r_vv the correction of the velocity for the curvature, and the
    /// step v + a/2; refused (None: damp harder) when 2‖a‖/‖v‖ > 0.75 in the D norm.
    /// `a_mat`, `b`: the stacked J and r (prior rows last, linear: no curvature); `r_h`:
    /// the residual rows at h v.
    pub fn accelerated(
        &self,
        t: DampedTrial,
        a_mat: &DMatrix<f64>,
        b: &DVector<f64>,
        r_h: &DVector<f64>,
    ) -> Option<Trial> {
        let v = &t.trial.delta;
        let n = r_h.len();
        let jv = a_mat.rows(0, n) * v * ACCEL_STEP;
        let rvv = (r_h - b.rows(0, n) + jv) * (2.0 / (ACCEL_STEP * ACCEL_STEP));
        let acc = t.chol.solve(&(a_mat.rows(0, n).transpose() * rvv));
        let s = self.scale.as_ref()?;
        let dnorm = |x: &DVector<f64>| x.iter().zip(s.iter()).map(|(x, d)| x * x * d).sum::<f64>().sqrt();
        let (na, nv) = (dnorm(&acc), dnorm(v));
        if !(2.0 * na <= ACCEL_RATIO * nv) {
            return None;
        }
        let delta = v + acc * 0.5;
        Some(Trial {
            delta,
            predicted: t.trial.predicted,
        })
    }

    /// After a rejected step: start damping (from Gauss–Newton) or damp harder. False when
    /// the tries are used up or damping is off.
    pub fn reject(&mut self, tries: usize) -> bool {
        if !self.enabled || tries >= MAX_TRIES {
            return false;
        }
        if self.lambda == 0.0 {
            self.lambda = 1e-4 * self.dmax();
            self.nu = 2.0;
        } else {
            self.lambda *= self.nu;
            self.nu *= 2.0;
        }
        self.lambda.is_finite() && self.lambda > 0.0
    }

    /// After an accepted damped step with gain ratio ρ: Nielsen's update; back to
    /// Gauss–Newton once λ is negligible.
    pub fn accept(&mut self, rho: f64) {
        if self.lambda == 0.0 {
            return;
        }
        let f = 1.0 - (2.0 * rho - 1.0).powi(3);
        self.lambda *= f.max(1.0 / 3.0);
        self.nu = 2.0;
        if self.lambda < 1e-12 * self.dmax() {
            self.lambda = 0.0;
        }
    }

    /// Whether "no step lowers the cost" at this scaled gradient is a minimum.
    pub fn no_descent_status(gradient: f64) -> Status {
        if gradient <= NO_DESCENT_GRADIENT {
            Status::Converged { by: Test::NoDescent }
        } else {
            Status::Stalled
        }
    }
}
