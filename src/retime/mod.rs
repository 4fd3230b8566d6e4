//! Retiming, given the key-frames and Δs: the output times and the eased positions. Pure:
//! which key-frames a channel gets is decided before ([`crate::analysis::keys`]).
//!
//! - [`keyframes`]: listed key-frame times on a channel's clock (snapped to its keys).
//! - [`samples`]: every output frame (or drawing, `--on N`) plus every key-frame time exactly.
//! - [`grid`]: the output times, key-frames and Δs of a bake, with what depends on them alone
//!   (the model's arc-length fractions, the weights that measure Δ), shared by tracks.
//! - [`bake`]: per subsequence, the model's arc lengths (Eq. 4) → positions on the path.
//! - [`warp`]: the time warp τ those arc lengths define (output time → source time).
//! - [`resample`]: any channel sampled at arbitrary times, and written again through τ.

pub mod bake;
pub mod grid;
pub mod keyframes;
pub mod resample;
pub mod samples;
pub mod warp;

pub use bake::{bake, bake_at, bake_with, measure_steps, Baked, Extras, KeyTiming, Subsequence};
pub use keyframes::listed_key_times;
