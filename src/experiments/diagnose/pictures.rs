//! `rewardbias learned-witness RUN_DIR REPORT`: a learned run's behaviour from the start of
//! each witness of a `verify --format json` report, as a report of the same shape, so that
//! `rewardbias witness` draws the learned run in the witnesses' own style.
//!
//! The run's final checkpoint's policy is followed greedily (its most probable action, the
//! lowest-index one on a tie) from the witness's `initial_state`, with the task's own `step`,
//! until the episode terminates (`success` when the env pays, else `failure`), a state
//! repeats (`loop`, with `cycle_start` where the repeated state was first left), or the step
//! limit cuts it (`timeout`). The greedy path is the policy's most probable trajectory from
//! that start step by step, not its expected behaviour: `diagnose`'s `learner` gives that.
//!
//! # Complexity
//! O(rows x max_steps x active features) policy evaluations, plus one checkpoint read.

use std::collections::HashMap;
use std::path::PathBuf;

use serde_json::{json, Value};

use super::{checkpoints, files, read_record};
use crate::envs::pixels::witness::start_state;
use crate::envs::{Action, EnvKind, EnvSpec, EnvState, Variant};
use crate::error::{Error, Result};
use crate::gail::minigrid::{Checkpoint, FeatureMap};

/// `learned-witness`'s flags (clap; the doc comments are its `--help`).
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// A run directory (`train -o DIR` or `runs/<env>/<row>/seed<S>` of a reproduce output).
    pub run: PathBuf,
    /// A report of `rewardbias verify --format json` (`-` for stdin): the starts are its
    /// witnesses' initial states on the run's task.
    pub report: PathBuf,
    /// Write to this file (atomically) instead of standard output.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// The greedy path of `c`'s policy from `s`: the actions, how it ends, and for a loop where
/// the cycle starts.
pub fn greedy_path(
    spec: EnvSpec,
    c: &Checkpoint,
    s: &EnvState,
) -> (Vec<Action>, &'static str, Option<usize>) {
    let map = FeatureMap::for_spec(spec);
    let mut st = s.clone();
    st.step_count = 0;
    let mut seen: HashMap<EnvState, usize> = HashMap::new();
    let mut actions = Vec::new();
    let mut feats = Vec::new();
    loop {
        // The step count is not part of where the agent stands: a state met again is a loop.
        let mut key = st.clone();
        key.step_count = 0;
        if let Some(&first) = seen.get(&key) {
            return (actions, "loop", Some(first));
        }
        seen.insert(key, actions.len());
        feats.clear();
        map.features(&st, &mut feats);
        let probs = c.policy.probs(&feats);
        let mut best = 0;
        for (a, &p) in probs.iter().enumerate() {
            if p > probs[best] {
                best = a;
            }
        }
        let act = Action::from_index(best as u8).expect("a policy output per action");
        actions.push(act);
        let out = st.step(spec, act);
        if out.terminated {
            let end = if out.reward > 0.0 {
                "success"
            } else {
                "failure"
            };
            return (actions, end, None);
        }
        if out.truncated {
            return (actions, "timeout", None);
        }
    }
}

/// The report of the learned run's paths (module docs) as JSON text.
///
/// # Errors
/// A run that is not a real GAIL run with checkpoints, or a report that is not `verify`'s
/// JSON (naming the field).
pub fn learned_report(args: &Args) -> Result<String> {
    let rec = read_record(&args.run)?;
    let bad_rec = |field: &str, message: String| Error::Malformed {
        path: args.run.join(files::DONE),
        line: 1,
        field: field.into(),
        message,
    };
    let env: EnvKind = rec.run.env.parse().map_err(|m| bad_rec("env", m))?;
    let variant: Variant = rec.run.variant.parse().map_err(|m| bad_rec("variant", m))?;
    let spec = EnvSpec::new(env, variant);
    let (_, cps) = checkpoints::read(&args.run)?;
    let last = cps.last().ok_or_else(|| {
        Error::Usage(format!(
            "{}: the checkpoint index lists no checkpoints: re-run it with this version",
            args.run.display()
        ))
    })?;
    let text = if args.report.as_os_str() == "-" {
        std::io::read_to_string(std::io::stdin()).map_err(|e| Error::io("<stdin>", e))?
    } else {
        std::fs::read_to_string(&args.report).map_err(|e| Error::io(&args.report, e))?
    };
    let bad = |field: String, message: String| Error::Malformed {
        path: args.report.clone(),
        line: 1,
        field,
        message: format!("{message} (pass the output of `rewardbias verify --format json`)"),
    };
    let v: Value =
        serde_json::from_str(&text).map_err(|e| bad("(document)".into(), e.to_string()))?;
    let report_variant = v.get("variant").and_then(Value::as_str).unwrap_or("");
    if report_variant != variant.name() {
        return Err(bad(
            "variant".into(),
            format!(
                "the report is for variant `{report_variant}` but the run is `{}`",
                variant.name()
            ),
        ));
    }
    let rows = v
        .get("rows")
        .and_then(Value::as_array)
        .ok_or_else(|| bad("rows".into(), "missing or not a list".into()))?;
    let mut out = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        let at = format!("rows[{i}]");
        let row_env: Option<EnvKind> = row
            .get("env")
            .and_then(Value::as_str)
            .and_then(|e| e.parse().ok());
        if row_env != Some(env) {
            continue;
        }
        let Some(w) = row.get("witness").filter(|w| !w.is_null()) else {
            continue;
        };
        let rec0 = w
            .get("initial_state")
            .ok_or_else(|| bad(format!("{at}.witness.initial_state"), "missing".into()))?;
        let s = start_state(env, rec0, &format!("{at}.witness.initial_state"))
            .map_err(|m| bad(format!("{at}.witness.initial_state"), m))?;
        let (actions, end, cycle) = greedy_path(spec, last, &s);
        let reward = row.get("reward").and_then(Value::as_str).unwrap_or("row");
        out.push(json!({
            "env": row.get("env"),
            "reward": format!("{reward}-learned"),
            "learned": {"run": args.run.display().to_string(), "row": rec.run.reward,
                        "seed": rec.run.seed, "update": last.update, "policy": "greedy"},
            "witness": {
                "initial_state": rec0,
                "actions": actions.iter().map(|a| a.name()).collect::<Vec<_>>(),
                "cycle_start": cycle,
                "end": end,
                "expert_actions": w.get("expert_actions"),
            },
        }));
    }
    let doc = json!({"command": "learned-witness", "variant": variant.name(), "rows": out});
    Ok(serde_json::to_string_pretty(&doc).expect("JSON values") + "\n")
}

/// `rewardbias learned-witness`.
///
/// # Errors
/// As [`learned_report`], or an output that cannot be written.
pub fn run(args: Args) -> Result<()> {
    if let Some(o) = &args.output {
        crate::fsutil::check_writable(o)?;
    }
    let text = learned_report(&args)?;
    crate::fsutil::write_or_print(args.output.as_deref(), text.as_bytes())
}
