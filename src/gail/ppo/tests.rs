//! The sharded PPO gradient against the reference minibatch gradient.

use super::*;
use crate::gail::policy::{flat, Row};

/// [`minibatch_loss_grad`] with the minibatch split into `shards.len()` contiguous parts,
/// each accumulated into its own buffer, then summed in order into `shards[0]`.
fn sharded_loss_grad(
    params: &[f64],
    batch: &Batch,
    mb: &[usize],
    cfg: &GailConfig,
    shards: &mut [Vec<Row>],
) -> MinibatchStats {
    let norm = AdvNorm::new(&batch.advantages, mb, cfg);
    let part_len = mb.len().div_ceil(shards.len());
    let parts: Vec<MinibatchStats> = mb
        .chunks(part_len)
        .zip(shards.iter_mut())
        .map(|(part, g)| {
            let g = flat_mut(g);
            g.fill(0.0);
            partial_loss_grad(params, batch, part, mb.len(), norm, cfg, g)
        })
        .collect();
    let (first, rest) = shards.split_first_mut().unwrap();
    let total = flat_mut(first);
    for other in rest.iter().take(parts.len() - 1) {
        for (t, o) in total.iter_mut().zip(flat(other)) {
            *t += o;
        }
    }
    let mut s = MinibatchStats::default();
    for p in &parts {
        s.add(p);
    }
    s.scaled(1.0 / mb.len() as f64)
}

#[test]
fn sharded_gradient_equals_reference_up_to_summation_order() {
    let n_inputs = 10;
    let mut batch = Batch::default();
    for i in 0..37u32 {
        batch.obs.push_row(&[i % 10, (i * 7 + 3) % 10]);
        batch.actions.push((i % 7) as u8);
        batch.logprobs.push(-1.9 + 0.01 * f64::from(i % 5));
        batch.values.push(0.1 * f64::from(i % 3));
        batch.advantages.push(f64::from(i % 4) - 1.5);
        batch.returns.push(0.2 * f64::from(i % 6));
    }
    let params: Vec<f64> = (0..(n_inputs + 1) * COLS)
        .map(|j| 0.01 * ((j * 37 % 11) as f64 - 5.0))
        .collect();
    let mb: Vec<usize> = (0..batch.len()).rev().collect();
    let cfg = GailConfig {
        ent_coef: 0.01,
        ..GailConfig::default()
    };
    let mut reference = vec![0.0; params.len()];
    let want = minibatch_loss_grad(&params, &batch, &mb, &cfg, &mut reference);
    let mut shards: Vec<Vec<Row>> = (0..GRAD_SHARDS)
        .map(|_| vec![Row::default(); n_inputs + 1])
        .collect();
    let got = sharded_loss_grad(&params, &batch, &mb, &cfg, &mut shards);
    for (a, b) in flat(&shards[0]).iter().zip(&reference) {
        assert!((a - b).abs() <= 1e-14 * (1.0 + b.abs()), "{a} vs {b}");
    }
    assert!((got.loss - want.loss).abs() < 1e-12);
    assert!((got.clipfrac - want.clipfrac).abs() < 1e-12);
}
