//! The robust eigenvector method (Kautsky–Nichols–Van Dooren method 0, Tits–Yang for complex
//! pairs; steps 1–4 of the [module docs](super)) and the gain it gives.

use nalgebra::{Complex, ComplexField, DMatrix, DVector};

use super::poles::{group_poles, match_poles};
use super::{PlaceError, PlaceSettings, Placement, Role, check_inputs};
use crate::Mat;
use crate::linalg::closed_loop_eigenvalues;

type C64 = Complex<f64>;
type CMat = DMatrix<C64>;

/// Full `n x n` left singular basis of `b` (n x m) and its singular values (descending).
fn full_left_svd(b: &Mat) -> Result<(Mat, Vec<f64>), PlaceError> {
    let n = b.nrows();
    let m = b.ncols();
    let padded = if m >= n {
        b.clone()
    } else {
        let mut p = Mat::zeros(n, n);
        p.view_mut((0, 0), (n, m)).copy_from(b);
        p
    };
    let svd = padded
        .try_svd(true, false, f64::EPSILON, MAX_SWEEPS)
        .ok_or(PlaceError::NotConverged { what: "SVD of B" })?;
    let sv: Vec<f64> = svd.singular_values.iter().take(m.min(n)).cloned().collect();
    let u = svd.u.ok_or(PlaceError::NotConverged { what: "SVD of B" })?;
    Ok((u, sv))
}

/// Iteration cap of the SVD / eigenvalue iterations (they converge in a few sweeps per
/// eigenvalue; the cap only turns a pathological non-convergence into an error).
const MAX_SWEEPS: usize = 10_000;

pub(super) fn singular_values(m: &Mat) -> Option<DVector<f64>> {
    m.clone()
        .try_svd(false, false, f64::EPSILON, MAX_SWEEPS)
        .map(|s| s.singular_values)
}

/// Min-norm solver and null space of a full-row-rank `(n - r) x n` matrix `N` (generic over
/// real and complex entries), via the SVD of `N` padded with `r` zero rows.
struct NullSolver<T: ComplexField<RealField = f64>> {
    /// Orthonormal null-space basis (n x r).
    basis: DMatrix<T>,
    /// Left singular vectors restricted to the first `n - r` rows (the others vanish).
    u: DMatrix<T>,
    /// Right singular vectors of the nonzero singular values (n x (n - r)).
    v: DMatrix<T>,
    /// Nonzero singular values.
    sigma: Vec<f64>,
}

impl<T: ComplexField<RealField = f64>> NullSolver<T> {
    fn new(nmat: DMatrix<T>, n: usize) -> Result<Self, PlaceError> {
        let k = nmat.nrows(); // n - r
        let r = n - k;
        if k == 0 {
            return Ok(Self {
                basis: DMatrix::identity(n, n),
                u: DMatrix::zeros(0, 0),
                v: DMatrix::zeros(n, 0),
                sigma: Vec::new(),
            });
        }
        // A pole near f64::MAX overflows `U_1'(A - l I)`; nalgebra's SVD panics on the NaN that
        // follows (fuzz regression `place_pole_overflow`).
        if !nmat.iter().all(|v| v.clone().is_finite()) {
            return Err(crate::linalg::LinalgError::NonFinite {
                what: "U_1'(A - pole I) (a pole too large for double precision)",
            }
            .into());
        }
        let mut padded = DMatrix::<T>::zeros(n, n);
        padded.view_mut((0, 0), (k, n)).copy_from(&nmat);
        let svd = padded.try_svd(true, true, f64::EPSILON, MAX_SWEEPS).ok_or(
            PlaceError::NotConverged {
                what: "SVD for the eigenvector spaces",
            },
        )?;
        let vt = svd.v_t.ok_or(PlaceError::NotConverged {
            what: "SVD for the eigenvector spaces",
        })?;
        let u = svd.u.ok_or(PlaceError::NotConverged {
            what: "SVD for the eigenvector spaces",
        })?;
        let v = vt.adjoint();
        Ok(Self {
            basis: v.columns(k, r).into_owned(),
            u: u.view((0, 0), (k, k)).into_owned(),
            v: v.columns(0, k).into_owned(),
            sigma: svd.singular_values.iter().take(k).cloned().collect(),
        })
    }

    /// Minimum-norm solution `y` of `N y = rhs`.
    fn solve(&self, rhs: &DVector<T>) -> DVector<T> {
        let mut coef = self.u.adjoint() * rhs;
        for (c, &s) in coef.iter_mut().zip(&self.sigma) {
            *c = c.clone().unscale(s);
        }
        &self.v * coef
    }
}

/// Columns of `X` belonging to one group and how they may be updated.
enum Block {
    /// A real pole: one column, free in `basis` (n x r, orthonormal).
    Real { col: usize, basis: Mat },
    /// A complex pair: columns `col` (real part) and `col + 1` (imaginary part) of one complex
    /// eigenvector, free in `basis` (complex n x r, orthonormal).
    Pair { col: usize, basis: CMat },
}

/// The placement behind [`super::place_with`] (and, on the dual pair,
/// [`super::place_observer_with`]) once the shapes are checked: steps 1–4 of the module docs,
/// then the achieved poles recomputed and matched.
pub(super) fn place_impl(
    a: &Mat,
    b: &Mat,
    poles: &[(f64, f64)],
    settings: &PlaceSettings,
    role: Role,
) -> Result<Placement, PlaceError> {
    let n = a.nrows();
    let m = b.ncols();
    check_inputs(a, b, poles, role)?;
    if n == 0 {
        return Ok(Placement {
            gain: Mat::zeros(m, 0),
            achieved_poles: Vec::new(),
            max_pole_error: 0.0,
            iterations: 0,
            eigenvector_condition: 1.0,
        });
    }
    let groups = group_poles(poles, settings.group_tolerance)?;

    // Controllability (observability for the dual pair): PBH rank test.
    let modes =
        crate::linalg::pbh::uncontrollable_modes(a, b, settings.rank_tolerance).map_err(|_| {
            PlaceError::NotConverged {
                what: "PBH controllability test",
            }
        })?;
    if !modes.is_empty() {
        return Err(match role {
            Role::Feedback => PlaceError::Uncontrollable { modes },
            Role::Observer => PlaceError::Unobservable { modes },
        });
    }

    // B = U_r S_r V_r'; U_1 spans the complement of range(B).
    let (u, sv) = full_left_svd(b)?;
    let smax = sv.first().cloned().unwrap_or(0.0);
    // Entries near f64::MAX overflow the singular values: the rank below would count 0 and the
    // eigenvector spaces would be empty (fuzz regression `place_singular_values_overflow`).
    if !smax.is_finite() {
        return Err(crate::linalg::LinalgError::NonFinite {
            what: "the singular values of the input matrix (entries too large for double precision)",
        }
        .into());
    }
    let r = sv
        .iter()
        .filter(|&&s| s > settings.rank_tolerance * smax)
        .count();
    for g in &groups {
        if g.multiplicity > r && r >= 2 {
            return Err(PlaceError::MultiplicityExceedsRank {
                re: g.re,
                im: g.im,
                multiplicity: g.multiplicity,
                rank: r,
                matrix: role.input(),
            });
        }
    }
    if r == 0 {
        // B = 0 to working precision (the PBH test above normally reports it first).
        return Err(PlaceError::SingularEigenvectors);
    }
    let u_r = u.columns(0, r).into_owned();
    let u_1 = u.columns(r, n - r).into_owned();
    let u1t_a = u_1.transpose() * a;

    // Initial eigenvectors, pole matrix and the updatable blocks.
    let mut x = Mat::zeros(n, n);
    let mut lam = Mat::zeros(n, n);
    let mut blocks = Vec::new();
    let mut col = 0;
    for g in &groups {
        if g.im == 0.0 {
            let nmat = &u1t_a - u_1.transpose() * g.re;
            let solver = NullSolver::<f64>::new(nmat, n)?;
            let chain = g.multiplicity > r;
            for i in 0..g.multiplicity {
                lam[(col, col)] = g.re;
                if chain && i > 0 {
                    // (A - l I) y - x_prev in range(B): U_1'(A - l I) y = U_1' x_prev.
                    let prev = x.column(col - 1).into_owned();
                    let y = solver.solve(&(u_1.transpose() * prev));
                    let ny = y.norm();
                    if ny == 0.0 || !ny.is_finite() {
                        return Err(PlaceError::SingularEigenvectors);
                    }
                    x.set_column(col, &(y / ny));
                    lam[(col - 1, col)] = 1.0 / ny;
                } else {
                    x.set_column(col, &solver.basis.column(i));
                    if !chain && r >= 2 {
                        blocks.push(Block::Real {
                            col,
                            basis: solver.basis.clone(),
                        });
                    }
                }
                col += 1;
            }
        } else {
            let lc = C64::new(g.re, g.im);
            let nmat = u1t_a.map(C64::from) - u_1.transpose().map(C64::from) * lc;
            let solver = NullSolver::<C64>::new(nmat, n)?;
            let chain = g.multiplicity > r;
            let u1t_c = u_1.transpose().map(C64::from);
            for i in 0..g.multiplicity {
                let block = Mat::from_row_slice(2, 2, &[g.re, g.im, -g.im, g.re]);
                lam.view_mut((col, col), (2, 2)).copy_from(&block);
                let v: DVector<C64> = if chain && i > 0 {
                    let prev =
                        DVector::from_fn(n, |k, _| C64::new(x[(k, col - 2)], x[(k, col - 1)]));
                    let y = solver.solve(&(&u1t_c * prev));
                    let ny = y.norm();
                    if ny == 0.0 || !ny.is_finite() {
                        return Err(PlaceError::SingularEigenvectors);
                    }
                    lam[(col - 2, col)] = 1.0 / ny;
                    lam[(col - 1, col + 1)] = 1.0 / ny;
                    y.unscale(ny)
                } else {
                    if !chain && r >= 2 {
                        blocks.push(Block::Pair {
                            col,
                            basis: solver.basis.clone(),
                        });
                    }
                    solver.basis.column(i).into_owned()
                };
                for k in 0..n {
                    x[(k, col)] = v[k].re;
                    x[(k, col + 1)] = v[k].im;
                }
                col += 2;
            }
        }
    }

    // Robust eigenvector sweeps (KNV method 0, Tits-Yang for pairs).
    let mut iterations = 0;
    if !blocks.is_empty() {
        let mut best = x.clone();
        let mut best_det = unit_det(&x);
        let mut last = best_det;
        while iterations < settings.max_iterations {
            iterations += 1;
            for blk in &blocks {
                update_block(&mut x, blk);
            }
            let d = unit_det(&x);
            if d > best_det {
                best_det = d;
                best = x.clone();
            }
            if d > 0.0 && (d - last).abs() <= settings.rtol * d {
                break;
            }
            last = d;
        }
        x = best;
    }

    // M = X L X^-1 and F = B^+ (A - M), B^+ = B' U_r S_r^-2 U_r'.
    let xt_lu = x.transpose().lu();
    let xl = &x * &lam;
    let mt = xt_lu
        .solve(&xl.transpose())
        .ok_or(PlaceError::SingularEigenvectors)?;
    if !mt.iter().all(|v| v.is_finite()) {
        return Err(PlaceError::SingularEigenvectors);
    }
    let mcl = mt.transpose();
    let s_inv2 = Mat::from_diagonal(&DVector::from_fn(r, |i, _| 1.0 / (sv[i] * sv[i])));
    let gain = b.transpose() * &u_r * s_inv2 * u_r.transpose() * (a - &mcl);

    let closed = a - b * &gain;
    let achieved_poles = closed_loop_eigenvalues(&closed).ok_or(PlaceError::NotConverged {
        what: "eigenvalues of the closed loop",
    })?;
    let requested: Vec<(f64, f64)> = poles.to_vec();
    let max_pole_error = match_poles(&requested, &achieved_poles);
    Ok(Placement {
        gain,
        achieved_poles,
        max_pole_error,
        iterations,
        eigenvector_condition: unit_condition(&x),
    })
}

/// `X` with unit-norm columns.
fn unit_columns(x: &Mat) -> Mat {
    let mut y = x.clone();
    for mut c in y.column_iter_mut() {
        let nc = c.norm();
        if nc > 0.0 {
            c /= nc;
        }
    }
    y
}

/// `|det X|` with unit columns (1 for orthogonal columns, 0 for dependent ones).
fn unit_det(x: &Mat) -> f64 {
    let d = unit_columns(x).lu().determinant().abs();
    if d.is_finite() { d } else { 0.0 }
}

fn unit_condition(x: &Mat) -> f64 {
    let Some(sv) = singular_values(&unit_columns(x)) else {
        return f64::INFINITY;
    };
    let smax = sv.iter().cloned().fold(0.0, f64::max);
    let smin = sv.iter().cloned().fold(f64::INFINITY, f64::min);
    if smin > 0.0 {
        smax / smin
    } else {
        f64::INFINITY
    }
}

/// Orthonormal basis (n x k) of the orthogonal complement of the columns of `x` other than
/// `skip..skip + k`.
fn complement(x: &Mat, skip: usize, k: usize) -> Mat {
    let n = x.nrows();
    let others: Vec<usize> = (0..n).filter(|j| *j < skip || *j >= skip + k).collect();
    let q0 = if others.is_empty() {
        Mat::zeros(n, 0)
    } else {
        x.select_columns(others.iter()).qr().q()
    };
    let mut basis = q0;
    let mut out = Mat::zeros(n, k);
    for i in 0..k {
        // The coordinate vector with the largest component outside span(basis).
        let proj = Mat::identity(n, n) - &basis * basis.transpose();
        let j = (0..n)
            .max_by(|&p, &q| proj.column(p).norm().total_cmp(&proj.column(q).norm()))
            .unwrap_or(0);
        let mut v = proj.column(j).into_owned();
        v -= &basis * (basis.transpose() * &v); // re-orthogonalise
        let nv = v.norm();
        if nv > 0.0 {
            v /= nv;
        }
        out.set_column(i, &v);
        let last = basis.ncols();
        basis = basis.insert_column(last, 0.0);
        basis.set_column(last, &v);
    }
    out
}

fn update_block(x: &mut Mat, blk: &Block) {
    match blk {
        Block::Real { col, basis } => {
            // KNV method 0: project the direction orthogonal to the other columns onto S_j.
            let q = complement(x, *col, 1);
            let y = basis * (basis.transpose() * q.column(0));
            let ny = y.norm();
            if ny > 1e-10 {
                x.set_column(*col, &(y / ny));
            }
        }
        Block::Pair { col, basis } => {
            // Tits-Yang 6.2: with u = q1 + i q2 spanning the complement of the other columns,
            // maximise |u^H x|^2 - |u^T x|^2 over unit x in S (x aligned with u, away from
            // conj(u), so that x and conj(x) are both orthogonal to the other columns).
            let q = complement(x, *col, 2);
            let n = x.nrows();
            let uvec = DVector::from_fn(n, |k, _| C64::new(q[(k, 0)], q[(k, 1)]));
            let av = basis.adjoint() * &uvec;
            let bv = basis.adjoint() * uvec.map(|z| z.conj());
            let h = &av * av.adjoint() - &bv * bv.adjoint();
            let Some(eig) = h.try_symmetric_eigen(f64::EPSILON, MAX_SWEEPS) else {
                return;
            };
            let (idx, val) = eig
                .eigenvalues
                .iter()
                .enumerate()
                .max_by(|p, q| p.1.abs().total_cmp(&q.1.abs()))
                .map(|(i, v)| (i, *v))
                .unwrap_or((0, 0.0));
            if val.abs() > 1e-10 {
                let c = eig.eigenvectors.column(idx).into_owned();
                let v = basis * c;
                let nv = v.norm();
                if nv > 0.0 {
                    for k in 0..n {
                        x[(k, *col)] = v[k].re / nv;
                        x[(k, *col + 1)] = v[k].im / nv;
                    }
                }
            }
        }
    }
}
