//! glTF I/O, lossless: the document is kept as JSON values (numbers as their original text),
//! and only what the tool changes is touched.
//!
//! - [`document`]: the in-memory asset: JSON + decoded buffers + data waiting to be written.
//! - [`json`]: JSON text ↔ values, the elements of large top-level arrays in parallel.
//! - [`limits`]: which files an asset's URIs may name, and the bounds on what it may ask for.
//! - [`read`]: bytes → document (GLB container, .gltf, data URIs, external files).
//! - [`accessor`]: decode accessors (component types, normalized, strides, sparse); encode f32.
//! - [`names`]: node and animation names, and how a user's reference (name or index) finds one.
//! - [`animation`]: the animation objects the planner needs (channels, samplers), validated.
//! - [`sampling`]: any channel's value at any time, as glTF defines it (STEP, LINEAR, slerp, CUBICSPLINE).
//! - [`scene`]: the node hierarchy and world space under an animation.
//! - `positioned`: positional writes into an output file, with holes for parts written later.
//! - [`repack`]: drop what the edit made unreferenced and lay out the buffers again.
//! - [`write`]: document → .glb / .gltf (+ .bin, images), written atomically.

pub mod accessor;
pub mod animation;
pub mod document;
pub mod json;
pub mod limits;
pub mod names;
mod positioned;
pub mod read;
pub mod repack;
pub mod sampling;
pub mod scene;
pub mod uri;
pub mod write;

pub use document::Document;
