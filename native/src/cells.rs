//! `Cells_VEC` (section 3.1): the connectivity of every cell, and where each cell's
//! faces start in the face-neighbour array.
//!
//! A grid of one cell type stores nothing but the connectivity; only a mixed grid pays
//! for per-cell types and offsets.

use crate::cell_types::CellType;
use crate::storage::Storage;

pub struct Cells {
    /// Global vertex indices of every cell, one cell after another: the caller's array
    /// itself where it had the core's layout.
    conn: Storage<u32>,
    layout: Layout,
}

enum Layout {
    Uniform(CellType),
    Mixed {
        types: Vec<CellType>,
        /// `conn[offsets[c]..offsets[c + 1]]` are the vertices of cell `c`.
        offsets: Vec<u32>,
        /// First slot of cell `c` in per-face arrays (the face-neighbour array).
        face_offsets: Vec<u32>,
    },
}

impl Cells {
    pub fn uniform(kind: CellType, conn: Storage<u32>) -> Cells {
        Cells {
            conn,
            layout: Layout::Uniform(kind),
        }
    }

    pub fn mixed(types: Vec<CellType>, conn: Vec<u32>) -> Cells {
        let mut offsets = Vec::with_capacity(types.len() + 1);
        let mut face_offsets = Vec::with_capacity(types.len() + 1);
        let (mut v, mut f) = (0u32, 0u32);
        for t in &types {
            offsets.push(v);
            face_offsets.push(f);
            v += t.vertex_count() as u32;
            f += t.face_count() as u32;
        }
        offsets.push(v);
        face_offsets.push(f);
        Cells {
            conn: Storage::owned(conn),
            layout: Layout::Mixed {
                types,
                offsets,
                face_offsets,
            },
        }
    }

    pub fn len(&self) -> usize {
        match &self.layout {
            Layout::Uniform(kind) => self.conn.len() / kind.vertex_count(),
            Layout::Mixed { types, .. } => types.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    #[inline]
    pub fn kind(&self, c: usize) -> CellType {
        match &self.layout {
            Layout::Uniform(kind) => *kind,
            Layout::Mixed { types, .. } => types[c],
        }
    }

    /// Forced inline: with its bounds checks and panics the compiler kept it out of line
    /// where it is called for every slot (the face-neighbour build's sort keys) or cell.
    #[inline(always)]
    pub fn vertices(&self, c: usize) -> &[u32] {
        match &self.layout {
            Layout::Uniform(kind) => {
                let n = kind.vertex_count();
                &self.conn[c * n..(c + 1) * n]
            }
            Layout::Mixed { offsets, .. } => {
                &self.conn[offsets[c] as usize..offsets[c + 1] as usize]
            }
        }
    }

    /// Cell `c`'s vertices to rewrite; the first call on an adopted connectivity copies it.
    pub fn vertices_mut(&mut self, c: usize) -> &mut [u32] {
        let range = match &self.layout {
            Layout::Uniform(kind) => c * kind.vertex_count()..(c + 1) * kind.vertex_count(),
            Layout::Mixed { offsets, .. } => offsets[c] as usize..offsets[c + 1] as usize,
        };
        &mut self.conn.to_mut()[range]
    }

    /// First slot of cell `c` in the face-neighbour array.
    #[inline]
    pub fn face_base(&self, c: usize) -> usize {
        match &self.layout {
            Layout::Uniform(kind) => c * kind.face_count(),
            Layout::Mixed { face_offsets, .. } => face_offsets[c] as usize,
        }
    }

    /// The (cell, local face) of a slot of the per-face arrays.
    pub fn slot_owner(&self, slot: usize) -> (usize, usize) {
        match &self.layout {
            Layout::Uniform(kind) => (slot / kind.face_count(), slot % kind.face_count()),
            Layout::Mixed { face_offsets, .. } => {
                let c = face_offsets.partition_point(|&start| start as usize <= slot) - 1;
                (c, slot - face_offsets[c] as usize)
            }
        }
    }

    /// Total number of (cell, local face) slots.
    pub fn face_slots(&self) -> usize {
        match &self.layout {
            Layout::Uniform(kind) => self.len() * kind.face_count(),
            Layout::Mixed { face_offsets, .. } => *face_offsets.last().unwrap_or(&0) as usize,
        }
    }

    pub fn connectivity(&self) -> &[u32] {
        &self.conn
    }

    /// Whether the connectivity is the caller's array, read in place.
    pub fn is_adopted(&self) -> bool {
        self.conn.is_adopted()
    }

    pub fn is_mixed(&self) -> bool {
        matches!(self.layout, Layout::Mixed { .. })
    }

    pub fn bytes(&self) -> usize {
        let conn = self.conn.len() * 4;
        match &self.layout {
            Layout::Uniform(_) => conn,
            Layout::Mixed {
                types,
                offsets,
                face_offsets,
            } => conn + types.len() + offsets.len() * 4 + face_offsets.len() * 4,
        }
    }
}
