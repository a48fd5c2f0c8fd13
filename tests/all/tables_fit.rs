//! The default tables fit 120 columns and lose nothing: `verify`'s summary has one line per
//! row whose cells agree with the report, its blocks carry every threshold and witness of the
//! wide layout; `--wide` is the one-line-per-row renderer (`output::table`), kept as it was;
//! `claims` likewise; the wrapper never breaks a word and never drops one.

use proptest::prelude::*;
use rewardbias::envs::EnvKind;
use rewardbias::verify::command::Args;
use rewardbias::verify::output::{self, fit, narrow, Format};
use rewardbias::verify::{self, claims, Report};

use crate::binary::{ok_stdout, rb, stderr};

const WIDTH: usize = 120;

fn report(f: Args) -> Report {
    let o = f.options().unwrap();
    verify::run(&o, |_| {}).unwrap()
}

fn flags(extra: impl FnOnce(&mut Args)) -> Args {
    let mut f = Args::default();
    extra(&mut f);
    f
}

fn assert_fits(text: &str, what: &str) {
    for (i, l) in text.lines().enumerate() {
        assert!(
            l.chars().count() <= WIDTH,
            "{what}: line {} has {} characters: {l}",
            i + 1,
            l.chars().count()
        );
    }
}

/// Runs of whitespace as one space: the wrapped text's words in order.
fn words(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn short_env(r: &verify::Row) -> &'static str {
    r.env
        .gym_id()
        .trim_start_matches("MiniGrid-")
        .trim_end_matches("-v0")
}

/// The summary lines of a one-report table: after the title and guarantee lines and the
/// header, up to the first blank line.
fn summary_lines(text: &str) -> Vec<&str> {
    let start = text
        .lines()
        .position(|l| l.starts_with("env "))
        .expect("a header line");
    text.lines()
        .skip(start + 1)
        .take_while(|l| !l.is_empty())
        .collect()
}

/// The block of `env`: from its `NAME:` line to the next blank line.
fn block<'a>(text: &'a str, env: &str) -> String {
    let head = format!("{env}:");
    let lines: Vec<&'a str> = text.lines().collect();
    let Some(i) = lines.iter().position(|l| *l == head) else {
        return String::new();
    };
    lines[i + 1..]
        .iter()
        .take_while(|l| !l.is_empty())
        .copied()
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every structural promise of the default table for `rep`.
fn check_narrow(rep: &Report, what: &str) {
    let text = narrow::table(rep, false);
    assert_fits(&text, what);
    assert_fits(&narrow::table(rep, true), &format!("{what}, polynomials"));
    // One summary line per row (a long verdict may add continuation lines, which start
    // blank), in report order, starting with its env and reward.
    let rows: Vec<&str> = summary_lines(&text)
        .into_iter()
        .filter(|l| !l.starts_with(' '))
        .collect();
    assert_eq!(
        rows.len(),
        rep.rows.len(),
        "{what}: one line per row\n{text}"
    );
    for (l, r) in rows.iter().zip(&rep.rows) {
        let cells: Vec<&str> = l
            .split("  ")
            .map(str::trim)
            .filter(|c| !c.is_empty())
            .collect();
        assert_eq!(cells[0], short_env(r), "{what}: {l}");
        assert_eq!(cells[1], r.reward.label(), "{what}: {l}");
        assert!(
            narrow::short_verdict(r).starts_with(cells[3]),
            "{what}: the verdict cell of {l}"
        );
        if let Some(p) = &r.picture {
            let cell = match p.thresholds.as_slice() {
                [] => "none".to_string(),
                [t] => t.decimal.clone(),
                [t, rest @ ..] => format!("{} (+{})", t.decimal, rest.len()),
            };
            assert_eq!(cells[4], cell, "{what}: the threshold cell of {l}");
        }
    }
    // The blocks carry what the summary leaves out: every threshold (the wide layout elides
    // past six as well), every witness, DAC's absorbing reward.
    for r in &rep.rows {
        let b = words(&block(&text, short_env(r)));
        let ts = r.picture.as_ref().map_or(&[][..], |p| &p.thresholds[..]);
        if ts.len() <= 6 {
            for t in ts {
                assert!(b.contains(&t.decimal), "{what}: {} missing\n{b}", t.decimal);
            }
        }
        if let Some(w) = &r.eval.witness {
            let want = format!("{} after {};", w.end, w.actions_text());
            assert!(
                b.contains(&words(&want)),
                "{what}: witness {want} missing\n{b}"
            );
        }
        if r.absorbing.is_some() {
            assert!(b.contains("[r_abs="), "{what}: DAC row missing\n{b}");
        }
    }
}

#[test]
fn the_default_verify_table_fits_120_columns_on_every_task_and_row() {
    let oracle = report(Args::default());
    assert_eq!(oracle.rows.len(), 40, "5 tasks x 8 rows");
    check_narrow(&oracle, "oracle at 0.99");
    check_narrow(
        &report(flags(|f| f.eps = Some("1/10".into()))),
        "eps 1/10 (FAIRL, per-row guarantees)",
    );
    check_narrow(
        &report(flags(|f| {
            f.discriminator = verify::Discriminator::Occupancy
        })),
        "occupancy discriminator",
    );
    check_narrow(
        &report(flags(|f| {
            f.expert.expert = verify::ExpertMode::All;
            f.gamma.gamma = "1/2".into();
        })),
        "expert all at 1/2",
    );
    let finite = report(flags(|f| f.horizon = "3".into()));
    check_narrow(&finite, "horizon 3");
    let text = narrow::table(&finite, false);
    assert!(
        !text.contains("gamma*"),
        "a finite horizon has no threshold column\n{text}"
    );
}

#[test]
fn long_cells_wrap_inside_the_table_and_blocks() {
    // A row with a mixed outcome (the longest verdict), dozens of thresholds, a long witness
    // and a gamma whose title does not fit on one line.
    let mut rep = report(flags(|f| {
        f.tasks.env = vec![EnvKind::DoorKey];
        f.gamma.gamma = "123456789/123456790".into();
    }));
    let r = rep
        .rows
        .iter_mut()
        .find(|r| {
            r.eval.witness.is_some() && r.picture.as_ref().is_some_and(|p| !p.thresholds.is_empty())
        })
        .unwrap();
    let third = num_rational::BigRational::new(1.into(), 3.into());
    r.eval.mix.looping = third.clone();
    r.eval.mix.failure = third.clone();
    r.eval.mix.timeout = third;
    let p = r.picture.as_mut().unwrap();
    let t = p.thresholds[0].clone();
    p.thresholds = vec![t; 40];
    let w = r.eval.witness.as_mut().unwrap();
    let acts = w.actions.clone();
    for _ in 0..10 {
        w.actions.extend(acts.iter().cloned());
    }
    check_narrow(&rep, "stressed row");
    let text = narrow::table(&rep, false);
    assert!(
        text.contains("... 36 more (--format json lists all 40) ..."),
        "{text}"
    );
}

#[test]
fn wide_is_the_one_line_renderer_and_the_binary_prints_it() {
    let f = flags(|f| f.tasks.env = vec![EnvKind::GoToDoor, EnvKind::DistShift1]);
    let rep = report(f);
    let reps = std::slice::from_ref(&rep);
    assert_eq!(
        output::render(reps, Format::Wide),
        output::table(&rep, false)
    );
    assert_eq!(
        output::render(reps, Format::WidePolynomials),
        output::table(&rep, true)
    );
    assert_eq!(
        output::render(reps, Format::Table),
        narrow::table(&rep, false)
    );
    let args = ["verify", "--env", "gotodoor", "--env", "distshift1"];
    let wide = ok_stdout(&[&args[..], &["--wide"]].concat());
    assert_eq!(wide, output::table(&rep, false));
    // One line per row: the title, the header, the rows, then the witnesses' block.
    let lines: Vec<&str> = wide.lines().collect();
    assert_eq!(lines.len(), 2 + rep.rows.len() + 2 + 10, "{wide}");
    assert!(
        lines.iter().any(|l| l.chars().count() > WIDTH),
        "the wide layout is wide"
    );
    let narrow_out = ok_stdout(&args);
    assert_eq!(narrow_out, narrow::table(&rep, false));
    assert_fits(&narrow_out, "the binary's default");
    // CSV and JSON do not change with the layout: --wide with them is refused.
    let o = rb(&[&args[..], &["--wide", "--format", "json"]].concat());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--wide"), "{}", stderr(&o));
}

#[test]
fn claims_markdown_fits_and_wide_is_the_one_line_table() {
    let o = Args::default().options().unwrap();
    let rows = claims::check_all(&o, |_| {}).unwrap();
    let text = claims::markdown_narrow(&rows, &o);
    assert_fits(&text, "claims");
    let table: Vec<&str> = text.lines().filter(|l| l.starts_with("| ")).collect();
    assert_eq!(
        table.len(),
        1 + rows.len(),
        "a header and one line per claim and task"
    );
    let flat = words(&text);
    for r in &rows {
        assert!(
            flat.contains(&words(&r.evidence)),
            "evidence of {} {}",
            r.claim,
            r.env
        );
        if let Some(w) = &r.witness {
            assert!(
                flat.contains(&words(&w.actions_text())),
                "witness of {}",
                r.claim
            );
        }
    }
    assert_eq!(ok_stdout(&["claims"]), text);
    let wide = ok_stdout(&["claims", "--wide"]);
    assert_eq!(wide, claims::markdown(&rows, &o));
    assert!(wide.lines().any(|l| l.chars().count() > WIDTH));
}

#[test]
fn wrap_keeps_long_words_whole() {
    let lines = fit::wrap("a /a/very/long/path/that/does/not/fit b", "x: ", "   ", 12);
    assert_eq!(
        lines,
        ["x: a", "   /a/very/long/path/that/does/not/fit", "   b"]
    );
    assert_eq!(fit::wrap("", "x: ", "  ", 12), ["x:"]);
}

proptest! {
    #![proptest_config(crate::common::prop_config())]

    /// Every line fits unless it is one word too long for any line; the words come back in
    /// order; every line starts with its prefix.
    #[test]
    fn wrap_fits_and_keeps_every_word(
        ws in prop::collection::vec("[a-z()>.-]{1,30}", 0..40),
        width in 10usize..60,
    ) {
        let text = ws.join(" ");
        let lines = fit::wrap(&text, "- ", "    ", width);
        for (i, l) in lines.iter().enumerate() {
            let prefix = if i == 0 { "- " } else { "    " };
            prop_assert!(l.starts_with(prefix.trim_end()), "{l}");
            let body = l.strip_prefix(prefix).unwrap_or("");
            prop_assert!(
                l.chars().count() <= width || !body.contains(' '),
                "line {i} too long: {l}"
            );
        }
        let back: Vec<&str> = lines
            .iter()
            .enumerate()
            .flat_map(|(i, l)| l[if i == 0 { 2.min(l.len()) } else { 4 }..].split_whitespace())
            .collect();
        prop_assert_eq!(back, ws.iter().map(String::as_str).collect::<Vec<_>>());
    }
}
