//! Numeric predicates of the leaf layer (no poecal imports).

/// Whether `x` is a positive, finite number (false for NaN, ±∞, zero and below): what a
/// scale, a weight, a rate or a tolerance read from a file or a flag must be.
pub fn positive_finite(x: f64) -> bool {
    x > 0.0 && x.is_finite()
}

#[cfg(test)]
mod tests {
    #[test]
    fn only_positive_finite_numbers_pass() {
        for (x, ok) in [
            (1e-9, true),
            (0.0, false),
            (-1.0, false),
            (f64::NAN, false),
            (f64::INFINITY, false),
        ] {
            assert_eq!(super::positive_finite(x), ok, "{x}");
        }
    }
}
