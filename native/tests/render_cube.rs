//! The core without Python: a constant-density cube of hexahedra and of tetrahedra seen
//! along a grid axis, pixel centres on vertices, edges and face centres.

use cellcast_core::{
    render, Camera, CellInput, CellType, Integration, Interpolation, Mesh, MeshOptions, Method,
    MethodCache, Progress, Projection, RenderOptions, ScalarInput, TransferFunction,
};

const N: usize = 3;
const TAU: f64 = 0.8;

fn lattice() -> Vec<f64> {
    let mut p = Vec::new();
    for k in 0..=N {
        for j in 0..=N {
            for i in 0..=N {
                p.extend([i as f64, j as f64, k as f64]);
            }
        }
    }
    p
}

fn hexahedra() -> Vec<i64> {
    let m = (N + 1) as i64;
    let id = |i: usize, j: usize, k: usize| (i as i64) + m * ((j as i64) + m * k as i64);
    let mut conn = Vec::new();
    for k in 0..N {
        for j in 0..N {
            for i in 0..N {
                conn.extend([
                    id(i, j, k),
                    id(i + 1, j, k),
                    id(i + 1, j + 1, k),
                    id(i, j + 1, k),
                    id(i, j, k + 1),
                    id(i + 1, j, k + 1),
                    id(i + 1, j + 1, k + 1),
                    id(i, j + 1, k + 1),
                ]);
            }
        }
    }
    conn
}

/// Six tetrahedra per cube around its main diagonal.
fn tetrahedra() -> Vec<i64> {
    const SIX: [[usize; 4]; 6] = [
        [0, 1, 2, 6],
        [0, 2, 3, 6],
        [0, 3, 7, 6],
        [0, 7, 4, 6],
        [0, 4, 5, 6],
        [0, 5, 1, 6],
    ];
    hexahedra()
        .chunks(8)
        .flat_map(|h| SIX.iter().flat_map(move |t| t.map(|a| h[a])))
        .collect()
}

/// Looking down -Z from above; pixel centres every half unit from -1 to N+1.
fn camera(projection: Projection) -> (Camera, usize) {
    let count = 2 * (N + 2) + 1;
    let lo = -1.25;
    let hi = lo + 0.5 * count as f64;
    let m = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, N as f64 + 5.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    (
        Camera::new(
            m,
            projection,
            count as u32,
            count as u32,
            [lo, hi, lo, hi],
            None,
            None,
        )
        .unwrap(),
        count,
    )
}

fn check(kind: CellInput<'_>) {
    let points = lattice();
    let scalars = vec![0.5; points.len() / 3];
    let mesh = Mesh::new(
        &points,
        kind,
        ScalarInput::Point(&scalars),
        &MeshOptions::default(),
    )
    .unwrap();
    let tf = TransferFunction::new(&[[1.0, 1.0, 1.0, 1.0]], (0.0, 1.0), TAU).unwrap();
    let (cam, count) = camera(Projection::Orthographic);
    for method in [Method::Eme, Method::Me] {
        let opts = RenderOptions {
            method,
            integration: Integration::Average,
            interpolation: Interpolation::Faces,
            threads: 2,
            opacity_threshold: 1.0,
        };
        let (image, stats) = render(
            &mesh,
            &MethodCache::default(),
            &cam,
            &tf,
            &opts,
            &Progress::default(),
        )
        .unwrap();
        assert_eq!(stats.failed_pixels, 0);
        assert!(stats.degenerate_events > 0);
        for r in 0..count {
            for c in 0..count {
                let (x, y) = (-1.0 + 0.5 * c as f64, N as f64 + 1.0 - 0.5 * r as f64);
                let inside = |v: f64| v > 0.0 && v < N as f64;
                let on_edge = |v: f64| v == 0.0 || v == N as f64;
                if on_edge(x) || on_edge(y) {
                    continue; // the silhouette: either answer is right
                }
                let expected = if inside(x) && inside(y) {
                    1.0 - (-TAU * N as f64).exp()
                } else {
                    0.0
                };
                let alpha = image.rgba[4 * (r * count + c) + 3] as f64;
                assert!(
                    (alpha - expected).abs() < 1e-5,
                    "{method:?} pixel ({r}, {c}) at ({x}, {y}): {alpha} != {expected}"
                );
            }
        }
    }
}

#[test]
fn hexahedra_match_beer_lambert_on_degenerate_rays() {
    check(CellInput::Uniform {
        kind: CellType::Hexahedron,
        conn: &hexahedra(),
    });
}

#[test]
fn tetrahedra_match_beer_lambert_on_degenerate_rays() {
    check(CellInput::Uniform {
        kind: CellType::Tetra,
        conn: &tetrahedra(),
    });
}

#[test]
fn bad_indices_are_reported_with_the_cell() {
    let points = lattice();
    let mut conn = hexahedra();
    conn[8 * 5 + 3] = 999;
    let err = Mesh::new(
        &points,
        CellInput::Uniform {
            kind: CellType::Hexahedron,
            conn: &conn,
        },
        ScalarInput::None,
        &MeshOptions::default(),
    )
    .err()
    .unwrap();
    assert!(err.0.contains("cell 5 refers to vertex 999"), "{}", err.0);
}

#[test]
fn offsets_outside_the_connectivity_are_reported_with_the_cell() {
    // Found by the fuzz target: a middle offset beyond the connectivity was sliced.
    let points = lattice();
    let conn = [0i64, 1, 4, 5, 1, 2, 5, 6];
    let offsets = [0i64, -4, 8];
    let err = Mesh::new(
        &points,
        CellInput::Mixed {
            conn: &conn,
            types: &[10, 10],
            offsets: &offsets,
        },
        ScalarInput::None,
        &MeshOptions::default(),
    )
    .err()
    .unwrap();
    assert!(err.0.contains("offsets of cell 0 (0, -4)"), "{}", err.0);
}
