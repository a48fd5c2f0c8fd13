//! The learner's Adam step (`Adam::step_scaled_clear`: on x86-64 with AVX2 its four-lane
//! kernel, which skips the square root and division of inert elements, and the integer path
//! of subnormal first moments) against the plain per-element formula in floats: every
//! parameter, step after step, bit for bit.

use rewardbias::gail::adam::Adam;

struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 11
    }
    fn unit(&mut self) -> f64 {
        self.next() as f64 / (1u64 << 53) as f64
    }
}

/// One gradient element of element class `class` at step `t`: rows that die (their gradient
/// +0 from some step on, so that the first moment decays through the subnormals to a fixed
/// point), rows with tiny gradients (subnormal moments directly), never-touched rows, -0,
/// and ordinary ones.
fn gradient(r: &mut Lcg, class: u64, t: usize) -> f64 {
    match class {
        0 => 0.0,
        1 if t < 20 => r.unit() - 0.5,
        1 => 0.0,
        2 if r.unit() < 0.1 => 1e-320 * (r.unit() - 0.5),
        2 => 0.0,
        3 => -0.0,
        4 if r.unit() < 0.02 => r.unit() - 0.5,
        4 => 0.0,
        _ => (r.unit() - 0.5) * 10f64.powi((r.next() % 6) as i32 - 3),
    }
}

#[test]
fn adam_avx2_matches_the_formula() {
    let (lr, eps) = (3e-4, 1e-5);
    for (n, coef, seed) in [(4 * 67 + 3, 1.0, 1u64), (4 * 300, 0.37, 2), (2, 1.0, 3)] {
        let mut r = Lcg(seed);
        let class: Vec<u64> = (0..n).map(|_| r.next() % 6).collect();
        let mut p: Vec<f64> = (0..n)
            .map(|i| match i % 5 {
                0 => 0.0,
                1 => -0.0,
                2 => 1e-300 * r.unit(),
                _ => r.unit() - 0.5,
            })
            .collect();
        let mut a = Adam::new(n, lr, eps);
        let (mut m, mut v, mut p_ref) = (vec![0.0f64; n], vec![0.0f64; n], p.clone());
        // Enough steps for a moment of 0.5 to decay through the subnormals (~7,100).
        for t in 0..7_600 {
            let mut g: Vec<f64> = (0..n).map(|i| gradient(&mut r, class[i], t)).collect();
            let g_ref = g.clone();
            a.step_scaled_clear(&mut p, &mut g, coef);
            let (b1, b2) = (a.beta1, a.beta2);
            let (st, e) = a.folded();
            for i in 0..n {
                let gi = if coef < 1.0 {
                    g_ref[i] * coef
                } else {
                    g_ref[i]
                };
                m[i] = b1 * m[i] + (1.0 - b1) * gi;
                v[i] = b2 * v[i] + (1.0 - b2) * gi * gi;
                let denom = v[i].sqrt() + e;
                p_ref[i] -= st * m[i] / denom;
            }
            for i in 0..n {
                assert_eq!(
                    p[i].to_bits(),
                    p_ref[i].to_bits(),
                    "n {n} step {t} element {i} class {}",
                    class[i]
                );
                assert_eq!(g[i].to_bits(), 0);
            }
        }
        assert!(
            m.iter().any(|x| x.is_subnormal()),
            "no subnormal moment reached"
        );
    }
}
