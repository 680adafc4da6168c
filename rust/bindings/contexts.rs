//! The context layer's hidden chain: EM's expected counts and the causal
//! filter.

use super::*;

/// `(emission (k, v + 1, v), transitions (k, k), firsts (k,), occupancy
/// (k,), log_likelihood)` of [`sticky::expected_counts`].
type ExpectedArrays<'py> = (
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    f64,
);

/// The context chain's inputs: the events `previous`, `units` (n,) int64
/// and `starts` (n,) bool; `emission` `(k, v + 1, v)`, `transmat` `(k, k)`
/// and `start` `(k,)` float64.
struct ChainArrays<'py> {
    previous: PyReadonlyArray1<'py, i64>,
    units: PyReadonlyArray1<'py, i64>,
    starts: PyReadonlyArray1<'py, bool>,
    emission: PyReadonlyArray3<'py, f64>,
    transmat: PyReadonlyArray2<'py, f64>,
    start: PyReadonlyArray1<'py, f64>,
}

impl<'py> ChainArrays<'py> {
    fn new(args: [&Bound<'py, PyAny>; 6]) -> PyResult<Self> {
        let [previous, units, starts, emission, transmat, start] = args;
        Ok(ChainArrays {
            previous: array::<i64, Ix1>(previous, "previous", "a 1-D int64 array")?,
            units: array::<i64, Ix1>(units, "units", "a 1-D int64 array")?,
            starts: array::<bool, Ix1>(starts, "starts", "a 1-D bool array")?,
            emission: array::<f64, Ix3>(emission, "emission", "a 3-D float64 array")?,
            transmat: array::<f64, Ix2>(transmat, "transmat", "a 2-D float64 array")?,
            start: array::<f64, Ix1>(start, "start", "a 1-D float64 array")?,
        })
    }

    /// The events and the chain as contiguous slices.
    fn slices(&self) -> PyResult<(sticky::Events<'_>, sticky::Chain<'_>)> {
        let events = sticky::Events {
            previous: seq_slice(&self.previous, "previous")?,
            units: seq_slice(&self.units, "units")?,
            starts: seq_slice(&self.starts, "starts")?,
        };
        let chain = sticky::Chain {
            emission: seq_slice(&self.emission, "emission")?,
            n_units: self.emission.shape()[2],
            transmat: seq_slice(&self.transmat, "transmat")?,
            start: seq_slice(&self.start, "start")?,
        };
        Ok((events, chain))
    }
}

/// One E-step of the context chain, summed into the counts of the M-step:
/// `(emission (k, v + 1, v), transitions (k, k), firsts (k,), occupancy
/// (k,), log_likelihood)` (see `rust/sticky.rs`).
#[pyfunction]
pub(super) fn context_expected_counts<'py>(
    py: Python<'py>,
    previous: &Bound<'py, PyAny>,
    units: &Bound<'py, PyAny>,
    starts: &Bound<'py, PyAny>,
    emission: &Bound<'py, PyAny>,
    transmat: &Bound<'py, PyAny>,
    start: &Bound<'py, PyAny>,
) -> PyResult<ExpectedArrays<'py>> {
    let a = ChainArrays::new([previous, units, starts, emission, transmat, start])?;
    let (events, chain) = a.slices()?;
    let (k, v) = (chain.start.len(), chain.n_units);
    let out = detached(py, || sticky::expected_counts(events, chain))?;
    let internal = |e: ShapeError| InternalError::new_err(e.to_string());
    Ok((
        Array3::from_shape_vec((k, v + 1, v), out.emission)
            .map_err(internal)?
            .into_pyarray(py),
        Array2::from_shape_vec((k, k), out.transitions)
            .map_err(internal)?
            .into_pyarray(py),
        out.firsts.into_pyarray(py),
        out.occupancy.into_pyarray(py),
        out.log_likelihood,
    ))
}

/// The filtered (causal) most probable context of every event, int64 (n,),
/// and the posterior after the last event, float64 (k,); `prior`: the
/// posterior after the event before these, to continue from.
#[pyfunction]
#[pyo3(signature = (previous, units, starts, emission, transmat, start, prior=None))]
#[allow(clippy::too_many_arguments)]
pub(super) fn context_filter<'py>(
    py: Python<'py>,
    previous: &Bound<'py, PyAny>,
    units: &Bound<'py, PyAny>,
    starts: &Bound<'py, PyAny>,
    emission: &Bound<'py, PyAny>,
    transmat: &Bound<'py, PyAny>,
    start: &Bound<'py, PyAny>,
    prior: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Ids<'py>, Bound<'py, PyArray1<f64>>)> {
    let a = ChainArrays::new([previous, units, starts, emission, transmat, start])?;
    let (events, chain) = a.slices()?;
    let prior = prior
        .map(|q| array::<f64, Ix1>(q, "prior", "a 1-D float64 array"))
        .transpose()?;
    let q = prior.as_ref().map(|q| seq_slice(q, "prior")).transpose()?;
    let out = detached(py, || sticky::filter(events, chain, q, false))?;
    Ok((out.labels.into_pyarray(py), out.last.into_pyarray(py)))
}

/// The filtered (causal) posterior of the contexts after every event,
/// float64 (n, k): row `t` is `P(context | events 0..t)` (the chain
/// restarting at each episode start), the distribution whose first most
/// probable context is `context_filter`'s label of event `t`.
#[pyfunction]
pub(super) fn context_posteriors<'py>(
    py: Python<'py>,
    previous: &Bound<'py, PyAny>,
    units: &Bound<'py, PyAny>,
    starts: &Bound<'py, PyAny>,
    emission: &Bound<'py, PyAny>,
    transmat: &Bound<'py, PyAny>,
    start: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let a = ChainArrays::new([previous, units, starts, emission, transmat, start])?;
    let (events, chain) = a.slices()?;
    let (n, k) = (events.starts.len(), chain.start.len());
    let out = detached(py, || sticky::filter(events, chain, None, true))?;
    Ok(Array2::from_shape_vec((n, k), out.posteriors)
        .map_err(|e| InternalError::new_err(e.to_string()))?
        .into_pyarray(py))
}
