//! The fit-side step of the hierarchy: from one level's nodes (and their
//! episode starts and durations) to the next level's sequence, as
//! `_fit_levels` makes it, with the durations summed exactly as numpy sums
//! them. No times: the fit never reads when an element happened, only how
//! long it lasted (8 bytes an element saved on every level).

use crate::alloc::try_push;
use crate::{core_err, Result};

/// numpy's pairwise summation of float64 (`pairwise_sum_DOUBLE`), so that
/// sums agree with `np.add.reduce` bit for bit.
fn pairwise_sum(a: &[f64]) -> f64 {
    let n = a.len();
    if n < 8 {
        let mut res = -0.0;
        for &x in a {
            res += x;
        }
        res
    } else if n <= 128 {
        let mut r = [0.0f64; 8];
        r.copy_from_slice(&a[..8]);
        let mut i = 8;
        while i < n - n % 8 {
            for j in 0..8 {
                r[j] += a[i + j];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        while i < n {
            res += a[i];
            i += 1;
        }
        res
    } else {
        let mut n2 = n / 2;
        n2 -= n2 % 8;
        pairwise_sum(&a[..n2]) + pairwise_sum(&a[n2..])
    }
}

/// One segment of `np.add.reduceat`: the first element plus the pairwise
/// sum of the rest.
fn reduceat_segment(a: &[f64]) -> f64 {
    match a.split_first() {
        Some((&first, rest)) if !rest.is_empty() => first + pairwise_sum(rest),
        Some((&first, _)) => first,
        None => 0.0,
    }
}

/// The next level's sequence, as `_fit_levels` makes it.
#[derive(Clone, Debug, PartialEq)]
pub struct NextLevel {
    pub seq: Vec<i64>,
    pub starts: Vec<bool>,
    pub durations: Vec<f64>,
}

/// `_relabel(_node_stream(nodes, starts, collapse, durations), units,
/// collapse)`: `nodes[i]` is the node of element `i + 1` (negative:
/// invalid), `starts` and `durations` have one entry per element
/// (`len(nodes) + 1`). Durations are summed as `np.add.reduceat` sums them.
pub fn next_level(
    nodes: &[i64],
    starts: &[bool],
    durations: &[f64],
    units: &[i64],
    collapse: bool,
) -> Result<NextLevel> {
    let n = nodes.len() + 1;
    if starts.len() != n || durations.len() != n {
        return Err(core_err!(
            Sequence,
            "starts and durations must have len(nodes) + 1 = {n} elements, got {} and {}",
            starts.len(),
            durations.len()
        ));
    }
    next_level_of(nodes, starts, Steps::Given(durations), units, collapse)
}

/// [`next_level`] of level 0, whose elements last one step each: the same
/// result as `durations` all 1.0 (sums of ones are exact in any order),
/// without that array (8 bytes a step).
pub fn next_level_unit_steps(
    nodes: &[i64],
    starts: &[bool],
    units: &[i64],
    collapse: bool,
) -> Result<NextLevel> {
    let n = nodes.len() + 1;
    if starts.len() != n {
        return Err(core_err!(
            Sequence,
            "starts must have len(nodes) + 1 = {n} elements, got {}",
            starts.len()
        ));
    }
    next_level_of(nodes, starts, Steps::Unit, units, collapse)
}

/// How long each element of a level lasted.
#[derive(Clone, Copy)]
enum Steps<'a> {
    /// One step each.
    Unit,
    /// Given per element.
    Given(&'a [f64]),
}

impl Steps<'_> {
    /// The summed durations of elements `first..end` (as reduceat sums them).
    fn duration(&self, first: usize, end: usize) -> f64 {
        match self {
            Steps::Unit => (end - first) as f64,
            Steps::Given(d) => reduceat_segment(&d[first..end]),
        }
    }
}

fn next_level_of(
    nodes: &[i64],
    starts: &[bool],
    steps: Steps<'_>,
    units: &[i64],
    collapse: bool,
) -> Result<NextLevel> {
    for (i, &u) in units.iter().enumerate() {
        if !(0..=i64::from(u32::MAX)).contains(&u) {
            return Err(core_err!(
                Sequence,
                "units must be integers in [0, 2**32 - 1]; unit {i} is {u}"
            ));
        }
    }
    let m = units.len();
    let mut out = NextLevel {
        seq: Vec::new(),
        starts: Vec::new(),
        durations: Vec::new(),
    };
    // The durations of the stream nodes merged into the current output
    // element (summed as reduceat sums them when it closes).
    let mut segment: Vec<f64> = Vec::new();
    // The stream node being built: its first element index and unit.
    let mut node_first: Option<usize> = None;
    let mut node_end = 0usize;
    let (mut prev_valid, mut last_node, mut last_unit) = (false, -1i64, -1i64);
    let what = "the next level's sequence";

    // Close the current stream node [first, end) of `durations` and hand its
    // duration to the current output element.
    let close_node = |first: usize, end: usize, segment: &mut Vec<f64>| -> Result<()> {
        try_push(segment, steps.duration(first, end), "the durations")
    };
    let close_element = |segment: &mut Vec<f64>, out: &mut NextLevel| -> Result<()> {
        if !segment.is_empty() {
            try_push(&mut out.durations, reduceat_segment(segment), what)?;
        }
        segment.clear();
        Ok(())
    };

    for (i, &v) in nodes.iter().enumerate() {
        if v < 0 {
            prev_valid = false;
            continue;
        }
        if v >= m as i64 {
            return Err(core_err!(
                Sequence,
                "nodes must be below len(units) = {m}; element {i} is {v}"
            ));
        }
        let st = !prev_valid || starts[i + 1];
        prev_valid = true;
        if collapse && !st && v == last_node {
            node_end = i + 2;
            continue;
        }
        last_node = v;
        // a new stream node: the previous one is complete
        if let Some(first) = node_first {
            close_node(first, node_end, &mut segment)?;
        }
        node_first = Some(i + 1);
        node_end = i + 2;
        let unit = units[v as usize];
        if collapse && !st && unit == last_unit {
            continue;
        }
        last_unit = unit;
        close_element(&mut segment, &mut out)?;
        try_push(&mut out.seq, unit, what)?;
        try_push(&mut out.starts, st, what)?;
    }
    if let Some(first) = node_first {
        close_node(first, node_end, &mut segment)?;
    }
    close_element(&mut segment, &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Xoshiro256StarStar;

    /// `_relabel(_node_stream(...))` written out with whole arrays.
    fn next_level_reference(
        nodes: &[i64],
        starts: &[bool],
        dur: &[f64],
        units: &[i64],
        collapse: bool,
    ) -> NextLevel {
        let valid: Vec<usize> = (0..nodes.len()).filter(|&i| nodes[i] >= 0).collect();
        let ids: Vec<i64> = valid.iter().map(|&i| nodes[i]).collect();
        let mut st: Vec<bool> = valid
            .iter()
            .map(|&i| i == 0 || nodes[i - 1] < 0 || starts[i + 1])
            .collect();
        if let Some(s) = st.first_mut() {
            *s = true;
        }
        let d: Vec<f64> = valid.iter().map(|&i| dur[i + 1]).collect();
        let runs = |vals: &[i64], st: &[bool]| -> Vec<usize> {
            (0..vals.len())
                .filter(|&j| j == 0 || st[j] || vals[j] != vals[j - 1])
                .collect()
        };
        let reduce = |d: &[f64], first: &[usize]| -> Vec<f64> {
            (0..first.len())
                .map(|j| {
                    let end = first.get(j + 1).copied().unwrap_or(d.len());
                    reduceat_segment(&d[first[j]..end])
                })
                .collect()
        };
        let (ids, st, d) = if collapse && !ids.is_empty() {
            let f = runs(&ids, &st);
            (
                f.iter().map(|&j| ids[j]).collect::<Vec<_>>(),
                f.iter().map(|&j| st[j]).collect::<Vec<_>>(),
                reduce(&d, &f),
            )
        } else {
            (ids, st, d)
        };
        let seq: Vec<i64> = ids.iter().map(|&v| units[v as usize]).collect();
        if collapse && !seq.is_empty() {
            let f = runs(&seq, &st);
            NextLevel {
                seq: f.iter().map(|&j| seq[j]).collect(),
                starts: f.iter().map(|&j| st[j]).collect(),
                durations: reduce(&d, &f),
            }
        } else {
            NextLevel {
                seq,
                starts: st,
                durations: d,
            }
        }
    }

    #[test]
    fn next_level_equals_the_reference() {
        let mut rng = Xoshiro256StarStar::seed_from_u64(3);
        for trial in 0..500 {
            let n = 1 + rng.bounded(300) as usize;
            let m = 1 + rng.bounded(5) as usize;
            let nodes: Vec<i64> = (0..n - 1)
                .map(|_| i64::from(rng.bounded(m as u32 + 2)) - 1)
                .map(|v| v.min(m as i64 - 1))
                .collect();
            let starts: Vec<bool> = (0..n).map(|_| rng.bounded(15) == 0).collect();
            let dur: Vec<f64> = (0..n)
                .map(|_| (rng.next_u64() >> 11) as f64 / (1u64 << (rng.bounded(50) + 3)) as f64)
                .collect();
            let units: Vec<i64> = (0..m).map(|_| i64::from(rng.bounded(3))).collect();
            let collapse = trial % 3 != 0;
            let got = next_level(&nodes, &starts, &dur, &units, collapse).unwrap();
            let want = next_level_reference(&nodes, &starts, &dur, &units, collapse);
            assert_eq!(got, want, "trial {trial}");
            let ones = vec![1.0; n];
            let unit = next_level_unit_steps(&nodes, &starts, &units, collapse).unwrap();
            assert_eq!(
                unit,
                next_level(&nodes, &starts, &ones, &units, collapse).unwrap(),
                "trial {trial}"
            );
        }
    }

    #[test]
    fn next_level_rejects_bad_input() {
        let err = next_level(&[0, 2], &[true; 3], &[1.0; 3], &[0, 1], true).unwrap_err();
        assert!(err.to_string().contains("element 1 is 2"), "{err}");
        let err = next_level(&[0], &[true; 3], &[1.0; 3], &[0], true).unwrap_err();
        assert!(err.to_string().contains("len(nodes) + 1 = 2"), "{err}");
        let err = next_level_unit_steps(&[0], &[true; 3], &[0], true).unwrap_err();
        assert!(err.to_string().contains("len(nodes) + 1 = 2"), "{err}");
        let empty = next_level(&[], &[true], &[1.0], &[], true).unwrap();
        assert!(empty.seq.is_empty() && empty.durations.is_empty());
    }

    #[test]
    fn pairwise_sum_matches_numpy_blocks() {
        // Integers are summed exactly in any order; check the block structure
        // against a plain sum on values that are exact.
        for n in [0usize, 1, 7, 8, 9, 127, 128, 129, 1000] {
            let a: Vec<f64> = (0..n).map(|i| (i % 13) as f64).collect();
            assert_eq!(pairwise_sum(&a), a.iter().sum::<f64>());
        }
        assert!(pairwise_sum(&[-0.0]).is_sign_negative());
    }
}
