//! The worlds: the walker (one or many on native threads), map and room
//! checks, one room, the generator's golden values and the memory probe.

use super::*;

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
pub(super) struct PyWalker {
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
pub(super) fn validate_grid(
    layout: &Bound<'_, PyAny>,
    contexts: &Bound<'_, PyAny>,
) -> PyResult<()> {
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
pub(super) fn validate_rooms(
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
pub(super) fn generate_room<'py>(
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
pub(super) fn memory_limit() -> Option<u128> {
    crate::alloc::memory_limit()
}

/// The first `n` outputs of xoshiro256** seeded with `seed` (golden tests).
#[pyfunction]
pub(super) fn rng_first_values(
    py: Python<'_>,
    seed: u64,
    n: usize,
) -> PyResult<Bound<'_, PyArray1<u64>>> {
    let mut rng = Xoshiro256StarStar::seed_from_u64(seed);
    let mut values = alloc::vec_with_capacity(n, "the generator's values")?;
    values.extend((0..n).map(|_| rng.next_u64()));
    Ok(values.into_pyarray(py))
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
pub(super) fn fill_many(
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
