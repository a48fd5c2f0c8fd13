//! `diagnose`'s writers: one per format (table, CSV, JSON), depending only on [`Diagnosis`].

use std::fmt::Write as _;

use super::{Diagnosis, GUARANTEE};

/// How `diagnose` prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// One aligned line per checkpoint.
    Table,
    /// One CSV row per checkpoint.
    Csv,
    /// One JSON document (module docs).
    Json,
}

/// The text of `d` in `format`.
pub fn render(d: &Diagnosis, format: Format) -> String {
    match format {
        Format::Json => serde_json::to_string_pretty(d).expect("a diagnosis serialises") + "\n",
        Format::Csv => {
            let mut s = String::from(
                "env,reward,seed,update,frames,real_frames,optimum_success_min,optimum_success_max,optimum_success,optimum_failure,optimum_loop,optimum_timeout,learner_success,learner_error_bound,d_expert,d_oracle_loop,witness_end,attribution,run_attribution\n",
            );
            for r in &d.runs {
                for c in &r.checkpoints {
                    let o = &c.optimum;
                    let _ = writeln!(
                        s,
                        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                        r.env,
                        r.reward,
                        r.seed,
                        c.update,
                        c.frames,
                        c.real_frames,
                        o.success_min,
                        o.success_max,
                        o.outcomes.success,
                        o.outcomes.failure,
                        o.outcomes.looping,
                        o.outcomes.timeout,
                        c.learner_success,
                        c.learner.error_bound,
                        c.d_expert,
                        c.d_oracle_loop.map_or(String::new(), |x| x.to_string()),
                        c.witness.as_ref().map_or("", |w| w.end),
                        c.attribution,
                        r.attribution
                    );
                }
            }
            s
        }
        Format::Table => {
            let mut s = format!(
                "guarantee: {GUARANTEE} (optimum exact for the learned doubles; learner: exact chain in f64 within its error bound)\n"
            );
            let _ = writeln!(
                s,
                "{:<12} {:<15} {:>4} {:>7} {:>9} {:>17} {:>6} {:>8} {:>8} {:>8} {:<13}",
                "env",
                "reward",
                "seed",
                "update",
                "frames",
                "optimum success",
                "loop",
                "learner",
                "D exp",
                "D loop",
                "attribution"
            );
            for r in &d.runs {
                for c in &r.checkpoints {
                    let o = &c.optimum;
                    let _ = writeln!(
                        s,
                        "{:<12} {:<15} {:>4} {:>7} {:>9} {:>17} {:>6.3} {:>8.3} {:>8.3} {:>8} {:<13}",
                        r.env,
                        r.reward,
                        r.seed,
                        c.update,
                        c.frames,
                        format!("{:.3}-{:.3}", o.success_min, o.success_max),
                        o.outcomes.looping,
                        c.learner_success,
                        c.d_expert,
                        c.d_oracle_loop.map_or("-".to_string(), |x| format!("{x:.3}")),
                        c.attribution
                    );
                }
                let _ = writeln!(
                    s,
                    "{:<12} {:<15} {:>4} run attribution: {}",
                    r.env, r.reward, r.seed, r.attribution
                );
            }
            for k in &d.skipped {
                let _ = writeln!(s, "skipped (no discriminator): {k}");
            }
            s
        }
    }
}
