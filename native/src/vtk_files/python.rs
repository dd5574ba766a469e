//! The dict of `cellcast_core.read_vtk(path, views=None)` (python.rs): a VTK file's arrays as
//! numpy arrays of their types (float32 or float64, uint32 or int64). The vectors the reader
//! filled become the arrays' memory (no copy), each the one numpy array over it, which
//! `Mesh` adopts in place.

use numpy::ndarray::Array2;
use numpy::{Element, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::{Cells, Field, Floats, Indices, VtkData};
use crate::huge_pages;

/// `values` as an (n, components) array, (n,) for one component: the vector's memory, not
/// a copy, and no view of another array (`Mesh` adopts only an array that is the one
/// numpy array over its memory), in 2 MB pages as the core's own arrays are.
fn array<'py, T: Element>(
    py: Python<'py>,
    values: Vec<T>,
    components: usize,
) -> PyResult<Bound<'py, PyAny>> {
    huge_pages::advise(&values);
    if components == 1 {
        return Ok(PyArray1::from_vec(py, values).into_any());
    }
    let rows = values.len() / components;
    let shaped = Array2::from_shape_vec((rows, components), values)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, shaped).into_any())
}

/// `array` of numbers in their type: float32 or float64.
fn floats(py: Python<'_>, values: Floats, components: usize) -> PyResult<Bound<'_, PyAny>> {
    match values {
        Floats::F32(v) => array(py, v, components),
        Floats::F64(v) => array(py, v, components),
    }
}

/// {name: (N,) or (N, components) float32 or float64 array} of `fields`, in the file's order.
fn fields_dict(py: Python<'_>, fields: Vec<Field>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for field in fields {
        d.set_item(field.name, floats(py, field.values, field.components)?)?;
    }
    Ok(d)
}

/// The dict `cellcast_core.read_vtk` returns of a file's data (python.rs says what it holds).
pub fn data_dict(py: Python<'_>, data: VtkData) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("points", floats(py, data.points, 3)?)?;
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
            let connectivity = match connectivity {
                Indices::U32(v) => array(py, v, 1)?,
                Indices::I64(v) => array(py, v, 1)?,
            };
            d.set_item("connectivity", connectivity)?;
            d.set_item("offsets", PyArray1::from_vec(py, offsets))?;
            d.set_item("types", PyArray1::from_vec(py, types))?;
        }
        Cells::Structured { dims } => d.set_item("dims", (dims[0], dims[1], dims[2]))?,
    }
    d.set_item("point_data", fields_dict(py, data.point_data)?)?;
    d.set_item("cell_data", fields_dict(py, data.cell_data)?)?;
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
