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
//!
//! What each method can do is written once, in `Method::capabilities`: the core's checks
//! read it, and so, through `cellcast_core.METHOD_CAPABILITIES`, do the add-on's menus,
//! the fixtures, the tests and the benchmarks.

use crate::cell_types::{CellType, ALL_CELL_TYPES};
use crate::error::{parse_name, InputError, Result};
use crate::integration::{Integration, Interpolation};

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

    /// What this method can do (Python's `cellcast_core.METHOD_CAPABILITIES[name]`).
    pub fn capabilities(self) -> Capabilities {
        const BOTH: &[Interpolation] = &[Interpolation::Faces, Interpolation::Cell];
        match self {
            Method::Eme | Method::Me => Capabilities {
                robust: true,
                marks_folds: true,
                cell_types: &ALL_CELL_TYPES,
                interpolations: BOTH,
                several_volumes: true,
                default_interpolation: Interpolation::Cell,
                integrations: &Integration::ALL,
            },
            Method::Bunyk => Capabilities {
                robust: false,
                marks_folds: true,
                cell_types: &[CellType::Tetra],
                interpolations: &[Interpolation::Faces],
                several_volumes: true,
                default_interpolation: Interpolation::Faces,
                integrations: &Integration::ALL,
            },
            Method::Zsweep => Capabilities {
                robust: true,
                marks_folds: false,
                cell_types: &ALL_CELL_TYPES,
                interpolations: &[Interpolation::Faces],
                several_volumes: false,
                default_interpolation: Interpolation::Faces,
                integrations: &Integration::ALL,
            },
            Method::Reference => Capabilities {
                robust: false,
                marks_folds: false,
                cell_types: &ALL_CELL_TYPES,
                interpolations: &[Interpolation::Cell],
                several_volumes: true,
                default_interpolation: Interpolation::Cell,
                integrations: &Integration::ALL,
            },
        }
    }

    /// The interpolation a render of this method uses when none is asked for (Python's
    /// `interpolation=None`).
    pub fn default_interpolation(self) -> Interpolation {
        self.capabilities().default_interpolation
    }

    /// Refuses an interpolation this method does not take, naming the methods that do.
    pub fn check_interpolation(self, interpolation: Interpolation) -> Result<()> {
        let own = self.capabilities().interpolations;
        if own.contains(&interpolation) {
            return Ok(());
        }
        let why = if own == [Interpolation::Faces] {
            "interpolates between faces"
        } else {
            "follows each cell's own interpolation"
        };
        Err(InputError::new(format!(
            "interpolation={:?} is for the ray casters {} ({:?} {why})",
            interpolation.name(),
            methods_in_words(|c| c.interpolations.contains(&interpolation), "and"),
            self.name()
        )))
    }

    pub fn parse(name: &str) -> Result<Method> {
        parse_name("method", name, &Method::ALL, Method::name)
    }
}

/// What a method can do: the one source of these subsets.
#[derive(Clone, Copy, Debug)]
pub struct Capabilities {
    /// Loses no ray through a vertex, along an edge or across a face (section 3.3): EME
    /// and ME by their degenerate handling, ZSweep by its sweep. Bunyk's single-precision
    /// stepping loses some (measured, not required); the reference steps through the
    /// cells and may miss one a ray crosses for less than its step.
    pub robust: bool,
    /// Marks failed the rays through cells that fold over a neighbour (`folds`): the ray
    /// casters, whose march steps through each cell; ZSweep's sweep and the reference's
    /// point location see the overlap unmarked.
    pub marks_folds: bool,
    /// The cell types it renders (Bunyk et al.: tetrahedra only, as the original).
    pub cell_types: &'static [CellType],
    /// The interpolations it takes: the baselines interpolate between faces only, the
    /// reference always follows each cell's own, EME and ME take both.
    pub interpolations: &'static [Interpolation],
    /// The integration rules it takes (the reference takes them all and integrates each
    /// segment adaptively whichever is asked).
    pub integrations: &'static [Integration],
    /// Several volumes in one image (`render_scene`); ZSweep sweeps one mesh.
    pub several_volumes: bool,
    /// The interpolation used when none is asked for: the cell's own for EME and ME
    /// (within 1/255 of the reference on hexahedra, wedges and pyramids, at about 1.3
    /// times the faces' time) and the reference, the faces' for the paper's baselines.
    pub default_interpolation: Interpolation,
}

/// The names of the methods `which` picks, quoted, in words: "a", "a and b", "a, b and c"
/// (`and` is the last word between them).
pub fn methods_in_words(which: impl Fn(&Capabilities) -> bool, and: &str) -> String {
    let names: Vec<String> = Method::ALL
        .into_iter()
        .filter(|m| which(&m.capabilities()))
        .map(|m| format!("{:?}", m.name()))
        .collect();
    match names.as_slice() {
        [] => String::new(),
        [one] => one.clone(),
        [rest @ .., last] => format!("{} {and} {last}", rest.join(", ")),
    }
}
