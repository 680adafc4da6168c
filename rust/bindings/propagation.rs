//! Rare-node label propagation over the count graph.

use super::*;

/// A CSR index array: int32 (scipy's default) or int64.
enum IndexArray<'py> {
    I32(PyReadonlyArray1<'py, i32>),
    I64(PyReadonlyArray1<'py, i64>),
}

fn index_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<IndexArray<'py>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray1<'py, i32>>() {
        return Ok(IndexArray::I32(a));
    }
    array::<i64, Ix1>(obj, name, "a 1-D int32 or int64 array").map(IndexArray::I64)
}

fn labels_of<'py, P: CsrIndex + Sync, I: CsrIndex + Sync>(
    py: Python<'py>,
    indptr: &[P],
    indices: &[I],
    data: &[f64],
    labels: &[i64],
) -> PyResult<Ids<'py>> {
    let out = detached(py, || {
        labels::propagate_labels(indptr, indices, data, labels)
    })?;
    Ok(out.into_pyarray(py))
}

/// Labels for the unlabelled (-1) nodes of the symmetric CSR matrix
/// `C + C^T` (`indptr`, `indices` int32 or int64, `data` float64, n x n with
/// n = len(labels)): layer-synchronous BFS, each node taking the label of
/// its strongest neighbour labelled in an earlier round (ties: smallest
/// label); nodes never reached get the most common label (0 if none).
#[pyfunction]
pub(super) fn propagate_labels<'py>(
    py: Python<'py>,
    indptr: &Bound<'py, PyAny>,
    indices: &Bound<'py, PyAny>,
    data: &Bound<'py, PyAny>,
    labels: &Bound<'py, PyAny>,
) -> PyResult<Ids<'py>> {
    let indptr = index_array(indptr, "indptr")?;
    let indices = index_array(indices, "indices")?;
    let data = array::<f64, Ix1>(data, "data", "a 1-D float64 array")?;
    let labels = array::<i64, Ix1>(labels, "labels", "a 1-D int64 array")?;
    let (d, l) = (seq_slice(&data, "data")?, seq_slice(&labels, "labels")?);
    match (&indptr, &indices) {
        (IndexArray::I32(p), IndexArray::I32(i)) => {
            labels_of(py, seq_slice(p, "indptr")?, seq_slice(i, "indices")?, d, l)
        }
        (IndexArray::I32(p), IndexArray::I64(i)) => {
            labels_of(py, seq_slice(p, "indptr")?, seq_slice(i, "indices")?, d, l)
        }
        (IndexArray::I64(p), IndexArray::I32(i)) => {
            labels_of(py, seq_slice(p, "indptr")?, seq_slice(i, "indices")?, d, l)
        }
        (IndexArray::I64(p), IndexArray::I64(i)) => {
            labels_of(py, seq_slice(p, "indptr")?, seq_slice(i, "indices")?, d, l)
        }
    }
}
