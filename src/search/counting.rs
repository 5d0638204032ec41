//! A stable counting sort of the indices `0..n` by a small integer key, on every worker: the
//! cell list sorts its particles by cell with it (`cells.rs`) and the fused pipeline groups its
//! targets by cell (`eval/pipeline.rs`).
//!
//! A stable sort has one result, the indices in increasing `(key, index)` order, whatever the
//! number of threads: the parallel branch splits the indices into consecutive parts, counts
//! each part's keys, gives part `p` the slots of bucket `c` after those of parts `< p` (a
//! prefix over `(bucket, part)`), and each part then writes its indices, in order, into its own
//! slots — the serial sort's placement exactly. The slots of different parts interleave in
//! memory, so they are written through relaxed atomic stores (a plain store on x86-64 and
//! AArch64): no `unsafe`, and the pool's join orders every store before the result is read.

use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};

/// Indices per part at least: below this a part's histogram costs more than its share saves.
const MIN_PART: usize = 1 << 14;

/// A key: an integer below the bucket count.
pub(crate) trait Key: Copy + Send + Sync {
    fn index(self) -> usize;
}

impl Key for u32 {
    #[inline(always)]
    fn index(self) -> usize {
        self as usize
    }
}

impl Key for usize {
    #[inline(always)]
    fn index(self) -> usize {
        self
    }
}

/// The indices `0..keys.len()` sorted stably by key.
#[derive(Debug, PartialEq, Eq)]
pub(crate) struct Buckets {
    /// Bucket `c` holds `order[start[c]..start[c + 1]]` (`buckets + 1` entries).
    pub start: Vec<u32>,
    /// The indices, bucket by bucket, increasing within each.
    pub order: Vec<u32>,
}

/// How many parts the parallel branch cuts `n` keys into (1: the serial sort): one per worker,
/// each of at least [`MIN_PART`] keys, and not so many that their histograms (`buckets` each)
/// outweigh the keys themselves (a grid far sparser than its particles).
pub(crate) fn parts(n: usize, buckets: usize) -> usize {
    rayon::current_num_threads()
        .min(n / MIN_PART)
        .min(4 * n / buckets.max(1))
        .max(1)
}

/// Sorts `0..keys.len()` stably by key; every key is below `buckets`, and there are at most
/// `u32::MAX` keys (the callers' sets are bounded so).
pub(crate) fn sort(keys: &[impl Key], buckets: usize) -> Buckets {
    let n = keys.len();
    assert!(n <= u32::MAX as usize, "at most 2^32 − 1 keys");
    let parts = parts(n, buckets);
    if parts == 1 {
        return serial(keys, buckets);
    }
    let len = n.div_ceil(parts);
    // Each part's histogram.
    let mut counts: Vec<Vec<u32>> = keys
        .par_chunks(len)
        .map(|part| {
            let mut h = vec![0u32; buckets];
            for k in part {
                h[k.index()] += 1;
            }
            h
        })
        .collect();
    // The prefix over (bucket, part), in blocks of buckets: each block's total, their prefix
    // (a few), then every block turns its counts into the first slot of each (bucket, part).
    let span = buckets.div_ceil(4 * parts).max(1);
    let blocks = buckets.div_ceil(span);
    let mut base: Vec<u32> = (0..blocks)
        .into_par_iter()
        .map(|b| {
            let cells = b * span..((b + 1) * span).min(buckets);
            counts.iter().map(|h| h[cells.clone()].iter().sum::<u32>()).sum()
        })
        .collect();
    let mut run = 0u32;
    for b in &mut base {
        (*b, run) = (run, run + *b);
    }
    let mut columns: Vec<Vec<&mut [u32]>> = (0..blocks).map(|_| Vec::with_capacity(counts.len())).collect();
    for h in &mut counts {
        for (column, cells) in columns.iter_mut().zip(h.chunks_mut(span)) {
            column.push(cells);
        }
    }
    let mut start = vec![0u32; buckets + 1];
    columns
        .into_par_iter()
        .zip(start[..buckets].par_chunks_mut(span))
        .zip(base)
        .for_each(|((mut column, start), mut run)| {
            for (c, s) in start.iter_mut().enumerate() {
                *s = run;
                for h in column.iter_mut() {
                    (h[c], run) = (run, run + h[c]);
                }
            }
        });
    start[buckets] = n as u32;
    // Each part writes its indices into its own slots.
    let order: Vec<AtomicU32> = (0..n).into_par_iter().map(|_| AtomicU32::new(0)).collect();
    keys.par_chunks(len)
        .zip(counts.par_iter_mut())
        .enumerate()
        .for_each(|(p, (part, next))| {
            for (i, k) in part.iter().enumerate() {
                let slot = &mut next[k.index()];
                order[*slot as usize].store((p * len + i) as u32, Ordering::Relaxed);
                *slot += 1;
            }
        });
    Buckets {
        start,
        order: order.into_iter().map(AtomicU32::into_inner).collect(),
    }
}

/// The serial counting sort: histogram, prefix, scatter.
fn serial(keys: &[impl Key], buckets: usize) -> Buckets {
    let mut start = vec![0u32; buckets + 1];
    for k in keys {
        start[k.index() + 1] += 1;
    }
    for c in 0..buckets {
        start[c + 1] += start[c];
    }
    let mut next = start.clone();
    let mut order = vec![0u32; keys.len()];
    for (j, k) in keys.iter().enumerate() {
        let slot = &mut next[k.index()];
        order[*slot as usize] = j as u32;
        *slot += 1;
    }
    Buckets { start, order }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Keys with many repeats (so that stability decides the order) and empty buckets.
    fn keys(n: usize, buckets: usize, seed: u64) -> Vec<u32> {
        let mut x = seed;
        (0..n)
            .map(|_| {
                x = x
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                // Squared, so that low buckets are crowded and high ones sparse or empty.
                let u = (x >> 11) as f64 / (1u64 << 53) as f64;
                ((u * u * buckets as f64) as usize).min(buckets - 1) as u32
            })
            .collect()
    }

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
    }

    /// The stable sort by `(key, index)`, the definition the counting sort must meet.
    fn reference(keys: &[u32], buckets: usize) -> Buckets {
        let mut order: Vec<u32> = (0..keys.len() as u32).collect();
        order.sort_by_key(|&j| (keys[j as usize], j));
        let mut start = vec![0u32; buckets + 1];
        for &k in keys {
            start[k as usize + 1] += 1;
        }
        for c in 0..buckets {
            start[c + 1] += start[c];
        }
        Buckets { start, order }
    }

    #[test]
    fn every_thread_count_gives_the_stable_order() {
        // Sizes around the part boundaries, bucket counts from crowded to sparse (the last is
        // too sparse for parts: the serial branch on every pool).
        for (n, buckets) in [
            (5 * MIN_PART + 17, 1),
            (3 * MIN_PART, 7),
            (4 * MIN_PART - 1, 20_000),
            (200_003, 50_021),
            (2 * MIN_PART + 5, 8 * (2 * MIN_PART + 5) + 1024),
        ] {
            let k = keys(n, buckets, n as u64);
            let want = reference(&k, buckets);
            for threads in [1, 2, 3, 8] {
                let (got, parts) = pool(threads).install(|| (sort(&k, buckets), parts(n, buckets)));
                let expect_parts = if buckets > 4 * n { 1 } else { threads.min(n / MIN_PART) };
                assert_eq!(parts, expect_parts, "n {n}, {buckets} buckets, {threads} threads");
                assert!(
                    got == want,
                    "n {n}, {buckets} buckets, {threads} threads ({parts} parts)"
                );
            }
        }
    }

    #[test]
    fn usize_keys_sort_as_u32_keys() {
        let k = keys(3 * MIN_PART + 1, 999, 7);
        let wide: Vec<usize> = k.iter().map(|&c| c as usize).collect();
        pool(3).install(|| assert_eq!(sort(&wide, 999), sort(&k, 999)));
    }
}
