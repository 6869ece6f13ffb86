//! Pole placement for state feedback and for the adversary's Luenberger observer (Section V-B).
//!
//! **Sign convention.** [`place`] returns `F` such that the eigenvalues of `A - B F` are the
//! requested poles, i.e. the feedback is `u = -F x` (MATLAB's and SciPy's convention). This is
//! the opposite of the paper's `u = K x`: the paper's gain is `K = -F`. [`place_observer`]
//! returns `L` such that the eigenvalues of `A - L C` are the requested poles.
//!
//! **Method.** The robust eigenvector method of Kautsky, Nichols & Van Dooren (1985, "method
//! 0") for real poles, with the Tits–Yang (1996, Section 6.2) update for complex-conjugate pairs,
//! the same combination SciPy's `place_poles` uses:
//! 1. `B = U_r S_r V_r'` (SVD; `r = rank B`), `U_1` the orthogonal complement of `U_r`;
//! 2. for each pole `l`, the admissible closed-loop eigenvectors are
//!    `S_l = null(U_1' (A - l I))` (dimension `r` when `(A, B)` is controllable);
//! 3. one eigenvector `x_j` is chosen in each `S_l` so that `X = [x_1 .. x_n]` is as well
//!    conditioned as possible: sweeps replace `x_j` by the projection onto `S_j` of the
//!    direction orthogonal to all other columns (for a pair `x, conj(x)`: the vector of `S_l`
//!    that best aligns with the 2-dimensional orthogonal complement while staying away from its
//!    own conjugate), until `|det X|` (unit columns) stops growing;
//! 4. `M = X L X^-1` (`L` the real block-diagonal pole matrix) and `F = B^+ (A - M)`.
//!
//! A real pole may be repeated up to `rank B` times (for observers: `rank C`); the closed loop
//! is then diagonalisable. Beyond `rank B` the closed loop must have a Jordan block; this is
//! refused for `rank B >= 2` (the gain is not unique and no choice is robust), but accepted for
//! `rank B = 1`, where the gain is unique anyway: the eigenvector of a pole of multiplicity `k`
//! is extended by a Jordan chain `(A - B F - l I) x_{i+1} = e_i x_i`, each link the minimum-norm
//! solution scaled to unit length. Poles are grouped as equal when they agree to a relative
//! `1e-10` ([`PlaceSettings::group_tolerance`]).
//!
//! The achieved poles are recomputed from `eig(A - B F)` and matched to the requested ones; the
//! largest relative mismatch is returned as evidence ([`Placement::max_pole_error`]).
//!
//! [`ackermann`] is the closed-form single-input formula, kept as an independent cross-check.

use crate::Mat;
use crate::linalg::closed_loop_eigenvalues;
use nalgebra::{Complex, ComplexField, DMatrix, DVector};

type C64 = Complex<f64>;
type CMat = DMatrix<C64>;

/// Errors of pole placement.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlaceError {
    /// Matrix dimensions do not fit together.
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    Dimension {
        /// Which operand.
        what: &'static str,
        /// Expected shape.
        expected: String,
        /// Actual shape.
        got: String,
    },
    /// An input holds NaN or infinity.
    #[error("{what} contains NaN or infinite entries")]
    NonFinite {
        /// Which operand.
        what: &'static str,
    },
    /// The number of requested poles differs from the state dimension.
    #[error("wrong number of poles: expected {expected} (the state dimension), got {got}")]
    PoleCount {
        /// The state dimension `n`.
        expected: usize,
        /// Poles given.
        got: usize,
    },
    /// A complex pole without its conjugate.
    #[error("complex pole {re} {im:+}i has no conjugate partner; complex poles must come in pairs")]
    UnpairedComplexPole {
        /// Real part.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
    /// A pole is repeated more often than the rank of `B` (or `C`) allows.
    #[error(
        "pole {re} {im:+}i is repeated {multiplicity} times, more than rank({matrix}) = {rank}"
    )]
    MultiplicityExceedsRank {
        /// Real part.
        re: f64,
        /// Imaginary part.
        im: f64,
        /// Requested multiplicity.
        multiplicity: usize,
        /// `rank B` (or `rank C`).
        rank: usize,
        /// `"B"` or `"C"`.
        matrix: &'static str,
    },
    /// `(A, B)` is not controllable: some modes cannot be moved.
    #[error("(A, B) is not controllable: uncontrollable mode(s) {modes:?}")]
    Uncontrollable {
        /// The uncontrollable eigenvalues `(re, im)` (PBH test), each reported once.
        modes: Vec<(f64, f64)>,
    },
    /// `(A, C)` is not observable: some modes cannot be moved.
    #[error("(A, C) is not observable: unobservable mode(s) {modes:?}")]
    Unobservable {
        /// The unobservable eigenvalues `(re, im)` (dual PBH test), each reported once.
        modes: Vec<(f64, f64)>,
    },
    /// The closed-loop eigenvector matrix is singular to working precision.
    #[error("the closed-loop eigenvector matrix is singular; the poles cannot be placed reliably")]
    SingularEigenvectors,
    /// An eigenvalue or singular-value iteration did not converge.
    #[error("{what} did not converge")]
    NotConverged {
        /// Which computation.
        what: &'static str,
    },
}

/// Settings of [`place_with`] / [`place_observer_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlaceSettings {
    /// Maximum number of eigenvector sweeps.
    pub max_iterations: usize,
    /// Stop when `|det X|` changes by less than this, relatively, over one sweep.
    pub rtol: f64,
    /// Relative tolerance for `rank B` and for the controllability test.
    pub rank_tolerance: f64,
    /// Poles closer than this (relative to `max(1, |pole|)`) are one repeated pole, and a
    /// complex pole and its conjugate must agree to this.
    pub group_tolerance: f64,
}

impl Default for PlaceSettings {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            rtol: 1e-6,
            rank_tolerance: 1e-10,
            group_tolerance: 1e-10,
        }
    }
}

/// A placed gain with its evidence.
#[derive(Debug, Clone)]
pub struct Placement {
    /// `F` (m x n) with `eig(A - B F)` = poles (`u = -F x`), or for observers `L` (n x p) with
    /// `eig(A - L C)` = poles.
    pub gain: Mat,
    /// Eigenvalues of `A - B F` (or `A - L C`), recomputed, sorted by real then imaginary part.
    pub achieved_poles: Vec<(f64, f64)>,
    /// Largest `|requested - achieved| / |requested|` over the best one-to-one matching
    /// (absolute for a requested pole at 0).
    pub max_pole_error: f64,
    /// Eigenvector sweeps performed (0 when there is no freedom, e.g. single input).
    pub iterations: usize,
    /// 2-norm condition number of the eigenvector matrix `X` with unit columns (a measure of
    /// the robustness of the placed closed loop; 1 is ideal).
    pub eigenvector_condition: f64,
}

/// Which pair the placement is for; only changes error messages.
#[derive(Clone, Copy)]
enum Role {
    Feedback,
    Observer,
}

impl Role {
    fn input(self) -> &'static str {
        match self {
            Role::Feedback => "B",
            Role::Observer => "C",
        }
    }
}

/// State-feedback gain `F` with `eig(A - B F)` = `poles` (`u = -F x`; the paper's `K = -F`).
///
/// `poles` are `(re, im)`; complex poles must come in conjugate pairs. See the module docs for
/// the method and the multiplicity rules.
pub fn place(a: &Mat, b: &Mat, poles: &[(f64, f64)]) -> Result<Placement, PlaceError> {
    place_with(a, b, poles, &PlaceSettings::default())
}

/// [`place`] with explicit settings.
pub fn place_with(
    a: &Mat,
    b: &Mat,
    poles: &[(f64, f64)],
    settings: &PlaceSettings,
) -> Result<Placement, PlaceError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(dim("A", format!("{n}x{n}"), a));
    }
    if b.nrows() != n {
        return Err(PlaceError::Dimension {
            what: "B",
            expected: format!("{n} rows"),
            got: format!("{} rows", b.nrows()),
        });
    }
    place_impl(a, b, poles, settings, Role::Feedback)
}

/// Observer gain `L` with `eig(A - L C)` = `poles` (Luenberger observer
/// `dx_hat/dt = A x_hat + L (y - C x_hat)`), by duality: `L = F'` with `F` placed on `(A', C')`.
pub fn place_observer(a: &Mat, c: &Mat, poles: &[(f64, f64)]) -> Result<Placement, PlaceError> {
    place_observer_with(a, c, poles, &PlaceSettings::default())
}

/// [`place_observer`] with explicit settings.
pub fn place_observer_with(
    a: &Mat,
    c: &Mat,
    poles: &[(f64, f64)],
    settings: &PlaceSettings,
) -> Result<Placement, PlaceError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(dim("A", format!("{n}x{n}"), a));
    }
    if c.ncols() != n {
        return Err(PlaceError::Dimension {
            what: "C",
            expected: format!("{n} columns"),
            got: format!("{} columns", c.ncols()),
        });
    }
    let mut p = place_impl(
        &a.transpose(),
        &c.transpose(),
        poles,
        settings,
        Role::Observer,
    )?;
    p.gain = p.gain.transpose();
    Ok(p)
}

fn dim(what: &'static str, expected: String, m: &Mat) -> PlaceError {
    PlaceError::Dimension {
        what,
        expected,
        got: format!("{}x{}", m.nrows(), m.ncols()),
    }
}

/// Ackermann's formula for a single input: `F = e_n' [b, Ab, .., A^{n-1} b]^-1 phi(A)`, with
/// `phi` the monic polynomial whose roots are `poles`; `eig(A - b F)` = poles (`u = -F x`).
///
/// Closed form, exact in exact arithmetic for any pole multiplicities, but numerically
/// unstable for large `n` (it inverts the controllability matrix); use [`place`] in practice.
pub fn ackermann(a: &Mat, b: &Mat, poles: &[(f64, f64)]) -> Result<Mat, PlaceError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(dim("A", format!("{n}x{n}"), a));
    }
    if b.nrows() != n || b.ncols() != 1 {
        return Err(dim("b (Ackermann is single-input)", format!("{n}x1"), b));
    }
    check_inputs(a, b, poles, Role::Feedback)?;
    let settings = PlaceSettings::default();
    let groups = group_poles(poles, settings.group_tolerance)?;
    // Real coefficients of phi, highest degree first: phi(s) = s^n + c_1 s^{n-1} + .. + c_n.
    let mut coeffs = vec![1.0];
    for g in &groups {
        for _ in 0..g.multiplicity {
            let factor: Vec<f64> = if g.im == 0.0 {
                vec![1.0, -g.re]
            } else {
                vec![1.0, -2.0 * g.re, g.re * g.re + g.im * g.im]
            };
            coeffs = poly_mul(&coeffs, &factor);
        }
    }
    // phi(A) by Horner.
    let mut phi = Mat::zeros(n, n);
    for &c in &coeffs {
        phi = &phi * a + Mat::identity(n, n) * c;
    }
    // Controllability matrix and e_n' W^-1 (solve W' z = e_n).
    let mut w = Mat::zeros(n, n);
    let mut col = b.column(0).into_owned();
    for j in 0..n {
        w.set_column(j, &col);
        col = a * col;
    }
    let mut e_n = DVector::zeros(n);
    if n > 0 {
        e_n[n - 1] = 1.0;
    }
    let lu = w.transpose().lu();
    let uncontrollable = || {
        let modes = crate::linalg::pbh::uncontrollable_modes(a, b, settings.rank_tolerance)
            .unwrap_or_default();
        PlaceError::Uncontrollable { modes }
    };
    if controllability_rank(&w, settings.rank_tolerance) < n {
        return Err(uncontrollable());
    }
    let z = lu.solve(&e_n).ok_or_else(uncontrollable)?;
    if !z.iter().all(|v| v.is_finite()) {
        return Err(uncontrollable());
    }
    let f = z.transpose() * phi;
    Ok(Mat::from_row_slice(1, n, f.as_slice()))
}

fn controllability_rank(w: &Mat, tol: f64) -> usize {
    let Some(sv) = singular_values(w) else {
        return 0;
    };
    let smax = sv.iter().cloned().fold(0.0, f64::max);
    sv.iter().filter(|&&s| s > tol * smax).count()
}

fn poly_mul(p: &[f64], q: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; p.len() + q.len() - 1];
    for (i, &pi) in p.iter().enumerate() {
        for (j, &qj) in q.iter().enumerate() {
            out[i + j] += pi * qj;
        }
    }
    out
}

fn check_inputs(a: &Mat, b: &Mat, poles: &[(f64, f64)], role: Role) -> Result<(), PlaceError> {
    let n = a.nrows();
    if !a.iter().all(|v| v.is_finite()) {
        return Err(PlaceError::NonFinite { what: "A" });
    }
    if !b.iter().all(|v| v.is_finite()) {
        return Err(PlaceError::NonFinite { what: role.input() });
    }
    if poles.iter().any(|p| !p.0.is_finite() || !p.1.is_finite()) {
        return Err(PlaceError::NonFinite { what: "poles" });
    }
    if poles.len() != n {
        return Err(PlaceError::PoleCount {
            expected: n,
            got: poles.len(),
        });
    }
    Ok(())
}

/// A distinct requested pole (for a complex pair: the one with `im > 0`) and its multiplicity.
#[derive(Debug, Clone)]
struct Group {
    re: f64,
    im: f64,
    multiplicity: usize,
}

fn close(a: (f64, f64), b: (f64, f64), tol: f64) -> bool {
    let scale = 1f64.max(a.0.hypot(a.1)).max(b.0.hypot(b.1));
    (a.0 - b.0).hypot(a.1 - b.1) <= tol * scale
}

/// Pair complex poles with their conjugates and group repeated poles.
fn group_poles(poles: &[(f64, f64)], tol: f64) -> Result<Vec<Group>, PlaceError> {
    let mut reals = Vec::new();
    let mut upper: Vec<(f64, f64)> = Vec::new();
    let mut lower: Vec<(f64, f64)> = Vec::new();
    for &p in poles {
        if p.1 == 0.0 {
            reals.push(p.0);
        } else if p.1 > 0.0 {
            upper.push(p);
        } else {
            lower.push(p);
        }
    }
    // Pair each upper pole with the closest unused conjugate of a lower one.
    let mut used = vec![false; lower.len()];
    let mut pairs = Vec::new();
    for &u in &upper {
        let best = lower
            .iter()
            .enumerate()
            .filter(|(j, _)| !used[*j])
            .map(|(j, l)| (j, (u.0 - l.0).hypot(u.1 + l.1)))
            .min_by(|x, y| x.1.total_cmp(&y.1));
        match best {
            Some((j, _)) if close(u, (lower[j].0, -lower[j].1), tol) => {
                used[j] = true;
                pairs.push((0.5 * (u.0 + lower[j].0), 0.5 * (u.1 - lower[j].1)));
            }
            _ => {
                return Err(PlaceError::UnpairedComplexPole { re: u.0, im: u.1 });
            }
        }
    }
    if let Some(j) = used.iter().position(|&x| !x) {
        return Err(PlaceError::UnpairedComplexPole {
            re: lower[j].0,
            im: lower[j].1,
        });
    }
    let mut groups = Vec::new();
    reals.sort_by(f64::total_cmp);
    cluster(reals.iter().map(|&r| (r, 0.0)).collect(), tol, &mut groups);
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
    cluster(pairs, tol, &mut groups);
    Ok(groups)
}

/// Greedy clustering of (sorted) values that lie within `tol` of the cluster's first member.
fn cluster(values: Vec<(f64, f64)>, tol: f64, out: &mut Vec<Group>) {
    let mut taken = vec![false; values.len()];
    for i in 0..values.len() {
        if taken[i] {
            continue;
        }
        let mut members = vec![values[i]];
        taken[i] = true;
        for j in i + 1..values.len() {
            if !taken[j] && close(values[i], values[j], tol) {
                taken[j] = true;
                members.push(values[j]);
            }
        }
        let k = members.len() as f64;
        let re = members.iter().map(|m| m.0).sum::<f64>() / k;
        let im = members.iter().map(|m| m.1).sum::<f64>() / k;
        out.push(Group {
            re,
            im,
            multiplicity: members.len(),
        });
    }
}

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

fn singular_values(m: &Mat) -> Option<DVector<f64>> {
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
            return Err(PlaceError::NonFinite {
                what: "U_1'(A - pole I) (a pole too large for double precision)",
            });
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

fn place_impl(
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

/// Relative distance used to match poles: `|p - q| / |p|`, absolute when `p = 0`.
fn rel_dist(p: (f64, f64), q: (f64, f64)) -> f64 {
    let d = (p.0 - q.0).hypot(p.1 - q.1);
    let s = p.0.hypot(p.1);
    if s > 0.0 { d / s } else { d }
}

/// Smallest achievable largest relative error over one-to-one matchings of `requested` to
/// `achieved` (bottleneck assignment: binary search on the threshold + bipartite matching).
pub(crate) fn match_poles(requested: &[(f64, f64)], achieved: &[(f64, f64)]) -> f64 {
    let n = requested.len();
    if n == 0 || achieved.len() != n {
        return if n == achieved.len() {
            0.0
        } else {
            f64::INFINITY
        };
    }
    let d: Vec<Vec<f64>> = requested
        .iter()
        .map(|&p| achieved.iter().map(|&q| rel_dist(p, q)).collect())
        .collect();
    let mut values: Vec<f64> = d.iter().flatten().cloned().collect();
    values.sort_by(f64::total_cmp);
    values.dedup();
    let (mut lo, mut hi) = (0usize, values.len() - 1);
    while lo < hi {
        let mid = (lo + hi) / 2;
        if perfect_matching(&d, values[mid]) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    values[lo]
}

/// Kuhn's augmenting-path test for a perfect matching using edges with `d <= thr`.
fn perfect_matching(d: &[Vec<f64>], thr: f64) -> bool {
    let n = d.len();
    let mut owner: Vec<Option<usize>> = vec![None; n];
    fn augment(
        i: usize,
        d: &[Vec<f64>],
        thr: f64,
        seen: &mut [bool],
        owner: &mut [Option<usize>],
    ) -> bool {
        for j in 0..d.len() {
            if d[i][j] <= thr && !seen[j] {
                seen[j] = true;
                if owner[j].is_none_or(|o| augment(o, d, thr, seen, owner)) {
                    owner[j] = Some(i);
                    return true;
                }
            }
        }
        false
    }
    (0..n).all(|i| {
        let mut seen = vec![false; n];
        augment(i, d, thr, &mut seen, &mut owner)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matching_handles_permutations() {
        let req = [(-1.0, 0.0), (-2.0, 1.0), (-2.0, -1.0)];
        let ach = [(-2.0, -1.0), (-1.0, 1e-9), (-2.0, 1.0)];
        assert!(match_poles(&req, &ach) < 2e-9);
    }

    #[test]
    fn grouping_pairs_and_repeats() {
        let g = group_poles(
            &[(-1.0, 0.0), (-2.0, 1.0), (-1.0, 0.0), (-2.0, -1.0)],
            1e-10,
        )
        .expect("valid poles");
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].multiplicity, 2);
        assert_eq!((g[1].re, g[1].im, g[1].multiplicity), (-2.0, 1.0, 1));
        assert!(matches!(
            group_poles(&[(-1.0, 1.0), (-1.0, 0.0)], 1e-10),
            Err(PlaceError::UnpairedComplexPole { .. })
        ));
    }
}
