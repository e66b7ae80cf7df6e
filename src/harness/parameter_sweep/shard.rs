//! `--shard K/N`: a deterministic slice of a sweep for job arrays (e.g. Slurm's
//! `SLURM_ARRAY_TASK_ID`). Shard K of N runs the points `i` with `i mod N = K − 1`, so every
//! shard gets a share of each region of the parameter space (costs vary along the axes).

use crate::error::{Error, Result};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Shard `k` of `n` (1 ≤ k ≤ n).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which shard, 1-based.
    pub k: usize,
    /// Number of shards.
    pub n: usize,
}

impl Shard {
    /// Parse `"K/N"`; errors name `key` (e.g. `--shard`).
    pub fn parse(s: &str, file: &str, key: &str) -> Result<Shard> {
        let bad = || {
            Error::input(
                file,
                key,
                format!("expected K/N with 1 <= K <= N, got {s:?}"),
            )
        };
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n) = (
            k.trim().parse::<usize>().map_err(|_| bad())?,
            n.trim().parse::<usize>().map_err(|_| bad())?,
        );
        if k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }

    /// Check that there are at most as many shards as `total` points (so that no shard is
    /// empty and `N` stays small); errors name `key`.
    pub fn check(self, total: usize, file: &str, key: &str) -> Result<()> {
        if self.n > total {
            return Err(Error::input(
                file,
                key,
                format!(
                    "{self}: {} shards of a sweep of {total} points (need 1 <= K <= N <= {total})",
                    self.n
                ),
            ));
        }
        Ok(())
    }

    /// The number of points of shard `self` among `total`.
    pub fn count(self, total: usize) -> usize {
        total.saturating_sub(self.k - 1).div_ceil(self.n)
    }

    /// The point indices of `shard` among `total` points (all of them for `None`).
    pub fn select(shard: Option<Shard>, total: usize) -> Vec<usize> {
        match shard {
            None => (0..total).collect(),
            Some(s) => (s.k - 1..total).step_by(s.n).collect(),
        }
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

impl Serialize for Shard {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> Deserialize<'de> for Shard {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Shard, D::Error> {
        let s = String::deserialize(d)?;
        Shard::parse(&s, "summary.json", "shard").map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_points() {
        let mut all: Vec<usize> = (1..=3)
            .flat_map(|k| Shard::select(Some(Shard { k, n: 3 }), 10))
            .collect();
        all.sort();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        assert_eq!(Shard::select(Some(Shard { k: 2, n: 3 }), 10), vec![1, 4, 7]);
        for k in 1..=4 {
            let s = Shard { k, n: 4 };
            assert_eq!(s.count(10), Shard::select(Some(s), 10).len());
        }
        let huge = Shard::parse("1/18446744073709551615", "command line", "--shard").unwrap();
        let e = huge
            .check(9, "command line", "--shard")
            .unwrap_err()
            .to_string();
        assert!(e.contains("--shard") && e.contains("N <= 9"), "{e}");
        for bad in ["0/3", "4/3", "1", "a/b", "1/0"] {
            assert!(
                Shard::parse(bad, "command line", "--shard").is_err(),
                "{bad}"
            );
        }
    }
}
