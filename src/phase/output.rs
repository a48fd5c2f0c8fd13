//! `phase`'s output: JSON (the contract of issue 23, with extra fields), CSV (one line per
//! change on a line) and a terminal table (lines of at most 120 characters).
//!
//! # Complexity
//! Linear in the size of the result.

use serde::Serialize;

use super::{Phase, TaskPhase};
use crate::rational::{format, to_f64};
use crate::solve::step_fn::SuccessRange;
use crate::verify::param::{Blackwell, Success, Threshold};

/// What is and is not claimed, in the output.
pub const COMPLETENESS: &str = "exact and complete along the grid lines: on each gamma line \
every direction (p:q) where the optimal success changes (exact integers), on each direction line \
every gamma (exact algebraic numbers); between grid lines nothing is claimed, and a boundary's \
gamma range is the range of the grid gammas where it was found";

fn success(r: &SuccessRange) -> Success {
    Success {
        min: to_f64(&r.min),
        max: to_f64(&r.max),
        min_exact: format(&r.min),
        max_exact: format(&r.max),
    }
}

#[derive(Serialize)]
struct BreakpointJson {
    p: String,
    q: String,
    theta: f64,
    success_before: Success,
    success_at: Success,
    success_after: Success,
    boundary: Option<usize>,
}

#[derive(Serialize)]
struct OnThetas {
    min: Vec<f64>,
    max: Vec<f64>,
}

#[derive(Serialize)]
struct GammaLineJson {
    gamma: String,
    gamma_f64: f64,
    breakpoints: Vec<BreakpointJson>,
    success_everywhere: Option<Success>,
    success_on_thetas: OnThetas,
}

#[derive(Serialize)]
struct DirectionLineJson<'a> {
    p: String,
    q: String,
    theta: f64,
    grid: bool,
    thresholds: &'a [Threshold],
    blackwell: &'a Blackwell,
}

#[derive(Serialize)]
struct Ray {
    p: Vec<String>,
    q: Vec<String>,
}

#[derive(Serialize)]
struct Ratio {
    numerator: Vec<String>,
    denominator: Vec<String>,
}

#[derive(Serialize)]
struct Range {
    first: String,
    last: String,
    count: usize,
}

#[derive(Serialize)]
struct BoundaryJson {
    index: usize,
    before: String,
    after: String,
    ray: Ray,
    q_over_p: Ratio,
    checked: bool,
    gamma_lines: Range,
}

#[derive(Serialize)]
struct TaskJson<'a> {
    env: &'static str,
    support: &'static str,
    states: usize,
    support_pairs: usize,
    direction_lines: Vec<DirectionLineJson<'a>>,
    gamma_lines: Vec<GammaLineJson>,
    boundaries: Vec<BoundaryJson>,
}

#[derive(Serialize)]
struct PhaseJson<'a> {
    command: &'static str,
    variant: &'static str,
    expert: &'static str,
    absorbing: Option<String>,
    guarantee: &'static str,
    completeness: &'static str,
    gammas: Vec<String>,
    thetas: Vec<super::direction::DirectionJson>,
    rows: &'a [super::RowMark],
    tasks: Vec<TaskJson<'a>>,
}

fn task_json<'a>(ph: &Phase, t: &'a TaskPhase) -> TaskJson<'a> {
    let gammas = &ph.opts.gammas;
    TaskJson {
        env: t.name(),
        support: t.support.name(),
        states: t.states,
        support_pairs: t.support_pairs,
        direction_lines: t
            .direction_lines
            .iter()
            .map(|d| DirectionLineJson {
                p: d.dir.p.to_string(),
                q: d.dir.q.to_string(),
                theta: d.dir.theta(),
                grid: d.grid,
                thresholds: &d.picture.thresholds,
                blackwell: &d.picture.blackwell,
            })
            .collect(),
        gamma_lines: t
            .gamma_lines
            .iter()
            .map(|g| GammaLineJson {
                gamma: format(&g.gamma),
                gamma_f64: to_f64(&g.gamma),
                breakpoints: g
                    .points
                    .iter()
                    .zip(&g.boundary)
                    .map(|(p, b)| BreakpointJson {
                        p: p.dir.p.to_string(),
                        q: p.dir.q.to_string(),
                        theta: p.dir.theta(),
                        success_before: success(&p.before),
                        success_at: success(&p.at),
                        success_after: success(&p.after),
                        boundary: *b,
                    })
                    .collect(),
                success_everywhere: g.everywhere.as_ref().map(success),
                success_on_thetas: OnThetas {
                    min: g.on_thetas.iter().map(|r| to_f64(&r.min)).collect(),
                    max: g.on_thetas.iter().map(|r| to_f64(&r.max)).collect(),
                },
            })
            .collect(),
        boundaries: t
            .boundaries
            .iter()
            .enumerate()
            .map(|(i, b)| BoundaryJson {
                index: i,
                before: b.tie.before.clone(),
                after: b.tie.after.clone(),
                ray: Ray {
                    p: b.tie.ray_p.coeff_strings(),
                    q: b.tie.ray_q.coeff_strings(),
                },
                q_over_p: Ratio {
                    numerator: b.tie.ray_q.coeff_strings(),
                    denominator: b.tie.ray_p.coeff_strings(),
                },
                checked: b.tie.checked,
                gamma_lines: Range {
                    first: format(&gammas[b.gamma_lines[0]]),
                    last: format(&gammas[*b.gamma_lines.last().expect("found once")]),
                    count: b.gamma_lines.len(),
                },
            })
            .collect(),
    }
}

/// The JSON document.
pub fn json(ph: &Phase) -> String {
    let doc = PhaseJson {
        command: "phase",
        variant: ph.opts.variant.name(),
        expert: ph.opts.expert.name(),
        absorbing: ph.opts.absorbing.as_ref().map(|(b, p)| format!("{b}:{p}")),
        guarantee: "exact",
        completeness: COMPLETENESS,
        gammas: ph.opts.gammas.iter().map(|g| format(g)).collect(),
        thetas: ph.opts.thetas.iter().map(|d| d.json()).collect(),
        rows: &ph.rows,
        tasks: ph.tasks.iter().map(|t| task_json(ph, t)).collect(),
    };
    serde_json::to_string_pretty(&doc).expect("serializable") + "\n"
}

/// One CSV line per change: `gamma_line` rows give the direction, `direction_line` rows the
/// threshold in gamma (its 12-decimal rounding; the JSON has it exactly).
pub fn csv(ph: &Phase) -> String {
    let mut s = String::from(
        "kind,env,support,gamma,p,q,theta,before_min,before_max,at_min,at_max,after_min,after_max,boundary\n",
    );
    let r = |x: &SuccessRange| format!("{},{}", format(&x.min), format(&x.max));
    for t in &ph.tasks {
        let (env, sup) = (t.name(), t.support.name());
        for g in &t.gamma_lines {
            for (p, b) in g.points.iter().zip(&g.boundary) {
                s.push_str(&format!(
                    "gamma_line,{env},{sup},{},{},{},{:.6},{},{},{},{}\n",
                    format(&g.gamma),
                    p.dir.p,
                    p.dir.q,
                    p.dir.theta(),
                    r(&p.before),
                    r(&p.at),
                    r(&p.after),
                    b.map_or(String::new(), |b| b.to_string())
                ));
            }
        }
        for d in &t.direction_lines {
            for th in &d.picture.thresholds {
                let e = |x: &Success| format!("{},{}", x.min_exact, x.max_exact);
                s.push_str(&format!(
                    "direction_line,{env},{sup},{},{},{},{:.6},{},{},{},\n",
                    th.decimal,
                    d.dir.p,
                    d.dir.q,
                    d.dir.theta(),
                    e(&th.success_below),
                    e(&th.success_at),
                    e(&th.success_above)
                ));
            }
        }
    }
    s
}

/// Appends `items` to `out` as lines of at most `width` characters, the first starting with
/// `head`, the rest indented.
fn wrap(out: &mut String, head: &str, items: &[String], width: usize) {
    let mut line = head.to_string();
    let indent = " ".repeat(head.len().min(12));
    for it in items {
        if line.len() + 1 + it.len() > width && line != head && line.trim() != indent.trim() {
            out.push_str(line.trim_end());
            out.push('\n');
            line = indent.clone();
        }
        line.push(' ');
        line.push_str(it);
    }
    out.push_str(line.trim_end());
    out.push('\n');
}

fn pct(r: &SuccessRange) -> String {
    let (a, b) = (to_f64(&r.min), to_f64(&r.max));
    if a == b {
        format!("{a:.2}")
    } else {
        format!("{a:.2}-{b:.2}")
    }
}

/// The terminal table.
pub fn table(ph: &Phase) -> String {
    let mut s = String::new();
    let abs = ph
        .opts
        .absorbing
        .as_ref()
        .map_or("none".to_string(), |(b, p)| format!("b:p = {b}:{p}"));
    s.push_str(&format!(
        "rewardbias phase: {} gamma lines x {} direction lines (+{} extra), variant {}, absorbing {abs}\n",
        ph.opts.gammas.len(),
        ph.opts.thetas.len(),
        ph.opts.directions.len(),
        ph.opts.variant.name()
    ));
    let mut c = String::new();
    wrap(
        &mut c,
        "guarantee:",
        &COMPLETENESS
            .split(' ')
            .map(String::from)
            .collect::<Vec<_>>(),
        120,
    );
    s.push_str(&c);
    for t in &ph.tasks {
        s.push_str(&format!(
            "\n{} / support {} ({} states, {} support pairs, {} boundaries)\n",
            t.name(),
            t.support.name(),
            t.states,
            t.support_pairs,
            t.boundaries.len()
        ));
        for d in t
            .direction_lines
            .iter()
            .filter(|d| !d.grid || !d.picture.thresholds.is_empty())
        {
            let items: Vec<String> = if d.picture.thresholds.is_empty() {
                vec![format!(
                    "none (success {} for every gamma)",
                    d.picture.blackwell.success_min
                )]
            } else {
                d.picture
                    .thresholds
                    .iter()
                    .map(|th| {
                        format!(
                            "{} ({:.2}->{:.2})",
                            th.decimal, th.success_below.max, th.success_above.max
                        )
                    })
                    .collect()
            };
            let head = format!(
                "  dir {:>9} ({:>7.2} deg): gamma*",
                d.dir.text(),
                d.dir.theta().to_degrees()
            );
            wrap(&mut s, &head, &items, 120);
        }
        for g in &t.gamma_lines {
            let items: Vec<String> = match &g.everywhere {
                Some(e) => vec![format!("no change (success {})", pct(e))],
                None => g
                    .points
                    .iter()
                    .map(|p| {
                        format!(
                            "{} ({:.1}deg) {}->{}",
                            p.dir.text(),
                            p.dir.theta().to_degrees(),
                            pct(&p.before),
                            pct(&p.after)
                        )
                    })
                    .collect(),
            };
            let head = format!("  gamma {:>7}:", format(&g.gamma));
            wrap(&mut s, &head, &items, 120);
        }
        for (i, b) in t.boundaries.iter().enumerate() {
            let items = vec![
                format!("#{i}: {} vs {}", b.tie.before, b.tie.after),
                format!(
                    "on {} lines, gamma {}..{}",
                    b.gamma_lines.len(),
                    format(&ph.opts.gammas[b.gamma_lines[0]]),
                    format(&ph.opts.gammas[*b.gamma_lines.last().expect("found once")])
                ),
            ];
            wrap(&mut s, "  boundary", &items, 120);
        }
    }
    s
}
