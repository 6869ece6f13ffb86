//! # advobs — adversarial observability and performance trade-offs in optimal control
//!
//! An implementation of Fotiadis & Topcu, *Adversarial Observability and Performance Trade-offs in
//! Optimal Control*. For `dx/dt = Ax + Bu` under state feedback `u = Kx` (the paper's sign
//! convention: `K* = -R^-1 B' P*`), an adversary sees `y = Cx`. The operator picks `K` so that the
//! LQ cost stays within `lambda` of the optimum, `tr((P - P*) V) <= lambda`, while the adversary's
//! observability Gramian `W` is made as small as possible: Problem 1 minimises `tr(W V)`,
//! Problem 2 maximises `tr(W_eps^-1 V^-1)`.
//!
//! The front door is [`design::solve`]: a [`design::DesignSpec`] (objective, method, `lambda`,
//! `epsilon`, limits; one set of documented defaults) in, a [`design::DesignResult`] with its
//! evidence out, and [`design::DesignResult::verdict`] says whether it is certified. Every
//! interface (the CLI in [`cli`], the Python package, the [`sweep`] engine) calls it.
//!
//! ```
//! use advobs::design::{self, DesignSpec, Objective};
//! use advobs::model::Problem;
//!
//! let problem = Problem::load("examples/intuitive.toml".as_ref()).unwrap();
//! let spec = DesignSpec {
//!     objective: Objective::TraceInverse, // Problem 2, by Algorithm 2 (the default method)
//!     lambda: Some(0.01),
//!     ..DesignSpec::for_problem(&problem)
//! };
//! let r = design::solve(&problem, &spec).unwrap();
//! assert!(r.verdict().is_certified());
//! assert!(r.constraint_slack >= 0.0);
//! ```
//!
//! Layers (each depends only on the ones above it):
//! - [`linalg`]: dense matrix equations (Lyapunov, CARE, PSD square roots, eigenvalues);
//! - [`model`]: the plant, the adversary and the weights, validated once (problem files);
//! - [`lqr`], [`metrics`]: the nominal design and the paper's Gramian metrics; [`verdict`]: the
//!   certification rule;
//! - [`bounds`]: Section III's limits; [`design`]: Problems 1 and 2 ([`sdp`] models their LMIs);
//! - [`adversary`]: the adversary's observer and the noisy simulation; [`sweep`]: `lambda` sweeps;
//! - [`report`]: tables, figures and reports; [`reproduce`]: every result of the paper's
//!   Section V, checked against [`paper`]'s printed values; [`cli`]: the command line.
#![forbid(unsafe_code)]
// `!(x < tol)` is used on purpose throughout: unlike `x >= tol` it is also true for NaN, so a
// NaN residual or eigenvalue fails a check instead of passing it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![warn(missing_docs)]

pub mod adversary;
pub mod bounds;
pub mod cancel;
pub mod cli;
pub mod design;
pub mod linalg;
pub mod lowrank;
pub mod lqr;
pub mod metrics;
pub mod model;
pub mod paper;
pub mod report;
pub mod reproduce;
pub mod sdp;
pub mod sweep;
pub mod verdict;

/// Dense real matrix used throughout the crate (column-major, `nalgebra`).
pub type Mat = nalgebra::DMatrix<f64>;
/// Dense real column vector.
pub type Vector = nalgebra::DVector<f64>;
