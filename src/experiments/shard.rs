//! Splitting an experiment's jobs over machines (`--shard K/N`) and checking that merged shards
//! cover every job exactly once.
use super::ExperimentError;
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
    pub fn parse(s: &str) -> Result<Shard, ExperimentError> {
        let bad = || {
            ExperimentError::Options(format!(
                "--shard must be K/N with 1 <= K <= N (e.g. 2/4), got `{s}`"
            ))
        };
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

/// Runs `f` on every job on a pool of `threads` workers; results in job order.
pub fn parallel<J: Sync, R: Send>(
    jobs: &[J],
    threads: usize,
    f: impl Fn(&J) -> R + Sync,
) -> Result<Vec<R>, ExperimentError> {
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| ExperimentError::Job(format!("thread pool: {e}")))?;
    Ok(pool.install(|| jobs.par_iter().map(&f).collect()))
}

/// Runs `jobs` on a pool of `threads` workers (results in job order), printing one progress
/// line per finished job (`line` describes a result). The first failed job is the error,
/// prefixed by `name(job)`.
pub fn run_jobs<J, T, E>(
    jobs: &[J],
    threads: usize,
    run: impl Fn(&J) -> Result<T, E> + Sync,
    line: impl Fn(&T) -> String + Sync,
    name: impl Fn(&J) -> String + Sync,
) -> Result<Vec<T>, ExperimentError>
where
    J: Sync,
    T: Send,
    E: std::fmt::Display + Send,
{
    let done = std::sync::atomic::AtomicUsize::new(0);
    let n = jobs.len();
    let results = parallel(jobs, threads, |job| {
        let r = run(job);
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        match &r {
            Ok(t) => eprintln!("[{k}/{n}] {}", line(t)),
            Err(e) => eprintln!("[{k}/{n}] {}: error: {e}", name(job)),
        }
        r
    })?;
    jobs.iter()
        .zip(results)
        .map(|(job, r)| r.map_err(|e| ExperimentError::Job(format!("{}: {e}", name(job)))))
        .collect()
}

/// The reason suffix of a progress line.
pub fn reason_suffix(reason: &Option<String>) -> String {
    reason
        .as_ref()
        .map(|r| format!(" — {r}"))
        .unwrap_or_default()
}

/// Joins the records of several shards (`(source, records)`): every job of `0..total` exactly
/// once (see [`check_coverage`]), returned in job order.
pub fn join_shards<T>(
    total: usize,
    parts: Vec<(String, Vec<T>)>,
    job: impl Fn(&T) -> usize,
    describe: impl Fn(usize) -> String,
) -> Result<Vec<T>, ExperimentError> {
    let job = &job;
    check_coverage(
        total,
        parts
            .iter()
            .flat_map(|(name, ts)| ts.iter().map(move |t| (name.as_str(), job(t)))),
        describe,
    )?;
    let mut all: Vec<T> = parts.into_iter().flat_map(|(_, ts)| ts).collect();
    all.sort_by_key(|t| job(t));
    Ok(all)
}

/// Checks that the jobs found in several sources (`(source, job index)`) are exactly
/// `0..total`, each once. The error names a duplicate (and both of its sources), or the
/// missing jobs, with `describe` giving a job's meaning.
pub fn check_coverage<'a>(
    total: usize,
    found: impl IntoIterator<Item = (&'a str, usize)>,
    describe: impl Fn(usize) -> String,
) -> Result<(), ExperimentError> {
    let mut seen: BTreeMap<usize, &str> = BTreeMap::new();
    for (source, i) in found {
        if i >= total {
            return Err(ExperimentError::Merge(format!(
                "{source}: job {i} is out of range (the configuration has {total} jobs)"
            )));
        }
        if let Some(first) = seen.insert(i, source) {
            return Err(ExperimentError::Merge(format!(
                "overlapping shards: job {i} ({}) is in both {first} and {source}",
                describe(i)
            )));
        }
    }
    let missing: Vec<usize> = (0..total).filter(|i| !seen.contains_key(i)).collect();
    if let Some(&first) = missing.first() {
        return Err(ExperimentError::Merge(format!(
            "missing jobs: {} of {total} are in no shard, the first job {first} ({})",
            missing.len(),
            describe(first)
        )));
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
        let e = check_coverage(3, [("a", 0), ("b", 0), ("a", 2)], d)
            .unwrap_err()
            .to_string();
        assert!(e.contains("overlapping") && e.contains("a and b"), "{e}");
        let e = check_coverage(3, [("a", 0)], d).unwrap_err().to_string();
        assert!(e.contains("missing jobs: 2 of 3"), "{e}");
        assert!(check_coverage(3, [("a", 5)], d).is_err());
    }
}
