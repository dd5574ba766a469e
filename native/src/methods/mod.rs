//! The five methods, one module each, and the one list of them.
//!
//! - `eme`: EME-Raycast (section 3.2), the default: no face array, parameters recomputed;
//! - `me`: ME-Raycast (section 3.1): faces created on demand in `Faces_VEC`;
//! - `bunyk`: Bunyk et al., the paper's ray-casting baseline;
//! - `zsweep`: ZSweep, its projective baseline;
//! - `reference`: an independent renderer, slow, to check the others against.
//!
//! The three ray casters differ only in their `FaceSource` and share the march of
//! `traversal`. Each module's `render` takes the `Scene` (and, for ME and Bunyk, what
//! they keep with the mesh between renders) and returns its tiles and the bytes of its
//! own structures; `render::render` picks the method and assembles the image.

use crate::error::{parse_name, Result};
use crate::integration::Interpolation;

pub mod bunyk;
pub mod eme;
pub mod me;
pub mod reference;
pub mod zsweep;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// ME-Raycast: faces created on demand in `Faces_VEC` (section 3.1).
    Me,
    /// EME-Raycast: no face array, parameters recomputed (section 3.2).
    Eme,
    /// Bunyk et al., the baseline: all faces, single precision, no degenerate handling.
    Bunyk,
    /// ZSweep, the projective baseline: a depth sweep filling per-pixel lists.
    Zsweep,
    /// The independent reference: point location and adaptive quadrature, slow.
    Reference,
}

impl Method {
    /// Every method, in the order callers list them (Python's `cellcast_core.METHODS`).
    pub const ALL: [Method; 5] = [
        Method::Eme,
        Method::Me,
        Method::Bunyk,
        Method::Zsweep,
        Method::Reference,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::Me => "me",
            Method::Eme => "eme",
            Method::Bunyk => "bunyk",
            Method::Zsweep => "zsweep",
            Method::Reference => "reference",
        }
    }

    /// The interpolation a render of this method uses when none is asked for (Python's
    /// `interpolation=None`): the cell's own for the ray casters that follow it (EME,
    /// ME: within 1/255 of the reference on hexahedra, wedges and pyramids, at about
    /// 1.3 times the faces' time) and for the reference, which always does; the
    /// faces' for the paper's baselines, which interpolate between faces only.
    pub fn default_interpolation(self) -> Interpolation {
        match self {
            Method::Eme | Method::Me | Method::Reference => Interpolation::Cell,
            Method::Bunyk | Method::Zsweep => Interpolation::Faces,
        }
    }

    pub fn parse(name: &str) -> Result<Method> {
        parse_name("method", name, &Method::ALL, Method::name)
    }
}
