//! The command line: one module per subcommand, each defining (and documenting) its own flags.
//! `ease-gltf INPUT -o OUTPUT` is the single-file command; the others start with their name.

pub mod analyze;
pub mod batch;
mod batch_report;
pub mod chart;
mod common;
pub mod ease;
pub mod fit;
pub mod model;
pub mod plot;
pub mod preview;
