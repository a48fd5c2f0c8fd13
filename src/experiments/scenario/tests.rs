//! Unit tests of the scenario schema: parsing, validation messages and the grid.

use super::located::{line_of, SpanIndex};
use super::*;

const OK: &str = r#"
name = "t"
seeds = [1, 2]
rewards = ["neutral", "env-reward"]

[envs.empty]
frames = 1000

[envs.redbluedoors]
frames = 2000
num_steps = 64
seeds = [4]

[train]
num_envs = 2
num_steps = 32
num_minibatches = 2
disc_batch_size = 16
"#;

fn err(text: &str) -> String {
    Scenario::parse(text, Path::new("s.toml"))
        .unwrap_err()
        .to_string()
}

#[test]
fn grid_order_and_overrides() {
    let s = Scenario::parse(OK, Path::new("s.toml")).unwrap();
    let runs: Vec<String> = s.runs().iter().map(|k| k.to_string()).collect();
    assert_eq!(
        runs,
        [
            "empty/neutral/seed1",
            "empty/neutral/seed2",
            "redbluedoors/neutral/seed4",
            "empty/env-reward/seed1",
            "empty/env-reward/seed2",
            "redbluedoors/env-reward/seed4",
        ]
    );
    let spec = s.spec(&s.runs()[2]);
    assert_eq!(spec.config.num_steps, 64);
    assert_eq!(spec.config.frames, 2000);
    assert_eq!(spec.eval_episodes, vec![20, 1000]);
    assert_eq!(s.spec(&s.runs()[0]).config.num_steps, 32);
    assert_eq!(s.run_frames(EnvKind::Empty), 960);
}

#[test]
fn unknown_train_field_names_line_and_field() {
    let e = err(&OK.replace("num_envs = 2", "num_envz = 2"));
    assert!(
        e.starts_with("s.toml:15: field `train.num_envz`: unknown field"),
        "{e}"
    );
}

#[test]
fn wrong_type_names_line_and_field() {
    let e = err(&OK.replace("frames = 2000", "frames = \"lots\""));
    assert!(
        e.starts_with("s.toml:10: field `envs.redbluedoors.frames`:"),
        "{e}"
    );
}

#[test]
fn unknown_reward_names_its_index() {
    let e = err(&OK.replace("\"neutral\", ", "\"neutral\",\n  \"postive\", "));
    assert!(
        e.starts_with("s.toml:5: field `rewards[1]`: unknown reward `postive`"),
        "{e}"
    );
}

#[test]
fn span_index_finds_fields_under_dotted_headers() {
    let ix = SpanIndex::parse(OK).expect("the span index reads valid TOML");
    let line = |p: &str| line_of(OK, ix.span_of(p).unwrap().start);
    assert_eq!(line("envs.redbluedoors.num_steps"), 11);
    assert_eq!(line("seeds[1]"), 3);
    assert_eq!(line("train.num_envs"), 15);
    assert_eq!(
        ix.path_at(OK.find("64").unwrap()),
        "envs.redbluedoors.num_steps"
    );
    assert_eq!(ix.path_at(OK.find("\"env-reward\"").unwrap()), "rewards[1]");
}

#[test]
fn unknown_env_names_the_table() {
    let e = err(&OK.replace("[envs.empty]", "[envs.emtpy]"));
    assert!(
        e.starts_with("s.toml:6: field `envs.emtpy`: unknown variant `emtpy`"),
        "{e}"
    );
}

#[test]
fn missing_frames_names_the_table() {
    let e = err(&OK.replace("frames = 1000\n", ""));
    assert!(
        e.contains("field `envs.empty.frames`: missing field"),
        "{e}"
    );
}

#[test]
fn frames_in_train_is_refused() {
    let e = err(&OK.replace("num_envs = 2", "num_envs = 2\nframes = 5"));
    assert!(
        e.starts_with("s.toml:16: field `train.frames`: the frame budget is per env"),
        "{e}"
    );
}

#[test]
fn bad_config_names_the_override() {
    let e = err(&OK.replace("num_steps = 64", "num_steps = 7"));
    assert!(e.contains("field `envs.redbluedoors.num_steps`"), "{e}");
}

#[test]
fn syntax_error_names_the_line() {
    let e = err(&OK.replace("frames = 1000", "frames = = 1000"));
    assert!(e.starts_with("s.toml:7: field `envs.empty.frames`:"), "{e}");
}

#[test]
fn shard_parsing_and_partition() {
    assert_eq!("2/3".parse::<Shard>(), Ok(Shard { index: 2, count: 3 }));
    assert!("0/3".parse::<Shard>().is_err());
    assert!("4/3".parse::<Shard>().is_err());
    assert!("x".parse::<Shard>().is_err());
    for n in 1..6 {
        for k in 0..40 {
            let owners = (1..=n)
                .filter(|&i| Shard { index: i, count: n }.contains(k))
                .count();
            assert_eq!(owners, 1);
        }
    }
}

#[test]
fn identity_ignores_the_description() {
    let a = Scenario::parse(OK, Path::new("a")).unwrap();
    let b = Scenario::parse(&format!("description = \"x\"\n{OK}"), Path::new("b")).unwrap();
    assert_eq!(a.identity(), b.identity());
    let c = Scenario::parse(&OK.replace("frames = 1000", "frames = 999"), Path::new("c")).unwrap();
    let d = first_difference(&a.identity(), &c.identity()).unwrap();
    assert!(d.starts_with("`envs[0].config.frames`: 1000 vs 999"), "{d}");
}
