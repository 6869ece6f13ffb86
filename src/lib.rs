//! # advobs — adversarial observability and performance trade-offs in optimal control
//!
//! An implementation of Fotiadis & Topcu, *Adversarial Observability and Performance Trade-offs in
//! Optimal Control*. For `dx/dt = Ax + Bu` under state feedback `u = Kx` (the paper's sign
//! convention: `K* = -R^-1 B' P*`), an adversary sees `y = Cx`. The operator picks `K` so that the
//! LQ cost stays within `lambda` of the optimum, `tr((P - P*) V) <= lambda`, while the adversary's
//! observability Gramian `W` is made as small as possible: Problem 1 minimises `tr(W V)`,
//! Problem 2 maximises `tr(W_eps^-1 V^-1)`.
//!
//! Layers (each depends only on the ones above it):
//! - [`linalg`]: dense matrix equations (Lyapunov, CARE, PSD square roots, eigenvalues);
//! - [`model`]: the plant, the adversary and the weights, validated once (problem files);
//! - [`lqr`], [`metrics`]: the nominal design and the paper's Gramian metrics.
#![forbid(unsafe_code)]
// `!(x < tol)` is used on purpose throughout: unlike `x >= tol` it is also true for NaN, so a
// NaN residual or eigenvalue fails a check instead of passing it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![warn(missing_docs)]

pub mod adversary;
pub mod bounds;
pub mod cli;
pub mod design;
pub mod linalg;
pub mod lqr;
pub mod metrics;
pub mod model;
pub mod report;
pub mod sdp;

/// Dense real matrix used throughout the crate (column-major, `nalgebra`).
pub type Mat = nalgebra::DMatrix<f64>;
/// Dense real column vector.
pub type Vector = nalgebra::DVector<f64>;
