//! Labels for the nodes spectral clustering left out: layer-synchronous
//! multi-source BFS on the symmetric count graph `C + C^T` (CSR), in O(nnz).
//!
//! In each round every unlabelled node with at least one neighbour labelled
//! in an earlier round takes the label of its strongest such neighbour
//! (largest weight; ties go to the smallest label; a NaN weight loses to any
//! number), all of a round's assignments at once; rounds repeat until none
//! changes. Nodes still unlabelled then get the most common label (ties go to
//! the smallest; 0 if no node is labelled). A node's neighbours are the
//! columns of its row, exactly as `hierarchy._propagate_labels` reads them.

use std::cmp::Ordering;
use std::collections::HashMap;

use crate::alloc;
use crate::{core_err, CoreError, Result};

/// An index type of a CSR matrix (scipy uses int32 or int64).
pub trait CsrIndex: Copy {
    fn to_usize(self) -> Option<usize>;
    fn value(self) -> i64;
}

macro_rules! csr_index_impl {
    ($($t:ty),*) => {$(
        impl CsrIndex for $t {
            #[inline(always)]
            fn to_usize(self) -> Option<usize> {
                usize::try_from(self).ok()
            }
            fn value(self) -> i64 {
                i64::from(self)
            }
        }
    )*};
}
csr_index_impl!(i32, i64);

const UNLABELLED: u32 = u32::MAX;
const QUEUED: u32 = u32::MAX - 1;

fn changed() -> CoreError {
    CoreError::InputChanged("indptr or indices changed during the call".into())
}

/// `a` beats `b` (weight, label): larger weight, NaN last, then smaller label.
fn better(a: (f64, i64), b: (f64, i64)) -> bool {
    let by_weight = match (a.0.is_nan(), b.0.is_nan()) {
        (false, false) => a.0.partial_cmp(&b.0).unwrap_or(Ordering::Equal),
        (true, true) => Ordering::Equal,
        (false, true) => Ordering::Greater,
        (true, false) => Ordering::Less,
    };
    by_weight.then(b.1.cmp(&a.1)) == Ordering::Greater
}

/// The CSR structure, checked once; later reads are checked again, so an
/// array changed meanwhile is an error, never a panic.
struct Graph<'a, P, I> {
    indptr: &'a [P],
    indices: &'a [I],
    data: &'a [f64],
}

impl<P: CsrIndex, I: CsrIndex> Graph<'_, P, I> {
    fn new<'a>(
        indptr: &'a [P],
        indices: &'a [I],
        data: &'a [f64],
        n: usize,
    ) -> Result<Graph<'a, P, I>> {
        if indptr.len() != n + 1 {
            return Err(core_err!(
                Sequence,
                "indptr has {} entries, expected len(labels) + 1 = {}",
                indptr.len(),
                n + 1
            ));
        }
        if indices.len() != data.len() {
            return Err(core_err!(
                Sequence,
                "indices has {} entries but data has {}",
                indices.len(),
                data.len()
            ));
        }
        let nnz = indices.len();
        let mut prev = 0usize;
        for (i, &p) in indptr.iter().enumerate() {
            match p.to_usize() {
                Some(v) if v >= prev && v <= nnz && (i > 0 || v == 0) => prev = v,
                _ => {
                    return Err(core_err!(
                        Sequence,
                        "indptr must rise from 0 to len(indices) = {nnz}; element {i} is {}",
                        p.value()
                    ))
                }
            }
        }
        if prev != nnz {
            return Err(core_err!(
                Sequence,
                "indptr must end at len(indices) = {nnz}, got {prev}"
            ));
        }
        for (e, &j) in indices.iter().enumerate() {
            if j.to_usize().is_none_or(|j| j >= n) {
                return Err(core_err!(
                    Sequence,
                    "indices must be in [0, {}]; element {e} is {}",
                    n as i64 - 1,
                    j.value()
                ));
            }
        }
        Ok(Graph {
            indptr,
            indices,
            data,
        })
    }

    /// The entries of row `v`.
    fn row(&self, v: usize) -> Result<std::ops::Range<usize>> {
        let at = |i: usize| self.indptr.get(i).and_then(|p| p.to_usize());
        match (at(v), at(v + 1)) {
            (Some(a), Some(b)) if a <= b && b <= self.indices.len() => Ok(a..b),
            _ => Err(changed()),
        }
    }

    /// The column of entry `e`, below `n`.
    fn column(&self, e: usize, n: usize) -> Result<usize> {
        match self.indices.get(e).and_then(|j| j.to_usize()) {
            Some(j) if j < n => Ok(j),
            _ => Err(changed()),
        }
    }
}

/// The labels after propagation (see the module's documentation); `labels`
/// < 0 are unlabelled. `indptr`, `indices`, `data` are the CSR matrix of
/// `C + C^T` with `labels.len()` rows and columns.
pub fn propagate_labels<P: CsrIndex, I: CsrIndex>(
    indptr: &[P],
    indices: &[I],
    data: &[f64],
    labels: &[i64],
) -> Result<Vec<i64>> {
    let n = labels.len();
    if n >= QUEUED as usize {
        return Err(core_err!(
            InvalidParameter,
            "labels has {n} nodes, at most {} are supported",
            QUEUED - 1
        ));
    }
    let g = Graph::new(indptr, indices, data, n)?;
    let mut out = alloc::vec_with_capacity(n, "the labels")?;
    out.extend(labels.iter().map(|&l| l.max(-1)));
    // round[v]: the round in which v was labelled (0: given), UNLABELLED, or
    // QUEUED while it waits for this round's assignment.
    let mut round = alloc::vec_filled(n, UNLABELLED, "the rounds of the nodes")?;
    let mut frontier: Vec<usize> = alloc::vec_with_capacity(n, "the BFS frontier")?;
    for (v, &l) in out.iter().enumerate() {
        if l >= 0 {
            round[v] = 0;
            frontier.push(v);
        }
    }
    if frontier.len() < n && !frontier.is_empty() {
        // The transposed pattern: rows_with[v] lists the nodes whose row holds v.
        let mut tptr = alloc::vec_filled(n + 1, 0usize, "the transposed indptr")?;
        for e in 0..indices.len() {
            tptr[g.column(e, n)? + 1] += 1;
        }
        for v in 0..n {
            tptr[v + 1] += tptr[v];
        }
        let mut fill = tptr.clone();
        let mut rows_with = alloc::vec_filled(indices.len(), 0u32, "the transposed indices")?;
        for u in 0..n {
            for e in g.row(u)? {
                let slot = fill.get_mut(g.column(e, n)?).ok_or_else(changed)?;
                *rows_with.get_mut(*slot).ok_or_else(changed)? = u as u32;
                *slot += 1;
            }
        }
        let mut next: Vec<usize> = alloc::vec_with_capacity(n, "the BFS frontier")?;
        let mut r = 1u32;
        while !frontier.is_empty() {
            next.clear();
            for &v in &frontier {
                for &u in &rows_with[tptr[v]..tptr[v + 1]] {
                    let u = u as usize;
                    if round[u] == UNLABELLED {
                        round[u] = QUEUED;
                        next.push(u);
                    }
                }
            }
            for &u in &next {
                let mut best: Option<(f64, i64)> = None;
                for e in g.row(u)? {
                    let w = g.column(e, n)?;
                    if round[w] < r {
                        let cand = (g.data.get(e).copied().ok_or_else(changed)?, out[w]);
                        if best.is_none_or(|b| better(cand, b)) {
                            best = Some(cand);
                        }
                    }
                }
                out[u] = best.ok_or_else(changed)?.1;
                round[u] = r;
            }
            std::mem::swap(&mut frontier, &mut next);
            r += 1;
        }
    }
    if out.iter().any(|&l| l < 0) {
        let mut counts: HashMap<i64, usize> = HashMap::new();
        for &l in out.iter().filter(|&&l| l >= 0) {
            *counts.entry(l).or_insert(0) += 1;
        }
        let biggest = counts
            .into_iter()
            .max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
            .map_or(0, |(l, _)| l);
        for l in out.iter_mut().filter(|l| **l < 0) {
            *l = biggest;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Xoshiro256StarStar;

    /// The Python reference, written out: each round scans every row.
    fn naive(indptr: &[i64], indices: &[i64], data: &[f64], labels: &[i64]) -> Vec<i64> {
        let mut labels: Vec<i64> = labels.iter().map(|&l| l.max(-1)).collect();
        loop {
            let before = labels.clone();
            let mut changed = false;
            for u in 0..labels.len() {
                if before[u] >= 0 {
                    continue;
                }
                let mut best: Option<(f64, i64)> = None;
                for e in indptr[u] as usize..indptr[u + 1] as usize {
                    let l = before[indices[e] as usize];
                    if l >= 0 && best.is_none_or(|b| better((data[e], l), b)) {
                        best = Some((data[e], l));
                    }
                }
                if let Some((_, l)) = best {
                    labels[u] = l;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        if labels.iter().any(|&l| l < 0) {
            let max = labels.iter().copied().max().unwrap_or(-1);
            let mut counts = vec![0usize; (max + 1).max(0) as usize];
            for &l in labels.iter().filter(|&&l| l >= 0) {
                counts[l as usize] += 1;
            }
            let mut biggest = 0;
            for (l, &c) in counts.iter().enumerate() {
                if c > counts[biggest] {
                    biggest = l;
                }
            }
            for l in labels.iter_mut().filter(|l| **l < 0) {
                *l = biggest as i64;
            }
        }
        labels
    }

    /// A random symmetric graph as CSR (weights from a few values, so ties occur).
    fn random_graph(rng: &mut Xoshiro256StarStar, n: usize) -> (Vec<i64>, Vec<i64>, Vec<f64>) {
        let mut dense = vec![0.0f64; n * n];
        let mut present = vec![false; n * n];
        for _ in 0..rng.bounded((2 * n) as u32 + 1) {
            let (a, b) = (
                rng.bounded(n as u32) as usize,
                rng.bounded(n as u32) as usize,
            );
            let w = f64::from(rng.bounded(3));
            dense[a * n + b] += w;
            dense[b * n + a] += w;
            present[a * n + b] = true;
            present[b * n + a] = true;
        }
        let (mut indptr, mut indices, mut data) = (vec![0i64], vec![], vec![]);
        for a in 0..n {
            for b in 0..n {
                if present[a * n + b] {
                    indices.push(b as i64);
                    data.push(dense[a * n + b]);
                }
            }
            indptr.push(indices.len() as i64);
        }
        (indptr, indices, data)
    }

    #[test]
    fn equals_the_naive_rounds_on_random_graphs() {
        let mut rng = Xoshiro256StarStar::seed_from_u64(11);
        for _ in 0..500 {
            let n = 1 + rng.bounded(30) as usize;
            let (indptr, indices, data) = random_graph(&mut rng, n);
            let labels: Vec<i64> = (0..n).map(|_| i64::from(rng.bounded(6)) - 3).collect();
            let fast = propagate_labels(&indptr, &indices, &data, &labels).unwrap();
            assert_eq!(fast, naive(&indptr, &indices, &data, &labels), "{labels:?}");
        }
    }

    #[test]
    fn a_chain_is_labelled_from_both_ends() {
        let n = 100_000usize;
        let mut indptr = vec![0i64];
        let mut indices = vec![];
        for v in 0..n {
            if v > 0 {
                indices.push(v as i64 - 1);
            }
            if v + 1 < n {
                indices.push(v as i64 + 1);
            }
            indptr.push(indices.len() as i64);
        }
        let data = vec![1.0; indices.len()];
        let mut labels = vec![-1i64; n];
        labels[0] = 4;
        labels[n - 1] = 2;
        let out = propagate_labels(&indptr, &indices, &data, &labels).unwrap();
        // Ties at the midpoint go to the smaller label.
        assert_eq!(out[n / 2 - 1], 4);
        assert_eq!(out[n / 2], 2);
        assert_eq!(out.iter().filter(|&&l| l == 4).count(), n / 2);
    }

    #[test]
    fn isolated_nodes_get_the_most_common_label() {
        let indptr = [0i32, 0, 0, 0, 0];
        let out = propagate_labels::<i32, i32>(&indptr, &[], &[], &[3, 1, 1, -1]).unwrap();
        assert_eq!(out, vec![3, 1, 1, 1]);
        let out = propagate_labels::<i32, i32>(&[0, 0, 0], &[], &[], &[-1, -1]).unwrap();
        assert_eq!(out, vec![0, 0]);
    }

    #[test]
    fn malformed_matrices_are_errors() {
        let labels = [0i64, -1];
        let err = propagate_labels::<i64, i64>(&[0, 1], &[1], &[1.0], &labels).unwrap_err();
        assert!(err.to_string().starts_with("indptr has 2 entries"), "{err}");
        let err = propagate_labels::<i64, i64>(&[0, 1, 1], &[2], &[1.0], &labels).unwrap_err();
        assert_eq!(err.to_string(), "indices must be in [0, 1]; element 0 is 2");
        let err =
            propagate_labels::<i64, i64>(&[0, 2, 1], &[1, 0], &[1.0, 1.0], &labels).unwrap_err();
        assert!(err.to_string().contains("element 2 is 1"), "{err}");
    }
}
