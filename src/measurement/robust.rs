//! Robust loss by iteratively reweighted least squares (IRLS): every iteration weighs each
//! pose's rows by √w_i, w_i from its residual norm e_i = ‖r_i‖ relative to a robust scale,
//! the median s = median_i e_i, u_i = e_i / s:
//! - **Huber**: w = 1 for u ≤ c, c/u above (a pose more than c medians off counts
//!   linearly, not quadratically);
//! - **Cauchy**: w = 1 / (1 + (u/c)²) (a gross outlier's weight goes to zero);
//!
//! with c = 2 (the residual norms of a 6D pose spread to about twice their median when
//! nothing is wrong, so a clean pose keeps w ≈ 1). `l2` is the paper's plain least squares
//! (no weights at all).

use super::{Data, Estimate, Measure};

/// The loss of the calibration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Loss {
    #[default]
    L2,
    Huber,
    Cauchy,
}

/// Tuning constant c, in medians of the residual norm.
pub const C: f64 = 2.0;

impl Loss {
    pub const ALL: [Loss; 3] = [Loss::L2, Loss::Huber, Loss::Cauchy];

    pub fn name(&self) -> &'static str {
        match self {
            Loss::L2 => "l2",
            Loss::Huber => "huber",
            Loss::Cauchy => "cauchy",
        }
    }

    /// IRLS weights of residual norms `e` (None for `l2`).
    pub fn weights(&self, e: &[f64]) -> Option<Vec<f64>> {
        if *self == Loss::L2 || e.is_empty() {
            return None;
        }
        let mut sorted = e.to_vec();
        sorted.sort_by(f64::total_cmp);
        let s = sorted[sorted.len() / 2].max(1e-12);
        Some(
            e.iter()
                .map(|x| {
                    let u = x / s;
                    match self {
                        Loss::Huber => {
                            if u <= C {
                                1.0
                            } else {
                                C / u
                            }
                        }
                        _ => 1.0 / (1.0 + (u / C).powi(2)),
                    }
                })
                .collect(),
        )
    }
}

impl std::str::FromStr for Loss {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Loss::ALL
            .into_iter()
            .find(|l| l.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown loss '{s}': l2, huber or cauchy"))
    }
}

impl std::fmt::Display for Loss {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// ‖r_i‖ of every pose (the kind's weighted residual, rows not seen are zero).
pub fn residual_norms(est: &Estimate, data: &Data, meas: &Measure) -> Vec<f64> {
    let mut rb = vec![0.0; meas.rows()];
    (0..data.len())
        .map(|i| {
            meas.residual_into(est, &est.fk_of(data, i), data.observed(i), &mut rb);
            rb.iter().map(|x| x * x).sum::<f64>().sqrt()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_spare_clean_poses_and_cut_outliers() {
        let e = [1.0, 1.1, 0.9, 1.2, 0.8, 10.0];
        assert!(Loss::L2.weights(&e).is_none());
        let h = Loss::Huber.weights(&e).unwrap();
        assert!(h[..5].iter().all(|w| *w == 1.0));
        assert!((h[5] - C / (10.0 / 1.1)).abs() < 1e-12);
        let c = Loss::Cauchy.weights(&e).unwrap();
        assert!(c[..5].iter().all(|w| *w > 0.7) && c[5] < 0.05, "{c:?}");
        assert_eq!("Huber".parse::<Loss>(), Ok(Loss::Huber));
        assert!("l1".parse::<Loss>().unwrap_err().contains("cauchy"));
    }
}
