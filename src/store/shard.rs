//! Deterministic shards of a sweep, for batch schedulers (Slurm job arrays,
//! Kubernetes indexed Jobs).
//!
//! Shard K of N (K = 0 … N−1) holds the contiguous ids
//! [⌊K·M/N⌋, ⌊(K+1)·M/N⌋) of a sweep of M instances: the shards partition
//! the ids, in order, with sizes differing by at most one.

use std::fmt;
use std::ops::Range;

use crate::error::{Arg, ConfigError, Text};

/// Shard `index` of `count` (0-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// The shard's 0-based index K, below `count`.
    pub index: usize,
    /// The number of shards N the sweep is split into.
    pub count: usize,
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

fn bad(source: impl Into<Text>, key: &str, value: &str, message: impl Into<Text>) -> ConfigError {
    ConfigError::key(source, key, value, message)
}

impl Shard {
    /// Shard `index` of `count`, or an error naming `source` and `key` unless 0 ≤ index < count.
    pub fn new(
        index: usize,
        count: usize,
        source: impl Into<Text>,
        key: &str,
    ) -> Result<Shard, ConfigError> {
        if count == 0 || index >= count {
            return Err(bad(
                source,
                key,
                &format!("{index}/{count}"),
                "a shard K/N needs N >= 1 and 0 <= K < N",
            ));
        }
        Ok(Shard { index, count })
    }

    /// Parses `K/N` (from `--shard`).
    pub fn parse(s: &str) -> Result<Shard, ConfigError> {
        let err = || {
            bad(
                Arg::Shard,
                "shard",
                s,
                "expected K/N with 0 <= K < N, e.g. 0/4",
            )
        };
        let (k, n) = s.split_once('/').ok_or_else(err)?;
        let k: usize = k.trim().parse().map_err(|_| err())?;
        let n: usize = n.trim().parse().map_err(|_| err())?;
        Shard::new(k, n, Arg::Shard, "shard")
    }

    /// The ids of this shard in a sweep of `total` instances.
    pub fn range(&self, total: usize) -> Range<usize> {
        let at = |k: usize| ((k as u128 * total as u128) / self.count as u128) as usize;
        at(self.index)..at(self.index + 1)
    }

    /// The shard's directory name, `shard-K-of-N`.
    pub fn dir_name(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }
}

/// The environment variable giving the shard count to a Kubernetes indexed
/// Job when `--shards` is not given.
pub(crate) const K8S_COUNT_VAR: &str = "HEXSWEEP_SHARDS";

/// Where a shard came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShardSource {
    /// `--shard K/N` on the command line.
    Flag,
    /// A Slurm job array (`SLURM_ARRAY_TASK_ID`).
    Slurm,
    /// A Kubernetes indexed Job (`JOB_COMPLETION_INDEX`).
    Kubernetes,
}

impl ShardSource {
    /// Where the shard came from, in words (the argument for `Flag`).
    pub fn text(self) -> Text {
        match self {
            ShardSource::Flag => Arg::Shard.into(),
            ShardSource::Slurm => "Slurm job array (SLURM_ARRAY_TASK_ID)".into(),
            ShardSource::Kubernetes => "Kubernetes indexed Job (JOB_COMPLETION_INDEX)".into(),
        }
    }
}

/// The shard to run: `--shard K/N` if given; else a Slurm job array
/// (`SLURM_ARRAY_TASK_ID` with `SLURM_ARRAY_TASK_COUNT`, or with
/// `SLURM_ARRAY_TASK_MIN`/`MAX`: K = ID − MIN, N = MAX − MIN + 1); else a
/// Kubernetes indexed Job (`JOB_COMPLETION_INDEX`, with N from `--shards` or
/// `HEXSWEEP_SHARDS`); else none. `env` reads the environment.
pub fn detect(
    flag: Option<&str>,
    shards: Option<usize>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<Option<(Shard, ShardSource)>, ConfigError> {
    if let Some(s) = flag {
        return Ok(Some((Shard::parse(s)?, ShardSource::Flag)));
    }
    let num = |var: &str| -> Result<Option<usize>, ConfigError> {
        match env(var) {
            None => Ok(None),
            Some(v) => v
                .trim()
                .parse::<usize>()
                .map(Some)
                .map_err(|_| bad("environment", var, &v, "expected a non-negative integer")),
        }
    };
    if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
        let min = num("SLURM_ARRAY_TASK_MIN")?;
        let max = num("SLURM_ARRAY_TASK_MAX")?;
        let (k, n) = match (num("SLURM_ARRAY_TASK_COUNT")?, min, max) {
            (_, Some(lo), Some(hi)) if hi >= lo && id >= lo => (id - lo, hi - lo + 1),
            (Some(count), lo, _) => (id - lo.unwrap_or(0).min(id), count),
            _ => {
                return Err(bad(
                    "environment",
                    "SLURM_ARRAY_TASK_ID",
                    &id.to_string(),
                    "needs SLURM_ARRAY_TASK_COUNT or SLURM_ARRAY_TASK_MIN/MAX",
                ))
            }
        };
        return Ok(Some((
            Shard::new(k, n, "environment", "SLURM_ARRAY_TASK_ID")?,
            ShardSource::Slurm,
        )));
    }
    if let Some(k) = num("JOB_COMPLETION_INDEX")? {
        let n = match shards {
            Some(n) => n,
            None => num(K8S_COUNT_VAR)?.ok_or_else(|| {
                bad(
                    "environment",
                    "JOB_COMPLETION_INDEX",
                    &k.to_string(),
                    crate::error::text!(
                        "needs the shard count: ",
                        (Arg::Shards, "N"),
                        " or HEXSWEEP_SHARDS"
                    ),
                )
            })?,
        };
        return Ok(Some((
            Shard::new(k, n, "environment", "JOB_COMPLETION_INDEX")?,
            ShardSource::Kubernetes,
        )));
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| m.get(k).cloned()
    }

    #[test]
    fn shards_partition_the_ids_in_order() {
        for total in [0, 1, 2, 7, 100, 16385] {
            for count in 1..9 {
                let mut next = 0;
                for index in 0..count {
                    let r = Shard { index, count }.range(total);
                    assert_eq!(r.start, next);
                    assert!(r.len() <= total / count + 1);
                    next = r.end;
                }
                assert_eq!(next, total);
            }
        }
    }

    #[test]
    fn flag_parses_and_rejects() {
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
        for bad in ["3/3", "1", "a/2", "0/0", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn slurm_and_kubernetes_are_detected() {
        let e = env(&[
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]);
        assert_eq!(
            detect(None, None, &e).unwrap(),
            Some((Shard { index: 1, count: 3 }, ShardSource::Slurm))
        );
        let e = env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "4"),
            ("SLURM_ARRAY_TASK_MAX", "6"),
        ]);
        assert_eq!(
            detect(None, None, &e).unwrap(),
            Some((Shard { index: 1, count: 3 }, ShardSource::Slurm))
        );
        let e = env(&[("JOB_COMPLETION_INDEX", "2")]);
        assert!(detect(None, None, &e).is_err());
        assert_eq!(
            detect(None, Some(3), &e).unwrap(),
            Some((Shard { index: 2, count: 3 }, ShardSource::Kubernetes))
        );
        let e = env(&[("JOB_COMPLETION_INDEX", "0"), ("HEXSWEEP_SHARDS", "4")]);
        assert_eq!(
            detect(None, None, &e).unwrap().unwrap().0,
            Shard { index: 0, count: 4 }
        );
        // the flag wins over the environment
        let e = env(&[
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]);
        assert_eq!(
            detect(Some("0/2"), None, &e).unwrap().unwrap().1,
            ShardSource::Flag
        );
        assert_eq!(detect(None, None, &env(&[])).unwrap(), None);
        assert!(detect(None, None, &env(&[("SLURM_ARRAY_TASK_ID", "x")])).is_err());
    }
}
