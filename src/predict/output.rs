//! `predict`'s renderings: an aligned table, CSV, or the JSON document (the contract:
//! `{"gamma", "variant", "cells": [{"env", "reward", "class", "success", "converged",
//! "steps", ...}]}`).

use super::Prediction;

/// The output format: the one `--format table|csv|json` value of the commands that print
/// nothing else.
pub use crate::format::Format;

const HEAD: [&str; 12] = [
    "env",
    "reward",
    "class",
    "success",
    "converged",
    "steps",
    "budget",
    "status",
    "settled_at",
    "d_expert",
    "d_off",
    "loop_reward",
];

fn fields(p: &Prediction) -> Vec<[String; 12]> {
    let opt = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:.4}"));
    p.cells
        .iter()
        .map(|c| {
            [
                c.env.clone(),
                c.reward.clone(),
                c.class.name().to_string(),
                format!("{:.4}", c.success),
                c.converged.to_string(),
                match c.stopped_at {
                    Some(k) if c.diverged => format!("{} (diverged at {k})", c.steps),
                    _ => c.steps.to_string(),
                },
                c.budget.to_string(),
                serde_json::to_value(c.status)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default(),
                c.settled_at.to_string(),
                format!("{:.4}", c.d_expert),
                opt(c.d_off),
                opt(c.oracle_loop.as_ref().map(|l| l.reward)),
            ]
        })
        .collect()
}

/// `p` in `format`.
pub fn render(p: &Prediction, format: Format) -> String {
    match format {
        Format::Json => {
            let mut s = serde_json::to_string_pretty(p).expect("a prediction serialises");
            s.push('\n');
            s
        }
        Format::Csv => {
            let mut s = HEAD.join(",");
            s.push('\n');
            for r in fields(p) {
                s.push_str(&r.join(","));
                s.push('\n');
            }
            s
        }
        Format::Table => {
            let rows = fields(p);
            let mut w: Vec<usize> = HEAD.iter().map(|h| h.len()).collect();
            for r in &rows {
                for (i, x) in r.iter().enumerate() {
                    w[i] = w[i].max(x.len());
                }
            }
            let line = |r: &[String]| {
                let mut s = r
                    .iter()
                    .enumerate()
                    .map(|(i, x)| format!("{x:<w$}", w = w[i]))
                    .collect::<Vec<_>>()
                    .join("  ");
                s.truncate(s.trim_end().len());
                s.push('\n');
                s
            };
            let mut s = format!(
                "predict: gamma {}, variant {}, budgets from {}, eta {}, discriminator Adam lr {} eps {} x {} steps (guarantee: float, no sampling)\n",
                p.gamma, p.variant, p.budgets, p.eta, p.disc_learning_rate, p.disc_adam_eps, p.disc_steps
            );
            s.push_str(&line(&HEAD.map(String::from)));
            for r in &rows {
                s.push_str(&line(r));
            }
            s
        }
    }
}
