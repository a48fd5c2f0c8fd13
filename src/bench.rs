//! `rewardbias bench`: single-threaded env throughput (steps/s with and without the
//! observation encoding, and resets/s).

pub mod command;

use std::hint::black_box;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::envs::obs::OBS_LEN;
use crate::envs::{Action, Env, EnvKind, EnvSpec, Variant};
use crate::error::{Error, Result};

/// One measured row, as written by `--format json`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchRow {
    /// gymnasium id.
    pub env: String,
    /// `paper` or `reference`.
    pub variant: String,
    /// Whether each step also computed the egocentric 7x7x3 observation.
    pub encode: bool,
    /// Env steps per second (uniform random actions, drawn beforehand; a finished episode
    /// resets from the continued RNG stream, and that reset is counted in the time).
    pub steps_per_sec: f64,
    /// `reset()` calls per second (continued stream, as between episodes).
    pub resets_per_sec: f64,
}

/// Runs `f` in batches until `budget` has passed; returns calls per second. (Inlined, so that
/// a spec that is a constant in `f`'s caller stays one in `f`.)
#[inline(always)]
fn rate(budget: Duration, batch: u64, mut f: impl FnMut()) -> f64 {
    let start = Instant::now();
    let mut n = 0u64;
    while start.elapsed() < budget {
        for _ in 0..batch {
            f();
        }
        n += batch;
    }
    n as f64 / start.elapsed().as_secs_f64()
}

/// Length of the cycle of pre-drawn actions (a power of two).
const ACTION_CYCLE: usize = 1 << 16;

/// Uniform random actions, drawn before the clock starts and replayed in a cycle, so that
/// drawing them is not part of the measurement.
fn random_actions() -> Vec<Action> {
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    (0..ACTION_CYCLE)
        .map(|_| Action::ALL[rng.gen_range(0..Action::COUNT)])
        .collect()
}

fn steps_per_sec(spec: EnvSpec, encode: bool, budget: Duration) -> f64 {
    // One copy of the loop per spec: one dispatch per measurement, not one a step.
    spec.specialise(
        #[inline(always)]
        |spec| steps_per_sec_as(spec, encode, budget),
    )
}

/// [`steps_per_sec`] with `spec` a constant.
#[inline(always)]
fn steps_per_sec_as(spec: EnvSpec, encode: bool, budget: Duration) -> f64 {
    let mut env = Env::new(spec);
    env.reset(Some(0));
    let mut obs = [0u8; OBS_LEN];
    let actions = random_actions();
    let mut k = 0usize;
    rate(
        budget,
        1 << 16,
        // Inlined, or this closure is one body for every spec, taking it as a value.
        #[inline(always)]
        || {
            let out = env.step_as(spec, actions[k & (ACTION_CYCLE - 1)]);
            k = k.wrapping_add(1);
            if encode {
                env.obs_image_as(spec, &mut obs);
                black_box(&obs);
            }
            if out.terminated || out.truncated {
                env.reset(None);
            }
        },
    )
}

/// Measures every spec for `seconds` per measurement.
pub fn run(specs: &[EnvSpec], seconds: f64, mut progress: impl FnMut(&BenchRow)) -> Vec<BenchRow> {
    let budget = Duration::from_secs_f64(seconds);
    let mut rows = Vec::new();
    for &spec in specs {
        let mut env = Env::new(spec);
        let resets = rate(budget, 1024, || {
            env.reset(None);
            black_box(&env.state);
        });
        for encode in [true, false] {
            let row = BenchRow {
                env: spec.kind.gym_id().to_string(),
                variant: spec.variant.name().to_string(),
                encode,
                steps_per_sec: steps_per_sec(spec, encode, budget),
                resets_per_sec: resets,
            };
            progress(&row);
            rows.push(row);
        }
    }
    rows
}

/// `rewardbias bench`: checks `seconds`, measures `kinds` (all five when empty) under
/// `variant`, and hands each output line to `print`: the table row by row as measured, or
/// the JSON list at the end.
pub fn measure(
    kinds: &[EnvKind],
    variant: Variant,
    seconds: f64,
    table: bool,
    print: &mut dyn FnMut(&str),
) -> Result<()> {
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err(Error::Usage(format!(
            "--seconds {seconds}: use a positive number of seconds, e.g. 1"
        )));
    }
    let kinds = if kinds.is_empty() {
        EnvKind::ALL.as_slice()
    } else {
        kinds
    };
    let specs: Vec<EnvSpec> = kinds.iter().map(|&k| EnvSpec::new(k, variant)).collect();
    if table {
        print(&table_header());
    }
    let rows = run(&specs, seconds, |r| {
        if table {
            print(&table_row(r));
        }
    });
    if !table {
        print(&json(&rows));
    }
    Ok(())
}

/// The header line of `--format table`.
pub fn table_header() -> String {
    format!(
        "{:<30} {:<9} {:<6} {:>14} {:>14}",
        "env", "variant", "encode", "steps/s", "resets/s"
    )
}

/// One line of `--format table`.
pub fn table_row(r: &BenchRow) -> String {
    format!(
        "{:<30} {:<9} {:<6} {:>14.0} {:>14.0}",
        r.env, r.variant, r.encode, r.steps_per_sec, r.resets_per_sec
    )
}

/// `--format json`: the rows as a JSON list.
pub fn json(rows: &[BenchRow]) -> String {
    serde_json::to_string_pretty(rows).expect("rows serialise")
}
