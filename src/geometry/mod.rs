//! Geometry of trajectories (maths only, no glTF): the curve a `translation` channel traces,
//! and its arc length.
//!
//! - [`segment`]: one piece between two keys: a line (LINEAR) or the glTF cubic Hermite
//!   (CUBICSPLINE), with the [`ParamCurveArclen`] trait (explicit `accuracy`, as in kurbo).
//! - [`gauss_legendre`]: the quadrature rule used for Hermite lengths.
//! - [`steps`]: distances between consecutive points (two square roots at a time).
//! - [`path`]: a whole channel: segments, a cumulative arc-length table, time ↔ arc length.
//! - [`measure`]: the arc length of a rotation, scale or weights channel, as a 1-D [`Path`].

pub mod gauss_legendre;
pub mod measure;
pub mod path;
pub mod segment;
pub mod steps;

pub use path::Path;
pub use segment::{Hermite, Line, ParamCurve, ParamCurveArclen, Segment};
