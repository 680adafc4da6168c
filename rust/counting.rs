//! Sparse transition counting in O(n): the id of each transition between
//! consecutive symbols, the unique transitions, counts of node -> next node
//! as CSR, and run-length encoding; the ids of transitions in a given pair
//! table are in `counting/pair_index.rs` ([`PairIndex`],
//! [`lookup_transitions`]). Symbols are non-negative integers below 2^32 of
//! any integer type.
//!
//! The bindings run these with the interpreter released, so another thread
//! may change an input while it is read. Every routine therefore reads each
//! input element exactly once (a snapshot, or a single pass) and derives
//! every table index from the values it read: a changed input gives the
//! result for some mix of old and new values, never a panic.

use crate::alloc::{self, try_push};
use crate::{core_err, Result};

mod pair_index;
pub use pair_index::{lookup_transitions, PairIndex};

/// Alphabets whose pair table has at most this many entries use a dense
/// table (O(n)); larger ones sort the pair codes (O(n log n)).
const DENSE_PAIRS: u64 = 1 << 22;

/// A symbol type: any integer, checked to be in `0..2^32`.
pub trait Symbol: Copy {
    fn index(self) -> Option<u64>;
    /// The value, for messages.
    fn value(self) -> i128;
}

macro_rules! symbol_impl {
    ($($t:ty),*) => {$(
        impl Symbol for $t {
            #[inline(always)]
            fn index(self) -> Option<u64> {
                u32::try_from(self).ok().map(u64::from)
            }
            #[inline(always)]
            fn value(self) -> i128 {
                i128::from(self)
            }
        }
    )*};
}
symbol_impl!(u8, u16, u32, u64, i8, i16, i32, i64);

/// The transitions of a sequence.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Transitions {
    /// `nodes[t]` is the id of `seq[t] -> seq[t+1]`, or -1 across a boundary.
    pub nodes: Vec<i64>,
    /// The unique pairs `(a, b)`, sorted lexicographically, flattened.
    pub pairs: Vec<i64>,
}

/// A CSR matrix of counts.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Csr {
    pub indptr: Vec<i64>,
    pub indices: Vec<i64>,
    pub data: Vec<i64>,
}

/// The symbol `x` (element `t`), checked.
#[inline(always)]
pub(crate) fn symbol<T: Symbol>(x: T, t: usize) -> Result<u64> {
    x.index().ok_or_else(|| {
        core_err!(
            Sequence,
            "symbols must be integers in [0, 2**32 - 1]; element {t} ({}) is out of range",
            x.value()
        )
    })
}

fn check_starts(starts: Option<&[bool]>, n: usize) -> Result<()> {
    match starts {
        Some(s) if s.len() != n => Err(core_err!(
            Sequence,
            "starts has {} elements, the sequence has {n}",
            s.len()
        )),
        _ => Ok(()),
    }
}

/// In the snapshot of [`transitions`]: the pair starting at this step is
/// broken by an episode start.
const BROKEN: i64 = 1 << 40;
/// In the snapshot: the symbol's bits.
const SYMBOL: i64 = (1 << 32) - 1;

/// The transition `seq[t] -> seq[t+1]` for each `t`; `starts[t+1]` (an
/// episode starting there) breaks the pair.
pub fn transitions<T: Symbol>(seq: &[T], starts: Option<&[bool]>) -> Result<Transitions> {
    check_starts(starts, seq.len())?;
    let n_pairs = seq.len().saturating_sub(1);
    // Pass 1 reads each symbol once into `nodes` (the output buffer): the
    // symbol of step t, with BROKEN where starts[t+1] breaks pair t. The
    // last symbol has no pair of its own and is kept aside.
    let mut nodes: Vec<i64> = alloc::vec_with_capacity(n_pairs, "the transition ids")?;
    let (mut k, mut last) = (0u64, 0u64);
    for (t, &x) in seq.iter().enumerate() {
        let v = symbol(x, t)?;
        k = k.max(v + 1);
        if t < n_pairs {
            nodes.push(v as i64);
        } else {
            last = v;
        }
    }
    if let Some(s) = starts {
        for (node, &new_episode) in nodes.iter_mut().zip(s.iter().skip(1)) {
            if new_episode {
                *node |= BROKEN;
            }
        }
    }
    // From here on only the snapshot is read. Pair t's code is
    // sym(t) * k + sym(t + 1) < k * k <= 2^64; `nodes[t]` is overwritten with
    // its id only after pair t - 1 read it.
    let next = |nodes: &[i64], t: usize| match nodes.get(t + 1) {
        Some(&e) => (e & SYMBOL) as u64,
        None => last,
    };
    let code = |nodes: &[i64], t: usize| ((nodes[t] & SYMBOL) as u64) * k + next(nodes, t);
    let broken = |e: i64| e & BROKEN != 0;
    let unique: Vec<u64> = if k.saturating_mul(k) <= DENSE_PAIRS {
        let mut table = alloc::vec_filled((k * k) as usize, u32::MAX, "the pair table")?;
        for t in 0..n_pairs {
            if !broken(nodes[t]) {
                table[code(&nodes, t) as usize] = 0;
            }
        }
        let n_unique = table.iter().filter(|&&s| s == 0).count();
        let mut unique = alloc::vec_with_capacity(n_unique, "the unique pairs")?;
        for (c, slot) in table.iter_mut().enumerate().filter(|(_, s)| **s == 0) {
            *slot = unique.len() as u32;
            unique.push(c as u64);
        }
        for t in 0..n_pairs {
            nodes[t] = if broken(nodes[t]) {
                -1
            } else {
                i64::from(table[code(&nodes, t) as usize])
            };
        }
        unique
    } else {
        let n_live = nodes.iter().filter(|&&e| !broken(e)).count();
        let mut unique = alloc::vec_with_capacity(n_live, "the transition codes")?;
        for t in 0..n_pairs {
            if !broken(nodes[t]) {
                unique.push(code(&nodes, t));
            }
        }
        unique.sort_unstable();
        unique.dedup();
        for t in 0..n_pairs {
            nodes[t] = if broken(nodes[t]) {
                -1
            } else {
                let c = code(&nodes, t);
                unique.binary_search(&c).map_or(-1, |i| i as i64)
            };
        }
        unique
    };
    let mut pairs = alloc::vec_with_capacity(2 * unique.len(), "the pair table")?;
    pairs.extend(
        unique
            .iter()
            .flat_map(|&c| [(c / k) as i64, (c % k) as i64]),
    );
    Ok(Transitions { nodes, pairs })
}

/// Call `pair(code)` with `a * n_nodes + b` for each `nodes[t] = a`,
/// `nodes[t+1] = b`, both >= 0, checking every id as it is read (once).
fn node_pairs(
    nodes: &[i64],
    n_nodes: usize,
    mut pair: impl FnMut(u64) -> Result<()>,
) -> Result<()> {
    let m = n_nodes as u64;
    let mut prev = -1i64;
    for (t, &v) in nodes.iter().enumerate() {
        if v < -1 || v >= n_nodes as i64 {
            return Err(core_err!(
                Sequence,
                "node ids must be in [-1, {}] (n_nodes = {n_nodes}); element {t} is {v}",
                n_nodes as i64 - 1
            ));
        }
        if prev >= 0 && v >= 0 {
            pair(prev as u64 * m + v as u64)?;
        }
        prev = v;
    }
    Ok(())
}

/// Counts of `nodes[t] -> nodes[t+1]` where both are >= 0 (-1 marks a gap),
/// as an `n_nodes` x `n_nodes` CSR matrix with sorted indices.
pub fn transition_counts(nodes: &[i64], n_nodes: usize) -> Result<Csr> {
    if n_nodes > u32::MAX as usize {
        return Err(core_err!(
            InvalidParameter,
            "n_nodes must be at most 2**32 - 1, got {n_nodes}"
        ));
    }
    let m = n_nodes as u64;
    // `(code, count)` of each nonzero entry, in row-major order.
    let mut tally = Tally::new(m.saturating_mul(m), nodes.len(), "the transition codes")?;
    node_pairs(nodes, n_nodes, |c| tally.add(c))?;
    let entries = tally.entries("the count matrix entries")?;
    let mut csr = Csr {
        indptr: alloc::vec_filled(n_nodes + 1, 0i64, "the count matrix's indptr")?,
        indices: alloc::vec_with_capacity(entries.len(), "the count matrix's indices")?,
        data: alloc::vec_with_capacity(entries.len(), "the count matrix's data")?,
    };
    for &(code, count) in &entries {
        csr.indptr[(code / m) as usize + 1] += 1;
        csr.indices.push((code % m) as i64);
        csr.data.push(count);
    }
    for i in 0..n_nodes {
        csr.indptr[i + 1] += csr.indptr[i];
    }
    Ok(csr)
}

/// `weight(t)` summed per node id over the positions `t` with a node
/// (`nodes[t] >= 0`; -1 marks a gap), in position order (as `np.bincount`
/// sums), every id checked to be in `[-1, n_nodes)`.
fn per_node<W: Copy + Default + std::ops::AddAssign>(
    nodes: &[i64],
    n_nodes: usize,
    weight: impl Fn(usize) -> W,
    what: &str,
) -> Result<Vec<W>> {
    let mut out = alloc::vec_filled(n_nodes, W::default(), what)?;
    for (t, &v) in nodes.iter().enumerate() {
        if v >= 0 && (v as u64) < n_nodes as u64 {
            out[v as usize] += weight(t);
        } else if v != -1 {
            let (lo, hi) = nodes
                .iter()
                .fold((i64::MAX, i64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
            return Err(core_err!(
                Sequence,
                "node ids must be in [-1, {}] (n_nodes = {n_nodes}), got {lo} to {hi}",
                n_nodes as i64 - 1
            ));
        }
    }
    Ok(out)
}

/// How often each node id in `0..n_nodes` occurs in `nodes` (-1: none).
pub fn node_occurrences(nodes: &[i64], n_nodes: usize) -> Result<Vec<i64>> {
    per_node(nodes, n_nodes, |_| 1i64, "the node occurrences")
}

/// The sum of `weights[t]` over the positions `t` of each node id in
/// `0..n_nodes` (-1: none), in position order; `weights` as long as `nodes`.
pub fn node_weights(nodes: &[i64], weights: &[f64], n_nodes: usize) -> Result<Vec<f64>> {
    if weights.len() != nodes.len() {
        return Err(core_err!(
            Sequence,
            "weights must have one element per node ({}), got {}",
            nodes.len(),
            weights.len()
        ));
    }
    per_node(nodes, n_nodes, |t| weights[t], "the node weights")
}

/// Counts of codes below `top`: a dense table when `top` is at most
/// [`DENSE_PAIRS`] (O(n)), else the codes themselves, sorted at the end
/// (O(n log n)).
enum Tally {
    Dense(Vec<u32>),
    Sorted(Vec<u64>),
}

impl Tally {
    /// For at most `n` codes below `top`; `what` names the codes in a
    /// capacity error.
    fn new(top: u64, n: usize, what: &str) -> Result<Self> {
        if top <= DENSE_PAIRS && n < u32::MAX as usize {
            Ok(Tally::Dense(alloc::vec_filled(
                top as usize,
                0u32,
                "the count table",
            )?))
        } else {
            Ok(Tally::Sorted(alloc::vec_with_capacity(n, what)?))
        }
    }

    /// Count `code` (below `top`, checked by the caller).
    #[inline(always)]
    fn add(&mut self, code: u64) -> Result<()> {
        match self {
            Tally::Dense(table) => {
                table[code as usize] += 1;
                Ok(())
            }
            Tally::Sorted(codes) => try_push(codes, code, "the counted codes"),
        }
    }

    /// `(code, count)` of each code counted, by increasing code.
    fn entries(self, what: &str) -> Result<Vec<(u64, i64)>> {
        match self {
            Tally::Dense(table) => {
                let nnz = table.iter().filter(|&&n| n > 0).count();
                let mut entries = alloc::vec_with_capacity(nnz, what)?;
                entries.extend(
                    table
                        .iter()
                        .enumerate()
                        .filter(|(_, &n)| n > 0)
                        .map(|(c, &n)| (c as u64, i64::from(n))),
                );
                Ok(entries)
            }
            Tally::Sorted(mut codes) => {
                codes.sort_unstable();
                let nnz = codes.chunk_by(|a, b| a == b).count();
                let mut entries = alloc::vec_with_capacity(nnz, what)?;
                entries.extend(
                    codes
                        .chunk_by(|a, b| a == b)
                        .map(|run| (run[0], run.len() as i64)),
                );
                Ok(entries)
            }
        }
    }
}

/// Counts of `pair * n_units + unit` over the steps `t` with a pair
/// (`pairs[t] >= 0`) and a unit (`units[t] >= 0`); -1 marks neither. The
/// distinct codes, increasing, and how often each occurs (the conditioned
/// counts of the next-observation model).
pub fn pair_unit_counts<T: Symbol>(
    pairs: &[i64],
    units: &[T],
    n_pairs: usize,
    n_units: usize,
) -> Result<(Vec<i64>, Vec<i64>)> {
    if pairs.len() != units.len() {
        return Err(core_err!(
            Sequence,
            "pairs and units must have the same length, got {} and {}",
            pairs.len(),
            units.len()
        ));
    }
    let (np, nu) = (n_pairs as u64, n_units as u64);
    let top = np
        .checked_mul(nu)
        .filter(|&t| t < i64::MAX as u64)
        .ok_or_else(|| {
            core_err!(
                InvalidParameter,
                "n_pairs * n_units must be below 2**63, got {n_pairs} * {n_units}"
            )
        })?;
    let mut tally = Tally::new(top, pairs.len(), "the pair-unit codes")?;
    for (t, (&a, &u)) in pairs.iter().zip(units).enumerate() {
        let u = u.value();
        if a < -1 || a >= n_pairs as i64 || u < -1 || u >= i128::from(nu) {
            return Err(core_err!(
                Sequence,
                "step {t} has pair {a} and unit {u}: pairs must be in [-1, {n_pairs}) and units \
                 in [-1, {n_units})"
            ));
        }
        if a >= 0 && u >= 0 {
            tally.add(a as u64 * nu + u as u64)?;
        }
    }
    let entries = tally.entries("the pair-unit counts")?;
    Ok(entries.into_iter().map(|(c, n)| (c as i64, n)).unzip())
}

/// Maximal runs of equal symbols: each run's value and first index. A run
/// also ends where `starts` marks a new episode.
pub fn run_length<T: Symbol>(seq: &[T], starts: Option<&[bool]>) -> Result<(Vec<i64>, Vec<i64>)> {
    check_starts(starts, seq.len())?;
    let (mut values, mut first) = (Vec::new(), Vec::new());
    let mut prev = None;
    for (t, &x) in seq.iter().enumerate() {
        let v = symbol(x, t)? as i64;
        let new_episode = starts.and_then(|s| s.get(t).copied()).unwrap_or(false);
        if new_episode || prev != Some(v) {
            try_push(&mut values, v, "the run values")?;
            try_push(&mut first, t as i64, "the run starts")?;
        }
        prev = Some(v);
    }
    Ok((values, first))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nodes_counted_and_weighted() {
        let nodes = [2, -1, 0, 2, 2];
        assert_eq!(node_occurrences(&nodes, 3).unwrap(), vec![1, 0, 3]);
        let w = [0.5, 9.0, 1.0, 0.25, 0.125];
        assert_eq!(node_weights(&nodes, &w, 3).unwrap(), vec![1.0, 0.0, 0.875]);
        let err = node_occurrences(&[0, 3], 3).unwrap_err();
        assert!(err
            .to_string()
            .contains("node ids must be in [-1, 2] (n_nodes = 3), got 0 to 3"));
        assert!(node_occurrences(&[-2], 3).is_err());
        assert!(node_weights(&nodes, &w[..2], 3).is_err());
    }

    #[test]
    fn transitions_of_a_small_sequence() {
        let t = transitions(&[2u8, 0, 2, 0, 1], None).unwrap();
        // pairs sorted: (0,1)=0, (0,2)=1, (2,0)=2
        assert_eq!(t.pairs, vec![0, 1, 0, 2, 2, 0]);
        assert_eq!(t.nodes, vec![2, 1, 2, 0]);
    }

    #[test]
    fn boundaries_break_pairs() {
        let starts = [true, false, true, false];
        let t = transitions(&[1i32, 2, 1, 2], Some(&starts)).unwrap();
        assert_eq!(t.nodes, vec![0, -1, 0]);
        assert_eq!(t.pairs, vec![1, 2]);
    }

    #[test]
    fn sparse_path_equals_dense_path() {
        let big: Vec<u32> = (0..5000u32).map(|i| (i * 7919) % 4099 * 1000).collect();
        let t = transitions(&big, None).unwrap();
        let small: Vec<u32> = big.iter().map(|&x| x / 1000).collect();
        let u = transitions(&small, None).unwrap();
        assert_eq!(t.nodes, u.nodes);
        let scaled: Vec<i64> = u.pairs.iter().map(|&x| x * 1000).collect();
        assert_eq!(t.pairs, scaled);
    }

    #[test]
    fn largest_symbols_keep_their_pairs() {
        let top = u32::MAX;
        let t = transitions(&[top, 0, top, top], None).unwrap();
        assert_eq!(
            t.pairs,
            vec![0, top as i64, top as i64, 0, top as i64, top as i64]
        );
        assert_eq!(t.nodes, vec![1, 0, 2]);
        let empty: [u8; 0] = [];
        assert!(transitions(&empty, Some(&[])).unwrap().nodes.is_empty());
    }

    #[test]
    fn negative_symbol_is_rejected() {
        let err = transitions(&[1i64, -3], None).unwrap_err();
        assert_eq!(
            err.to_string(),
            "symbols must be integers in [0, 2**32 - 1]; element 1 (-3) is out of range"
        );
        assert!(matches!(err, crate::CoreError::Sequence(_)));
    }

    #[test]
    fn counts_skip_gaps_and_agree_on_both_paths() {
        let nodes = [0i64, 1, 1, -1, 1, 0, 1];
        let csr = transition_counts(&nodes, 2).unwrap();
        assert_eq!(csr.indptr, vec![0, 1, 3]);
        assert_eq!(csr.indices, vec![1, 0, 1]);
        assert_eq!(csr.data, vec![2, 1, 1]);
        let wide = transition_counts(&nodes, 3000).unwrap();
        assert_eq!(wide.indices, csr.indices);
        assert_eq!(wide.data, csr.data);
        assert!(transition_counts(&[0, 2], 2).is_err());
    }

    #[test]
    fn run_length_breaks_at_episodes() {
        let (v, s) = run_length(
            &[3u16, 3, 1, 1, 1, 3],
            Some(&[true, false, false, true, false, false]),
        )
        .unwrap();
        assert_eq!(v, vec![3, 1, 1, 3]);
        assert_eq!(s, vec![0, 2, 3, 5]);
    }
}
