//! The dict of `cellcast_core.read_vtk(path, views=None)` (python.rs): a VTK file's arrays as
//! numpy arrays. The vectors the reader filled become the arrays' memory (no copy).

use numpy::prelude::*;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::{Cells, Field, VtkData};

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

/// The dict `cellcast_core.read_vtk` returns of a file's data (python.rs says what it holds).
pub fn data_dict(py: Python<'_>, data: VtkData) -> PyResult<Bound<'_, PyDict>> {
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
    let mut whole_types = data.whole_types;
    let whole = data
        .whole
        .map(|w| -> PyResult<_> {
            let whole = PyDict::new(py);
            whole.set_item("cells", w.cells)?;
            whole.set_item("bounds", (w.bounds[0], w.bounds[1]))?;
            whole.set_item(
                "types",
                PyArray1::from_vec(py, std::mem::take(&mut whole_types)),
            )?;
            Ok(whole)
        })
        .transpose()?;
    d.set_item("whole", whole)?;
    Ok(d)
}
