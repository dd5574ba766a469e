//! The cell types of the core and their faces, in VTK vertex order.
//!
//! Faces are listed with their vertices counter-clockwise seen from outside a cell of
//! positive orientation, so a face's right-hand normal points out of the cell. Quads are
//! split into two triangles along the diagonal through the quad's smallest *global* vertex
//! index: both cells that share a quad then split it the same way, and a non-planar quad
//! leaves no crack between them.

/// A supported cell type; the discriminant is its VTK cell type id.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum CellType {
    Tetra = 10,
    Hexahedron = 12,
    Wedge = 13,
    Pyramid = 14,
}

pub const ALL_CELL_TYPES: [CellType; 4] = [
    CellType::Tetra,
    CellType::Hexahedron,
    CellType::Wedge,
    CellType::Pyramid,
];

/// The most triangles one cell has (a hexahedron: six quads, two triangles each).
pub const MAX_TRIANGLES: usize = 12;

/// A tetrahedron's faces as fixed-size triples, for the march's tetrahedron step.
pub const TETRA_TRIANGLES: [[usize; 3]; 4] = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]];
const TETRA_FACES: [&[usize]; 4] = [
    &TETRA_TRIANGLES[0],
    &TETRA_TRIANGLES[1],
    &TETRA_TRIANGLES[2],
    &TETRA_TRIANGLES[3],
];
const HEXAHEDRON_FACES: [&[usize]; 6] = [
    &[0, 3, 2, 1],
    &[4, 5, 6, 7],
    &[0, 1, 5, 4],
    &[1, 2, 6, 5],
    &[2, 3, 7, 6],
    &[3, 0, 4, 7],
];
const WEDGE_FACES: [&[usize]; 5] = [
    &[0, 1, 2],
    &[3, 5, 4],
    &[0, 3, 4, 1],
    &[1, 4, 5, 2],
    &[2, 5, 3, 0],
];
const PYRAMID_FACES: [&[usize]; 5] = [
    &[0, 3, 2, 1],
    &[0, 1, 4],
    &[1, 2, 4],
    &[2, 3, 4],
    &[3, 0, 4],
];

impl CellType {
    pub fn from_vtk(id: i64) -> Option<CellType> {
        match id {
            10 => Some(CellType::Tetra),
            12 => Some(CellType::Hexahedron),
            13 => Some(CellType::Wedge),
            14 => Some(CellType::Pyramid),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            CellType::Tetra => "tetra",
            CellType::Hexahedron => "hexahedron",
            CellType::Wedge => "wedge",
            CellType::Pyramid => "pyramid",
        }
    }

    pub fn vertex_count(self) -> usize {
        match self {
            CellType::Tetra => 4,
            CellType::Hexahedron => 8,
            CellType::Wedge => 6,
            CellType::Pyramid => 5,
        }
    }

    /// Local vertex indices of every face, outward for a positively oriented cell.
    pub fn faces(self) -> &'static [&'static [usize]] {
        match self {
            CellType::Tetra => &TETRA_FACES,
            CellType::Hexahedron => &HEXAHEDRON_FACES,
            CellType::Wedge => &WEDGE_FACES,
            CellType::Pyramid => &PYRAMID_FACES,
        }
    }

    pub fn face_count(self) -> usize {
        self.faces().len()
    }

    /// Number of triangles once the quads are split (the cell's `Triangular_Faces`).
    pub fn triangle_count(self) -> usize {
        self.faces().iter().map(|f| f.len() - 2).sum()
    }

    /// The permutation of local vertices that mirrors the cell: an inverted cell
    /// becomes a positive one with the same vertices.
    pub fn mirror(self) -> &'static [usize] {
        match self {
            CellType::Tetra => &[0, 2, 1, 3],
            CellType::Hexahedron => &[0, 3, 2, 1, 4, 7, 6, 5],
            CellType::Wedge => &[0, 2, 1, 3, 5, 4],
            CellType::Pyramid => &[0, 3, 2, 1, 4],
        }
    }
}

/// One triangle of a cell's boundary, in the cell's outward orientation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellTriangle {
    /// Index among the cell's triangles (its slot in `Triangular_Faces`).
    pub local: u8,
    /// Index of the face (triangle or quad) the triangle belongs to.
    pub face: u8,
    /// Global vertex indices, counter-clockwise seen from outside.
    pub verts: [u32; 3],
    /// For a half of a quad, the index in `verts` of the vertex off the split diagonal
    /// (the diagonal is the edge opposite it); `NOT_SPLIT` for a triangular face.
    pub off_diagonal: u8,
}

pub const NOT_SPLIT: u8 = u8::MAX;

impl CellTriangle {
    /// Whether weights exactly zero at `zeros` (bit `i` for `sorted[i]`, as
    /// `ray_triangle::Hit::zeros`) put the ray on the quad's split diagonal and nowhere
    /// else on the triangle's edges: inside the quad, so through the face all the same.
    #[inline]
    pub fn on_diagonal_only(&self, sorted: [u32; 3], zeros: u8) -> bool {
        if self.off_diagonal == NOT_SPLIT || zeros == 0 {
            return false;
        }
        let off = self.verts[self.off_diagonal as usize];
        sorted
            .iter()
            .position(|&v| v == off)
            .is_some_and(|i| zeros == 1 << i)
    }
}

/// The triangles of one cell, split from its faces (section 3.3: quads become two
/// triangles, so the ray/face test is always a ray/plane test of three points).
#[derive(Clone, Copy, Debug)]
pub struct CellTriangles {
    pub len: usize,
    pub tris: [CellTriangle; MAX_TRIANGLES],
}

impl CellTriangles {
    pub fn of(kind: CellType, verts: &[u32]) -> CellTriangles {
        let empty = CellTriangle {
            local: 0,
            face: 0,
            verts: [0; 3],
            off_diagonal: NOT_SPLIT,
        };
        let mut out = CellTriangles {
            len: 0,
            tris: [empty; MAX_TRIANGLES],
        };
        for (f, face) in kind.faces().iter().enumerate() {
            let g = |i: usize| verts[face[i % face.len()]];
            if face.len() == 3 {
                out.push(f, [g(0), g(1), g(2)], NOT_SPLIT);
            } else {
                // Split along the diagonal through the smallest global index: the same
                // diagonal in both cells sharing the quad, whatever their local order.
                let k = (0..4).min_by_key(|&i| g(i)).unwrap_or(0);
                out.push(f, [g(k), g(k + 1), g(k + 2)], 1);
                out.push(f, [g(k), g(k + 2), g(k + 3)], 2);
            }
        }
        out
    }

    fn push(&mut self, face: usize, verts: [u32; 3], off_diagonal: u8) {
        self.tris[self.len] = CellTriangle {
            local: self.len as u8,
            face: face as u8,
            verts,
            off_diagonal,
        };
        self.len += 1;
    }

    pub fn as_slice(&self) -> &[CellTriangle] {
        &self.tris[..self.len]
    }
}

/// The vertices of a triangle in increasing index order, and whether that order has the
/// opposite orientation to the given one. Every ray/triangle computation of the core works
/// on the sorted order, so a triangle shared by two cells is computed bit for bit the same.
#[inline]
pub fn sorted_triangle(v: [u32; 3]) -> ([u32; 3], bool) {
    let [a, b, c] = v;
    // Count transpositions of a three-element sort network.
    let (mut x, mut y, mut z) = (a, b, c);
    let mut flips = 0;
    if x > y {
        std::mem::swap(&mut x, &mut y);
        flips += 1;
    }
    if y > z {
        std::mem::swap(&mut y, &mut z);
        flips += 1;
    }
    if x > y {
        std::mem::swap(&mut x, &mut y);
        flips += 1;
    }
    ([x, y, z], flips % 2 == 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_counts_match_faces() {
        assert_eq!(CellType::Tetra.triangle_count(), 4);
        assert_eq!(CellType::Hexahedron.triangle_count(), 12);
        assert_eq!(CellType::Wedge.triangle_count(), 8);
        assert_eq!(CellType::Pyramid.triangle_count(), 6);
    }

    #[test]
    fn quad_split_is_the_same_from_both_sides() {
        // The same quad seen from two cells: opposite orientation, different start.
        let a = CellTriangles::of(CellType::Pyramid, &[7, 3, 9, 5, 1]);
        let b = CellTriangles::of(CellType::Pyramid, &[7, 5, 9, 3, 0]);
        let quad_tris = |t: &CellTriangles| {
            let mut v: Vec<[u32; 3]> = t
                .as_slice()
                .iter()
                .filter(|t| t.face == 0)
                .map(|t| sorted_triangle(t.verts).0)
                .collect();
            v.sort();
            v
        };
        assert_eq!(quad_tris(&a), quad_tris(&b));
    }

    #[test]
    fn the_split_diagonal_is_the_edge_the_two_halves_share() {
        let hex = CellTriangles::of(CellType::Hexahedron, &[4, 9, 2, 7, 11, 5, 8, 3]);
        for f in 0..6 {
            let halves: Vec<&CellTriangle> =
                hex.as_slice().iter().filter(|t| t.face == f).collect();
            assert_eq!(halves.len(), 2);
            for t in &halves {
                let off = t.verts[t.off_diagonal as usize];
                let diagonal: Vec<u32> = t.verts.iter().copied().filter(|&v| v != off).collect();
                let other = halves.iter().find(|o| o.local != t.local).unwrap();
                assert!(diagonal.iter().all(|v| other.verts.contains(v)));
                assert!(!other.verts.contains(&off));
                // Only the weight of the vertex off the diagonal zero: on the diagonal.
                let (sorted, _) = sorted_triangle(t.verts);
                let i = sorted.iter().position(|&v| v == off).unwrap();
                assert!(t.on_diagonal_only(sorted, 1 << i));
                assert!(!t.on_diagonal_only(sorted, (1 << i) | (1 << ((i + 1) % 3))));
                assert!(!t.on_diagonal_only(sorted, 1 << ((i + 1) % 3)));
            }
        }
        let tet = CellTriangles::of(CellType::Tetra, &[0, 1, 2, 3]);
        assert!(tet
            .as_slice()
            .iter()
            .all(|t| !t.on_diagonal_only(sorted_triangle(t.verts).0, 1)));
    }

    #[test]
    fn sorted_triangle_reports_parity() {
        assert_eq!(sorted_triangle([1, 2, 3]), ([1, 2, 3], false));
        assert_eq!(sorted_triangle([2, 3, 1]), ([1, 2, 3], false));
        assert_eq!(sorted_triangle([2, 1, 3]), ([1, 2, 3], true));
        assert_eq!(sorted_triangle([3, 2, 1]), ([1, 2, 3], true));
    }
}
