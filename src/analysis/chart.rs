//! The spacing chart (see docs/ANALYSIS.md).
