//! k-means on a level's spectral embedding.

use super::*;

use crate::kmeans::{self, Points, Run};

/// One k-means run on the rows of `x` (float64 (n, d), C order) weighted by
/// `weights` (float64 (n,)): k-means++ from point `first` with
/// `uniforms` ((k - 1) * trials numbers in [0, 1)) choosing the candidates,
/// then Lloyd's iterations (see `rust/kmeans.rs`). Returns the labels
/// (int64 (n,)) and the inertia.
#[pyfunction]
#[pyo3(signature = (x, weights, k, first, uniforms, trials, max_iter, tol))]
#[allow(clippy::too_many_arguments)]
pub(super) fn kmeans_run<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    weights: &Bound<'py, PyAny>,
    k: usize,
    first: usize,
    uniforms: &Bound<'py, PyAny>,
    trials: usize,
    max_iter: usize,
    tol: f64,
) -> PyResult<(Ids<'py>, f64)> {
    let x = array::<f64, Ix2>(x, "x", "a 2-D float64 array")?;
    let d = x.shape()[1];
    let weights = array::<f64, Ix1>(weights, "weights", "a 1-D float64 array")?;
    let uniforms = array::<f64, Ix1>(uniforms, "uniforms", "a 1-D float64 array")?;
    let w = seq_slice(&weights, "weights")?;
    if x.shape()[0] != w.len() {
        return Err(InvalidParameterError::new_err(format!(
            "weights must have one element per row of x ({}), got {}",
            x.shape()[0],
            w.len()
        )));
    }
    let points = Points {
        x: seq_slice(&x, "x")?,
        weights: w,
        d,
    };
    let run = Run {
        k,
        first,
        uniforms: seq_slice(&uniforms, "uniforms")?,
        trials,
        max_iter,
        tol,
    };
    let out = detached(py, || kmeans::kmeans(&points, &run))?;
    Ok((out.labels.into_pyarray(py), out.inertia))
}
