//! glTF I/O, lossless: the document is kept as JSON values (numbers as their original text),
//! and only what the tool changes is touched.
//!
//! - [`document`]: the in-memory asset: JSON + decoded buffers + data waiting to be written.
//! - [`json`]: JSON text ↔ values, the elements of large top-level arrays in parallel.
//! - [`limits`]: which files an asset's URIs may name, and the bounds on what it may ask for.
//! - [`read`]: bytes → document (GLB container, .gltf, data URIs, external files).
//! - [`accessor`]: decode accessors (component types, normalized, strides, sparse); encode f32.
//! - [`animation`]: the animation objects the planner needs (channels, samplers), validated.
//! - [`repack`]: drop what the edit made unreferenced and lay out the buffers again.
//! - [`write`]: document → .glb / .gltf (+ .bin, images), written atomically.

pub mod accessor;
pub mod animation;
pub mod document;
pub mod json;
pub mod limits;
pub mod read;
pub mod repack;
pub mod uri;
pub mod write;

pub use document::Document;
