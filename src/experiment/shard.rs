//! Shards: a fixed partition of an experiment's (agent, run) pairs, so that
//! N machines (a Slurm array) each train one part.
//!
//! The pairs are listed agent by agent (the manifest's order), runs 0, 1, …
//! within each; pair `i` of that list belongs to shard `i mod N + 1`. The
//! partition depends on the agents and runs only, never on threads or on
//! which worker finishes first, and each run keeps its seed
//! ([`super::run_seed`]), so shards merged ([`super::merge`]) give the files a
//! single machine would. Round-robin spreads every agent over the shards,
//! which keeps shards of an experiment with slow and fast agents even.

use std::fmt;

/// Shard `index` of `count` (1-based, as cargo-nextest's `--partition`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 1 to `count`.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Most shards an experiment is split into.
pub const MAX_SHARDS: usize = 1_000_000;

/// Why `--shard` names no shard.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ShardError {
    /// Neither `K/N` nor `slurm`.
    #[error("--shard: expected K/N with 1 ≤ K ≤ N ≤ {MAX_SHARDS}, or `slurm`, found {0:?}")]
    Syntax(String),
    /// A Slurm variable that is not a whole number.
    #[error("--shard slurm: {name} must be a whole number, found {found:?}")]
    NotANumber {
        /// The variable.
        name: &'static str,
        /// Its value.
        found: String,
    },
    /// Not a task of a Slurm array job.
    #[error("--shard slurm: SLURM_ARRAY_TASK_ID is not set; run it as a task of a Slurm array job (sbatch --array=0-N), or give --shard K/N")]
    NoTask,
    /// An array whose task ids do not number the shards (a step, or gaps).
    #[error("--shard slurm: the array has {count} tasks over ids {min}-{max}; use a contiguous array (--array={min}-{max}) so that task ids number the shards")]
    NotContiguous {
        /// `SLURM_ARRAY_TASK_COUNT`.
        count: usize,
        /// `SLURM_ARRAY_TASK_MIN`.
        min: usize,
        /// `SLURM_ARRAY_TASK_MAX`.
        max: usize,
    },
    /// Neither the array's count nor its bounds are set.
    #[error("--shard slurm: needs SLURM_ARRAY_TASK_COUNT or SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_MAX")]
    NoSize,
    /// A task id outside the array.
    #[error("--shard slurm: SLURM_ARRAY_TASK_ID {id} is outside the array's {count} tasks from {min}")]
    Outside {
        /// `SLURM_ARRAY_TASK_ID`.
        id: usize,
        /// Tasks in the array.
        count: usize,
        /// The array's first id.
        min: usize,
    },
}

impl Shard {
    /// Reads `K/N` (1 ≤ K ≤ N), or `slurm`: the array task of this Slurm job
    /// (see [`Shard::from_slurm`]).
    pub fn parse(text: &str) -> Result<Shard, ShardError> {
        if text == "slurm" {
            return Shard::from_slurm(&|name| std::env::var(name).ok());
        }
        let bad = || ShardError::Syntax(text.to_string());
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) =
            (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if index == 0 || index > count || count > MAX_SHARDS {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The shard of a Slurm array task: `SLURM_ARRAY_TASK_ID` within
    /// `SLURM_ARRAY_TASK_MIN`..=`SLURM_ARRAY_TASK_MAX` (shard ID − MIN + 1 of
    /// MAX − MIN + 1). `SLURM_ARRAY_TASK_COUNT`, where set, must agree: an
    /// array with a step (`--array=0-9:2`) or a list with gaps is refused,
    /// since its task ids do not number the shards.
    pub fn from_slurm(var: &dyn Fn(&str) -> Option<String>) -> Result<Shard, ShardError> {
        let read = |name: &'static str| -> Result<Option<usize>, ShardError> {
            match var(name) {
                None => Ok(None),
                Some(v) => v.trim().parse().map(Some).map_err(|_| ShardError::NotANumber { name, found: v }),
            }
        };
        let id = read("SLURM_ARRAY_TASK_ID")?.ok_or(ShardError::NoTask)?;
        let count = read("SLURM_ARRAY_TASK_COUNT")?;
        let (min, max) = (read("SLURM_ARRAY_TASK_MIN")?, read("SLURM_ARRAY_TASK_MAX")?);
        let (min, count) = match (min, max, count) {
            (Some(min), Some(max), count) if min <= max => {
                let span = max - min + 1;
                if let Some(count) = count.filter(|&c| c != span) {
                    return Err(ShardError::NotContiguous { count, min, max });
                }
                (min, span)
            }
            (None, None, Some(count)) => (0, count),
            _ => return Err(ShardError::NoSize),
        };
        if id < min || id - min >= count || count > MAX_SHARDS {
            return Err(ShardError::Outside { id, count, min });
        }
        Ok(Shard { index: id - min + 1, count })
    }

    /// Whether pair `i` of the experiment's (agent, run) list is this shard's.
    pub fn owns(&self, i: usize) -> bool {
        i % self.count == self.index - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition() {
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
        for bad in ["0/2", "3/2", "1", "a/b", "1/0", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let shards: Vec<Shard> = (1..=3).map(|k| Shard { index: k, count: 3 }).collect();
        for i in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.owns(i)).count(), 1, "pair {i} in exactly one shard");
        }
    }

    #[test]
    fn slurm_arrays_number_the_shards() {
        let env = |vars: &'static [(&'static str, &'static str)]| {
            move |name: &str| vars.iter().find(|(k, _)| *k == name).map(|(_, v)| v.to_string())
        };
        let s = Shard::from_slurm(&env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "4"),
            ("SLURM_ARRAY_TASK_MAX", "7"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]))
        .unwrap();
        assert_eq!(s, Shard { index: 2, count: 4 });
        let s = Shard::from_slurm(&env(&[("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_COUNT", "2")])).unwrap();
        assert_eq!(s, Shard { index: 1, count: 2 });
        let e = Shard::from_slurm(&env(&[])).unwrap_err();
        assert_eq!(e, ShardError::NoTask);
        assert!(e.to_string().contains("SLURM_ARRAY_TASK_ID is not set"), "{e}");
        let e = Shard::from_slurm(&env(&[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "8"),
            ("SLURM_ARRAY_TASK_COUNT", "5"),
        ]))
        .unwrap_err();
        assert_eq!(e, ShardError::NotContiguous { count: 5, min: 0, max: 8 });
        assert_eq!(e.to_string(), "--shard slurm: the array has 5 tasks over ids 0-8; use a contiguous array (--array=0-8) so that task ids number the shards");
    }
}
