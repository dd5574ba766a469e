//! Mesh construction and rendering on arbitrary input (issue 7): whatever the bytes say,
//! `Mesh::new`, `Camera::new`, `TransferFunction::with_scale` and `render` return an error or an
//! image; they never panic, hang or read out of bounds.
//!
//! Wholly random bytes almost never make a valid mesh, camera and transfer function at
//! once, so the renderers would go unexercised. The bytes therefore start from valid
//! things and damage them: a small lattice of tetrahedra, hexahedra or mixed cells whose
//! coordinates, indices, types and offsets they may overwrite (with NaN, infinities,
//! coincident points, out-of-range indices), a camera on an integer lattice (so rays run
//! exactly through vertices, edges and faces) or any matrix at all, and a transfer
//! function that may be garbage. Every method and integration renders what is accepted,
//! and then the scene of the mesh and a second copy of it under a (possibly hostile)
//! transform, behind the stop depth of a (possibly hostile) triangle's `surface_depth`.
//! Sizes stay small so that each input runs in milliseconds.
//!
//!     tools/fuzz.sh [seconds]   (cargo +nightly fuzz run mesh_render)

#![no_main]

use arbitrary::{Result, Unstructured};
use cellcast_core::{
    render, render_scene, surface_depth, Camera, CellInput, CellType, FlatCells, Integration,
    Interpolation, Mesh, MeshOptions, Method, MethodCache, Progress, Projection, RenderOptions,
    ScalarInput, ScalarScale, SceneVolume, StopDepth, TransferFunction,
};
use libfuzzer_sys::fuzz_target;

/// Corners of a unit hexahedron in VTK order, and its split into five tetrahedra.
const HEX: [[i64; 3]; 8] = [
    [0, 0, 0],
    [1, 0, 0],
    [1, 1, 0],
    [0, 1, 0],
    [0, 0, 1],
    [1, 0, 1],
    [1, 1, 1],
    [0, 1, 1],
];
const FIVE_TETS: [[usize; 4]; 5] = [
    [0, 1, 3, 4],
    [1, 2, 3, 6],
    [1, 4, 5, 6],
    [3, 4, 6, 7],
    [1, 3, 4, 6],
];
/// A wedge and a pyramid from the corners of a hexahedron (VTK vertex orders).
const WEDGE: [usize; 6] = [0, 1, 3, 4, 5, 7];
const PYRAMID: [usize; 5] = [0, 1, 2, 3, 6];

/// An n x n x n block of unit cubes as (points, conn, types, offsets), each cube five
/// tetrahedra, one hexahedron, or a wedge or pyramid, as `style` says.
fn lattice(n: usize, style: u8) -> (Vec<f64>, Vec<i64>, Vec<i64>, Vec<i64>) {
    let m = n as i64 + 1;
    let id = |x: i64, y: i64, z: i64| x + m * (y + m * z);
    let mut points = Vec::new();
    for z in 0..m {
        for y in 0..m {
            for x in 0..m {
                points.extend([x as f64, y as f64, z as f64]);
            }
        }
    }
    let (mut conn, mut types, mut offsets) = (Vec::new(), Vec::new(), vec![0i64]);
    for cube in 0..n * n * n {
        let o = [
            (cube % n) as i64,
            ((cube / n) % n) as i64,
            (cube / (n * n)) as i64,
        ];
        let v: Vec<i64> = HEX
            .iter()
            .map(|c| id(o[0] + c[0], o[1] + c[1], o[2] + c[2]))
            .collect();
        let mut push = |vtk: i64, verts: &[usize]| {
            conn.extend(verts.iter().map(|&k| v[k]));
            types.push(vtk);
            offsets.push(conn.len() as i64);
        };
        match (style + cube as u8) % 4 {
            0 => FIVE_TETS.iter().for_each(|t| push(10, t)),
            1 => push(12, &[0, 1, 2, 3, 4, 5, 6, 7]),
            2 => push(13, &WEDGE),
            _ => push(14, &PYRAMID),
        }
    }
    (points, conn, types, offsets)
}

/// A value the bytes may put anywhere: usually near the lattice, sometimes anything.
fn hostile(u: &mut Unstructured<'_>) -> Result<f64> {
    Ok(match u.int_in_range(0..=5u8)? {
        0 => f64::NAN,
        1 => *u.choose(&[f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e-300, 0.0])?,
        2 => u.arbitrary()?,
        _ => f64::from(u.int_in_range(-2i8..=4)?) + f64::from(u.int_in_range(0u8..=4)?) * 0.25,
    })
}

fn mesh(u: &mut Unstructured<'_>) -> Result<Option<Mesh>> {
    let n = u.int_in_range(1..=2usize)?;
    let mixed_style = u.int_in_range(0..=4u8)?;
    let (mut points, mut conn, mut types, mut offsets) = lattice(n, mixed_style.min(3));
    // Damage: each edit overwrites one entry of one array.
    for _ in 0..u.int_in_range(0..=6u8)? {
        match u.int_in_range(0..=5u8)? {
            0 | 1 => {
                let i = u.choose_index(points.len())?;
                points[i] = hostile(u)?;
            }
            2 => {
                // Move a point onto another: coincident vertices, flat cells.
                let (a, b) = (
                    u.choose_index(points.len() / 3)?,
                    u.choose_index(points.len() / 3)?,
                );
                for k in 0..3 {
                    points[3 * a + k] = points[3 * b + k];
                }
            }
            3 => {
                let i = u.choose_index(conn.len())?;
                conn[i] = if u.arbitrary()? {
                    u.arbitrary()?
                } else {
                    u.int_in_range(-1..=(points.len() / 3) as i64)?
                };
            }
            4 => {
                let i = u.choose_index(types.len())?;
                types[i] = *u.choose(&[0i64, 5, 10, 12, 13, 14, 42])?;
            }
            _ => {
                let i = u.choose_index(offsets.len())?;
                offsets[i] = u.int_in_range(-2..=conn.len() as i64 + 2)?;
            }
        }
    }
    let scalars: Vec<f64> = (0..points.len() / 3)
        .map(|i| {
            if u.ratio(1, 8).unwrap_or(false) {
                f64::NAN
            } else {
                i as f64
            }
        })
        .collect();
    let options = MeshOptions {
        flat_cells: if u.arbitrary()? {
            FlatCells::Keep
        } else {
            FlatCells::Error
        },
        memory_budget: 64 << 20,
        views: Vec::new(),
        whole: None,
    };
    let all_tets = types.iter().all(|&t| t == 10) && conn.len() % 4 == 0;
    let input = if all_tets && mixed_style == 4 {
        CellInput::Uniform {
            kind: CellType::Tetra,
            conn: &conn,
        }
    } else {
        CellInput::Mixed {
            conn: &conn,
            types: &types,
            offsets: &offsets,
        }
    };
    Ok(Mesh::new(&points, input, ScalarInput::Point(&scalars), &options).ok())
}

fn camera(u: &mut Unstructured<'_>) -> Result<Option<Camera>> {
    let mut m = [[0.0; 4]; 4];
    m[3] = [0.0, 0.0, 0.0, 1.0];
    if u.ratio(1, 8)? {
        // Any matrix at all: singular, NaN, not affine.
        for x in m.iter_mut().flatten() {
            *x = hostile(u)?;
        }
    } else {
        // An axis-aligned or diagonal view from a lattice point.
        let axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let perm = *u.choose(&[[0, 1, 2], [1, 2, 0], [2, 0, 1]])?;
        let sign = if u.arbitrary()? { 1.0 } else { -1.0 };
        for r in 0..3 {
            m[r][0] = axes[perm[0]][r];
            m[r][1] = sign * axes[perm[1]][r];
            m[r][2] = sign * axes[perm[2]][r];
            m[r][3] = f64::from(u.int_in_range(-2i8..=6)?) * 0.5;
        }
        if u.ratio(1, 4)? {
            let i = u.int_in_range(0..=2usize)?;
            let j = u.int_in_range(0..=2usize)?;
            m[i][j] += 0.5;
        }
    }
    let projection = if u.arbitrary()? {
        Projection::Perspective
    } else {
        Projection::Orthographic
    };
    let (w, h) = (u.int_in_range(0..=9u32)?, u.int_in_range(1..=9u32)?);
    let half = f64::from(u.int_in_range(0u8..=8)?) * 0.25;
    let frame = if u.ratio(1, 8)? {
        [hostile(u)?, hostile(u)?, hostile(u)?, hostile(u)?]
    } else {
        [-half, half, -half, half]
    };
    let region = if u.ratio(1, 4)? {
        Some([
            u.int_in_range(0..=9)?,
            u.int_in_range(0..=9)?,
            u.int_in_range(0..=10)?,
            u.int_in_range(0..=10)?,
        ])
    } else {
        None
    };
    let clip = if u.ratio(1, 4)? {
        Some((hostile(u)?, hostile(u)?))
    } else {
        None
    };
    Ok(Camera::new(m, projection, w, h, frame, region, clip).ok())
}

fn transfer_function(u: &mut Unstructured<'_>) -> Result<Option<TransferFunction>> {
    let entries = u.int_in_range(1..=5usize)?;
    let mut table: Vec<[f64; 4]> = (0..entries)
        .map(|i| [i as f64 / 4.0, 0.5, 1.0, 0.2 * i as f64])
        .collect();
    if u.ratio(1, 8)? {
        let (i, k) = (u.choose_index(entries)?, u.int_in_range(0..=3usize)?);
        table[i][k] = hostile(u)?;
    }
    let scale = *u.choose(&ScalarScale::ALL)?;
    let range = if u.ratio(1, 8)? {
        (hostile(u)?, hostile(u)?)
    } else {
        (0.5, 30.0)
    };
    let density = if u.ratio(1, 8)? { hostile(u)? } else { 1.0 };
    Ok(TransferFunction::with_scale(&table, range, density, scale).ok())
}

fn run(data: &[u8]) -> Result<()> {
    let mut u = Unstructured::new(data);
    let (Some(mesh), Some(camera), Some(tf)) =
        (mesh(&mut u)?, camera(&mut u)?, transfer_function(&mut u)?)
    else {
        return Ok(());
    };
    let cache = MethodCache::default();
    // Building a pre-integration table takes a large part of a second under the
    // sanitizer, against milliseconds for a render: a few inputs in sixteen use it (the
    // transfer function keeps the table for every method of the input). Input that has
    // run out gives 0: the cheap rule.
    let integration = match u.int_in_range(0..=15u8)? {
        0..=7 => Integration::Average,
        8..=14 => Integration::Exact,
        _ => Integration::Preintegrated,
    };
    for method in Method::ALL {
        let opts = RenderOptions {
            method,
            integration,
            interpolation: *u.choose(&[Interpolation::Faces, Interpolation::Cell])?,
            threads: 1,
            opacity_threshold: if u.arbitrary()? { 1.0 } else { 0.99 },
        };
        // An error is a fine answer; a panic aborts the fuzzer with the input.
        let _ = render(&mesh, &cache, &camera, &tf, &opts, &Progress::default());
    }
    scene(&mut u, &mesh, &cache, &camera, &tf, integration)
}

/// Two volumes (the mesh, and the mesh again moved by a transform that may be anything)
/// behind an opaque triangle, through every method.
fn scene(
    u: &mut Unstructured<'_>,
    mesh: &Mesh,
    cache: &MethodCache,
    camera: &Camera,
    tf: &TransferFunction,
    integration: Integration,
) -> Result<()> {
    let mut m = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    for _ in 0..u.int_in_range(0..=3u8)? {
        let (i, j) = (u.int_in_range(0..=3usize)?, u.int_in_range(0..=3usize)?);
        m[i][j] = hostile(u)?;
    }
    let triangle: Vec<f64> = (0..9).map(|_| hostile(u)).collect::<Result<_>>()?;
    let (w, h) = camera.region_size();
    let stop = match surface_depth(&triangle, &[0, 1, 2], camera, 1) {
        Ok(depth) => StopDepth::new(w, h, depth).ok(),
        Err(_) => None,
    };
    let volumes = [
        SceneVolume {
            mesh,
            cache,
            tf,
            mesh_to_world: None,
            clip: &[],
            shade_cut_face: false,
        },
        SceneVolume {
            mesh,
            cache,
            tf,
            mesh_to_world: Some(m),
            clip: &[],
            shade_cut_face: false,
        },
    ];
    for method in Method::ALL {
        let opts = RenderOptions {
            method,
            integration,
            interpolation: Interpolation::Faces,
            threads: 1,
            opacity_threshold: if u.arbitrary()? { 1.0 } else { 0.99 },
        };
        let _ = render_scene(&volumes, camera, &opts, stop.as_ref(), &Progress::default());
    }
    Ok(())
}

fuzz_target!(|data: &[u8]| {
    let _ = run(data);
});
