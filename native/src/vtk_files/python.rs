//! `cellcast_core.read_vtk(path) -> dict`: a VTK file's arrays as numpy arrays. The
//! vectors the reader filled become the arrays' memory (no copy); the file is read with
//! the GIL released.

use std::path::PathBuf;

use numpy::prelude::*;
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::{Cells, Field};

/// {name: (N,) or (N, components) float64 array} of `fields`, in the file's order.
fn fields_dict<'py>(
    py: Python<'py>,
    fields: Vec<Field>,
    count: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for field in fields {
        let array = PyArray1::from_vec(py, field.values);
        if field.components == 1 {
            d.set_item(field.name, array)?;
        } else {
            d.set_item(field.name, array.reshape([count, field.components])?)?;
        }
    }
    Ok(d)
}

/// Reads a legacy (.vtk) or XML (.vtu, .vts, .vtr, .vti, .pvtu, .pvts, .pvtr, .pvti) VTK
/// file: a dict with "points" (N, 3) float64; for unstructured grids "connectivity"
/// int64, "offsets" int64 (M + 1, from 0), "types" uint8 (VTK cell types) and
/// "cell_size" (the vertex count of every cell when all have the same, else None); for
/// structured ones "dims" (ni, nj, nk), points and cells i fastest; "point_data" and
/// "cell_data" {name: float64 array, (N,) or (N, components)}; "notes", what was skipped.
/// A file that cannot be read raises ValueError naming it and the problem.
#[pyfunction]
pub fn read_vtk<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let data = py
        .detach(|| super::read_vtk(&path))
        .map_err(|e| PyValueError::new_err(e.0))?;
    let (n_points, n_cells) = (data.n_points(), data.n_cells());
    let d = PyDict::new(py);
    d.set_item(
        "points",
        PyArray1::from_vec(py, data.points).reshape([n_points, 3])?,
    )?;
    match data.cells {
        Cells::Unstructured {
            connectivity,
            offsets,
            types,
        } => {
            // Lets the caller take uniform cells as an (M, k) array without scanning the offsets.
            let size = offsets
                .get(1)
                .copied()
                .filter(|&k| offsets.windows(2).all(|w| w[1] - w[0] == k));
            d.set_item("cell_size", size)?;
            d.set_item("connectivity", PyArray1::from_vec(py, connectivity))?;
            d.set_item("offsets", PyArray1::from_vec(py, offsets))?;
            d.set_item("types", PyArray1::from_vec(py, types))?;
        }
        Cells::Structured { dims } => d.set_item("dims", (dims[0], dims[1], dims[2]))?,
    }
    d.set_item("point_data", fields_dict(py, data.point_data, n_points)?)?;
    d.set_item("cell_data", fields_dict(py, data.cell_data, n_cells)?)?;
    d.set_item("notes", PyList::new(py, data.notes)?)?;
    Ok(d)
}
