//! Summary statistics of timing and count samples: the one definition that every benchmark and
//! `vitastar bench` print.
//!
//! An empty sample has no mean and no median: both are NaN, never a panic. The median sorts a
//! copy with [`f64::total_cmp`] (a total order, so a NaN in the sample cannot make the sort
//! panic or lose values) and takes the middle value, or the mean of the two middle values when
//! the sample has an even length.

/// Arithmetic mean; NaN for an empty sample.
pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// Median (mean of the two middle values for an even length); NaN for an empty sample.
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Geometric mean of positive values (the exponential of the mean logarithm), for ratios such as
/// speed-ups; NaN for an empty sample.
pub fn geometric_mean(v: &[f64]) -> f64 {
    let logs: Vec<f64> = v.iter().map(|x| x.ln()).collect();
    mean(&logs).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_sample_has_no_mean_median_or_geometric_mean() {
        assert!(mean(&[]).is_nan());
        assert!(median(&[]).is_nan());
        assert!(geometric_mean(&[]).is_nan());
    }

    #[test]
    fn the_mean_is_the_sum_over_the_count() {
        assert_eq!(mean(&[1.0, 2.0, 6.0]), 3.0);
        assert_eq!(mean(&[2.5]), 2.5);
    }

    #[test]
    fn the_median_of_an_odd_length_is_the_middle_value() {
        assert_eq!(median(&[9.0, 1.0, 4.0]), 4.0);
        assert_eq!(median(&[7.0]), 7.0);
    }

    #[test]
    fn the_median_of_an_even_length_is_the_mean_of_the_two_middle_values() {
        assert_eq!(median(&[4.0, 1.0, 3.0, 10.0]), 3.5);
        assert_eq!(median(&[2.0, 1.0]), 1.5);
    }

    #[test]
    fn the_median_leaves_its_input_unsorted() {
        let v = [3.0, 1.0, 2.0];
        assert_eq!(median(&v), 2.0);
        assert_eq!(v, [3.0, 1.0, 2.0]);
    }

    #[test]
    fn a_nan_sorts_after_every_number_in_the_median() {
        assert_eq!(median(&[f64::NAN, 1.0, 2.0]), 2.0);
        assert!(median(&[f64::NAN, 1.0]).is_nan());
    }

    #[test]
    fn the_geometric_mean_is_the_exponential_of_the_mean_logarithm() {
        assert!((geometric_mean(&[2.0, 8.0]) - 4.0).abs() < 1e-12);
        assert!((geometric_mean(&[3.0]) - 3.0).abs() < 1e-12);
    }
}
