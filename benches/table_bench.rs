//! Timing of the per-pair ("bring your own discriminator") path on the real tasks: pairs
//! enumeration and writers, reading a table, the certified solve under it, and the exact
//! finite-horizon evaluation of a stochastic policy (f64 with bound vs exact rationals).
//!
//! `cargo bench --bench table_bench -- [env ...]` (default: gotodoor doorkey, paper variant).
//! The table is the worst case for sharing: a distinct pseudo-random logit on every pair.

use std::time::Instant;

use num_rational::BigRational;
use rand::{Rng, SeedableRng};
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::mdp::pairs::Pairs;
use rewardbias::pairsolve::{chain, per_pair};
use rewardbias::rewards::table::{read_table, table_rewards, TableKind};
use rewardbias::rewards::RewardFn;

fn secs(t: Instant) -> f64 {
    t.elapsed().as_secs_f64()
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let envs: Vec<EnvKind> = if args.is_empty() {
        vec![EnvKind::GoToDoor, EnvKind::DoorKey]
    } else {
        args.iter()
            .map(|a| a.parse().expect("an env name"))
            .collect()
    };
    let dir = std::env::temp_dir().join(format!("table_bench_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary directory");
    let gamma =
        rewardbias::rational::Gamma::new(BigRational::new(99.into(), 100.into())).expect("0.99");
    for env in envs {
        let spec = EnvSpec::new(env, Variant::Paper);
        let t = Instant::now();
        let pairs = Pairs::build(spec);
        let t_build = secs(t);
        println!(
            "{env}: {} states, {} pairs, {} raw layouts, {} components; enumeration {:.3} s",
            pairs.n_states(),
            pairs.n_pairs(),
            pairs.layouts.len(),
            pairs.mdp.components.len(),
            t_build
        );
        let t = Instant::now();
        let f = std::fs::File::create(dir.join("pairs.jsonl")).expect("create");
        pairs
            .write_jsonl(std::io::BufWriter::new(f))
            .expect("write");
        let jsonl_mb =
            std::fs::metadata(dir.join("pairs.jsonl")).map_or(0, |m| m.len()) as f64 / 1e6;
        println!("  states --pairs JSONL: {:.3} s, {jsonl_mb:.0} MB", secs(t));
        let t = Instant::now();
        let f = std::fs::File::create(dir.join("pairs.npz")).expect("create");
        pairs.write_npz(std::io::BufWriter::new(f)).expect("write");
        let npz_mb = std::fs::metadata(dir.join("pairs.npz")).map_or(0, |m| m.len()) as f64 / 1e6;
        println!("  npz: {:.3} s, {npz_mb:.0} MB", secs(t));
        std::fs::remove_file(dir.join("pairs.jsonl")).ok();

        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut text = String::with_capacity(pairs.n_pairs() * 40);
        for id in 0..pairs.n_pairs() {
            let h: f64 = rng.gen_range(-4.0..4.0);
            text.push_str(&format!("{{\"id\":{id},\"value\":{h}}}\n"));
        }
        let path = dir.join("table.jsonl");
        std::fs::write(&path, &text).expect("write table");
        let t = Instant::now();
        let table = read_table(&path, TableKind::Logit, pairs.n_pairs()).expect("valid table");
        let t_read = secs(t);
        let t = Instant::now();
        let rewards = table_rewards(&table, RewardFn::Neutral).expect("finite");
        let t_conv = secs(t);
        let t = Instant::now();
        let ev = per_pair::evaluate(&pairs, &rewards, &gamma, None).expect("solve");
        let t_solve = secs(t);
        println!(
            "  table (distinct logits, neutral): read {t_read:.3} s, to rationals {t_conv:.3} s, certified solve {t_solve:.3} s ({} solves); read+convert+solve {:.3} s; success_min {:.4}",
            ev.solves,
            t_read + t_conv + t_solve,
            rewardbias::rational::to_f64(&ev.success_min)
        );

        // A learner-like stochastic policy: softmax of random logits per state.
        let mut pi = vec![0.0; pairs.n_pairs()];
        for s in 0..pairs.n_states() {
            let z: Vec<f64> = (0..7).map(|_| rng.gen_range(-2.0..2.0)).collect();
            let m = z.iter().cloned().fold(f64::MIN, f64::max);
            let e: Vec<f64> = z.iter().map(|x| (x - m).exp()).collect();
            let sum: f64 = e.iter().sum();
            for a in 0..7 {
                pi[s * 7 + a] = e[a] / sum;
            }
        }
        let t = Instant::now();
        let out = chain::evaluate_pairs(&pairs, &pi).expect("a policy");
        println!(
            "  learner chain, T = {}: f64 {:.3} s, success {:.6} ± {:.1e}",
            out.steps,
            secs(t),
            out.success,
            out.error_bound
        );
    }
    // Exact rationals, on the smallest task only, to show how the cost grows with the steps.
    let pairs = Pairs::build(EnvSpec::new(EnvKind::Empty, Variant::Paper));
    let pi: Vec<f64> = (0..pairs.n_pairs())
        .map(|k| [0.1, 0.2, 0.3, 0.05, 0.05, 0.1, 0.2][k % 7])
        .collect();
    for steps in [10u32, 20, 40, 80] {
        let t = Instant::now();
        chain::evaluate_exact(&pairs.next, 7, &pairs.initial_p, &pi, steps).expect("a policy");
        let t_exact = secs(t);
        let t = Instant::now();
        chain::evaluate(&pairs.next, 7, &pairs.initial_p, &pi, steps).expect("a policy");
        println!(
            "empty ({} pairs), {steps} steps: exact {t_exact:.3} s, f64 {:.6} s",
            pairs.n_pairs(),
            secs(t)
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
