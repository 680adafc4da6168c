//! Sparse transition counting in O(n): the id of each transition between
//! consecutive symbols, the unique transitions, the ids of transitions in a
//! given pair table, counts of node -> next node as CSR, and run-length
//! encoding. Symbols are non-negative integers below 2^32 of any integer
//! type.

use crate::{core_err, Result};

/// Alphabets whose pair table has at most this many entries use a dense
/// table (O(n)); larger ones sort the pair codes (O(n log n)).
const DENSE_PAIRS: u64 = 1 << 22;

/// A symbol type: any integer, checked to be in `0..2^32`.
pub trait Symbol: Copy {
    fn index(self) -> Option<u64>;
}

macro_rules! symbol_impl {
    ($($t:ty),*) => {$(
        impl Symbol for $t {
            #[inline(always)]
            fn index(self) -> Option<u64> {
                u32::try_from(self).ok().map(u64::from)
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

/// Check every symbol and return the alphabet size `max + 1` (0 if empty).
fn alphabet<T: Symbol>(seq: &[T]) -> Result<u64> {
    let mut max = 0u64;
    for (t, &x) in seq.iter().enumerate() {
        match x.index() {
            Some(v) => max = max.max(v + 1),
            None => {
                return Err(core_err!(
                    "symbols must be integers in [0, 2**32 - 1]; element {t} is out of range"
                ))
            }
        }
    }
    Ok(max)
}

fn check_starts(starts: Option<&[bool]>, n: usize) -> Result<()> {
    match starts {
        Some(s) if s.len() != n => Err(core_err!(
            "starts has {} elements, the sequence has {n}",
            s.len()
        )),
        _ => Ok(()),
    }
}

/// The transition `seq[t] -> seq[t+1]` for each `t`; `starts[t+1]` (an
/// episode starting there) breaks the pair.
pub fn transitions<T: Symbol>(seq: &[T], starts: Option<&[bool]>) -> Result<Transitions> {
    check_starts(starts, seq.len())?;
    let k = alphabet(seq)?;
    let n_pairs = seq.len().saturating_sub(1);
    let broken = |t: usize| starts.is_some_and(|s| s[t + 1]);
    // `alphabet` checked every symbol, so `index` cannot fail; with k <= 2^32
    // the code a * k + b fits in a u64.
    let sym = |x: T| x.index().unwrap_or(0);
    let code = |t: usize| sym(seq[t]) * k + sym(seq[t + 1]);
    let live = || (0..n_pairs).filter(|&t| !broken(t)).map(code);
    let (unique, nodes): (Vec<u64>, Vec<i64>) = if k.saturating_mul(k) <= DENSE_PAIRS {
        let mut table = vec![u32::MAX; (k * k) as usize];
        for c in live() {
            table[c as usize] = 0;
        }
        let mut unique = Vec::new();
        for (c, slot) in table.iter_mut().enumerate().filter(|(_, s)| **s == 0) {
            *slot = unique.len() as u32;
            unique.push(c as u64);
        }
        let nodes = (0..n_pairs)
            .map(|t| {
                if broken(t) {
                    -1
                } else {
                    i64::from(table[code(t) as usize])
                }
            })
            .collect();
        (unique, nodes)
    } else {
        let mut unique: Vec<u64> = live().collect();
        unique.sort_unstable();
        unique.dedup();
        let rank = |c: u64| unique.binary_search(&c).map_or(-1, |i| i as i64);
        let nodes = (0..n_pairs)
            .map(|t| if broken(t) { -1 } else { rank(code(t)) })
            .collect();
        (unique, nodes)
    };
    let pairs = unique
        .iter()
        .flat_map(|&c| [(c / k) as i64, (c % k) as i64])
        .collect();
    Ok(Transitions { nodes, pairs })
}

/// Validate a flattened `(m, 2)` pair table and return each row's code
/// `a << 32 | b`; strictly increasing codes are exactly strictly increasing
/// rows in lexicographic order.
fn pair_codes(pairs: &[i64]) -> Result<Vec<u64>> {
    if pairs.len() % 2 != 0 {
        return Err(core_err!(
            "pairs must be a flattened (m, 2) table; its length {} is odd",
            pairs.len()
        ));
    }
    let mut codes = Vec::with_capacity(pairs.len() / 2);
    for (i, row) in pairs.chunks_exact(2).enumerate() {
        let (a, b) = match (u32::try_from(row[0]), u32::try_from(row[1])) {
            (Ok(a), Ok(b)) => (u64::from(a), u64::from(b)),
            _ => {
                return Err(core_err!(
                    "pairs must hold integers in [0, 2**32 - 1]; row {i} ({}, {}) is out of range",
                    row[0],
                    row[1]
                ))
            }
        };
        let code = (a << 32) | b;
        if let Some(&prev) = codes.last() {
            if code <= prev {
                return Err(core_err!(
                    "pairs must be strictly increasing in lexicographic order; row {i} \
                     ({a}, {b}) does not come after row {} ({}, {})",
                    i - 1,
                    prev >> 32,
                    prev & u64::from(u32::MAX)
                ));
            }
        }
        codes.push(code);
    }
    Ok(codes)
}

/// `id(&seq[t..t + 2])` for each `t`, or -1 where `starts[t+1]` marks a new
/// episode (`starts` has the length of `seq`).
fn each_step<T: Copy>(seq: &[T], starts: Option<&[bool]>, id: impl Fn(&[T]) -> i64) -> Vec<i64> {
    match starts.and_then(|s| s.get(1..)) {
        Some(next) => seq
            .windows(2)
            .zip(next)
            .map(|(w, &new)| if new { -1 } else { id(w) })
            .collect(),
        None => seq.windows(2).map(id).collect(),
    }
}

/// The row of `pairs` (flattened `(m, 2)`, strictly increasing in
/// lexicographic order, as returned by [`transitions`]) holding
/// `(seq[t], seq[t+1])` for each `t`, or -1 when the pair is not in the table
/// or `starts[t+1]` marks a new episode. With `pairs` from
/// `transitions(seq, starts)` this gives back its `nodes`.
pub fn lookup_transitions<T: Symbol>(
    seq: &[T],
    pairs: &[i64],
    starts: Option<&[bool]>,
) -> Result<Vec<i64>> {
    check_starts(starts, seq.len())?;
    let k = alphabet(seq)?;
    let codes = pair_codes(pairs)?;
    // `alphabet` checked every symbol, so `index` cannot fail.
    let sym = |x: T| x.index().unwrap_or(0);
    if k.saturating_mul(k) <= DENSE_PAIRS && codes.len() <= i32::MAX as usize {
        // Rows with a symbol outside the sequence's alphabet can never match.
        let mut table = vec![-1i32; (k * k) as usize];
        for (i, &c) in codes.iter().enumerate() {
            let (a, b) = (c >> 32, c & u64::from(u32::MAX));
            if a < k && b < k {
                table[(a * k + b) as usize] = i as i32;
            }
        }
        Ok(each_step(seq, starts, |w| {
            i64::from(table[(sym(w[0]) * k + sym(w[1])) as usize])
        }))
    } else {
        Ok(each_step(seq, starts, |w| {
            let c = (sym(w[0]) << 32) | sym(w[1]);
            codes.binary_search(&c).map_or(-1, |i| i as i64)
        }))
    }
}

/// Counts of `nodes[t] -> nodes[t+1]` where both are >= 0 (-1 marks a gap),
/// as an `n_nodes` x `n_nodes` CSR matrix with sorted indices.
pub fn transition_counts(nodes: &[i64], n_nodes: usize) -> Result<Csr> {
    if let Some(t) = nodes.iter().position(|&v| v < -1 || v >= n_nodes as i64) {
        return Err(core_err!(
            "node ids must be in [-1, {}] (n_nodes = {n_nodes}); element {t} is {}",
            n_nodes as i64 - 1,
            nodes[t]
        ));
    }
    if n_nodes > u32::MAX as usize {
        return Err(core_err!(
            "n_nodes must be at most 2**32 - 1, got {n_nodes}"
        ));
    }
    let mut indptr = Vec::new();
    indptr
        .try_reserve_exact(n_nodes + 1)
        .map_err(|_| core_err!("cannot allocate a count matrix with {n_nodes} rows"))?;
    indptr.resize(n_nodes + 1, 0);
    let m = n_nodes as u64;
    let pairs = nodes.windows(2).filter(|w| w[0] >= 0 && w[1] >= 0);
    let mut csr = Csr {
        indptr: vec![0; n_nodes + 1],
        indices: Vec::new(),
        data: Vec::new(),
    };
    let mut push = |code: u64, count: i64| {
        csr.indptr[(code / m) as usize + 1] += 1;
        csr.indices.push((code % m) as i64);
        csr.data.push(count);
    };
    if m.saturating_mul(m) <= DENSE_PAIRS && nodes.len() < u32::MAX as usize {
        let mut table = vec![0u32; (m * m) as usize];
        for w in pairs {
            table[(w[0] as u64 * m + w[1] as u64) as usize] += 1;
        }
        for (c, &count) in table.iter().enumerate().filter(|(_, &n)| n > 0) {
            push(c as u64, i64::from(count));
        }
    } else {
        let mut codes: Vec<u64> = pairs.map(|w| w[0] as u64 * m + w[1] as u64).collect();
        codes.sort_unstable();
        for run in codes.chunk_by(|a, b| a == b) {
            push(run[0], run.len() as i64);
        }
    }
    for i in 0..n_nodes {
        csr.indptr[i + 1] += csr.indptr[i];
    }
    Ok(csr)
}

/// Maximal runs of equal symbols: each run's value and first index. A run
/// also ends where `starts` marks a new episode.
pub fn run_length<T: Symbol>(seq: &[T], starts: Option<&[bool]>) -> Result<(Vec<i64>, Vec<i64>)> {
    check_starts(starts, seq.len())?;
    alphabet(seq)?;
    let mut values = Vec::new();
    let mut first = Vec::new();
    for (t, &x) in seq.iter().enumerate() {
        let v = x.index().unwrap() as i64;
        let new_episode = starts.is_some_and(|s| s[t]);
        if t == 0 || new_episode || values.last() != Some(&v) {
            values.push(v);
            first.push(t as i64);
        }
    }
    Ok((values, first))
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert!(transitions(&[1i64, -3], None)
            .unwrap_err()
            .0
            .contains("element 1"));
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

    /// `lookup_transitions` written out: a linear scan of the rows.
    fn lookup_naive(seq: &[u32], pairs: &[i64], starts: Option<&[bool]>) -> Vec<i64> {
        (0..seq.len().saturating_sub(1))
            .map(|t| {
                if starts.is_some_and(|s| s[t + 1]) {
                    return -1;
                }
                let want = [i64::from(seq[t]), i64::from(seq[t + 1])];
                pairs
                    .chunks_exact(2)
                    .position(|row| row == want)
                    .map_or(-1, |i| i as i64)
            })
            .collect()
    }

    #[test]
    fn lookup_gives_back_the_nodes_of_transitions() {
        let seq = [2u8, 0, 2, 0, 1, 1, 2];
        let starts = [true, false, false, true, false, false, false];
        for s in [None, Some(&starts[..])] {
            let t = transitions(&seq, s).unwrap();
            assert_eq!(lookup_transitions(&seq, &t.pairs, s).unwrap(), t.nodes);
        }
    }

    #[test]
    fn lookup_misses_unseen_pairs_and_boundaries() {
        // (0,1)=0, (1,1)=1, (2,0)=2, (7,7)=3: (7,7) has symbols the sequence lacks.
        let pairs = [0, 1, 1, 1, 2, 0, 7, 7];
        let seq = [2i32, 0, 1, 1, 0, 2];
        assert_eq!(
            lookup_transitions(&seq, &pairs, None).unwrap(),
            vec![2, 0, 1, -1, -1]
        );
        let starts = [false, false, true, false, false, false];
        assert_eq!(
            lookup_transitions(&seq, &pairs, Some(&starts)).unwrap(),
            vec![2, -1, 1, -1, -1]
        );
    }

    #[test]
    fn lookup_sparse_path_equals_dense_path() {
        let small: Vec<u32> = (0..5000u32).map(|i| (i * 7919) % 97).collect();
        let t = transitions(&small, None).unwrap();
        // Every third seen pair plus unseen ones, still sorted.
        let mut pairs: Vec<i64> = t
            .pairs
            .chunks_exact(2)
            .step_by(3)
            .flatten()
            .copied()
            .collect();
        pairs.extend([97, 0, 97, 98, 500, 3]);
        let dense = lookup_transitions(&small, &pairs, None).unwrap();
        assert_eq!(dense, lookup_naive(&small, &pairs, None));
        assert!(dense.iter().any(|&i| i >= 0) && dense.contains(&-1));
        // Symbols scaled by 1000 make the pair table too large for the dense path.
        let big: Vec<u32> = small.iter().map(|&x| x * 1000).collect();
        let scaled: Vec<i64> = pairs.iter().map(|&x| x * 1000).collect();
        assert_eq!(lookup_transitions(&big, &scaled, None).unwrap(), dense);
        let top = u32::MAX;
        let edge = [top, 0, top, top];
        let pairs = [0, i64::from(top), i64::from(top), i64::from(top)];
        assert_eq!(
            lookup_transitions(&edge, &pairs, None).unwrap(),
            vec![-1, 0, 1]
        );
    }

    #[test]
    fn lookup_of_empty_inputs() {
        let empty: [u8; 0] = [];
        assert!(lookup_transitions(&empty, &[], None).unwrap().is_empty());
        assert!(lookup_transitions(&empty, &[0, 1], Some(&[]))
            .unwrap()
            .is_empty());
        assert!(lookup_transitions(&[4u16], &[4, 4], None)
            .unwrap()
            .is_empty());
        assert_eq!(
            lookup_transitions(&[1u8, 2, 1], &[], None).unwrap(),
            vec![-1, -1]
        );
    }

    #[test]
    fn lookup_rejects_bad_tables() {
        let seq = [0u8, 1, 0];
        let err = |pairs: &[i64]| lookup_transitions(&seq, pairs, None).unwrap_err().0;
        assert!(err(&[0, 1, 0]).contains("odd"));
        assert!(err(&[1, 0, 0, 1]).contains("row 1 (0, 1)"));
        assert!(err(&[0, 1, 0, 1]).contains("strictly increasing"));
        assert!(err(&[0, -1]).contains("[0, 2**32 - 1]"));
        assert!(err(&[0, 1, 1 << 32, 0]).contains("row 1"));
        assert!(lookup_transitions(&seq, &[0, 1], Some(&[true]))
            .unwrap_err()
            .0
            .contains("starts"));
        assert!(lookup_transitions(&[0i64, -1], &[0, 1], None)
            .unwrap_err()
            .0
            .contains("element 1"));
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
