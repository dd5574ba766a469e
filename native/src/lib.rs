//! cellcast_core: ME-Raycast and EME-Raycast for unstructured volume meshes.
//!
//! After A. A. de Pina, C. Bentes and R. Farias, "Memory Efficient and Robust Software
//! Implementation of the Raycast Algorithm" (improving Bunyk et al.). The core knows
//! nothing of Blender: its only front end is the Python module in `python.rs`.

pub mod bunyk;
pub mod camera;
pub mod compositing;
pub mod cell_interpolation;
pub mod cell_types;
pub mod cells;
pub mod entry_lists;
pub mod error;
pub mod face_neighbors;
pub mod faces;
pub mod faces_vec;
pub mod geometry;
pub mod integration;
pub mod mesh;
pub mod point_location;
pub mod preintegration;
pub mod ray;
pub mod ray_triangle;
pub mod reference;
pub mod render;
pub mod transfer;
pub mod traversal;
pub mod use_set;
pub mod zsweep;

#[cfg(feature = "python")]
mod python;
