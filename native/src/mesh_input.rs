//! What a caller hands the mesh (`Mesh::new`) and the view culling before it: points and
//! cells as given, their indices not yet checked. Apart from `mesh.rs` so that the view
//! culling, which the mesh runs, reads the same input without depending on the mesh.

use crate::cell_types::CellType;
use crate::geometry::Vec3;
use crate::storage::Adopted;

/// Points as the caller gives them, not yet checked.
pub enum PointInput<'a> {
    /// x, y, z of every point, one point after another: copied.
    Flat(&'a [f64]),
    /// The caller's points, read in place.
    Adopted(Adopted<Vec3>),
}

/// Cells as the caller gives them, indices not yet checked.
pub enum CellInput<'a> {
    /// Every cell of one type: `conn.len()` is a multiple of its vertex count.
    Uniform { kind: CellType, conn: &'a [i64] },
    /// Every cell of one type, the caller's connectivity read in place (copied only if a
    /// cell needs mirroring, see `orient_cells`).
    Adopted { kind: CellType, conn: Adopted<u32> },
    /// VTK-style mixed list: `offsets` (M+1) into the flat `conn`, and VTK type ids.
    Mixed {
        conn: &'a [i64],
        types: &'a [i64],
        offsets: &'a [i64],
    },
}
