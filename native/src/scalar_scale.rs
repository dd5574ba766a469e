//! The scale a transfer function's table is evenly spaced on: the scalar itself (linear) or
//! its logarithm, for fields spanning decades (densities, concentrations, turbulence
//! quantities), so that a colour map spreads its colours over every decade and not over the
//! last one.

use crate::error::{parse_name, Result};

/// How a transfer function's table is spaced over its scalar range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScalarScale {
    Linear,
    Log,
}

impl ScalarScale {
    /// Every scale, in the order callers list them (Python's `cellcast_core.SCALES`).
    pub const ALL: [ScalarScale; 2] = [ScalarScale::Linear, ScalarScale::Log];

    pub fn name(self) -> &'static str {
        match self {
            ScalarScale::Linear => "linear",
            ScalarScale::Log => "log",
        }
    }

    pub fn parse(name: &str) -> Result<ScalarScale> {
        parse_name("scale", name, &ScalarScale::ALL, ScalarScale::name)
    }

    /// The coordinate the table is evenly spaced in. On a logarithmic scale a scalar that is
    /// not positive lies below every positive one: minus infinity, clamped to the first entry.
    #[inline]
    pub fn map(self, s: f64) -> f64 {
        match self {
            ScalarScale::Linear => s,
            ScalarScale::Log if s > 0.0 => s.ln(),
            ScalarScale::Log => f64::NEG_INFINITY,
        }
    }

    /// The scalar at mapped coordinate `m` (the inverse of `map`).
    #[inline]
    pub fn unmap(self, m: f64) -> f64 {
        match self {
            ScalarScale::Linear => m,
            ScalarScale::Log => m.exp(),
        }
    }
}
