//! Reading a user's reward table: formats, kinds, exact values and one-line errors.

use std::path::Path;

use crate::common::q;
use num_rational::BigRational;
use rewardbias::rational;
use rewardbias::rewards::table::{
    parse_table, read_table, table_rewards, TableGuarantee, TableKind, TableValue,
};
use rewardbias::rewards::RewardFn;

fn jsonl(values: &[&str]) -> String {
    values
        .iter()
        .enumerate()
        .map(|(i, v)| format!("{{\"id\":{i},\"value\":{v}}}\n"))
        .collect()
}

fn err(text: &str, csv: bool, kind: TableKind, n: usize) -> String {
    parse_table(Path::new("t.jsonl"), text, csv, kind, n)
        .unwrap_err()
        .to_string()
}

#[test]
fn exact_decimals_and_fractions() {
    assert_eq!(rational::parse("0.1"), Some(q(1, 10)));
    assert_eq!(rational::parse("-2.5e-3"), Some(q(-1, 400)));
    assert_eq!(rational::parse("1E+2"), Some(q(100, 1)));
    assert_eq!(rational::parse(" 3/6 "), Some(q(1, 2)));
    assert_eq!(rational::parse(".5"), Some(q(1, 2)));
    for bad in ["", "1/0", "abc", "1e", "--1", "1.2.3", "nan", "inf"] {
        assert_eq!(rational::parse(bad), None, "{bad}");
    }
}

#[test]
fn doubles_convert_exactly() {
    use rewardbias::rational::exact_double;
    for x in [
        0.0,
        -0.0,
        1.0,
        -1.5,
        0.1,
        1e-300,
        5e-324,
        -2.2250738585072014e-308,
        1e300,
        3.0e15,
        123456.789,
        f64::MAX,
        f64::MIN_POSITIVE,
    ] {
        let q = exact_double(x).unwrap();
        assert_eq!(q, BigRational::from_float(x).unwrap(), "{x}");
        // Lowest terms without a gcd: normalising changes nothing.
        assert_eq!(
            BigRational::new(q.numer().clone(), q.denom().clone()).denom(),
            q.denom()
        );
    }
    assert_eq!(exact_double(f64::NAN), None);
    assert_eq!(exact_double(f64::INFINITY), None);
}

#[test]
fn python_style_lines() {
    // json.dumps puts spaces after separators; other keys are ignored.
    let text = "{\"id\": 1, \"value\": -0.5, \"state\": 0}\n{\"value\": \"1/3\", \"id\": 0}\n";
    let t = parse_table(Path::new("t"), text, false, TableKind::Reward, 2).unwrap();
    assert_eq!(
        t.values,
        vec![
            TableValue::Exact(Box::new(q(1, 3))),
            TableValue::Exact(Box::new(q(-1, 2)))
        ]
    );
    let e = err(
        "{\"id\": \"1\", \"value\": 1}\n",
        false,
        TableKind::Reward,
        2,
    );
    assert!(e.contains("field `id`"), "{e}");
}

#[test]
fn kinds_and_formats() {
    let t = parse_table(
        Path::new("t.jsonl"),
        &jsonl(&["0.1", "\"1/3\"", "-2"]),
        false,
        TableKind::Reward,
        3,
    )
    .unwrap();
    assert_eq!(t.values[1], TableValue::Exact(Box::new(q(1, 3))));
    let r = table_rewards(&t, RewardFn::Neutral).unwrap();
    assert_eq!(r.guarantee, TableGuarantee::Exact);
    assert_eq!(
        [r.get(0), r.get(1), r.get(2)],
        [&q(1, 10), &q(1, 3), &q(-2, 1)]
    );

    // CSV with a header, in any order, and blank lines.
    let csv = "id,value\n2,0.75\n\n0,0.5\n1,\"1/4\"\n";
    let t = parse_table(Path::new("t.csv"), csv, true, TableKind::D, 3).unwrap();
    let r = table_rewards(&t, RewardFn::Neutral).unwrap();
    assert_eq!(r.guarantee, TableGuarantee::ExactForDoubles);
    // Neutral at D = 1/2 is logit 0; at 3/4 it is ln 3 as the double the formula gives.
    assert_eq!(r.get(0), &q(0, 1));
    assert_eq!(
        r.get(2),
        &BigRational::from_float(0.75f64.ln() - 0.25f64.ln()).unwrap()
    );
    // Equal doubles share one value.
    let t = parse_table(
        Path::new("t"),
        &jsonl(&["1.5", "1.5", "-1.5"]),
        false,
        TableKind::Logit,
        3,
    )
    .unwrap();
    let r = table_rewards(&t, RewardFn::Positive).unwrap();
    assert_eq!(r.values.len(), 2);
    let sp = |h: f64| BigRational::from_float(rewardbias::rewards::softplus(h)).unwrap();
    assert_eq!(r.get(1), &sp(1.5));
    assert_eq!(r.get(2), &sp(-1.5));
}

#[test]
fn bad_tables_name_file_line_field_and_fix() {
    let e = err(&jsonl(&["0.5", "0.5"]), false, TableKind::D, 3);
    assert!(
        e.starts_with("t.jsonl: field `id`") && e.contains("1 of 3") && e.contains("2"),
        "{e}"
    );
    let e = err(
        "{\"id\":0,\"value\":1}\n{\"id\":0,\"value\":2}\n",
        false,
        TableKind::Reward,
        2,
    );
    assert!(
        e.starts_with("t.jsonl:2: field `id`") && e.contains("twice (first on line 1)"),
        "{e}"
    );
    let e = err("{\"id\":5,\"value\":1}\n", false, TableKind::Reward, 2);
    assert!(
        e.starts_with("t.jsonl:1: field `id`") && e.contains("does not exist"),
        "{e}"
    );
    // Ids are checked against the task after the lines are parsed, in file order: an unknown
    // id before a broken line is the error, and a broken line before an unknown id is.
    let e = err(
        "{\"id\":0,\"value\":1}\n{\"id\":7,\"value\":1}\nnot json\n",
        false,
        TableKind::Reward,
        2,
    );
    assert!(
        e.starts_with("t.jsonl:2: field `id`") && e.contains("does not exist"),
        "{e}"
    );
    let e = err(
        "{\"id\":0,\"value\":1}\nnot json\n{\"id\":7,\"value\":1}\n",
        false,
        TableKind::Reward,
        2,
    );
    assert!(e.starts_with("t.jsonl:2: "), "{e}");
    assert!(!e.contains("does not exist"), "{e}");
    // ... and before a duplicate or a bad value later in the file.
    let e = err(
        "{\"id\":9,\"value\":1}\n{\"id\":9,\"value\":NaN}\n",
        false,
        TableKind::Logit,
        2,
    );
    assert!(
        e.starts_with("t.jsonl:1: field `id`") && e.contains("does not exist"),
        "{e}"
    );
    let e = err("{\"id\":0,\"value\":NaN}\n", false, TableKind::Logit, 1);
    assert!(
        e.starts_with("t.jsonl:1: field `value`") && e.contains("not finite"),
        "{e}"
    );
    let e = err(
        "{\"id\":0,\"value\":\"inf\"}\n",
        false,
        TableKind::Reward,
        1,
    );
    assert!(
        e.contains("field `value`") && e.contains("not finite"),
        "{e}"
    );
    let e = err("{\"id\":0,\"value\":1e400}\n", false, TableKind::Logit, 1);
    assert!(e.contains("not finite"), "{e}");
    for d in ["0", "1", "1.5", "-0.1"] {
        let e = err(&jsonl(&[d]), false, TableKind::D, 1);
        assert!(e.contains("outside (0, 1)") && e.contains("clip"), "{e}");
    }
    let e = err("{\"id\":\"x\",\"value\":1}\n", false, TableKind::Reward, 1);
    assert!(
        e.contains("field `id`") && e.contains("states --pairs"),
        "{e}"
    );
    let e = err("{\"value\":1}\n", false, TableKind::Reward, 1);
    assert!(e.contains("field `id`: missing"), "{e}");
    let e = err("0;1\n", true, TableKind::Reward, 1);
    assert!(
        e.starts_with("t.jsonl:1: field `value`") && e.contains("id,value"),
        "{e}"
    );
    let e = err("not json\n", false, TableKind::Reward, 1);
    assert!(e.contains("not a JSON object"), "{e}");
    // FAIRL overflows at large logits: named, with the pair's line.
    let t = parse_table(
        Path::new("t"),
        &jsonl(&["0", "800"]),
        false,
        TableKind::Logit,
        2,
    )
    .unwrap();
    let e = table_rewards(&t, RewardFn::Fairl).unwrap_err().to_string();
    assert!(
        e.starts_with("t:2: field `value`") && e.contains("id 1") && e.contains("fairl"),
        "{e}"
    );
    // A missing file: named.
    let e = read_table(Path::new("/nonexistent/t.jsonl"), TableKind::D, 1)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("/nonexistent/t.jsonl"), "{e}");
}

proptest::proptest! {
    #![proptest_config(crate::common::prop_config_with(256))]

    /// The learned-reward conversion against the plain one-map interning it replaces: the same
    /// distinct values in order of first use, the same index per pair, the doubles beside
    /// them; on logits drawn from a small pool (many repeats, both zeros) or freely, with up
    /// to 40,000 pairs so that the bucketed path splits the keys.
    #[test]
    fn logit_rewards_intern_in_order_of_first_use(
        pool in proptest::collection::vec(-30.0f64..30.0, 1..50),
        picks in proptest::collection::vec(0usize..1000, 0..40_000),
        row in proptest::sample::select(vec![RewardFn::Neutral, RewardFn::Positive, RewardFn::Negative]),
    ) {
        use std::collections::HashMap;
        let mut pool = pool;
        pool.extend([0.0, -0.0]);
        let h: Vec<f64> = picks
            .iter()
            .map(|&i| if i < 500 { pool[i % pool.len()] } else { i as f64 * 0.37 - 185.0 })
            .collect();
        let got = rewardbias::rewards::table::logit_rewards(&h, row).unwrap();
        let mut seen: HashMap<u64, u32> = HashMap::new();
        let mut floats = Vec::new();
        let mut index = Vec::new();
        for &x in &h {
            let r = row.from_logit(x);
            let r = if r == 0.0 { 0.0 } else { r };
            let k = *seen.entry(r.to_bits()).or_insert_with(|| {
                floats.push(r);
                floats.len() as u32 - 1
            });
            index.push(k);
        }
        proptest::prop_assert_eq!(&got.index, &index);
        proptest::prop_assert_eq!(&got.floats, &floats);
        let exact: Vec<BigRational> = floats.iter().map(|&r| rational::exact_double(r).unwrap()).collect();
        proptest::prop_assert_eq!(&got.values, &exact);
    }
}

/// `verify --reward-table` checks a table against its own line count while the task's pairs
/// are enumerated, and against the task's after; this must report what checking against the
/// task directly reports, on tables of the right size, too long and too short, and with the
/// common line form mixed with the forms the full parser takes.
#[test]
fn checking_a_dense_table_first_reports_as_checking_it_against_the_task() {
    let n = 300;
    // Ids shuffled over the lines (i * 7 mod n, 7 coprime to 300), spacing varied, a blank
    // line, one line with its keys reversed and one with a fraction as a string.
    let mut text = String::new();
    for i in 0..n {
        let id = i * 7 % n;
        let v = 0.001 + 0.99 * (i as f64) / n as f64;
        match i % 5 {
            0 => text.push_str(&format!("{{\"id\":{id},\"value\":{v}}}\n")),
            1 => text.push_str(&format!("{{\"id\": {id}, \"value\": {v}}}\n")),
            2 => text.push_str(&format!(" {{ \"value\": {v}, \"id\": {id} }}\n\n")),
            3 => text.push_str(&format!(
                "{{\"id\":{id},\"value\":\"{}/{}\"}}\n",
                i + 1,
                n + 2
            )),
            _ => text.push_str(&format!("{{\"id\":{id},\"value\":{v},\"note\":\"x\"}}\n")),
        }
    }
    let dir = std::env::temp_dir().join(format!("rb-dense-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("dense.jsonl");
    std::fs::write(&path, &text).unwrap();
    let read = || rewardbias::rewards::table::read_lines(&path, TableKind::D).unwrap();
    let dense = read().dense().unwrap_or_else(|_| panic!("a dense table"));
    assert_eq!(dense.values.len(), n);
    for m in [n - 2, n, n + 3] {
        let direct = read().validate(m);
        let via = dense.clone().into_lines().validate(m);
        match (direct, via) {
            (Ok(a), Ok(b)) => {
                assert_eq!(a.values, b.values);
                assert_eq!(a.lines, b.lines);
            }
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{m} pairs"),
            (a, b) => panic!(
                "{m} pairs: directly {:?}, via the dense table {:?}",
                a.is_ok(),
                b.is_ok()
            ),
        }
    }
    // A table that is not dense keeps its lines, and their errors.
    let mut holes = text.clone();
    holes.push_str(&format!("{{\"id\":{},\"value\":0.5}}\n", n + 10));
    std::fs::write(&path, &holes).unwrap();
    let lines = read().dense().expect_err("not dense");
    let e = lines.validate(n).unwrap_err().to_string();
    assert!(e.contains(&format!("id {} does not exist", n + 10)), "{e}");
    assert!(
        e.contains(&format!(":{}:", text.lines().count() + 1)),
        "{e}"
    );
}
