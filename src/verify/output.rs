//! The three renderings of a verify [`Report`]: a table for a person, CSV and JSON. The table
//! fits 120 columns ([`narrow`]); `--wide` prints [`table`], one line per row.

use num_traits::{One, Zero};
use serde::{Deserialize, Serialize};

use super::{Blackwell, Report, Row, Threshold, Witness};
use crate::rational::{format, to_f64};
use crate::rewards::RewardFn;
use crate::solve::Guarantee;

pub mod fit;
pub mod narrow;
mod wide;
use wide::{range_text, short_env, threshold_text, title};
pub use wide::{table, verdict};

/// Thresholds a row lists in the table before the middle ones are elided (JSON and CSV list
/// every one).
const SHOWN_THRESHOLDS: usize = 6;

/// Past [`SHOWN_THRESHOLDS`] entries, keeps the two at each end and puts one line in the
/// middle naming how many were left out: a learned or user table can change success at
/// dozens of discount factors, and the table stays readable while JSON and CSV carry all.
fn elide_middle(words: &mut Vec<String>) {
    if words.len() > SHOWN_THRESHOLDS {
        let n = words.len();
        let tail = words.split_off(n - 2);
        words.truncate(2);
        words.push(format!(
            "... {} more (--format json lists all {n}) ...",
            n - 4
        ));
        words.extend(tail);
    }
}

/// The outcome mix as fractions (JSON `outcomes`).
#[derive(Serialize)]
struct OutcomesJson {
    success: f64,
    failure: f64,
    #[serde(rename = "loop")]
    looping: f64,
    timeout: f64,
}

/// One JSON row, with the documented fields first.
#[derive(Serialize)]
struct RowJson<'a> {
    env: &'static str,
    reward: &'static str,
    initial_states: usize,
    success_min: f64,
    success_max: f64,
    success_exact: Option<String>,
    outcomes: OutcomesJson,
    guarantee: &'static str,
    /// `exact` for rational rewards, `f64` for rewards that are doubles (`--eps` log rows):
    /// every number is then exact for those doubles.
    rewards: &'static str,
    witness: Option<&'a Witness>,
    /// Every gamma in (0, 1) where the success range changes (infinite horizon; empty for
    /// finite ones).
    thresholds: &'a [Threshold],
    /// The success range for every gamma above the last threshold (infinite horizon).
    blackwell: Option<&'a Blackwell>,
    /// A table row only: why `thresholds` is empty although the horizon is infinite (its
    /// analysis is not run by default; the fix is `--thresholds`).
    #[serde(skip_serializing_if = "Option::is_none")]
    thresholds_skipped: Option<&'a str>,
    /// The reward's formula, for people.
    label: &'static str,
    /// The optimal value of the start (probability-weighted), as f64.
    initial_value: f64,
    /// The same, exactly (null unless exact).
    initial_value_exact: Option<String>,
    /// States in the MDP (all components).
    states: usize,
    /// DAC only: the absorbing state's reward per step used.
    dac_absorbing_reward: Option<String>,
    /// DAC only: the exact windows of absorbing rewards for which every start succeeds.
    dac: Option<&'a super::DacScan>,
    /// The paper's closed-form threshold where one applies (the positive reward).
    paper_threshold: Option<f64>,
    /// The same, as the root in (0, 1) of this polynomial (lowest degree first).
    paper_threshold_polynomial: Option<[&'static str; 3]>,
    /// `--discriminator equilibrium` without `--d-off`: every d_off in (0, 1/2) where the
    /// success changes.
    #[serde(skip_serializing_if = "Option::is_none")]
    d_off_thresholds: Option<&'a [super::equilibrium::DOffThreshold]>,
    /// `--discriminator equilibrium`: the rewards solved and each part's guarantee.
    #[serde(skip_serializing_if = "Option::is_none")]
    equilibrium: Option<&'a super::equilibrium::RowInfo>,
}

#[derive(Serialize)]
struct ReportJson<'a> {
    gamma: String,
    variant: &'static str,
    horizon: String,
    expert: &'static str,
    reward_scale: String,
    eps: Option<String>,
    /// `action`, `occupancy`, or `table` (a user's `--reward-table`).
    discriminator: &'static str,
    /// The table's file and kind, with `--reward-table`.
    reward_table: Option<String>,
    table_kind: Option<&'static str>,
    /// `--d-off` (the equilibrium discriminator), exactly.
    #[serde(skip_serializing_if = "Option::is_none")]
    d_off: Option<String>,
    rows: Vec<RowJson<'a>>,
}

fn guarantee_name(g: Guarantee) -> &'static str {
    match g {
        Guarantee::Exact => "exact",
        _ => "float",
    }
}

/// The row's guarantee: its own tag (a user's table) or the solver's.
fn row_guarantee(r: &Row) -> &'static str {
    r.guarantee_tag
        .unwrap_or_else(|| guarantee_name(r.eval.guarantee))
}

/// Exact success when every optimal policy agrees and the numbers are exact.
fn success_exact(r: &Row) -> Option<String> {
    (r.eval.guarantee == Guarantee::Exact && r.eval.success_min == r.eval.success_max)
        .then(|| format(&r.eval.success_min))
}

fn paper_threshold(r: &Row) -> Option<f64> {
    // The paper's threshold is the oracle's; the equilibrium rows have their own.
    (r.reward == RewardFn::Positive && r.equilibrium.is_none()).then(crate::solve::golden_threshold)
}

fn rewards_kind(r: &Row) -> &'static str {
    match (r.guarantee_tag, r.eval.guarantee) {
        (Some("exact-for-doubles"), _) => "f64",
        (_, Guarantee::Exact) => "exact",
        _ => "f64",
    }
}

fn thresholds(r: &Row) -> &[Threshold] {
    r.picture.as_ref().map_or(&[], |p| &p.thresholds[..])
}

fn row_json(r: &Row) -> RowJson<'_> {
    let m = &r.eval.mix;
    RowJson {
        env: r.env_name(),
        reward: r.reward.name(),
        initial_states: r.initial_states,
        success_min: to_f64(&r.eval.success_min),
        success_max: to_f64(&r.eval.success_max),
        success_exact: success_exact(r),
        outcomes: OutcomesJson {
            success: to_f64(&m.success),
            failure: to_f64(&m.failure),
            looping: to_f64(&m.looping),
            timeout: to_f64(&m.timeout),
        },
        guarantee: row_guarantee(r),
        rewards: rewards_kind(r),
        witness: r.eval.witness.as_ref(),
        thresholds: thresholds(r),
        blackwell: r.picture.as_ref().map(|p| &p.blackwell),
        thresholds_skipped: r.thresholds_skipped.as_deref(),
        label: r.reward.label(),
        initial_value: to_f64(&r.eval.value),
        initial_value_exact: (r.eval.guarantee == Guarantee::Exact).then(|| format(&r.eval.value)),
        states: r.states,
        dac_absorbing_reward: r.absorbing.as_ref().map(format),
        dac: r.dac.as_ref(),
        paper_threshold: paper_threshold(r),
        paper_threshold_polynomial: paper_threshold(r).map(|_| ["-1", "1", "1"]),
        d_off_thresholds: d_off_thresholds(r),
        equilibrium: r.equilibrium.as_ref(),
    }
}

fn d_off_thresholds(r: &Row) -> Option<&[super::equilibrium::DOffThreshold]> {
    r.equilibrium
        .as_ref()
        .and_then(|e| e.d_off_thresholds.as_deref())
}

/// `decimal:below->above` per critical d_off, `;`-separated (success ranges `min` or
/// `min..max`, exactly).
fn d_off_text(r: &Row) -> String {
    let range = |s: &super::param::Success| {
        if s.min_exact == s.max_exact {
            s.min_exact.clone()
        } else {
            format!("{}..{}", s.min_exact, s.max_exact)
        }
    };
    d_off_thresholds(r).map_or(String::new(), |ts| {
        ts.iter()
            .map(|t| {
                format!(
                    "{}:{}->{}",
                    t.decimal,
                    range(&t.success_below),
                    range(&t.success_above)
                )
            })
            .collect::<Vec<_>>()
            .join(";")
    })
}

/// The report as one JSON object.
pub fn json(rep: &Report) -> String {
    let o = &rep.opts;
    let j = ReportJson {
        gamma: format(&o.gamma),
        variant: o.variant.name(),
        horizon: o.horizon.name(),
        expert: o.expert.name(),
        reward_scale: format(&o.scale),
        eps: o.eps.as_ref().map(format),
        discriminator: match o.table {
            Some(_) => "table",
            None => o.discriminator.name(),
        },
        reward_table: o.table.as_ref().map(|t| t.path.display().to_string()),
        table_kind: o.table.as_ref().map(|t| t.kind.name()),
        d_off: o.d_off.as_ref().map(format),
        rows: rep.rows.iter().map(row_json).collect(),
    };
    serde_json::to_string_pretty(&j).expect("the report serialises")
}

/// One row of `verify --format csv`: the JSON fields with nested ones flattened. The same
/// type reads the file back (`rewardbias report` reads `verify.csv` with it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CsvRow {
    /// The discount factor, exactly.
    pub gamma: String,
    /// Env rules.
    pub variant: String,
    /// `infinite`, `episode` or a number of steps.
    pub horizon: String,
    /// `first` or `all`.
    pub expert: String,
    /// gymnasium id.
    pub env: String,
    /// The reward row's name.
    pub reward: String,
    /// Distinct initial states of `reset`.
    pub initial_states: usize,
    /// Weighted success of the worst optimal policy.
    pub success_min: f64,
    /// Weighted success of the best optimal policy.
    pub success_max: f64,
    /// The success, exactly, when every optimal policy agrees and it is exact.
    pub success_exact: Option<String>,
    /// Outcome mix of the canonical optimal policy: success.
    pub outcome_success: f64,
    /// ... failure.
    pub outcome_failure: f64,
    /// ... loop.
    pub outcome_loop: f64,
    /// ... timeout.
    pub outcome_timeout: f64,
    /// `exact` or `float`.
    pub guarantee: String,
    /// The witness's end: `loop`, `failure` or `timeout`.
    pub witness_end: Option<String>,
    /// The witness's actions, space-separated.
    pub witness_actions: Option<String>,
    /// Where its cycle starts, for loops.
    pub witness_cycle_start: Option<usize>,
    /// Its discounted return.
    pub witness_return: Option<f64>,
    /// The expert's.
    pub expert_return: Option<f64>,
    /// `decimal:min_below->min_above` per change of the success in gamma, `;`-separated
    /// (exact and complete; the JSON has each one's polynomial and interval).
    pub thresholds: String,
    /// The worst optimal policy's success for every gamma above the last threshold.
    #[serde(default)]
    pub blackwell_min: Option<f64>,
    /// The best optimal policy's.
    #[serde(default)]
    pub blackwell_max: Option<f64>,
    /// DAC only: the exact windows of absorbing rewards with full success, `;`-separated
    /// (`[a, b]`, `(a, b)`, `(-inf, b]`, ...).
    pub dac_success_intervals: String,
    /// `--discriminator equilibrium` without `--d-off`: `decimal:below->above` per critical
    /// d_off, `;`-separated (the JSON has each one's closed form and enclosure).
    #[serde(default)]
    pub d_off_thresholds: String,
}

/// The report as CSV with a header.
pub fn csv(rep: &Report) -> String {
    csv_of(std::slice::from_ref(rep))
}

/// Several reports as one CSV: one header, then every report's rows (the `gamma` column tells
/// them apart).
pub fn csv_of(reps: &[Report]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    for rep in reps {
        let o = &rep.opts;
        for r in &rep.rows {
            let j = row_json(r);
            let wit = r.eval.witness.as_ref();
            w.serialize(CsvRow {
                gamma: format(&o.gamma),
                variant: o.variant.name().to_string(),
                horizon: o.horizon.name(),
                expert: o.expert.name().to_string(),
                env: j.env.to_string(),
                reward: j.reward.to_string(),
                initial_states: j.initial_states,
                success_min: j.success_min,
                success_max: j.success_max,
                success_exact: j.success_exact,
                outcome_success: j.outcomes.success,
                outcome_failure: j.outcomes.failure,
                outcome_loop: j.outcomes.looping,
                outcome_timeout: j.outcomes.timeout,
                guarantee: j.guarantee.to_string(),
                witness_end: wit.map(|w| w.end.clone()),
                witness_actions: wit.map(|w| w.actions.join(" ")),
                witness_cycle_start: wit.and_then(|w| w.cycle_start),
                witness_return: wit.map(|w| w.witness_return),
                expert_return: wit.map(|w| w.expert_return),
                thresholds: thresholds(r)
                    .iter()
                    .map(|t| {
                        format!(
                            "{}:{}->{}",
                            t.decimal, t.success_below.min_exact, t.success_above.min_exact
                        )
                    })
                    .collect::<Vec<_>>()
                    .join(";"),
                blackwell_min: j.blackwell.map(|b| b.success_min),
                blackwell_max: j.blackwell.map(|b| b.success_max),
                dac_success_intervals: r.dac.as_ref().map_or(String::new(), |d| {
                    d.success_windows
                        .iter()
                        .map(|w| w.text(None))
                        .collect::<Vec<_>>()
                        .join(";")
                }),
                d_off_thresholds: d_off_text(r),
            })
            .expect("a row serialises");
        }
    }
    String::from_utf8(w.into_inner().expect("in-memory writer")).expect("CSV is UTF-8")
}

/// How [`render`] writes a list of reports; `verify --format` names the unskipped ones (the
/// other two follow from `--show-polynomials` and `--gamma-grid`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// [`narrow::table`] per report, separated by blank lines.
    #[value(help = "Aligned columns within 120 columns, with witnesses (--wide: a line per row)")]
    Table,
    /// The same with every threshold's polynomial and isolating interval.
    #[value(skip)]
    TablePolynomials,
    /// [`table`] per report (`--wide`): one line per row with every column.
    #[value(skip)]
    Wide,
    /// The same with the polynomials.
    #[value(skip)]
    WidePolynomials,
    /// [`csv_of`].
    #[value(help = "One flat row per task x reward")]
    Csv,
    /// The one report's [`json`] object.
    #[value(help = "One object: {gamma, variant, horizon, expert, rows}")]
    Json,
    /// A JSON list of the reports' objects (a `--gamma-grid` sweep).
    #[value(skip)]
    JsonList,
}

/// The reports of one `verify` invocation, as the command prints them.
pub fn render(reps: &[Report], format: Format) -> String {
    match format {
        Format::Table => reps
            .iter()
            .map(|r| narrow::table(r, false))
            .collect::<Vec<_>>()
            .join("\n"),
        Format::TablePolynomials => reps
            .iter()
            .map(|r| narrow::table(r, true))
            .collect::<Vec<_>>()
            .join("\n"),
        Format::Wide => reps
            .iter()
            .map(|r| table(r, false))
            .collect::<Vec<_>>()
            .join("\n"),
        Format::WidePolynomials => reps
            .iter()
            .map(|r| table(r, true))
            .collect::<Vec<_>>()
            .join("\n"),
        Format::Csv => csv_of(reps),
        Format::Json => reps.iter().map(json).collect::<Vec<_>>().join("\n") + "\n",
        Format::JsonList => {
            let items: Vec<String> = reps.iter().map(json).collect();
            format!("[\n{}\n]\n", items.join(",\n"))
        }
    }
}
