//! Block matrices of expressions: [`Block`] and [`MatExpr::block`].

use super::{Affine, MatExpr, dim_fault};
use crate::Mat;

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

#[cfg(test)]
mod tests {
    use super::super::var::mat_var_expr as var;
    use super::*;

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
