//! The ray/triangle test shared by every method, built so that a ray can never slip
//! between two cells (section 3.3).
//!
//! Each triangle is tested through the signed "edge values" of its three edges
//! (Plücker-style: the ray passes on one side of an edge or the other). An edge's value
//! is computed from its two end points in increasing index order, whichever triangle asks,
//! and a value computed the other way round is its exact negation. Two triangles sharing
//! an edge therefore agree bit for bit on which side of it a ray passes, and a ray through
//! the edge itself gives exactly zero in both: the mesh is watertight for every ray.
//!
//! Consistent signs are not enough when a ray runs within a hair of many edges at once (a
//! ray lying in a plane of faces, through vertices): rounding may put it on one side of one
//! edge and on the other side of the next, and the ray slips between cells. So an edge
//! value too small for its floating-point sign to be sure is decided exactly, by Shewchuk's
//! adaptive orient3d (the `robust` crate) on the edge's end points and two points of the
//! ray: every decision is then that of one exact line, and exact zeros are true
//! degeneracies, handled by the inclusive test and the Use_Set scan of section 3.3.
//!
//! ME keeps the per-edge parameters of a triangle in `Faces_VEC`; EME recomputes them each
//! time with the same function, so both methods make the same decisions and give the same
//! image.

use crate::camera::{Projection, ViewFrame};
use crate::geometry::{cross, dot, l1, sub, Vec3};
use crate::ray::{Ray, PLANE_TOLERANCE};

/// Per-edge parameters: the edge value for a ray is `alpha + gamma . ray.param`.
///
/// Perspective (all rays start at the eye `e`): the value `dir . ((p-e) x (q-e))` is
/// linear in the direction, so `alpha = 0`, `gamma = (p-e) x (q-e)`.
/// Orthographic (all rays share the axis `d`, origins `e + o`): the value
/// `d . ((p-e-o) x (q-e-o))` expands to `d . ((p-e) x (q-e)) + o . (d x (q-p))`.
/// Coordinates are taken relative to the eye before any product, which keeps the
/// precision of meshes far from the origin.
pub type EdgeParams = [f64; 4];

/// The parameters of a triangle with vertices `a < b < c` (global indices): its edges
/// `bc`, `ac` and `ab`, each oriented from the smaller index.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleParams {
    pub edges: [EdgeParams; 3],
}

/// The parameters of the edge from `p` to `q` (the smaller vertex index first).
#[inline(always)]
pub fn edge_params(view: &ViewFrame, p: Vec3, q: Vec3) -> EdgeParams {
    // (p-e) x (q-e) written (p-e) x (q-p): the same vector, but its rounding error scales
    // with the edge's length times its distance, not with the distance squared, so the
    // edge values of small cells far from the camera keep their precision.
    let pe = sub(p, view.eye);
    let edge = sub(q, p);
    match view.projection {
        Projection::Perspective => {
            let g = cross(pe, edge);
            [0.0, g[0], g[1], g[2]]
        }
        Projection::Orthographic => {
            let g = cross(view.axis, edge);
            [dot(view.axis, cross(pe, edge)), g[0], g[1], g[2]]
        }
    }
}

/// The end points of edge `i` of a sorted triangle, as indices into it: the edge opposite
/// vertex `i`, smaller index first (`bc`, `ac`, `ab`).
pub const EDGE_ENDS: [[usize; 2]; 3] = [[1, 2], [0, 2], [0, 1]];

/// The parameters of edge `i` (`EDGE_ENDS`) of the triangle with sorted vertices `tri`.
#[inline(always)]
pub fn triangle_edge_params(
    view: &ViewFrame,
    points: &[Vec3],
    tri: [u32; 3],
    i: usize,
) -> EdgeParams {
    let [p, q] = EDGE_ENDS[i];
    edge_params(view, points[tri[p] as usize], points[tri[q] as usize])
}

/// Face parameters of the triangle with sorted vertices `tri`.
#[inline]
pub fn triangle_params(view: &ViewFrame, points: &[Vec3], tri: [u32; 3]) -> TriangleParams {
    TriangleParams {
        edges: [0, 1, 2].map(|i| triangle_edge_params(view, points, tri, i)),
    }
}

/// Where a ray meets a triangle.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Ray parameter of the hit.
    pub t: f64,
    /// Barycentric weights of the sorted vertices.
    pub lambda: [f64; 3],
    /// The ray passes exactly through an edge or a vertex of the triangle.
    pub on_edge: bool,
    /// Which weights are exactly zero: bit `i` for sorted vertex `i` (the ray then lies
    /// on the line of the edge opposite it). `on_edge` is `zeros != 0`.
    pub zeros: u8,
    /// The ray crosses along the sorted triangle's right-hand normal.
    pub positive: bool,
}

/// The values of a few edges for one ray, as the triangle test decides with them: each
/// unknown, then the floating-point value, then, once a test needs its sign for sure, the
/// value `exact_sign` makes of it. A value depends on the edge and the ray alone (the
/// edge's end points in increasing index order), so the triangles of a tetrahedron, and
/// the cell the ray goes on into across one of them, may share it (`intersect_sharing`)
/// and decide exactly as if each had computed it. `N` is 3 for a triangle's edges (`bc`,
/// `ac`, `ab` of its sorted vertices), 6 for a tetrahedron's; a test reads and writes the
/// three of its triangle in place, through their `slots`.
///
/// The states are a byte each, packed after the values, not a byte padded to eight beside
/// each value: the values of a triangle are carried from cell to cell (32 bytes where
/// three padded 16-byte values were 48), and a tetrahedron's six are tested in place, not
/// copied out per face. (Two bits each in one word moved fewer bytes but cost more: a
/// variable shift and mask per read and write, callgrind.)
#[derive(Clone, Copy, Debug)]
pub struct EdgeValues<const N: usize> {
    w: [f64; N],
    states: [u8; N],
}

/// The slots of a triangle's own three edges in its `EdgeValues<3>`.
pub const OWN_EDGES: [usize; 3] = [0, 1, 2];

/// An edge's state (`EdgeValues::states`), in the order a value goes through them.
const UNKNOWN: u8 = 0;
const ROUNDED: u8 = 1;
/// `w` went through `exact_sign`, which left it rounded (its sign was sure).
const RESOLVED: u8 = 2;
/// `w` went through `exact_sign`, which made it exact.
const EXACT: u8 = 3;

impl<const N: usize> EdgeValues<N> {
    pub const UNKNOWN: EdgeValues<N> = EdgeValues {
        w: [0.0; N],
        states: [UNKNOWN; N],
    };

    #[inline(always)]
    fn state(&self, i: usize) -> u8 {
        self.states[i]
    }

    #[inline(always)]
    fn set(&mut self, i: usize, w: f64, state: u8) {
        self.w[i] = w;
        self.states[i] = state;
    }

    #[inline(always)]
    fn is_known(&self, i: usize) -> bool {
        self.state(i) != UNKNOWN
    }

    /// Whether every value is known.
    #[cfg(test)]
    pub fn all_known(&self) -> bool {
        (0..N).all(|i| self.is_known(i))
    }

    /// The values of the edges at `slots`, as a triangle's three.
    #[inline(always)]
    pub fn triangle(&self, slots: [usize; 3]) -> EdgeValues<3> {
        let mut out = EdgeValues::UNKNOWN;
        for (k, &i) in slots.iter().enumerate() {
            out.set(k, self.w[i], self.state(i));
        }
        out
    }

    /// A triangle's three values, each the one at a slot of some values.
    #[inline(always)]
    pub fn gather(parts: [(&EdgeValues<N>, usize); 3]) -> EdgeValues<3> {
        let mut out = EdgeValues::UNKNOWN;
        for (k, (values, i)) in parts.into_iter().enumerate() {
            out.set(k, values.w[i], values.state(i));
        }
        out
    }

    /// A triangle's three values put at `slots`.
    #[inline(always)]
    pub fn put(&mut self, slots: [usize; 3], values: &EdgeValues<3>) {
        for (k, &i) in slots.iter().enumerate() {
            self.set(i, values.w[k], values.state(k));
        }
    }

    #[inline(always)]
    fn compute(&mut self, i: usize, e: &EdgeParams, ray: &Ray) {
        let w = e[0] + e[1] * ray.param[0] + e[2] * ray.param[1] + e[3] * ray.param[2];
        self.set(i, w, ROUNDED);
    }

    /// The value at slot `i` with a sure sign, and whether it is exact (computed once).
    #[inline]
    fn resolve(&mut self, i: usize, ray: &Ray, p: Vec3, q: Vec3) -> (f64, bool) {
        if self.state(i) <= ROUNDED {
            let (w, exact) = exact_sign(self.w[i], ray, p, q);
            self.set(i, w, if exact { EXACT } else { RESOLVED });
        }
        (self.w[i], self.state(i) == EXACT)
    }

    /// The value at slot `i`, the edge between the points `ends` (smaller vertex index
    /// first), with a sure sign (returned): computed from their `params` where unknown, then resolved as a triangle test
    /// resolves it (the same value, bit for bit, whichever asks first).
    #[inline(always)]
    pub fn resolve_edge(
        &mut self,
        i: usize,
        ray: &Ray,
        ends: impl Fn() -> (Vec3, Vec3),
        params: impl FnOnce((Vec3, Vec3)) -> EdgeParams,
    ) -> f64 {
        if !self.is_known(i) {
            self.compute(i, &params(ends()), ray);
        }
        if self.state(i) <= ROUNDED {
            let (p, q) = ends();
            self.resolve(i, ray, p, q);
        }
        self.w[i]
    }

    /// The value at slot `i` (resolved, where a test or `resolve_edge` resolved it).
    #[inline(always)]
    pub fn value(&self, i: usize) -> f64 {
        self.w[i]
    }

    /// `decide` past its sign test, for a triangle (the points of its sorted vertices
    /// `tri`, its `bc`, `ac`, `ab` at `slots`) whose resolved values have one sign (zeros either): the crossing
    /// checked and the hit made, the same as `decide` makes it.
    #[inline(always)]
    pub fn hit_past_signs(
        &self,
        ray: &Ray,
        tri: [Vec3; 3],
        [sa, sb, sc]: [usize; 3],
    ) -> Option<Hit> {
        let exact = |i: usize| self.state(i) == EXACT;
        crossing(
            ray,
            tri,
            [self.w[sa], -self.w[sb], self.w[sc]],
            [exact(sa), exact(sb), exact(sc)],
        )
    }
}

impl EdgeValues<3> {
    /// Whether these values of a triangle's edges (`bc`, `ac`, `ab`), all resolved, put
    /// the ray through the inside of the triangle: weights of one sign, none zero.
    pub fn through_inside(&self) -> bool {
        let resolved = |i: usize| {
            if self.state(i) >= RESOLVED {
                self.w[i]
            } else {
                0.0
            }
        };
        let (a, b, c) = (resolved(0), resolved(1), resolved(2));
        (a > 0.0 && -b > 0.0 && c > 0.0) || (a < 0.0 && -b < 0.0 && c < 0.0)
    }
}

/// The edge value `w` of the edge from `p` to `q`, made exact where rounding could have
/// flipped its sign, and whether it now is exact.
///
/// The filter: a value above `ray.sign_bound` = 1e-14 |dir|_1 reach^2 in magnitude has
/// the sign of the exact value for the ray's line (origin, origin + dir). Its error bound
/// (Higham's gamma_n = n u / (1 - n u), u = 2^-53): the value is computed as
/// `((p - e) x (q - p)) . dir` (perspective) or `dir . ((p - e) x (q - p)) + (dir x (q -
/// p)) . o` (orthographic, o the origin's offset, itself rounded once), at most 10
/// rounded operations on any path (a difference per factor, a cross product, a dot
/// product, the final sums), so |w - exact| <= gamma_10 times the sum of the magnitudes of
/// its products. Those sum to at most |dir|_inf |q - p|_1 (|p - e|_1 + |o|_1), with
/// |p - e|_1 <= the scene radius (`Camera::for_points`), the two together `reach`, and
/// |q - p|_1 <= 2 reach: the error is below 2 gamma_10 |dir|_1 reach^2 < 2.3e-15 |dir|_1
/// reach^2, under a fourth of the bound (which its own few roundings, and those of
/// `reach`, move by a few ulps). Within the bound the exact predicate decides
/// (`exact_edge_value`); on Blunt Fin's benchmark view (128^2, EME) it never runs: the
/// filter decides every sign.
///
/// The exact predicate decides for the line through `origin` and `through` (= origin + S
/// dir rounded, S a power of two, `Camera::clipped`), whose direction is within 3u |dir|_1
/// (L1) of dir's: the value of that line differs from the filter's line's by at most
/// |p - o|_inf |q - p|_1 3u |dir|_1 <= 6u |dir|_1 reach^2 = 6.7e-16 |dir|_1 reach^2. An
/// orthographic ray's rounded origin is on the grid of the camera's point (`on_grid_of`),
/// so its line is the filter's, but for offset coordinates larger than the camera's, off
/// by 3u of the offset at most: as much again. Both fit in what the bound leaves above the
/// filter's own error (7.7e-15 |dir|_1 reach^2): a sign the filter keeps is the exact
/// line's, wherever the mesh lies (`far_from_the_origin_the_filter_decides_as_the_exact_line`).
#[inline(always)]
fn exact_sign(w: f64, ray: &Ray, p: Vec3, q: Vec3) -> (f64, bool) {
    if w.abs() > ray.sign_bound {
        return (w, false);
    }
    exact_edge_value(ray, p, q)
}

/// The exact edge value of the edge from `p` to `q`, out of line: the rare case of
/// `exact_sign`, kept out of the triangle test's straight path.
#[cold]
#[inline(never)]
fn exact_edge_value(ray: &Ray, p: Vec3, q: Vec3) -> (f64, bool) {
    // det[p - o, q - o, through - o]: S times the edge value of the exact line (o,
    // through), S = `through_scale`; divided by that power of two exactly (short of the
    // subnormal range), it is a value of `dir`'s length, as the filter's values are.
    let exact = orient3d_without_rounding(p, q, ray.through, ray.origin)
        .unwrap_or_else(|| remembered_orient3d(p, q, ray.through, ray.origin));
    (exact / ray.through_scale, true)
}

/// `robust::orient3d(a, b, c, d)`, remembered per thread for the last few quadruples
/// (direct-mapped on their bits). A ray through a line of degenerate edges asks for the
/// same exact edge value several times in a row: the two halves of a quad sharing the
/// diagonal it lies on, then the next cell's entry face. The value is the predicate's
/// own, so remembering it changes no decision.
fn remembered_orient3d(a: Vec3, b: Vec3, c: Vec3, d: Vec3) -> f64 {
    const SLOTS: usize = 16;
    type Key = [u64; 12];
    thread_local! {
        static REMEMBERED: std::cell::RefCell<[(Key, f64); SLOTS]> = const { std::cell::RefCell::new([([0; 12], f64::NAN); SLOTS]) };
    }
    let mut key: Key = [0; 12];
    for (i, v) in [a, b, c, d].iter().enumerate() {
        for k in 0..3 {
            key[3 * i + k] = v[k].to_bits();
        }
    }
    let hash = key.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &x| {
        (h ^ x).wrapping_mul(0x0000_0100_0000_01b3)
    });
    let slot = (hash >> 60) as usize % SLOTS;
    let found = REMEMBERED.with(|r| {
        let r = r.borrow();
        (r[slot].0 == key && !r[slot].1.is_nan()).then_some(r[slot].1)
    });
    if let Some(value) = found {
        return value;
    }
    let p = |v: Vec3| robust::Coord3D {
        x: v[0],
        y: v[1],
        z: v[2],
    };
    let value = robust::orient3d(p(a), p(b), p(c), p(d));
    REMEMBERED.with(|r| r.borrow_mut()[slot] = (key, value));
    value
}

/// `robust::orient3d(a, b, c, d)` when plain floating point computes it without any
/// rounding, None otherwise: every difference, product and sum of its first-stage formula
/// is checked to be exact (its rounding error, computed error-free as in Shewchuk's
/// predicates, is zero). Then the value is exact and the one the first stage computes,
/// and costs a few dozen operations instead of the exact stages. That is the case of
/// the degenerate rays of structured grids seen along their axes: a ray in a plane of
/// faces, on lattice coordinates, makes many exactly zero orientations, each of which
/// Shewchuk's adaptive predicate evaluates through all of its stages.
#[inline]
fn orient3d_without_rounding(a: Vec3, b: Vec3, c: Vec3, d: Vec3) -> Option<f64> {
    #[inline]
    fn diff(a: f64, b: f64) -> Option<f64> {
        let x = a - b;
        let bvirt = a - x;
        let avirt = x + bvirt;
        ((a - avirt) + (bvirt - b) == 0.0).then_some(x)
    }
    #[inline]
    fn sum(a: f64, b: f64) -> Option<f64> {
        let x = a + b;
        let bvirt = x - a;
        let avirt = x - bvirt;
        ((a - avirt) + (b - bvirt) == 0.0).then_some(x)
    }
    #[inline]
    fn split(a: f64) -> (f64, f64) {
        let c = 134_217_729.0 * a;
        let hi = c - (c - a);
        (hi, a - hi)
    }
    #[inline]
    fn product(a: f64, b: f64) -> Option<f64> {
        let x = a * b;
        if a == 0.0 || b == 0.0 {
            return Some(x);
        }
        let ((ahi, alo), (bhi, blo)) = (split(a), split(b));
        let err = ((x - ahi * bhi) - alo * bhi) - ahi * blo;
        (alo * blo - err == 0.0).then_some(x)
    }
    let [adx, ady, adz] = [diff(a[0], d[0])?, diff(a[1], d[1])?, diff(a[2], d[2])?];
    let [bdx, bdy, bdz] = [diff(b[0], d[0])?, diff(b[1], d[1])?, diff(b[2], d[2])?];
    let [cdx, cdy, cdz] = [diff(c[0], d[0])?, diff(c[1], d[1])?, diff(c[2], d[2])?];
    let bc = diff(product(bdx, cdy)?, product(cdx, bdy)?)?;
    let ca = diff(product(cdx, ady)?, product(adx, cdy)?)?;
    let ab = diff(product(adx, bdy)?, product(bdx, ady)?)?;
    let det = sum(
        sum(product(adz, bc)?, product(bdz, ca)?)?,
        product(cdz, ab)?,
    )?;
    det.is_finite().then_some(det)
}

/// A bound on the rounding of the edge value from `p` to `q` (0 when it was made exact):
/// the value is a product of the direction, a vertex offset from the camera and the edge.
#[inline]
fn rounding(ray: &Ray, exact: bool, p: Vec3, q: Vec3) -> f64 {
    if exact {
        0.0
    } else {
        PLANE_TOLERANCE * l1(ray.dir) * ray.reach * l1(sub(q, p))
    }
}

/// A bound above the three `rounding`s of any triangle of the mesh, from the ray alone: a
/// crossing rate above it is above theirs, and their sum need not be computed (the common
/// case, a triangle crossed well away from its plane; the `rounding`s take the rest).
///
/// Every mesh point lies within `ray.reach` (L1) of the camera, so an edge's computed L1
/// length is at most `2 reach` (times `1 + 7 eps`), each `rounding` at most
/// `K 2 reach (1 + 8 eps)` with `K = PLANE_TOLERANCE |dir|_1 reach` rounded as `rounding`
/// rounds it, and their sum below `6.001 K reach`: `8 K reach` is above it. Only where
/// that is a normal number: below, rounding is no longer relative. Infinite or NaN where
/// `reach` is (a camera that does not know its points): no triangle passes it.
#[inline]
fn rounding_above(ray: &Ray) -> f64 {
    let above = PLANE_TOLERANCE * l1(ray.dir) * ray.reach * (8.0 * ray.reach);
    if above >= f64::MIN_POSITIVE {
        above
    } else {
        f64::INFINITY
    }
}

/// The ray parameter where the ray crosses the plane of triangle `[a, b, c]`, which it hits
/// with edge weights `w`.
///
/// From the plane (normal `(b-a) x (c-a)`) rather than from the weights: a needle triangle
/// (a cell 1e-6 thick next to cells 1e3 across) has weights whose rounding is a large part
/// of their sum, and the weighted mean of the vertices' parameters then misses the
/// crossing by many cell widths, while the plane's normal comes from exact differences of
/// nearby coordinates. Clamped to the vertices' parameters, which the crossing of a hit
/// lies between, so that a ray nearly in the plane still gets a point of the triangle.
#[inline(always)]
fn hit_parameter(ray: &Ray, [a, b, c]: [Vec3; 3], w: [f64; 3]) -> f64 {
    let ts = [a, b, c].map(|v| dot(sub(v, ray.origin), ray.dir) / ray.dir_len2);
    let (lo, hi) = (ts[0].min(ts[1]).min(ts[2]), ts[0].max(ts[1]).max(ts[2]));
    let n = cross(sub(b, a), sub(c, a));
    let t = dot(n, sub(a, ray.origin)) / dot(n, ray.dir);
    if t.is_finite() {
        t.clamp(lo, hi)
    } else {
        (w[0] * ts[0] + w[1] * ts[1] + w[2] * ts[2]) / (w[0] + w[1] + w[2])
    }
}

/// The ray against the triangle with sorted vertices `tri`: a hit when all three edge
/// values have one sign (zeros count as inside, so edges and vertices belong to every
/// triangle that has them), none when the ray misses or lies in the triangle's plane.
#[inline]
pub fn intersect(
    ray: &Ray,
    params: &TriangleParams,
    points: &[Vec3],
    tri: [u32; 3],
) -> Option<Hit> {
    let mut values = EdgeValues::<3>::UNKNOWN;
    for (i, e) in params.edges.iter().enumerate() {
        values.compute(i, e, ray);
    }
    decide(ray, points, tri, &mut values, OWN_EDGES)
}

/// `intersect` on the triangle's edge values (`bc`, `ac`, `ab`: those of `values` at
/// `slots`) where they are known, those unknown computed from `params(i)`, the parameters
/// of edge `i`; `values` keeps what the test computed, for the triangles sharing these
/// edges. The same decisions, bit for bit, as `intersect` on the triangle's parameters.
#[inline]
pub fn intersect_sharing<const N: usize>(
    ray: &Ray,
    points: &[Vec3],
    tri: [u32; 3],
    values: &mut EdgeValues<N>,
    slots: [usize; 3],
    mut params: impl FnMut(usize) -> EdgeParams,
) -> Option<Hit> {
    for (i, &slot) in slots.iter().enumerate() {
        if !values.is_known(slot) {
            values.compute(slot, &params(i), ray);
        }
    }
    decide(ray, points, tri, values, slots)
}

/// `intersect` on the triangle's edge values (`bc`, `ac`, `ab`: those of `values` at
/// `slots`), resolving in place those whose sign it needs for sure. Inlined into each
/// test: as a call of its own it saved and restored registers every test and the hit's
/// parameter was not inlined into it (callgrind: 1,615 -> 1,505 instructions a cell step).
#[inline(always)]
fn decide<const N: usize>(
    ray: &Ray,
    points: &[Vec3],
    tri: [u32; 3],
    values: &mut EdgeValues<N>,
    [sa, sb, sc]: [usize; 3],
) -> Option<Hit> {
    // Weight of a vertex = value of the opposite edge, oriented a -> b -> c.
    let p = |v: u32| points[v as usize];
    let (ra, rb, rc) = (values.w[sa], values.w[sb], values.w[sc]);
    // Two values too large for rounding to flip their signs, and of opposite signs (the
    // second edge's taken negated): the ray misses, whatever the exact signs of the
    // others, so they are not computed. This is the common case of a triangle edge-on to
    // the ray (a side face of a cell seen along a grid axis): its edge along the ray has
    // value exactly zero, whose exact evaluation is the slowest one, and the other two
    // cancel. The answer is the one the exact signs below would give, bit for bit. (A
    // value another triangle already resolved is past `exact_sign`: a sure sign here is
    // its sign there too.)
    let sure = ray.sign_bound;
    let sure_pos = ra > sure || rb < -sure || rc > sure;
    let sure_neg = ra < -sure || rb > sure || rc < -sure;
    if sure_pos && sure_neg {
        return None;
    }
    let (a, b, c) = (p(tri[0]), p(tri[1]), p(tri[2]));
    let (wa, exact_a) = values.resolve(sa, ray, b, c);
    let (wb, exact_b) = values.resolve(sb, ray, a, c);
    let (wc, exact_c) = values.resolve(sc, ray, a, b);
    let wb = -wb;
    let nonneg = wa >= 0.0 && wb >= 0.0 && wc >= 0.0;
    let nonpos = wa <= 0.0 && wb <= 0.0 && wc <= 0.0;
    if !(nonneg || nonpos) {
        return None;
    }
    crossing(ray, [a, b, c], [wa, wb, wc], [exact_a, exact_b, exact_c])
}

/// The hit of a ray on the triangle `[a, b, c]` (sorted vertices) whose weights `w`
/// (resolved, `exact` where made exact) have one sign, zeros either: none where the ray
/// lies in its plane.
#[inline(always)]
fn crossing(
    ray: &Ray,
    [a, b, c]: [Vec3; 3],
    [wa, wb, wc]: [f64; 3],
    [exact_a, exact_b, exact_c]: [bool; 3],
) -> Option<Hit> {
    let sum = wa + wb + wc;
    // The sum is the ray's crossing rate through the triangle's plane: within the rounding
    // of the weights of zero, the ray lies in the plane, where the weights mean nothing.
    // Such a triangle is not hit; the faces around take the ray, and the same triangle
    // seen from its other cell decides the same, bit for bit. Weights made exact carry no
    // rounding, so a ray that only grazes a needle triangle (a slope of 1e-9 along a cell
    // 1e-6 thick and 1e3 long) still crosses it, as the cells on either side need.
    // (Bounded only here, for the few triangles the ray passes the sign test of.)
    if !(sum.abs() > rounding_above(ray)) {
        let bound = rounding(ray, exact_a, b, c)
            + rounding(ray, exact_b, a, c)
            + rounding(ray, exact_c, a, b);
        if !(sum.abs() > bound) {
            return None;
        }
    }
    if !sum.is_finite() {
        return None;
    }
    let zeros = u8::from(wa == 0.0) | u8::from(wb == 0.0) << 1 | u8::from(wc == 0.0) << 2;
    Some(Hit {
        t: hit_parameter(ray, [a, b, c], [wa, wb, wc]),
        lambda: [wa / sum, wb / sum, wc / sum],
        on_edge: zeros != 0,
        zeros,
        positive: sum > 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::{edge_params, exact_edge_value, orient3d_without_rounding, EdgeValues};
    use crate::camera::{Camera, Projection};
    use crate::geometry::{add, cross, scale, sub, Vec3};

    fn robust(a: Vec3, b: Vec3, c: Vec3, d: Vec3) -> f64 {
        let p = |v: Vec3| robust::Coord3D {
            x: v[0],
            y: v[1],
            z: v[2],
        };
        robust::orient3d(p(a), p(b), p(c), p(d))
    }

    /// A small deterministic generator (no dependency): xorshift64*.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn the_rounding_free_orientation_is_shewchuks_wherever_it_answers() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let (mut answered, mut zeros) = (0, 0);
        for i in 0..200_000 {
            // Lattice points (dyadic, many coplanar and collinear quadruples), the same
            // moved by an irrational-looking offset, and plain random points.
            let point = |rng: &mut Rng| -> Vec3 {
                match i % 3 {
                    0 => [
                        (rng.next() * 8.0).floor() / 4.0,
                        (rng.next() * 8.0).floor() / 4.0,
                        (rng.next() * 8.0).floor() / 4.0,
                    ],
                    1 => [
                        (rng.next() * 4.0).floor() + 0.1,
                        (rng.next() * 4.0).floor() * 1e-3,
                        (rng.next() * 4.0).floor() * 3.7,
                    ],
                    _ => [rng.next() * 10.0 - 5.0, rng.next(), rng.next() * 1e6],
                }
            };
            let (a, b, c, d) = (
                point(&mut rng),
                point(&mut rng),
                point(&mut rng),
                point(&mut rng),
            );
            let want = robust(a, b, c, d);
            if let Some(got) = orient3d_without_rounding(a, b, c, d) {
                answered += 1;
                zeros += usize::from(got == 0.0);
                assert_eq!(
                    (got > 0.0, got < 0.0),
                    (want > 0.0, want < 0.0),
                    "{a:?} {b:?} {c:?} {d:?}"
                );
                assert_eq!(
                    got.abs().to_bits(),
                    want.abs().to_bits(),
                    "{got} != {want} at {a:?} {b:?} {c:?} {d:?}"
                );
            }
        }
        assert!(
            answered > 50_000 && zeros > 3_000,
            "{answered} answered, {zeros} zeros"
        );
    }

    /// Every sign the filter decides is the exact line's, for a mesh far from its
    /// coordinates' origin (a site in UTM coordinates: 500 km east, 5,000 km north), seen
    /// from close by, in both projections. Each edge passes a ray at a distance swept from
    /// 1e-13 to 1e-5 (its end points rounded to the site's 1e-9 m grid), so that many edge
    /// values fall just above the filter's bound; the exact predicate's sign, for the line
    /// `ray_triangle` decides exactly with, must agree with every one the filter keeps.
    #[test]
    fn far_from_the_origin_the_filter_decides_as_the_exact_line() {
        let site = [500_000.25, 5_000_000.75, 100.5];
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        let (mut kept, mut checked) = (0, 0);
        for projection in [Projection::Perspective, Projection::Orthographic] {
            // Looking west from 20 m east of the site's centre, tilted a little: the
            // northing, the largest coordinate, runs across the rays.
            let cam_to_world = [
                [0.0, 0.1, 0.995, site[0] + 20.0],
                [1.0, 0.0, 0.0, site[1]],
                [0.0, 0.995, -0.1, site[2]],
                [0.0, 0.0, 0.0, 1.0],
            ];
            let frame = match projection {
                Projection::Perspective => [-0.47, 0.47, -0.47, 0.47],
                Projection::Orthographic => [-9.7, 9.7, -9.7, 9.7],
            };
            let corners: Vec<Vec3> = [[-10.0, -10.0, -10.0], [10.0, 10.0, 10.0]]
                .iter()
                .map(|&c| add(site, c))
                .collect();
            let camera = Camera::new(cam_to_world, projection, 16, 16, frame, None, None)
                .unwrap()
                .for_points(&corners);
            let view = camera.view_frame();
            for row in 0..16 {
                for col in 0..16 {
                    let ray = camera.ray(row, col);
                    // Two directions across the ray, and a point on it 20 m on.
                    let side = cross(ray.dir, [0.3, 0.5, 0.7]);
                    let up = cross(ray.dir, side);
                    let on = add(ray.origin, scale(ray.dir, 20.0));
                    for k in 0..32 {
                        let miss = 1e-13
                            * 10f64.powf(8.0 * rng.next())
                            * if k % 2 == 0 { 1.0 } else { -1.0 };
                        let centre = add(on, scale(side, miss));
                        let half = scale(up, 0.5 + rng.next());
                        let (p, q) = (sub(centre, half), add(centre, half));
                        let mut values = EdgeValues::<1>::UNKNOWN;
                        let decided = values.resolve_edge(
                            0,
                            &ray,
                            || (p, q),
                            |(p, q)| edge_params(&view, p, q),
                        );
                        let (exact, _) = exact_edge_value(&ray, p, q);
                        checked += 1;
                        if decided.abs() > ray.sign_bound {
                            kept += 1;
                        }
                        assert_eq!(
                            (decided > 0.0, decided < 0.0),
                            (exact > 0.0, exact < 0.0),
                            "{projection:?} pixel ({row}, {col}): the filter kept {decided:e} (bound {:e}), the exact line gives {exact:e}",
                            ray.sign_bound
                        );
                    }
                }
            }
        }
        // Most values are the filter's own: the sweep reaches well past the bound.
        assert!(kept > checked / 2, "{kept} of {checked} kept by the filter");
    }
}
