//! Property tests of the learner's pure pieces: GAE against its definition, and every
//! hand-written gradient against central finite differences.

use crate::common;

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rewardbias::gail::discriminator::{self, loss_and_grad};
use rewardbias::gail::policy::{forward, log_softmax, COLS};
use rewardbias::gail::ppo::minibatch_loss_grad;
use rewardbias::gail::rollout::{gae, Batch};
use rewardbias::gail::{GailConfig, N_ACTIONS};

/// A_t = sum_k (gamma lambda)^k delta_{t+k}, the sum stopping after the first terminal
/// transition; delta_j = r_j + gamma V_{j+1} [transition j not terminal] - V_j.
fn gae_direct(
    r: &[f64],
    v: &[f64],
    dones: &[bool],
    last_v: f64,
    last_d: bool,
    g: f64,
    l: f64,
) -> Vec<f64> {
    let n = r.len();
    let nonterminal = |j: usize| if j + 1 < n { !dones[j + 1] } else { !last_d };
    let next_v = |j: usize| if j + 1 < n { v[j + 1] } else { last_v };
    let delta = |j: usize| r[j] + g * next_v(j) * f64::from(u8::from(nonterminal(j))) - v[j];
    (0..n)
        .map(|t| {
            let mut a = 0.0;
            let mut w = 1.0;
            for j in t..n {
                a += w * delta(j);
                if !nonterminal(j) {
                    break;
                }
                w *= g * l;
            }
            a
        })
        .collect()
}

fn arb_trajectory() -> impl Strategy<Value = (Vec<f64>, Vec<f64>, Vec<bool>, f64, bool)> {
    (1usize..40).prop_flat_map(|n| {
        (
            prop::collection::vec(-2.0f64..2.0, n),
            prop::collection::vec(-5.0f64..5.0, n),
            prop::collection::vec(prop::bool::weighted(0.2), n),
            -5.0f64..5.0,
            any::<bool>(),
        )
    })
}

proptest! {
    #![proptest_config(common::prop_config_with(256))]

    #[test]
    fn gae_matches_definition((r, v, d, lv, ld) in arb_trajectory(), g in 0.0f64..1.0, l in 0.0f64..1.0) {
        let (adv, ret) = gae(&r, &v, &d, lv, ld, g, l);
        let want = gae_direct(&r, &v, &d, lv, ld, g, l);
        for t in 0..r.len() {
            prop_assert!((adv[t] - want[t]).abs() <= 1e-9 * (1.0 + want[t].abs()), "t={t}: {} vs {}", adv[t], want[t]);
            prop_assert_eq!(ret[t], adv[t] + v[t]);
        }
    }
}

const N_INPUTS: usize = 12;

/// A random minibatch whose old log-probs and values come from perturbed parameters, so
/// that some ratios and value deltas fall outside the clip range and some inside.
pub(crate) fn random_problem(seed: u64, spread: f64) -> (Vec<f64>, Batch) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let params: Vec<f64> = (0..(N_INPUTS + 1) * COLS)
        .map(|_| rng.gen_range(-0.5..0.5))
        .collect();
    let old: Vec<f64> = params
        .iter()
        .map(|p| p + rng.gen_range(-spread..=spread))
        .collect();
    let mut b = Batch::default();
    for _ in 0..24 {
        let mut f: Vec<u32> = (0..N_INPUTS as u32).filter(|_| rng.gen_bool(0.3)).collect();
        f.sort_unstable();
        let a = rng.gen_range(0..N_ACTIONS as u8);
        let out = forward(&old, &f);
        let (logp, _) = log_softmax(&out[..N_ACTIONS].try_into().unwrap());
        b.obs.push_row(&f);
        b.actions.push(a);
        b.logprobs.push(logp[a as usize]);
        b.values.push(out[N_ACTIONS]);
        b.rewards.push(0.0);
        b.advantages.push(rng.gen_range(-2.0..2.0));
        b.returns.push(out[N_ACTIONS] + rng.gen_range(-1.0..1.0));
    }
    (params, b)
}

fn check_ppo_grad(seed: u64, spread: f64, cfg: &GailConfig) -> Result<(), TestCaseError> {
    let (params, batch) = random_problem(seed, spread);
    check_ppo_grad_batch(&params, &batch, cfg)
}

/// The random problems do reach the clipped branches (else the gradient tests above would
/// only cover the unclipped ones).
#[test]
fn clipped_branches_are_exercised() {
    let cfg = GailConfig::default();
    let (mut clipped, mut vclipped) = (0.0, 0usize);
    for seed in 0..8 {
        let (params, batch) = random_problem(seed, 0.6);
        let mb: Vec<usize> = (0..batch.len()).collect();
        clipped +=
            minibatch_loss_grad(&params, &batch, &mb, &cfg, &mut vec![0.0; params.len()]).clipfrac;
        vclipped += mb
            .iter()
            .filter(|&&i| {
                (forward(&params, batch.obs.row(i))[N_ACTIONS] - batch.values[i]).abs()
                    > cfg.clip_coef
            })
            .count();
    }
    assert!(
        clipped > 0.0 && vclipped > 0,
        "clipfrac sum {clipped}, value-clipped samples {vclipped}"
    );
}

proptest! {
    #![proptest_config(common::prop_config_with(24))]

    /// Full PPO loss: clipped surrogate + entropy bonus + clipped value loss, normalised advantages.
    #[test]
    fn ppo_total_loss_gradient(seed in any::<u64>(), spread in 0.0f64..0.6) {
        let cfg = GailConfig { ent_coef: 0.05, ..GailConfig::default() };
        check_ppo_grad(seed, spread, &cfg)?;
    }

    /// Policy part alone (value coefficient 0), raw advantages.
    #[test]
    fn ppo_policy_loss_gradient(seed in any::<u64>(), spread in 0.0f64..0.6) {
        let cfg = GailConfig { vf_coef: 0.0, ent_coef: 0.01, norm_adv: false, ..GailConfig::default() };
        check_ppo_grad(seed, spread, &cfg)?;
    }

    /// Value part alone (zero advantages, no entropy), clipped and unclipped.
    #[test]
    fn ppo_value_loss_gradient(seed in any::<u64>(), spread in 0.0f64..0.6, clip_vloss in any::<bool>()) {
        let (params, mut batch) = random_problem(seed, spread);
        batch.advantages.iter_mut().for_each(|a| *a = 0.0);
        let cfg = GailConfig { norm_adv: false, clip_vloss, ..GailConfig::default() };
        let mb: Vec<usize> = (0..batch.len()).collect();
        let mut grad = vec![0.0; params.len()];
        let s = minibatch_loss_grad(&params, &batch, &mb, &cfg, &mut grad);
        prop_assert!((s.loss - cfg.vf_coef * s.value_loss).abs() < 1e-12);
        check_ppo_grad_batch(&params, &batch, &cfg)?;
    }

    #[test]
    fn discriminator_loss_gradient(seed in any::<u64>()) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let params: Vec<f64> = (0..(N_INPUTS + 1) * N_ACTIONS).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let mut make = |n: usize| -> Vec<(Vec<u32>, u8)> {
            (0..n).map(|_| ((0..N_INPUTS as u32).filter(|_| rng.gen_bool(0.3)).collect(), rng.gen_range(0..7))).collect()
        };
        let (ex, le) = (make(9), make(13));
        let exr: Vec<(&[u32], u8)> = ex.iter().map(|(f, a)| (f.as_slice(), *a)).collect();
        let ler: Vec<(&[u32], u8)> = le.iter().map(|(f, a)| (f.as_slice(), *a)).collect();
        let mut grad = vec![0.0; params.len()];
        loss_and_grad(&params, &exr, &ler, &mut grad);
        let eps = 1e-6;
        for j in 0..params.len() {
            let mut p = params.clone();
            p[j] += eps;
            let up = loss_and_grad(&p, &exr, &ler, &mut vec![0.0; p.len()]);
            p[j] -= 2.0 * eps;
            let down = loss_and_grad(&p, &exr, &ler, &mut vec![0.0; p.len()]);
            let fd = (up - down) / (2.0 * eps);
            prop_assert!((fd - grad[j]).abs() <= 1e-7 + 1e-6 * fd.abs(), "param {j}: fd {fd} vs {}", grad[j]);
        }
    }

    #[test]
    fn softplus_and_sigmoid_are_stable(h in -800.0f64..800.0) {
        let sp = discriminator::softplus(h);
        prop_assert!(sp.is_finite() && sp >= h.max(0.0));
        // softplus(h) - softplus(-h) = h: the neutral reward identity log D - log(1 - D) = h.
        prop_assert!((sp - discriminator::softplus(-h) - h).abs() <= 1e-12 * (1.0 + h.abs()));
        let s = discriminator::sigmoid(h);
        prop_assert!((0.0..=1.0).contains(&s));
    }
}

pub(crate) fn check_ppo_grad_batch(
    params: &[f64],
    batch: &Batch,
    cfg: &GailConfig,
) -> Result<(), TestCaseError> {
    let mb: Vec<usize> = (0..batch.len()).collect();
    let mut grad = vec![0.0; params.len()];
    minibatch_loss_grad(params, batch, &mb, cfg, &mut grad);
    let eps = 1e-6;
    for j in 0..params.len() {
        let mut p = params.to_vec();
        p[j] += eps;
        let up = minibatch_loss_grad(&p, batch, &mb, cfg, &mut vec![0.0; p.len()]).loss;
        p[j] -= 2.0 * eps;
        let down = minibatch_loss_grad(&p, batch, &mb, cfg, &mut vec![0.0; p.len()]).loss;
        let fd = (up - down) / (2.0 * eps);
        prop_assert!(
            (fd - grad[j]).abs() <= 1e-6 + 1e-5 * fd.abs(),
            "param {j}: fd {fd} vs analytic {}",
            grad[j]
        );
    }
    Ok(())
}
