//! The linear class's fast sums ([`rewardbias::predict::linear`]) and the four-lane sigmoid
//! ([`rewardbias::predict::sigmoid`]) give the bits of the plain algorithms they replace.
//! Bits, not tolerances: the committed predictions are reproduced only if these hold.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use rewardbias::gail::discriminator::sigmoid;
use rewardbias::predict::linear::{grad_plain, scores_plain, Features, CHUNK};
use rewardbias::predict::mdp::{GameMdp, END};
use rewardbias::predict::sigmoid::{sigmoid_in_place, vector_ok};

/// `n` states in one ring, `a` actions, each state 0..=30 distinct random features out of
/// `inputs` in a random order (so rows repeat within and across chunks).
fn featured_mdp(rng: &mut ChaCha8Rng, n: usize, a: usize, inputs: usize) -> GameMdp {
    let next = (0..n * a)
        .map(|k| {
            if k % 5 == 4 {
                END
            } else {
                ((k / a + 1) % n) as u32
            }
        })
        .collect();
    let mut initial = vec![0.0; n];
    initial[0] = 1.0;
    let features = (0..n)
        .map(|_| {
            let mut f: Vec<u32> = Vec::new();
            for _ in 0..rng.gen_range(0..=30) {
                let i = rng.gen_range(0..inputs as u32);
                if !f.contains(&i) {
                    f.push(i);
                }
            }
            f
        })
        .collect();
    GameMdp::new(
        a,
        next,
        vec![false; n * a],
        initial,
        10,
        vec![None; n],
        features,
        inputs,
    )
    .unwrap()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Values of very different sizes and both signs, some exactly zero.
fn spread(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    (0..n)
        .map(|_| {
            if rng.gen_bool(0.1) {
                0.0
            } else {
                rng.gen_range(-1.0..1.0) * 10f64.powi(rng.gen_range(-12..4))
            }
        })
        .collect()
}

#[test]
fn the_linear_kernels_give_the_bits_of_the_plain_sums() {
    let mut rng = ChaCha8Rng::seed_from_u64(24);
    // 7 actions (the tasks': two AVX2 lanes groups, one padding lane), 3 (padding in the
    // first group), 9 (more than the lanes: the plain path); more states than two chunks.
    for (a, n) in [(7, 2 * CHUNK + 517), (3, CHUNK + 1), (9, CHUNK + 33)] {
        let mdp = featured_mdp(&mut rng, n, a, 150);
        let mut f = Features::new(&mdp);
        let np = (mdp.n_inputs + 1) * a;
        let w = spread(&mut rng, np);
        assert_eq!(
            bits(&f.scores(&w)),
            bits(&scores_plain(&mdp, &w)),
            "scores, a = {a}"
        );
        // Whole states of zero derivatives (skipped) and zero entries among others.
        let mut d = spread(&mut rng, n * a);
        for s in (0..n).step_by(7) {
            d[s * a..(s + 1) * a].fill(0.0);
        }
        assert_eq!(
            bits(&f.grad(&d)),
            bits(&grad_plain(&mdp, &d)),
            "gradient, a = {a}"
        );
        // The discriminator's gradient, twice (the kept partials start at zero again).
        let (mut w_e, mut w_l) = (spread(&mut rng, n * a), spread(&mut rng, n * a));
        for k in 0..n * a {
            w_e[k] = w_e[k].abs();
            w_l[k] = w_l[k].abs();
            if k % 3 == 0 {
                w_e[k] = 0.0;
            }
            if k % 11 == 0 {
                (w_e[k], w_l[k]) = (0.0, 0.0);
            }
            // Whole states without data (the plain sum skips them, the sum by rows adds
            // their zeros).
            if (k / a) % 13 == 5 {
                (w_e[k], w_l[k]) = (0.0, 0.0);
            }
        }
        let h = scores_plain(&mdp, &w);
        let dh: Vec<f64> = (0..n * a)
            .map(|k| {
                let (e, l) = (w_e[k], w_l[k]);
                if e == 0.0 && l == 0.0 {
                    0.0
                } else {
                    (e + l) * sigmoid(h[k]) - e
                }
            })
            .collect();
        let want = bits(&grad_plain(&mdp, &dh));
        assert_eq!(
            bits(&f.disc_grad(&w, &w_e, &w_l)),
            want,
            "disc gradient, a = {a}"
        );
        assert_eq!(
            bits(&f.disc_grad(&w, &w_e, &w_l)),
            want,
            "disc gradient again, a = {a}"
        );
    }
}

#[test]
fn the_vector_sigmoid_gives_the_bits_of_the_scalar_one() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut xs: Vec<f64> = (-80_000..=80_000).map(|i| i as f64 * 0.01).collect();
    // Random exponents 2^-70 .. 2^11 (both edges of exp's main range), any mantissa.
    for _ in 0..3_000_000 {
        let e: u64 = rng.gen_range(953..1035);
        let m: u64 = rng.gen::<u64>() >> 12;
        let s: u64 = if rng.gen_bool(0.5) { 1 << 63 } else { 0 };
        xs.push(f64::from_bits(s | e << 52 | m));
    }
    xs.extend([
        0.0,
        -0.0,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        745.2,
        -745.2,
        1e-300,
    ]);
    // An odd length: the tail after the last group of four.
    xs.push(0.3);
    let mut ys = xs.clone();
    sigmoid_in_place(&mut ys);
    for (x, y) in xs.iter().zip(&ys) {
        assert_eq!(
            sigmoid(*x).to_bits(),
            y.to_bits(),
            "sigmoid({x:e}) (vector path: {})",
            vector_ok()
        );
    }
    // On the processors and C library this project runs on, the fast path is the one taken.
    #[cfg(all(target_arch = "x86_64", target_env = "gnu"))]
    if std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx2") {
        assert!(
            vector_ok(),
            "glibc's exp on an AVX2 + FMA processor is the sequence of predict::sigmoid"
        );
    }
}
