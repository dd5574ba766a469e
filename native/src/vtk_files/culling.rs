//! The reader's view culling (issue #28): the cells of an unstructured grid that no view
//! reaches are dropped as they are read, a chunk at a time, by the build's own rule
//! (`view_culling::Outcodes`), so a close-up of a large file holds its points (in the
//! file's type: a Float32 file's in 12 bytes a point, not 24), a byte a point and a cell of
//! flags, the kept cells and one chunk. The points are read first; each chunk of cells is
//! culled by the outcodes of its cells' corners (no outcode of every point is held: the
//! same code of the same point wherever it is found); once every cell is read, the points
//! no kept cell uses are dropped and the rest renumbered in order: the points and cells
//! a mesh built whole for the same views keeps (`view_culling::cull`), so its images are
//! the same bit for bit, with the file's cell count and bounding box (`Whole`) for the
//! mesh's tolerances.

use crate::geometry::Vec3;
use crate::mesh::{bounding_box, Whole};
use crate::view_culling::{Outcodes, View};

use super::{Cells, Field, Floats, Indices, VtkData};

/// Cells read at a time (their offsets, types and fields; their connectivity follows).
pub const CHUNK_CELLS: usize = 1 << 18;

/// Cells whose corners are coded at a time (`CellCull::push`): 24 bytes a corner, held for
/// a few thousand cells, not a chunk.
const CODED_CELLS: usize = 1 << 13;

/// Points widened to f64 at a time for their bounding box.
const BOX_POINTS: usize = 1 << 16;

/// The cells a culled read has kept so far.
pub struct CellCull<'v> {
    views: &'v [View],
    whole: Whole,
    /// Whether each cell read so far was kept.
    keep: Vec<bool>,
    /// Whether a kept cell uses each point.
    used: Vec<bool>,
    /// The kept cells' vertices (the file's point ids until `finish`) and offsets (from 0).
    connectivity: Vec<u32>,
    offsets: Vec<i64>,
    /// Where in the file's connectivity the next cell starts.
    end: i64,
}

/// A culled read's cells: renumbered to the kept points; `keep` and `used` say which of
/// the file's cells and points were kept, for their fields.
pub struct Culled {
    pub connectivity: Vec<u32>,
    pub offsets: Vec<i64>,
    pub keep: Vec<bool>,
    pub used: Vec<bool>,
    pub whole: Whole,
}

/// The bounding box of `points` (x, y, z each) as the mesh's `bounding_box` finds it of
/// them widened to f64, widened a piece at a time (never the whole points in f64).
fn points_box(points: &Floats) -> [Vec3; 2] {
    let boxes: Vec<[Vec3; 2]> = match points {
        Floats::F64(v) => return bounding_box(v.as_chunks::<3>().0),
        Floats::F32(v) => v
            .chunks(3 * BOX_POINTS)
            .map(|piece| {
                let wide: Vec<Vec3> = piece
                    .as_chunks::<3>()
                    .0
                    .iter()
                    .map(|p| p.map(f64::from))
                    .collect();
                bounding_box(&wide)
            })
            .collect(),
    };
    // The box of every piece's corners is the box of their points.
    bounding_box(boxes.as_flattened())
}

/// Point `v` of `points` in f64.
fn point(points: &Floats, v: usize) -> Vec3 {
    [0, 1, 2].map(|k| points.get(3 * v + k))
}

impl<'v> CellCull<'v> {
    /// For the cells of a grid of `points` (x, y, z each) of which there are `n_cells`.
    pub fn new(points: &Floats, n_cells: usize, views: &'v [View]) -> CellCull<'v> {
        CellCull {
            views,
            whole: Whole {
                cells: n_cells,
                bounds: points_box(points),
            },
            keep: Vec::with_capacity(n_cells),
            used: vec![false; points.len() / 3],
            connectivity: Vec::new(),
            offsets: vec![0],
            end: 0,
        }
    }

    /// The next cells of a grid of `points`: `ends` where each ends in the file's
    /// connectivity (VTK XML's offsets), `connectivity` their vertices (from where the last
    /// chunk's cells ended). The cull's outcodes are those of the chunk's corners (each
    /// vertex of each cell, in order), so that no outcode of every point is held: the
    /// same codes of the same points as the mesh's cull finds.
    pub fn push(
        &mut self,
        points: &Floats,
        ends: &[i64],
        connectivity: &[i64],
    ) -> Result<(), String> {
        let base = self.end;
        let first = self.keep.len();
        let mut ids = Vec::with_capacity(connectivity.len());
        let mut start = self.end;
        for (c, &end) in ends.iter().enumerate() {
            let cell = first + c;
            if end < start {
                return Err(format!(
                    "cell offsets decrease at cell {cell} ({start} then {end})"
                ));
            }
            let cell_ids = connectivity
                .get((start - base) as usize..(end - base) as usize)
                .ok_or_else(|| format!("the cell offsets end at {end}, past the connectivity"))?;
            for &v in cell_ids {
                ids.push(
                    u32::try_from(v)
                        .ok()
                        .filter(|&v| (v as usize) < self.used.len())
                        .ok_or_else(|| {
                            format!(
                                "cell {cell} refers to vertex {v}, but the file has {} points",
                                self.used.len()
                            )
                        })?,
                );
            }
            start = end;
        }
        for ends in ends.chunks(CODED_CELLS) {
            let first = (self.end - base) as usize;
            let last = (ends[ends.len() - 1] - base) as usize;
            let corners: Vec<Vec3> = ids[first..last]
                .iter()
                .map(|&v| point(points, v as usize))
                .collect();
            let codes = Outcodes::of(&corners, self.views);
            for &end in ends {
                let range = (self.end - base) as usize..(end - base) as usize;
                let kept = codes.may_see_corners(range.start - first..range.end - first);
                if kept {
                    for &v in &ids[range.clone()] {
                        self.used[v as usize] = true;
                    }
                    self.connectivity.extend_from_slice(&ids[range]);
                    self.offsets.push(self.connectivity.len() as i64);
                }
                self.keep.push(kept);
                self.end = end;
            }
        }
        Ok(())
    }

    /// Where the next cell starts in the file's connectivity.
    pub fn end(&self) -> i64 {
        self.end
    }

    /// The kept cells, their vertices renumbered to the kept points in order.
    pub fn finish(self) -> Culled {
        let mut renumbered = vec![0u32; self.used.len()];
        let mut next = 0;
        for (new, &used) in renumbered.iter_mut().zip(&self.used) {
            *new = next;
            next += u32::from(used);
        }
        let mut connectivity = self.connectivity;
        for v in &mut connectivity {
            *v = renumbered[*v as usize];
        }
        Culled {
            connectivity,
            offsets: self.offsets,
            keep: self.keep,
            used: self.used,
            whole: self.whole,
        }
    }
}

impl Culled {
    /// The culled read's VtkData: the file's `points` (read whole) and its cells' types
    /// (`whole_types`, one byte a cell) down to the kept ones, beside the kept cells and
    /// the fields read for them.
    pub fn into_data(
        self,
        mut points: Floats,
        whole_types: Vec<u8>,
        point_data: Vec<Field>,
        cell_data: Vec<Field>,
        notes: Vec<String>,
    ) -> VtkData {
        let mut types = Vec::new();
        extend_kept(&mut types, &whole_types, 1, &self.keep);
        keep_points(&mut points, &self.used);
        VtkData {
            points,
            cells: Cells::Unstructured {
                connectivity: Indices::U32(self.connectivity),
                offsets: self.offsets,
                types,
            },
            point_data,
            cell_data,
            notes,
            whole: Some(self.whole),
            whole_types,
        }
    }
}

/// The points `used` says, moved down in place (in the file's type): the points are the
/// largest array a culled read holds whole.
fn keep_points(points: &mut Floats, used: &[bool]) {
    fn kept<T: Copy>(points: &mut Vec<T>, used: &[bool]) {
        let mut next = 0;
        for (p, _) in used.iter().enumerate().filter(|(_, &u)| u) {
            points.copy_within(3 * p..3 * p + 3, 3 * next);
            next += 1;
        }
        points.truncate(3 * next);
        points.shrink_to_fit();
    }
    match points {
        Floats::F32(v) => kept(v, used),
        Floats::F64(v) => kept(v, used),
    }
}

/// Appends the items of `chunk` (`components` values each) whose `keep` is true.
pub fn extend_kept<T: Copy>(out: &mut Vec<T>, chunk: &[T], components: usize, keep: &[bool]) {
    for (item, _) in chunk.chunks_exact(components).zip(keep).filter(|(_, &k)| k) {
        out.extend_from_slice(item);
    }
}
