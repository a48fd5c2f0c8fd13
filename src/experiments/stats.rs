//! The summaries of success counts the report prints: the paper's pooled mean ± std, the
//! pooled-episode Wilson interval, the seed-level t-interval, and the check whether a mean ±
//! std pair can come from binary outcomes at all.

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

/// `P(|T| < t)` for Student's t with `df` degrees of freedom (`df >= 1`, `t >= 0`).
///
/// The closed forms of Abramowitz & Stegun 26.7.3 (odd `df`) and 26.7.4 (even `df`) with
/// `theta = atan(t / sqrt(df))`: finite sums of about `df / 2` terms, so no special function
/// is needed (the quantiles it gives match the reference table to 1e-9, see the tests).
///
/// # Complexity
/// O(df).
pub fn t_two_sided_cdf(t: f64, df: u32) -> f64 {
    let theta = (t / f64::from(df).sqrt()).atan();
    let (s, c) = theta.sin_cos();
    let c2 = c * c;
    if df % 2 == 1 {
        // 2/pi [theta + sin(theta) (cos + 2/3 cos^3 + 2·4/(3·5) cos^5 + ...)], up to cos^(df-2).
        let mut sum = 0.0;
        if df > 1 {
            let mut term = c;
            sum = term;
            let mut j = 1;
            while j + 2 < df {
                term *= c2 * f64::from(j + 1) / f64::from(j + 2);
                sum += term;
                j += 2;
            }
        }
        2.0 / std::f64::consts::PI * (theta + s * sum)
    } else {
        // sin(theta) [1 + 1/2 cos^2 + 1·3/(2·4) cos^4 + ...], up to cos^(df-2).
        let mut term = 1.0;
        let mut sum = 1.0;
        let mut j = 1;
        while j + 1 < df {
            term *= c2 * f64::from(j) / f64::from(j + 1);
            sum += term;
            j += 2;
        }
        s * sum
    }
}

/// The two-sided quantile `t` with `P(|T| < t) = level` (e.g. `level = 0.95` gives the 0.975
/// quantile), by bisection of [`t_two_sided_cdf`] to the last bit. `None` unless
/// `0 < level < 1` and `df >= 1`.
///
/// # Complexity
/// O(df) per step, at most about 1100 bisection steps (until the bracket stops shrinking in `f64`).
pub fn t_quantile(level: f64, df: u32) -> Option<f64> {
    if df == 0 || !(level > 0.0 && level < 1.0) {
        return None;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while t_two_sided_cdf(hi, df) < level {
        hi *= 2.0;
        if !hi.is_finite() {
            return None;
        }
    }
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return Some(hi);
        }
        if t_two_sided_cdf(mid, df) < level {
            lo = mid;
        } else {
            hi = mid;
        }
    }
}

/// The mean over seeds of per-seed success rates, with a 95% t-interval over the seeds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeedInterval {
    /// Seeds.
    pub n: usize,
    /// Mean of the per-seed rates.
    pub mean: f64,
    /// Sample standard deviation of the per-seed rates (`ddof = 1`).
    pub sd: f64,
    /// `mean - t sd / sqrt(n)`, clipped to [0, 1].
    pub lo: f64,
    /// `mean + t sd / sqrt(n)`, clipped to [0, 1].
    pub hi: f64,
}

/// The seed-level 95% interval `mean ± t_{0.975, n-1} sd / sqrt(n)` of per-seed rates, clipped
/// to [0, 1] (a rate cannot leave it). It treats each seed's rate as one draw, so the
/// seed-to-seed variance of training is what it measures; with all seeds equal it has width 0.
/// `None` for fewer than 2 seeds.
pub fn seed_interval(rates: &[f64]) -> Option<SeedInterval> {
    let n = rates.len();
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let mean = rates.iter().sum::<f64>() / nf;
    let var = rates.iter().map(|r| (r - mean) * (r - mean)).sum::<f64>() / (nf - 1.0);
    let sd = var.sqrt();
    let t = t_quantile(0.95, u32::try_from(n - 1).ok()?)?;
    let half = t * sd / nf.sqrt();
    Some(SeedInterval {
        n,
        mean,
        sd,
        lo: (mean - half).max(0.0),
        hi: (mean + half).min(1.0),
    })
}

/// Whether a printed `mean ± std` (both rounded to `decimals` places) can come from `n` binary
/// outcomes with the population std: the `k` in `0..=n` whose `k/n` rounds to `mean` and
/// `sqrt(p (1 - p))` to `std`, or `None` when no `k` does.
///
/// "Rounds to" means within half a unit of the last place (plus 1e-9 for the binary
/// representation of the printed decimals), so both roundings of a tie count.
pub fn binary_witness(mean: f64, std: f64, n: u64, decimals: i32) -> Option<u64> {
    let half = 0.5 * 10f64.powi(-decimals) + 1e-9;
    (0..=n).find(|&k| {
        binary_mean_std(k, n)
            .is_some_and(|(p, s)| (p - mean).abs() <= half && (s - std).abs() <= half)
    })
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

    /// Two-sided 95% points `t_{0.975, df}`. df = 1 and 2 against their closed forms
    /// (`tan(0.475 pi)` and `0.95 / sqrt(2 · 0.975 · 0.025)`); df = 3..10 and 29 against the
    /// standard t table (NIST/SEMATECH e-Handbook of Statistical Methods, §1.3.6.7.2,
    /// 12.706, 4.303, 3.182, ...: 3 decimals) refined to 12 digits with mpmath 1.3.0 (the
    /// root of `betainc(df/2, 1/2, 0, df/(df+t^2), regularized=True)/2 = 0.025` at 30 digits;
    /// the same digits as R's `qt(0.975, df)`).
    #[test]
    fn t_quantiles_match_the_table() {
        let cases = [
            (1, 12.706_204_736_174_7),
            (2, 4.302_652_729_749_46),
            (3, 3.182_446_305_283_71),
            (4, 2.776_445_105_197_79),
            (5, 2.570_581_835_636_32),
            (6, 2.446_911_851_144_97),
            (7, 2.364_624_251_592_79),
            (8, 2.306_004_135_204_17),
            (9, 2.262_157_162_798_21),
            (10, 2.228_138_851_986_27),
            (29, 2.045_229_642_132_7),
        ];
        for (df, want) in cases {
            let t = t_quantile(0.95, df).unwrap();
            assert!((t - want).abs() < 1e-9, "df {df}: {t} vs {want}");
        }
        assert!(((0.475 * std::f64::consts::PI).tan() - cases[0].1).abs() < 1e-9);
        assert!((0.95 / (2.0f64 * 0.975 * 0.025).sqrt() - cases[1].1).abs() < 1e-9);
        // The 0.995 point of df = 4 (99% two-sided): 4.604095 in the same table.
        assert!((t_quantile(0.99, 4).unwrap() - 4.604_094_871_349_99).abs() < 1e-9);
        assert_eq!(t_quantile(0.95, 0), None);
        assert_eq!(t_quantile(1.0, 3), None);
    }

    /// Hand-computed: rates 0.9, 0.95, 1.0 have mean 0.95, sd 0.05, half-width
    /// 4.302653 · 0.05 / sqrt(3) = 0.1242068; 0.2, 0.4 have sd 0.1414214 and half-width
    /// 12.706205 · 0.1414214 / sqrt(2) = 1.2706205, clipped to [0, 1].
    #[test]
    fn seed_intervals_by_hand() {
        let s = seed_interval(&[0.9, 0.95, 1.0]).unwrap();
        assert_eq!(s.n, 3);
        assert!((s.mean - 0.95).abs() < 1e-12 && (s.sd - 0.05).abs() < 1e-12);
        assert!((s.lo - (0.95 - 0.124_206_8)).abs() < 1e-6, "{s:?}");
        assert_eq!(s.hi, 1.0);
        let s = seed_interval(&[0.5, 0.6, 0.4, 0.5]).unwrap();
        // sd = sqrt(0.02/3) = 0.0816497, t_{0.975,3} = 3.1824463: half-width 0.1299228.
        assert!(
            (s.lo - 0.370_077_2).abs() < 1e-6 && (s.hi - 0.629_922_8).abs() < 1e-6,
            "{s:?}"
        );
        let s = seed_interval(&[0.2, 0.4]).unwrap();
        assert_eq!((s.lo, s.hi), (0.0, 1.0));
        let s = seed_interval(&[1.0, 1.0, 1.0]).unwrap();
        assert_eq!((s.mean, s.lo, s.hi), (1.0, 1.0, 1.0));
        assert_eq!(seed_interval(&[0.5]), None);
    }

    /// By hand, n = 60: 0.83 ± 0.37 is k = 50 (0.8333, std 0.3727); 0.97 needs k = 58
    /// (0.9667, std 0.1795, which prints 0.18, not 0.15); 0.03 needs k = 2 (0.0333, std
    /// 0.1795 again); 0.25 ± 0.43 is k = 15 (std 0.4330); 0.65 needs k = 39 (std 0.4770,
    /// prints 0.48, not 0.47).
    #[test]
    fn binary_consistency_by_hand() {
        assert_eq!(binary_witness(0.83, 0.37, 60, 2), Some(50));
        assert_eq!(binary_witness(0.97, 0.15, 60, 2), None);
        assert_eq!(binary_witness(0.03, 0.15, 60, 2), None);
        assert_eq!(binary_witness(0.0, 0.0, 60, 2), Some(0));
        assert_eq!(binary_witness(1.0, 0.0, 60, 2), Some(60));
        assert_eq!(binary_witness(0.25, 0.43, 60, 2), Some(15));
        assert_eq!(binary_witness(0.65, 0.47, 60, 2), None);
        assert_eq!(binary_witness(0.97, 0.18, 60, 2), Some(58));
    }
}
