//! Which pixel centres of a row a projected triangle may cover: a conservative 2D test
//! that lets `surface_depth` skip the pixels of a triangle's bounding box its exact
//! ray/triangle test would miss, without ever skipping one it would hit.
//!
//! The triangle's projection (continuous pixel coordinates, centres at integers) is the
//! intersection of three half-planes, one per edge; each is widened by `MARGIN` pixels,
//! far more than projection and ray generation can round apart (the bounding box allows
//! 0.01). A triangle whose 2D orientation rounding could get wrong, or whose projection
//! reaches so far out that rounding grows towards the margin, has no `Coverage`: every
//! pixel of its box is then tested.

/// How far (in pixels) outside the projected triangle a pixel centre may lie and still be
/// tested exactly.
const MARGIN: f64 = 0.1;

/// Projected coordinates beyond this many pixels are not trusted to `MARGIN`.
const LARGEST: f64 = 1e6;

/// The widened half-planes of a projected triangle: a pixel centre (col, row) may be
/// covered when `e[0] * col + e[1] * row + e[2] >= 0` for each of the three edges `e`,
/// `(e[0], e[1])` a unit normal pointing inwards.
#[derive(Clone, Copy, Debug)]
pub struct Coverage {
    edges: [[f64; 3]; 3],
}

impl Coverage {
    /// The coverage of the triangle projected to `corners` (col, row), or None when the
    /// 2D test cannot be trusted (a triangle nearly edge-on, or projected very far out).
    pub fn new(corners: [(f64, f64); 3]) -> Option<Coverage> {
        let largest = corners
            .iter()
            .fold(0.0f64, |m, &(x, y)| m.max(x.abs()).max(y.abs()));
        if !(largest <= LARGEST) {
            return None;
        }
        let [p, q, r] = corners;
        let (e1, e2) = ((q.0 - p.0, q.1 - p.1), (r.0 - p.0, r.1 - p.1));
        let area2 = e1.0 * e2.1 - e1.1 * e2.0;
        let (l1, l2) = (e1.0.hypot(e1.1), e2.0.hypot(e2.1));
        // Rounding of the differences (relative to `largest`) and of the products.
        let doubt = 1e-12 * (largest + 1.0) * (l1 + l2 + 1.0);
        if !(area2.abs() > doubt) {
            return None;
        }
        let sign = area2.signum();
        let edge = |a: (f64, f64), b: (f64, f64)| {
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len = dx.hypot(dy);
            let (nx, ny) = (-dy * sign / len, dx * sign / len);
            [nx, ny, MARGIN - (nx * a.0 + ny * a.1)]
        };
        Some(Coverage {
            edges: [edge(p, q), edge(q, r), edge(r, p)],
        })
    }

    /// The inclusive column range of `row` within `cols` (inclusive) whose centres may be
    /// covered, or None.
    pub fn row_span(&self, row: f64, cols: (usize, usize)) -> Option<(usize, usize)> {
        let (mut lo, mut hi) = (cols.0 as f64, cols.1 as f64);
        for e in &self.edges {
            // e0 col >= -(e1 row + e2), widened once more by the margin against the
            // rounding of this bound (coordinates are under `LARGEST`).
            let rest = e[1] * row + e[2] + MARGIN;
            if e[0] > 0.0 {
                lo = lo.max((-rest / e[0]).ceil());
            } else if e[0] < 0.0 {
                hi = hi.min((-rest / e[0]).floor());
            } else if rest < 0.0 {
                return None;
            }
        }
        (lo <= hi).then_some((lo as usize, hi as usize))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn covered(c: &Coverage, row: usize, cols: (usize, usize)) -> Vec<usize> {
        c.row_span(row as f64, cols)
            .map_or(vec![], |(a, b)| (a..=b).collect())
    }

    #[test]
    fn spans_hold_the_triangle_and_its_margin_in_either_orientation() {
        for corners in [
            [(0.0, 0.0), (10.0, 0.0), (0.0, 10.0)],
            [(0.0, 0.0), (0.0, 10.0), (10.0, 0.0)],
        ] {
            let c = Coverage::new(corners).unwrap();
            // Row 3: x + y <= 10 holds columns 0..=7, column 7 on the edge's other side
            // by 0 (on it: 7 + 3 = 10).
            assert_eq!(covered(&c, 3, (0, 20)), (0..=7).collect::<Vec<_>>());
            // Within the margin of the hypotenuse: (8, 2.05) is 0.035 outside.
            assert!(c.row_span(2.05, (0, 20)).unwrap().1 >= 7);
            assert!(covered(&c, 11, (0, 20)).is_empty());
            assert_eq!(covered(&c, 0, (2, 5)), vec![2, 3, 4, 5]);
        }
    }

    #[test]
    fn far_out_or_edge_on_projections_are_not_trusted() {
        assert!(Coverage::new([(0.0, 0.0), (2e6, 0.0), (0.0, 1.0)]).is_none());
        assert!(Coverage::new([(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)]).is_none());
        assert!(Coverage::new([(0.0, 0.0), (f64::NAN, 1.0), (2.0, 2.0)]).is_none());
    }
}
