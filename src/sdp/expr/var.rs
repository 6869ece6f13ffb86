//! Variable handles: [`Scalar`], [`SymVar`], [`MatVar`] and the [`MatrixVar`] trait that turns a
//! matrix handle into a [`MatExpr`].

use super::{Affine, MatExpr};

/// Handle of a scalar variable (one unknown). Created by [`crate::sdp::Model::scalar_var`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Scalar {
    pub(crate) index: usize,
}

impl Scalar {
    /// The variable as an affine expression.
    pub fn expr(&self) -> Affine {
        Affine::term(self.index, 1.0)
    }
}

/// Handle of a symmetric `n x n` matrix variable (`n(n+1)/2` unknowns: the upper triangle,
/// column by column). Created by [`crate::sdp::Model::sym_var`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SymVar {
    pub(crate) offset: usize,
    pub(crate) n: usize,
}

/// Handle of a full `rows x cols` matrix variable (`rows * cols` unknowns, column-major).
/// Created by [`crate::sdp::Model::mat_var`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MatVar {
    pub(crate) offset: usize,
    pub(crate) rows: usize,
    pub(crate) cols: usize,
}

/// A matrix-valued variable handle ([`SymVar`] or [`MatVar`]).
pub trait MatrixVar {
    /// `(rows, columns)`.
    fn dims(&self) -> (usize, usize);
    /// Index of the unknown holding entry `(i, j)` (`i < rows`, `j < columns`).
    fn unknown(&self, i: usize, j: usize) -> usize;
    /// The variable as a matrix expression (entry `(i, j)` is its unknown with coefficient 1).
    fn expr(&self) -> MatExpr {
        let (r, c) = self.dims();
        let mut entries = Vec::with_capacity(r * c);
        for j in 0..c {
            for i in 0..r {
                entries.push(Affine::term(self.unknown(i, j), 1.0));
            }
        }
        MatExpr {
            rows: r,
            cols: c,
            entries,
            fault: None,
        }
    }
}

impl MatrixVar for SymVar {
    fn dims(&self) -> (usize, usize) {
        (self.n, self.n)
    }
    fn unknown(&self, i: usize, j: usize) -> usize {
        let (r, c) = if i <= j { (i, j) } else { (j, i) };
        self.offset + c * (c + 1) / 2 + r
    }
}

impl MatrixVar for MatVar {
    fn dims(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    fn unknown(&self, i: usize, j: usize) -> usize {
        self.offset + j * self.rows + i
    }
}

impl SymVar {
    /// The variable as a matrix expression (symmetric by construction).
    pub fn expr(&self) -> MatExpr {
        MatrixVar::expr(self)
    }
    /// Side length `n`.
    pub fn dim(&self) -> usize {
        self.n
    }
}

impl MatVar {
    /// The variable as a matrix expression.
    pub fn expr(&self) -> MatExpr {
        MatrixVar::expr(self)
    }
    /// `(rows, cols)`.
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
}

/// The expression of a `rows x cols` matrix variable with unknowns `offset..` (for tests).
#[cfg(test)]
pub(super) fn mat_var_expr(offset: usize, rows: usize, cols: usize) -> MatExpr {
    MatVar { offset, rows, cols }.expr()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Mat;

    #[test]
    fn sym_var_expr_is_symmetric_and_shares_unknowns() {
        let s = SymVar { offset: 4, n: 3 };
        let e = s.expr();
        assert_eq!(e.asymmetry(), 0.0);
        assert_eq!(e.at(0, 2), e.at(2, 0));
        assert_eq!(e.at(2, 2).terms(), &[(4 + 5, 1.0)]);
        let a = Mat::from_row_slice(3, 3, &[1.0, 2.0, 0.0, 0.0, 1.0, 3.0, 1.0, 0.0, 0.0]);
        let lyap = &a * &e + &e * &a.transpose();
        assert!(lyap.asymmetry() < 1e-15);
        assert!((&a * &e).asymmetry() > 0.1);
    }
}
