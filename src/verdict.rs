//! The certification rule: when a result may be called certified, and why not.
//!
//! A result is certified when its solver converged and its evidence passes the limits below:
//! every Riccati and Lyapunov residual at most [`RESIDUAL_LIMIT`], a strictly stable closed loop.
//! Each layer states its own reasons ([`crate::metrics::Evidence::check`],
//! [`crate::design::DesignResult::verdict`], [`crate::bounds::BoundsCheck`]); interfaces print the
//! [`Verdict`] and map it to an exit code, they do not re-derive it.

use serde::Serialize;
use std::fmt;

/// Largest scaled Riccati or relative Lyapunov residual of a certified result.
pub const RESIDUAL_LIMIT: f64 = 1e-8;

/// Why a result is not certified.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Reason {
    /// The solver stopped without converging (its status, e.g. `max_iterations`).
    Status {
        /// The status as serialised (`max_iterations`, `time_limit`, ...).
        status: String,
    },
    /// The Riccati residual of `P*` exceeds [`RESIDUAL_LIMIT`].
    RiccatiResidual {
        /// The residual.
        value: f64,
    },
    /// A Lyapunov residual exceeds [`RESIDUAL_LIMIT`].
    LyapunovResidual {
        /// The residual.
        value: f64,
    },
    /// The closed loop is not strictly stable.
    Unstable {
        /// The stability margin that failed (largest real part of the closed-loop eigenvalues).
        margin: f64,
    },
    /// A discrete-time closed loop is not Schur stable.
    NotSchurStable {
        /// The spectral radius of `A + BK` (at least 1).
        spectral_radius: f64,
    },
    /// A check of a result against the paper's theory failed (a bound, Lemma 1).
    Check {
        /// What failed.
        what: String,
    },
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Reason::Status { status } => write!(f, "the solver stopped with status {status}"),
            Reason::RiccatiResidual { value } => {
                write!(f, "Riccati residual {value:.2e} > {RESIDUAL_LIMIT:e}")
            }
            Reason::LyapunovResidual { value } => {
                write!(f, "Lyapunov residual {value:.2e} > {RESIDUAL_LIMIT:e}")
            }
            Reason::Unstable { margin } => {
                write!(f, "closed loop not stable (margin {margin:.3e})")
            }
            Reason::NotSchurStable { spectral_radius } => write!(
                f,
                "discrete closed loop not Schur stable (spectral radius {spectral_radius:.6e} >= 1)"
            ),
            Reason::Check { what } => f.write_str(what),
        }
    }
}

impl Reason {
    /// [`Reason::RiccatiResidual`] when `value` exceeds [`RESIDUAL_LIMIT`] (NaN exceeds it).
    pub fn riccati_residual(value: f64) -> Option<Reason> {
        (!(value <= RESIDUAL_LIMIT)).then_some(Reason::RiccatiResidual { value })
    }

    /// [`Reason::LyapunovResidual`] when `value` exceeds [`RESIDUAL_LIMIT`] (NaN exceeds it).
    pub fn lyapunov_residual(value: f64) -> Option<Reason> {
        (!(value <= RESIDUAL_LIMIT)).then_some(Reason::LyapunovResidual { value })
    }

    /// The reasons of both equation residuals (Riccati first), empty when both are within
    /// [`RESIDUAL_LIMIT`].
    pub fn residuals(riccati: f64, lyapunov: f64) -> Vec<Reason> {
        [
            Reason::riccati_residual(riccati),
            Reason::lyapunov_residual(lyapunov),
        ]
        .into_iter()
        .flatten()
        .collect()
    }
}

/// Whether a result is certified, with the reasons when it is not.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum Verdict {
    /// Converged, and every check passed.
    Certified,
    /// At least one check failed.
    NotCertified {
        /// What failed.
        reasons: Vec<Reason>,
    },
}

impl Verdict {
    /// The verdict of a list of failed checks (certified when it is empty).
    pub fn from_reasons(reasons: Vec<Reason>) -> Verdict {
        if reasons.is_empty() {
            Verdict::Certified
        } else {
            Verdict::NotCertified { reasons }
        }
    }

    /// `true` for [`Verdict::Certified`].
    pub fn is_certified(&self) -> bool {
        matches!(self, Verdict::Certified)
    }

    /// The reasons (empty when certified).
    pub fn reasons(&self) -> &[Reason] {
        match self {
            Verdict::Certified => &[],
            Verdict::NotCertified { reasons } => reasons,
        }
    }

    /// The [`Certification`] of this verdict.
    pub fn certification(&self) -> Certification {
        if self.is_certified() {
            Certification::Certified
        } else {
            Certification::NotCertified
        }
    }
}

/// The status word of a run in reports and JSON (`"certified"`, `"not_certified"`, `"failed"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Certification {
    /// Converged and checked.
    Certified,
    /// A result exists but did not converge or failed a check.
    NotCertified,
    /// No result (the run failed).
    Failed,
}

impl Certification {
    /// The word as serialised.
    pub fn as_str(self) -> &'static str {
        match self {
            Certification::Certified => "certified",
            Certification::NotCertified => "not_certified",
            Certification::Failed => "failed",
        }
    }

    /// `true` for [`Certification::Certified`].
    pub fn is_certified(self) -> bool {
        self == Certification::Certified
    }

    /// The worst of several (failed before not certified before certified); certified when empty.
    pub fn worst(all: impl IntoIterator<Item = Certification>) -> Certification {
        all.into_iter()
            .fold(Certification::Certified, |acc, c| match (acc, c) {
                (Certification::Failed, _) | (_, Certification::Failed) => Certification::Failed,
                (Certification::NotCertified, _) | (_, Certification::NotCertified) => {
                    Certification::NotCertified
                }
                _ => Certification::Certified,
            })
    }
}

impl fmt::Display for Certification {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}
