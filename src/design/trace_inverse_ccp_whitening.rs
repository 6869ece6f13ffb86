//! The whitening of the CCP's split (eq. (17) of Lemma 4 written in a congruent variable), for
//! [`super`]: `X = S X^ S` with `S = I` (the paper's split), `sqrt(tr(X_j)/n) I` (scaled) or
//! `X_j^{1/2}` (whitened).

use super::Split;
use crate::Mat;
use crate::linalg;
use crate::sdp::MatExpr;

/// A congruence `X = S X^ S` of a symmetric variable (`S` symmetric positive definite), with
/// `S^-1`: the split of (17) is written in the variable `X^`.
#[derive(Debug, Clone)]
pub(super) struct Whitening {
    /// `S`.
    pub(super) s: Mat,
    /// `S^-1`.
    pub(super) s_inv: Mat,
    /// `Some(c)` when `S = c I`: the SDP then keeps `X` itself as its variable (`X^ = X / c^2`).
    pub(super) scalar: Option<f64>,
}

impl Whitening {
    pub(super) fn scalar(c: f64, n: usize) -> Self {
        Self {
            s: Mat::identity(n, n) * c,
            s_inv: Mat::identity(n, n) / c,
            scalar: Some(c),
        }
    }

    /// The whitening of `split` at the iterate `x` (`P_j` or `Y_j`): `I` (paper),
    /// `sqrt(tr(x)/n) I` (scaled), `x^{1/2}` (whitened; scaled when `x` is nearly singular).
    pub(super) fn of(split: Split, x: &Mat) -> Self {
        let n = x.nrows();
        let scaled = || {
            let a = x.trace() / n.max(1) as f64;
            Self::scalar(
                if a.is_finite() && a > 1e-8 {
                    a.sqrt()
                } else {
                    1.0
                },
                n,
            )
        };
        match split {
            Split::Paper => Self::scalar(1.0, n),
            Split::Scaled => scaled(),
            Split::Whitened => {
                let ev = linalg::sym_eigenvalues(x);
                let (max, min) = (ev.first().copied(), ev.last().copied());
                match (max, min) {
                    (Some(max), Some(min)) if max.is_finite() && min > 1e-12 * max => {
                        let s = linalg::sym_sqrt(x);
                        match linalg::psd::spd_inverse(&s) {
                            Some(s_inv) => Self {
                                s,
                                s_inv,
                                scalar: None,
                            },
                            None => scaled(),
                        }
                    }
                    _ => scaled(),
                }
            }
        }
    }

    /// `S^-1 X S^-1` (symmetric).
    pub(super) fn whiten(&self, x: &Mat) -> Mat {
        linalg::symmetrize(&(&self.s_inv * x * &self.s_inv))
    }

    /// `S X^ S` (symmetric).
    pub(super) fn unwhiten(&self, x: &Mat) -> Mat {
        linalg::symmetrize(&(&self.s * x * &self.s))
    }

    /// The expression of `X^` from the SDP variable's expression `v`.
    pub(super) fn hat_expr(&self, v: &MatExpr) -> MatExpr {
        match self.scalar {
            Some(1.0) => v.clone(),
            Some(c) => v * (1.0 / (c * c)),
            None => v.clone(),
        }
    }

    /// `X` from the SDP variable's value.
    pub(super) fn value(&self, v: &Mat) -> Mat {
        match self.scalar {
            Some(_) => linalg::symmetrize(v),
            None => self.unwhiten(v),
        }
    }
}
