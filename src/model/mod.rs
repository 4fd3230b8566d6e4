//! The speed model of Nowicki, Cowan & Mann, "Analysis of Speed in Traditional Animation",
//! as specified in `docs/MODEL.md`.
//!
//! - [`normalize`]: Eq. 1-2 (normalized speed δ, normalized time t̂) and Δ, the least-squares
//!   slope of δ over t̂ (the *average normalized acceleration*).
//! - [`coefficients`]: Eq. 3, the cubic δ(t̂, Δ) with coefficient polynomials from Table 2.
//! - [`spacing`]: Eq. 4, from model speeds back to arc-length fractions, time-weighted for
//!   non-uniform steps, with the negative-step guard ([`Spacing::Literal`]).
//! - [`calibrated`]: the spacing whose measured Δ is the requested Δ on every grid
//!   ([`Spacing::Calibrated`]); the model carries which one [`arc_fractions`] gives.
//! - [`family`]: the calibrated spacing as one tabulated, factored family of curves in its
//!   parameter (for segment costs over Δ).
//! - [`polynomial`]: the literal spacing as polynomials in Δ on a given grid (for exact fits
//!   and segment costs over Δ).

pub mod calibrated;
pub mod coefficients;
pub mod family;
pub mod normalize;
pub mod polynomial;
pub mod spacing;

pub use coefficients::SpeedModel;
pub use normalize::measure_accel;
pub use spacing::{arc_fractions, Spacing};

use serde::Serialize;

/// The paper's subsequence categories (section 5.3), plus `Still` for zero-length subsequences.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Category {
    /// Decelerating into a key-frame (Δ below the ease-in threshold).
    EaseIn,
    /// Neither.
    Even,
    /// Accelerating away from a key-frame (Δ above the ease-out threshold).
    EaseOut,
    /// The part does not move.
    Still,
}

impl Category {
    /// The name used in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Category::EaseIn => "ease-in",
            Category::Even => "even",
            Category::EaseOut => "ease-out",
            Category::Still => "still",
        }
    }
}
