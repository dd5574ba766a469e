//! Each cell's own interpolation: the shape functions of tetrahedra (barycentric),
//! hexahedra (trilinear), wedges and pyramids (VTK's), and the inverse map from a point to
//! local coordinates by Newton's method. The reference renderer interpolates this way; the
//! ray casters do when asked (`Interpolation::Cell`), instead of the paper's linear
//! interpolation along each segment between the triangle-split faces.

use crate::cell_types::CellType;
use crate::geometry::{add, cross, dot, scale, sub, Vec3};
use crate::mesh::{Mesh, Scalars};

/// Shape functions of a cell at local coordinates `u`, and their derivatives.
fn shape(kind: CellType, u: Vec3) -> (Vec<f64>, Vec<Vec3>) {
    let [a, b, c] = u;
    match kind {
        CellType::Tetra => (vec![1.0 - a - b - c, a, b, c], vec![[-1.0, -1.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
        CellType::Hexahedron => {
            let corners = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]];
            let f = |x: f64, corner: f64| if corner == 1.0 { x } else { 1.0 - x };
            let df = |corner: f64| if corner == 1.0 { 1.0 } else { -1.0 };
            let n = corners.iter().map(|k| f(a, k[0]) * f(b, k[1]) * f(c, k[2])).collect();
            let d = corners
                .iter()
                .map(|k| [df(k[0]) * f(b, k[1]) * f(c, k[2]), f(a, k[0]) * df(k[1]) * f(c, k[2]), f(a, k[0]) * f(b, k[1]) * df(k[2])])
                .collect();
            (n, d)
        }
        CellType::Wedge => {
            let t = 1.0 - a - b;
            (
                vec![t * (1.0 - c), a * (1.0 - c), b * (1.0 - c), t * c, a * c, b * c],
                vec![
                    [-(1.0 - c), -(1.0 - c), -t],
                    [1.0 - c, 0.0, -a],
                    [0.0, 1.0 - c, -b],
                    [-c, -c, t],
                    [c, 0.0, a],
                    [0.0, c, b],
                ],
            )
        }
        CellType::Pyramid => (
            vec![(1.0 - a) * (1.0 - b) * (1.0 - c), a * (1.0 - b) * (1.0 - c), a * b * (1.0 - c), (1.0 - a) * b * (1.0 - c), c],
            vec![
                [-(1.0 - b) * (1.0 - c), -(1.0 - a) * (1.0 - c), -(1.0 - a) * (1.0 - b)],
                [(1.0 - b) * (1.0 - c), -a * (1.0 - c), -a * (1.0 - b)],
                [b * (1.0 - c), a * (1.0 - c), -a * b],
                [-b * (1.0 - c), (1.0 - a) * (1.0 - c), -(1.0 - a) * b],
                [0.0, 0.0, 1.0],
            ],
        ),
    }
}

/// Whether local coordinates lie in the cell (with a hair of tolerance).
pub fn inside(kind: CellType, u: Vec3) -> bool {
    const EPS: f64 = 1e-9;
    let unit = |x: f64| (-EPS..=1.0 + EPS).contains(&x);
    match kind {
        CellType::Tetra => u.iter().all(|&x| x >= -EPS) && u[0] + u[1] + u[2] <= 1.0 + EPS,
        CellType::Wedge => u[0] >= -EPS && u[1] >= -EPS && u[0] + u[1] <= 1.0 + EPS && unit(u[2]),
        CellType::Hexahedron | CellType::Pyramid => u.iter().all(|&x| unit(x)),
    }
}

fn solve3(m: [Vec3; 3], r: Vec3) -> Option<Vec3> {
    // Columns m[0], m[1], m[2]; Cramer's rule.
    let det = dot(m[0], cross(m[1], m[2]));
    if !(det.abs() > 1e-300) {
        return None;
    }
    Some([
        dot(r, cross(m[1], m[2])) / det,
        dot(m[0], cross(r, m[2])) / det,
        dot(m[0], cross(m[1], r)) / det,
    ])
}

/// Local coordinates of `p` in cell `c` by Newton's method on the cell's own map (they
/// may lie outside the cell: see `inside`).
pub fn local_coordinates(mesh: &Mesh, c: usize, p: Vec3) -> Option<Vec3> {
    let kind = mesh.cells.kind(c);
    let verts = mesh.cells.vertices(c);
    let mut u = match kind {
        CellType::Tetra => [0.25; 3],
        CellType::Wedge => [1.0 / 3.0, 1.0 / 3.0, 0.5],
        _ => [0.5, 0.5, 0.4],
    };
    for _ in 0..30 {
        let (n, d) = shape(kind, u);
        let mut x = [0.0; 3];
        let mut jac = [[0.0; 3]; 3];
        for (i, &v) in verts.iter().enumerate() {
            let q = mesh.points[v as usize];
            x = add(x, scale(q, n[i]));
            for k in 0..3 {
                jac[k] = add(jac[k], scale(q, d[i][k]));
            }
        }
        let step = solve3(jac, sub(p, x))?;
        u = add(u, step);
        if step.iter().map(|s| s.abs()).fold(0.0, f64::max) < 1e-13 {
            break;
        }
    }
    Some(u)
}

/// The field at local coordinates `u` of cell `c`, interpolated the cell's own way.
pub fn field_at(mesh: &Mesh, c: usize, u: Vec3) -> f64 {
    match &mesh.scalars {
        Scalars::Constant => 0.0,
        Scalars::Cell(v) => v[c] as f64,
        Scalars::Point(v) => {
            let (n, _) = shape(mesh.cells.kind(c), u);
            mesh.cells.vertices(c).iter().zip(&n).map(|(&i, w)| v[i as usize] as f64 * w).sum()
        }
    }
}
