//! Sparse transition counting: transitions, their lookup, the count matrix,
//! pair-unit counts and run lengths.

use super::*;

fn transitions_of<'py, T: Symbol + Send + Sync>(
    py: Python<'py>,
    seq: &[T],
    starts: Option<&[bool]>,
) -> PyResult<NodesAndPairs<'py>> {
    let t = detached(py, || counting::transitions(seq, starts))?;
    let m = t.pairs.len() / 2;
    let pairs = Array2::from_shape_vec((m, 2), t.pairs)
        .map_err(|e| InternalError::new_err(e.to_string()))?;
    Ok((t.nodes.into_pyarray(py), pairs.into_pyarray(py)))
}

/// `(nodes, pairs)`: the transition id of each step (-1 where `starts[t+1]`
/// begins an episode) and the unique pairs (m, 2), sorted.
#[pyfunction]
#[pyo3(signature = (seq, starts=None))]
pub(super) fn transitions<'py>(
    py: Python<'py>,
    seq: &Bound<'py, PyAny>,
    starts: Option<&Bound<'py, PyAny>>,
) -> PyResult<NodesAndPairs<'py>> {
    let starts = starts_array(starts)?;
    let starts = starts_slice(&starts)?;
    with_int_slice!(seq, "seq", s => transitions_of(py, s, starts))
}

/// The row of `pairs` (m, 2), int64, strictly increasing, holding each
/// step's transition, or -1.
#[pyfunction]
#[pyo3(signature = (seq, pairs, starts=None))]
pub(super) fn lookup_transitions<'py>(
    py: Python<'py>,
    seq: &Bound<'py, PyAny>,
    pairs: &Bound<'py, PyAny>,
    starts: Option<&Bound<'py, PyAny>>,
) -> PyResult<Ids<'py>> {
    let pairs = array::<i64, Ix2>(pairs, "pairs", "a 2-D int64 array of shape (m, 2)")?;
    if pairs.shape()[1] != 2 {
        return Err(SequenceError::new_err(format!(
            "pairs must have shape (m, 2), got ({}, {})",
            pairs.shape()[0],
            pairs.shape()[1]
        )));
    }
    let pairs = seq_slice(&pairs, "pairs")?;
    let starts = starts_array(starts)?;
    let starts = starts_slice(&starts)?;
    with_int_slice!(seq, "seq", s => {
        let nodes = detached(py, || counting::lookup_transitions(s, pairs, starts))?;
        Ok(nodes.into_pyarray(py))
    })
}

/// `(indptr, indices, data)` of the node -> next node count matrix, int64.
#[pyfunction]
pub(super) fn transition_counts<'py>(
    py: Python<'py>,
    nodes: &Bound<'py, PyAny>,
    n_nodes: i64,
) -> PyResult<(Ids<'py>, Ids<'py>, Ids<'py>)> {
    let nodes = array::<i64, Ix1>(nodes, "nodes", "a 1-D int64 array")?;
    let nodes = seq_slice(&nodes, "nodes")?;
    let n_nodes = node_count(n_nodes)?;
    let csr = detached(py, || counting::transition_counts(nodes, n_nodes))?;
    Ok((
        csr.indptr.into_pyarray(py),
        csr.indices.into_pyarray(py),
        csr.data.into_pyarray(py),
    ))
}

fn node_count(n_nodes: i64) -> PyResult<usize> {
    usize::try_from(n_nodes).map_err(|_| {
        InvalidParameterError::new_err(format!("n_nodes must be at least 0, got {n_nodes}"))
    })
}

/// How often each node id in `0..n_nodes` occurs in `nodes` (int64; -1:
/// none), int64 (n_nodes,).
#[pyfunction]
pub(super) fn node_occurrences<'py>(
    py: Python<'py>,
    nodes: &Bound<'py, PyAny>,
    n_nodes: i64,
) -> PyResult<Ids<'py>> {
    let nodes = array::<i64, Ix1>(nodes, "nodes", "a 1-D int64 array")?;
    let nodes = seq_slice(&nodes, "nodes")?;
    let n_nodes = node_count(n_nodes)?;
    let out = detached(py, || counting::node_occurrences(nodes, n_nodes))?;
    Ok(out.into_pyarray(py))
}

/// `weights[t]` (float64, as long as `nodes`) summed per node id in
/// `0..n_nodes`, in position order (`np.bincount`'s sums), float64 (n_nodes,).
#[pyfunction]
pub(super) fn node_weights<'py>(
    py: Python<'py>,
    nodes: &Bound<'py, PyAny>,
    weights: &Bound<'py, PyAny>,
    n_nodes: i64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let nodes = array::<i64, Ix1>(nodes, "nodes", "a 1-D int64 array")?;
    let weights = array::<f64, Ix1>(weights, "weights", "a 1-D float64 array")?;
    let (nodes, weights) = (seq_slice(&nodes, "nodes")?, seq_slice(&weights, "weights")?);
    let n_nodes = node_count(n_nodes)?;
    let out = detached(py, || counting::node_weights(nodes, weights, n_nodes))?;
    Ok(out.into_pyarray(py))
}

/// `(codes, counts)`, int64: the distinct `pairs[t] * n_units + units[t]`
/// over the steps with a pair and a unit (both >= 0), increasing.
#[pyfunction]
pub(super) fn pair_unit_counts<'py>(
    py: Python<'py>,
    pairs: &Bound<'py, PyAny>,
    units: &Bound<'py, PyAny>,
    n_pairs: i64,
    n_units: i64,
) -> PyResult<(Ids<'py>, Ids<'py>)> {
    let pairs = array::<i64, Ix1>(pairs, "pairs", "a 1-D int64 array")?;
    let pairs = seq_slice(&pairs, "pairs")?;
    let size = |v: i64, name: &str| {
        usize::try_from(v).map_err(|_| {
            InvalidParameterError::new_err(format!("{name} must be at least 0, got {v}"))
        })
    };
    let (n_pairs, n_units) = (size(n_pairs, "n_pairs")?, size(n_units, "n_units")?);
    with_int_slice!(units, "units", u => {
        let (codes, counts) =
            detached(py, || counting::pair_unit_counts(pairs, u, n_pairs, n_units))?;
        Ok((codes.into_pyarray(py), counts.into_pyarray(py)))
    })
}

/// `(values, starts)` of the maximal runs, int64.
#[pyfunction]
#[pyo3(signature = (seq, starts=None))]
pub(super) fn run_length<'py>(
    py: Python<'py>,
    seq: &Bound<'py, PyAny>,
    starts: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Ids<'py>, Ids<'py>)> {
    let starts = starts_array(starts)?;
    let starts = starts_slice(&starts)?;
    with_int_slice!(seq, "seq", s => {
        let (values, first) = detached(py, || counting::run_length(s, starts))?;
        Ok((values.into_pyarray(py), first.into_pyarray(py)))
    })
}
