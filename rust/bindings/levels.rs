//! The level chain: the transform of a fitted hierarchy and the next level's
//! sequence on the fit side.

use super::*;

/// The per-level tables of a fitted model: `pairs[l]` int64 (m, 2) and
/// `units[l]` int64 (m,), as arrays (the borrows) to slice.
type Tables<'py> = (
    Vec<PyReadonlyArray2<'py, i64>>,
    Vec<PyReadonlyArray1<'py, i64>>,
);

pub(super) fn level_tables<'py>(
    pairs: &Bound<'py, PyAny>,
    units: &Bound<'py, PyAny>,
) -> PyResult<Tables<'py>> {
    let list = |obj: &Bound<'py, PyAny>, name: &str| -> PyResult<Vec<Bound<'py, PyAny>>> {
        if obj.cast::<PyUntypedArray>().is_ok() {
            return Err(InvalidTypeError::new_err(format!(
                "{name} must be a list of arrays (one per level), got {}",
                describe(obj)
            )));
        }
        obj.try_iter()
            .map_err(|_| {
                InvalidTypeError::new_err(format!(
                    "{name} must be a list of arrays (one per level), got {}",
                    describe(obj)
                ))
            })?
            .collect()
    };
    let mut p = Vec::new();
    for (l, a) in list(pairs, "pairs")?.iter().enumerate() {
        let a = array::<i64, Ix2>(
            a,
            &format!("pairs[{l}]"),
            "a 2-D int64 array of shape (m, 2)",
        )?;
        if a.shape()[1] != 2 {
            return Err(SequenceError::new_err(format!(
                "pairs[{l}] must have shape (m, 2), got ({}, {})",
                a.shape()[0],
                a.shape()[1]
            )));
        }
        p.push(a);
    }
    let mut u = Vec::new();
    for (l, a) in list(units, "units")?.iter().enumerate() {
        u.push(array::<i64, Ix1>(
            a,
            &format!("units[{l}]"),
            "a 1-D int64 array",
        )?);
    }
    Ok((p, u))
}

/// Run the chain over `seq` in chunks of [`CHUNK_STEPS`], each with the
/// interpreter released, checking for Ctrl-C between chunks.
fn run_chain<'py, T: Symbol + Sync, U: Unit + Element>(
    py: Python<'py>,
    seq: &[T],
    starts: Option<&[bool]>,
    pairs: &[&[i64]],
    units: &[&[i64]],
    collapse: bool,
    levels: &[i64],
) -> PyResult<Bound<'py, PyAny>> {
    let n = seq.len();
    if let Some(s) = starts {
        if s.len() != n {
            return Err(SequenceError::new_err(format!(
                "starts has {} elements, the sequence has {n}",
                s.len()
            )));
        }
    }
    let (mut chain, mut out) = detached(py, || {
        let chain = Chain::new::<U>(pairs, units, collapse, levels)?;
        let out = chain.output::<U>(n)?;
        Ok((chain, out))
    })?;
    for a in (0..n).step_by(CHUNK_STEPS) {
        let b = (a + CHUNK_STEPS).min(n);
        let part = starts.map(|s| &s[a..b]);
        detached(py, || chain.feed(&seq[a..b], part, &mut out, n, a))?;
        py.check_signals()?;
    }
    let rows = chain.n_rows();
    let out = Array2::from_shape_vec((rows, n), out)
        .map_err(|e| InternalError::new_err(e.to_string()))?;
    Ok(out.into_pyarray(py).into_any())
}

/// The units of the levels `levels` (indices, negative from the end) at
/// every step of `seq`, for a fitted model given as its per-level tables:
/// what `HierarchicalTransitionModel.transform` computes (see
/// `rust/chain.rs`), in `dtype` ("int8", "int16", "int32" or "int64"), shape
/// (len(levels), len(seq)).
#[pyfunction]
#[pyo3(signature = (seq, starts, pairs, units, collapse, levels, dtype))]
#[allow(clippy::too_many_arguments)]
pub(super) fn transform_levels<'py>(
    py: Python<'py>,
    seq: &Bound<'py, PyAny>,
    starts: Option<&Bound<'py, PyAny>>,
    pairs: &Bound<'py, PyAny>,
    units: &Bound<'py, PyAny>,
    collapse: bool,
    levels: Vec<i64>,
    dtype: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let (p, u) = level_tables(pairs, units)?;
    let mut ps = Vec::new();
    for (l, a) in p.iter().enumerate() {
        ps.push(seq_slice(a, &format!("pairs[{l}]"))?);
    }
    let mut us = Vec::new();
    for (l, a) in u.iter().enumerate() {
        us.push(seq_slice(a, &format!("units[{l}]"))?);
    }
    let starts = starts_array(starts)?;
    let starts = starts_slice(&starts)?;
    macro_rules! go {
        ($u:ty) => {
            with_int_slice!(seq, "seq", s => run_chain::<_, $u>(py, s, starts, &ps, &us, collapse, &levels))
        };
    }
    match dtype {
        "int8" => go!(i8),
        "int16" => go!(i16),
        "int32" => go!(i32),
        "int64" => go!(i64),
        other => Err(InvalidParameterError::new_err(format!(
            "dtype must be 'int8', 'int16', 'int32' or 'int64', got {other:?}"
        ))),
    }
}

/// The next level's `(seq, starts, durations)` from a level's nodes:
/// `_relabel(_node_stream(nodes, starts, collapse, durations), units,
/// collapse)` of `learning/levels.py` (see `rust/chain.rs`). `durations`
/// None: each element lasts one step (level 0).
#[pyfunction]
#[pyo3(signature = (nodes, starts, durations, units, collapse))]
pub(super) fn next_level<'py>(
    py: Python<'py>,
    nodes: &Bound<'py, PyAny>,
    starts: &Bound<'py, PyAny>,
    durations: Option<&Bound<'py, PyAny>>,
    units: &Bound<'py, PyAny>,
    collapse: bool,
) -> PyResult<NextLevelArrays<'py>> {
    let nodes = array::<i64, Ix1>(nodes, "nodes", "a 1-D int64 array")?;
    let starts = array::<bool, Ix1>(starts, "starts", "a 1-D bool array")?;
    let durations = durations
        .filter(|d| !d.is_none())
        .map(|d| array::<f64, Ix1>(d, "durations", "a 1-D float64 array or None"))
        .transpose()?;
    let units = array::<i64, Ix1>(units, "units", "a 1-D int64 array")?;
    let (n, s, u) = (
        seq_slice(&nodes, "nodes")?,
        seq_slice(&starts, "starts")?,
        seq_slice(&units, "units")?,
    );
    let next = match durations.as_ref() {
        Some(d) => {
            let d = seq_slice(d, "durations")?;
            detached(py, || chain::next_level(n, s, d, u, collapse))?
        }
        None => detached(py, || chain::next_level_unit_steps(n, s, u, collapse))?,
    };
    Ok((
        next.seq.into_pyarray(py),
        next.starts.into_pyarray(py),
        next.durations.into_pyarray(py),
    ))
}
