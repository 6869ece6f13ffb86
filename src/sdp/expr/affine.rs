//! Scalar affine expressions [`Affine`] and their operators.

use std::ops::{Add, Mul, Neg, Sub};

use super::var::Scalar;
use super::{MatExpr, SdpError, fault_result, first_fault, merge_scaled};

/// A scalar affine expression `sum_k c_k x_k + c0` in the unknowns of a model.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Affine {
    /// Sorted by unknown index, no duplicates, no zero coefficients.
    pub(crate) terms: Vec<(usize, f64)>,
    pub(crate) constant: f64,
    pub(crate) fault: Option<Box<SdpError>>,
}

impl Affine {
    /// The constant expression `c`.
    pub fn constant(c: f64) -> Self {
        Self {
            terms: Vec::new(),
            constant: c,
            fault: None,
        }
    }

    /// The zero expression.
    pub fn zero() -> Self {
        Self::default()
    }

    pub(crate) fn term(index: usize, coeff: f64) -> Self {
        let terms = if coeff == 0.0 {
            Vec::new()
        } else {
            vec![(index, coeff)]
        };
        Self {
            terms,
            constant: 0.0,
            fault: None,
        }
    }

    /// `self + f * other` (the workhorse of all sums).
    pub fn add_scaled(&self, other: &Affine, f: f64) -> Affine {
        Affine {
            terms: merge_scaled(&self.terms, &other.terms, f),
            constant: self.constant + f * other.constant,
            fault: first_fault(&self.fault, &other.fault),
        }
    }

    /// The zero expression carrying `fault`.
    pub(super) fn faulty(fault: Option<Box<SdpError>>) -> Affine {
        Affine {
            fault,
            ..Affine::zero()
        }
    }

    /// `f * self`.
    pub fn scaled(&self, f: f64) -> Affine {
        if f == 0.0 {
            return Affine::faulty(self.fault.clone());
        }
        Affine {
            terms: self.terms.iter().map(|&(k, v)| (k, f * v)).collect(),
            constant: f * self.constant,
            fault: self.fault.clone(),
        }
    }

    /// The constant part `c0`.
    pub fn constant_part(&self) -> f64 {
        self.constant
    }

    /// The linear part as `(unknown index, coefficient)` pairs, sorted by index.
    pub fn terms(&self) -> &[(usize, f64)] {
        &self.terms
    }

    /// `true` when the expression has no variable terms.
    pub fn is_constant(&self) -> bool {
        self.terms.is_empty()
    }

    /// The expression as a `1 x 1` matrix expression (e.g. a block of an LMI).
    pub fn to_mat(&self) -> MatExpr {
        MatExpr {
            rows: 1,
            cols: 1,
            fault: self.fault.clone(),
            entries: vec![self.clone()],
        }
    }

    /// `Err` with the first dimension fault met while building this expression.
    pub fn check(&self) -> Result<(), SdpError> {
        fault_result(&self.fault)
    }

    /// Value at the point `x` (unknowns out of range count as NaN).
    pub(crate) fn eval_at(&self, x: &[f64]) -> f64 {
        self.terms
            .iter()
            .map(|&(k, v)| v * x.get(k).copied().unwrap_or(f64::NAN))
            .sum::<f64>()
            + self.constant
    }

    /// Largest absolute coefficient or constant.
    pub(crate) fn max_abs(&self) -> f64 {
        self.terms
            .iter()
            .map(|t| t.1.abs())
            .fold(self.constant.abs(), f64::max)
    }

    /// Largest absolute difference of coefficients and constants between `self` and `other`.
    pub(super) fn max_abs_diff(&self, other: &Affine) -> f64 {
        merge_scaled(&self.terms, &other.terms, -1.0)
            .iter()
            .map(|t| t.1.abs())
            .fold((self.constant - other.constant).abs(), f64::max)
    }

    /// `true` when every coefficient and the constant are finite.
    pub(crate) fn is_finite(&self) -> bool {
        self.constant.is_finite() && self.terms.iter().all(|t| t.1.is_finite())
    }
}

impl From<f64> for Affine {
    fn from(c: f64) -> Self {
        Affine::constant(c)
    }
}
from_expr!(Affine: Scalar, &Scalar);
impl From<&Affine> for Affine {
    fn from(a: &Affine) -> Self {
        a.clone()
    }
}

macro_rules! affine_binops {
    ($lhs:ty, $rhs:ty) => {
        impl Add<$rhs> for $lhs {
            type Output = Affine;
            fn add(self, rhs: $rhs) -> Affine {
                let (a, b): (Affine, Affine) = (self.into(), rhs.into());
                a.add_scaled(&b, 1.0)
            }
        }
        impl Sub<$rhs> for $lhs {
            type Output = Affine;
            fn sub(self, rhs: $rhs) -> Affine {
                let (a, b): (Affine, Affine) = (self.into(), rhs.into());
                a.add_scaled(&b, -1.0)
            }
        }
    };
}
affine_binops!(Affine, Affine);
affine_binops!(Affine, &Affine);
affine_binops!(&Affine, Affine);
affine_binops!(&Affine, &Affine);
affine_binops!(Affine, f64);
affine_binops!(&Affine, f64);
affine_binops!(f64, Affine);
affine_binops!(f64, &Affine);
affine_binops!(Affine, Scalar);
affine_binops!(&Affine, Scalar);
affine_binops!(Scalar, Affine);
affine_binops!(Scalar, &Affine);
affine_binops!(Scalar, Scalar);
affine_binops!(Scalar, f64);
affine_binops!(f64, Scalar);

scaling_ops!(Affine);

impl Mul<Scalar> for f64 {
    type Output = Affine;
    fn mul(self, s: Scalar) -> Affine {
        Affine::term(s.index, self)
    }
}
impl Mul<f64> for Scalar {
    type Output = Affine;
    fn mul(self, f: f64) -> Affine {
        Affine::term(self.index, f)
    }
}
impl Neg for Scalar {
    type Output = Affine;
    fn neg(self) -> Affine {
        Affine::term(self.index, -1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn affine_arithmetic() {
        let x = Scalar { index: 0 };
        let y = Scalar { index: 2 };
        let e = 2.0 * x + (y - 1.0) - x;
        assert_eq!(e.terms(), &[(0, 1.0), (2, 1.0)]);
        assert_eq!(e.constant_part(), -1.0);
        assert!((e.eval_at(&[3.0, 9.0, 4.0]) - 6.0).abs() < 1e-15);
        let z = &e - &e;
        assert!(z.is_constant());
        assert_eq!(z.constant_part(), 0.0);
    }
}
