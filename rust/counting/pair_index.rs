//! Lookups in a fitted pair table: [`PairIndex`] gives the row of a
//! transition `(a, b)` (or -1), and [`lookup_transitions`] the row of each
//! transition of a sequence, as `transform` needs them. A dense table for
//! small alphabets, a binary search over the sorted codes otherwise.

use super::{check_starts, symbol, Symbol, DENSE_PAIRS};
use crate::alloc;
use crate::{core_err, Result};

/// Validate a flattened `(m, 2)` pair table and return each row's code
/// `a << 32 | b`; strictly increasing codes are exactly strictly increasing
/// rows in lexicographic order.
fn pair_codes(pairs: &[i64]) -> Result<Vec<u64>> {
    if pairs.len() % 2 != 0 {
        return Err(core_err!(
            Sequence,
            "pairs must be a flattened (m, 2) table; its length {} is odd",
            pairs.len()
        ));
    }
    let mut codes = alloc::vec_with_capacity(pairs.len() / 2, "the pair codes")?;
    for (i, row) in pairs.chunks_exact(2).enumerate() {
        let (x, y) = (row[0], row[1]);
        let (a, b) = match (u32::try_from(x), u32::try_from(y)) {
            (Ok(a), Ok(b)) => (u64::from(a), u64::from(b)),
            _ => {
                return Err(core_err!(
                    Sequence,
                    "pairs must hold integers in [0, 2**32 - 1]; row {i} ({x}, {y}) is out of range"
                ))
            }
        };
        let code = (a << 32) | b;
        if let Some(&prev) = codes.last() {
            if code <= prev {
                return Err(core_err!(
                    Sequence,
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

/// `id(seq[t], seq[t+1])` for each `t`, or -1 where `starts[t+1]` marks a
/// new episode, reading each element once.
fn each_step<T: Symbol>(
    seq: &[T],
    starts: Option<&[bool]>,
    id: impl Fn(u64, u64) -> i64,
) -> Result<Vec<i64>> {
    let mut nodes = alloc::vec_with_capacity(seq.len().saturating_sub(1), "the transition ids")?;
    let mut prev = 0u64;
    for (t, &x) in seq.iter().enumerate() {
        let v = symbol(x, t)?;
        if t > 0 {
            let new_episode = starts.and_then(|s| s.get(t).copied()).unwrap_or(false);
            nodes.push(if new_episode { -1 } else { id(prev, v) });
        }
        prev = v;
    }
    Ok(nodes)
}

/// A fitted pair table, ready for lookups: the row of `(a, b)` or -1.
#[derive(Clone, Debug)]
pub struct PairIndex {
    /// The table's alphabet: a symbol at or above it matches no row.
    k: u64,
    /// Dense: `rows[a * k + b]`, -1 where absent (small alphabets).
    dense: Option<Vec<i32>>,
    /// Sparse: the sorted codes `a << 32 | b`.
    codes: Vec<u64>,
}

impl PairIndex {
    /// Index a flattened `(m, 2)` pair table, strictly increasing in
    /// lexicographic order, as returned by [`transitions`].
    pub fn new(pairs: &[i64]) -> Result<Self> {
        let codes = pair_codes(pairs)?;
        let k = codes
            .iter()
            .map(|&c| (c >> 32).max(c & u64::from(u32::MAX)) + 1)
            .max()
            .unwrap_or(0);
        let dense = if k.saturating_mul(k) <= DENSE_PAIRS && codes.len() <= i32::MAX as usize {
            let mut table = alloc::vec_filled((k * k) as usize, -1i32, "the pair lookup table")?;
            for (i, &c) in codes.iter().enumerate() {
                table[((c >> 32) * k + (c & u64::from(u32::MAX))) as usize] = i as i32;
            }
            Some(table)
        } else {
            None
        };
        Ok(Self { k, dense, codes })
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.codes.len()
    }

    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.codes.is_empty()
    }

    /// The row holding `(a, b)`, or -1.
    #[inline(always)]
    pub fn get(&self, a: u64, b: u64) -> i64 {
        let k = self.k;
        if a >= k || b >= k {
            return -1;
        }
        match &self.dense {
            Some(table) => i64::from(table[(a * k + b) as usize]),
            None => self
                .codes
                .binary_search(&((a << 32) | b))
                .map_or(-1, |i| i as i64),
        }
    }
}

/// The row of `pairs` (flattened `(m, 2)`, strictly increasing in
/// lexicographic order, as returned by [`transitions`]) holding
/// `(seq[t], seq[t+1])` for each `t`, or -1 when the pair is not in the table
/// or `starts[t+1]` marks a new episode. With `pairs` from
/// `transitions(seq, starts)` this gives back its `nodes`. The pair table is
/// checked before the sequence.
pub fn lookup_transitions<T: Symbol>(
    seq: &[T],
    pairs: &[i64],
    starts: Option<&[bool]>,
) -> Result<Vec<i64>> {
    check_starts(starts, seq.len())?;
    let index = PairIndex::new(pairs)?;
    match &index.dense {
        // The dense loop without the Option match per step.
        Some(table) => {
            let k = index.k;
            each_step(seq, starts, |a, b| {
                if a < k && b < k {
                    i64::from(table[(a * k + b) as usize])
                } else {
                    -1
                }
            })
        }
        None => each_step(seq, starts, |a, b| index.get(a, b)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::counting::transitions;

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
        let err = |pairs: &[i64]| {
            lookup_transitions(&seq, pairs, None)
                .unwrap_err()
                .to_string()
        };
        assert!(err(&[0, 1, 0]).contains("odd"));
        assert!(err(&[1, 0, 0, 1]).contains("row 1 (0, 1)"));
        assert!(err(&[0, 1, 0, 1]).contains("strictly increasing"));
        assert!(err(&[0, -1]).contains("[0, 2**32 - 1]"));
        assert!(err(&[0, 1, 1 << 32, 0]).contains("row 1"));
        assert!(lookup_transitions(&seq, &[0, 1], Some(&[true]))
            .unwrap_err()
            .to_string()
            .contains("starts"));
        assert!(lookup_transitions(&[0i64, -1], &[0, 1], None)
            .unwrap_err()
            .to_string()
            .contains("element 1"));
    }
}
