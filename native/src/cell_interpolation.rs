//! Each cell's own interpolation: the shape functions of tetrahedra (barycentric),
//! hexahedra (trilinear), wedges and pyramids (VTK's), and the inverse map from a point to
//! local coordinates by Newton's method. The reference renderer interpolates this way; the
//! ray casters do too (`Interpolation::Cell`, their default; `cell_segment` integrates
//! along a segment), instead of the paper's linear interpolation along each segment
//! between the triangle-split faces.
//!
//! Every kind's map is a combination of the same eight monomials of the local coordinates
//! (a, b, c): 1, a, b, c, ab, ac, bc, abc (a tetrahedron uses the first four, a wedge adds
//! ac and bc, hexahedra and pyramids use all eight). A cell's geometry and field are kept
//! as their coefficients in that basis, fixed-size arrays: evaluating them, their
//! derivatives, or the field along a straight path in local coordinates (a cubic) needs
//! no allocation and no per-kind code.

use crate::cell_types::CellType;
use crate::geometry::{add, cross, dot, sub, Vec3};
use crate::mesh::{Mesh, Scalars};

/// Coefficients of a cell's interpolation in the monomial basis 1, a, b, c, ab, ac, bc, abc.
pub type Monomials = [f64; 8];

/// The monomial coefficients of the cell's own interpolation of its corner values `v`
/// (VTK vertex order). Tetrahedron: 1-a-b-c, a, b, c. Hexahedron: the trilinear map over
/// corners at (a, b, c) in {0, 1}^3. Wedge: (1-a-b)(1-c), a(1-c), b(1-c), (1-a-b)c, ac,
/// bc. Pyramid: (1-a)(1-b)(1-c), a(1-b)(1-c), ab(1-c), (1-a)b(1-c), c.
#[inline]
fn monomials(kind: CellType, v: &[f64]) -> Monomials {
    match kind {
        CellType::Tetra => [
            v[0],
            v[1] - v[0],
            v[2] - v[0],
            v[3] - v[0],
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        CellType::Hexahedron => [
            v[0],
            v[1] - v[0],
            v[3] - v[0],
            v[4] - v[0],
            v[0] - v[1] + v[2] - v[3],
            v[0] - v[1] + v[5] - v[4],
            v[0] - v[3] + v[7] - v[4],
            -v[0] + v[1] - v[2] + v[3] + v[4] - v[5] + v[6] - v[7],
        ],
        CellType::Wedge => [
            v[0],
            v[1] - v[0],
            v[2] - v[0],
            v[3] - v[0],
            0.0,
            v[0] - v[1] - v[3] + v[4],
            v[0] - v[2] - v[3] + v[5],
            0.0,
        ],
        CellType::Pyramid => [
            v[0],
            v[1] - v[0],
            v[3] - v[0],
            v[4] - v[0],
            v[0] - v[1] + v[2] - v[3],
            v[0] - v[1],
            v[0] - v[3],
            -v[0] + v[1] - v[2] + v[3],
        ],
    }
}

/// The value at `u` of the combination with coefficients `m`.
#[inline]
pub fn eval(m: &Monomials, [a, b, c]: Vec3) -> f64 {
    m[0] + m[1] * a
        + m[2] * b
        + m[3] * c
        + m[4] * a * b
        + m[5] * a * c
        + m[6] * b * c
        + m[7] * a * b * c
}

/// The gradient at `u` (over a, b, c) of the combination with coefficients `m`.
#[inline]
pub fn gradient(m: &Monomials, [a, b, c]: Vec3) -> Vec3 {
    [
        m[1] + m[4] * b + m[5] * c + m[7] * b * c,
        m[2] + m[4] * a + m[6] * c + m[7] * a * c,
        m[3] + m[5] * a + m[6] * b + m[7] * a * b,
    ]
}

/// A bound on the L1 norm of the gradient of `m` over the unit cube of local coordinates
/// (every kind's cell lies in it): each monomial's partials are at most 1 there.
#[inline]
pub fn gradient_bound(m: &Monomials) -> f64 {
    m[1].abs()
        + m[2].abs()
        + m[3].abs()
        + 2.0 * (m[4].abs() + m[5].abs() + m[6].abs())
        + 3.0 * m[7].abs()
}

/// The cubic (coefficients of 1, s, s^2, s^3) that `m` is along the straight path
/// u0 + s d of local coordinates: each coordinate is linear in s and each monomial a
/// product of at most three of them.
#[inline]
pub fn along(m: &Monomials, u0: Vec3, d: Vec3) -> [f64; 4] {
    let [a0, b0, c0] = u0;
    let [da, db, dc] = d;
    // Products of two linear polynomials: [constant, s, s^2].
    let ab = [a0 * b0, a0 * db + b0 * da, da * db];
    let ac = [a0 * c0, a0 * dc + c0 * da, da * dc];
    let bc = [b0 * c0, b0 * dc + c0 * db, db * dc];
    let abc = [
        ab[0] * c0,
        ab[0] * dc + ab[1] * c0,
        ab[1] * dc + ab[2] * c0,
        ab[2] * dc,
    ];
    [
        m[0] + m[1] * a0
            + m[2] * b0
            + m[3] * c0
            + m[4] * ab[0]
            + m[5] * ac[0]
            + m[6] * bc[0]
            + m[7] * abc[0],
        m[1] * da
            + m[2] * db
            + m[3] * dc
            + m[4] * ab[1]
            + m[5] * ac[1]
            + m[6] * bc[1]
            + m[7] * abc[1],
        m[4] * ab[2] + m[5] * ac[2] + m[6] * bc[2] + m[7] * abc[2],
        m[7] * abc[3],
    ]
}

/// A cell's geometric map from local coordinates to space, by coordinate.
#[derive(Clone, Copy, Debug)]
pub struct CellMap {
    pub kind: CellType,
    pub x: [Monomials; 3],
}

impl CellMap {
    pub fn of(mesh: &Mesh, c: usize) -> CellMap {
        let kind = mesh.cells.kind(c);
        let verts = mesh.cells.vertices(c);
        let mut coords = [[0.0; 8]; 3];
        for (i, &v) in verts.iter().enumerate() {
            let p = mesh.points[v as usize];
            for k in 0..3 {
                coords[k][i] = p[k];
            }
        }
        // (Written out: an array's `map` is not always inlined, and this runs per segment.)
        CellMap {
            kind,
            x: [
                monomials(kind, &coords[0]),
                monomials(kind, &coords[1]),
                monomials(kind, &coords[2]),
            ],
        }
    }

    #[inline]
    pub fn point(&self, u: Vec3) -> Vec3 {
        [
            eval(&self.x[0], u),
            eval(&self.x[1], u),
            eval(&self.x[2], u),
        ]
    }

    /// The point at `u` and the Jacobian's columns there (derivatives along a, b, c).
    #[inline]
    pub fn point_and_jacobian(&self, u: Vec3) -> (Vec3, [Vec3; 3]) {
        let g = [
            gradient(&self.x[0], u),
            gradient(&self.x[1], u),
            gradient(&self.x[2], u),
        ];
        (
            self.point(u),
            [
                [g[0][0], g[1][0], g[2][0]],
                [g[0][1], g[1][1], g[2][1]],
                [g[0][2], g[1][2], g[2][2]],
            ],
        )
    }

    /// The largest coefficient (by coordinate) of the non-linear monomials summed: zero
    /// exactly when the map is affine (every tetrahedron; parallelepipeds, prisms with
    /// parallel translated ends). Over the unit cube the map differs from its tangent at
    /// any point by at most this times 3 (each monomial's own remainder is at most 1).
    pub fn nonlinearity(&self) -> f64 {
        (4..8)
            .map(|k| self.x.iter().map(|m| m[k].abs()).fold(0.0, f64::max))
            .sum()
    }

    /// Local coordinates of `p` by Newton's method from `guess` (they may lie outside the
    /// cell: see `inside`); None where the Jacobian is singular.
    pub fn locate(&self, p: Vec3, guess: Vec3) -> Option<Vec3> {
        self.locate_within(p, guess, 1e-13, f64::INFINITY)
    }

    /// As `locate`, stopping once what is left after a step is under `settled` in every
    /// coordinate (at most 30 steps): after a step of size d, Newton's method leaves about
    /// `contraction * d^2` (0 for an affine map; infinite when unknown: then the step
    /// itself must be under `settled`, what is left after it being far smaller still, as
    /// the method converges quadratically).
    pub fn locate_within(
        &self,
        p: Vec3,
        guess: Vec3,
        settled: f64,
        contraction: f64,
    ) -> Option<Vec3> {
        let mut u = guess;
        for _ in 0..30 {
            let (x, jac) = self.point_and_jacobian(u);
            let step = solve3(jac, sub(p, x))?;
            u = add(u, step);
            let d = step[0].abs().max(step[1].abs()).max(step[2].abs());
            if d < settled || contraction * d * d < settled {
                break;
            }
        }
        Some(u)
    }
}

/// Where Newton's method starts without a better guess: the middle of the cell.
fn cold_start(kind: CellType) -> Vec3 {
    match kind {
        CellType::Tetra => [0.25; 3],
        CellType::Wedge => [1.0 / 3.0, 1.0 / 3.0, 0.5],
        _ => [0.5, 0.5, 0.4],
    }
}

/// The centroid of the cell's local coordinates, where `cell_segment` linearises a map.
pub fn centre(kind: CellType) -> Vec3 {
    match kind {
        CellType::Tetra => [0.25; 3],
        CellType::Hexahedron => [0.5; 3],
        CellType::Wedge => [1.0 / 3.0, 1.0 / 3.0, 0.5],
        CellType::Pyramid => [0.5, 0.5, 0.25],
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

/// The solution of the 3x3 system with columns m[0], m[1], m[2] (Cramer's rule); None
/// when it is singular.
#[inline]
pub fn solve3(m: [Vec3; 3], r: Vec3) -> Option<Vec3> {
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
    CellMap::of(mesh, c).locate(p, cold_start(mesh.cells.kind(c)))
}

/// The monomial coefficients of the field in cell `c`, interpolated the cell's own way
/// (a constant for cell scalars or none).
pub fn field_monomials(mesh: &Mesh, c: usize) -> Monomials {
    match &mesh.scalars {
        Scalars::Constant => [0.0; 8],
        Scalars::Cell(v) => [v[c] as f64, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        Scalars::Point(v) => {
            let mut corner = [0.0; 8];
            for (i, &p) in mesh.cells.vertices(c).iter().enumerate() {
                corner[i] = v[p as usize] as f64;
            }
            monomials(mesh.cells.kind(c), &corner)
        }
    }
}

/// The lowest and highest field in cell `c`: every kind's interpolation weighs the
/// corners' values with shape functions that are not negative and sum to one inside it,
/// so its field lies between its corners' (the cell's own value for cell scalars).
pub fn field_bounds(mesh: &Mesh, c: usize) -> (f64, f64) {
    match &mesh.scalars {
        Scalars::Constant => (0.0, 0.0),
        Scalars::Cell(v) => (v[c] as f64, v[c] as f64),
        Scalars::Point(v) => mesh.cells.vertices(c).iter().fold(
            (f64::INFINITY, f64::NEG_INFINITY),
            |(lo, hi), &p| {
                let s = v[p as usize] as f64;
                (lo.min(s), hi.max(s))
            },
        ),
    }
}

/// The field at local coordinates `u` of cell `c`, interpolated the cell's own way.
pub fn field_at(mesh: &Mesh, c: usize, u: Vec3) -> f64 {
    eval(&field_monomials(mesh, c), u)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shape functions of each kind, written out (VTK's), against the monomials.
    fn shape(kind: CellType, [a, b, c]: Vec3) -> Vec<f64> {
        match kind {
            CellType::Tetra => vec![1.0 - a - b - c, a, b, c],
            CellType::Hexahedron => {
                let f = |x: f64, k: i32| if k == 1 { x } else { 1.0 - x };
                let corners = [
                    [0, 0, 0],
                    [1, 0, 0],
                    [1, 1, 0],
                    [0, 1, 0],
                    [0, 0, 1],
                    [1, 0, 1],
                    [1, 1, 1],
                    [0, 1, 1],
                ];
                corners
                    .iter()
                    .map(|k| f(a, k[0]) * f(b, k[1]) * f(c, k[2]))
                    .collect()
            }
            CellType::Wedge => {
                let t = 1.0 - a - b;
                vec![
                    t * (1.0 - c),
                    a * (1.0 - c),
                    b * (1.0 - c),
                    t * c,
                    a * c,
                    b * c,
                ]
            }
            CellType::Pyramid => vec![
                (1.0 - a) * (1.0 - b) * (1.0 - c),
                a * (1.0 - b) * (1.0 - c),
                a * b * (1.0 - c),
                (1.0 - a) * b * (1.0 - c),
                c,
            ],
        }
    }

    #[test]
    fn monomials_are_the_shape_functions_and_along_is_their_cubic() {
        let values = [0.3, -1.2, 2.5, 0.7, 1.9, -0.4, 3.3, 0.05];
        for kind in crate::cell_types::ALL_CELL_TYPES {
            let v = &values[..kind.vertex_count()];
            let m = monomials(kind, v);
            let (u0, d) = ([0.1, 0.2, 0.3], [0.5, -0.15, 0.6]);
            let cubic = along(&m, u0, d);
            for s in [0.0, 0.25, 0.5, 0.9, 1.0] {
                let u = [u0[0] + s * d[0], u0[1] + s * d[1], u0[2] + s * d[2]];
                let expected: f64 = shape(kind, u).iter().zip(v).map(|(n, x)| n * x).sum();
                assert!((eval(&m, u) - expected).abs() < 1e-12, "{kind:?}");
                let poly = cubic[0] + s * (cubic[1] + s * (cubic[2] + s * cubic[3]));
                assert!((poly - expected).abs() < 1e-12, "{kind:?} along");
                // The gradient against central differences.
                let g = gradient(&m, u);
                for k in 0..3 {
                    let (mut up, mut dn) = (u, u);
                    up[k] += 1e-6;
                    dn[k] -= 1e-6;
                    assert!(
                        (g[k] - (eval(&m, up) - eval(&m, dn)) / 2e-6).abs() < 1e-6,
                        "{kind:?} gradient"
                    );
                }
            }
        }
    }
}
