//! Exact finite-horizon backward induction on the five tasks' real MDPs, at `gamma` (default
//! 0.99) over each task's episode length, per reward row.
//!
//! `cargo bench --bench finite_bench -- [gamma] [env-name-substring]`
use std::time::Instant;

use num_rational::BigRational;
use num_traits::Zero;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::rational::{to_f64, Gamma};
use rewardbias::rewards::RewardFn;
use rewardbias::solve::Guarantee;
use rewardbias::verify::{finite, prepare, ExpertMode};

fn main() {
    let gamma = std::env::args()
        .nth(1)
        .filter(|a| !a.starts_with('-'))
        .map_or_else(|| Gamma::parse("0.99"), |a| Gamma::parse(&a))
        .expect("a gamma in (0, 1)");
    let one = BigRational::from_integer(1.into());
    let mut total = 0.0;
    let only = std::env::args().nth(2).filter(|a| !a.starts_with('-'));
    for env in EnvKind::ALL {
        if only
            .as_ref()
            .is_some_and(|o| !env.gym_id().contains(o.as_str()))
        {
            continue;
        }
        let spec = EnvSpec::new(env, Variant::Paper);
        let prep = prepare(spec, ExpertMode::First);
        let horizon = spec.max_steps();
        for row in RewardFn::all() {
            let Ok(pair) = row.oracle(&one) else { continue };
            let absorbing = if row == RewardFn::Dac {
                pair.expert.clone()
            } else {
                BigRational::zero()
            };
            let t = Instant::now();
            let ev = finite::evaluate(&prep, &pair, &absorbing, &gamma, horizon, Guarantee::Exact)
                .expect("valid MDP");
            let dt = t.elapsed().as_secs_f64();
            total += dt;
            println!(
                "{:30} {:15} T={horizon:3} exact {:7.1} ms success [{:.4}, {:.4}]",
                env.gym_id(),
                row.name(),
                dt * 1e3,
                to_f64(&ev.success_min),
                to_f64(&ev.success_max),
            );
        }
    }
    println!("exact finite total {total:.2} s");
}
