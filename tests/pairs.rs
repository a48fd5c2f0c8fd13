//! `mdp::pairs`: the un-merged real states, their dynamics, initial probabilities and writers.

use std::collections::HashMap;
use std::io::Cursor;

use num_rational::BigRational;
use num_traits::{One, Zero};
use rewardbias::envs::{support, Action, EnvKind, EnvSpec, EnvState, Variant};
use rewardbias::mdp::pairs::{End, Pairs};

fn paper(k: EnvKind) -> Pairs {
    Pairs::build(EnvSpec::new(k, Variant::Paper))
}

#[test]
fn every_pair_steps_like_the_real_env() {
    for k in EnvKind::ALL {
        let p = paper(k);
        let spec = p.spec();
        for s in 0..p.n_states() as u32 {
            for a in 0..7 {
                let id = Pairs::pair_id(s, a);
                let mut st = p.states[s as usize].clone();
                let out = st.step(spec, Action::ALL[a]);
                st.step_count = 0;
                match (p.end(id), p.next_state(id)) {
                    (None, Some(t)) => {
                        assert!(!out.terminated, "{k} pair {id}");
                        assert_eq!(st, p.states[t as usize], "{k} pair {id}");
                    }
                    (Some(End::Success), None) => assert!(out.terminated && out.reward > 0.0),
                    (Some(End::Failure), None) => assert!(out.terminated && out.reward == 0.0),
                    other => panic!("{k} pair {id}: inconsistent {other:?}"),
                }
            }
        }
    }
}

#[test]
fn initial_probabilities_are_those_of_reset() {
    for k in EnvKind::ALL {
        let p = paper(k);
        let mut want: HashMap<EnvState, BigRational> = HashMap::new();
        support::for_each_initial_state(p.spec(), |i| {
            *want
                .entry(i.state.clone())
                .or_insert_with(BigRational::zero) += i.probability();
        });
        let mut total = BigRational::zero();
        for (s, q) in p.states.iter().zip(&p.initial_p) {
            let w = want.remove(s).unwrap_or_else(BigRational::zero);
            assert_eq!(*q, w, "{k}");
            total += q;
        }
        assert!(
            want.is_empty(),
            "{k}: an initial state of reset has no pair state"
        );
        assert!(total.is_one(), "{k}");
        // Un-merged: as many real states in GoToDoor as its layouts times their states.
        let states: usize = p
            .layouts
            .iter()
            .map(|l| l.global.iter().filter(|&&g| g != u32::MAX).count())
            .sum();
        assert!(p.n_states() <= states, "{k}");
    }
}

#[test]
fn colour_equivalent_layouts_are_distinct_real_states() {
    let p = paper(EnvKind::GoToDoor);
    let merged: usize = p.mdp.components.iter().map(|c| c.merged_layouts).sum();
    assert_eq!(p.layouts.len(), merged);
    assert!(p.n_states() > p.mdp.n_states());
    // Each layout of a component shows its own colours: its initial grids are its own.
    let lays: Vec<_> = p.layouts.iter().filter(|l| l.component == 0).collect();
    assert!(lays.len() > 1);
    let grids: std::collections::HashSet<_> = lays
        .iter()
        .map(|l| {
            p.states[l.global[l.initial[0].0 as usize] as usize]
                .grid
                .clone()
        })
        .collect();
    assert_eq!(grids.len(), lays.len());
}

#[test]
fn ids_are_deterministic() {
    let a = paper(EnvKind::DoorKey);
    let b = paper(EnvKind::DoorKey);
    assert_eq!(a.states, b.states);
    assert_eq!(a.next, b.next);
}

#[test]
fn jsonl_has_one_line_per_pair_with_the_documented_fields() {
    for k in [EnvKind::Empty, EnvKind::RedBlueDoors] {
        let p = paper(k);
        let mut buf = Vec::new();
        p.write_jsonl(&mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), p.n_pairs());
        for (id, line) in lines.iter().enumerate() {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            assert_eq!(v["id"], id);
            let s = id / 7;
            assert_eq!(v["state"], s);
            assert_eq!(v["action"], id % 7);
            match p.next_state(id) {
                Some(t) => assert_eq!(v["next"], t),
                None => assert!(v["next"].is_null()),
            }
            match p.end(id) {
                Some(e) => assert_eq!(v["end"], e.name()),
                None => assert!(v["end"].is_null()),
            }
            let ip = v["initial_p"].as_str().unwrap();
            let want = &p.initial_p[s];
            assert_eq!(ip.parse::<BigRational>().unwrap(), *want, "{ip}");
            let img = p.image(s as u32);
            let obs = &v["obs"];
            for vx in 0..7 {
                for vy in 0..7 {
                    for c in 0..3 {
                        assert_eq!(obs["image"][vx][vy][c], img[(vx * 7 + vy) * 3 + c]);
                    }
                }
            }
            assert_eq!(obs["direction"], p.states[s].agent_dir);
            assert_eq!(obs["mission"], p.states[s].mission(k));
            let full = rewardbias::envs::obs::full_grid(&p.states[s]);
            let (w, h) = p.spec().grid_size();
            assert_eq!(obs["full_image"].as_array().unwrap().len(), w);
            assert_eq!(
                obs["full_image"][w - 1][h - 1][2],
                full[((w - 1) * h + h - 1) * 3 + 2]
            );
        }
    }
}

#[test]
fn npz_round_trips_and_is_deterministic() {
    use ndarray::{Array1, Array4};
    use ndarray_npy::NpzReader;
    let p = paper(EnvKind::DoorKey);
    let mut a = Cursor::new(Vec::new());
    p.write_npz(&mut a).unwrap();
    let mut b = Cursor::new(Vec::new());
    p.write_npz(&mut b).unwrap();
    assert_eq!(a.get_ref(), b.get_ref(), "same pairs, same bytes");
    a.set_position(0);
    let mut z = NpzReader::new(a).unwrap();
    let next: Array1<i64> = z.by_name("next").unwrap();
    let end: Array1<u8> = z.by_name("end").unwrap();
    let state: Array1<u32> = z.by_name("state").unwrap();
    let image: Array4<u8> = z.by_name("image").unwrap();
    let num: Array1<u64> = z.by_name("initial_p_num").unwrap();
    let den: Array1<u64> = z.by_name("initial_p_den").unwrap();
    let missions: Array1<u8> = z.by_name("missions").unwrap();
    assert_eq!(next.len(), p.n_pairs());
    for id in 0..p.n_pairs() {
        assert_eq!(next[id], p.next_state(id).map_or(-1, i64::from));
        assert_eq!(end[id] == 0, p.end(id).is_none());
        assert_eq!(state[id] as usize, id / 7);
    }
    for s in 0..p.n_states() {
        let img = p.image(s as u32);
        assert_eq!(
            image
                .index_axis(ndarray::Axis(0), s)
                .iter()
                .copied()
                .collect::<Vec<u8>>(),
            img.to_vec()
        );
        let q = BigRational::new(num[s].into(), den[s].into());
        assert_eq!(q, p.initial_p[s]);
    }
    let m = String::from_utf8(missions.to_vec()).unwrap();
    assert_eq!(m, p.states[0].mission(EnvKind::DoorKey));
}
