#[path = "../tests/common/mod.rs"]
mod common;
use num_rational::BigRational;
use rewardbias::rewards::RewardFn;
use rewardbias::solve::{exact_eval, solve, Method, TerminalValues};
use std::time::Instant;
fn main() {
    gcd_bench();
    let gamma: BigRational = "99/100".parse().unwrap();
    let m = common::with_oracle(&common::grid_world(7, 6, 3, false), RewardFn::Positive);
    let sol = solve(
        &m,
        &gamma,
        &TerminalValues::zero(),
        Method::ExactPolicyCertificate,
    )
    .unwrap();
    let t = Instant::now();
    let mut classes = 0;
    for _ in 0..1000 {
        classes =
            exact_eval::evaluate(&m, &gamma, &TerminalValues::zero(), &sol.policy).n_classes();
    }
    println!(
        "evaluate: {:.1} us per component ({} states, {classes} classes)",
        t.elapsed().as_secs_f64() * 1e3,
        m.n_states
    );
    let t = Instant::now();
    for _ in 0..1000 {
        let _ = solve(
            &m,
            &gamma,
            &TerminalValues::zero(),
            Method::ExactPolicyCertificate,
        )
        .unwrap();
    }
    println!(
        "solve: {:.1} us per component",
        t.elapsed().as_secs_f64() * 1e3
    );
    let v = sol.exact.unwrap().class_value(10).clone();
    let r = BigRational::from_integer(1.into());
    let t = Instant::now();
    let mut x = v.clone();
    for _ in 0..100000 {
        x = &r + &gamma * &v;
    }
    println!(
        "r + g v: {:.3} us (v = {v}, x = {x})",
        t.elapsed().as_secs_f64() * 10.0
    );
}
#[allow(dead_code)]
fn gcd_bench() {
    use num_bigint::BigInt;
    use num_integer::Integer;
    let a: BigInt = "47851315572079900".parse().unwrap();
    let b: BigInt = "772553055720799".parse().unwrap();
    let t = Instant::now();
    let mut g = BigInt::from(0);
    for _ in 0..100000 {
        g = a.gcd(&b);
    }
    println!(
        "gcd 60 bits: {:.3} us ({g})",
        t.elapsed().as_secs_f64() * 10.0
    );
    let a2 = &a * &a * &a * &a;
    let b2 = &b * &b * &b * &b * BigInt::from(3);
    let t = Instant::now();
    for _ in 0..100000 {
        g = a2.gcd(&b2);
    }
    println!(
        "gcd 240 bits: {:.3} us ({g})",
        t.elapsed().as_secs_f64() * 10.0
    );
    let t = Instant::now();
    let mut x = BigInt::from(0);
    for _ in 0..100000 {
        x = &a2 * &b + &b2 * &a;
    }
    println!(
        "mul+add 240x60: {:.3} us ({})",
        t.elapsed().as_secs_f64() * 10.0,
        x.bits()
    );
}
