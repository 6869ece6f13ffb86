//! The size guard: an estimate of the memory and time an SDP method needs, made from `n` and
//! `m` before anything is built, so that `--method sdp` or `--method ccp` on a problem too large
//! for them stops at once with a one-line error ([`DesignError::TooLarge`], exit code 2) instead
//! of running for hours or running out of memory. [`DesignSpec::force`] bypasses it.
//!
//! **Model.** Clarabel solves each interior-point step with one factorisation of its KKT system,
//! of dimension `N = variables + constraint rows`. A PSD cone of size `d` contributes
//! `d (d + 1) / 2` rows and, through its scaling matrix, a dense block of that size; the
//! Lyapunov (or Stein) equation couples every variable to every cone, so the factor fills in
//! and is dense. Hence memory `8 N^2` bytes and time per iteration `c N^3`:
//!
//! - Problem 1, Theorem 3's SDP (20): unknowns `X` (`m x n`), `S` (`n x n` symmetric), `Z`
//!   (`m x m` symmetric); the Lyapunov equation (`n (n + 1) / 2` rows), the budget (1 row),
//!   PSD cones of sizes `m + n`, `m`, `n`. Its discrete twin has PSD cones `2n`, `m + n` and no
//!   equation.
//! - Problem 2, Algorithm 2's subproblem (17): unknowns `K`, `P`, `Y`; the budget; PSD cones
//!   `2n + m` (LMI1), `3n` (LMI2), `n`, `n`.
//!
//! **Measured constants** (the release binary on the 2-core development machine, examples
//! `examples/random/rand_n{10,20,40}.toml`, `m = n/2`, `--method sdp --lambda 0.1 --relative`,
//! 17 Dec 2026 at load ~10): 13, 16 and 14 interior-point iterations of 39 ms, 0.25 s and 7.3 s
//! (`N` = 366, 1406, 5511), peak memory 10 MB, 33 MB and 302 MB (`8 N^2` = 1.1, 16 and 243 MB).
//! The criterion bench `benches/problem1.rs` on a less loaded machine (README, Performance)
//! took 8.5 s at n = 40, about 0.6 s per iteration: [`SECONDS_PER_CUBED_KKT`] is that
//! `0.6 / 5511^3`, so the estimate is what an idle machine needs (a loaded one takes up to ten
//! times longer). It also predicts the 3.4 s per Algorithm 2 subproblem measured at n = 20
//! (`benches/problem2.rs`, README): `N = 4146`, 15 iterations, 3.9 s.

use super::{DesignError, DesignSpec, Method};
use crate::model::Problem;
use std::fmt;

/// Seconds per interior-point iteration per `N^3` (`N` the KKT dimension; module docs:
/// measured at n = 40, about 0.6 s per iteration with `N = 5511`).
pub const SECONDS_PER_CUBED_KKT: f64 = 3.6e-12;

/// Interior-point iterations of one conic solve assumed by the estimate (13 to 16 measured).
pub const ESTIMATED_IPM_ITERATIONS: f64 = 15.0;

/// Algorithm 2 subproblems assumed by the estimate (it stops earlier when it converges, later
/// at its iteration cap: the whitened split converges in about ten on the examples).
pub const ESTIMATED_CCP_SUBPROBLEMS: usize = 10;

/// Largest estimated run, in seconds, that runs without [`DesignSpec::force`] (ten minutes).
pub const MAX_ESTIMATED_SECONDS: f64 = 600.0;

/// Largest estimated memory, in bytes, that runs without [`DesignSpec::force`] (4 GiB).
pub const MAX_ESTIMATED_BYTES: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;

/// The estimated size and cost of an SDP method on a problem ([`estimate`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// The method.
    pub method: Method,
    /// Scalar unknowns of one conic program.
    pub variables: usize,
    /// Sizes of its PSD cones.
    pub psd_cones: Vec<usize>,
    /// Dimension `N` of Clarabel's KKT system (unknowns plus constraint rows).
    pub kkt_dimension: usize,
    /// Estimated peak memory of one solve, `8 N^2` bytes.
    pub memory_bytes: f64,
    /// Estimated seconds of the whole run: [`ESTIMATED_IPM_ITERATIONS`] iterations of
    /// [`SECONDS_PER_CUBED_KKT`]` N^3` per conic solve, times [`ESTIMATED_CCP_SUBPROBLEMS`] (or
    /// the iteration cap, if lower) for Algorithm 2.
    pub seconds: f64,
    /// Conic solves counted in `seconds` (1 for the SDP).
    pub solves: usize,
}

impl Estimate {
    /// Whether the estimate is beyond [`MAX_ESTIMATED_SECONDS`] or [`MAX_ESTIMATED_BYTES`].
    pub fn too_large(&self) -> bool {
        self.seconds > MAX_ESTIMATED_SECONDS || self.memory_bytes > MAX_ESTIMATED_BYTES
    }
}

impl fmt::Display for Estimate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let cones: Vec<String> = self.psd_cones.iter().map(usize::to_string).collect();
        write!(
            f,
            "{} variables, PSD cones of sizes {}, KKT dimension {}: ~{:.1} GiB and ~{} for {} \
             conic solve{}",
            self.variables,
            cones.join(", "),
            self.kkt_dimension,
            self.memory_bytes / (1024.0 * 1024.0 * 1024.0),
            seconds_text(self.seconds),
            self.solves,
            if self.solves == 1 { "" } else { "s" }
        )
    }
}

fn seconds_text(s: f64) -> String {
    if s >= 3600.0 {
        format!("{:.1} h", s / 3600.0)
    } else {
        format!("{s:.0} s")
    }
}

/// `d (d + 1) / 2`: the rows of a symmetric `d x d` block.
fn tri(d: usize) -> usize {
    d * (d + 1) / 2
}

/// The estimate for the method `spec` runs on `problem` (module docs), or `None` for the
/// methods without conic solves (the dual searches, the gradient methods).
pub fn estimate(problem: &Problem, spec: &DesignSpec) -> Option<Estimate> {
    let (n, m) = (problem.n(), problem.m());
    let method = if problem.is_discrete() {
        super::spec::discrete_method(spec)
    } else {
        spec.method()
    };
    let (variables, equation_rows, psd_cones, solves) = match method {
        Method::Sdp if problem.is_discrete() => (m * n + tri(n) + tri(m), 0, vec![2 * n, m + n], 1),
        Method::Sdp => (m * n + tri(n) + tri(m), tri(n), vec![m + n, m, n], 1),
        Method::Ccp => {
            let cap = spec.ccp_settings().max_iterations;
            let solves = cap.clamp(1, ESTIMATED_CCP_SUBPROBLEMS);
            (m * n + 2 * tri(n), 0, vec![2 * n + m, 3 * n, n, n], solves)
        }
        _ => return None,
    };
    let rows = equation_rows + 1 + psd_cones.iter().map(|&d| tri(d)).sum::<usize>();
    let kkt = variables + rows;
    let big_n = kkt as f64;
    Some(Estimate {
        method,
        variables,
        psd_cones,
        kkt_dimension: kkt,
        memory_bytes: 8.0 * big_n * big_n,
        seconds: solves as f64 * ESTIMATED_IPM_ITERATIONS * SECONDS_PER_CUBED_KKT * big_n.powi(3),
        solves,
    })
}

/// The size guard: [`DesignError::TooLarge`] when the [`estimate`] of the method `spec` runs is
/// beyond the limits and `spec.force` is not set.
pub fn check_size(problem: &Problem, spec: &DesignSpec) -> Result<(), DesignError> {
    if spec.force {
        return Ok(());
    }
    match estimate(problem, spec) {
        Some(e) if e.too_large() => Err(DesignError::TooLarge {
            n: problem.n(),
            m: problem.m(),
            estimate: Box::new(e),
        }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kkt_dimension_of_the_measured_sdp_runs() {
        // The module docs' N = 366, 1406, 5511 on rand_n10, rand_n20, rand_n40 (m = n/2).
        for (n, kkt) in [(10usize, 366usize), (20, 1406), (40, 5511)] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join(format!("examples/random/rand_n{n}.toml"));
            let p = Problem::load(&path).unwrap();
            let spec = DesignSpec {
                method: Some(Method::Sdp),
                ..DesignSpec::default()
            };
            let e = estimate(&p, &spec).unwrap();
            assert_eq!(e.kkt_dimension, kkt, "n = {n}");
            assert_eq!(e.variables, n * n / 2 + tri(n) + tri(n / 2));
            // The measured run took ~0.6 s per iteration at n = 40 on a quiet machine.
            let per_iteration = e.seconds / ESTIMATED_IPM_ITERATIONS;
            assert!(
                n != 40 || (0.5..0.7).contains(&per_iteration),
                "{per_iteration}"
            );
            assert!(!e.too_large());
        }
    }
}
