//! `reproduce --shard slurm`: the shard of a Slurm job array task, read from the variables
//! Slurm sets in every array task (sbatch(1), "OUTPUT ENVIRONMENT VARIABLES"):
//!
//! | variable | meaning |
//! |---|---|
//! | `SLURM_ARRAY_TASK_ID` | this task's array index |
//! | `SLURM_ARRAY_TASK_MIN` | the lowest index of the array |
//! | `SLURM_ARRAY_TASK_MAX` | the highest index of the array |
//! | `SLURM_ARRAY_TASK_STEP` | the step of `--array=MIN-MAX:STEP` (1 when absent) |
//! | `SLURM_ARRAY_TASK_COUNT` | the number of tasks in the array |
//!
//! The array must be one range `MIN-MAX[:STEP]` (a `%LIMIT` throttle is fine): task
//! `MIN + (i - 1) * STEP` is shard `i` of `(MAX - MIN) / STEP + 1`. A list such as
//! `--array=1,4,9` has no such reading, and is refused when `SLURM_ARRAY_TASK_COUNT` (set for
//! every array) disagrees with the range; without `SLURM_ARRAY_TASK_MAX` the count is taken
//! from `SLURM_ARRAY_TASK_COUNT`.

use super::scenario::Shard;

/// What `--shard` accepts besides `i/n`.
pub const SHARD_ARG: &str = "slurm";

/// `--shard` as given: `slurm` reads the process environment, anything else is `i/n`.
pub fn parse_shard_arg(arg: &str) -> Result<Shard, String> {
    if arg.eq_ignore_ascii_case(SHARD_ARG) {
        shard_from(|name| std::env::var(name).ok())
    } else {
        arg.parse()
    }
}

/// The shard of the array task whose variables `var` returns.
pub fn shard_from(var: impl Fn(&str) -> Option<String>) -> Result<Shard, String> {
    let read =
        |name: &str| -> Result<Option<u64>, String> {
            match var(name) {
                None => Ok(None),
                Some(v) => v.trim().parse().map(Some).map_err(|_| {
                    format!("--shard slurm: {name}='{v}' is not a non-negative integer")
                }),
            }
        };
    let need = |name: &str| -> Result<u64, String> {
        read(name)?.ok_or_else(|| {
            format!(
                "--shard slurm: {name} is not set; run inside a Slurm job array \
                 (sbatch --array=1-N scripts/slurm/reproduce.sbatch ...) or pass --shard i/n"
            )
        })
    };
    let id = need("SLURM_ARRAY_TASK_ID")?;
    let min = need("SLURM_ARRAY_TASK_MIN")?;
    let step = read("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
    if step == 0 {
        return Err(
            "--shard slurm: SLURM_ARRAY_TASK_STEP is 0; the array's step must be at least 1".into(),
        );
    }
    let count = read("SLURM_ARRAY_TASK_COUNT")?;
    let max = match (read("SLURM_ARRAY_TASK_MAX")?, count) {
        (Some(max), _) => max,
        (None, Some(c)) if c > 0 => (c - 1)
            .checked_mul(step)
            .and_then(|x| x.checked_add(min))
            .ok_or_else(|| {
                format!(
                    "--shard slurm: SLURM_ARRAY_TASK_COUNT={c} with SLURM_ARRAY_TASK_STEP={step} \
                     overflows"
                )
            })?,
        (None, _) => return Err(
            "--shard slurm: neither SLURM_ARRAY_TASK_MAX nor a positive SLURM_ARRAY_TASK_COUNT \
                 is set, so the array's size is unknown"
                .into(),
        ),
    };
    if max < min {
        return Err(format!(
            "--shard slurm: SLURM_ARRAY_TASK_MAX={max} is below SLURM_ARRAY_TASK_MIN={min}"
        ));
    }
    if (max - min) % step != 0 {
        return Err(format!(
            "--shard slurm: SLURM_ARRAY_TASK_MAX={max} is not SLURM_ARRAY_TASK_MIN={min} plus a \
             multiple of SLURM_ARRAY_TASK_STEP={step}; submit the array as one range MIN-MAX[:STEP]"
        ));
    }
    let n = ((max - min) / step).saturating_add(1);
    if let Some(c) = count.filter(|&c| c != n) {
        return Err(format!(
            "--shard slurm: SLURM_ARRAY_TASK_COUNT={c} but the range {min}-{max}:{step} has {n} \
             tasks; submit the array as one range MIN-MAX[:STEP], not a list"
        ));
    }
    if id < min || id > max || (id - min) % step != 0 {
        return Err(format!(
            "--shard slurm: SLURM_ARRAY_TASK_ID={id} is not an index of the range {min}-{max}:{step}"
        ));
    }
    Ok(Shard {
        index: ((id - min) / step + 1) as usize,
        count: n as usize,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shard(vars: &[(&str, &str)]) -> Result<Shard, String> {
        shard_from(|name| {
            vars.iter()
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v.to_string())
        })
    }

    const ID: &str = "SLURM_ARRAY_TASK_ID";
    const MIN: &str = "SLURM_ARRAY_TASK_MIN";
    const MAX: &str = "SLURM_ARRAY_TASK_MAX";
    const STEP: &str = "SLURM_ARRAY_TASK_STEP";
    const COUNT: &str = "SLURM_ARRAY_TASK_COUNT";

    #[test]
    fn ranges_map_to_shards() {
        // --array=1-3
        for (id, i) in [("1", 1), ("2", 2), ("3", 3)] {
            let s = shard(&[(ID, id), (MIN, "1"), (MAX, "3"), (COUNT, "3")]).unwrap();
            assert_eq!(s, Shard { index: i, count: 3 });
        }
        // --array=0-9 (zero-based)
        let s = shard(&[(ID, "0"), (MIN, "0"), (MAX, "9")]).unwrap();
        assert_eq!(
            s,
            Shard {
                index: 1,
                count: 10
            }
        );
        // --array=4-12:4 is 4, 8, 12
        let s = shard(&[
            (ID, "8"),
            (MIN, "4"),
            (MAX, "12"),
            (STEP, "4"),
            (COUNT, "3"),
        ])
        .unwrap();
        assert_eq!(s, Shard { index: 2, count: 3 });
        // Without MAX the count comes from COUNT.
        let s = shard(&[(ID, "7"), (MIN, "5"), (STEP, "2"), (COUNT, "4")]).unwrap();
        assert_eq!(s, Shard { index: 2, count: 4 });
        // A single task.
        let s = shard(&[(ID, "3"), (MIN, "3"), (MAX, "3")]).unwrap();
        assert_eq!(s, Shard::ALL);
        // Every task of a range gets a different shard, and together they cover 1..=n.
        let mut seen: Vec<usize> = (2..=20)
            .step_by(3)
            .map(|id| {
                let id = id.to_string();
                shard(&[(ID, &id), (MIN, "2"), (MAX, "20"), (STEP, "3")])
                    .unwrap()
                    .index
            })
            .collect();
        seen.sort();
        assert_eq!(seen, (1..=7).collect::<Vec<_>>());
    }

    #[test]
    fn missing_or_inconsistent_variables_are_named() {
        let err = |vars: &[(&str, &str)], names: &[&str]| {
            let e = shard(vars).unwrap_err();
            for n in names {
                assert!(e.contains(n), "{e} should name {n}");
            }
            assert!(e.starts_with("--shard slurm: "), "{e}");
        };
        err(&[(MIN, "1"), (MAX, "3")], &[ID]);
        err(&[(ID, "1"), (MAX, "3")], &[MIN]);
        err(&[(ID, "1"), (MIN, "1")], &[MAX, COUNT]);
        err(&[(ID, "x"), (MIN, "1"), (MAX, "3")], &[ID, "'x'"]);
        err(&[(ID, "-1"), (MIN, "1"), (MAX, "3")], &[ID]);
        err(&[(ID, "1"), (MIN, "1"), (MAX, "3"), (STEP, "0")], &[STEP]);
        err(&[(ID, "1"), (MIN, "3"), (MAX, "1")], &[MAX, MIN]);
        err(
            &[(ID, "1"), (MIN, "1"), (MAX, "4"), (STEP, "2")],
            &[MAX, STEP],
        );
        // --array=1,4,9: MIN 1, MAX 9, COUNT 3 is no range.
        err(&[(ID, "4"), (MIN, "1"), (MAX, "9"), (COUNT, "3")], &[COUNT]);
        err(&[(ID, "4"), (MIN, "1"), (MAX, "3")], &[ID]);
        err(&[(ID, "2"), (MIN, "1"), (MAX, "5"), (STEP, "2")], &[ID]);
        let huge = u64::MAX.to_string();
        err(
            &[(ID, "1"), (MIN, "1"), (STEP, &huge), (COUNT, "3")],
            &[COUNT, STEP],
        );
    }

    #[test]
    fn other_values_are_i_of_n() {
        assert_eq!(parse_shard_arg("2/3"), Ok(Shard { index: 2, count: 3 }));
        assert!(parse_shard_arg("slurmy").is_err());
    }
}
