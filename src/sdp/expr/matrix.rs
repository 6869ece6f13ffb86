//! Affine matrix expressions [`MatExpr`]: construction, entries, transpose, trace, `<M, X>`,
//! sums, products with constant matrices, the symmetric part, and their operators.

use std::ops::{Add, Mul, Sub};

use super::var::{MatVar, SymVar};
use super::{
    Affine, SdpError, canonicalize, dim_fault, dim_fault_after, fault_result, first_fault,
};
use crate::Mat;

/// An affine matrix expression: a `rows x cols` array (column-major) of [`Affine`] entries.
#[derive(Debug, Clone, PartialEq)]
pub struct MatExpr {
    pub(crate) rows: usize,
    pub(crate) cols: usize,
    pub(crate) entries: Vec<Affine>,
    pub(crate) fault: Option<Box<SdpError>>,
}

impl MatExpr {
    /// The `rows x cols` zero expression carrying `fault`.
    pub(super) fn faulty(rows: usize, cols: usize, fault: Option<Box<SdpError>>) -> MatExpr {
        MatExpr {
            rows,
            cols,
            entries: vec![Affine::zero(); rows * cols],
            fault,
        }
    }

    /// The constant expression `m`.
    pub fn from_const(m: &Mat) -> MatExpr {
        MatExpr {
            rows: m.nrows(),
            cols: m.ncols(),
            entries: m.iter().map(|&v| Affine::constant(v)).collect(),
            fault: None,
        }
    }

    /// The `rows x cols` zero expression.
    pub fn zeros(rows: usize, cols: usize) -> MatExpr {
        MatExpr::faulty(rows, cols, None)
    }

    /// The `n x n` identity.
    pub fn identity(n: usize) -> MatExpr {
        let mut e = MatExpr::zeros(n, n);
        for i in 0..n {
            e.entries[i * n + i] = Affine::constant(1.0);
        }
        e
    }

    /// Build a matrix expression entry by entry.
    pub fn from_fn(rows: usize, cols: usize, mut f: impl FnMut(usize, usize) -> Affine) -> MatExpr {
        let mut entries = Vec::with_capacity(rows * cols);
        let mut fault = None;
        for j in 0..cols {
            for i in 0..rows {
                let a = f(i, j);
                if fault.is_none() && a.fault.is_some() {
                    fault = a.fault.clone();
                }
                entries.push(a);
            }
        }
        MatExpr {
            rows,
            cols,
            entries,
            fault,
        }
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.cols
    }

    /// `(rows, cols)`.
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    /// `Err` with the first dimension fault met while building this expression.
    pub fn check(&self) -> Result<(), SdpError> {
        fault_result(&self.fault)
    }

    /// Entry `(i, j)`; a faulty expression when out of range.
    pub fn entry(&self, i: usize, j: usize) -> Affine {
        if i >= self.rows || j >= self.cols {
            return Affine::faulty(dim_fault(
                "entry",
                format!("({i}, {j}) of a {}x{} expression", self.rows, self.cols),
            ));
        }
        let mut a = self.entries[j * self.rows + i].clone();
        if a.fault.is_none() {
            a.fault = self.fault.clone();
        }
        a
    }

    pub(crate) fn at(&self, i: usize, j: usize) -> &Affine {
        &self.entries[j * self.rows + i]
    }

    /// The transpose.
    pub fn transpose(&self) -> MatExpr {
        let mut entries = Vec::with_capacity(self.entries.len());
        for i in 0..self.rows {
            for j in 0..self.cols {
                entries.push(self.at(i, j).clone());
            }
        }
        MatExpr {
            rows: self.cols,
            cols: self.rows,
            entries,
            fault: self.fault.clone(),
        }
    }

    /// The trace (a faulty expression if not square).
    pub fn trace(&self) -> Affine {
        if self.rows != self.cols {
            return Affine::faulty(dim_fault_after(
                &self.fault,
                "trace",
                format!("of a non-square {}x{} expression", self.rows, self.cols),
            ));
        }
        let mut terms = Vec::new();
        let mut constant = 0.0;
        for i in 0..self.rows {
            let e = self.at(i, i);
            terms.extend_from_slice(&e.terms);
            constant += e.constant;
        }
        canonicalize(&mut terms);
        Affine {
            terms,
            constant,
            fault: self.fault.clone(),
        }
    }

    /// `<M, self> = tr(M' self) = sum_ij M_ij self_ij` (e.g. `tr(S Q)` = `s.dot(&q)` for symmetric Q).
    pub fn dot(&self, m: &Mat) -> Affine {
        if m.shape() != self.shape() {
            return Affine::faulty(dim_fault_after(
                &self.fault,
                "dot",
                format!(
                    "{}x{} expression with a {}x{} matrix",
                    self.rows,
                    self.cols,
                    m.nrows(),
                    m.ncols()
                ),
            ));
        }
        let mut terms = Vec::new();
        let mut constant = 0.0;
        for (e, &c) in self.entries.iter().zip(m.iter()) {
            if c != 0.0 {
                terms.extend(e.terms.iter().map(|&(k, v)| (k, c * v)));
                constant += c * e.constant;
            }
        }
        canonicalize(&mut terms);
        Affine {
            terms,
            constant,
            fault: self.fault.clone(),
        }
    }

    /// `f * self`.
    pub fn scaled(&self, f: f64) -> MatExpr {
        MatExpr {
            rows: self.rows,
            cols: self.cols,
            entries: self.entries.iter().map(|e| e.scaled(f)).collect(),
            fault: self.fault.clone(),
        }
    }

    /// A faulty expression of this one's shape: the operation `op` did not fit (`detail`), after
    /// the fault `prior` if any.
    fn misfit(&self, prior: &Option<Box<SdpError>>, op: &'static str, detail: String) -> MatExpr {
        MatExpr::faulty(self.rows, self.cols, dim_fault_after(prior, op, detail))
    }

    /// `self + f * other` (faulty if the shapes differ).
    pub fn add_scaled(&self, other: &MatExpr, f: f64) -> MatExpr {
        if self.shape() != other.shape() {
            let prior = first_fault(&self.fault, &other.fault);
            let (r, c) = other.shape();
            return self.misfit(
                &prior,
                "add",
                format!("{}x{} and {r}x{c}", self.rows, self.cols),
            );
        }
        MatExpr {
            rows: self.rows,
            cols: self.cols,
            entries: self
                .entries
                .iter()
                .zip(&other.entries)
                .map(|(a, b)| a.add_scaled(b, f))
                .collect(),
            fault: first_fault(&self.fault, &other.fault),
        }
    }

    /// `self + f * m` for a constant `m` (faulty if the shapes differ).
    pub fn add_const(&self, m: &Mat, f: f64) -> MatExpr {
        if self.shape() != m.shape() {
            let (r, c) = (m.nrows(), m.ncols());
            let what = format!(
                "{}x{} expression and {r}x{c} constant",
                self.rows, self.cols
            );
            return self.misfit(&self.fault, "add", what);
        }
        let mut out = self.clone();
        for (e, &c) in out.entries.iter_mut().zip(m.iter()) {
            e.constant += f * c;
        }
        out
    }

    /// `c * self` for a constant `c` (`p x rows`).
    pub fn left_mul(&self, c: &Mat) -> MatExpr {
        self.const_mul(c, true)
    }

    /// `self * d` for a constant `d` (`cols x q`).
    pub fn right_mul(&self, d: &Mat) -> MatExpr {
        self.const_mul(d, false)
    }

    /// `c * self` (`left`) or `self * c` for a constant `c`; a misfit shape gives a faulty
    /// expression of the product's shape.
    fn const_mul(&self, c: &Mat, left: bool) -> MatExpr {
        let (cr, cc) = (c.nrows(), c.ncols());
        let (er, ec) = (self.rows, self.cols);
        let (rows, cols, inner, fits) = if left {
            (cr, ec, cc, cc == er)
        } else {
            (er, cc, cr, cr == ec)
        };
        if !fits {
            let what = if left {
                format!("{cr}x{cc} constant times {er}x{ec} expression")
            } else {
                format!("{er}x{ec} expression times {cr}x{cc} constant")
            };
            return MatExpr::faulty(rows, cols, dim_fault_after(&self.fault, "mul", what));
        }
        if left {
            self.const_product(rows, cols, inner, |i, j, k| (c[(i, k)], (k, j)))
        } else {
            self.const_product(rows, cols, inner, |i, j, k| (c[(k, j)], (i, k)))
        }
    }

    /// The `rows x cols` product with a constant matrix (shapes already checked): entry `(i, j)`
    /// is `sum_k c * self(i', j')` over `k < inner`, where `pick(i, j, k) = (c, (i', j'))`; zero
    /// coefficients are skipped. [`MatExpr::left_mul`] and [`MatExpr::right_mul`] share it.
    fn const_product(
        &self,
        rows: usize,
        cols: usize,
        inner: usize,
        pick: impl Fn(usize, usize, usize) -> (f64, (usize, usize)),
    ) -> MatExpr {
        let mut entries = Vec::with_capacity(rows * cols);
        let mut buf = Vec::new();
        for j in 0..cols {
            for i in 0..rows {
                buf.clear();
                let mut constant = 0.0;
                for k in 0..inner {
                    let (ck, (ei, ej)) = pick(i, j, k);
                    if ck != 0.0 {
                        let e = self.at(ei, ej);
                        buf.extend(e.terms.iter().map(|&(idx, v)| (idx, ck * v)));
                        constant += ck * e.constant;
                    }
                }
                canonicalize(&mut buf);
                entries.push(Affine {
                    terms: buf.clone(),
                    constant,
                    fault: None,
                });
            }
        }
        MatExpr {
            rows,
            cols,
            entries,
            fault: self.fault.clone(),
        }
    }

    /// `(self + self') / 2` (faulty if not square).
    pub fn sym_part(&self) -> MatExpr {
        if self.rows != self.cols {
            let what = format!("of a non-square {}x{} expression", self.rows, self.cols);
            return self.misfit(&self.fault, "sym_part", what);
        }
        let n = self.rows;
        MatExpr::from_fn(n, n, |i, j| {
            if i == j {
                self.at(i, i).clone()
            } else {
                self.at(i, j).add_scaled(self.at(j, i), 1.0).scaled(0.5)
            }
        })
        .with_fault(self.fault.clone())
    }

    fn with_fault(mut self, fault: Option<Box<SdpError>>) -> MatExpr {
        if self.fault.is_none() {
            self.fault = fault;
        }
        self
    }

    /// Largest `|E_ij - E_ji|` over coefficients and constants, relative to the largest
    /// coefficient of the expression (0 for an exactly symmetric expression; `inf` if not square).
    pub fn asymmetry(&self) -> f64 {
        if self.rows != self.cols {
            return f64::INFINITY;
        }
        let scale = self.entries.iter().map(Affine::max_abs).fold(0.0, f64::max);
        let mut worst: f64 = 0.0;
        for j in 0..self.cols {
            for i in 0..j {
                worst = worst.max(self.at(i, j).max_abs_diff(self.at(j, i)));
            }
        }
        if scale > 0.0 { worst / scale } else { 0.0 }
    }
}

from_expr!(MatExpr: &SymVar, SymVar, &MatVar, MatVar);
impl From<&Mat> for MatExpr {
    fn from(m: &Mat) -> Self {
        MatExpr::from_const(m)
    }
}

/// `lhs + rhs` and `lhs - rhs` for a matrix expression `lhs` by `lhs.$by(&rhs, +-1.0)`
/// (`add_scaled` for an expression `rhs`, `add_const` for a constant matrix).
macro_rules! matexpr_add_sub {
    ($lhs:ty, $rhs:ty, $by:ident) => {
        impl Add<$rhs> for $lhs {
            type Output = MatExpr;
            fn add(self, rhs: $rhs) -> MatExpr {
                self.$by(&rhs, 1.0)
            }
        }
        impl Sub<$rhs> for $lhs {
            type Output = MatExpr;
            fn sub(self, rhs: $rhs) -> MatExpr {
                self.$by(&rhs, -1.0)
            }
        }
    };
}
matexpr_add_sub!(MatExpr, MatExpr, add_scaled);
matexpr_add_sub!(MatExpr, &MatExpr, add_scaled);
matexpr_add_sub!(&MatExpr, MatExpr, add_scaled);
matexpr_add_sub!(&MatExpr, &MatExpr, add_scaled);

/// The operators between a matrix expression and a constant matrix, in either order.
macro_rules! matexpr_constops {
    ($lhs:ty, $rhs:ty) => {
        matexpr_add_sub!($lhs, $rhs, add_const);
        impl Mul<$rhs> for $lhs {
            type Output = MatExpr;
            fn mul(self, rhs: $rhs) -> MatExpr {
                self.right_mul(&rhs)
            }
        }
        impl Mul<$lhs> for $rhs {
            type Output = MatExpr;
            fn mul(self, rhs: $lhs) -> MatExpr {
                rhs.left_mul(&self)
            }
        }
        impl Add<$lhs> for $rhs {
            type Output = MatExpr;
            fn add(self, rhs: $lhs) -> MatExpr {
                rhs.add_const(&self, 1.0)
            }
        }
        impl Sub<$lhs> for $rhs {
            type Output = MatExpr;
            fn sub(self, rhs: $lhs) -> MatExpr {
                rhs.scaled(-1.0).add_const(&self, 1.0)
            }
        }
    };
}
matexpr_constops!(MatExpr, Mat);
matexpr_constops!(MatExpr, &Mat);
matexpr_constops!(&MatExpr, Mat);
matexpr_constops!(&MatExpr, &Mat);
scaling_ops!(MatExpr);

#[cfg(test)]
mod tests {
    use super::super::var::mat_var_expr as var;
    use super::*;

    #[test]
    fn products_with_constants_match_dense() {
        // X is 2x3 with unknowns 0..6; evaluate C X D at a point and compare with dense algebra.
        let x = var(0, 2, 3);
        let c = Mat::from_row_slice(2, 2, &[1.0, 2.0, 0.0, -1.0]);
        let d = Mat::from_row_slice(3, 1, &[0.5, 0.0, 2.0]);
        let e = (&c * &x) * &d + &Mat::from_element(2, 1, 1.0);
        e.check().unwrap();
        let pt: Vec<f64> = (0..6).map(|k| (k as f64) * 0.7 - 1.0).collect();
        let xv = Mat::from_column_slice(2, 3, &pt);
        let want = &c * &xv * &d + Mat::from_element(2, 1, 1.0);
        for i in 0..2 {
            assert!((e.at(i, 0).eval_at(&pt) - want[(i, 0)]).abs() < 1e-12);
        }
        let tr = (&x.transpose() * &c.transpose()).right_mul(&Mat::identity(2, 2));
        assert_eq!(tr.shape(), (3, 2));
    }

    #[test]
    fn shape_errors_are_deferred_faults() {
        let x = var(0, 2, 3);
        let bad = &x + &var(6, 3, 2);
        assert!(matches!(bad.check(), Err(SdpError::Dimension { .. })));
        let worse = (&bad * 2.0).transpose() + &bad.transpose();
        assert!(worse.check().is_err());
        assert!(x.trace().check().is_err());
        assert!(x.entry(5, 0).check().is_err());
        assert!((&Mat::identity(3, 3) * &x).check().is_err());
    }
}
