//! The Python module `cellcast_core`: the only bridge between the core and its callers
//! (the Blender add-on, the benchmarks, users' scripts). Input arrays are checked here
//! for shape and kind; everything else is checked by the core, and every error reaches
//! Python as a `ValueError` naming the problem. Rendering releases the GIL.

use crate::{
    render_sampled, surface_depth as surface_depth_core, watch, Camera, CellInput, CellType,
    FlatCells, InputError, Integration, Interpolation, Lens, Mesh, MeshOptions, Method,
    MethodCache, Plane, PointInput, Progress, Projection, Reach, RenderOptions, RenderStats,
    Sampled, Sampling, ScalarInput, ScalarScale, SceneVolume, StopDepth, Surfaces,
    TransferFunction, View, Whole,
};
use numpy::prelude::*;
use numpy::{PyArray1, PyReadonlyArrayDyn};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList};

fn value_error(e: InputError) -> PyErr {
    PyValueError::new_err(e.0)
}

/// A contiguous copy of `obj` as `dtype` ("float64" or "int64"), refusing arrays whose
/// kind is not one of `kinds` (numpy dtype kinds) instead of silently casting them.
fn numeric<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    dtype: &str,
    kinds: &str,
    what: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let np = obj.py().import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj,))
        .map_err(|e| PyValueError::new_err(format!("{name} must be {what}: {e}")))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if !kinds.contains(kind.as_str()) {
        let dt = arr.getattr("dtype")?.str()?.to_string();
        return Err(PyValueError::new_err(format!(
            "{name} must be {what}, got dtype {dt}"
        )));
    }
    np.call_method1("ascontiguousarray", (arr, dtype))
}

fn floats<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    numeric(obj, name, "float64", "fiub", "an array of numbers")?.extract()
}

fn ints<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<PyReadonlyArrayDyn<'py, i64>> {
    numeric(obj, name, "int64", "iub", "an array of integers")?.extract()
}

fn slice<'a, T: numpy::Element>(a: &'a PyReadonlyArrayDyn<'_, T>) -> PyResult<&'a [T]> {
    a.as_slice()
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// A caller's numpy array read in place by a mesh (issue #14). Holding it keeps the
/// memory alive, and the array is marked read-only while it is held (`adopt`), so that it
/// can be neither written nor resized through it; dropping it (with the mesh, a failed
/// build, or a connectivity copied to mirror cells) makes it writeable again.
struct CallerArray<T> {
    array: Py<PyAny>,
    /// The array `array` reshapes, if it is a view (`sole_array`): read-only with it.
    base: Option<Py<PyAny>>,
    data: *const T,
    len: usize,
}

// The mesh only reads the array, and nothing writes it while the mesh holds it.
unsafe impl<T> Send for CallerArray<T> {}
unsafe impl<T> Sync for CallerArray<T> {}

impl<T> std::ops::Deref for CallerArray<T> {
    type Target = [T];

    fn deref(&self) -> &[T] {
        // `data` and `len` are those of the array `self.array` keeps alive (`adopt`).
        unsafe { std::slice::from_raw_parts(self.data, self.len) }
    }
}

impl<T> Drop for CallerArray<T> {
    fn drop(&mut self) {
        // `adopt` took only writeable arrays. A failure here leaves it read-only, nothing
        // worse. The mesh may go while an exception is on its way (a render that raised, its
        // mesh a temporary): that exception is kept aside, not lost to these calls.
        Python::attach(|py| {
            let pending = PyErr::take(py);
            // The base first: numpy refuses a writeable view of a read-only base.
            for array in self.base.iter().chain([&self.array]) {
                let _ = array
                    .bind(py)
                    .getattr("flags")
                    .and_then(|f| f.setattr("writeable", true));
            }
            if let Some(e) = pending {
                e.restore(py);
            }
        });
    }
}

/// Points adopted as the core's `[x, y, z]` triples.
struct CallerPoints(CallerArray<f64>);

impl std::ops::Deref for CallerPoints {
    type Target = [[f64; 3]];

    fn deref(&self) -> &[[f64; 3]] {
        self.0.as_chunks::<3>().0
    }
}

/// Whether a numpy array `obj` holds memory no other array of the caller's writes into:
/// it owns it, or its base is no numpy array (memory handed to numpy, as `read_vtk` hands
/// over its vectors: vtk_files/python.rs).
fn owns_memory(obj: &Bound<'_, PyAny>, ndarray: &Bound<'_, PyAny>) -> PyResult<bool> {
    Ok(obj
        .getattr("flags")?
        .getattr("owndata")?
        .extract::<bool>()?
        || !obj.getattr("base")?.is_instance(ndarray)?)
}

/// Whether `obj` is the one array over its memory (`owns_memory`): Ok(None); or a
/// reshape of the whole of a writeable array over memory handed to numpy (not numpy's own),
/// `Ok(Some(that array))`, made read-only with it (VolumeData's (M, 4) tetrahedra of
/// read_vtk's flat connectivity); Err(()) for any other view (of a caller's own array,
/// whose other views might write it).
fn sole_array<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Result<Option<Bound<'py, PyAny>>, ()>> {
    let ndarray = obj.py().import("numpy")?.getattr("ndarray")?;
    if owns_memory(obj, &ndarray)? {
        return Ok(Ok(None));
    }
    let base = obj.getattr("base")?;
    let address = |a: &Bound<'_, PyAny>| -> PyResult<(usize, usize)> {
        Ok((
            a.getattr("ctypes")?.getattr("data")?.extract()?,
            a.getattr("nbytes")?.extract()?,
        ))
    };
    let flags = base.getattr("flags")?;
    let handed_over = base.is_instance(&ndarray)?
        && !flags.getattr("owndata")?.extract::<bool>()?
        && !base.getattr("base")?.is_instance(&ndarray)?;
    let whole = handed_over
        && flags.getattr("c_contiguous")?.extract::<bool>()?
        && flags.getattr("writeable")?.extract::<bool>()?
        && address(&base)? == address(obj)?;
    Ok(if whole { Ok(Some(base)) } else { Err(()) })
}

/// `obj` itself, read in place as `T`s, if it is a numpy array of `dtype` (native byte
/// order), C-contiguous, aligned, the one array over its memory (so no other array of the
/// caller's own writes into it: `sole_array`) and of a shape `shape_ok` accepts; `None` to
/// convert it instead.
fn adopt<T: numpy::Element>(
    obj: &Bound<'_, PyAny>,
    dtype: &str,
    shape_ok: impl Fn(&[usize]) -> bool,
) -> PyResult<Option<CallerArray<T>>> {
    let np = obj.py().import("numpy")?;
    if !obj.is_instance(&np.getattr("ndarray")?)?
        || !obj
            .getattr("dtype")?
            .eq(np.getattr("dtype")?.call1((dtype,))?)?
    {
        return Ok(None);
    }
    let flags = obj.getattr("flags")?;
    for flag in ["c_contiguous", "aligned", "writeable"] {
        if !flags.getattr(flag)?.extract::<bool>()? {
            return Ok(None);
        }
    }
    let Ok(base) = sole_array(obj)? else {
        return Ok(None);
    };
    let arr: PyReadonlyArrayDyn<'_, T> = obj.extract()?;
    if !shape_ok(arr.shape()) {
        return Ok(None);
    }
    let (data, len) = (slice(&arr)?.as_ptr(), arr.len());
    drop(arr);
    flags.setattr("writeable", false)?;
    if let Some(base) = &base {
        base.getattr("flags")?.setattr("writeable", false)?;
    }
    Ok(Some(CallerArray {
        array: obj.clone().unbind(),
        base: base.map(Bound::unbind),
        data,
        len,
    }))
}

/// The caller's one-type connectivity read in place: uint32 as it is, int32 when no index
/// is negative (the same bits as uint32 then; a negative one goes the int64 way, for the
/// error that names it).
fn adopt_cells(
    cells: &Bound<'_, PyAny>,
    uniform_kind: &dyn Fn(&[usize]) -> Option<CellType>,
) -> PyResult<Option<(CellType, crate::Adopted<u32>)>> {
    let kind = |a: &Bound<'_, PyAny>| -> PyResult<Option<CellType>> {
        Ok(uniform_kind(&a.getattr("shape")?.extract::<Vec<usize>>()?))
    };
    if let Some(a) = adopt::<u32>(cells, "uint32", |s| uniform_kind(s).is_some())? {
        return Ok(kind(cells)?.map(|k| (k, Box::new(a) as crate::Adopted<u32>)));
    }
    if let Some(a) = adopt::<i32>(cells, "int32", |s| uniform_kind(s).is_some())? {
        if a.iter().any(|&v| v < 0) {
            return Ok(None);
        }
        // i32 and u32 have one size and alignment, and a non-negative i32 is the same u32.
        // The array moves to the u32 view without a drop in between (which would make it
        // writeable).
        let a = std::mem::ManuallyDrop::new(a);
        let array = unsafe { std::ptr::read(&a.array) };
        let base = unsafe { std::ptr::read(&a.base) };
        let a = CallerArray {
            array,
            base,
            data: a.data as *const u32,
            len: a.len,
        };
        return Ok(kind(cells)?.map(|k| (k, Box::new(a) as crate::Adopted<u32>)));
    }
    Ok(None)
}

/// An unstructured volume grid ready to render: `Points_VEC`, `Cells_VEC`, `Use_Set`,
/// face neighbours and external faces, plus ME's `Faces_VEC` once an ME render needs it.
#[pyclass(name = "Mesh", module = "cellcast_core", frozen)]
struct PyMesh {
    mesh: Mesh,
    cache: MethodCache,
}

#[pymethods]
impl PyMesh {
    #[new]
    #[pyo3(signature = (points, cells, cell_types=None, offsets=None, point_scalars=None, cell_scalars=None, flat_cells="error", memory_budget=None, views=None, whole=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        points: &Bound<'_, PyAny>,
        cells: &Bound<'_, PyAny>,
        cell_types: Option<&Bound<'_, PyAny>>,
        offsets: Option<&Bound<'_, PyAny>>,
        point_scalars: Option<&Bound<'_, PyAny>>,
        cell_scalars: Option<&Bound<'_, PyAny>>,
        flat_cells: &str,
        memory_budget: Option<u64>,
        views: Option<&Bound<'_, PyAny>>,
        whole: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyMesh> {
        let views = views.map(mesh_views).transpose()?.unwrap_or_default();
        let whole = whole.map(read_whole).transpose()?;
        let flat = match flat_cells {
            "error" => FlatCells::Error,
            "keep" => FlatCells::Keep,
            other => {
                return Err(PyValueError::new_err(format!(
                    "flat_cells must be \"error\" or \"keep\", got {other:?}"
                )))
            }
        };
        let pts;
        let point_input = match adopt::<f64>(points, "float64", |s| matches!(s, [_, 3]))? {
            Some(a) => PointInput::Adopted(Box::new(CallerPoints(a))),
            None => {
                pts = floats(points, "points")?;
                if pts.ndim() != 2 || pts.shape()[1] != 3 {
                    return Err(PyValueError::new_err(format!(
                        "points must have shape (N, 3), got {:?}",
                        pts.shape()
                    )));
                }
                PointInput::Flat(slice(&pts)?)
            }
        };
        let uniform_kind = |shape: &[usize]| match shape {
            [_, 4] => Some(CellType::Tetra),
            [_, 8] => Some(CellType::Hexahedron),
            _ => None,
        };
        let adopted_cells = match cell_types {
            Some(_) => None,
            None => adopt_cells(cells, &uniform_kind)?,
        };
        let conn;
        let types;
        let offs;
        let derived_offsets: Vec<i64>;
        let cell_input = match adopted_cells {
            Some((kind, conn)) => CellInput::Adopted { kind, conn },
            None => {
                conn = ints(cells, "cells")?;
                types = cell_types.map(|t| ints(t, "cell_types")).transpose()?;
                offs = offsets.map(|o| ints(o, "offsets")).transpose()?;
                match &types {
                    None => {
                        let Some(kind) = uniform_kind(conn.shape()) else {
                            return Err(PyValueError::new_err(format!(
                                "cells must have shape (M, 4) for tetrahedra or (M, 8) for hexahedra, or come with cell_types and offsets; got {:?}",
                                conn.shape()
                            )));
                        };
                        CellInput::Uniform {
                            kind,
                            conn: slice(&conn)?,
                        }
                    }
                    Some(types) => {
                        if types.ndim() != 1 {
                            return Err(PyValueError::new_err(
                                "cell_types must be one-dimensional",
                            ));
                        }
                        let offsets = match (&offs, conn.shape()) {
                            (Some(o), _) => slice(o)?,
                            (None, [m, k]) if *m == types.len() => {
                                derived_offsets = (0..=*m as i64).map(|i| i * *k as i64).collect();
                                &derived_offsets
                            }
                            _ => {
                                return Err(PyValueError::new_err(
                                    "cells given as a flat list need offsets (M + 1 entries)",
                                ))
                            }
                        };
                        CellInput::Mixed {
                            conn: slice(&conn)?,
                            types: slice(types)?,
                            offsets,
                        }
                    }
                }
            }
        };
        if point_scalars.is_some() && cell_scalars.is_some() {
            return Err(PyValueError::new_err(
                "give point_scalars or cell_scalars, not both",
            ));
        }
        let field;
        let scalars = match (point_scalars, cell_scalars) {
            (Some(s), _) | (_, Some(s)) => {
                let per_point = point_scalars.is_some();
                match adopt::<f32>(s, "float32", |_| true)? {
                    Some(a) if per_point => ScalarInput::AdoptedPoint(Box::new(a)),
                    Some(a) => ScalarInput::AdoptedCell(Box::new(a)),
                    None => {
                        field = floats(
                            s,
                            if per_point {
                                "point_scalars"
                            } else {
                                "cell_scalars"
                            },
                        )?;
                        if per_point {
                            ScalarInput::Point(slice(&field)?)
                        } else {
                            ScalarInput::Cell(slice(&field)?)
                        }
                    }
                }
            }
            (None, None) => ScalarInput::None,
        };
        let options = MeshOptions {
            flat_cells: flat,
            memory_budget: memory_budget.unwrap_or_else(MeshOptions::default_budget),
            views,
            whole,
        };
        let mesh = py
            .detach(|| Mesh::build(point_input, cell_input, scalars, &options))
            .map_err(value_error)?;
        Ok(PyMesh {
            mesh,
            cache: MethodCache::default(),
        })
    }

    /// Counts and the exact bytes of every structure built so far.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = &self.mesh;
        let d = PyDict::new(py);
        d.set_item("vertices", m.points.len())?;
        d.set_item("cells", m.cells.len())?;
        d.set_item("cells_given", m.cells_given)?;
        d.set_item("faces", m.face_count())?;
        d.set_item("triangles", m.triangle_count())?;
        d.set_item("boundary_faces", m.boundary_faces.len())?;
        let by_type = PyDict::new(py);
        for (kind, n) in m.cells_by_type() {
            by_type.set_item(kind.name(), n)?;
        }
        d.set_item("cells_by_type", by_type)?;
        d.set_item("inverted_cells", m.inverted_cells)?;
        d.set_item("folded_cells", m.folded_cells)?;
        d.set_item("flat_cells", m.flat_cells)?;
        d.set_item("nonfinite_scalars", m.nonfinite_scalars)?;
        d.set_item("non_manifold_faces", m.face_neighbors.non_manifold)?;
        d.set_item("build_s", m.build_s)?;
        d.set_item("adopted", m.adopted())?;
        let bytes = PyDict::new(py);
        for (name, n) in m.bytes().into_iter().chain(self.cache.bytes()) {
            bytes.set_item(name, n)?;
        }
        d.set_item("bytes", bytes)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "<cellcast_core.Mesh: {} vertices, {} cells>",
            self.mesh.points.len(),
            self.mesh.cells.len()
        )
    }
}

/// A perspective or orthographic camera in Blender's convention (looking down local -Z).
#[pyclass(name = "Camera", module = "cellcast_core", frozen)]
struct PyCamera {
    camera: Camera,
}

#[pymethods]
impl PyCamera {
    #[new]
    #[pyo3(signature = (cam_to_world, projection, width, height, frame, region=None, clip=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        cam_to_world: &Bound<'_, PyAny>,
        projection: &str,
        width: i64,
        height: i64,
        frame: (f64, f64, f64, f64),
        region: Option<(i64, i64, i64, i64)>,
        clip: Option<(f64, f64)>,
    ) -> PyResult<PyCamera> {
        let matrix = matrix4(cam_to_world, "cam_to_world")?;
        let projection = match projection {
            "perspective" => Projection::Perspective,
            "orthographic" => Projection::Orthographic,
            other => {
                return Err(PyValueError::new_err(format!(
                    "projection must be \"perspective\" or \"orthographic\", got {other:?}"
                )))
            }
        };
        let dim = |x: i64, name: &str| -> PyResult<u32> {
            u32::try_from(x).map_err(|_| {
                PyValueError::new_err(format!(
                    "{name} must be a pixel count from 0 to 2^32, got {x}"
                ))
            })
        };
        let region = match region {
            Some((x0, y0, x1, y1)) => Some([
                dim(x0, "region")?,
                dim(y0, "region")?,
                dim(x1, "region")?,
                dim(y1, "region")?,
            ]),
            None => None,
        };
        let camera = Camera::new(
            matrix,
            projection,
            dim(width, "width")?,
            dim(height, "height")?,
            [frame.0, frame.1, frame.2, frame.3],
            region,
            clip,
        )
        .map_err(value_error)?;
        Ok(PyCamera { camera })
    }

    /// (width, height) of the rendered region.
    #[getter]
    fn size(&self) -> (usize, usize) {
        self.camera.region_size()
    }
}

/// An RGBA table over a scalar range; alpha times density is extinction per unit length.
#[pyclass(name = "TransferFunction", module = "cellcast_core", frozen)]
struct PyTransferFunction {
    tf: TransferFunction,
}

#[pymethods]
impl PyTransferFunction {
    #[new]
    #[pyo3(signature = (table, scalar_range, density=1.0, scale="linear"))]
    fn new(
        table: &Bound<'_, PyAny>,
        scalar_range: (f64, f64),
        density: f64,
        scale: &str,
    ) -> PyResult<PyTransferFunction> {
        let scale = ScalarScale::parse(scale).map_err(value_error)?;
        let t = floats(table, "table")?;
        if t.ndim() != 2 || t.shape()[1] != 4 {
            return Err(PyValueError::new_err(format!(
                "table must have shape (K, 4) of RGBA rows, got {:?}",
                t.shape()
            )));
        }
        let rows: Vec<[f64; 4]> = slice(&t)?
            .chunks_exact(4)
            .map(|r| [r[0], r[1], r[2], r[3]])
            .collect();
        let tf = TransferFunction::with_scale(&rows, scalar_range, density, scale)
            .map_err(value_error)?;
        Ok(PyTransferFunction { tf })
    }
}

/// The image of a render (rows top to bottom) and its statistics.
#[pyclass(name = "RenderResult", module = "cellcast_core", frozen)]
struct RenderResult {
    #[pyo3(get)]
    rgba: Py<PyAny>,
    #[pyo3(get)]
    depth: Py<PyAny>,
    #[pyo3(get)]
    cells: Py<PyAny>,
    #[pyo3(get)]
    failed: Py<PyAny>,
    /// Per pixel: the samples its estimate has, and how many of them were lost.
    #[pyo3(get)]
    samples: Py<PyAny>,
    #[pyo3(get)]
    failed_samples: Py<PyAny>,
    #[pyo3(get)]
    stats: Py<PyDict>,
}

fn stats_dict<'py>(py: Python<'py>, s: &RenderStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("method", s.method)?;
    d.set_item("integration", s.integration.name())?;
    d.set_item("interpolation", s.interpolation.name())?;
    d.set_item("threads", s.threads)?;
    d.set_item("build_s", s.build_s)?;
    d.set_item("render_s", s.render_s)?;
    d.set_item("rays", s.rays)?;
    d.set_item("cancelled", s.cancelled)?;
    counts(
        &d,
        s.cell_steps,
        s.degenerate_events,
        s.failed_pixels,
        s.faces_created,
        &s.bytes,
        s.bytes_total(),
    )?;
    let volumes = PyList::empty(py);
    for v in &s.volumes {
        let vd = PyDict::new(py);
        vd.set_item("build_s", v.build_s)?;
        vd.set_item("cells", v.cells)?;
        vd.set_item("cells_given", v.cells_given)?;
        counts(
            &vd,
            v.cell_steps,
            v.degenerate_events,
            v.failed_pixels,
            v.faces_created,
            &v.bytes,
            v.bytes_total(),
        )?;
        volumes.append(vd)?;
    }
    d.set_item("volumes", volumes)?;
    Ok(d)
}

/// The counts and bytes a render's statistics and each volume's share have alike.
fn counts(
    d: &Bound<'_, PyDict>,
    cell_steps: u64,
    degenerate_events: u64,
    failed_pixels: u64,
    faces_created: Option<usize>,
    bytes: &[(&str, usize)],
    bytes_total: usize,
) -> PyResult<()> {
    d.set_item("cell_steps", cell_steps)?;
    d.set_item("degenerate_events", degenerate_events)?;
    d.set_item("failed_pixels", failed_pixels)?;
    if let Some(n) = faces_created {
        d.set_item("faces_created", n)?;
    }
    let by_name = PyDict::new(d.py());
    for (name, n) in bytes {
        by_name.set_item(name, n)?;
    }
    d.set_item("bytes", by_name)?;
    d.set_item("bytes_total", bytes_total)
}

fn result_object(py: Python<'_>, sampled: Sampled) -> PyResult<RenderResult> {
    let Sampled {
        image,
        stats,
        samples,
        failed_samples,
    } = sampled;
    let (w, h) = (image.width, image.height);
    let stats = &stats;
    Ok(RenderResult {
        rgba: PyArray1::from_vec(py, image.rgba)
            .reshape([h, w, 4])?
            .into_any()
            .unbind(),
        depth: PyArray1::from_vec(py, image.depth)
            .reshape([h, w])?
            .into_any()
            .unbind(),
        cells: PyArray1::from_vec(py, image.cells)
            .reshape([h, w])?
            .into_any()
            .unbind(),
        failed: PyArray1::from_vec(py, image.failed)
            .reshape([h, w])?
            .into_any()
            .unbind(),
        samples: PyArray1::from_vec(py, samples)
            .reshape([h, w])?
            .into_any()
            .unbind(),
        failed_samples: PyArray1::from_vec(py, failed_samples)
            .reshape([h, w])?
            .into_any()
            .unbind(),
        stats: stats_dict(py, stats)?.unbind(),
    })
}

/// The options every render takes, checked.
/// `interpolation` None is the method's own default (`Method::default_interpolation`).
fn render_options(
    method: &str,
    threads: usize,
    opacity_threshold: f64,
    integration: &str,
    interpolation: Option<&str>,
) -> PyResult<RenderOptions> {
    let method = Method::parse(method).map_err(value_error)?;
    Ok(RenderOptions {
        method,
        integration: Integration::parse(integration).map_err(value_error)?,
        interpolation: interpolation
            .map_or(Ok(method.default_interpolation()), Interpolation::parse)
            .map_err(value_error)?,
        threads,
        opacity_threshold,
    })
}

/// `stop_depth` as the core takes it: None, or an (H, W) float32 array of the camera's
/// region (checked again by the core: no NaN, nothing negative).
fn stop_depth(obj: Option<&Bound<'_, PyAny>>, camera: &Camera) -> PyResult<Option<StopDepth>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let (w, h) = camera.region_size();
    let np = obj.py().import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj,))
        .map_err(|e| PyValueError::new_err(format!("stop_depth must be an array: {e}")))?;
    let dtype = arr.getattr("dtype")?.str()?.to_string();
    if dtype != "float32" {
        return Err(PyValueError::new_err(format!(
            "stop_depth must be a float32 array, got dtype {dtype}"
        )));
    }
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    if shape != [h, w] {
        return Err(PyValueError::new_err(format!(
            "stop_depth must have the shape ({h}, {w}) of the camera's region, got {shape:?}"
        )));
    }
    let arr: PyReadonlyArrayDyn<'_, f32> =
        np.call_method1("ascontiguousarray", (arr,))?.extract()?;
    StopDepth::new(w, h, slice(&arr)?.to_vec())
        .map(Some)
        .map_err(value_error)
}

/// Runs a render of `volumes` off the GIL, reporting to `progress` (see `render`).
fn run_render(
    py: Python<'_>,
    volumes: &[SceneVolume<'_>],
    camera: &Camera,
    opts: &RenderOptions,
    surfaces: Surfaces<'_>,
    sampling: &Sampling,
    progress: Option<Py<PyAny>>,
) -> PyResult<RenderResult> {
    let state = Progress::default();
    let mut callback_error: Option<PyErr> = None;
    // The callable's answer: keep going unless it returns False or raises.
    let report = |fraction: f64| {
        let Some(cb) = &progress else { return true };
        match Python::attach(|py| {
            cb.call1(py, (fraction,))
                .map(|r| !r.bind(py).is(&*PyBool::new(py, false)))
        }) {
            Ok(keep_going) => keep_going,
            Err(e) => {
                callback_error = Some(e);
                false
            }
        }
    };
    let outcome = py.detach(|| {
        watch(
            &state,
            || render_sampled(volumes, camera, opts, surfaces, sampling, &state),
            report,
        )
    });
    if let Some(e) = callback_error {
        return Err(e);
    }
    let sampled = outcome
        .map_err(|_| {
            PyRuntimeError::new_err(
                "cellcast_core: the render stopped on an internal error (please report it)",
            )
        })?
        .map_err(value_error)?;
    if let Some(cb) = &progress {
        if !sampled.stats.cancelled {
            cb.call1(py, (1.0,))?;
        }
    }
    result_object(py, sampled)
}

/// Renders `mesh` seen by `camera` through `tf`.
///
/// `progress(fraction)` is called from this thread while the render runs on others;
/// returning False (or raising) cancels it: the result then has `stats["cancelled"]`
/// and transparent unfinished tiles (an exception raised by `progress` is re-raised).
/// `stop_depth`: None or an (H, W) float32 array, per pixel the camera-space depth of an
/// opaque surface (+inf where none): the volume is integrated up to it.
#[pyfunction]
#[pyo3(signature = (mesh, camera, tf, method="eme", threads=0, progress=None, opacity_threshold=0.99, integration=Integration::DEFAULT.name(), interpolation=None, stop_depth=None))]
#[allow(clippy::too_many_arguments)]
fn render(
    py: Python<'_>,
    mesh: &PyMesh,
    camera: &PyCamera,
    tf: &PyTransferFunction,
    method: &str,
    threads: usize,
    progress: Option<Py<PyAny>>,
    opacity_threshold: f64,
    integration: &str,
    interpolation: Option<&str>,
    stop_depth: Option<&Bound<'_, PyAny>>,
) -> PyResult<RenderResult> {
    let opts = render_options(
        method,
        threads,
        opacity_threshold,
        integration,
        interpolation,
    )?;
    let stop = self::stop_depth(stop_depth, &camera.camera)?;
    let volume = SceneVolume {
        mesh: &mesh.mesh,
        cache: &mesh.cache,
        tf: &tf.tf,
        mesh_to_world: None,
        clip: &[],
        shade_cut_face: false,
    };
    let surfaces = stop.as_ref().map_or(Surfaces::None, Surfaces::Depth);
    run_render(
        py,
        &[volume],
        &camera.camera,
        &opts,
        surfaces,
        &Sampling::CENTRE,
        progress,
    )
}

/// One entry of `volumes`: (mesh, transfer function, mesh_to_world as rows, clip planes,
/// whether their cut faces are shaded).
type VolumeEntry<'py> = (
    PyRef<'py, PyMesh>,
    PyRef<'py, PyTransferFunction>,
    [[f64; 4]; 4],
    Vec<Plane>,
    bool,
);

fn volume_entry<'py>(i: usize, item: &Bound<'py, PyAny>) -> PyResult<VolumeEntry<'py>> {
    let triple = || {
        PyValueError::new_err(format!(
            "volumes[{i}] must be a (mesh, transfer_function, mesh_to_world) triple, or with clip_planes a fourth (and shade_cut_face a fifth), got {}",
            describe(item)
        ))
    };
    let is_sequence =
        item.is_instance_of::<pyo3::types::PyTuple>() || item.is_instance_of::<PyList>();
    if !is_sequence || !(3..=5).contains(&item.len()?) {
        return Err(triple());
    }
    let mesh = item.get_item(0)?;
    let mesh = mesh.extract::<PyRef<'py, PyMesh>>().map_err(|_| {
        PyTypeError::new_err(format!(
            "volumes[{i}][0] must be a cellcast_core.Mesh, got {}",
            describe(&mesh)
        ))
    })?;
    let tf = item.get_item(1)?;
    let tf = tf
        .extract::<PyRef<'py, PyTransferFunction>>()
        .map_err(|_| {
            PyTypeError::new_err(format!(
                "volumes[{i}][1] must be a cellcast_core.TransferFunction, got {}",
                describe(&tf)
            ))
        })?;
    let mesh_to_world = matrix4(
        &item.get_item(2)?,
        &format!("volumes[{i}][2] (mesh_to_world)"),
    )?;
    let clip = if item.len()? >= 4 {
        clip_planes(&item.get_item(3)?, i)?
    } else {
        Vec::new()
    };
    let shade_cut_face = if item.len()? == 5 {
        let flag = item.get_item(4)?;
        flag.extract::<bool>().map_err(|_| {
            PyTypeError::new_err(format!(
                "volumes[{i}][4] (shade_cut_face) must be True or False, got {}",
                describe(&flag)
            ))
        })?
    } else {
        false
    };
    Ok((mesh, tf, mesh_to_world, clip, shade_cut_face))
}

/// The views in the mesh's space of `Mesh(views=...)`: each entry a Camera (already in
/// the mesh's space), a (Camera, mesh_to_world) pair, as the mesh will be rendered, or a
/// (Camera, mesh_to_world, sampling) triple for a render of several samples per pixel or
/// with a lens: `sampling` a dict of render_scene's keywords samples, filter_size,
/// adaptive and lens.
fn mesh_views(views: &Bound<'_, PyAny>) -> PyResult<Vec<View>> {
    let mut out = Vec::new();
    for (i, item) in views.try_iter()?.enumerate() {
        let item = item?;
        let name = format!("views[{i}]");
        if let Ok(camera) = item.extract::<PyRef<'_, PyCamera>>() {
            out.push(View::centre(camera.camera));
            continue;
        }
        let len = (item.is_instance_of::<pyo3::types::PyTuple>()
            || item.is_instance_of::<PyList>())
        .then(|| item.len().ok())
        .flatten()
        .filter(|n| (2..=3).contains(n));
        let camera = len
            .and_then(|_| item.get_item(0).ok())
            .and_then(|c| c.extract::<PyRef<'_, PyCamera>>().ok())
            .ok_or_else(|| {
                PyTypeError::new_err(format!(
                    "{name} must be a cellcast_core.Camera, a (Camera, mesh_to_world) pair or a (Camera, mesh_to_world, sampling) triple, got {}",
                    describe(&item)
                ))
            })?;
        let m = matrix4(&item.get_item(1)?, &format!("{name}[1] (mesh_to_world)"))?;
        let reach = match len {
            Some(3) => view_sampling(&item.get_item(2)?, &format!("{name}[2] (sampling)"))?.reach(),
            _ => Reach::CENTRE,
        };
        let camera = camera
            .camera
            .in_mesh_space(m)
            .map_err(|e| PyValueError::new_err(format!("{name}: {}", e.0)))?;
        out.push(View { camera, reach });
    }
    Ok(out)
}

/// A view's sampling from its dict of render_scene's keywords (samples, filter_size,
/// adaptive, lens; each as render_scene defaults it), checked as render_scene checks it.
fn view_sampling(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Sampling> {
    let d = obj.cast::<PyDict>().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name} must be a dict of render_scene's samples, filter_size, adaptive and lens, got {}",
            describe(obj)
        ))
    })?;
    let mut sampling = Sampling::CENTRE;
    for (key, value) in d.iter() {
        let key: String = key.extract()?;
        let wrong = |what: &str| {
            PyValueError::new_err(format!(
                "{name}[{key:?}] must be {what}, got {}",
                describe(&value)
            ))
        };
        match key.as_str() {
            "samples" => sampling.samples = value.extract().map_err(|_| wrong("a whole number"))?,
            "filter_size" => {
                sampling.filter_size = value.extract().map_err(|_| wrong("a number"))?
            }
            "adaptive" => {
                sampling.adaptive = value.extract().map_err(|_| wrong("True or False"))?
            }
            "lens" if value.is_none() => sampling.lens = None,
            "lens" => {
                sampling.lens = Some(lens_of(
                    value.cast::<PyDict>().map_err(|_| wrong("a dict"))?,
                )?)
            }
            _ => {
                return Err(PyValueError::new_err(format!(
                    "{name} has an unknown key {key:?} (samples, filter_size, adaptive, lens)"
                )))
            }
        }
    }
    sampling
        .check()
        .map_err(|e| PyValueError::new_err(format!("{name}: {}", e.0)))?;
    Ok(sampling)
}

/// Reads a legacy (.vtk) or XML (.vtu, .vts, .vtr, .vti, .pvtu, .pvts, .pvtr, .pvti) VTK
/// file: a dict with "points" (N, 3) (float32 where the file stores Float32, else
/// float64); for unstructured grids "connectivity" (uint32 where every index fits, else
/// int64), "offsets" int64 (M + 1, from 0), "types" uint8 (VTK cell types) and
/// "cell_size" (the vertex count of every cell when all have the same, else None); for
/// structured ones "dims" (ni, nj, nk), points and cells i fastest; "point_data" and
/// "cell_data" {name: float32 (stored Float32) or float64 array, (N,) or (N, components)};
/// "notes", what was skipped. Arrays `Mesh` adopts in place (docs/CORE_API.md).
/// With `views` (as `Mesh`'s), the unstructured cells no view reaches are dropped as they
/// are read, and the points no kept cell uses: "whole" is then {"cells": M, "bounds":
/// ((x, y, z), (x, y, z)), "types": uint8 array of every cell's type} of the file, for
/// `Mesh(whole=...)` (else None).
/// The file is read with the GIL released; one that cannot be read raises ValueError
/// naming it and the problem.
#[pyfunction]
#[pyo3(signature = (path, views=None))]
fn read_vtk<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    views: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let views = views.map(mesh_views).transpose()?.unwrap_or_default();
    let data = py
        .detach(|| crate::read_vtk_culled(&path, &views))
        .map_err(value_error)?;
    crate::vtk_files::python::data_dict(py, data)
}

/// `Mesh(whole=...)`: read_vtk(views=...)["whole"], {"cells": M, "bounds": ((x, y, z), (x, y, z))}.
fn read_whole(whole: &Bound<'_, PyAny>) -> PyResult<Whole> {
    let bad = || {
        PyValueError::new_err(format!(
            "whole must be read_vtk(views=...)[\"whole\"], {{\"cells\": M, \"bounds\": ((x, y, z), (x, y, z))}}, got {}",
            describe(whole)
        ))
    };
    let cells = whole.get_item("cells").and_then(|c| c.extract::<usize>());
    let bounds = whole
        .get_item("bounds")
        .and_then(|b| b.extract::<([f64; 3], [f64; 3])>());
    match (cells, bounds) {
        (Ok(cells), Ok((lo, hi))) => Ok(Whole {
            cells,
            bounds: [lo, hi],
        }),
        _ => Err(bad()),
    }
}

/// `volumes[i][3]`: (K, 4) world-space planes (a, b, c, d), each keeping a x + b y + c z +
/// d <= 0 (checked by the core).
fn clip_planes(obj: &Bound<'_, PyAny>, i: usize) -> PyResult<Vec<Plane>> {
    let name = format!("volumes[{i}][3] (clip_planes)");
    let p = floats(obj, &name)?;
    if p.len() == 0 {
        return Ok(Vec::new());
    }
    if p.ndim() != 2 || p.shape()[1] != 4 {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (K, 4) of planes (a, b, c, d), got {:?}",
            p.shape()
        )));
    }
    Ok(slice(&p)?
        .chunks_exact(4)
        .map(|r| [r[0], r[1], r[2], r[3]])
        .collect())
}

/// A 4x4 matrix (rows of a nested sequence or array) named `name` in its error.
fn matrix4(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[[f64; 4]; 4]> {
    let m = floats(obj, name)?;
    if m.shape() != [4, 4] {
        return Err(PyValueError::new_err(format!(
            "{name} must be a 4x4 matrix, got shape {:?}",
            m.shape()
        )));
    }
    let v = slice(&m)?;
    Ok([0, 1, 2, 3].map(|r| [0, 1, 2, 3].map(|c| v[4 * r + c])))
}

/// A short description of a Python object for an error message: its type.
fn describe(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "an object".to_string(), |n| n.to_string())
}

/// Renders several volumes in one image: `volumes` is a list of (mesh, transfer_function,
/// mesh_to_world), the camera in world space. Each ray crosses every volume it meets;
/// where volumes overlap their extinctions add and their emissions mix. Same options and
/// result as `render`; `stats["volumes"]` has each volume's statistics.
#[pyfunction]
#[pyo3(signature = (volumes, camera, method="eme", stop_depth=None, threads=0, progress=None, opacity_threshold=0.99, integration=Integration::DEFAULT.name(), interpolation=None, surfaces=None, samples=1, filter_size=1.5, adaptive=true, lens=None))]
#[allow(clippy::too_many_arguments)]
fn render_scene(
    py: Python<'_>,
    volumes: &Bound<'_, PyAny>,
    camera: &PyCamera,
    method: &str,
    stop_depth: Option<&Bound<'_, PyAny>>,
    threads: usize,
    progress: Option<Py<PyAny>>,
    opacity_threshold: f64,
    integration: &str,
    interpolation: Option<&str>,
    surfaces: Option<&Bound<'_, PyAny>>,
    samples: usize,
    filter_size: f64,
    adaptive: bool,
    lens: Option<&Bound<'_, PyDict>>,
) -> PyResult<RenderResult> {
    let opts = render_options(
        method,
        threads,
        opacity_threshold,
        integration,
        interpolation,
    )?;
    let stop = self::stop_depth(stop_depth, &camera.camera)?;
    let items: Vec<Bound<'_, PyAny>> = volumes
        .try_iter()
        .map_err(|_| {
            PyTypeError::new_err(format!(
                "volumes must be a list of (mesh, transfer_function, mesh_to_world), got {}",
                describe(volumes)
            ))
        })?
        .collect::<PyResult<_>>()?;
    let entries: Vec<VolumeEntry<'_>> = items
        .iter()
        .enumerate()
        .map(|(i, item)| volume_entry(i, item))
        .collect::<PyResult<_>>()?;
    let scene: Vec<SceneVolume<'_>> = entries
        .iter()
        .map(|(mesh, tf, m, clip, shade_cut_face)| SceneVolume {
            mesh: &mesh.mesh,
            cache: &mesh.cache,
            tf: &tf.tf,
            mesh_to_world: Some(*m),
            clip,
            shade_cut_face: *shade_cut_face,
        })
        .collect();
    let triangles = surfaces
        .filter(|o| !o.is_none())
        .map(surface_triangles)
        .transpose()?;
    let surfaces = match (&stop, &triangles) {
        (Some(_), Some(_)) => {
            return Err(PyValueError::new_err(
                "pass stop_depth or surfaces, not both",
            ))
        }
        (Some(stop), None) => Surfaces::Depth(stop),
        (None, Some((p, t))) => Surfaces::Triangles(p, t),
        (None, None) => Surfaces::None,
    };
    let sampling = Sampling {
        samples,
        filter_size,
        adaptive,
        lens: lens.map(lens_of).transpose()?,
    };
    run_render(
        py,
        &scene,
        &camera.camera,
        &opts,
        surfaces,
        &sampling,
        progress,
    )
}

/// `surfaces` as the core takes them: (points (N, 3) in the camera's space, triangles
/// (T, 3) integers), flat; checked by `surface_depth`.
fn surface_triangles(obj: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, Vec<i64>)> {
    let (points, triangles): (Bound<'_, PyAny>, Bound<'_, PyAny>) =
        obj.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "surfaces must be a (points, triangles) pair, got {}",
                describe(obj)
            ))
        })?;
    let p = floats(&points, "surfaces[0] (points)")?;
    if p.ndim() != 2 || p.shape()[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "surfaces[0] (points) must have shape (N, 3), got {:?}",
            p.shape()
        )));
    }
    let np = obj.py().import("numpy")?;
    let t = np.call_method1("asarray", (triangles,))?;
    if t.getattr("size")?.extract::<usize>()? == 0 {
        return Ok((slice(&p)?.to_vec(), Vec::new()));
    }
    let t = ints(&t, "surfaces[1] (triangles)")?;
    if t.ndim() != 2 || t.shape()[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "surfaces[1] (triangles) must have shape (T, 3), got {:?}",
            t.shape()
        )));
    }
    Ok((slice(&p)?.to_vec(), slice(&t)?.to_vec()))
}

/// A thin lens from its dict: radius and focus_distance (camera-space units), blades (0:
/// a disk), rotation (radians), ratio (anamorphic).
fn lens_of(d: &Bound<'_, PyDict>) -> PyResult<Lens> {
    let get = |key: &str, default: Option<f64>| -> PyResult<f64> {
        match d.get_item(key)? {
            Some(v) => v.extract::<f64>().map_err(|_| {
                PyValueError::new_err(format!(
                    "lens[{key:?}] must be a number, got {}",
                    describe(&v)
                ))
            }),
            None => default.ok_or_else(|| PyValueError::new_err(format!("lens needs {key:?}"))),
        }
    };
    for key in d.keys() {
        let key: String = key.extract()?;
        if !["radius", "focus_distance", "blades", "rotation", "ratio"].contains(&key.as_str()) {
            return Err(PyValueError::new_err(format!(
                "lens has an unknown key {key:?} (radius, focus_distance, blades, rotation, ratio)"
            )));
        }
    }
    let blades = get("blades", Some(0.0))?;
    if !((0.0..=1000.0).contains(&blades) && blades.fract() == 0.0) {
        return Err(PyValueError::new_err(format!(
            "lens[\"blades\"] must be a whole number of blades (0 for a disk), got {blades}"
        )));
    }
    Ok(Lens {
        radius: get("radius", None)?,
        focus_distance: get("focus_distance", None)?,
        blades: blades as u32,
        rotation: get("rotation", Some(0.0))?,
        ratio: get("ratio", Some(1.0))?,
    })
}

/// The camera-space depth (Blender's Z pass: along the camera's -Z) of the nearest of
/// `triangles` over `points` that each pixel-centre ray of `camera` meets within its clip
/// range, +inf where none: an (H, W) float32 array of the camera's region, for
/// `stop_depth`. `points` (N, 3) in the camera's space, `triangles` (T, 3) integers.
#[pyfunction]
#[pyo3(signature = (points, triangles, camera, threads=0))]
fn surface_depth<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    triangles: &Bound<'py, PyAny>,
    camera: &PyCamera,
    threads: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let pts = floats(points, "points")?;
    if pts.ndim() != 2 || pts.shape()[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "points must have shape (N, 3), got {:?}",
            pts.shape()
        )));
    }
    let np = py.import("numpy")?;
    let tri_array = np.call_method1("asarray", (triangles,)).map_err(|e| {
        PyValueError::new_err(format!("triangles must be an array of integers: {e}"))
    })?;
    let empty = tri_array.getattr("size")?.extract::<usize>()? == 0;
    let tris = if empty {
        None
    } else {
        Some(ints(&tri_array, "triangles")?)
    };
    if let Some(t) = &tris {
        if t.ndim() != 2 || t.shape()[1] != 3 {
            return Err(PyValueError::new_err(format!(
                "triangles must have shape (T, 3), got {:?}",
                t.shape()
            )));
        }
    }
    let (p, t) = (
        slice(&pts)?,
        match &tris {
            Some(t) => slice(t)?,
            None => &[],
        },
    );
    let depth = py
        .detach(|| surface_depth_core(p, t, &camera.camera, threads))
        .map_err(value_error)?;
    let (w, h) = camera.camera.region_size();
    Ok(PyArray1::from_vec(py, depth).reshape([h, w])?.into_any())
}

/// `cellcast_core.METHOD_CAPABILITIES`: per method name, what `Method::capabilities` says,
/// in the API's names.
fn method_capabilities(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    for method in Method::ALL {
        let c = method.capabilities();
        let d = PyDict::new(py);
        d.set_item("robust", c.robust)?;
        d.set_item("marks_folds", c.marks_folds)?;
        d.set_item(
            "cell_types",
            c.cell_types.iter().map(|t| t.name()).collect::<Vec<_>>(),
        )?;
        d.set_item(
            "interpolations",
            c.interpolations
                .iter()
                .map(|i| i.name())
                .collect::<Vec<_>>(),
        )?;
        d.set_item(
            "integrations",
            c.integrations.iter().map(|i| i.name()).collect::<Vec<_>>(),
        )?;
        d.set_item("several_volumes", c.several_volumes)?;
        d.set_item("default_interpolation", c.default_interpolation.name())?;
        out.set_item(method.name(), d)?;
    }
    Ok(out)
}

#[pymodule]
fn cellcast_core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("METHODS", Method::ALL.map(Method::name))?;
    m.add("METHOD_CAPABILITIES", method_capabilities(m.py())?)?;
    m.add("INTEGRATIONS", Integration::ALL.map(Integration::name))?;
    m.add("DEFAULT_INTEGRATION", Integration::DEFAULT.name())?;
    m.add("SCALES", ScalarScale::ALL.map(ScalarScale::name))?;
    m.add_class::<PyMesh>()?;
    m.add_class::<PyCamera>()?;
    m.add_class::<PyTransferFunction>()?;
    m.add_class::<RenderResult>()?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(render_scene, m)?)?;
    m.add_function(wrap_pyfunction!(surface_depth, m)?)?;
    m.add_function(wrap_pyfunction!(read_vtk, m)?)?;
    Ok(())
}
