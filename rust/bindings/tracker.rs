//! The online tracker: the level chain and the context filter step by step,
//! with a state saved as bytes.

use super::levels::level_tables;
use super::*;
use numpy::PyArrayMethods;

/// The unit types of a tracker's output.
#[derive(Clone, Copy, Debug)]
enum UnitType {
    I8,
    I16,
    I32,
    I64,
}

/// Run `$body` with `$u` the Rust type of `$ty` (a [`UnitType`]).
macro_rules! with_unit_type {
    ($ty:expr, $u:ident => $body:expr) => {
        match $ty {
            UnitType::I8 => {
                type $u = i8;
                $body
            }
            UnitType::I16 => {
                type $u = i16;
                $body
            }
            UnitType::I32 => {
                type $u = i32;
                $body
            }
            UnitType::I64 => {
                type $u = i64;
                $body
            }
        }
    };
}

/// A fitted model's level chain, and its context layer's filter if it has
/// one, fed one step or one chunk at a time (see `rust/tracking.rs`); its
/// units equal `transform` of the whole stream for any split into chunks.
///
/// A tracker follows one stream: a call while another thread's call holds
/// it (`update_many` releases the interpreter on long chunks) raises
/// `InvalidParameterError` naming the tracker in use, instead of PyO3's bare
/// "Already borrowed" (the tracker is a value that cannot be used now; no
/// error class of the package fits a busy object better).
#[pyclass(name = "Tracker", module = "context_discovery._native")]
pub(super) struct PyTracker {
    inner: Tracker,
    unit: UnitType,
    /// One step's units and context, before the levels' are copied out.
    step: Vec<i64>,
}

/// The error of a tracker used while another thread's call holds it.
fn tracker_in_use() -> PyErr {
    InvalidParameterError::new_err(
        "the tracker is in use by another thread: a tracker follows one stream, give each \
         thread its own (model.tracker())",
    )
}

impl PyTracker {
    /// The tracker for a call that changes it.
    fn busy<'py>(slf: &Bound<'py, Self>) -> PyResult<PyRefMut<'py, Self>> {
        slf.try_borrow_mut().map_err(|_| tracker_in_use())
    }
}

#[pymethods]
impl PyTracker {
    /// A tracker of every level of the model given by its per-level tables
    /// (as `transform_levels`), with units of `dtype` ("int8", "int16",
    /// "int32" or "int64"); with `context = (level, emission, transmat,
    /// start)` (as `context_filter`'s), also of the context layer over
    /// `level`'s units, in the last row.
    #[new]
    #[pyo3(signature = (pairs, units, collapse, dtype, context=None))]
    fn new(
        pairs: &Bound<'_, PyAny>,
        units: &Bound<'_, PyAny>,
        collapse: bool,
        dtype: &str,
        context: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let (p, u) = level_tables(pairs, units)?;
        let mut ps = Vec::new();
        for (l, a) in p.iter().enumerate() {
            ps.push(seq_slice(a, &format!("pairs[{l}]"))?);
        }
        let mut us = Vec::new();
        for (l, a) in u.iter().enumerate() {
            us.push(seq_slice(a, &format!("units[{l}]"))?);
        }
        let unit = match dtype {
            "int8" => UnitType::I8,
            "int16" => UnitType::I16,
            "int32" => UnitType::I32,
            "int64" => UnitType::I64,
            other => {
                return Err(InvalidParameterError::new_err(format!(
                    "dtype must be 'int8', 'int16', 'int32' or 'int64', got {other:?}"
                )))
            }
        };
        let context = context.filter(|c| !c.is_none());
        let tables = context
            .map(|c| {
                let (level, emission, transmat, start): (
                    usize,
                    Bound<'_, PyAny>,
                    Bound<'_, PyAny>,
                    Bound<'_, PyAny>,
                ) = c.extract().map_err(|_| {
                    InvalidTypeError::new_err(format!(
                        "context must be (level, emission, transmat, start), got {}",
                        describe(c)
                    ))
                })?;
                Ok::<_, PyErr>((
                    level,
                    array::<f64, Ix3>(&emission, "emission", "a 3-D float64 array")?,
                    array::<f64, Ix2>(&transmat, "transmat", "a 2-D float64 array")?,
                    array::<f64, Ix1>(&start, "start", "a 1-D float64 array")?,
                ))
            })
            .transpose()?;
        let layer = tables
            .as_ref()
            .map(|(level, emission, transmat, start)| {
                Ok::<_, PyErr>(Layer {
                    level: *level,
                    chain: sticky::Chain {
                        emission: seq_slice(emission, "emission")?,
                        n_units: emission.shape()[2],
                        transmat: seq_slice(transmat, "transmat")?,
                        start: seq_slice(start, "start")?,
                    },
                })
            })
            .transpose()?;
        let inner = with_unit_type!(unit, U => Tracker::new::<U>(&ps, &us, collapse, layer)?);
        let step = vec![-1; inner.n_outputs()];
        Ok(Self { inner, unit, step })
    }

    /// The number of levels: the length of one step's units.
    #[getter]
    fn n_levels(slf: &Bound<'_, Self>) -> PyResult<usize> {
        Ok(slf
            .try_borrow()
            .map_err(|_| tracker_in_use())?
            .inner
            .n_levels())
    }

    /// The context after the last step (-1 before the first event of the
    /// context layer's level in the episode); None without a context layer.
    #[getter]
    fn context(slf: &Bound<'_, Self>) -> PyResult<Option<i64>> {
        Ok(slf
            .try_borrow()
            .map_err(|_| tracker_in_use())?
            .inner
            .context())
    }

    /// The units of every level after the step `observation` (a
    /// non-negative integer): a new array of shape (n_levels,); the context
    /// is `context`.
    fn update<'py>(
        slf: &Bound<'py, Self>,
        observation: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let x: i64 = observation.extract().map_err(|_| {
            // an integer too large for 64 bits is out of range, not of the wrong type
            match observation.call_method0("__index__") {
                Ok(v) => SequenceError::new_err(format!(
                    "symbols must be integers in [0, 2**32 - 1]; the observation ({v}) is out of \
                     range"
                )),
                Err(_) => InvalidTypeError::new_err(format!(
                    "observation must be an integer, got {}",
                    describe(observation)
                )),
            }
        })?;
        let mut this = Self::busy(slf)?;
        let this = &mut *this;
        let n = this.inner.n_levels();
        this.inner.update(x, &mut this.step)?;
        with_unit_type!(this.unit, U => {
            // SAFETY: every element is written below before the array is read.
            let out = unsafe { PyArray1::<U>::new(py, n, false) };
            // SAFETY: the array was just created here, so nothing else holds it.
            let slice = unsafe { out.as_slice_mut() }
                .map_err(|e| InternalError::new_err(e.to_string()))?;
            // the units fit in U: the tracker checked its tables for U
            for (o, &v) in slice.iter_mut().zip(&this.step[..n]) {
                *o = U::from_unit(v);
            }
            Ok(out.into_any())
        })
    }

    /// The units of every level at each step of `observations` (a 1-D
    /// integer array), shape (n_levels, len(observations)), and the context
    /// of each step, shape (len(observations),) (None without a context
    /// layer), with the interpreter released (Ctrl-C works between chunks).
    /// On any error, Ctrl-C included, the tracker is left as it was before
    /// the call.
    fn update_many<'py>(
        slf: &Bound<'py, Self>,
        observations: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)> {
        let py = slf.py();
        let mut this = Self::busy(slf)?;
        let unit = this.unit;
        let inner = &mut this.inner;
        with_int_slice!(observations, "observations", s => {
            with_unit_type!(unit, U => feed_tracker::<_, U>(py, inner, s))
        })
    }

    /// An episode boundary: the next step starts a new episode.
    fn reset(slf: &Bound<'_, Self>) -> PyResult<()> {
        Self::busy(slf)?.inner.reset();
        Ok(())
    }

    /// The state as bytes: levels and contexts in one versioned blob with a
    /// checksum (see `state_version`).
    fn state<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
        let this = slf.try_borrow().map_err(|_| tracker_in_use())?;
        Ok(pyo3::types::PyBytes::new(slf.py(), &this.inner.state()))
    }

    /// Restore a state from `state()` of a tracker of the same model; any
    /// other bytes (corrupt, truncated, another layout version or model)
    /// raise `FileFormatError` and leave the tracker unchanged.
    fn set_state(slf: &Bound<'_, Self>, state: &Bound<'_, PyAny>) -> PyResult<()> {
        let bytes = state.cast::<pyo3::types::PyBytes>().map_err(|_| {
            InvalidTypeError::new_err(format!("state must be bytes, got {}", describe(state)))
        })?;
        Self::busy(slf)?
            .inner
            .set_state(bytes.as_bytes())
            .map_err(|e| FileFormatError::new_err(e.to_string()))
    }

    /// The version of the state layout.
    #[classattr]
    fn state_version() -> u32 {
        STATE_VERSION
    }
}

/// [`PyTracker::update_many`] for one input and output type: any error
/// (a bad symbol in a later chunk, Ctrl-C between chunks) restores the
/// tracker's state from before the call.
fn feed_tracker<'py, T: Symbol + Sync, U: Unit + Element + Into<i64>>(
    py: Python<'py>,
    tracker: &mut Tracker,
    seq: &[T],
) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyAny>>)> {
    let n = seq.len();
    let mut out = tracker.output::<U>(n)?;
    if n <= CHUNK_STEPS {
        tracker.feed(seq, &mut out, n, 0)?;
    } else {
        let before = tracker.snapshot();
        let mut run = || -> PyResult<()> {
            for a in (0..n).step_by(CHUNK_STEPS) {
                let b = (a + CHUNK_STEPS).min(n);
                detached(py, || tracker.feed(&seq[a..b], &mut out, n, a))?;
                py.check_signals()?;
            }
            Ok(())
        };
        if let Err(err) = run() {
            tracker.restore(&before)?;
            return Err(err);
        }
    }
    // the context row is the buffer's last: split off, the levels' stay
    let levels = tracker.n_levels();
    let contexts = tracker
        .context()
        .map(|_| out.split_off(levels * n).into_pyarray(py).into_any());
    let out = Array2::from_shape_vec((levels, n), out)
        .map_err(|e| InternalError::new_err(e.to_string()))?;
    Ok((out.into_pyarray(py).into_any(), contexts))
}
