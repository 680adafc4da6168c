//! The Python face of the core: thin wrappers that convert numpy arrays to
//! slices, release the interpreter around long work (catching any panic) and
//! map each [`CoreError`] variant onto one class of
//! `context_discovery.errors`. No algorithm lives here.

use std::borrow::Cow;

use numpy::ndarray::{Array2, Array3, Dimension, Ix1, Ix2, Ix3, ShapeError};
use numpy::{
    Element, IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray,
    PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3, PyReadwriteArray, PyReadwriteArray1,
    PyReadwriteArray2, PyUntypedArray, PyUntypedArrayMethods,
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

type Ids<'py> = Bound<'py, PyArray1<i64>>;
/// `(seq, times, starts, durations)` of [`chain::next_level`].
type NextLevelArrays<'py> = (
    Ids<'py>,
    Ids<'py>,
    Bound<'py, PyArray1<bool>>,
    Option<Bound<'py, PyArray1<f64>>>,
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

/// `(layout, contexts)` as bool and int8 2-D arrays of equal shape.
fn map_arrays<'py>(
    layout: &Bound<'py, PyAny>,
    contexts: &Bound<'py, PyAny>,
) -> PyResult<(
    PyReadonlyArray2<'py, bool>,
    PyReadonlyArray2<'py, i8>,
    usize,
    usize,
)> {
    let layout = array::<bool, Ix2>(layout, "layout", "a 2-D bool array (True = wall)")?;
    let contexts = array::<i8, Ix2>(contexts, "contexts", "a 2-D int8 array")?;
    let [h, w] = [layout.shape()[0], layout.shape()[1]];
    if contexts.shape() != layout.shape() {
        return Err(WorldError::new_err(format!(
            "contexts must have the layout's shape ({h}, {w}), got ({}, {})",
            contexts.shape()[0],
            contexts.shape()[1]
        )));
    }
    world::check_sides(h, w)?;
    Ok((layout, contexts, h, w))
}

/// The object shapes: a list (per room type) of lists of 2-D bool arrays.
fn shapes_from(object_sets: &Bound<'_, PyAny>) -> PyResult<Vec<Vec<Shape>>> {
    let not_lists = || {
        InvalidTypeError::new_err(format!(
            "object_sets must be a list of lists of 2-D bool arrays, got {}",
            describe(object_sets)
        ))
    };
    let mut sets = Vec::new();
    for (t, set) in object_sets.try_iter().map_err(|_| not_lists())?.enumerate() {
        let mut shapes = Vec::new();
        for (j, a) in set?.try_iter().map_err(|_| not_lists())?.enumerate() {
            let a = array::<bool, Ix2>(&a?, &format!("object_sets[{t}][{j}]"), "a 2-D bool array")?;
            let [h, w] = [a.shape()[0], a.shape()[1]];
            shapes.push(Shape::from_mask(h, w, &row_major(&a))?);
        }
        sets.push(shapes);
    }
    Ok(sets)
}

/// A random walk in a world; `fill` writes the next steps into arrays.
#[pyclass(name = "Walker", module = "context_discovery._native")]
struct PyWalker {
    inner: Walker,
}

#[pymethods]
impl PyWalker {
    /// A walk in a static map: `layout` bool (H, W), True = wall; `contexts`
    /// int8 (H, W) in [-1, 127]; `observation` "neighborhood" or "position";
    /// `start` (row, column) or None for a uniformly drawn free cell.
    #[staticmethod]
    #[pyo3(signature = (layout, contexts, observation, start, seed))]
    fn grid(
        layout: &Bound<'_, PyAny>,
        contexts: &Bound<'_, PyAny>,
        observation: &str,
        start: Option<(usize, usize)>,
        seed: u64,
    ) -> PyResult<Self> {
        let obs = Observation::parse(observation)?;
        let (layout, contexts, h, w) = map_arrays(layout, contexts)?;
        world::ensure_map_fits(h, w)?;
        let mut occupied = alloc::vec_with_capacity(h * w, "the map's occupancy")?;
        occupied.extend_from_slice(&row_major(&layout));
        let mut ctx = alloc::vec_with_capacity(h * w, "the map's contexts")?;
        ctx.extend_from_slice(&row_major(&contexts));
        world::check_contexts(w, &ctx)?;
        let grid = Grid::new(h, w, occupied)?;
        Ok(Self {
            inner: Walker::grid(grid, ctx, obs, start, seed)?,
        })
    }

    /// A walk in the rooms world (see `validate_rooms` for the parameters);
    /// the default start is the first corridor cell.
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (size, corridor_length, object_sets, type_names, n_objects, max_attempts, observation, start, seed))]
    fn rooms(
        size: i64,
        corridor_length: i64,
        object_sets: &Bound<'_, PyAny>,
        type_names: Vec<String>,
        n_objects: i64,
        max_attempts: i64,
        observation: &str,
        start: Option<(usize, usize)>,
        seed: u64,
    ) -> PyResult<Self> {
        let sets = shapes_from(object_sets)?;
        let spec = RoomsSpec::new(
            size,
            corridor_length,
            sets,
            type_names,
            n_objects,
            max_attempts,
        )?;
        let obs = Observation::parse(observation)?;
        Ok(Self {
            inner: Walker::rooms(spec, obs, start, seed)?,
        })
    }

    /// Walk `len(observations)` steps into the given writeable C-contiguous
    /// arrays (observations uint16 (n,), positions int16 (n, 2), context
    /// int8 (n,), room_ids int32 (n,)), with the interpreter released.
    fn fill(
        &mut self,
        py: Python<'_>,
        observations: &Bound<'_, PyAny>,
        positions: &Bound<'_, PyAny>,
        context: &Bound<'_, PyAny>,
        room_ids: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let mut o: PyReadwriteArray1<'_, u16> =
            array_mut::<u16, Ix1>(observations, "observations", "1-D uint16 array")?;
        let mut p: PyReadwriteArray2<'_, i16> =
            array_mut::<i16, Ix2>(positions, "positions", "2-D int16 array")?;
        let mut c: PyReadwriteArray1<'_, i8> =
            array_mut::<i8, Ix1>(context, "context", "1-D int8 array")?;
        let mut r: PyReadwriteArray1<'_, i32> =
            array_mut::<i32, Ix1>(room_ids, "room_ids", "1-D int32 array")?;
        let contiguous =
            |name: &str| InvalidParameterError::new_err(format!("{name} must be C-contiguous"));
        let out = Outputs {
            observations: o.as_slice_mut().map_err(|_| contiguous("observations"))?,
            positions: p.as_slice_mut().map_err(|_| contiguous("positions"))?,
            context: c.as_slice_mut().map_err(|_| contiguous("context"))?,
            room_ids: r.as_slice_mut().map_err(|_| contiguous("room_ids"))?,
        };
        let walker = &mut self.inner;
        detached(py, || walker.fill(out))
    }

    /// The current cell (row, column).
    fn position(&self) -> (usize, usize) {
        self.inner.position()
    }
}

/// Check a static map as `Walker.grid` does, without walking: bool layout
/// and int8 contexts of one shape, sides in [3, MAX_SIDE], walls all around
/// (the first free border cell is named), a free cell, contexts in [-1, 127].
#[pyfunction]
fn validate_grid(layout: &Bound<'_, PyAny>, contexts: &Bound<'_, PyAny>) -> PyResult<()> {
    let (layout, contexts, h, w) = map_arrays(layout, contexts)?;
    Grid::validate(h, w, &row_major(&layout))?;
    world::check_contexts(w, &row_major(&contexts))?;
    Ok(())
}

/// Check the rooms world's parameters as `Walker.rooms` does: size in
/// [7, MAX_SIDE - 64], corridor_length in [1, 64], n_objects in
/// [0, 1000000], max_attempts in [1, 10000000], 1 to 127 room types (one name
/// each), each with a shape, every shape keeping a free cell to every wall.
#[pyfunction]
#[pyo3(signature = (size, corridor_length, object_sets, type_names, n_objects, max_attempts))]
fn validate_rooms(
    size: i64,
    corridor_length: i64,
    object_sets: &Bound<'_, PyAny>,
    type_names: Vec<String>,
    n_objects: i64,
    max_attempts: i64,
) -> PyResult<()> {
    let sets = shapes_from(object_sets)?;
    RoomsSpec::new(
        size,
        corridor_length,
        sets,
        type_names,
        n_objects,
        max_attempts,
    )?;
    Ok(())
}

/// One room of `room_type` furnished with a generator seeded by `seed` (no
/// room-type draw): the whole map's occupancy, bool (H, W).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (size, corridor_length, object_sets, type_names, n_objects, max_attempts, room_type, seed))]
fn generate_room<'py>(
    py: Python<'py>,
    size: i64,
    corridor_length: i64,
    object_sets: &Bound<'py, PyAny>,
    type_names: Vec<String>,
    n_objects: i64,
    max_attempts: i64,
    room_type: usize,
    seed: u64,
) -> PyResult<Bound<'py, PyArray2<bool>>> {
    let sets = shapes_from(object_sets)?;
    let spec = RoomsSpec::new(
        size,
        corridor_length,
        sets,
        type_names,
        n_objects,
        max_attempts,
    )?;
    let occupied = detached(py, || spec.sample_room(room_type, seed))?;
    let grid = Array2::from_shape_vec((spec.height(), spec.width()), occupied)
        .map_err(|e| InternalError::new_err(e.to_string()))?;
    Ok(grid.into_pyarray(py))
}

/// The memory a single allocation may take, in bytes: the least of
/// `MemAvailable`, the room under a cgroup v2 limit and the environment
/// variable `CONTEXT_DISCOVERY_MEMORY_LIMIT`; None when none is known.
#[pyfunction]
fn memory_limit() -> Option<u128> {
    crate::alloc::memory_limit()
}

/// The first `n` outputs of xoshiro256** seeded with `seed` (golden tests).
#[pyfunction]
fn rng_first_values(py: Python<'_>, seed: u64, n: usize) -> PyResult<Bound<'_, PyArray1<u64>>> {
    let mut rng = Xoshiro256StarStar::seed_from_u64(seed);
    let mut values = alloc::vec_with_capacity(n, "the generator's values")?;
    values.extend((0..n).map(|_| rng.next_u64()));
    Ok(values.into_pyarray(py))
}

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
fn transitions<'py>(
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
fn lookup_transitions<'py>(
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
fn transition_counts<'py>(
    py: Python<'py>,
    nodes: &Bound<'py, PyAny>,
    n_nodes: i64,
) -> PyResult<(Ids<'py>, Ids<'py>, Ids<'py>)> {
    let nodes = array::<i64, Ix1>(nodes, "nodes", "a 1-D int64 array")?;
    let nodes = seq_slice(&nodes, "nodes")?;
    let n_nodes = usize::try_from(n_nodes).map_err(|_| {
        InvalidParameterError::new_err(format!("n_nodes must be at least 0, got {n_nodes}"))
    })?;
    let csr = detached(py, || counting::transition_counts(nodes, n_nodes))?;
    Ok((
        csr.indptr.into_pyarray(py),
        csr.indices.into_pyarray(py),
        csr.data.into_pyarray(py),
    ))
}

/// `(codes, counts)`, int64: the distinct `pairs[t] * n_units + units[t]`
/// over the steps with a pair and a unit (both >= 0), increasing.
#[pyfunction]
fn pair_unit_counts<'py>(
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
fn run_length<'py>(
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
fn propagate_labels<'py>(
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

/// The per-level tables of a fitted model: `pairs[l]` int64 (m, 2) and
/// `units[l]` int64 (m,), as arrays (the borrows) to slice.
type Tables<'py> = (
    Vec<PyReadonlyArray2<'py, i64>>,
    Vec<PyReadonlyArray1<'py, i64>>,
);

fn level_tables<'py>(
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
fn transform_levels<'py>(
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
fn context_expected_counts<'py>(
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
fn context_filter<'py>(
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
    let out = detached(py, || sticky::filter(events, chain, q))?;
    Ok((out.labels.into_pyarray(py), out.last.into_pyarray(py)))
}

/// The next level's `(seq, times, starts, durations)` from a level's nodes:
/// `_relabel(_node_stream(nodes, times, starts, collapse, durations), units,
/// collapse)` of `learning/hierarchy.py` (see `rust/chain.rs`).
#[pyfunction]
#[pyo3(signature = (nodes, times, starts, durations, units, collapse))]
fn next_level<'py>(
    py: Python<'py>,
    nodes: &Bound<'py, PyAny>,
    times: &Bound<'py, PyAny>,
    starts: &Bound<'py, PyAny>,
    durations: Option<&Bound<'py, PyAny>>,
    units: &Bound<'py, PyAny>,
    collapse: bool,
) -> PyResult<NextLevelArrays<'py>> {
    let nodes = array::<i64, Ix1>(nodes, "nodes", "a 1-D int64 array")?;
    let times = array::<i64, Ix1>(times, "times", "a 1-D int64 array")?;
    let starts = array::<bool, Ix1>(starts, "starts", "a 1-D bool array")?;
    let durations = durations
        .filter(|d| !d.is_none())
        .map(|d| array::<f64, Ix1>(d, "durations", "a 1-D float64 array or None"))
        .transpose()?;
    let units = array::<i64, Ix1>(units, "units", "a 1-D int64 array")?;
    let (n, t, s, u) = (
        seq_slice(&nodes, "nodes")?,
        seq_slice(&times, "times")?,
        seq_slice(&starts, "starts")?,
        seq_slice(&units, "units")?,
    );
    let d = durations
        .as_ref()
        .map(|d| seq_slice(d, "durations"))
        .transpose()?;
    let next = detached(py, || chain::next_level(n, t, s, d, u, collapse))?;
    Ok((
        next.seq.into_pyarray(py),
        next.times.into_pyarray(py),
        next.starts.into_pyarray(py),
        next.durations.map(|d| d.into_pyarray(py)),
    ))
}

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
struct PyTracker {
    inner: Tracker,
    unit: UnitType,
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
        Ok(Self { inner, unit })
    }

    /// The length of one step's units: the levels, and the context when
    /// there is a context layer.
    #[getter]
    fn n_outputs(slf: &Bound<'_, Self>) -> PyResult<usize> {
        Ok(slf
            .try_borrow()
            .map_err(|_| tracker_in_use())?
            .inner
            .n_outputs())
    }

    /// The units of every level (and the context) after the step
    /// `observation` (a non-negative integer): a new array of shape
    /// (n_outputs,).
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
        let n = this.inner.n_outputs();
        with_unit_type!(this.unit, U => {
            // SAFETY: `update` writes every element before the array is read.
            let out = unsafe { PyArray1::<U>::new(py, n, false) };
            // SAFETY: the array was just created here, so nothing else holds it.
            let slice = unsafe { out.as_slice_mut() }
                .map_err(|e| InternalError::new_err(e.to_string()))?;
            this.inner.update(x, slice)?;
            Ok(out.into_any())
        })
    }

    /// The units of every level (and the context) at each step of
    /// `observations` (a 1-D integer array), shape (n_outputs,
    /// len(observations)), with the interpreter released (Ctrl-C works
    /// between chunks). On any error, Ctrl-C included, the tracker is left
    /// as it was before the call.
    fn update_many<'py>(
        slf: &Bound<'py, Self>,
        observations: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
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
) -> PyResult<Bound<'py, PyAny>> {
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
    let out = Array2::from_shape_vec((tracker.n_outputs(), n), out)
        .map_err(|e| InternalError::new_err(e.to_string()))?;
    Ok(out.into_pyarray(py).into_any())
}

/// A list argument of `fill_many`, one entry per walker.
fn per_walker<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let not_list = || {
        InvalidTypeError::new_err(format!(
            "{name} must be a list (one entry per walker), got {}",
            describe(obj)
        ))
    };
    if obj.cast::<PyUntypedArray>().is_ok() {
        return Err(not_list());
    }
    obj.try_iter().map_err(|_| not_list())?.collect()
}

/// Walk every walker `len(observations[i])` steps into its arrays (as
/// `Walker.fill` does), one walker per native thread up to `n_threads`,
/// with the interpreter released; each walk is exactly the walk its walker
/// makes alone. Ctrl-C is checked every 2**20 steps.
#[pyfunction]
#[pyo3(signature = (walkers, observations, positions, context, room_ids, n_threads))]
fn fill_many(
    py: Python<'_>,
    walkers: &Bound<'_, PyAny>,
    observations: &Bound<'_, PyAny>,
    positions: &Bound<'_, PyAny>,
    context: &Bound<'_, PyAny>,
    room_ids: &Bound<'_, PyAny>,
    n_threads: i64,
) -> PyResult<()> {
    let n_threads = usize::try_from(n_threads)
        .ok()
        .filter(|&t| t >= 1)
        .ok_or_else(|| {
            InvalidParameterError::new_err(format!("n_threads must be at least 1, got {n_threads}"))
        })?;
    let ws = per_walker(walkers, "walkers")?;
    let lists = [
        per_walker(observations, "observations")?,
        per_walker(positions, "positions")?,
        per_walker(context, "context")?,
        per_walker(room_ids, "room_ids")?,
    ];
    for (name, l) in ["observations", "positions", "context", "room_ids"]
        .iter()
        .zip(&lists)
    {
        if l.len() != ws.len() {
            return Err(InvalidParameterError::new_err(format!(
                "{name} has {} entries, walkers has {}",
                l.len(),
                ws.len()
            )));
        }
    }
    let mut refs = Vec::new();
    for (i, w) in ws.iter().enumerate() {
        let w = w.cast::<PyWalker>().map_err(|_| {
            InvalidTypeError::new_err(format!(
                "walkers[{i}] must be a Walker, got {}",
                describe(w)
            ))
        })?;
        refs.push(w.try_borrow_mut().map_err(|_| {
            InvalidParameterError::new_err(format!(
                "walkers[{i}] is already in use (listed twice, or being filled elsewhere)"
            ))
        })?);
    }
    let mut o = Vec::new();
    let mut p = Vec::new();
    let mut c = Vec::new();
    let mut r = Vec::new();
    let entry = |name: &str, i: usize| format!("{name}[{i}]");
    let kind = |what: &str| format!("{what} (not shared with another entry)");
    for (i, ((obs, pos), (ctx, rid))) in lists[0]
        .iter()
        .zip(&lists[1])
        .zip(lists[2].iter().zip(&lists[3]))
        .enumerate()
    {
        o.push(array_mut::<u16, Ix1>(
            obs,
            &entry("observations", i),
            &kind("1-D uint16 array"),
        )?);
        p.push(array_mut::<i16, Ix2>(
            pos,
            &entry("positions", i),
            &kind("2-D int16 array"),
        )?);
        c.push(array_mut::<i8, Ix1>(
            ctx,
            &entry("context", i),
            &kind("1-D int8 array"),
        )?);
        r.push(array_mut::<i32, Ix1>(
            rid,
            &entry("room_ids", i),
            &kind("1-D int32 array"),
        )?);
    }
    let contiguous = |name: &str, i: usize| {
        InvalidParameterError::new_err(format!("{name}[{i}] must be C-contiguous"))
    };
    let mut bufs = Vec::new();
    for (i, (((o, p), c), r)) in o
        .iter_mut()
        .zip(p.iter_mut())
        .zip(c.iter_mut())
        .zip(r.iter_mut())
        .enumerate()
    {
        let o = o
            .as_slice_mut()
            .map_err(|_| contiguous("observations", i))?;
        let p = p.as_slice_mut().map_err(|_| contiguous("positions", i))?;
        let c = c.as_slice_mut().map_err(|_| contiguous("context", i))?;
        let r = r.as_slice_mut().map_err(|_| contiguous("room_ids", i))?;
        let n = o.len();
        if p.len() != 2 * n || c.len() != n || r.len() != n {
            return Err(InvalidParameterError::new_err(format!(
                "walker {i}'s buffers disagree in length: observations {n}, positions {} \
                 (expected {}), context {}, room_ids {}",
                p.len(),
                2 * n,
                c.len(),
                r.len()
            )));
        }
        bufs.push((o, p, c, r));
    }
    let longest = bufs.iter().map(|b| b.0.len()).max().unwrap_or(0);
    for a in (0..longest).step_by(CHUNK_STEPS) {
        let b = a + CHUNK_STEPS;
        let mut jobs: Vec<Job<'_>> = refs
            .iter_mut()
            .zip(bufs.iter_mut())
            .filter(|(_, buf)| buf.0.len() > a)
            .map(|(w, (o, p, c, r))| {
                let e = b.min(o.len());
                Job {
                    walker: &mut w.inner,
                    out: Outputs {
                        observations: &mut o[a..e],
                        positions: &mut p[2 * a..2 * e],
                        context: &mut c[a..e],
                        room_ids: &mut r[a..e],
                    },
                }
            })
            .collect();
        detached(py, || walk::fill_many(&mut jobs, n_threads))?;
        py.check_signals()?;
    }
    Ok(())
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyWalker>()?;
    m.add_class::<PyTracker>()?;
    m.add_function(wrap_pyfunction!(validate_grid, m)?)?;
    m.add_function(wrap_pyfunction!(validate_rooms, m)?)?;
    m.add_function(wrap_pyfunction!(generate_room, m)?)?;
    m.add_function(wrap_pyfunction!(rng_first_values, m)?)?;
    m.add_function(wrap_pyfunction!(memory_limit, m)?)?;
    m.add_function(wrap_pyfunction!(transitions, m)?)?;
    m.add_function(wrap_pyfunction!(lookup_transitions, m)?)?;
    m.add_function(wrap_pyfunction!(transition_counts, m)?)?;
    m.add_function(wrap_pyfunction!(pair_unit_counts, m)?)?;
    m.add_function(wrap_pyfunction!(run_length, m)?)?;
    m.add_function(wrap_pyfunction!(propagate_labels, m)?)?;
    m.add_function(wrap_pyfunction!(transform_levels, m)?)?;
    m.add_function(wrap_pyfunction!(next_level, m)?)?;
    m.add_function(wrap_pyfunction!(fill_many, m)?)?;
    m.add_function(wrap_pyfunction!(context_expected_counts, m)?)?;
    m.add_function(wrap_pyfunction!(context_filter, m)?)?;
    m.add("MAX_SIDE", MAX_SIDE)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
