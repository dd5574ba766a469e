//! The cells where a mesh folds over itself. Two cells that share a face and lie on the
//! same side of it overlap, and no picture of the region they share is right: a march from
//! cell to cell sees one of them, a point location (the reference) either. A solver's mesh
//! deformed past validity (a finite-element mesh under large strain, a moving mesh whose
//! cells collapsed and turned over) does this where its cells turned over, and a writer
//! that keeps one orientation (VTK's, as solvers' writers do) then gives exactly those cells
//! inverted (`Mesh::inverted_cells`, mirrored on load).
//!
//! The rule: the faces of the tetrahedra given in the orientation fewer cells have (those
//! given inverted, or, from a writer whose convention is the other one, those given
//! positive) are tested against their neighbours, exactly (Shewchuk's adaptive orient3d,
//! the `robust` crate): a fold is a face whose two tetrahedra have their vertices off it
//! strictly on one side. Both cells are listed, and a ray through either is marked failed
//! (`traversal`: only a mesh with folds has its march ask). A mesh whose cells all come in
//! one orientation costs nothing here.
//!
//! Not found by this rule: a fold between two cells both given in the orientation most
//! cells have (a writer that orients its cells at random may leave one), and folds between
//! other cell types.

use crate::cell_types::{CellType, TETRA_TRIANGLES};
use crate::cells::Cells;
use crate::face_neighbors::FaceNeighbors;
use crate::geometry::Vec3;
use rayon::prelude::*;

/// The tetrahedra of the orientation fewer cells were given in (`inverted`: how many cells
/// were given inverted, now mirrored, and which) and their neighbours that fold over each
/// other, each once, in increasing order; flat cells (`is_flat`) have no side and fold with
/// none. Cells all given in one orientation have none to test.
pub fn folded_cells(
    points: &[Vec3],
    cells: &Cells,
    neighbors: &FaceNeighbors,
    (inverted, is_inverted): (usize, impl Fn(u32) -> bool + Sync),
    is_flat: impl Fn(u32) -> bool + Sync,
) -> Vec<u32> {
    if inverted == 0 || inverted == cells.len() {
        return Vec::new();
    }
    let fewer = inverted * 2 <= cells.len();
    let tetrahedron = |c: u32| cells.kind(c as usize) == CellType::Tetra && !is_flat(c);
    let mut folded: Vec<u32> = (0..cells.len() as u32)
        .into_par_iter()
        .filter(|&c| is_inverted(c) == fewer && tetrahedron(c))
        .flat_map_iter(|c| {
            let g = cells.vertices(c as usize);
            let corners = |f: usize| TETRA_TRIANGLES[f].map(|i| g[i]);
            (0..TETRA_TRIANGLES.len())
                .map(move |f| (neighbors.across(cells, c as usize, f), corners(f)))
                .filter(move |&(n, verts)| {
                    n != c && tetrahedron(n) && folds(points, g, cells.vertices(n as usize), verts)
                })
                .flat_map(move |(n, _)| [c, n])
        })
        .collect();
    folded.par_sort_unstable();
    folded.dedup();
    folded
}

/// Whether tetrahedra `g` and `h`, sharing the face `verts`, have their vertices off it
/// strictly on one side of it.
fn folds(points: &[Vec3], g: &[u32], h: &[u32], verts: [u32; 3]) -> bool {
    let corners = verts.map(|v| points[v as usize]);
    let side = |cell: &[u32]| off_face(cell, &verts).map(|v| orient(corners, points[v as usize]));
    matches!((side(g), side(h)), (Some(a), Some(b)) if a * b > 0.0)
}

/// The vertex of tetrahedron `g` not on the face `verts`.
fn off_face(g: &[u32], verts: &[u32; 3]) -> Option<u32> {
    g.iter().copied().find(|v| !verts.contains(v))
}

/// The exact sign of the volume of the tetrahedron `face`, `d` (its value's sign is exact).
fn orient(face: [Vec3; 3], d: Vec3) -> f64 {
    let p = |v: Vec3| robust::Coord3D {
        x: v[0],
        y: v[1],
        z: v[2],
    };
    robust::orient3d(p(face[0]), p(face[1]), p(face[2]), p(d)).signum()
}

#[cfg(test)]
mod tests {
    use super::folded_cells;
    use crate::cell_types::CellType;
    use crate::cells::Cells;
    use crate::face_neighbors::FaceNeighbors;
    use crate::storage::Storage;

    /// Two tetrahedra on the face (0, 1, 2) of the plane z = 0: one apex above, the other
    /// below (a valid pair), then above too, at another height (the second overlaps the
    /// first: a fold). Nothing is tested where every cell came in one orientation.
    #[test]
    fn a_face_whose_two_tetrahedra_lie_on_one_side_is_a_fold() {
        let pair = |below: f64| {
            let points = vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.2, 0.2, 1.0],
                [0.3, 0.3, below],
            ];
            let cells = Cells::uniform(
                CellType::Tetra,
                Storage::owned(vec![0, 1, 2, 3, 0, 2, 1, 4]),
            );
            let neighbors = FaceNeighbors::build(&cells, points.len());
            (points, cells, neighbors)
        };
        let second = (1, |c: u32| c == 1);
        let (points, cells, neighbors) = pair(-1.0);
        assert!(folded_cells(&points, &cells, &neighbors, second, |_| false).is_empty());
        let (points, cells, neighbors) = pair(0.5);
        assert_eq!(
            folded_cells(&points, &cells, &neighbors, second, |_| false),
            [0, 1]
        );
        let none = (0, |_: u32| false);
        assert!(folded_cells(&points, &cells, &neighbors, none, |_| false).is_empty());
        assert!(folded_cells(&points, &cells, &neighbors, second, |c| c == 0).is_empty());
    }
}
