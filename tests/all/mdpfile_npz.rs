//! The npz form of the finite-MDP file (docs/mdp-format.md): JSON -> npz -> MDP gives the same
//! MDP and the same `verify` output (deterministic and stochastic, every expert form, every
//! discriminator), and bad npz files are one-line errors naming the array or field, the state
//! and the fix.

use std::io::Cursor;

use ndarray::{arr1, Array1};
use ndarray_npy::NpzWriter;
use rewardbias::envs::{EnvKind, EnvSpec, Variant};
use rewardbias::mdpfile::{npz, read, rows, write, FileMdp};
use rewardbias::rational::{q, Gamma};
use rewardbias::verify::{output, Discriminator, Options};

use crate::binary::{fails_in_one_line, ok, rb, stdout};
use crate::common::THREE_MDP;

fn verify_json(m: FileMdp, disc: Discriminator) -> String {
    let mut o = Options::new(Gamma::new(q(9, 10)).unwrap());
    o.discriminator = disc;
    output::json(&rows::run_mdp(&o, m, "m", |_| {}).unwrap())
}

/// JSON text -> MDP -> npz bytes -> MDP: the same JSON text back, the same verify output.
fn round_trip(text: &str) {
    let a = read::from_slice(text.as_bytes(), "m").unwrap();
    let bytes = npz::to_npz(&a).unwrap();
    assert!(npz::is_npz(&bytes));
    let b = read::from_bytes(&bytes, "m").unwrap();
    assert_eq!(write::to_json(&a), write::to_json(&b));
    for d in [
        Discriminator::Action,
        Discriminator::Occupancy,
        Discriminator::Equilibrium,
    ] {
        assert_eq!(
            verify_json(a.clone(), d),
            verify_json(b.clone(), d),
            "{d:?}"
        );
    }
}

#[test]
fn json_and_npz_give_the_same_mdp_and_the_same_verify_output() {
    round_trip(THREE_MDP);
    let with_expert = |e: &str| {
        THREE_MDP.replace(
            r#""initial": [[0, "1"]],"#,
            &format!(r#""initial": [[0, "1"]], "expert": {e},"#),
        )
    };
    round_trip(&with_expert(r#"{"policy": [0, 0, null]}"#));
    round_trip(&with_expert(r#"{"policy": [[0, 1], 0, null]}"#));
    round_trip(&with_expert(r#"{"demonstrations": [[0, 0], [1, 0]]}"#));
    let spec = EnvSpec::new(EnvKind::Empty, Variant::Paper);
    round_trip(&write::to_json(&write::from_task(
        &rewardbias::mdp::builder::build(spec),
    )));
}

/// An npz archive of the given integer arrays (and `meta` as bytes).
fn archive(meta: &str, arrays: &[(&str, Array1<i64>)]) -> Vec<u8> {
    let mut z = NpzWriter::new(Cursor::new(Vec::new()));
    let m: Array1<u8> = meta.bytes().collect();
    z.add_array("meta", &m).unwrap();
    for (name, a) in arrays {
        z.add_array(*name, a).unwrap();
    }
    z.finish().unwrap().into_inner()
}

const META: &str = r#"{"format": "rewardbias-mdp/1"}"#;

/// s0 has two actions (-> s1; success 1/2 or failure 1/2), s1 one (success).
fn good() -> Vec<(&'static str, Array1<i64>)> {
    vec![
        ("n_actions", arr1(&[2, 1])),
        ("n_outcomes", arr1(&[1, 2, 1])),
        ("target", arr1(&[1, -1, -2, -1])),
        ("prob_num", arr1(&[1, 1, 1, 1])),
        ("prob_den", arr1(&[1, 2, 2, 1])),
        ("initial_state", arr1(&[0])),
        ("initial_num", arr1(&[1])),
        ("initial_den", arr1(&[1])),
    ]
}

fn with(name: &str, a: Array1<i64>) -> Vec<(&'static str, Array1<i64>)> {
    let mut v = good();
    for x in &mut v {
        if x.0 == name {
            x.1 = a.clone();
        }
    }
    v
}

fn without(name: &str) -> Vec<(&'static str, Array1<i64>)> {
    good().into_iter().filter(|x| x.0 != name).collect()
}

fn bad(bytes: Vec<u8>, needles: &[&str]) {
    let e = read::from_bytes(&bytes, "bad").unwrap_err();
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    for n in needles {
        assert!(e.contains(n), "{e:?} lacks {n:?}");
    }
}

#[test]
fn bad_npz_files_are_one_line_errors_naming_array_field_state_and_fix() {
    let m = read::from_bytes(&archive(META, &good()), "ok").unwrap();
    assert_eq!(m.n_states(), 2);
    assert!(!m.is_deterministic());
    bad(
        archive(META, &without("target")),
        &["array `target`: missing", "-1 (success)"],
    );
    bad(
        archive(META, &with("prob_num", arr1(&[1, 1, 2, 1]))),
        &[
            "field `next[0][1]`",
            "state 0 action 1",
            "sum to 3/2, not 1",
            "fix them",
        ],
    );
    bad(
        archive(META, &with("target", arr1(&[7, -1, -2, -1]))),
        &[
            "field `next[0][0]`",
            "leads to state 7",
            "use an index below 2",
        ],
    );
    bad(
        archive(META, &with("target", arr1(&[1, -3, -2, -1]))),
        &["state 0 action 1", "target -3", "-2 (failure)"],
    );
    bad(
        archive(META, &with("initial_den", arr1(&[2]))),
        &["field `initial`", "sum to 1/2, not 1"],
    );
    bad(
        archive(META, &with("n_actions", arr1(&[2, 0]))),
        &[
            "array `n_actions[1]`",
            "state 1 has 0 actions",
            "between 1 and 8",
        ],
    );
    bad(
        archive(META, &with("prob_den", arr1(&[1, 0, 2, 1]))),
        &["state 0 action 1", "positive denominator"],
    );
    bad(
        archive(r#"{"format": "rewardbias-mdp/9"}"#, &good()),
        &["field `format`", "set it to \"rewardbias-mdp/1\""],
    );
    bad(
        archive(r#"{"format": "rewardbias-mdp/1", "colour": 1}"#, &good()),
        &["array `meta`", "colour"],
    );
    bad(
        archive(
            META,
            &[good(), vec![("expert_policy", arr1(&[0, 3]))]].concat(),
        ),
        &["field `expert.policy[1]`", "action 3", "state 1"],
    );
    // A float array where integers belong.
    let mut z = NpzWriter::new(Cursor::new(Vec::new()));
    let m: Array1<u8> = META.bytes().collect();
    z.add_array("meta", &m).unwrap();
    for (name, a) in good() {
        if name == "prob_num" {
            z.add_array(name, &arr1(&[1.0f64, 0.5, 0.5, 1.0])).unwrap();
        } else {
            z.add_array(name, &a).unwrap();
        }
    }
    bad(
        z.finish().unwrap().into_inner(),
        &["array `prob_num`", "write it as integers"],
    );
    bad(
        b"PK\x03\x04 not really a zip".to_vec(),
        &["not a readable npz archive"],
    );
}

#[test]
fn the_command_line_reads_and_writes_npz_files() {
    let dir = std::env::temp_dir().join(format!("rb-mdpfile-npz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (j, z) = (dir.join("empty.json"), dir.join("empty.npz"));
    for p in [&j, &z] {
        ok(rb(&[
            "states",
            "--env",
            "empty",
            "--pairs",
            "--format",
            "mdp",
            "-o",
            p.to_str().unwrap(),
        ]));
    }
    assert!(npz::is_npz(&std::fs::read(&z).unwrap()));
    let run = |p: &std::path::Path| {
        stdout(&ok(rb(&[
            "verify",
            "--mdp",
            p.to_str().unwrap(),
            "--format",
            "csv",
        ])))
    };
    assert_eq!(run(&j), run(&z));
    let broken = dir.join("broken.npz");
    std::fs::write(&broken, archive(META, &without("initial_num"))).unwrap();
    fails_in_one_line(
        &rb(&["verify", "--mdp", broken.to_str().unwrap()]),
        2,
        &["broken.npz", "array `initial_num`: missing"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
