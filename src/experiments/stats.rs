//! The two summaries of success counts the report prints.

/// The 0.975 quantile of the standard normal distribution (two-sided 95%).
pub const Z95: f64 = 1.959_963_984_540_054;

/// Mean and standard deviation of `n` binary outcomes with `k` ones: `p = k/n` and
/// `sqrt(p (1 - p))`.
///
/// This is the paper's protocol ("the mean and variance is calculated across all
/// trajectories", Table 1's caption): pool every seed's trajectories, then take the
/// *population* standard deviation (numpy's `np.std`, `ddof = 0`, what the authors' Python
/// scripts compute). `None` when `n = 0`.
pub fn binary_mean_std(k: u64, n: u64) -> Option<(f64, f64)> {
    if n == 0 || k > n {
        return None;
    }
    let p = k as f64 / n as f64;
    Some((p, (p * (1.0 - p)).sqrt()))
}

/// The Wilson score interval for `k` successes in `n` trials at normal quantile `z`
/// (`Z95` for 95%).
///
/// `(p + z²/2n ± z sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n)` with `p = k/n`. Unlike the normal
/// approximation it stays inside [0, 1] and is informative at `k = 0` and `k = n`, where
/// most of our cells are. `None` when `n = 0`.
pub fn wilson(k: u64, n: u64, z: f64) -> Option<(f64, f64)> {
    if n == 0 || k > n {
        return None;
    }
    let n_f = n as f64;
    let p = k as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let center = (p + z2 / (2.0 * n_f)) / denom;
    let half = z / denom * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt();
    // At k = 0 and k = n the exact bound is 0 (resp. 1); rounding could put it a hair off.
    let lo = if k == 0 {
        0.0
    } else {
        (center - half).max(0.0)
    };
    let hi = if k == n {
        1.0
    } else {
        (center + half).min(1.0)
    };
    Some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 5e-7
    }

    /// Reference values: the formula evaluated independently in Python (7 decimals); 5/10
    /// is the textbook (0.2366, 0.7634) of statsmodels' `proportion_confint(method="wilson")`,
    /// and k = 0 / k = n match the closed forms z²/(n+z²) and n/(n+z²).
    #[test]
    fn wilson_known_values() {
        let cases = [
            (0, 10, 0.0, 0.2775328),
            (10, 10, 0.7224672, 1.0),
            (5, 10, 0.2365931, 0.7634069),
            (1, 20, 0.0088814, 0.2361312),
            (0, 3000, 0.0, 0.0012788),
            (2850, 3000, 0.9416094, 0.9572397),
        ];
        for (k, n, lo, hi) in cases {
            let (l, h) = wilson(k, n, Z95).unwrap();
            assert!(
                close(l, lo) && close(h, hi),
                "{k}/{n}: ({l}, {h}) vs ({lo}, {hi})"
            );
        }
        assert_eq!(wilson(0, 0, Z95), None);
        assert_eq!(wilson(3, 2, Z95), None);
    }

    #[test]
    fn wilson_contains_p_and_shrinks_with_n() {
        for n in [1u64, 7, 60, 1000] {
            for k in 0..=n.min(60) {
                let (l, h) = wilson(k, n, Z95).unwrap();
                let p = k as f64 / n as f64;
                assert!(0.0 <= l && l <= p && p <= h && h <= 1.0);
            }
        }
        let w = |n: u64| {
            let (l, h) = wilson(n / 2, n, Z95).unwrap();
            h - l
        };
        assert!(w(3000) < w(60) && w(60) < w(20));
    }

    #[test]
    fn mean_std_is_the_population_std() {
        // 50 of 60: the paper's 0.83 ± 0.37 cell.
        let (m, s) = binary_mean_std(50, 60).unwrap();
        assert!((m - 0.8333333).abs() < 1e-6 && (s - 0.3726780).abs() < 1e-6);
        assert_eq!(binary_mean_std(0, 60), Some((0.0, 0.0)));
        assert_eq!(binary_mean_std(60, 60), Some((1.0, 0.0)));
        assert_eq!(binary_mean_std(0, 0), None);
    }
}
