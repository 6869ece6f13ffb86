//! Recursive blocked solvers of the quasi-triangular Lyapunov and Sylvester equations
//! `T Y + Y T' = C` and `A X + X B' = C` (`T`, `A`, `B` real Schur forms), in the style of
//! RECSY (Jonsson & Kågström 2002): the equation is split in halves at a diagonal-block
//! boundary, the halves are solved recursively, and the coupling terms are updated with faer's
//! blocked, parallel matrix products, so that almost all of the `O(n^3)` work is level 3. Below
//! [`LEAF`] rows and columns the column-block kernels of [`super::lyapunov`] solve the leaf.
//!
//! Written by hand: neither nalgebra nor faer has a Sylvester or Lyapunov solver. This is the
//! triangular stage of the Bartels–Stewart solver of the paper's eqs. (3), (5) at large `n`.

use super::LinalgError;
use super::schur::{axpy, blocks, diag_block};
use faer::linalg::matmul::{
    matmul,
    triangular::{self, BlockStructure},
};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Accum, MatMut, MatRef, Par};

/// Leaf size of the recursion: blocks of at most this order are solved by the column-block
/// kernel (level 2, cache resident at this size).
pub(crate) const LEAF: usize = 48;

/// A split point near `n / 2` of quasi-triangular `t` that does not cut a 2x2 diagonal block.
fn split(t: MatRef<'_, f64>) -> usize {
    let n = t.nrows();
    let mut h = n / 2;
    if h > 0 && h < n && t[(h, h - 1)] != 0.0 {
        h += 1;
    }
    h
}

/// Solve `T Y + Y T' = C` in place (`y` holds `C` on entry, `Y` on exit) for symmetric `C`
/// (both triangles stored; `Y` is returned exactly symmetric off the leaves' diagonal blocks).
///
/// With `T = [T11, T12; 0, T22]`: `T22 Y22 + Y22 T22' = C22`, then the Sylvester equation
/// `T11 Y12 + Y12 T22' = C12 - T12 Y22`, then `T11 Y11 + Y11 T11' = C11 - T12 Y12' - Y12 T12'`
/// (the symmetric rank-`2k` update formed in its lower triangle only).
pub(crate) fn lyap_sym(
    t: MatRef<'_, f64>,
    y: MatMut<'_, f64>,
    tol: f64,
    par: Par,
) -> Result<(), LinalgError> {
    let n = t.nrows();
    let mut y = y;
    if n <= LEAF {
        return leaf_sylvester(t, t, y, tol, true);
    }
    let h = split(t);
    if h >= n {
        return leaf_sylvester(t, t, y, tol, true);
    }
    let (t11, t12, t22) = (
        t.submatrix(0, 0, h, h),
        t.submatrix(0, h, h, n - h),
        t.submatrix(h, h, n - h, n - h),
    );
    let (mut y11, mut y12, mut y21, mut y22) = y.rb_mut().split_at_mut(h, h);
    lyap_sym(t22, y22.rb_mut(), tol, par)?;
    matmul(y12.rb_mut(), Accum::Add, t12, y22.rb(), -1.0, par);
    sylvester(t11, t22, y12.rb_mut(), tol, par)?;
    triangular::matmul(
        y11.rb_mut(),
        BlockStructure::TriangularLower,
        Accum::Add,
        t12,
        BlockStructure::Rectangular,
        y12.rb().transpose(),
        BlockStructure::Rectangular,
        -1.0,
        par,
    );
    triangular::matmul(
        y11.rb_mut(),
        BlockStructure::TriangularLower,
        Accum::Add,
        y12.rb(),
        BlockStructure::Rectangular,
        t12.transpose(),
        BlockStructure::Rectangular,
        -1.0,
        par,
    );
    for j in 0..h {
        for i in 0..j {
            y11[(i, j)] = y11[(j, i)];
        }
    }
    lyap_sym(t11, y11.rb_mut(), tol, par)?;
    for j in 0..h {
        for i in 0..n - h {
            y21[(i, j)] = y12[(j, i)];
        }
    }
    Ok(())
}

/// Solve `A X + X B' = C` in place (`x` holds `C` on entry, `X` on exit), `A` (`m x m`) and `B`
/// (`k x k`) quasi-upper-triangular, by halving the larger of the two orders:
/// `A = [A11, A12; 0, A22]` gives `A22 X2 + X2 B' = C2`, `A11 X1 + X1 B' = C1 - A12 X2`;
/// `B = [B11, B12; 0, B22]` gives `A X2 + X2 B22' = C2`, `A X1 + X1 B11' = C1 - X2 B12'`.
pub(crate) fn sylvester(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    x: MatMut<'_, f64>,
    tol: f64,
    par: Par,
) -> Result<(), LinalgError> {
    let (m, k) = (a.nrows(), b.nrows());
    let mut x = x;
    if m == 0 || k == 0 {
        return Ok(());
    }
    if m <= LEAF && k <= LEAF {
        return leaf_sylvester(a, b, x, tol, false);
    }
    if m >= k {
        let h = split(a);
        if h >= m {
            return leaf_sylvester(a, b, x, tol, false);
        }
        let (mut x1, mut x2) = x.rb_mut().split_at_row_mut(h);
        sylvester(a.submatrix(h, h, m - h, m - h), b, x2.rb_mut(), tol, par)?;
        matmul(
            x1.rb_mut(),
            Accum::Add,
            a.submatrix(0, h, h, m - h),
            x2.rb(),
            -1.0,
            par,
        );
        sylvester(a.submatrix(0, 0, h, h), b, x1, tol, par)
    } else {
        let h = split(b);
        if h >= k {
            return leaf_sylvester(a, b, x, tol, false);
        }
        let (mut x1, mut x2) = x.rb_mut().split_at_col_mut(h);
        sylvester(a, b.submatrix(h, h, k - h, k - h), x2.rb_mut(), tol, par)?;
        matmul(
            x1.rb_mut(),
            Accum::Add,
            x2.rb(),
            b.submatrix(0, h, h, k - h).transpose(),
            -1.0,
            par,
        );
        sylvester(a, b.submatrix(0, 0, h, h), x1, tol, par)
    }
}

/// The leaf: `A X + X B' = C` by columns blocks from the last (`B'` is lower quasi-triangular),
/// each by back substitution over the row blocks of `A` ([`super::lyapunov`]'s small solver is
/// this with `A = B = T`). `symmetric` (then `A = B` and
/// `C` symmetric): column block `J` solves only the rows up to its own block and copies the rest
/// from the rows of the later columns (half the flops).
pub(crate) fn leaf_sylvester(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    x: MatMut<'_, f64>,
    tol: f64,
    symmetric: bool,
) -> Result<(), LinalgError> {
    let (m, k) = (a.nrows(), b.nrows());
    let mut x = x;
    let dense = |t: MatRef<'_, f64>| {
        let n = t.nrows();
        let mut v = vec![0.0; n * n];
        for j in 0..n {
            for i in 0..n {
                v[i + j * n] = t[(i, j)];
            }
        }
        v
    };
    let (ad, bd) = (dense(a), dense(b));
    let mut y = vec![0.0; m * k];
    for j in 0..k {
        for i in 0..m {
            y[i + j * m] = x[(i, j)];
        }
    }
    let (ta, tb) = (
        nalgebra::DMatrix::from_column_slice(m, m, &ad),
        nalgebra::DMatrix::from_column_slice(k, k, &bd),
    );
    let (bla, blb) = (blocks(&ta), blocks(&tb));
    for (jb, &(j0, sj)) in blb.iter().enumerate().rev() {
        let after = j0 + sj;
        let (head, tail) = y.split_at_mut(after * m);
        let cols = &mut head[j0 * m..];
        for jj in 0..sj {
            let col = &mut cols[jj * m..(jj + 1) * m];
            let rows = if symmetric {
                // Rows after.. of column j0 + jj: Y(i, j) = Y(j, i), column i already solved.
                for i in after..m {
                    col[i] = tail[(i - after) * m + j0 + jj];
                }
                after
            } else {
                m
            };
            // rhs(:, j) -= sum_{l >= after} Y(:, l) B(j, l)
            for l in after..k {
                let coef = bd[(j0 + jj) + l * k];
                if coef != 0.0 {
                    axpy(
                        -coef,
                        &tail[(l - after) * m..(l - after) * m + rows],
                        &mut col[..rows],
                    );
                }
            }
            if symmetric {
                // rhs(0..after, j) -= A(0..after, after..) Y(after.., j)
                for r in after..m {
                    let coef = col[r];
                    if coef != 0.0 {
                        let (top, _) = col.split_at_mut(after);
                        axpy(-coef, &ad[r * m..r * m + after], top);
                    }
                }
            }
        }
        let tjj = diag_block(&bd, k, j0, sj);
        let row_blocks = if symmetric { &bla[..=jb] } else { &bla[..] };
        super::lyapunov::back_substitute(&ad, m, row_blocks, cols, sj, &tjj, tol)?;
    }
    for j in 0..k {
        for i in 0..m {
            x[(i, j)] = y[i + j * m];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Mat;
    use crate::linalg::dense::as_faer;
    use crate::linalg::schur::real_schur;

    fn quasi_triangular(n: usize, seed: f64) -> Mat {
        let a = Mat::from_fn(n, n, |i, j| {
            let (x, y) = (i as f64, j as f64);
            (seed * x + 0.7 * y).sin() - if i == j { 2.0 } else { 0.0 }
                + if i == j + 1 { 1.5 } else { 0.0 }
                - if j == i + 1 { 1.5 } else { 0.0 }
        });
        real_schur(&a, "test").unwrap().t
    }

    /// The recursive solvers against the equations themselves (residuals formed here by plain
    /// products), at orders that exercise several recursion levels, odd splits and splits next
    /// to 2x2 blocks; the symmetric solver's result is symmetric.
    #[test]
    fn recursive_solvers_solve_the_equations() {
        for (n, k, seed) in [
            (7usize, 5usize, 1.0),
            (97, 130, 2.0),
            (211, 64, 3.0),
            (300, 300, 4.0),
        ] {
            let ta = quasi_triangular(n, seed);
            let tb = quasi_triangular(k, seed + 0.5);
            assert!(blocks(&ta).iter().any(|b| b.1 == 2));
            let c = Mat::from_fn(n, k, |i, j| ((i * 3 + j * 5) % 7) as f64 - 3.0);
            let mut x = c.clone();
            let xv = crate::linalg::dense::as_faer_mut(&mut x);
            sylvester(as_faer(&ta), as_faer(&tb), xv, 1e-13, Par::Seq).unwrap();
            let r = &ta * &x + &x * tb.transpose() - &c;
            assert!(
                r.norm() <= 1e-12 * (ta.norm() + tb.norm()) * x.norm(),
                "n = {n}, k = {k}"
            );
            let g = Mat::from_fn(n, n, |i, j| ((i * 3 + j * 5) % 7) as f64 - 3.0);
            let f = &g + g.transpose();
            let mut y = f.clone();
            let yv = crate::linalg::dense::as_faer_mut(&mut y);
            lyap_sym(as_faer(&ta), yv, 1e-13, Par::Seq).unwrap();
            let r = &ta * &y + &y * ta.transpose() - &f;
            assert!(r.norm() <= 1e-12 * ta.norm() * y.norm(), "n = {n}");
            assert!((&y - y.transpose()).norm() <= 1e-13 * y.norm());
        }
    }
}
