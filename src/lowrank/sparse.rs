//! Sparse matrices (faer's compressed sparse column type) and the pool of sparse LU
//! factorisations of `A + pI` that every low-rank solver draws on.
//!
//! **Why a pool.** LR-ADI and RADI solve one shifted system `(A + pI) V = W` per step, with a
//! shift `p` that changes from step to step (projection shifts). Factorising `A + pI` costs
//! far more than solving with the factors, and the dual search runs dozens of Lyapunov and
//! Riccati solves on the same `A`. So [`ShiftPool`] keeps up to
//! [`ShiftPoolSettings::max_factors`] numeric factorisations, all sharing one symbolic
//! factorisation of the pattern of `A + I` (faer's `SymbolicLu` with its fill-reducing column
//! ordering, computed once), and *snaps* a requested shift to a cached one when they are close
//! in the pseudo-hyperbolic distance of the left half-plane,
//! `rho(p, q) = |p - q| / |p + conj(q)|`, the natural metric of ADI's rational factors
//! `(z - p)/(z + conj(p))`. Snapping never affects correctness: the low-rank residual
//! formulas of LR-ADI and RADI hold for any shift sequence in the open left half-plane; it only
//! trades a little convergence speed for a large saving in factorisations.
//!
//! Closed loops are never formed: `(A + U V' + pI)^-1 W` is computed from solves with `A + pI`
//! by the Sherman–Morrison–Woodbury formula (in [`super::adi`] and [`super::radi`]), and
//! `(A' + pI)` solves use the transposed solve of the same factorisation.

use super::LowRankError;
use crate::Mat;
use faer::c64;
use faer::linalg::solvers::SolveCore;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{SparseColMat, SymbolicSparseColMat, Triplet};
use faer::{Conj, MatRef};

/// Sparse real matrix: faer's compressed sparse column format with `usize` indices.
pub type SparseMat = SparseColMat<usize, f64>;

/// A sparse matrix holding the nonzero entries of a dense one.
pub fn from_dense(m: &Mat) -> SparseMat {
    let mut t = Vec::new();
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            if m[(i, j)] != 0.0 {
                t.push(Triplet::new(i, j, m[(i, j)]));
            }
        }
    }
    // unwrap: indices are in range and duplicates cannot occur.
    SparseMat::try_new_from_triplets(m.nrows(), m.ncols(), &t).unwrap()
}

/// The dense form of a sparse matrix (for small matrices and tests).
pub fn to_dense(a: &SparseMat) -> Mat {
    let mut m = Mat::zeros(a.nrows(), a.ncols());
    for j in 0..a.ncols() {
        for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            m[(i, j)] += v;
        }
    }
    m
}

/// `true` when `a` is square and exactly symmetric (entry by entry).
pub fn is_symmetric(a: &SparseMat) -> bool {
    if a.nrows() != a.ncols() {
        return false;
    }
    let Ok(t) = a.as_ref().transpose().to_col_major() else {
        return false;
    };
    (0..a.ncols()).all(|j| {
        a.row_idx_of_col_raw(j) == t.row_idx_of_col_raw(j) && a.val_of_col(j) == t.val_of_col(j)
    })
}

/// Check that every stored entry of `a` is finite, naming the first bad one.
pub fn check_finite_sparse(a: &SparseMat, what: &str) -> Result<(), LowRankError> {
    for j in 0..a.ncols() {
        for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            if !v.is_finite() {
                return Err(LowRankError::NonFinite {
                    what: what.to_string(),
                    row: i + 1,
                    col: j + 1,
                });
            }
        }
    }
    Ok(())
}

/// `A X` (or `A' X` when `transpose`) for a dense `X`.
pub fn apply(a: &SparseMat, x: MatRef<'_, f64>, transpose: bool) -> faer::Mat<f64> {
    use faer::sparse::linalg::matmul::sparse_dense_matmul;
    let rows = if transpose { a.ncols() } else { a.nrows() };
    let mut out = faer::Mat::<f64>::zeros(rows, x.ncols());
    let par = crate::linalg::dense::par_for(rows / 64);
    if transpose {
        sparse_dense_matmul(
            out.as_mut(),
            faer::Accum::Replace,
            a.as_ref().transpose(),
            x,
            1.0,
            par,
        );
    } else {
        sparse_dense_matmul(out.as_mut(), faer::Accum::Replace, a.as_ref(), x, 1.0, par);
    }
    out
}

/// Settings of a [`ShiftPool`].
#[derive(Debug, Clone)]
pub struct ShiftPoolSettings {
    /// Most numeric factorisations kept at once. When the pool is full, a shift is snapped to
    /// the nearest cached one whatever the distance. Each factorisation of a 2-D five-point
    /// operator at `n = 10^5` takes roughly 50–100 MB (twice that for a complex shift).
    pub max_factors: usize,
    /// Snap a requested shift to a cached one within this pseudo-hyperbolic distance
    /// (module docs); 0 factorises every distinct shift.
    pub snap_distance: f64,
}

impl Default for ShiftPoolSettings {
    fn default() -> Self {
        Self {
            max_factors: 16,
            snap_distance: 0.3,
        }
    }
}

enum Factor {
    Real(Lu<usize, f64>),
    Complex(Lu<usize, c64>),
}

struct Cached {
    shift: c64,
    factor: Factor,
    uses: usize,
}

/// A shifted solve's result: real for a real shift, complex otherwise.
pub(crate) enum Solved {
    Real(faer::Mat<f64>),
    Complex(faer::Mat<c64>),
}

/// Statistics of a [`ShiftPool`] (part of every low-rank result's evidence).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct PoolStats {
    /// Numeric factorisations computed so far.
    pub factorizations: usize,
    /// Shifted solves performed so far (each with a block of right-hand sides).
    pub solves: usize,
    /// Solves whose shift was snapped to a cached factorisation.
    pub snapped: usize,
}

/// Factorisations of `A + pI` for a fixed sparse `A`, shared by all low-rank solvers (module
/// docs).
pub struct ShiftPool {
    a: SparseMat,
    /// Pattern of `A + I` (every diagonal entry present) and the value index of each diagonal.
    pattern: SymbolicSparseColMat<usize>,
    values: Vec<f64>,
    diag: Vec<usize>,
    symbolic: SymbolicLu<usize>,
    symmetric: bool,
    cache: Vec<Cached>,
    settings: ShiftPoolSettings,
    stats: PoolStats,
}

impl std::fmt::Debug for ShiftPool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShiftPool")
            .field("n", &self.a.nrows())
            .field("nnz", &self.values.len())
            .field("cached", &self.cache.len())
            .field("stats", &self.stats)
            .finish()
    }
}

/// Pseudo-hyperbolic distance of two points of the open left half-plane.
pub fn shift_distance(p: c64, q: c64) -> f64 {
    let den = (p + q.conj()).norm();
    if den > 0.0 {
        (p - q).norm() / den
    } else {
        f64::INFINITY
    }
}

impl ShiftPool {
    /// Validate `A` (square, finite) and compute the symbolic factorisation of `A + I`.
    pub fn new(a: &SparseMat, settings: ShiftPoolSettings) -> Result<Self, LowRankError> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(LowRankError::Dimension {
                what: "A".into(),
                expected: format!("{n}x{n}"),
                got: format!("{}x{}", a.nrows(), a.ncols()),
            });
        }
        check_finite_sparse(a, "A")?;
        let mut t: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(a.compute_nnz() + n);
        for j in 0..n {
            for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
                t.push(Triplet::new(i, j, v));
            }
            t.push(Triplet::new(j, j, 0.0));
        }
        let full = SparseMat::try_new_from_triplets(n, n, &t).map_err(|e| {
            LowRankError::Failed(format!("cannot assemble the pattern of A + I: {e:?}"))
        })?;
        let mut diag = Vec::with_capacity(n);
        let col_ptr = full.symbolic().col_ptr();
        for (j, &ptr) in col_ptr.iter().take(n).enumerate() {
            let rows = full.row_idx_of_col_raw(j);
            // unwrap: the diagonal entry was inserted above and the rows are sorted.
            let k = rows.binary_search(&j).unwrap();
            diag.push(ptr + k);
        }
        let symbolic = SymbolicLu::try_new(full.symbolic())
            .map_err(|e| LowRankError::Failed(format!("symbolic LU of A + I failed: {e:?}")))?;
        let symmetric = is_symmetric(a);
        let (pattern, values) = full.into_parts();
        Ok(Self {
            a: a.clone(),
            pattern,
            values,
            diag,
            symbolic,
            symmetric,
            cache: Vec::new(),
            settings,
            stats: PoolStats::default(),
        })
    }

    /// The matrix `A`.
    pub fn a(&self) -> &SparseMat {
        &self.a
    }

    /// The order `n` of `A`.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }

    /// `true` when `A` is exactly symmetric.
    pub fn is_symmetric(&self) -> bool {
        self.symmetric
    }

    /// Statistics so far.
    pub fn stats(&self) -> PoolStats {
        self.stats
    }

    /// The shifts whose factorisations are cached (imaginary parts >= 0).
    pub fn cached_shifts(&self) -> Vec<c64> {
        self.cache.iter().map(|c| c.shift).collect()
    }

    /// The cached factorisation to use for `shift` (imaginary part >= 0), factorising if needed.
    fn factor_for(&mut self, shift: c64) -> Result<usize, LowRankError> {
        let nearest = self
            .cache
            .iter()
            .enumerate()
            .map(|(k, c)| (k, shift_distance(shift, c.shift)))
            .min_by(|x, y| x.1.total_cmp(&y.1));
        if let Some((k, d)) = nearest
            && (d <= self.settings.snap_distance || self.cache.len() >= self.settings.max_factors)
        {
            if d > 0.0 {
                self.stats.snapped += 1;
            }
            return Ok(k);
        }
        let fail = |reason: String| LowRankError::Factorization {
            re: shift.re,
            im: shift.im,
            reason,
        };
        let factor = if shift.im == 0.0 {
            let mut v = self.values.clone();
            for &d in &self.diag {
                v[d] += shift.re;
            }
            let m = SparseColMat::new(self.pattern.clone(), v);
            Factor::Real(
                Lu::try_new_with_symbolic(self.symbolic.clone(), m.as_ref())
                    .map_err(|e| fail(format!("{e:?}")))?,
            )
        } else {
            let mut v: Vec<c64> = self.values.iter().map(|&x| c64::new(x, 0.0)).collect();
            for &d in &self.diag {
                v[d] += shift;
            }
            let m = SparseColMat::new(self.pattern.clone(), v);
            Factor::Complex(
                Lu::try_new_with_symbolic(self.symbolic.clone(), m.as_ref())
                    .map_err(|e| fail(format!("{e:?}")))?,
            )
        };
        self.stats.factorizations += 1;
        self.cache.push(Cached {
            shift,
            factor,
            uses: 0,
        });
        Ok(self.cache.len() - 1)
    }

    /// Solve `(A + pI) X = rhs` (or `(A' + pI) X = rhs` when `transpose`) for a real `rhs`,
    /// with `p` the requested shift or a cached one near it. Returns the shift used
    /// (imaginary part >= 0) and the solution.
    ///
    /// A requested shift must lie in the open left half-plane; its sign of imaginary part is
    /// dropped (the real-arithmetic ADI and RADI steps treat `p` and `conj(p)` together).
    pub(crate) fn solve(
        &mut self,
        shift: c64,
        transpose: bool,
        rhs: MatRef<'_, f64>,
    ) -> Result<(c64, Solved), LowRankError> {
        if !(shift.re < 0.0 && shift.im.is_finite()) {
            return Err(LowRankError::Failed(format!(
                "internal: shift {shift} is not in the open left half-plane"
            )));
        }
        let shift = c64::new(shift.re, shift.im.abs());
        let k = self.factor_for(shift)?;
        self.stats.solves += 1;
        let cached = &mut self.cache[k];
        cached.uses += 1;
        let used = cached.shift;
        let conj = Conj::No;
        let out = match &cached.factor {
            Factor::Real(lu) => {
                let mut x = rhs.to_owned();
                if transpose {
                    lu.solve_transpose_in_place_with_conj(conj, x.as_mut());
                } else {
                    lu.solve_in_place_with_conj(conj, x.as_mut());
                }
                Solved::Real(x)
            }
            Factor::Complex(lu) => {
                let mut x = faer::Mat::<c64>::from_fn(rhs.nrows(), rhs.ncols(), |i, j| {
                    c64::new(rhs[(i, j)], 0.0)
                });
                if transpose {
                    lu.solve_transpose_in_place_with_conj(conj, x.as_mut());
                } else {
                    lu.solve_in_place_with_conj(conj, x.as_mut());
                }
                Solved::Complex(x)
            }
        };
        let finite = match &out {
            Solved::Real(x) => x.col_iter().all(|c| c.iter().all(|v| v.is_finite())),
            Solved::Complex(x) => x
                .col_iter()
                .all(|c| c.iter().all(|v| v.re.is_finite() && v.im.is_finite())),
        };
        if !finite {
            return Err(LowRankError::Factorization {
                re: used.re,
                im: used.im,
                reason: "the solve produced non-finite values (A + pI is singular to working \
                         precision)"
                    .into(),
            });
        }
        Ok((used, out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shifted_solves_match_dense() {
        let d = Mat::from_row_slice(3, 3, &[-4.0, 1.0, 0.0, 0.5, -3.0, 2.0, 0.0, 1.0, -5.0]);
        let a = from_dense(&d);
        assert!(!is_symmetric(&a));
        let mut pool = ShiftPool::new(&a, ShiftPoolSettings::default()).unwrap();
        let b = faer::Mat::<f64>::from_fn(3, 2, |i, j| (i + 2 * j) as f64 - 1.0);
        for (shift, transpose) in [(c64::new(-1.0, 0.0), false), (c64::new(-2.0, 3.0), true)] {
            let (used, x) = pool.solve(shift, transpose, b.as_ref()).unwrap();
            assert_eq!(used, shift);
            let m = if transpose { d.transpose() } else { d.clone() };
            let mc = m.map(|v| nalgebra::Complex::new(v, 0.0))
                + Mat::identity(3, 3).map(|v| nalgebra::Complex::new(v, 0.0)) * shift;
            let x = match x {
                Solved::Real(x) => {
                    nalgebra::DMatrix::from_fn(3, 2, |i, j| nalgebra::Complex::new(x[(i, j)], 0.0))
                }
                Solved::Complex(x) => nalgebra::DMatrix::from_fn(3, 2, |i, j| x[(i, j)]),
            };
            let bc =
                nalgebra::DMatrix::from_fn(3, 2, |i, j| nalgebra::Complex::new(b[(i, j)], 0.0));
            assert!((mc * x - bc).norm() < 1e-13);
        }
        // A nearby shift reuses the cached factorisation.
        let (used, _) = pool.solve(c64::new(-1.1, 0.0), false, b.as_ref()).unwrap();
        assert_eq!(used, c64::new(-1.0, 0.0));
        assert_eq!(pool.stats().factorizations, 2);
        assert_eq!(pool.stats().snapped, 1);
    }
}
