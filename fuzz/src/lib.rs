//! Shared fuzz harness. `harness.rs` uses only `advobs` and `nalgebra`, so the regression tests
//! (`tests/fuzz_regressions.rs`) include the same file with `#[path]` and replay saved inputs.
#![forbid(unsafe_code)]

pub mod harness;
