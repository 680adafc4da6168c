//! The Python face of the core: thin wrappers that convert numpy arrays to
//! slices, release the interpreter around long work and turn [`CoreError`]
//! into `ValueError`. No algorithm lives here.

use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1,
    PyReadwriteArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::counting::{self, Symbol};
use crate::rng::Xoshiro256StarStar;
use crate::rooms::{RoomsSpec, Shape};
use crate::walk::{Outputs, Walker};
use crate::world::{Grid, Observation};
use crate::CoreError;

type Ids<'py> = Bound<'py, PyArray1<i64>>;
/// `(nodes, pairs)` of [`counting::transitions`].
type NodesAndPairs<'py> = (Ids<'py>, Bound<'py, PyArray2<i64>>);

impl From<CoreError> for PyErr {
    fn from(err: CoreError) -> PyErr {
        PyValueError::new_err(err.0)
    }
}

fn contiguous<T>(slice: Result<&[T], numpy::AsSliceError>) -> PyResult<&[T]> {
    slice.map_err(|_| PyValueError::new_err("array must be C-contiguous"))
}

fn shapes_from_arrays(sets: Vec<Vec<PyReadonlyArray2<'_, bool>>>) -> PyResult<Vec<Vec<Shape>>> {
    sets.iter()
        .map(|set| {
            set.iter()
                .map(|a| {
                    let [h, w] = [a.shape()[0], a.shape()[1]];
                    let mask = a.as_array().iter().copied().collect::<Vec<bool>>();
                    Ok(Shape::from_mask(h, w, &mask)?)
                })
                .collect()
        })
        .collect()
}

/// A random walk in a world; `fill` writes the next steps into arrays.
#[pyclass(name = "Walker", module = "context_discovery._native")]
struct PyWalker {
    inner: Walker,
}

#[pymethods]
impl PyWalker {
    /// A walk in a static map (`layout` True = wall, `contexts` per cell).
    #[staticmethod]
    #[pyo3(signature = (layout, contexts, observation, start, seed))]
    fn grid(
        layout: PyReadonlyArray2<'_, bool>,
        contexts: PyReadonlyArray2<'_, i8>,
        observation: &str,
        start: Option<(usize, usize)>,
        seed: u64,
    ) -> PyResult<Self> {
        let [h, w] = [layout.shape()[0], layout.shape()[1]];
        if contexts.shape() != layout.shape() {
            return Err(PyValueError::new_err(
                "contexts must have the layout's shape",
            ));
        }
        let grid = Grid::new(h, w, layout.as_array().iter().copied().collect())?;
        let ctx = contexts.as_array().iter().copied().collect();
        let obs = Observation::parse(observation)?;
        Ok(Self {
            inner: Walker::grid(grid, ctx, obs, start, seed)?,
        })
    }

    /// A walk in the rooms world.
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (size, corridor_length, object_sets, n_objects, max_attempts, observation, start, seed))]
    fn rooms(
        size: usize,
        corridor_length: usize,
        object_sets: Vec<Vec<PyReadonlyArray2<'_, bool>>>,
        n_objects: usize,
        max_attempts: usize,
        observation: &str,
        start: Option<(usize, usize)>,
        seed: u64,
    ) -> PyResult<Self> {
        let sets = shapes_from_arrays(object_sets)?;
        let spec = RoomsSpec::new(size, corridor_length, sets, n_objects, max_attempts)?;
        let obs = Observation::parse(observation)?;
        Ok(Self {
            inner: Walker::rooms(spec, obs, start, seed)?,
        })
    }

    /// Walk `len(observations)` steps into the given C-contiguous arrays
    /// (`positions` of shape (n, 2)), with the interpreter released.
    fn fill(
        &mut self,
        py: Python<'_>,
        mut observations: PyReadwriteArray1<'_, u16>,
        mut positions: PyReadwriteArray2<'_, i16>,
        mut context: PyReadwriteArray1<'_, i8>,
        mut room_ids: PyReadwriteArray1<'_, i32>,
    ) -> PyResult<()> {
        let out = Outputs {
            observations: observations
                .as_slice_mut()
                .map_err(|_| PyValueError::new_err("observations must be C-contiguous"))?,
            positions: positions
                .as_slice_mut()
                .map_err(|_| PyValueError::new_err("positions must be C-contiguous"))?,
            context: context
                .as_slice_mut()
                .map_err(|_| PyValueError::new_err("context must be C-contiguous"))?,
            room_ids: room_ids
                .as_slice_mut()
                .map_err(|_| PyValueError::new_err("room_ids must be C-contiguous"))?,
        };
        let walker = &mut self.inner;
        py.detach(|| walker.fill(out))?;
        Ok(())
    }

    /// The current cell (row, column).
    fn position(&self) -> (usize, usize) {
        self.inner.position()
    }
}

/// One room of `room_type` furnished with a generator seeded by `seed` (no
/// room-type draw): the whole map's occupancy, bool (H, W).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (size, corridor_length, object_sets, n_objects, max_attempts, room_type, seed))]
fn generate_room<'py>(
    py: Python<'py>,
    size: usize,
    corridor_length: usize,
    object_sets: Vec<Vec<PyReadonlyArray2<'py, bool>>>,
    n_objects: usize,
    max_attempts: usize,
    room_type: usize,
    seed: u64,
) -> PyResult<Bound<'py, PyArray2<bool>>> {
    let sets = shapes_from_arrays(object_sets)?;
    let spec = RoomsSpec::new(size, corridor_length, sets, n_objects, max_attempts)?;
    let occupied = spec.sample_room(room_type, seed)?;
    let grid = Array2::from_shape_vec((spec.height(), spec.width()), occupied)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(grid.into_pyarray(py))
}

/// The first `n` outputs of xoshiro256** seeded with `seed` (golden tests).
#[pyfunction]
fn rng_first_values(py: Python<'_>, seed: u64, n: usize) -> Bound<'_, PyArray1<u64>> {
    let mut rng = Xoshiro256StarStar::seed_from_u64(seed);
    (0..n)
        .map(|_| rng.next_u64())
        .collect::<Vec<_>>()
        .into_pyarray(py)
}

/// Run `$body` with `$slice` bound to the 1-D integer array's data, whatever
/// its integer dtype; anything else is a TypeError.
macro_rules! with_int_slice {
    ($array:expr, $slice:ident => $body:expr) => {{
        let array = $array;
        with_int_slice!(@try array, $slice, $body, u8, u16, u32, u64, i8, i16, i32, i64)
    }};
    (@try $array:ident, $slice:ident, $body:expr, $($t:ty),*) => {{
        $(
            if let Ok(a) = $array.extract::<PyReadonlyArray1<'_, $t>>() {
                let $slice: &[$t] = contiguous(a.as_slice())?;
                return $body;
            }
        )*
        Err(PyTypeError::new_err(
            "expected a 1-D C-contiguous array of an integer dtype",
        ))
    }};
}

fn starts_slice<'a>(
    starts: &'a Option<PyReadonlyArray1<'_, bool>>,
) -> PyResult<Option<&'a [bool]>> {
    starts
        .as_ref()
        .map(|s| contiguous(s.as_slice()))
        .transpose()
}

fn transitions_of<'py, T: Symbol + Send + Sync>(
    py: Python<'py>,
    seq: &[T],
    starts: Option<&[bool]>,
) -> PyResult<NodesAndPairs<'py>> {
    let t = py.detach(|| counting::transitions(seq, starts))?;
    let m = t.pairs.len() / 2;
    let pairs = Array2::from_shape_vec((m, 2), t.pairs)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok((t.nodes.into_pyarray(py), pairs.into_pyarray(py)))
}

/// `(nodes, pairs)`: the transition id of each step and the unique pairs.
#[pyfunction]
#[pyo3(signature = (seq, starts=None))]
fn transitions<'py>(
    py: Python<'py>,
    seq: &Bound<'py, PyAny>,
    starts: Option<PyReadonlyArray1<'py, bool>>,
) -> PyResult<NodesAndPairs<'py>> {
    let starts = starts_slice(&starts)?;
    with_int_slice!(seq, s => transitions_of(py, s, starts))
}

/// The row of `pairs` (m, 2) holding each step's transition, or -1.
#[pyfunction]
#[pyo3(signature = (seq, pairs, starts=None))]
fn lookup_transitions<'py>(
    py: Python<'py>,
    seq: &Bound<'py, PyAny>,
    pairs: PyReadonlyArray2<'py, i64>,
    starts: Option<PyReadonlyArray1<'py, bool>>,
) -> PyResult<Ids<'py>> {
    if pairs.shape()[1] != 2 {
        return Err(PyValueError::new_err(format!(
            "pairs must have shape (m, 2), got {:?}",
            pairs.shape()
        )));
    }
    let pairs = contiguous(pairs.as_slice())?;
    let starts = starts_slice(&starts)?;
    with_int_slice!(seq, s => {
        let nodes = py.detach(|| counting::lookup_transitions(s, pairs, starts))?;
        Ok(nodes.into_pyarray(py))
    })
}

/// `(indptr, indices, data)` of the node -> next node count matrix.
#[pyfunction]
fn transition_counts<'py>(
    py: Python<'py>,
    nodes: PyReadonlyArray1<'py, i64>,
    n_nodes: usize,
) -> PyResult<(Ids<'py>, Ids<'py>, Ids<'py>)> {
    let nodes = contiguous(nodes.as_slice())?;
    let csr = py.detach(|| counting::transition_counts(nodes, n_nodes))?;
    Ok((
        csr.indptr.into_pyarray(py),
        csr.indices.into_pyarray(py),
        csr.data.into_pyarray(py),
    ))
}

/// `(values, starts)` of the maximal runs.
#[pyfunction]
#[pyo3(signature = (seq, starts=None))]
fn run_length<'py>(
    py: Python<'py>,
    seq: &Bound<'py, PyAny>,
    starts: Option<PyReadonlyArray1<'py, bool>>,
) -> PyResult<(Ids<'py>, Ids<'py>)> {
    let starts = starts_slice(&starts)?;
    with_int_slice!(seq, s => {
        let (values, first) = py.detach(|| counting::run_length(s, starts))?;
        Ok((values.into_pyarray(py), first.into_pyarray(py)))
    })
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyWalker>()?;
    m.add_function(wrap_pyfunction!(generate_room, m)?)?;
    m.add_function(wrap_pyfunction!(rng_first_values, m)?)?;
    m.add_function(wrap_pyfunction!(transitions, m)?)?;
    m.add_function(wrap_pyfunction!(lookup_transitions, m)?)?;
    m.add_function(wrap_pyfunction!(transition_counts, m)?)?;
    m.add_function(wrap_pyfunction!(run_length, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
