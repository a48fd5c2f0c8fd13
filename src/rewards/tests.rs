//! Unit tests of the reward rows: values, oracles and names.

use super::*;
use crate::rational::q;

#[test]
fn stable_at_extreme_logits() {
    for r in RewardFn::all() {
        for h in [-700.0, 700.0] {
            let v = r.from_logit(h);
            assert!(v.is_finite(), "{r} at h={h} gave {v}");
        }
    }
    assert_eq!(RewardFn::Positive.from_logit(700.0), 700.0);
    assert_eq!(RewardFn::Positive.from_logit(-700.0), (-700.0f64).exp());
    assert_eq!(RewardFn::Negative.from_logit(-700.0), -700.0);
    assert!(RewardFn::Negative.from_logit(700.0) < 0.0);
    assert_eq!(RewardFn::BoundedNeutral.from_logit(700.0), 1.0);
    assert_eq!(RewardFn::Fairl.from_logit(-800.0), 0.0);
}

#[test]
fn matches_naive_formulas_at_moderate_logits() {
    for i in -40..=40 {
        let h = i as f64 / 4.0;
        let d = 1.0 / (1.0 + (-h).exp());
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
        assert!(close(RewardFn::Positive.from_logit(h), -(1.0 - d).ln()));
        assert!(close(RewardFn::Negative.from_logit(h), d.ln()));
        assert!(close(
            RewardFn::Neutral.from_logit(h),
            d.ln() - (1.0 - d).ln()
        ));
        assert!(close(RewardFn::BoundedNeutral.from_logit(h), 2.0 * d - 1.0));
        assert!(close(RewardFn::Fairl.from_logit(h), -h * h.exp()));
        assert!(close(RewardFn::ConstPositive.from_logit(h), -(0.5f64).ln()));
        assert!(close(RewardFn::ConstNegative.from_logit(h), (0.5f64).ln()));
        assert!(close(
            RewardFn::Positive.from_probability(d),
            -(1.0 - d).ln()
        ));
    }
}

#[test]
fn signs() {
    for h in [-30.0, -1.0, -1e-3, 1e-3, 1.0, 30.0] {
        assert!(RewardFn::Positive.from_logit(h) > 0.0);
        assert!(RewardFn::Dac.from_logit(h) > 0.0);
        assert_eq!(RewardFn::DacLogit.from_logit(h), h);
        assert!(RewardFn::Negative.from_logit(h) < 0.0);
        assert_eq!(RewardFn::Neutral.from_logit(h).signum(), h.signum());
        assert_eq!(RewardFn::BoundedNeutral.from_logit(h).signum(), h.signum());
        assert_eq!(RewardFn::Fairl.from_logit(h).signum(), -h.signum());
        assert!(RewardFn::ConstPositive.from_logit(h) > 0.0);
        assert!(RewardFn::ConstNegative.from_logit(h) < 0.0);
    }
}

#[test]
fn names_round_trip_and_aliases() {
    for r in RewardFn::all() {
        assert_eq!(r.name().parse::<RewardFn>().unwrap(), r);
        assert!(!r.model_name().contains(['+', '-']));
    }
    assert_eq!("-log(1-D)".parse::<RewardFn>().unwrap(), RewardFn::Positive);
    assert_eq!("log(D)".parse::<RewardFn>().unwrap(), RewardFn::Negative);
    assert_eq!(
        "logD-log(1-D)".parse::<RewardFn>().unwrap(),
        RewardFn::Neutral
    );
    assert_eq!(
        "-log(0.5)".parse::<RewardFn>().unwrap(),
        RewardFn::ConstPositive
    );
    assert_eq!(
        "log(0.5)".parse::<RewardFn>().unwrap(),
        RewardFn::ConstNegative
    );
    let err = "gail".parse::<RewardFn>().unwrap_err().to_string();
    assert!(
        err.contains("const-positive") && err.contains("-log(1-D)"),
        "{err}"
    );
    assert_eq!(RewardFn::paper_rows().len(), 6);
    assert!(RewardFn::ConstNegative.frozen_discriminator());
    assert!(!RewardFn::Neutral.frozen_discriminator());
}

#[test]
fn oracle_table() {
    let r = q(3, 2);
    let pair = |rf: RewardFn| {
        let p = rf.oracle(&r).unwrap();
        (p.expert, p.other)
    };
    assert_eq!(pair(RewardFn::Positive), (q(3, 2), q(0, 1)));
    assert_eq!(pair(RewardFn::Dac), (q(3, 2), q(0, 1)));
    assert_eq!(pair(RewardFn::DacLogit), (q(3, 2), q(-3, 2)));
    assert_eq!(pair(RewardFn::Negative), (q(0, 1), q(-3, 2)));
    assert_eq!(pair(RewardFn::Neutral), (q(3, 2), q(-3, 2)));
    assert_eq!(pair(RewardFn::BoundedNeutral), (q(3, 2), q(-3, 2)));
    assert_eq!(pair(RewardFn::ConstPositive), (q(3, 2), q(3, 2)));
    assert_eq!(pair(RewardFn::ConstNegative), (q(-3, 2), q(-3, 2)));
    assert_eq!(
        RewardFn::Fairl.oracle(&r),
        Err(NoFiniteOracle(RewardFn::Fairl))
    );
}

#[test]
fn ln_enclosures_contain_f64_ln() {
    for (n, d) in [
        (2, 1),
        (1, 2),
        (3, 7),
        (999_999, 1),
        (1, 1_000_000),
        (101, 100),
        (1, 1),
    ] {
        let x = q(n, d);
        let (lo, hi) = ln_enclosure(&x);
        assert!(lo <= hi);
        assert!(&hi - &lo < q(1, 1 << 40));
        let f = (n as f64 / d as f64).ln();
        assert!(
            (lo.to_f64().unwrap() - f).abs() <= 1e-14 * (1.0 + f.abs()),
            "{n}/{d}"
        );
    }
    // ln 2 is irrational: a certified enclosure has lo < hi.
    let (lo, hi) = ln_enclosure(&q(2, 1));
    assert!(lo < hi);
}

#[test]
fn imperfect_rewards_are_enclosed() {
    let eps = q(1, 100);
    for r in RewardFn::all() {
        let p = r.imperfect(&eps).unwrap();
        for e in [&p.expert, &p.other] {
            assert!(e.lo <= e.hi, "{r}");
            let slack = 1e-13 * (1.0 + e.approx.abs());
            assert!(e.lo.to_f64().unwrap() - slack <= e.approx, "{r}: {e:?}");
            assert!(e.approx <= e.hi.to_f64().unwrap() + slack, "{r}: {e:?}");
            assert_eq!(
                e.guarantee == Guarantee::Exact,
                r == RewardFn::BoundedNeutral
            );
        }
    }
    let b = RewardFn::BoundedNeutral.imperfect(&eps).unwrap();
    assert_eq!(b.expert.value, q(49, 50));
    assert_eq!(b.other.value, q(-49, 50));
    assert!(RewardFn::Neutral.imperfect(&q(1, 2)).is_err());
    assert!(RewardFn::Neutral.imperfect(&q(0, 1)).is_err());
}
