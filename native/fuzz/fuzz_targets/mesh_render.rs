//! Mesh construction and rendering on arbitrary input (issue 7): whatever the bytes say,
//! `Mesh::new`, `Camera::new`, `TransferFunction::new` and `render` return an error or an
//! image; they never panic, hang or read out of bounds.
//!
//! The bytes choose a small mesh (coordinates either arbitrary doubles, NaN and infinities
//! included, or small integers, which put vertices, edges and faces exactly where rays of
//! an integer camera run), cells of any type with indices that may be out of range, a
//! camera that may be degenerate, a transfer function and every method and integration.
//! Sizes stay small so that each input runs in milliseconds and the fuzzer explores.
//!
//!     cargo +nightly fuzz run mesh_render -- -max_total_time=60   (tools/fuzz.sh)

#![no_main]

use arbitrary::{Result, Unstructured};
use cellcast_core::camera::{Camera, Projection};
use cellcast_core::integration::{Integration, Interpolation};
use cellcast_core::mesh::{CellInput, FlatCells, Mesh, MeshOptions, ScalarInput};
use cellcast_core::render::{render, Method, MethodCache, Progress, RenderOptions};
use cellcast_core::transfer::TransferFunction;
use libfuzzer_sys::fuzz_target;

const VTK_TYPES: [i64; 6] = [10, 12, 13, 14, 5, 0]; // tet, hex, wedge, pyramid, and two the core refuses

fn coordinate(u: &mut Unstructured<'_>, lattice: bool) -> Result<f64> {
    Ok(if lattice { f64::from(u.int_in_range(-4i8..=4)?) } else { u.arbitrary()? })
}

fn mesh(u: &mut Unstructured<'_>) -> Result<Option<Mesh>> {
    let lattice = u.arbitrary()?;
    let n_points = u.int_in_range(0..=40usize)?;
    let points = (0..3 * n_points).map(|_| coordinate(u, lattice)).collect::<Result<Vec<f64>>>()?;
    let index = |u: &mut Unstructured<'_>| -> Result<i64> {
        // Mostly valid indices, sometimes anything.
        Ok(if u.ratio(1, 16)? { u.arbitrary()? } else { u.int_in_range(0..=n_points.max(1) as i64 - 1)? })
    };
    let n_cells = u.int_in_range(0..=24usize)?;
    let cells = if u.arbitrary()? {
        let kind = *u.choose(&[4usize, 8])?;
        let conn = (0..kind * n_cells).map(|_| index(u)).collect::<Result<Vec<i64>>>()?;
        (conn, None)
    } else {
        let mut conn = Vec::new();
        let mut types = Vec::new();
        let mut offsets = vec![0i64];
        for _ in 0..n_cells {
            let t = *u.choose(&VTK_TYPES)?;
            let size = u.int_in_range(0..=9usize)?;
            for _ in 0..size {
                conn.push(index(u)?);
            }
            types.push(t);
            offsets.push(if u.ratio(1, 32)? { u.arbitrary()? } else { conn.len() as i64 });
        }
        (conn, Some((types, offsets)))
    };
    let scalars: Vec<f64> = (0..n_points).map(|_| u.arbitrary()).collect::<Result<_>>()?;
    let input = match &cells {
        (conn, None) => CellInput::Uniform {
            kind: if conn.len() % 8 == 0 && u.arbitrary()? { cellcast_core::cell_types::CellType::Hexahedron } else { cellcast_core::cell_types::CellType::Tetra },
            conn,
        },
        (conn, Some((types, offsets))) => CellInput::Mixed { conn, types, offsets },
    };
    let options = MeshOptions {
        flat_cells: if u.arbitrary()? { FlatCells::Keep } else { FlatCells::Error },
        memory_budget: 64 << 20,
    };
    Ok(Mesh::new(&points, input, ScalarInput::Point(&scalars), &options).ok())
}

fn camera(u: &mut Unstructured<'_>) -> Result<Option<Camera>> {
    let lattice = u.arbitrary()?;
    let mut m = [[0.0; 4]; 4];
    for row in m.iter_mut().take(3) {
        for x in row.iter_mut() {
            *x = coordinate(u, lattice)?;
        }
    }
    m[3] = if u.ratio(1, 16)? { [u.arbitrary()?, 0.0, 0.0, 1.0] } else { [0.0, 0.0, 0.0, 1.0] };
    let projection = if u.arbitrary()? { Projection::Perspective } else { Projection::Orthographic };
    let (w, h) = (u.int_in_range(0..=12u32)?, u.int_in_range(0..=12u32)?);
    let frame = [coordinate(u, lattice)?, coordinate(u, lattice)?, coordinate(u, lattice)?, coordinate(u, lattice)?];
    let region = if u.ratio(1, 4)? { Some([u.int_in_range(0..=13)?, u.int_in_range(0..=13)?, u.int_in_range(0..=13)?, u.int_in_range(0..=13)?]) } else { None };
    let clip = if u.ratio(1, 4)? { Some((u.arbitrary()?, u.arbitrary()?)) } else { None };
    Ok(Camera::new(m, projection, w, h, frame, region, clip).ok())
}

fn transfer_function(u: &mut Unstructured<'_>) -> Result<Option<TransferFunction>> {
    let entries = u.int_in_range(0..=6usize)?;
    let table: Vec<[f64; 4]> = (0..entries).map(|_| Ok([u.arbitrary()?, u.arbitrary()?, u.arbitrary()?, u.arbitrary::<f64>()?.abs() % 8.0])).collect::<Result<_>>()?;
    Ok(TransferFunction::new(&table, (u.arbitrary()?, u.arbitrary()?), u.arbitrary::<f64>()?.abs() % 8.0).ok())
}

fn run(data: &[u8]) -> Result<()> {
    let mut u = Unstructured::new(data);
    let (Some(mesh), Some(camera), Some(tf)) = (mesh(&mut u)?, camera(&mut u)?, transfer_function(&mut u)?) else {
        return Ok(());
    };
    let cache = MethodCache::default();
    for method in [Method::Eme, Method::Me, Method::Bunyk, Method::Zsweep, Method::Reference] {
        let opts = RenderOptions {
            method,
            integration: *u.choose(&[Integration::Average, Integration::Preintegrated, Integration::Exact])?,
            interpolation: *u.choose(&[Interpolation::Faces, Interpolation::Cell])?,
            threads: 1,
            opacity_threshold: u.int_in_range(0..=100u8)? as f64 / 100.0,
        };
        // An error is a fine answer; a panic aborts the fuzzer with the input.
        let _ = render(&mesh, &cache, &camera, &tf, &opts, &Progress::default());
    }
    Ok(())
}

fuzz_target!(|data: &[u8]| {
    let _ = run(data);
});
