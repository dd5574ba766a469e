//! ME-Raycast (section 3.1) and its `Faces_VEC`: triangular faces created on demand, only
//! when a ray meets them, with their parameters computed once per view.
//!
//! Each cell's `Triangular_Faces` slot holds the index of its triangle in `Faces_VEC`, or
//! `UNSET` until a ray first tests it. The creating thread appends the record and publishes
//! its index in the cell's slot and in the slot of the cell across the face, so a face
//! shared by two cells is usually stored once (two threads racing on the same face may
//! both append; the loser's record is never used and is counted). Records persist across
//! renders; when the view changes only their parameters are recomputed.

use crate::camera::ViewFrame;
use crate::cell_types::{sorted_triangle, CellTriangle, CellTriangles};
use crate::cells::Cells;
use crate::face_source::{neighbor_across, FaceSource};
use crate::mesh::Mesh;
use crate::output::{Rendered, VolumeRendered};
use crate::ray::Ray;
use crate::ray_triangle::{intersect, intersect_sharing, triangle_params, EdgeValue, Hit, TriangleParams};
use crate::scene::Scene;
use crate::traversal::cast_rays;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, AtomicUsize, Ordering};
use std::sync::OnceLock;

const UNSET: u32 = u32::MAX;
/// Records per allocation: memory grows with the faces met, a chunk at a time.
const CHUNK: usize = 256;

struct FaceRecord {
    tri: [u32; 3],
    params: TriangleParams,
}

type Chunk = Box<[OnceLock<FaceRecord>]>;

pub struct FacesVec {
    view: Option<ViewFrame>,
    /// Per cell-local triangle: its index in the records, or UNSET.
    triangular_faces: Vec<AtomicU32>,
    /// First slot of each cell, for mixed meshes (uniform ones compute it).
    tri_offsets: Option<Vec<u32>>,
    tris_per_cell: usize,
    chunks: Vec<OnceLock<Chunk>>,
    len: AtomicUsize,
}

impl FacesVec {
    pub fn new(cells: &Cells) -> FacesVec {
        let (tri_offsets, slots, tris_per_cell) = if cells.is_mixed() {
            let mut offsets = Vec::with_capacity(cells.len() + 1);
            let mut total = 0u32;
            for c in 0..cells.len() {
                offsets.push(total);
                total += cells.kind(c).triangle_count() as u32;
            }
            offsets.push(total);
            (Some(offsets), total as usize, 0)
        } else {
            let per = if cells.is_empty() { 0 } else { cells.kind(0).triangle_count() };
            (None, cells.len() * per, per)
        };
        // Races can append a few records more than there are slots; twice the slots is a
        // bound no render reaches, and past it parameters are simply not cached.
        let chunk_count = (2 * slots).div_ceil(CHUNK) + 1;
        FacesVec {
            view: None,
            triangular_faces: (0..slots).map(|_| AtomicU32::new(UNSET)).collect(),
            tri_offsets,
            tris_per_cell,
            chunks: (0..chunk_count).map(|_| OnceLock::new()).collect(),
            len: AtomicUsize::new(0),
        }
    }

    /// Makes the stored parameters those of `view`, recomputing every existing record
    /// when the view changed ("only the faces parameters must be recomputed").
    pub fn prepare(&mut self, view: ViewFrame, mesh: &Mesh) {
        if self.view == Some(view) {
            return;
        }
        self.chunks.par_iter_mut().for_each(|chunk| {
            if let Some(records) = chunk.get_mut() {
                for record in records.iter_mut().filter_map(|r| r.get_mut()) {
                    record.params = triangle_params(&view, &mesh.points, record.tri);
                }
            }
        });
        self.view = Some(view);
    }

    /// Faces created so far (records appended, including race losers).
    pub fn created(&self) -> usize {
        self.len.load(Ordering::Relaxed).min(self.chunks.len() * CHUNK)
    }

    /// Bytes of the cells' `Triangular_Faces` slots and of the records allocated so far.
    pub fn bytes(&self) -> [(&'static str, usize); 2] {
        let triangular_faces = self.triangular_faces.len() * 4 + self.tri_offsets.as_ref().map_or(0, |o| o.len() * 4);
        let allocated = self.chunks.iter().filter(|c| c.get().is_some()).count();
        let faces_vec = allocated * CHUNK * std::mem::size_of::<OnceLock<FaceRecord>>() + self.chunks.len() * std::mem::size_of::<OnceLock<Chunk>>();
        [("triangular_faces", triangular_faces), ("faces_vec", faces_vec)]
    }

    fn slot(&self, cell: u32, local: u8) -> usize {
        match &self.tri_offsets {
            Some(offsets) => offsets[cell as usize] as usize + local as usize,
            None => cell as usize * self.tris_per_cell + local as usize,
        }
    }

    fn record(&self, index: u32) -> Option<&FaceRecord> {
        let i = index as usize;
        self.chunks.get(i / CHUNK)?.get()?[i % CHUNK].get()
    }

    /// Appends a record; None once the (never reached) capacity is exhausted.
    fn append(&self, tri: [u32; 3], params: TriangleParams) -> Option<u32> {
        let i = self.len.fetch_add(1, Ordering::Relaxed);
        let chunk = self.chunks.get(i / CHUNK)?.get_or_init(|| (0..CHUNK).map(|_| OnceLock::new()).collect());
        chunk[i % CHUNK].set(FaceRecord { tri, params }).ok()?;
        Some(i as u32)
    }
}

/// `Faces_VEC` of one render: the records and the mesh they index.
pub struct StoredFaces<'a> {
    pub faces: &'a FacesVec,
    pub mesh: &'a Mesh,
    pub view: ViewFrame,
}

impl FaceSource for StoredFaces<'_> {
    fn hit(&self, ray: &Ray, cell: u32, tri: &CellTriangle, sorted: [u32; 3]) -> Option<Hit> {
        intersect(ray, &self.params(cell, tri, sorted), &self.mesh.points, sorted)
    }

    /// The face's record is read (created on its first test) only when one of its edges
    /// is not known yet: a face whose edges the march knows needs no parameters.
    fn hit_sharing(&self, ray: &Ray, cell: u32, tri: &CellTriangle, sorted: [u32; 3], values: &mut [EdgeValue; 3]) -> Option<Hit> {
        let mut params = None;
        intersect_sharing(ray, &self.mesh.points, sorted, values, |i| params.get_or_insert_with(|| self.params(cell, tri, sorted)).edges[i])
    }

    #[inline]
    fn across(&self, cell: u32, tri: &CellTriangle) -> u32 {
        neighbor_across(self.mesh, cell, tri)
    }
}

impl StoredFaces<'_> {
    /// The stored parameters of a face, created on the first test of it.
    fn params(&self, cell: u32, tri: &CellTriangle, sorted: [u32; 3]) -> TriangleParams {
        let faces = self.faces;
        let slot = &faces.triangular_faces[faces.slot(cell, tri.local)];
        let index = slot.load(Ordering::Acquire);
        if index != UNSET {
            if let Some(record) = faces.record(index) {
                return record.params;
            }
        }
        let params = triangle_params(&self.view, &self.mesh.points, sorted);
        let Some(index) = faces.append(sorted, params) else { return params };
        if slot.compare_exchange(UNSET, index, Ordering::Release, Ordering::Relaxed).is_ok() {
            self.share_with_neighbor(cell, tri, sorted, index);
        }
        params
    }

    /// Publishes a new face in the slot of the cell across it, so it is created once.
    fn share_with_neighbor(&self, cell: u32, tri: &CellTriangle, sorted: [u32; 3], index: u32) {
        let cells = &self.mesh.cells;
        let other = self.mesh.face_neighbors.across(cells, cell as usize, tri.face as usize);
        if other == cell {
            return;
        }
        let theirs = CellTriangles::of(cells.kind(other as usize), cells.vertices(other as usize));
        if let Some(t) = theirs.as_slice().iter().find(|t| sorted_triangle(t.verts).0 == sorted) {
            let slot = &self.faces.triangular_faces[self.faces.slot(other, t.local)];
            let _ = slot.compare_exchange(UNSET, index, Ordering::Release, Ordering::Relaxed);
        }
    }
}

/// An ME render: `Faces_VEC` kept in `cached` between renders of the mesh (made by the
/// first, its parameters recomputed when the view changed), then the shared march.
/// Several volumes (`scenes[v]`, its `Faces_VEC` kept in `cached[v]`) are marched together.
pub fn render(scenes: &[Scene<'_>], cached: Vec<&mut Option<FacesVec>>) -> Rendered {
    let mut faces: Vec<StoredFaces<'_>> = Vec::with_capacity(scenes.len());
    for (scene, slot) in scenes.iter().zip(cached) {
        let (mesh, view) = (scene.mesh, scene.camera.view_frame());
        let stored = slot.get_or_insert_with(|| FacesVec::new(&mesh.cells));
        stored.prepare(view, mesh);
        faces.push(StoredFaces { faces: stored, mesh, view });
    }
    let (tiles, entry_lists) = cast_rays(scenes, &faces);
    let volumes = faces
        .iter()
        .zip(entry_lists)
        .map(|(f, lists)| {
            let mut bytes = f.mesh.adjacency_bytes().to_vec();
            // After the march: the records are those the rays created.
            bytes.extend(f.faces.bytes());
            bytes.push(lists);
            VolumeRendered { bytes, faces_created: Some(f.faces.created()) }
        })
        .collect();
    Rendered { tiles, volumes }
}

#[cfg(test)]
mod tests {
    use super::{FacesVec, StoredFaces};
    use crate::traversal::tests::{assert_tetra_step_is_the_chord, lattice_tetrahedra};

    #[test]
    fn the_tetrahedron_step_decides_as_the_chord_through_vertices_and_edges() {
        let mesh = lattice_tetrahedra();
        let cameras = crate::traversal::tests::cameras(&mesh);
        let stored: Vec<FacesVec> = cameras
            .iter()
            .map(|camera| {
                let mut faces = FacesVec::new(&mesh.cells);
                faces.prepare(camera.view_frame(), &mesh);
                faces
            })
            .collect();
        let index = |camera: &crate::camera::Camera| cameras.iter().position(|c| c.view_frame() == camera.view_frame()).unwrap();
        assert_tetra_step_is_the_chord(&mesh, |camera| StoredFaces { faces: &stored[index(camera)], mesh: &mesh, view: camera.view_frame() });
    }
}
