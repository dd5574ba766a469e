//! VTK's own file formats, read straight into the core's mesh inputs (issue #16): legacy
//! `.vtk` (legacy.rs) and XML `.vtu`/`.vts`/`.vtr`/`.vti` with their parallel
//! `.pvtu`/`.pvts`/`.pvtr`/`.pvti` (xml.rs). A file becomes one `VtkData`: points,
//! unstructured cells (VTK's connectivity, offsets and cell types) or the point dims of a
//! structured grid, and the numeric point and cell arrays, in the file's own types where the
//! core's mesh takes them so (issue #27): points and fields stored as Float32 stay f32 (the
//! rest become f64), vertex indices are u32 where every one fits (else i64). Arrays that cannot be a
//! field (strings, bits) are skipped with a note; what is wrong with a file is an
//! `InputError` naming the file and the array or byte offset, never a panic.
//!
//! A read for views (`read_vtk_culled`) drops the unstructured cells no view reaches as it
//! reads them (culling.rs), a chunk at a time, in XML and legacy files alike, so that it
//! holds the points, the kept cells and one chunk (mapped.rs); structured grids (their
//! cells are implicit, the file holds no cell arrays) are read whole, for the mesh's build
//! to cull.

mod binary;
mod compression;
mod culling;
mod data_array;
mod lattice;
mod legacy;
mod mapped;
mod pieces;
mod xml;

#[cfg(feature = "python")]
pub mod python;

use std::path::Path;

use crate::error::{InputError, Result};
use crate::mesh::{MeshOptions, Whole};
use crate::view_culling::View;
use mapped::FileBytes;

/// Numbers as the file stores them where the mesh takes them so: a Float32 array's as f32
/// (which `Mesh` adopts in place for a field), any other type's as f64.
#[derive(Debug, Clone, PartialEq)]
pub enum Floats {
    F32(Vec<f32>),
    F64(Vec<f64>),
}

impl Floats {
    pub fn len(&self) -> usize {
        match self {
            Floats::F32(v) => v.len(),
            Floats::F64(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Value `i`, widened (exactly) to f64.
    pub fn get(&self, i: usize) -> f64 {
        match self {
            Floats::F32(v) => f64::from(v[i]),
            Floats::F64(v) => v[i],
        }
    }

    /// Every value as f64: borrowed when they are, widened into a copy when f32.
    pub fn to_f64(&self) -> std::borrow::Cow<'_, [f64]> {
        match self {
            Floats::F32(v) => v.iter().map(|&x| f64::from(x)).collect(),
            Floats::F64(v) => std::borrow::Cow::Borrowed(v),
        }
    }

    /// The arrays one after the other: f32 if every one is, else f64.
    pub fn concat(parts: impl IntoIterator<Item = Floats>) -> Floats {
        let parts: Vec<Floats> = parts.into_iter().collect();
        if parts.iter().all(|p| matches!(p, Floats::F32(_))) {
            return Floats::F32(
                parts
                    .into_iter()
                    .flat_map(|p| match p {
                        Floats::F32(v) => v,
                        Floats::F64(_) => unreachable!("all f32"),
                    })
                    .collect(),
            );
        }
        Floats::F64(parts.iter().flat_map(|p| p.to_f64().into_owned()).collect())
    }
}

/// Vertex indices: u32 where every one fits (what `Mesh` adopts in place), else i64 (a
/// negative index, or one past 2^32 - 1, for the caller's check to name).
#[derive(Debug, Clone, PartialEq)]
pub enum Indices {
    U32(Vec<u32>),
    I64(Vec<i64>),
}

impl Indices {
    pub fn len(&self) -> usize {
        match self {
            Indices::U32(v) => v.len(),
            Indices::I64(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Index `i`.
    pub fn get(&self, i: usize) -> i64 {
        match self {
            Indices::U32(v) => i64::from(v[i]),
            Indices::I64(v) => v[i],
        }
    }

    /// i64 `indices` as u32 if every one fits.
    pub fn narrowed(indices: Vec<i64>) -> Indices {
        match indices.iter().map(|&v| u32::try_from(v)).collect() {
            Ok(narrow) => Indices::U32(narrow),
            Err(_) => Indices::I64(indices),
        }
    }

    /// The index arrays one after the other, each shifted by its base.
    pub fn concat(parts: Vec<(Indices, i64)>) -> Indices {
        let wide = parts
            .iter()
            .flat_map(|(p, base)| (0..p.len()).map(move |i| p.get(i) + base));
        Indices::narrowed(wide.collect())
    }
}

/// A numeric array per point or per cell: `components` values per item, item after item.
#[derive(Debug)]
pub struct Field {
    pub name: String,
    pub components: usize,
    pub values: Floats,
}

#[derive(Debug)]
pub enum Cells {
    /// VTK's cell arrays; `offsets` has the leading 0 (M + 1 entries).
    Unstructured {
        connectivity: Indices,
        offsets: Vec<i64>,
        types: Vec<u8>,
    },
    /// A structured grid of (ni, nj, nk) points, i fastest; cells in the same order.
    Structured { dims: [usize; 3] },
}

#[derive(Debug)]
pub struct VtkData {
    /// (x, y, z) of each point.
    pub points: Floats,
    pub cells: Cells,
    pub point_data: Vec<Field>,
    pub cell_data: Vec<Field>,
    /// What was skipped and why, for the reader's warnings.
    pub notes: Vec<String>,
    /// Of a culled read (`read_vtk_culled`) of unstructured cells, the grid it kept these
    /// of (`MeshOptions::whole`); None when read whole.
    pub whole: Option<Whole>,
    /// Of a culled read, the type of every cell the file holds (one byte a cell), for a
    /// caller that drops cells of some types before the mesh: the cells it gives of the
    /// whole file; empty when read whole.
    pub whole_types: Vec<u8>,
}

impl VtkData {
    pub fn n_points(&self) -> usize {
        self.points.len() / 3
    }

    pub fn n_cells(&self) -> usize {
        match &self.cells {
            Cells::Unstructured { types, .. } => types.len(),
            Cells::Structured { dims } => dims.iter().map(|&d| d.saturating_sub(1)).product(),
        }
    }
}

/// Reads the legacy or XML VTK file at `path` (told apart by their first bytes).
pub fn read_vtk(path: &Path) -> Result<VtkData> {
    read_vtk_culled(path, &[])
}

/// `read_vtk` of the cells `views` (cameras in the mesh's space) may see, by the mesh
/// build's rule (`Mesh`'s views), with what the file held in `VtkData::whole`: the mesh
/// built of it for the same views is the one built of the whole file. No views: the
/// whole file.
pub fn read_vtk_culled(path: &Path, views: &[View]) -> Result<VtkData> {
    let file = FileBytes::open(path)
        .map_err(|e| InputError::new(format!("{}: cannot read it ({e})", path.display())))?;
    read(file.bytes(), path, views, &|| file.release())
}

/// `read_vtk` of a file's bytes: `path` names the file in errors and is where a parallel
/// file's pieces are looked for.
pub fn read_vtk_bytes(bytes: &[u8], path: &Path) -> Result<VtkData> {
    read(bytes, path, &[], &|| {})
}

/// A file's `bytes` read for `views`; `release` lets go of the pages read so far.
fn read(bytes: &[u8], path: &Path, views: &[View], release: &(dyn Fn() + Sync)) -> Result<VtkData> {
    let start = bytes.trim_ascii_start();
    let read = if start.starts_with(b"# vtk") {
        legacy::read(bytes, views, release)
    } else if start.starts_with(b"<") {
        xml::read(bytes, path, views, release)
    } else {
        Err("neither a legacy VTK file (first line \"# vtk DataFile Version ...\") nor a VTK XML file (<VTKFile ...>)".into())
    };
    read.map_err(|problem| InputError::new(format!("{}: {problem}", path.display())))
}

/// Checks that `offsets` (leading 0 included) cut `connectivity` into cells in order.
fn check_offsets(offsets: &[i64], connectivity_len: usize) -> std::result::Result<(), String> {
    if offsets.first().is_some_and(|&first| first != 0) {
        return Err(format!("the cell offsets start at {}, not 0", offsets[0]));
    }
    if let Some(cell) = offsets.windows(2).position(|w| w[1] < w[0]) {
        return Err(format!(
            "cell offsets decrease at cell {cell} ({} then {})",
            offsets[cell],
            offsets[cell + 1]
        ));
    }
    match offsets.last() {
        Some(&last) if last < 0 || last as u64 != connectivity_len as u64 => Err(format!(
            "the cell offsets end at {last}, the connectivity has {connectivity_len} entries"
        )),
        _ => Ok(()),
    }
}

/// Checks a field's length: one tuple per item.
fn check_field(field: &Field, kind: &str, count: usize) -> std::result::Result<(), String> {
    check_values(
        &field.name,
        field.components,
        field.values.len(),
        kind,
        count,
    )
}

/// Checks that the `values` of field `name` (`components` per item) are one tuple for each of
/// `count` items.
fn check_values(
    name: &str,
    components: usize,
    values: usize,
    kind: &str,
    count: usize,
) -> std::result::Result<(), String> {
    if values as u128 != count as u128 * components as u128 {
        return Err(format!(
            "{kind} field {name:?} has {values} values, expected {} ({components} per {kind} for {count} {kind}s; truncated or inconsistent file?)",
            count as u128 * components as u128,
        ));
    }
    Ok(())
}

/// `count` items of `item_bytes` each, or an error if the file announces more than the
/// memory budget a mesh gets (`MeshOptions::default_budget`): a corrupt count or header
/// must be an error, not an allocation that aborts the process.
fn check_size(count: usize, item_bytes: usize, what: &str) -> std::result::Result<usize, String> {
    let budget = MeshOptions::default_budget();
    let bytes = count as u128 * item_bytes as u128;
    if bytes > u128::from(budget) {
        return Err(format!("{what} would take {bytes} bytes ({count} of {item_bytes} bytes), more than the memory budget ({budget} bytes, half this machine's memory); a corrupt count?"));
    }
    Ok(count)
}
