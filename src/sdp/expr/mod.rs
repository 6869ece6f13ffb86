//! Sparse affine expressions: scalar [`Affine`] and matrix [`MatExpr`] expressions in the unknowns
//! of a [`super::Model`], and the variable handles that create them.
//!
//! Every entry is a sorted, duplicate-free list of `(unknown index, coefficient)` pairs plus a
//! constant, so sums merge in linear time and products with constant matrices skip zero entries.
//! Operations whose shapes do not fit never panic: they return an expression carrying the error
//! (a *fault*), which is reported when the expression is used in a constraint, an objective or
//! [`super::Solution::eval`] (or on [`MatExpr::check`]). This keeps operator syntax
//! (`&a * &s + &s * &a.transpose() + &v`) usable without `?` at every step.
//!
//! Split along the code's seams: the variable handles (`var.rs`), scalar expressions
//! (`affine.rs`), matrix expressions (`matrix.rs`) and block matrices (`block.rs`). The sparse
//! term lists and the deferred faults that they all share live here.

use super::SdpError;

/// The scaling operators of an expression type `$t` that has `scaled(&self, f64) -> $t` and
/// `add_scaled(&self, &$t, f64) -> $t` ([`Affine`], [`MatExpr`]): `-e`, `e * f`, `f * e` (by
/// value and by reference), `e += &g` and `e -= &g`.
macro_rules! scaling_ops {
    ($t:ident) => {
        impl ::std::ops::Neg for $t {
            type Output = $t;
            fn neg(self) -> $t {
                self.scaled(-1.0)
            }
        }
        impl ::std::ops::Neg for &$t {
            type Output = $t;
            fn neg(self) -> $t {
                self.scaled(-1.0)
            }
        }
        impl ::std::ops::Mul<f64> for $t {
            type Output = $t;
            fn mul(self, f: f64) -> $t {
                self.scaled(f)
            }
        }
        impl ::std::ops::Mul<f64> for &$t {
            type Output = $t;
            fn mul(self, f: f64) -> $t {
                self.scaled(f)
            }
        }
        impl ::std::ops::Mul<$t> for f64 {
            type Output = $t;
            fn mul(self, e: $t) -> $t {
                e.scaled(self)
            }
        }
        impl ::std::ops::Mul<&$t> for f64 {
            type Output = $t;
            fn mul(self, e: &$t) -> $t {
                e.scaled(self)
            }
        }
        impl ::std::ops::AddAssign<&$t> for $t {
            fn add_assign(&mut self, rhs: &$t) {
                *self = self.add_scaled(rhs, 1.0);
            }
        }
        impl ::std::ops::SubAssign<&$t> for $t {
            fn sub_assign(&mut self, rhs: &$t) {
                *self = self.add_scaled(rhs, -1.0);
            }
        }
    };
}

/// `From<$src> for $target` by the source's `expr()`, for each listed source type (the variables
/// and scalars, by value and by reference, into [`Affine`] and [`MatExpr`]).
macro_rules! from_expr {
    ($target:ty: $($src:ty),+) => {
        $(impl From<$src> for $target {
            fn from(v: $src) -> Self {
                v.expr()
            }
        })+
    };
}

mod affine;
mod block;
mod matrix;
mod var;

pub use affine::Affine;
pub use block::Block;
pub use matrix::MatExpr;
pub use var::{MatVar, MatrixVar, Scalar, SymVar};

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

/// The fault of an operation whose shape check failed: `prior` (a fault its operands already
/// carry) if there is one, else an [`SdpError::Dimension`] for `op`.
fn dim_fault_after(
    prior: &Option<Box<SdpError>>,
    op: &'static str,
    detail: String,
) -> Option<Box<SdpError>> {
    first_fault(prior, &dim_fault(op, detail))
}

/// `Err` with the fault an expression carries, if any (`check` of every expression type).
fn fault_result(fault: &Option<Box<SdpError>>) -> Result<(), SdpError> {
    match fault {
        Some(e) => Err((**e).clone()),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonicalize_merges_and_drops_zeros() {
        let mut t = vec![(3, 1.0), (1, 2.0), (3, -1.0), (1, 0.5), (0, 0.0)];
        canonicalize(&mut t);
        assert_eq!(t, vec![(1, 2.5)]);
    }
}
