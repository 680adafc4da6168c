//! The Python face of the core: thin wrappers that convert numpy arrays to
//! slices, release the interpreter around long work (catching any panic) and
//! map each [`CoreError`] variant onto one class of
//! `context_discovery.errors`. No algorithm lives here. One file per domain
//! of the core (worlds, transitions, propagation, levels, clustering,
//! contexts, tracker); this one holds what they share and the module itself.

use std::borrow::Cow;

use numpy::ndarray::{Array2, Array3, Dimension, Ix1, Ix2, Ix3, ShapeError};
use numpy::{
    Element, IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray, PyReadonlyArray1,
    PyReadonlyArray2, PyReadonlyArray3, PyReadwriteArray, PyReadwriteArray1, PyReadwriteArray2,
    PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyAnyMethods;

use crate::chain::{self, Chain, Unit};
use crate::counting::{self, Symbol};
use crate::labels::{self, CsrIndex};
use crate::rng::Xoshiro256StarStar;
use crate::rooms::{RoomsSpec, Shape};
use crate::sticky;
use crate::tracking::{Layer, Tracker, STATE_VERSION};
use crate::walk::{self, Job, Outputs, Walker};
use crate::world::{self, Grid, Observation};
use crate::{alloc, catch_panic, CoreError, MAX_SIDE};

pyo3::import_exception!(context_discovery.errors, InvalidParameterError);
pyo3::import_exception!(context_discovery.errors, InvalidTypeError);
pyo3::import_exception!(context_discovery.errors, SequenceError);
pyo3::import_exception!(context_discovery.errors, WorldError);
pyo3::import_exception!(context_discovery.errors, CapacityError);
pyo3::import_exception!(context_discovery.errors, FileFormatError);
pyo3::import_exception!(context_discovery.errors, InternalError);

/// Run `$body` with `$slice` bound to the 1-D integer array's data, whatever
/// its integer dtype; anything else is an `InvalidTypeError`.
macro_rules! with_int_slice {
    ($array:expr, $name:expr, $slice:ident => $body:expr) => {{
        let array = $array;
        with_int_slice!(@try array, $name, $slice, $body, u8, u16, u32, u64, i8, i16, i32, i64)
    }};
    (@try $array:ident, $name:expr, $slice:ident, $body:expr, $($t:ty),*) => {{
        $(
            if let Ok(a) = $array.extract::<PyReadonlyArray1<'_, $t>>() {
                let $slice: &[$t] = seq_slice(&a, $name)?;
                return $body;
            }
        )*
        Err(InvalidTypeError::new_err(format!(
            "{} must be a 1-D array of an integer dtype, got {}",
            $name,
            describe($array)
        )))
    }};
}

mod clustering;
mod contexts;
mod levels;
mod propagation;
mod tracker;
mod transitions;
mod worlds;

type Ids<'py> = Bound<'py, PyArray1<i64>>;
/// `(seq, starts, durations)` of [`chain::next_level`].
type NextLevelArrays<'py> = (
    Ids<'py>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<f64>>,
);

/// Steps per released call of the chunked routines: long enough to amortise
/// the call, short enough that Ctrl-C answers within a few milliseconds.
const CHUNK_STEPS: usize = 1 << 20;
/// `(nodes, pairs)` of [`counting::transitions`].
type NodesAndPairs<'py> = (Ids<'py>, Bound<'py, PyArray2<i64>>);

impl From<CoreError> for PyErr {
    fn from(err: CoreError) -> PyErr {
        let msg = err.to_string();
        match err {
            CoreError::InvalidParameter(_) | CoreError::InputChanged(_) => {
                InvalidParameterError::new_err(msg)
            }
            CoreError::Sequence(_) => SequenceError::new_err(msg),
            CoreError::World(_) => WorldError::new_err(msg),
            CoreError::Capacity { .. } => CapacityError::new_err(msg),
            CoreError::Internal(_) => InternalError::new_err(msg),
        }
    }
}

/// Run `f` with the interpreter released; a panic becomes `InternalError`.
fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> crate::Result<T> + Send) -> PyResult<T> {
    Ok(py.detach(|| catch_panic(f))?)
}

/// What `obj` is, for messages: `a 2-D array of dtype int64` or `a list`.
fn describe(obj: &Bound<'_, PyAny>) -> String {
    match obj.cast::<PyUntypedArray>() {
        Ok(a) => format!(
            "a {}-D array of dtype {}",
            a.ndim(),
            a.dtype()
                .str()
                .map_or_else(|_| "?".into(), |s| s.to_string())
        ),
        Err(_) => format!(
            "a {}",
            obj.get_type()
                .name()
                .map_or_else(|_| "?".into(), |s| s.to_string())
        ),
    }
}

/// `obj` as a read-only numpy array of element `T` and dimension `D`, or an
/// `InvalidTypeError` saying what `name` must be.
fn array<'py, T: Element, D: Dimension>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    what: &str,
) -> PyResult<PyReadonlyArray<'py, T, D>> {
    obj.extract::<PyReadonlyArray<'py, T, D>>().map_err(|_| {
        InvalidTypeError::new_err(format!("{name} must be {what}, got {}", describe(obj)))
    })
}

/// `obj` as a writeable numpy array, or an `InvalidTypeError`.
fn array_mut<'py, T: Element, D: Dimension>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    what: &str,
) -> PyResult<PyReadwriteArray<'py, T, D>> {
    obj.extract::<PyReadwriteArray<'py, T, D>>().map_err(|_| {
        InvalidTypeError::new_err(format!(
            "{name} must be a writeable {what}, got {}",
            describe(obj)
        ))
    })
}

/// The data of a C-contiguous input sequence, or a `SequenceError`.
fn seq_slice<'a, T: Element, D: Dimension>(
    a: &'a PyReadonlyArray<'_, T, D>,
    name: &str,
) -> PyResult<&'a [T]> {
    a.as_slice()
        .map_err(|_| SequenceError::new_err(format!("{name} must be C-contiguous")))
}

/// The elements of a 2-D array in row-major order (copied only if needed).
fn row_major<'a, T: Element + Clone>(a: &'a PyReadonlyArray2<'_, T>) -> Cow<'a, [T]> {
    match a.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(a.as_array().iter().cloned().collect()),
    }
}

fn starts_array<'py>(
    starts: Option<&Bound<'py, PyAny>>,
) -> PyResult<Option<PyReadonlyArray1<'py, bool>>> {
    starts
        .filter(|s| !s.is_none())
        .map(|s| array::<bool, Ix1>(s, "starts", "a 1-D bool array or None"))
        .transpose()
}

fn starts_slice<'a>(
    starts: &'a Option<PyReadonlyArray1<'_, bool>>,
) -> PyResult<Option<&'a [bool]>> {
    starts.as_ref().map(|s| seq_slice(s, "starts")).transpose()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<worlds::PyWalker>()?;
    m.add_class::<tracker::PyTracker>()?;
    m.add_function(wrap_pyfunction!(worlds::validate_grid, m)?)?;
    m.add_function(wrap_pyfunction!(worlds::validate_rooms, m)?)?;
    m.add_function(wrap_pyfunction!(worlds::generate_room, m)?)?;
    m.add_function(wrap_pyfunction!(worlds::rng_first_values, m)?)?;
    m.add_function(wrap_pyfunction!(worlds::memory_limit, m)?)?;
    m.add_function(wrap_pyfunction!(transitions::transitions, m)?)?;
    m.add_function(wrap_pyfunction!(transitions::lookup_transitions, m)?)?;
    m.add_function(wrap_pyfunction!(transitions::transition_counts, m)?)?;
    m.add_function(wrap_pyfunction!(transitions::node_occurrences, m)?)?;
    m.add_function(wrap_pyfunction!(transitions::node_weights, m)?)?;
    m.add_function(wrap_pyfunction!(transitions::pair_unit_counts, m)?)?;
    m.add_function(wrap_pyfunction!(transitions::run_length, m)?)?;
    m.add_function(wrap_pyfunction!(propagation::propagate_labels, m)?)?;
    m.add_function(wrap_pyfunction!(levels::transform_levels, m)?)?;
    m.add_function(wrap_pyfunction!(levels::next_level, m)?)?;
    m.add_function(wrap_pyfunction!(worlds::fill_many, m)?)?;
    m.add_function(wrap_pyfunction!(clustering::kmeans_run, m)?)?;
    m.add_function(wrap_pyfunction!(contexts::context_expected_counts, m)?)?;
    m.add_function(wrap_pyfunction!(contexts::context_filter, m)?)?;
    m.add_function(wrap_pyfunction!(contexts::context_posteriors, m)?)?;
    m.add("MAX_SIDE", MAX_SIDE)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
