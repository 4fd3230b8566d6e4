//! ease-gltf: hand-animation easing for glTF 2.0 node translations.
//!
//! The speed of a part between two speed key-frames follows the cubic of Nowicki, Cowan & Mann
//! ("Analysis of Speed in Traditional Animation"), parameterized by one number, Δ, the average
//! normalized acceleration. Data flows one way:
//!
//! ```text
//! read (gltf::read)  →  plan (plan)  →  retime (geometry + model + retime)  →  write (gltf::write)
//! ```
//!
//! ```no_run
//! use ease_gltf::{ease_file, EaseOptions};
//! let opts = EaseOptions { accel: 0.2, ..EaseOptions::default() };
//! let report = ease_file("in.glb".as_ref(), "out.glb".as_ref(), &opts).unwrap();
//! for c in &report.channels { println!("{:?}: {} samples", c.node_name, c.times.len()); }
//! ```

pub mod analysis;
pub mod batch;
pub mod error;
pub mod fit;
pub mod geometry;
pub mod gltf;
pub mod model;
pub mod options;
mod pipeline;
pub mod plan;
pub mod rate;
pub mod report;
pub mod retime;

pub use error::{Error, Result};
pub use model::SpeedModel;
pub use options::{EaseOptions, KeySpec, NodeTiming};
pub use report::Report;
pub use retime::KeyTiming;

pub use gltf::animation::trajectory;
pub use plan::Coherence;

use geometry::Path as Trajectory;
use std::path::Path;

/// Eases `input` into `output` (.glb or .gltf by extension). The input is never modified
/// (unless `in_place` and `output` is the input); nothing is written when an error occurs.
pub fn ease_file(input: &Path, output: &Path, opts: &EaseOptions) -> Result<Report> {
    pipeline::ease_with(input, output, opts, || gltf::read::read_limited(input, opts.file_backed_min, &opts.limits))
}

/// [`ease_file`] for an input whose bytes were read already (`bytes`: the whole file at
/// `input`; its external files are read from beside it). A batch reads each input to hash it
/// first: this eases what was hashed, and reads it once (a large GLB excepted, whose buffer is
/// read from its file as [`ease_file`] reads it: [`gltf::read::read_from`]).
pub fn ease_read(input: &Path, bytes: Vec<u8>, output: &Path, opts: &EaseOptions) -> Result<Report> {
    pipeline::ease_with(input, output, opts, || gltf::read::read_from(input, bytes, opts.file_backed_min, &opts.limits))
}
