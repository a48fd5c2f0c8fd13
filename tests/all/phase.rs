//! `phase`: its two families of exact lines checked against independent answers. Along every
//! oracle row's direction the gamma breakpoints equal `verify`'s thresholds for that row; at a
//! fixed gamma, on either side of every direction breakpoint (and at it), certified
//! fixed-direction solves give the success the sweep reports; the JSON contract; bad input.

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::Zero;

use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::phase::command::{absorbing_arg, gammas_arg, thetas_arg};
use rewardbias::phase::{self, Direction, Options, Support};
use rewardbias::rational::Gamma;
use rewardbias::rewards::RewardFn;
use rewardbias::solve::step_fn::{success_range, SuccessRange};
use rewardbias::solve::{solve_many, Method, TerminalValues};
use rewardbias::verify::{self, prepare_with, Discriminator, ExpertMode};

use crate::binary::{fails_with, ok, rb};

fn opts(envs: Vec<EnvKind>, supports: Vec<Support>, gammas: &str, thetas: &str) -> Options {
    Options {
        envs,
        supports,
        variant: Variant::Paper,
        expert: ExpertMode::First,
        absorbing: None,
        gammas: gammas_arg(gammas).unwrap(),
        thetas: thetas_arg(thetas).unwrap(),
        directions: Vec::new(),
        mdp: None,
    }
}

fn disc(s: Support) -> Discriminator {
    match s {
        Support::Action => Discriminator::Action,
        Support::Occupancy => Discriminator::Occupancy,
    }
}

/// `phase`'s direction line of every oracle row (R = 1) is `verify`'s thresholds for the row:
/// the same polynomials, isolating intervals and successes, on every task and both supports,
/// with DAC's rows on the plane b:p = 1:1 (their absorbing reward is the expert reward).
#[test]
fn direction_lines_are_verify_thresholds() {
    for absorbing in [false, true] {
        let rows: Vec<RewardFn> = RewardFn::all()
            .into_iter()
            .filter(|r| *r != RewardFn::Fairl && r.absorbing() == absorbing)
            .collect();
        let dirs: Vec<Direction> = rows
            .iter()
            .map(|r| {
                let p = r.oracle(&BigRational::from_integer(1.into())).unwrap();
                Direction::new(p.expert.to_integer(), p.other.to_integer()).unwrap()
            })
            .collect();
        let mut o = opts(
            EnvKind::ALL.to_vec(),
            vec![Support::Action, Support::Occupancy],
            "1/2",
            "1:0",
        );
        o.directions = dirs.clone();
        if absorbing {
            o.absorbing = Some((1.into(), 1.into()));
        }
        let ph = phase::run(&o, |_| {}).unwrap();
        let mut compared = 0;
        for t in &ph.tasks {
            let mut vo = verify::Options::new(Gamma::parse("0.99").unwrap());
            vo.envs = vec![t.env];
            vo.rewards = rows.clone();
            vo.discriminator = disc(t.support);
            let rep = verify::run(&vo, |_| {}).unwrap();
            for row in &rep.rows {
                let i = rows.iter().position(|r| *r == row.reward).unwrap();
                let line = t
                    .direction_lines
                    .iter()
                    .find(|l| !l.grid && l.dir == dirs[i])
                    .unwrap();
                let want = &row.picture.as_ref().unwrap().thresholds;
                let got = &line.picture.thresholds;
                let key = |x: &verify::Threshold| {
                    (
                        x.polynomial.clone(),
                        x.interval.clone(),
                        x.success_below.clone(),
                        x.success_at.clone(),
                        x.success_above.clone(),
                    )
                };
                assert_eq!(
                    got.iter().map(key).collect::<Vec<_>>(),
                    want.iter().map(key).collect::<Vec<_>>(),
                    "{} / {} / {}",
                    t.env.gym_id(),
                    t.support.name(),
                    row.reward.name()
                );
                compared += 1;
            }
        }
        assert_eq!(compared, 10 * rows.len());
    }
}

/// A direction strictly inside the counter-clockwise arc from `a` to `b`: their sum when the
/// arc is less than a half turn, else `a` turned by 90 degrees (inside an arc of at least a
/// half turn, a whole turn when `a == b`).
fn between(a: &Direction, b: &Direction) -> Direction {
    let cross = &a.p * &b.q - &a.q * &b.p;
    if cross > BigInt::zero() {
        Direction::new(&a.p + &b.p, &a.q + &b.q).unwrap()
    } else {
        Direction::new(-&a.q, a.p.clone()).unwrap()
    }
}

/// The exact success at direction `d` by certified solves of every component.
fn solved(
    prep: &verify::Prepared,
    gamma: &Gamma,
    d: &Direction,
    ratio: &BigRational,
) -> SuccessRange {
    let (p, q, b) = d.rewards(ratio);
    let dets: Vec<_> = prep
        .dets
        .iter()
        .map(|x| {
            let mut x = x.clone();
            x.reward_values = vec![q.clone(), p.clone()];
            x
        })
        .collect();
    let term = TerminalValues::absorbing(gamma, &b);
    let sols = solve_many(&dets, gamma, &term, Method::ExactPolicyCertificate);
    let mut total = SuccessRange::default();
    for ((x, sol), c) in dets.iter().zip(sols).zip(&prep.mdp.components) {
        total = total + success_range(x, &sol.unwrap().optimal, &c.initial);
    }
    total
}

fn check_gamma_line(env: EnvKind, support: Support, gamma: &str, absorbing: Option<(i64, i64)>) {
    let mut o = opts(vec![env], vec![support], gamma, "4");
    o.absorbing = absorbing.map(|(b, p)| (BigInt::from(b), BigInt::from(p)));
    let ratio = o.ratio();
    let ph = phase::run(&o, |_| {}).unwrap();
    let line = &ph.tasks[0].gamma_lines[0];
    let g = &o.gammas[0];
    let prep = prepare_with(
        EnvSpec::new(env, Variant::Paper),
        ExpertMode::First,
        disc(support),
    );
    let name = format!("{} / {} / gamma {gamma}", env.gym_id(), support.name());
    if let Some(e) = &line.everywhere {
        for d in ["1:0", "0:1", "-1:0", "0:-1", "3:-7"] {
            let d = Direction::parse(d).unwrap();
            assert_eq!(&solved(&prep, g, &d, &ratio), e, "{name} at {}", d.text());
        }
        return;
    }
    let n = line.points.len();
    assert!(
        n >= 2,
        "{name}: a success that changes changes at least twice on the circle"
    );
    for (k, pt) in line.points.iter().enumerate() {
        assert!(
            !(pt.before == pt.at && pt.at == pt.after),
            "{name}: a breakpoint changes the success, if only at one point"
        );
        assert_eq!(
            solved(&prep, g, &pt.dir, &ratio),
            pt.at,
            "{name} at {}",
            pt.dir.text()
        );
        let next = &line.points[(k + 1) % n];
        let mid = between(&pt.dir, &next.dir);
        assert_eq!(
            solved(&prep, g, &mid, &ratio),
            pt.after,
            "{name} between {} and {} ({})",
            pt.dir.text(),
            next.dir.text(),
            mid.text()
        );
        assert_eq!(pt.after, next.before, "{name}: consecutive arcs agree");
    }
    for b in &ph.tasks[0].boundaries {
        assert!(
            b.tie.checked,
            "{name}: the tie {} vs {} vanishes at its breakpoint",
            b.tie.before, b.tie.after
        );
    }
}

/// Every direction breakpoint of a gamma line against certified solves at it and strictly
/// inside each arc: all five tasks at gamma 9/10 under the action support, and the occupancy
/// support, another gamma and DAC's absorbing plane on the smaller tasks.
#[test]
fn gamma_lines_agree_with_fixed_direction_solves() {
    for env in EnvKind::ALL {
        check_gamma_line(env, Support::Action, "9/10", None);
    }
    for env in [EnvKind::Empty, EnvKind::DistShift1, EnvKind::GoToDoor] {
        check_gamma_line(env, Support::Occupancy, "9/10", None);
        check_gamma_line(env, Support::Action, "99/100", Some((1, 1)));
    }
    check_gamma_line(
        EnvKind::RedBlueDoors,
        Support::Occupancy,
        "1/2",
        Some((-1, 2)),
    );
}

/// The positive row's direction 1:0 on Empty: the paper's threshold (sqrt 5 - 1)/2 on its
/// direction line, and on the gamma lines 1:0 succeeds below it and loops above it.
#[test]
fn positive_row_crosses_at_the_golden_threshold() {
    let mut o = opts(
        vec![EnvKind::Empty],
        vec![Support::Action],
        "3/5,16/25",
        "8",
    );
    o.directions = vec![Direction::of(1, 0).unwrap()];
    let ph = phase::run(&o, |_| {}).unwrap();
    let t = &ph.tasks[0];
    let line = t.direction_lines.iter().find(|l| !l.grid).unwrap();
    assert_eq!(line.picture.thresholds.len(), 1);
    assert!(line.picture.thresholds[0].is_paper_threshold);
    let positive = o
        .thetas
        .iter()
        .position(|d| *d == Direction::of(1, 0).unwrap())
        .unwrap();
    let one = BigRational::from_integer(1.into());
    assert_eq!(
        t.gamma_lines[0].on_thetas[positive].min, one,
        "3/5 < 0.618: succeeds"
    );
    assert!(
        t.gamma_lines[1].on_thetas[positive].max.is_zero(),
        "16/25 > 0.618: loops"
    );
}

#[test]
fn json_contract() {
    let o = ok(rb(&[
        "phase",
        "--env",
        "distshift1",
        "--support",
        "action",
        "--gammas",
        "1/2,9/10",
        "--thetas",
        "8",
        "--directions",
        "1:0,1:-1,0:-1",
        "--format",
        "json",
    ]));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["completeness"].as_str().unwrap().contains("grid lines"));
    let t = &v["tasks"][0];
    assert_eq!(t["env"], "MiniGrid-DistShift1-v0");
    assert_eq!(t["support"], "action");
    let dl = t["direction_lines"].as_array().unwrap();
    assert_eq!(dl.len(), 8 + 3);
    for d in dl {
        assert!(d["p"].is_string() && d["q"].is_string() && d["thresholds"].is_array());
    }
    let neutral = dl
        .iter()
        .find(|d| d["p"] == "1" && d["q"] == "-1" && d["grid"] == false)
        .unwrap();
    assert_eq!(neutral["thresholds"][0]["decimal"], "0.911896800877");
    assert!(neutral["thresholds"][0]["polynomial"].is_array());
    let gl = t["gamma_lines"].as_array().unwrap();
    assert_eq!(gl[0]["gamma"], "1/2");
    assert_eq!(gl[1]["gamma"], "9/10");
    let bp = &gl[1]["breakpoints"][0];
    for f in ["p", "q"] {
        assert!(bp[f].as_str().unwrap().parse::<i64>().is_ok());
    }
    for f in ["success_before", "success_after"] {
        assert!(bp[f]["min"].is_number() && bp[f]["max"].is_number());
    }
    assert!(t["boundaries"]
        .as_array()
        .unwrap()
        .iter()
        .all(|b| b["checked"] == true));
    let csv = ok(rb(&[
        "phase",
        "--env",
        "distshift1",
        "--gammas",
        "1/2",
        "--thetas",
        "4",
        "--format",
        "csv",
    ]));
    assert!(String::from_utf8_lossy(&csv.stdout).starts_with("kind,env,support,gamma,p,q,theta"));
    let table = ok(rb(&[
        "phase", "--env", "gotodoor", "--gammas", "8", "--thetas", "8",
    ]));
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.lines().all(|l| l.chars().count() <= 120), "{text}");
    assert!(text.contains("grid lines"));
}

#[test]
fn svg_per_task_and_support() {
    let dir = std::env::temp_dir().join(format!("rb-phase-svg-{}", std::process::id()));
    ok(rb(&[
        "phase",
        "--env",
        "empty",
        "--gammas",
        "4",
        "--thetas",
        "8",
        "--svg",
        dir.to_str().unwrap(),
        "--format",
        "csv",
    ]));
    for s in ["action", "occupancy"] {
        let svg = std::fs::read_to_string(dir.join(format!("phase-empty-{s}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("<rect") && svg.contains("positive"));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_names_the_flag() {
    for (args, needle) in [
        (vec!["--gammas", ""], "--gammas"),
        (vec!["--gammas", "0.9,0.5"], "not increasing"),
        (vec!["--gammas", "0.5,1.5"], "--gammas"),
        (vec!["--thetas", "0"], "--thetas"),
        (vec!["--thetas", "1:0,0:-1"], "increasing angle"),
        (vec!["--directions", "0:0"], "--directions"),
        (vec!["--absorbing", "1:0"], "--absorbing"),
        (vec!["--absorbing", "x"], "--absorbing"),
    ] {
        let mut a = vec!["phase", "--env", "empty"];
        a.extend(args.iter());
        let e = fails_with(&rb(&a), 2, needle);
        assert_eq!(e.trim().lines().count(), 1, "{e}");
    }
    // clap's own message for a support that does not exist (the equilibrium discriminator is
    // `verify --discriminator equilibrium`, not a support).
    fails_with(&rb(&["phase", "--support", "equilibrium"]), 2, "--support");
    assert!(gammas_arg("64").unwrap().len() == 64);
    assert!(absorbing_arg("2:-4").unwrap() == (BigInt::from(-2), BigInt::from(4)));
}
