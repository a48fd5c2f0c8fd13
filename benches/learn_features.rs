//! Prints the feature map of every env (sizes, active counts) and how long it takes to build.
//!
//! `cargo run --release --bench learn_features [reference]`

use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::gail::minigrid::FeatureMap;

fn main() {
    let variant = match std::env::args().nth(1).as_deref() {
        Some("reference") => Variant::Reference,
        _ => Variant::Paper,
    };
    println!("| env | features | base | ego x phase | pose x phase | front x phase | virtual | states | active min/mean/max | build |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for kind in EnvKind::ALL {
        let t = std::time::Instant::now();
        let m = FeatureMap::new(EnvSpec::new(kind, variant));
        let s = m.summary();
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {}/{:.1}/{} | {:.2}s |",
            s.env,
            s.n_features,
            s.group_sizes[0],
            s.group_sizes[1],
            s.group_sizes[2],
            s.group_sizes[3],
            s.n_virtual,
            s.n_states,
            s.active_min,
            s.active_mean,
            s.active_max,
            t.elapsed().as_secs_f64()
        );
    }
}
