//! Splitting an experiment's jobs over machines (`--shard K/N`) and checking that merged shards
//! cover every job exactly once.
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Shard `k` of `n` (1-based): the jobs whose global index `i` has `i % n == k - 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    /// Parses `K/N` with 1 ≤ K ≤ N.
    pub fn parse(s: &str) -> Result<Shard, String> {
        let bad = || format!("--shard must be K/N with 1 <= K <= N (e.g. 2/4), got `{s}`");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k: usize = k.trim().parse().map_err(|_| bad())?;
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        if k == 0 || n == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }

    /// Whether job `i` belongs to this shard.
    pub fn has(&self, i: usize) -> bool {
        i % self.n == self.k - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// Checks that the jobs found in several sources (`(source, job index)`) are exactly
/// `0..total`, each once. The error names a duplicate (and both of its sources), or the
/// missing jobs, with `describe` giving a job's meaning.
pub fn check_coverage<'a>(
    total: usize,
    found: impl IntoIterator<Item = (&'a str, usize)>,
    describe: impl Fn(usize) -> String,
) -> Result<(), String> {
    let mut seen: BTreeMap<usize, &str> = BTreeMap::new();
    for (source, i) in found {
        if i >= total {
            return Err(format!(
                "{source}: job {i} is out of range (the configuration has {total} jobs)"
            ));
        }
        if let Some(first) = seen.insert(i, source) {
            return Err(format!(
                "overlapping shards: job {i} ({}) is in both {first} and {source}",
                describe(i)
            ));
        }
    }
    let missing: Vec<usize> = (0..total).filter(|i| !seen.contains_key(i)).collect();
    if let Some(&first) = missing.first() {
        return Err(format!(
            "missing jobs: {} of {total} are in no shard, the first job {first} ({})",
            missing.len(),
            describe(first)
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_select() {
        let s = Shard::parse("2/3").unwrap();
        assert_eq!(s, Shard { k: 2, n: 3 });
        assert_eq!((0..7).filter(|&i| s.has(i)).collect::<Vec<_>>(), vec![1, 4]);
        for bad in ["", "1", "0/2", "3/2", "a/b", "1/0", "-1/2", "1/2/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn coverage() {
        let d = |i: usize| format!("#{i}");
        assert!(check_coverage(3, [("a", 0), ("b", 1), ("a", 2)], d).is_ok());
        let e = check_coverage(3, [("a", 0), ("b", 0), ("a", 2)], d).unwrap_err();
        assert!(e.contains("overlapping") && e.contains("a and b"), "{e}");
        let e = check_coverage(3, [("a", 0)], d).unwrap_err();
        assert!(e.contains("missing jobs: 2 of 3"), "{e}");
        assert!(check_coverage(3, [("a", 5)], d).is_err());
    }
}
