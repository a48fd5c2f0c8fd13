//! The committed scenario files: table1-seeds10 is table1 with ten seeds, and both carry the
//! published-DAC row beside the paper's rows.

use std::path::PathBuf;

use rewardbias::experiments::{Row, Scenario};
use rewardbias::rewards::RewardFn;

fn load(name: &str) -> Scenario {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name);
    Scenario::load(&p).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn seeds10_is_table1_with_ten_seeds() {
    let (t1, t10) = (load("table1.toml"), load("table1-seeds10.toml"));
    let (mut a, mut b) = (t1.identity(), t10.identity());
    // Everything but the name and the seeds must agree.
    for v in [&mut a, &mut b] {
        v["name"] = serde_json::Value::Null;
        for e in v["envs"].as_array_mut().unwrap() {
            e["seeds"] = serde_json::Value::Null;
        }
    }
    assert_eq!(a, b);
    let ten: Vec<u64> = (1..=10).collect();
    for (p1, p10) in t1.envs.iter().zip(&t10.envs) {
        assert_eq!(p10.seeds, ten, "{:?}", p10.env);
        assert!(
            p1.seeds.iter().all(|s| p10.seeds.contains(s)),
            "{:?}: table1's seeds {:?} are not all in table1-seeds10",
            p1.env,
            p1.seeds
        );
    }
}

#[test]
fn table_scenarios_have_the_paper_rows_and_published_dac() {
    for name in ["table1.toml", "table1-seeds10.toml", "smoke.toml"] {
        let s = load(name);
        for r in RewardFn::paper_rows() {
            assert!(s.rows.contains(&Row::Gail(r)), "{name} lacks {r}");
        }
        assert!(s.rows.contains(&Row::Gail(RewardFn::DacLogit)), "{name}");
        assert!(s.rows.contains(&Row::EnvReward), "{name}");
    }
}
