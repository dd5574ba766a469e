//! cellcast_core: ME-Raycast and EME-Raycast for unstructured volume meshes.
//!
//! After A. A. de Pina, C. Bentes and R. Farias, "Memory Efficient and Robust Software
//! Implementation of the Raycast Algorithm" (improving Bunyk et al.). The core knows
//! nothing of Blender: its only front end is the Python module in `python.rs`.
//!
//! The modules are private; what callers use is re-exported below. Where to look:
//! - the grid: `mesh` (built from the caller's `mesh_input`, only the cells some view reaches
//!   (`view_culling`), with `cell_types`, `cells`, `use_set`, `face_neighbors`, and the cells
//!   where it `folds` over itself; its large arrays, in `storage`, are asked into 2 MB pages
//!   by `huge_pages`);
//! - the view: `camera` makes each `ray`; `ray_triangle` is the exact test every method uses;
//! - the medium: `transfer` (the transfer function, on a `scalar_scale`), `integration` and `preintegration`
//!   (a segment's colour), `compositing` (front to back along a ray);
//! - the methods: `methods` (one module each); the ray casters share `face_source`,
//!   `entry_lists` and `traversal`; `point_location` finds the cell holding a point;
//! - a render: `render` (options, dispatch, statistics) over a `scene` per volume, through
//!   the tile loop of `output`, watched through `progress`; several volumes along a ray
//!   are integrated together by `mixing`;
//! - cuts: `clip_planes` (planes and boxes that cut chosen volumes, per ray an interval, and
//!   the faces they cut, shaded where asked);
//! - several rays per pixel: `sampling` (anti-aliasing under the `pixel_filter`, depth of
//!   field through a thin lens), each sample a view of the `camera`;
//! - opaque surfaces: `surface_depth` finds where pixel rays meet triangles, and
//!   `stop_depth` ends the rays there.

// `!(x > y)` is how the core refuses a NaN together with the values out of range (a NaN
// compares false): `partial_cmp` would hide that.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod camera;
mod cell_interpolation;
mod cell_segment;
mod cell_types;
mod cells;
mod clip_planes;
mod compositing;
mod entry_lists;
mod error;
mod face_neighbors;
mod face_source;
mod folds;
mod geometry;
mod huge_pages;
mod integration;
mod mesh;
mod mesh_input;
mod methods;
mod mixing;
mod opacity;
mod output;
mod pixel_coverage;
mod pixel_filter;
mod point_location;
mod preintegration;
mod progress;
mod ray;
mod ray_triangle;
mod render;
mod sampling;
mod scalar_scale;
mod scene;
mod stop_depth;
mod storage;
mod surface_depth;
mod transfer;
mod traversal;
mod use_set;
mod view_culling;
mod vtk_files;

#[cfg(feature = "python")]
mod python;

pub use camera::{Camera, Projection};
pub use cell_types::CellType;
pub use clip_planes::Plane;
pub use error::{InputError, Result};
pub use integration::{Integration, Interpolation};
pub use mesh::{FlatCells, Mesh, MeshOptions, ScalarInput, Whole};
pub use mesh_input::{CellInput, PointInput};
pub use methods::Method;
pub use output::{Image, RenderStats, VolumeStats};
pub use progress::{watch, Progress};
pub use render::{render, render_scene, MethodCache, RenderOptions, SceneVolume};
pub use sampling::{render_sampled, Lens, Sampled, Sampling, Surfaces};
pub use scalar_scale::ScalarScale;
pub use stop_depth::StopDepth;
pub use storage::Adopted;
pub use surface_depth::surface_depth;
pub use transfer::TransferFunction;
pub use view_culling::{Reach, View};
pub use vtk_files::{read_vtk, read_vtk_bytes, read_vtk_culled, Cells, Field, VtkData};
