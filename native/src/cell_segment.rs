//! The field along a ray's segment through a hexahedron, wedge or pyramid the cell's own
//! way (`Interpolation::Cell`), handed to the integrator as linear spans with a bound on
//! their error, instead of at fixed samples.
//!
//! Along a straight path in local coordinates every kind's field is a cubic (a product of
//! at most three coordinates, each linear: `cell_interpolation::along`). The ray is
//! straight in space, so its local coordinates u(t) are linear exactly where the cell's
//! map is affine (parallelepipeds, prisms with translated ends: most cells of structured
//! and CFD grids), and close to linear where the cell is nearly so. So, per segment:
//!
//! 1. The map is linearised at the cell's centre. Its tangent's inverse gives local
//!    coordinates that differ from the true ones by at most `|J^-1| * nonlinearity` (the
//!    tangent's remainder over the cell, `CellMap::nonlinearity`), which the field's
//!    gradient bound turns into a bound on the field error. Where that is within half the
//!    tolerance the segment is the tangent's straight path: no Newton iteration at all.
//! 2. Otherwise the ends are located by Newton's method from the tangent's guesses (one
//!    or two iterations, stopped once what is left is worth a 64th of the tolerance), and
//!    the path between them is taken as straight where a bound on its departure from
//!    the chord (from the map's non-linear coefficients) is worth at most half the
//!    tolerance, or else where one Newton step from the straight path's middle moves the
//!    field by at most that (a smooth path departs from its chord most near the middle);
//!    a piece that bends more is halved there (at most `MAX_DEPTH` times).
//! 3. Each straight piece's cubic is cut into `n` equal linear spans, `n` the fewest
//!    within the other half of the tolerance (a chord errs by at most `max|f''| h^2 / 8`;
//!    f'' is linear, so its largest size is at an end), each lowered to the cubic's mean
//!    over it: one span in most cells, where the field varies little across the cell.
//!    On a logarithmic scale the tolerance shrinks with the field (the table moves by
//!    ds / s per change ds): steps 1 and 2 take the one of the cell's lowest value, and
//!    a span is halved again where its own field is lower than the piece's top.
//!
//! The integrators then take each span as they take a segment between faces (linear
//! field), so the cost over the paper's face interpolation is the map's set-up and a
//! few spans, not the eight Newton solves from a cold start per segment of sampling.
//! Where the map cannot be inverted (a singular Jacobian, a flat or collapsed cell) the
//! segment is the faces' linear one.
//!
//! Why the centre's tangent and not the hit triangles' barycentrics for the first guess:
//! it is exact for affine cells just the same, it needs nothing of how the ray came into
//! the cell (through a face, from a `Use_Set` scan at an edge, from inside the volume),
//! and its remainder gives the bound of step 1, which is what lets most cells skip
//! Newton's method altogether.

use crate::cell_interpolation::{
    along, centre, field_bounds, field_monomials, gradient_bound, solve3, CellMap, Monomials,
};
use crate::compositing::SegmentSink;
use crate::geometry::{add, cross, dot, scale, sub, Vec3};
use crate::integration::Integrator;
use crate::mesh::Mesh;
use crate::ray::Ray;
use crate::scalar_scale::ScalarScale;
use crate::transfer::TransferFunction;

/// Halvings of a segment whose local path bends, at the most (64 pieces).
const MAX_DEPTH: u32 = 6;
/// Linear spans per straight piece, at the most.
const MAX_SPANS: usize = 64;
/// The field error allowed along a segment, as a fraction of the transfer function's
/// range divided by its steepness (`TransferFunction::steepness`, at least 1). A field
/// error of that fraction changes an emitted colour channel by at most 1/512 (half an
/// 8-bit level) and the extinction by at most 1/512 of its largest, at the worst point
/// of the worst span. The image errs far less: the spans keep the cubic's mean (see
/// `straight`), so the errors of a span cancel to first order in the colour and optical
/// depth it adds up, instead of adding up one-signed along a convex field. Measured
/// (bench/accuracy_bench.py, the room fire): 3.4e-4 against the reference, the same as
/// at a quarter of this tolerance (what is left is pre-integration's); at 16 times this
/// tolerance one span a segment suffices, and a trilinear field's integral along a ray
/// (tests/test_cell_interpolation.py) is off by more than 1e-4.
const FIELD_FRACTION: f64 = 1.0 / 512.0;

/// The field error allowed along a segment of a render through a transfer function (see
/// FIELD_FRACTION), where the field is about some value.
#[derive(Clone, Copy, Debug)]
pub struct FieldTolerance {
    /// On a linear scale the tolerance; on a logarithmic one, the tolerance per unit of field.
    per_unit: f64,
    /// The logarithmic scale's range (None on a linear scale): there a change ds of the
    /// field moves ln(s) by ds / s, so the tolerance is `per_unit` times the field (the
    /// range's width in ln(s) is the linear scale's width), the table flat below `lo` and
    /// above `hi`.
    log_range: Option<(f64, f64)>,
}

/// The field tolerance of a render through `tf` (see `FieldTolerance`).
pub fn field_tolerance(tf: &TransferFunction) -> FieldTolerance {
    let (lo, hi) = tf.range();
    let (width, log_range) = match tf.scale() {
        ScalarScale::Linear => (hi - lo, None),
        ScalarScale::Log => ((hi / lo).ln(), Some((lo, hi))),
    };
    FieldTolerance {
        per_unit: width * FIELD_FRACTION / tf.steepness().max(1.0),
        log_range,
    }
}

impl FieldTolerance {
    /// The tolerance over cell `cell` of `mesh` (its lowest field's, see `within`).
    #[inline]
    fn in_cell(&self, mesh: &Mesh, cell: usize) -> f64 {
        match self.log_range {
            None => self.per_unit,
            Some(_) => {
                let (low, high) = field_bounds(mesh, cell);
                self.within(low, high)
            }
        }
    }

    /// How many times a span of `straight` may be halved where its own field needs a
    /// smaller tolerance than its cell's lowest: on a linear scale none is smaller.
    #[inline]
    fn halvings(&self) -> u32 {
        if self.log_range.is_some() {
            MAX_SPAN_DEPTH
        } else {
            0
        }
    }

    /// Where the field is no lower than `low` and no higher than `high`: on a logarithmic
    /// scale the tolerance at `low` (at the range's low end for anything below it), and no
    /// bound at all where the whole stretch lies below the range, where the table is flat.
    #[inline]
    fn within(&self, low: f64, high: f64) -> f64 {
        match self.log_range {
            None => self.per_unit,
            Some((lo, _)) if high <= lo => f64::INFINITY,
            Some((lo, hi)) => self.per_unit * low.clamp(lo, hi),
        }
    }
}

/// The rows of the inverse of the matrix with columns `m` (its adjugate over its
/// determinant); None when it is singular.
#[inline]
fn inverse([c0, c1, c2]: [Vec3; 3]) -> Option<[Vec3; 3]> {
    let rows = [cross(c1, c2), cross(c2, c0), cross(c0, c1)];
    let det = dot(c0, rows[0]);
    let k = 1.0 / det;
    (det.abs() > 1e-300).then_some([scale(rows[0], k), scale(rows[1], k), scale(rows[2], k)])
}

#[inline]
fn apply(rows: &[Vec3; 3], v: Vec3) -> Vec3 {
    [dot(rows[0], v), dot(rows[1], v), dot(rows[2], v)]
}

#[inline]
fn max_abs(v: Vec3) -> f64 {
    v[0].abs().max(v[1].abs()).max(v[2].abs())
}

#[inline]
fn lerp(a: Vec3, b: Vec3, s: f64) -> Vec3 {
    add(a, scale(sub(b, a), s))
}

/// Hands `out` the segment of `ray` through cell `cell` from `from` to `to` ((parameter,
/// field between faces) pairs: only the parameters are used, unless the cell's map
/// cannot be inverted), its field the cell's own to within `field_tolerance` (over the
/// cell's range of field; each span's own, see `straight`). Returns whether nothing beyond
/// can be seen (as `SegmentSink::span`).
#[allow(clippy::too_many_arguments)] // what one segment is, each named: a struct of them would be built per segment of every ray
pub fn composite<K: SegmentSink>(
    out: &mut K,
    integrator: &Integrator<'_>,
    ray: &Ray,
    mesh: &Mesh,
    cell: usize,
    from: (f64, f64),
    to: (f64, f64),
    field_tolerance: FieldTolerance,
) -> bool {
    let tolerance = field_tolerance.in_cell(mesh, cell);
    let map = CellMap::of(mesh, cell);
    let field = field_monomials(mesh, cell);
    let slope = gradient_bound(&field);
    let at = |t: f64| add(ray.origin, scale(ray.dir, t));
    let (t0, t1) = (from.0, to.0);
    let half = 0.5 * tolerance;
    let uc = centre(map.kind);
    let (xc, jc) = map.point_and_jacobian(uc);
    let Some(inv) = inverse(jc) else {
        return out.span(integrator, ray, from, to);
    };
    let tangent = |p: Vec3| add(uc, apply(&inv, sub(p, xc)));
    let (g0, g1) = (tangent(at(t0)), tangent(at(t1)));
    let inv_norm = inv
        .iter()
        .map(|r| r[0].abs() + r[1].abs() + r[2].abs())
        .fold(0.0, f64::max);
    if slope * inv_norm * map.nonlinearity() <= half {
        return straight(
            out,
            integrator,
            ray,
            &field,
            (t0, g0),
            (t1, g1),
            field_tolerance,
        );
    }
    // Local coordinates to within a 64th of the tolerance's worth of field. After a
    // Newton step d, what is left is about |J^-1 x''[d, d]| / 2, and in the unit cube
    // |x''[d, d]| <= 6 * nonlinearity * |d|^2 (ab, ac and bc give 2 d_i d_j, abc three
    // such terms): so a step from a close guess is often the last, with no evaluation
    // after it to confirm it. (J is taken at the centre: a first-order estimate.)
    let settled = (tolerance / (64.0 * slope)).max(1e-13);
    let contraction = 3.0 * inv_norm * map.nonlinearity();
    let locate = |t: f64, guess: Vec3| map.locate_within(at(t), guess, settled, contraction);
    let (Some(u0), Some(u1)) = (locate(t0, g0), locate(t1, g1)) else {
        return out.span(integrator, ray, from, to);
    };
    // Depth-first over the halvings, the front half first: at most one pending piece
    // per level besides the current one.
    let mut stack = [(0.0, [0.0; 3], 0.0, [0.0; 3], 0u32); MAX_DEPTH as usize + 2];
    stack[0] = (t0, u0, t1, u1, 0);
    let mut pending = 1;
    while pending > 0 {
        pending -= 1;
        let (ta, ua, tb, ub, depth) = stack[pending];
        // Along the true path x(u(t)) is straight, so u'' = -J^-1 x''[u', u']: the path
        // departs from its chord by at most |u''| / 8 over the piece, within
        // contraction * |ub - ua|^2 / 4. Where that is worth less than half the
        // tolerance the piece is straight with no evaluation to check it.
        let chord = max_abs(sub(ub, ua));
        if depth < MAX_DEPTH && slope * 0.25 * contraction * chord * chord > half {
            // One Newton step from the straight path's middle measures how far the true
            // path bends away from it there; it is also the first step towards the true
            // middle, where a piece that bends too much is halved.
            let tm = 0.5 * (ta + tb);
            let pm = at(tm);
            let guess = lerp(ua, ub, 0.5);
            let (x, jac) = map.point_and_jacobian(guess);
            let bend = solve3(jac, sub(pm, x));
            if bend.is_none_or(|step| slope * max_abs(step) > half) {
                if let Some(um) = bend.and_then(|step| locate(tm, add(guess, step))) {
                    stack[pending] = (tm, um, tb, ub, depth + 1);
                    stack[pending + 1] = (ta, ua, tm, um, depth + 1);
                    pending += 2;
                    continue;
                }
            }
        }
        if straight(
            out,
            integrator,
            ray,
            &field,
            (ta, ua),
            (tb, ub),
            field_tolerance,
        ) {
            return true;
        }
    }
    false
}

/// Hands `out` the field along the straight local path from `ua` (at parameter `ta`) to
/// `ub` (at `tb`) as the fewest equal linear spans within half the field tolerance of it,
/// each the chord of the cubic lowered by the chord's mean excess (Simpson's rule, exact
/// for a cubic), so that each span has the cubic's own mean: the optical depth of a linear
/// transfer function comes out exact, where chords alone would add up one-signed errors
/// along a convex field. On a logarithmic scale the spans are those of the tolerance at
/// the path's higher end, the loosest, each halved again (`lowered_span`) where its own
/// field is low enough to need it: a path from near zero to the range's top needs fine
/// spans only near zero, not along all its length. Returns whether nothing beyond can be
/// seen.
fn straight<K: SegmentSink>(
    out: &mut K,
    integrator: &Integrator<'_>,
    ray: &Ray,
    field: &Monomials,
    (ta, ua): (f64, Vec3),
    (tb, ub): (f64, Vec3),
    field_tolerance: FieldTolerance,
) -> bool {
    let cubic = Cubic(along(field, ua, sub(ub, ua)));
    let high = cubic.at(0.0).max(cubic.at(1.0));
    let tolerance = 0.5 * field_tolerance.within(high, high);
    // A chord of a span of length h departs from the cubic by at most max|f''| h^2 / 8,
    // and so does its mean excess: the lowered chord is within twice that (within it
    // where f'' keeps its sign). f'' = 2 k2 + 6 k3 s is linear: largest at an end. A NaN
    // field gives one span, which the integrators take as transparent.
    let curvature = cubic.curvature(0.0, 1.0);
    // (Rounded up by hand: without SSE4.1, `ceil` is a call into libm, a tenth of this
    // function's time.)
    let root = (curvature / (4.0 * tolerance)).sqrt();
    let whole = root as usize; // NaN: 0, infinite: usize::MAX
    let spans = whole
        .saturating_add(usize::from((whole as f64) < root))
        .clamp(1, MAX_SPANS);
    let step = 1.0 / spans as f64;
    let at_t = |s: f64| ta + s * (tb - ta);
    let mut sa = 0.0;
    for i in 1..=spans {
        let sb = i as f64 * step;
        let span = Span {
            sa,
            sb,
            ta: if i == 1 { ta } else { at_t(sa) },
            tb: if i == spans { tb } else { at_t(sb) },
        };
        if lowered_span(
            out,
            integrator,
            ray,
            &cubic,
            span,
            field_tolerance,
            field_tolerance.halvings(),
        ) {
            return true;
        }
        sa = sb;
    }
    false
}

/// The field along a straight local path: k0 + k1 s + k2 s^2 + k3 s^3 for s in [0, 1].
struct Cubic([f64; 4]);

impl Cubic {
    #[inline]
    fn at(&self, s: f64) -> f64 {
        let [k0, k1, k2, k3] = self.0;
        k0 + s * (k1 + s * (k2 + s * k3))
    }

    /// The largest |f''| over [sa, sb] (f'' is linear: at an end).
    #[inline]
    fn curvature(&self, sa: f64, sb: f64) -> f64 {
        let [_, _, k2, k3] = self.0;
        (2.0 * k2 + 6.0 * k3 * sa)
            .abs()
            .max((2.0 * k2 + 6.0 * k3 * sb).abs())
    }
}

/// A span of a straight path: from `sa` to `sb` of the path, at ray parameters `ta`, `tb`.
#[derive(Clone, Copy)]
struct Span {
    sa: f64,
    sb: f64,
    ta: f64,
    tb: f64,
}

/// Halvings of a span of `straight` at the most, on a logarithmic scale (64 pieces).
const MAX_SPAN_DEPTH: u32 = 6;

/// Hands `out` the span's lowered chord (see `straight`), or its halves where its chord
/// errs by more than a quarter of the tolerance at its own lowest field (`FieldTolerance::
/// within`: a logarithmic scale's, which shrinks with the field; on a linear scale the
/// spans of `straight` already meet it). Returns whether nothing beyond can be seen.
fn lowered_span<K: SegmentSink>(
    out: &mut K,
    integrator: &Integrator<'_>,
    ray: &Ray,
    cubic: &Cubic,
    span: Span,
    field_tolerance: FieldTolerance,
    halvings: u32,
) -> bool {
    let Span { sa, sb, ta, tb } = span;
    let (fa, fb) = (cubic.at(sa), cubic.at(sb));
    let h = sb - sa;
    let chord_error = cubic.curvature(sa, sb) * h * h / 8.0;
    if halvings > 0
        && chord_error
            > 0.25 * field_tolerance.within(fa.min(fb) - chord_error, fa.max(fb) + chord_error)
    {
        let (sm, tm) = (0.5 * (sa + sb), 0.5 * (ta + tb));
        return lowered_span(
            out,
            integrator,
            ray,
            cubic,
            Span {
                sa,
                sb: sm,
                ta,
                tb: tm,
            },
            field_tolerance,
            halvings - 1,
        ) || lowered_span(
            out,
            integrator,
            ray,
            cubic,
            Span {
                sa: sm,
                sb,
                ta: tm,
                tb,
            },
            field_tolerance,
            halvings - 1,
        );
    }
    let excess = (2.0 / 3.0) * (0.5 * (fa + fb) - cubic.at(0.5 * (sa + sb)));
    out.span(integrator, ray, (ta, fa - excess), (tb, fb - excess))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sink that keeps the spans it is handed.
    #[derive(Default)]
    struct Spans(Vec<((f64, f64), (f64, f64))>);

    impl SegmentSink for Spans {
        fn span(&mut self, _: &Integrator<'_>, _: &Ray, from: (f64, f64), to: (f64, f64)) -> bool {
            self.0.push((from, to));
            false
        }
        fn alpha(&self) -> f64 {
            0.0
        }
    }

    #[test]
    fn spans_keep_the_cubics_integral_within_the_tolerance() {
        // A hexahedron's field x y z along the local path from (0.1, 0.2, 0) to (0.6, 0.55, 1).
        let field = monomials_of_xyz();
        let (ua, ub) = ([0.1, 0.2, 0.0], [0.6, 0.55, 1.0]);
        let tf = TransferFunction::new(&[[1.0; 4]], (0.0, 1.0), 1.0).unwrap();
        let integrator = Integrator::Average(&tf);
        let ray = Ray {
            origin: [0.0; 3],
            dir: [0.0, 0.0, 1.0],
            param: [0.0; 3],
            dir_len2: 1.0,
            depth_per_t: 1.0,
            t_min: 0.0,
            t_max: f64::INFINITY,
            through: [0.0, 0.0, 1.0],
            reach: 1.0,
            sign_bound: 0.0,
            cut_face: None,
        };
        let cubic = |s: f64| (0.1 + 0.5 * s) * (0.2 + 0.35 * s) * s;
        for tolerance in [1e-2, 1e-3, 1e-4] {
            let mut out = Spans::default();
            let field_tolerance = FieldTolerance {
                per_unit: 2.0 * tolerance,
                log_range: None,
            };
            straight(
                &mut out,
                &integrator,
                &ray,
                &field,
                (2.0, ua),
                (4.0, ub),
                field_tolerance,
            );
            let n = out.0.len();
            assert!((1..=MAX_SPANS).contains(&n));
            // Each span within the tolerance of the cubic (at its ends and middle; within
            // half of it where f'' keeps its sign, as here), and
            // the spans' integral the cubic's (over t in [2, 4]).
            let mut integral = 0.0;
            for &((t0, s0), (t1, s1)) in &out.0 {
                for f in [0.0, 0.5, 1.0] {
                    let t = t0 + f * (t1 - t0);
                    assert!((s0 + f * (s1 - s0) - cubic((t - 2.0) / 2.0)).abs() <= 0.5 * tolerance);
                }
                integral += 0.5 * (s0 + s1) * (t1 - t0);
            }
            let exact = 2.0 * (0.02 / 2.0 + 0.135 / 3.0 + 0.175 / 4.0);
            assert!((integral - exact).abs() < 1e-12, "{integral} {exact}");
            assert!(
                out.0.windows(2).all(|w| w[0].1 .0 == w[1].0 .0)
                    && out.0[0].0 .0 == 2.0
                    && out.0[n - 1].1 .0 == 4.0
            );
        }
    }

    fn monomials_of_xyz() -> Monomials {
        // abc alone: the trilinear interpolation of x y z over the unit cube.
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    }
}
