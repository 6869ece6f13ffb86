//! Sparse affine expressions: scalar [`Affine`] and matrix [`MatExpr`] expressions in the unknowns
//! of a [`super::Model`], and the variable handles that create them.
//!
//! Every entry is a sorted, duplicate-free list of `(unknown index, coefficient)` pairs plus a
//! constant, so sums merge in linear time and products with constant matrices skip zero entries.
//! Operations whose shapes do not fit never panic: they return an expression carrying the error
//! (a *fault*), which is reported when the expression is used in a constraint, an objective or
//! [`super::Solution::eval`] (or on [`MatExpr::check`]). This keeps operator syntax
//! (`&a * &s + &s * &a.transpose() + &v`) usable without `?` at every step.

use super::SdpError;
use crate::Mat;
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// Merge a list of terms in place: sort by unknown index, add duplicates, drop exact zeros.
pub(crate) fn canonicalize(terms: &mut Vec<(usize, f64)>) {
    if terms.len() > 1 {
        terms.sort_unstable_by_key(|t| t.0);
        let mut w = 0;
        for r in 1..terms.len() {
            if terms[r].0 == terms[w].0 {
                terms[w].1 += terms[r].1;
            } else {
                w += 1;
                terms[w] = terms[r];
            }
        }
        terms.truncate(w + 1);
    }
    terms.retain(|t| t.1 != 0.0);
}

/// Merge two canonical term lists `a + f b` (linear time).
fn merge_scaled(a: &[(usize, f64)], b: &[(usize, f64)], f: f64) -> Vec<(usize, f64)> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        match a[i].0.cmp(&b[j].0) {
            std::cmp::Ordering::Less => {
                out.push(a[i]);
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                out.push((b[j].0, f * b[j].1));
                j += 1;
            }
            std::cmp::Ordering::Equal => {
                let v = a[i].1 + f * b[j].1;
                if v != 0.0 {
                    out.push((a[i].0, v));
                }
                i += 1;
                j += 1;
            }
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend(b[j..].iter().map(|&(k, v)| (k, f * v)));
    if f == 0.0 {
        out.retain(|t| t.1 != 0.0);
    }
    out
}

/// The first of two faults (for binary operations).
fn first_fault(a: &Option<Box<SdpError>>, b: &Option<Box<SdpError>>) -> Option<Box<SdpError>> {
    a.clone().or_else(|| b.clone())
}

fn dim_fault(op: &'static str, detail: String) -> Option<Box<SdpError>> {
    Some(Box::new(SdpError::Dimension { op, detail }))
}

// ---------------------------------------------------------------------------------------------
// Variable handles
// ---------------------------------------------------------------------------------------------

/// Handle of a scalar variable (one unknown). Created by [`super::Model::scalar_var`].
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
/// column by column). Created by [`super::Model::sym_var`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SymVar {
    pub(crate) offset: usize,
    pub(crate) n: usize,
}

/// Handle of a full `rows x cols` matrix variable (`rows * cols` unknowns, column-major).
/// Created by [`super::Model::mat_var`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MatVar {
    pub(crate) offset: usize,
    pub(crate) rows: usize,
    pub(crate) cols: usize,
}

/// A matrix-valued variable handle ([`SymVar`] or [`MatVar`]).
pub trait MatrixVar {
    /// Number of rows.
    fn nrows(&self) -> usize;
    /// Number of columns.
    fn ncols(&self) -> usize;
    /// Index of the unknown holding entry `(i, j)` (`i < nrows`, `j < ncols`).
    fn unknown(&self, i: usize, j: usize) -> usize;
    /// The variable as a matrix expression (entry `(i, j)` is its unknown with coefficient 1).
    fn expr(&self) -> MatExpr {
        let (r, c) = (self.nrows(), self.ncols());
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
    fn nrows(&self) -> usize {
        self.n
    }
    fn ncols(&self) -> usize {
        self.n
    }
    fn unknown(&self, i: usize, j: usize) -> usize {
        let (r, c) = if i <= j { (i, j) } else { (j, i) };
        self.offset + c * (c + 1) / 2 + r
    }
}

impl MatrixVar for MatVar {
    fn nrows(&self) -> usize {
        self.rows
    }
    fn ncols(&self) -> usize {
        self.cols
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

// ---------------------------------------------------------------------------------------------
// Affine scalar expressions
// ---------------------------------------------------------------------------------------------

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

    /// `f * self`.
    pub fn scaled(&self, f: f64) -> Affine {
        if f == 0.0 {
            return Affine {
                fault: self.fault.clone(),
                ..Affine::zero()
            };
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
        match &self.fault {
            Some(e) => Err((**e).clone()),
            None => Ok(()),
        }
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
    fn max_abs_diff(&self, other: &Affine) -> f64 {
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
impl From<Scalar> for Affine {
    fn from(s: Scalar) -> Self {
        s.expr()
    }
}
impl From<&Scalar> for Affine {
    fn from(s: &Scalar) -> Self {
        s.expr()
    }
}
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

impl Neg for Affine {
    type Output = Affine;
    fn neg(self) -> Affine {
        self.scaled(-1.0)
    }
}
impl Neg for &Affine {
    type Output = Affine;
    fn neg(self) -> Affine {
        self.scaled(-1.0)
    }
}
impl Mul<f64> for Affine {
    type Output = Affine;
    fn mul(self, f: f64) -> Affine {
        self.scaled(f)
    }
}
impl Mul<f64> for &Affine {
    type Output = Affine;
    fn mul(self, f: f64) -> Affine {
        self.scaled(f)
    }
}
impl Mul<Affine> for f64 {
    type Output = Affine;
    fn mul(self, a: Affine) -> Affine {
        a.scaled(self)
    }
}
impl Mul<&Affine> for f64 {
    type Output = Affine;
    fn mul(self, a: &Affine) -> Affine {
        a.scaled(self)
    }
}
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
impl AddAssign<&Affine> for Affine {
    fn add_assign(&mut self, rhs: &Affine) {
        *self = self.add_scaled(rhs, 1.0);
    }
}
impl SubAssign<&Affine> for Affine {
    fn sub_assign(&mut self, rhs: &Affine) {
        *self = self.add_scaled(rhs, -1.0);
    }
}

// ---------------------------------------------------------------------------------------------
// Matrix expressions
// ---------------------------------------------------------------------------------------------

/// An affine matrix expression: a `rows x cols` array (column-major) of [`Affine`] entries.
#[derive(Debug, Clone, PartialEq)]
pub struct MatExpr {
    pub(crate) rows: usize,
    pub(crate) cols: usize,
    pub(crate) entries: Vec<Affine>,
    pub(crate) fault: Option<Box<SdpError>>,
}

/// One block of [`MatExpr::block`].
#[derive(Debug, Clone, Copy)]
pub enum Block<'a> {
    /// An expression block.
    Expr(&'a MatExpr),
    /// A constant block.
    Const(&'a Mat),
    /// A zero block; its size is taken from the other blocks of its block row and column.
    Zero,
    /// `c * I`; square, its size taken from the other blocks of its block row and column.
    Identity(f64),
}

impl<'a> From<&'a MatExpr> for Block<'a> {
    fn from(e: &'a MatExpr) -> Self {
        Block::Expr(e)
    }
}
impl<'a> From<&'a Mat> for Block<'a> {
    fn from(m: &'a Mat) -> Self {
        Block::Const(m)
    }
}

impl MatExpr {
    fn faulty(rows: usize, cols: usize, fault: Option<Box<SdpError>>) -> MatExpr {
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
        match &self.fault {
            Some(e) => Err((**e).clone()),
            None => Ok(()),
        }
    }

    /// Entry `(i, j)`; a faulty expression when out of range.
    pub fn entry(&self, i: usize, j: usize) -> Affine {
        if i >= self.rows || j >= self.cols {
            return Affine {
                fault: dim_fault(
                    "entry",
                    format!("({i}, {j}) of a {}x{} expression", self.rows, self.cols),
                ),
                ..Affine::zero()
            };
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
            return Affine {
                fault: first_fault(
                    &self.fault,
                    &dim_fault(
                        "trace",
                        format!("of a non-square {}x{} expression", self.rows, self.cols),
                    ),
                ),
                ..Affine::zero()
            };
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
            return Affine {
                fault: first_fault(
                    &self.fault,
                    &dim_fault(
                        "dot",
                        format!(
                            "{}x{} expression with a {}x{} matrix",
                            self.rows,
                            self.cols,
                            m.nrows(),
                            m.ncols()
                        ),
                    ),
                ),
                ..Affine::zero()
            };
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

    /// `self + f * other` (faulty if the shapes differ).
    pub fn add_scaled(&self, other: &MatExpr, f: f64) -> MatExpr {
        if self.shape() != other.shape() {
            return MatExpr::faulty(
                self.rows,
                self.cols,
                first_fault(
                    &first_fault(&self.fault, &other.fault),
                    &dim_fault(
                        "add",
                        format!(
                            "{}x{} and {}x{}",
                            self.rows, self.cols, other.rows, other.cols
                        ),
                    ),
                ),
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
            return MatExpr::faulty(
                self.rows,
                self.cols,
                first_fault(
                    &self.fault,
                    &dim_fault(
                        "add",
                        format!(
                            "{}x{} expression and {}x{} constant",
                            self.rows,
                            self.cols,
                            m.nrows(),
                            m.ncols()
                        ),
                    ),
                ),
            );
        }
        let mut out = self.clone();
        for (e, &c) in out.entries.iter_mut().zip(m.iter()) {
            e.constant += f * c;
        }
        out
    }

    /// `c * self` for a constant `c` (`p x rows`).
    pub fn left_mul(&self, c: &Mat) -> MatExpr {
        let (p, r) = (c.nrows(), c.ncols());
        if r != self.rows {
            return MatExpr::faulty(
                p,
                self.cols,
                first_fault(
                    &self.fault,
                    &dim_fault(
                        "mul",
                        format!(
                            "{p}x{r} constant times {}x{} expression",
                            self.rows, self.cols
                        ),
                    ),
                ),
            );
        }
        let mut entries = Vec::with_capacity(p * self.cols);
        let mut buf = Vec::new();
        for j in 0..self.cols {
            for i in 0..p {
                buf.clear();
                let mut constant = 0.0;
                for k in 0..r {
                    let ck = c[(i, k)];
                    if ck != 0.0 {
                        let e = self.at(k, j);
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
            rows: p,
            cols: self.cols,
            entries,
            fault: self.fault.clone(),
        }
    }

    /// `self * d` for a constant `d` (`cols x q`).
    pub fn right_mul(&self, d: &Mat) -> MatExpr {
        let (r, q) = (d.nrows(), d.ncols());
        if r != self.cols {
            return MatExpr::faulty(
                self.rows,
                q,
                first_fault(
                    &self.fault,
                    &dim_fault(
                        "mul",
                        format!(
                            "{}x{} expression times {r}x{q} constant",
                            self.rows, self.cols
                        ),
                    ),
                ),
            );
        }
        let mut entries = Vec::with_capacity(self.rows * q);
        let mut buf = Vec::new();
        for j in 0..q {
            for i in 0..self.rows {
                buf.clear();
                let mut constant = 0.0;
                for k in 0..r {
                    let dk = d[(k, j)];
                    if dk != 0.0 {
                        let e = self.at(i, k);
                        buf.extend(e.terms.iter().map(|&(idx, v)| (idx, dk * v)));
                        constant += dk * e.constant;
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
            rows: self.rows,
            cols: q,
            entries,
            fault: self.fault.clone(),
        }
    }

    /// `(self + self') / 2` (faulty if not square).
    pub fn sym_part(&self) -> MatExpr {
        if self.rows != self.cols {
            return MatExpr::faulty(
                self.rows,
                self.cols,
                first_fault(
                    &self.fault,
                    &dim_fault(
                        "sym_part",
                        format!("of a non-square {}x{} expression", self.rows, self.cols),
                    ),
                ),
            );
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

    /// Block matrix `[[B00, B01, ..], [B10, ..], ..]` of expressions, constants, zero and
    /// scaled-identity blocks. Block rows must have consistent heights and block columns
    /// consistent widths; [`Block::Zero`] / [`Block::Identity`] take their size from the others.
    /// Mismatches give a faulty expression.
    pub fn block(blocks: &[&[Block<'_>]]) -> MatExpr {
        let nbr = blocks.len();
        let nbc = blocks.first().map_or(0, |r| r.len());
        let fail = |detail: String| MatExpr::faulty(0, 0, dim_fault("block", detail));
        if blocks.iter().any(|r| r.len() != nbc) {
            return fail("block rows have different numbers of blocks".into());
        }
        let size = |b: &Block<'_>| -> Option<(usize, usize)> {
            match b {
                Block::Expr(e) => Some(e.shape()),
                Block::Const(m) => Some(m.shape()),
                Block::Zero | Block::Identity(_) => None,
            }
        };
        let mut heights: Vec<Option<usize>> = vec![None; nbr];
        let mut widths: Vec<Option<usize>> = vec![None; nbc];
        for (bi, row) in blocks.iter().enumerate() {
            for (bj, b) in row.iter().enumerate() {
                if let Some((h, w)) = size(b) {
                    for (slot, v, what) in [
                        (&mut heights[bi], h, "height"),
                        (&mut widths[bj], w, "width"),
                    ] {
                        match slot {
                            Some(old) if *old != v => {
                                return fail(format!(
                                    "block ({bi}, {bj}) has {what} {v}, expected {old}"
                                ));
                            }
                            _ => *slot = Some(v),
                        }
                    }
                }
            }
        }
        // Identity blocks fix a missing height from the width and vice versa.
        for (bi, row) in blocks.iter().enumerate() {
            for (bj, b) in row.iter().enumerate() {
                if let Block::Identity(_) = b {
                    match (heights[bi], widths[bj]) {
                        (None, Some(w)) => heights[bi] = Some(w),
                        (Some(h), None) => widths[bj] = Some(h),
                        (Some(h), Some(w)) if h != w => {
                            return fail(format!(
                                "identity block ({bi}, {bj}) would be {h}x{w} (not square)"
                            ));
                        }
                        _ => {}
                    }
                }
            }
        }
        let (Some(heights), Some(widths)): (Option<Vec<usize>>, Option<Vec<usize>>) = (
            heights.iter().copied().collect(),
            widths.iter().copied().collect(),
        ) else {
            return fail(
                "a block row or column has only zero/identity blocks of unknown size".into(),
            );
        };
        let rows: usize = heights.iter().sum();
        let cols: usize = widths.iter().sum();
        let mut out = MatExpr::zeros(rows, cols);
        let mut r0 = 0;
        for (bi, row) in blocks.iter().enumerate() {
            let mut c0 = 0;
            for (bj, b) in row.iter().enumerate() {
                let (h, w) = (heights[bi], widths[bj]);
                match b {
                    Block::Expr(e) => {
                        if out.fault.is_none() {
                            out.fault = e.fault.clone();
                        }
                        for j in 0..w {
                            for i in 0..h {
                                out.entries[(c0 + j) * rows + r0 + i] = e.at(i, j).clone();
                            }
                        }
                    }
                    Block::Const(m) => {
                        for j in 0..w {
                            for i in 0..h {
                                out.entries[(c0 + j) * rows + r0 + i] = Affine::constant(m[(i, j)]);
                            }
                        }
                    }
                    Block::Identity(c) => {
                        if h != w {
                            return fail(format!(
                                "identity block ({bi}, {bj}) would be {h}x{w} (not square)"
                            ));
                        }
                        for i in 0..h {
                            out.entries[(c0 + i) * rows + r0 + i] = Affine::constant(*c);
                        }
                    }
                    Block::Zero => {}
                }
                c0 += w;
            }
            r0 += heights[bi];
        }
        out
    }
}

impl From<&SymVar> for MatExpr {
    fn from(v: &SymVar) -> Self {
        v.expr()
    }
}
impl From<SymVar> for MatExpr {
    fn from(v: SymVar) -> Self {
        v.expr()
    }
}
impl From<&MatVar> for MatExpr {
    fn from(v: &MatVar) -> Self {
        v.expr()
    }
}
impl From<MatVar> for MatExpr {
    fn from(v: MatVar) -> Self {
        v.expr()
    }
}
impl From<&Mat> for MatExpr {
    fn from(m: &Mat) -> Self {
        MatExpr::from_const(m)
    }
}

macro_rules! matexpr_binops {
    ($lhs:ty, $rhs:ty) => {
        impl Add<$rhs> for $lhs {
            type Output = MatExpr;
            fn add(self, rhs: $rhs) -> MatExpr {
                self.add_scaled(&rhs, 1.0)
            }
        }
        impl Sub<$rhs> for $lhs {
            type Output = MatExpr;
            fn sub(self, rhs: $rhs) -> MatExpr {
                self.add_scaled(&rhs, -1.0)
            }
        }
    };
}
matexpr_binops!(MatExpr, MatExpr);
matexpr_binops!(MatExpr, &MatExpr);
matexpr_binops!(&MatExpr, MatExpr);
matexpr_binops!(&MatExpr, &MatExpr);

macro_rules! matexpr_constops {
    ($lhs:ty, $rhs:ty) => {
        impl Add<$rhs> for $lhs {
            type Output = MatExpr;
            fn add(self, rhs: $rhs) -> MatExpr {
                self.add_const(&rhs, 1.0)
            }
        }
        impl Sub<$rhs> for $lhs {
            type Output = MatExpr;
            fn sub(self, rhs: $rhs) -> MatExpr {
                self.add_const(&rhs, -1.0)
            }
        }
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

impl Neg for MatExpr {
    type Output = MatExpr;
    fn neg(self) -> MatExpr {
        self.scaled(-1.0)
    }
}
impl Neg for &MatExpr {
    type Output = MatExpr;
    fn neg(self) -> MatExpr {
        self.scaled(-1.0)
    }
}
impl Mul<f64> for MatExpr {
    type Output = MatExpr;
    fn mul(self, f: f64) -> MatExpr {
        self.scaled(f)
    }
}
impl Mul<f64> for &MatExpr {
    type Output = MatExpr;
    fn mul(self, f: f64) -> MatExpr {
        self.scaled(f)
    }
}
impl Mul<MatExpr> for f64 {
    type Output = MatExpr;
    fn mul(self, e: MatExpr) -> MatExpr {
        e.scaled(self)
    }
}
impl Mul<&MatExpr> for f64 {
    type Output = MatExpr;
    fn mul(self, e: &MatExpr) -> MatExpr {
        e.scaled(self)
    }
}
impl AddAssign<&MatExpr> for MatExpr {
    fn add_assign(&mut self, rhs: &MatExpr) {
        *self = self.add_scaled(rhs, 1.0);
    }
}
impl SubAssign<&MatExpr> for MatExpr {
    fn sub_assign(&mut self, rhs: &MatExpr) {
        *self = self.add_scaled(rhs, -1.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn var(offset: usize, r: usize, c: usize) -> MatExpr {
        MatVar {
            offset,
            rows: r,
            cols: c,
        }
        .expr()
    }

    #[test]
    fn canonicalize_merges_and_drops_zeros() {
        let mut t = vec![(3, 1.0), (1, 2.0), (3, -1.0), (1, 0.5), (0, 0.0)];
        canonicalize(&mut t);
        assert_eq!(t, vec![(1, 2.5)]);
    }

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

    #[test]
    fn block_infers_zero_and_identity_sizes() {
        let x = var(0, 2, 3);
        let xt = x.transpose();
        let b = MatExpr::block(&[
            &[Block::Identity(2.0), Block::Expr(&x)],
            &[Block::Expr(&xt), Block::Zero],
        ]);
        b.check().unwrap();
        assert_eq!(b.shape(), (5, 5));
        assert_eq!(b.at(1, 1).constant_part(), 2.0);
        assert_eq!(b.at(0, 2).terms(), &[(0, 1.0)]);
        assert_eq!(b.at(2, 0).terms(), &[(0, 1.0)]);
        assert!(b.at(4, 4).is_constant());
        assert_eq!(b.asymmetry(), 0.0);
        let bad = MatExpr::block(&[&[Block::Expr(&x)], &[Block::Expr(&x.transpose())]]);
        assert!(bad.check().is_err());
        let unknown = MatExpr::block(&[&[Block::Zero, Block::Expr(&x)]]);
        assert!(unknown.check().is_err());
    }
}
