//! The sample statistics every layer uses (means over realisations, standard errors), in one
//! place so that a table, a figure and a test compute them the same way, to the bit.

/// Arithmetic mean, summed in order; NaN for no values.
pub fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// Unbiased sample variance about `mean`; 0 for fewer than two values.
pub fn sample_variance(xs: &[f64], mean: f64) -> f64 {
    if xs.len() < 2 {
        return 0.0;
    }
    xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (xs.len() as f64 - 1.0)
}

/// Standard error of the mean, sqrt(s² / n); 0 for fewer than two values.
pub fn standard_error(xs: &[f64]) -> f64 {
    (sample_variance(xs, mean(xs)) / xs.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn against_hand_computed_values() {
        let xs = [1.0, 2.0, 4.0, 9.0];
        assert_eq!(mean(&xs), 4.0);
        // Deviations -3, -2, 0, 5: sum of squares 38, over n - 1 = 3.
        assert_eq!(sample_variance(&xs, 4.0), 38.0 / 3.0);
        assert_eq!(standard_error(&xs), (38.0f64 / 3.0 / 4.0).sqrt());
        assert_eq!(standard_error(&[3.0]), 0.0);
        assert!(mean(&[]).is_nan());
        assert!(standard_error(&[1.0, f64::NAN]).is_nan());
    }
}
