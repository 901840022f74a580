//! Which runs a sweep invocation computes, and in which batches: run numbering, shards, batches
//! and the resume state (which batches an interrupted invocation already finished).
//!
//! * **Order and seeds**: run `i` is [`Spec::run`]`(i)`; its row depends on nothing else (not the
//!   thread, batch, lane or shard that computed it).
//! * **Shards**: `--shard K/N` takes the runs `i` with `i % N == K - 1` (interleaved, so every
//!   shard gets a fair share of cheap and expensive corners of the grid).
//! * **Batches**: the shard's runs are cut into batches of `batch` runs, numbered from 0; a batch
//!   is the unit that is written (and so resumed) at once.

use crate::spec::Spec;

/// The largest sweep (all shards together) run without `--max-runs`: ten million runs, a few
/// hours of a many-core machine, whose index of runs to do takes a few hundred MB.
pub const DEFAULT_MAX_RUNS: u64 = 10_000_000;

/// `--shard K/N`: the `K`-th (1-based) of `N` interleaved parts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1..=n.
    pub k: u64,
    /// Number of shards.
    pub n: u64,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { k: 1, n: 1 }
    }
}

/// A `--shard` that is not `K/N` with `1 <= K <= N`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--shard {given}: expected K/N with 1 <= K <= N, e.g. 3/8")]
pub struct BadShard {
    /// The text given.
    pub given: String,
}

impl std::str::FromStr for Shard {
    type Err = BadShard;
    fn from_str(s: &str) -> Result<Shard, BadShard> {
        let bad = || BadShard { given: s.into() };
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (u64, u64) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if n == 0 || k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

impl Shard {
    /// Runs of a sweep of `total` runs in this shard.
    pub fn len(&self, total: u64) -> u64 {
        if total < self.k {
            0
        } else {
            (total - self.k) / self.n + 1
        }
    }
    /// True when the shard has no runs.
    pub fn is_empty(&self, total: u64) -> bool {
        self.len(total) == 0
    }
    /// The global index of the shard's `j`-th run.
    pub fn global(&self, j: u64) -> u64 {
        j * self.n + (self.k - 1)
    }
}

/// The batches of one shard of a sweep, and which of them are still to compute.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Plan {
    /// The shard.
    pub shard: Shard,
    /// Runs in the shard.
    pub count: u64,
    /// Runs per batch (the last may have fewer).
    pub batch: u64,
    /// Whether each batch is already finished (found on disk).
    pub done: Vec<bool>,
}

impl Plan {
    /// The plan of `spec`'s `shard`, with the batches `finished` says exist already.
    pub fn new(spec: &Spec, shard: Shard, finished: impl Fn(u64) -> bool) -> Plan {
        let count = shard.len(spec.total_runs());
        let batch = spec.batch;
        let done = (0..count.div_ceil(batch)).map(finished).collect();
        Plan {
            shard,
            count,
            batch,
            done,
        }
    }

    /// Number of batches.
    pub fn batches(&self) -> u64 {
        self.done.len() as u64
    }

    /// The shard-local runs of batch `b`.
    pub fn runs_of(&self, b: u64) -> std::ops::Range<u64> {
        let lo = b * self.batch;
        lo..(lo + self.batch).min(self.count)
    }

    /// Runs in the batches already finished.
    pub fn resumed(&self) -> u64 {
        (0..self.batches())
            .filter(|&b| self.done[b as usize])
            .map(|b| self.runs_of(b).end - self.runs_of(b).start)
            .sum()
    }

    /// The batches still to compute, in order.
    pub fn todo(&self) -> Vec<u64> {
        (0..self.batches())
            .filter(|&b| !self.done[b as usize])
            .collect()
    }

    /// Every run of the batches still to compute, in order: `(batch, shard-local run)`.
    pub fn positions(&self) -> Vec<(u64, u64)> {
        self.todo()
            .into_iter()
            .flat_map(|b| self.runs_of(b).map(move |j| (b, j)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_interleave_and_batches_cover_the_shard_once() {
        let s: Shard = "2/3".parse().unwrap();
        assert_eq!((s.len(10), s.global(0), s.global(2)), (3, 1, 7));
        for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert_eq!(e, BadShard { given: bad.into() });
            assert_eq!(
                e.to_string(),
                format!("--shard {bad}: expected K/N with 1 <= K <= N, e.g. 3/8")
            );
        }
        let text = "batch = 4\n[parameters]\n\"coupling.gap\" = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]\n";
        let spec = Spec::parse(text, "s.toml", None).unwrap();
        assert_eq!(spec.total_runs(), 10);
        let plan = Plan::new(&spec, Shard::default(), |b| b == 1);
        assert_eq!(
            (plan.batches(), plan.resumed(), plan.todo()),
            (3, 4, vec![0, 2])
        );
        let runs: Vec<u64> = plan.positions().iter().map(|p| p.1).collect();
        assert_eq!(runs, [0, 1, 2, 3, 8, 9]);
    }
}
