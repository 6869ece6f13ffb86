//! The [`Model`] (variables, constraints, objective), its compilation to Clarabel's conic form
//! `min 1/2 x'Px + q'x  s.t.  A x + s = b, s in K`, and the [`Solution`] read-back.
//!
//! Cone rows: an equality `e == 0` is a zero-cone row `s = e`; an inequality `e >= 0` a
//! nonnegative row; `E ⪰ 0` (E `n x n`) a `PSDTriangleConeT(n)` block of `n(n+1)/2` rows holding
//! the upper triangle of `E` column by column with off-diagonal entries scaled by `sqrt(2)`
//! (Clarabel's `svec`, see its `mat_to_svec`). In every case the row is `s = e(x)`, i.e.
//! `A = -(coefficients)`, `b = constant`.

use super::expr::{Affine, MatExpr, MatrixVar, Scalar, SymVar};
use super::{SdpError, SdpSettings, SdpStatus};
use crate::Mat;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSolver, IPSolver, SupportedConeT};
use std::time::Instant;

/// Relative asymmetry below which a square matrix equality is imposed on its upper triangle only
/// (its lower triangle repeats the same equations; repeated rows hurt the KKT system).
const SYM_EQUALITY_TOL: f64 = 1e-12;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cone {
    Zero,
    NonNeg,
    Psd(usize),
}

/// How the rows of a constraint map back to a dual matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layout {
    /// One row per entry, column-major (`rows x cols`).
    Full(usize, usize),
    /// Upper triangle of an `n x n` symmetric expression, column by column (equalities).
    Upper(usize),
    /// Clarabel's scaled upper triangle of an `n x n` PSD cone.
    Svec(usize),
}

#[derive(Debug, Clone)]
struct Constraint {
    cone: Cone,
    layout: Layout,
    rows: Vec<Affine>,
}

/// Identifies a constraint of a [`Model`] (for reading its dual from a [`Solution`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConstraintId(usize);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sense {
    Minimise,
    Maximise,
}

/// An SDP under construction: variables, constraints and an objective.
#[derive(Debug, Clone)]
pub struct Model {
    count: usize,
    constraints: Vec<Constraint>,
    sense: Sense,
    linear: Affine,
    squares: Vec<(f64, Affine)>,
    symmetry_tolerance: f64,
}

impl Default for Model {
    fn default() -> Self {
        Self::new()
    }
}

impl Model {
    /// An empty model (feasibility problem until an objective is set).
    pub fn new() -> Self {
        Self {
            count: 0,
            constraints: Vec::new(),
            sense: Sense::Minimise,
            linear: Affine::zero(),
            squares: Vec::new(),
            symmetry_tolerance: 1e-9,
        }
    }

    /// Set the relative tolerance of the symmetry check of [`Model::psd`] (default `1e-9`).
    pub fn set_symmetry_tolerance(&mut self, tol: f64) -> Result<(), SdpError> {
        if !(tol.is_finite() && tol >= 0.0) {
            return Err(SdpError::InvalidSettings(format!(
                "symmetry tolerance must be finite and >= 0, got {tol}"
            )));
        }
        self.symmetry_tolerance = tol;
        Ok(())
    }

    /// Number of scalar unknowns so far.
    pub fn num_unknowns(&self) -> usize {
        self.count
    }

    /// Number of cone rows so far (the row count of Clarabel's `A`).
    pub fn num_rows(&self) -> usize {
        self.constraints.iter().map(|c| c.rows.len()).sum()
    }

    /// A new scalar variable.
    pub fn scalar_var(&mut self) -> Scalar {
        let index = self.count;
        self.count += 1;
        Scalar { index }
    }

    /// A new symmetric `n x n` matrix variable (`n(n+1)/2` unknowns).
    pub fn sym_var(&mut self, n: usize) -> SymVar {
        let offset = self.count;
        self.count += n * (n + 1) / 2;
        SymVar { offset, n }
    }

    /// A new full `rows x cols` matrix variable.
    pub fn mat_var(&mut self, rows: usize, cols: usize) -> super::MatVar {
        let offset = self.count;
        self.count += rows * cols;
        super::MatVar { offset, rows, cols }
    }

    fn validate(&self, e: &Affine, what: &dyn Fn() -> String) -> Result<(), SdpError> {
        e.check()?;
        if let Some(&(index, _)) = e.terms.last()
            && index >= self.count
        {
            return Err(SdpError::UnknownVariable {
                index,
                count: self.count,
            });
        }
        if !e.is_finite() {
            return Err(SdpError::NonFinite { what: what() });
        }
        Ok(())
    }

    fn push(
        &mut self,
        cone: Cone,
        layout: Layout,
        rows: Vec<Affine>,
    ) -> Result<ConstraintId, SdpError> {
        let id = self.constraints.len();
        let kind = match cone {
            Cone::Zero => "equality",
            Cone::NonNeg => "inequality",
            Cone::Psd(_) => "LMI",
        };
        for r in &rows {
            self.validate(r, &|| format!("constraint #{id} ({kind})"))?;
        }
        self.constraints.push(Constraint { cone, layout, rows });
        Ok(ConstraintId(id))
    }

    /// Scalar equality `lhs == rhs`.
    pub fn equal(
        &mut self,
        lhs: impl Into<Affine>,
        rhs: impl Into<Affine>,
    ) -> Result<ConstraintId, SdpError> {
        let e = lhs.into() - rhs.into();
        self.push(Cone::Zero, Layout::Full(1, 1), vec![e])
    }

    /// Scalar inequality `lhs <= rhs`.
    pub fn less_eq(
        &mut self,
        lhs: impl Into<Affine>,
        rhs: impl Into<Affine>,
    ) -> Result<ConstraintId, SdpError> {
        let e = rhs.into() - lhs.into();
        self.push(Cone::NonNeg, Layout::Full(1, 1), vec![e])
    }

    /// Scalar inequality `lhs >= rhs`.
    pub fn greater_eq(
        &mut self,
        lhs: impl Into<Affine>,
        rhs: impl Into<Affine>,
    ) -> Result<ConstraintId, SdpError> {
        self.less_eq(rhs, lhs)
    }

    /// Matrix equality `e == 0`, entrywise. When `e` is square and symmetric in its coefficients
    /// (e.g. the Lyapunov expression `A S + S A' + V`), only the upper triangle is imposed.
    pub fn mat_eq_zero(&mut self, e: &MatExpr) -> Result<ConstraintId, SdpError> {
        e.check()?;
        let (r, c) = e.shape();
        if r == c && r > 1 && e.asymmetry() <= SYM_EQUALITY_TOL {
            let mut rows = Vec::with_capacity(r * (r + 1) / 2);
            for j in 0..c {
                for i in 0..=j {
                    rows.push(if i == j {
                        e.at(i, i).clone()
                    } else {
                        e.at(i, j).add_scaled(e.at(j, i), 1.0).scaled(0.5)
                    });
                }
            }
            self.push(Cone::Zero, Layout::Upper(r), rows)
        } else {
            self.push(Cone::Zero, Layout::Full(r, c), e.entries.clone())
        }
    }

    /// Matrix equality `lhs == rhs`.
    pub fn mat_eq(&mut self, lhs: &MatExpr, rhs: &MatExpr) -> Result<ConstraintId, SdpError> {
        self.mat_eq_zero(&(lhs - rhs))
    }

    /// LMI `e ⪰ 0`. `e` must be square and symmetric in its coefficients up to the model's
    /// symmetry tolerance (relative); otherwise [`SdpError::NotSymmetric`].
    pub fn psd(&mut self, e: &MatExpr) -> Result<ConstraintId, SdpError> {
        e.check()?;
        let (r, c) = e.shape();
        if r != c {
            return Err(SdpError::Dimension {
                op: "psd",
                detail: format!("LMI expression is {r}x{c}, not square"),
            });
        }
        let asym = e.asymmetry();
        if asym > self.symmetry_tolerance {
            return Err(SdpError::NotSymmetric {
                asymmetry: asym,
                tolerance: self.symmetry_tolerance,
            });
        }
        self.psd_symmetrised(e)
    }

    /// LMI `(e + e')/2 ⪰ 0` for any square `e` (no symmetry check).
    pub fn psd_symmetrised(&mut self, e: &MatExpr) -> Result<ConstraintId, SdpError> {
        e.check()?;
        let (n, c) = e.shape();
        if n != c {
            return Err(SdpError::Dimension {
                op: "psd",
                detail: format!("LMI expression is {n}x{c}, not square"),
            });
        }
        let f = std::f64::consts::FRAC_1_SQRT_2;
        let mut rows = Vec::with_capacity(n * (n + 1) / 2);
        for j in 0..n {
            for i in 0..=j {
                rows.push(if i == j {
                    e.at(i, i).clone()
                } else {
                    // sqrt(2) * (E_ij + E_ji) / 2
                    e.at(i, j).add_scaled(e.at(j, i), 1.0).scaled(f)
                });
            }
        }
        self.push(Cone::Psd(n), Layout::Svec(n), rows)
    }

    /// LMI `e ⪯ 0` (checked symmetric, as [`Model::psd`]).
    pub fn nsd(&mut self, e: &MatExpr) -> Result<ConstraintId, SdpError> {
        self.psd(&-e)
    }

    /// LMI `(e + e')/2 ⪯ 0` (no symmetry check).
    pub fn nsd_symmetrised(&mut self, e: &MatExpr) -> Result<ConstraintId, SdpError> {
        self.psd_symmetrised(&-e)
    }

    fn set_objective(&mut self, e: Affine, sense: Sense) -> Result<(), SdpError> {
        self.validate(&e, &|| "the objective".to_string())?;
        self.linear = e;
        self.sense = sense;
        Ok(())
    }

    /// Minimise `e` (replaces any previous linear objective).
    pub fn minimise(&mut self, e: impl Into<Affine>) -> Result<(), SdpError> {
        self.set_objective(e.into(), Sense::Minimise)
    }

    /// Maximise `e` (replaces any previous linear objective).
    pub fn maximise(&mut self, e: impl Into<Affine>) -> Result<(), SdpError> {
        self.set_objective(e.into(), Sense::Maximise)
    }

    /// Add the convex penalty `(weight / 2) * e^2` to the objective (subtracted when
    /// maximising), `weight >= 0`. This becomes Clarabel's quadratic term `P`.
    pub fn add_square_penalty(&mut self, e: &Affine, weight: f64) -> Result<(), SdpError> {
        if !(weight.is_finite() && weight >= 0.0) {
            return Err(SdpError::InvalidSettings(format!(
                "penalty weight must be finite and >= 0, got {weight}"
            )));
        }
        self.validate(e, &|| "a penalty term".to_string())?;
        if weight > 0.0 {
            self.squares.push((weight, e.clone()));
        }
        Ok(())
    }

    /// Add `(weight / 2) * ||E||_F^2` to the objective (one square penalty per entry).
    pub fn add_frobenius_penalty(&mut self, e: &MatExpr, weight: f64) -> Result<(), SdpError> {
        e.check()?;
        for a in &e.entries {
            self.add_square_penalty(a, weight)?;
        }
        Ok(())
    }

    /// The user objective at the point `x`.
    fn objective_at(&self, x: &[f64]) -> f64 {
        let pen: f64 = self
            .squares
            .iter()
            .map(|(w, e)| 0.5 * w * e.eval_at(x).powi(2))
            .sum();
        match self.sense {
            Sense::Minimise => self.linear.eval_at(x) + pen,
            Sense::Maximise => self.linear.eval_at(x) - pen,
        }
    }

    /// Clarabel's data `(P, q, A, b, cones)` and the constant objective offset.
    fn compile(&self) -> Compiled {
        let n = self.count;
        // Objective (always minimised by Clarabel).
        let sign = match self.sense {
            Sense::Minimise => 1.0,
            Sense::Maximise => -1.0,
        };
        let mut q = vec![0.0; n];
        for &(k, v) in &self.linear.terms {
            q[k] += sign * v;
        }
        let mut offset = sign * self.linear.constant;
        let mut ptrip: Vec<(usize, usize, f64)> = Vec::new();
        for (w, e) in &self.squares {
            // (w/2)(a'x + c)^2 = 1/2 x'(w a a')x + w c a'x + (w/2) c^2
            for &(k, v) in &e.terms {
                q[k] += w * e.constant * v;
            }
            offset += 0.5 * w * e.constant * e.constant;
            for (ia, &(ka, va)) in e.terms.iter().enumerate() {
                for &(kb, vb) in &e.terms[ia..] {
                    // terms are sorted, so ka <= kb: upper triangle (row ka, column kb)
                    ptrip.push((kb, ka, w * va * vb));
                }
            }
        }
        let p = csc_from_triplets(n, n, ptrip);

        // Constraint rows, cones merged where consecutive.
        let m = self.num_rows();
        let mut b = Vec::with_capacity(m);
        let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
        let mut colcount = vec![0usize; n + 1];
        for c in &self.constraints {
            let len = c.rows.len();
            match (c.cone, cones.last_mut()) {
                (Cone::Zero, Some(SupportedConeT::ZeroConeT(d))) => *d += len,
                (Cone::NonNeg, Some(SupportedConeT::NonnegativeConeT(d))) => *d += len,
                (Cone::Zero, _) => cones.push(SupportedConeT::ZeroConeT(len)),
                (Cone::NonNeg, _) => cones.push(SupportedConeT::NonnegativeConeT(len)),
                (Cone::Psd(k), _) => cones.push(SupportedConeT::PSDTriangleConeT(k)),
            }
            for r in &c.rows {
                b.push(r.constant);
                for &(k, _) in &r.terms {
                    colcount[k + 1] += 1;
                }
            }
        }
        for k in 0..n {
            colcount[k + 1] += colcount[k];
        }
        let colptr = colcount;
        let nnz = colptr[n];
        let mut next = colptr.clone();
        let mut rowval = vec![0usize; nnz];
        let mut nzval = vec![0.0; nnz];
        let mut row = 0;
        for c in &self.constraints {
            for r in &c.rows {
                for &(k, v) in &r.terms {
                    let pos = next[k];
                    rowval[pos] = row;
                    nzval[pos] = -v;
                    next[k] += 1;
                }
                row += 1;
            }
        }
        let a = CscMatrix::new(m, n, colptr, rowval, nzval);
        Compiled {
            p,
            q,
            a,
            b,
            cones,
            offset,
        }
    }

    /// Compile and solve with Clarabel. A non-optimal status is returned in the solution (see
    /// [`Solution::require_optimal`]); errors are reserved for data Clarabel rejects and invalid
    /// settings.
    pub fn solve(&self, settings: &SdpSettings) -> Result<Solution, SdpError> {
        self.solve_cancellable(settings, None)
    }

    /// [`Model::solve`] that stops at the next interior-point iteration once `cancel` is set
    /// (Clarabel's termination callback; the status is then
    /// [`SdpStatus::CallbackTerminated`](super::SdpStatus::CallbackTerminated)).
    pub fn solve_cancellable(
        &self,
        settings: &SdpSettings,
        cancel: Option<&crate::cancel::CancelToken>,
    ) -> Result<Solution, SdpError> {
        let start = Instant::now();
        let cs = settings.to_clarabel()?;
        let Compiled {
            p,
            q,
            a,
            b,
            cones,
            offset,
        } = self.compile();
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, cs)
            .map_err(|e| SdpError::Solver(e.to_string()))?;
        if let Some(token) = cancel {
            let token = token.clone();
            solver.set_termination_callback(move |_| token.is_cancelled());
        }
        solver.solve();
        let s = &solver.solution;
        let status = SdpStatus::from_clarabel(s.status);
        let sign = match self.sense {
            Sense::Minimise => 1.0,
            Sense::Maximise => -1.0,
        };
        let (objective, dual_objective) = if status.is_infeasible() {
            (f64::NAN, f64::NAN)
        } else {
            (self.objective_at(&s.x), sign * (s.obj_val_dual + offset))
        };
        let mut row_starts = Vec::with_capacity(self.constraints.len());
        let mut r = 0;
        for c in &self.constraints {
            row_starts.push((r, c.layout));
            r += c.rows.len();
        }
        Ok(Solution {
            status,
            iterations: s.iterations,
            primal_residual: s.r_prim,
            dual_residual: s.r_dual,
            solve_seconds: s.solve_time,
            total_seconds: start.elapsed().as_secs_f64(),
            objective,
            dual_objective,
            x: s.x.clone(),
            z: s.z.clone(),
            row_starts,
        })
    }
}

/// Clarabel's problem data and the constant term of the (minimised) objective.
struct Compiled {
    p: CscMatrix<f64>,
    q: Vec<f64>,
    a: CscMatrix<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    offset: f64,
}

/// Upper-triangular CSC from `(col, row, value)` triplets, summing duplicates.
fn csc_from_triplets(m: usize, n: usize, mut t: Vec<(usize, usize, f64)>) -> CscMatrix<f64> {
    t.sort_unstable_by_key(|e| (e.0, e.1));
    let mut colptr = vec![0usize; n + 1];
    let mut rowval = Vec::with_capacity(t.len());
    let mut nzval: Vec<f64> = Vec::with_capacity(t.len());
    let mut last: Option<(usize, usize)> = None;
    for (c, r, v) in t {
        if last == Some((c, r)) {
            if let Some(x) = nzval.last_mut() {
                *x += v;
            }
        } else {
            colptr[c + 1] += 1;
            rowval.push(r);
            nzval.push(v);
            last = Some((c, r));
        }
    }
    for k in 0..n {
        colptr[k + 1] += colptr[k];
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

/// The result of [`Model::solve`]: status and evidence, and the primal/dual point.
#[derive(Debug, Clone)]
pub struct Solution {
    /// Solver status.
    pub status: SdpStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Clarabel's final primal residual.
    pub primal_residual: f64,
    /// Clarabel's final dual residual.
    pub dual_residual: f64,
    /// Clarabel's solve time (seconds).
    pub solve_seconds: f64,
    /// Compilation + setup + solve (seconds).
    pub total_seconds: f64,
    /// The objective (in the user's sense, with constants) at the returned point; NaN when
    /// infeasible; 0 for a feasibility problem.
    pub objective: f64,
    /// Clarabel's dual objective, in the user's sense with constants (NaN when infeasible).
    pub dual_objective: f64,
    x: Vec<f64>,
    z: Vec<f64>,
    row_starts: Vec<(usize, Layout)>,
}

impl Solution {
    /// `Ok(self)` if the status is [`SdpStatus::Solved`], else [`SdpError::NotOptimal`].
    pub fn require_optimal(self) -> Result<Self, SdpError> {
        if self.status == SdpStatus::Solved {
            Ok(self)
        } else {
            Err(self.not_optimal())
        }
    }

    /// `Ok(self)` if the status is `Solved` or `AlmostSolved`, else [`SdpError::NotOptimal`].
    pub fn require_solved(self) -> Result<Self, SdpError> {
        if self.status.is_solved() {
            Ok(self)
        } else {
            Err(self.not_optimal())
        }
    }

    fn not_optimal(&self) -> SdpError {
        SdpError::NotOptimal {
            status: self.status,
            iterations: self.iterations,
            primal_residual: self.primal_residual,
            dual_residual: self.dual_residual,
        }
    }

    /// Relative duality gap `|primal - dual| / max(1, |primal|)` (NaN when infeasible).
    pub fn relative_gap(&self) -> f64 {
        (self.objective - self.dual_objective).abs() / self.objective.abs().max(1.0)
    }

    /// Value of a scalar variable (NaN for a handle of another, larger model).
    pub fn value(&self, v: &Scalar) -> f64 {
        self.x.get(v.index).copied().unwrap_or(f64::NAN)
    }

    /// Value of a matrix variable; a [`SymVar`] reads back as the full symmetric matrix.
    pub fn matrix(&self, v: &impl MatrixVar) -> Mat {
        let (rows, cols) = v.dims();
        Mat::from_fn(rows, cols, |i, j| {
            self.x.get(v.unknown(i, j)).copied().unwrap_or(f64::NAN)
        })
    }

    /// Value of a scalar expression.
    pub fn eval_affine(&self, e: &Affine) -> Result<f64, SdpError> {
        e.check()?;
        self.check_range(e)?;
        Ok(e.eval_at(&self.x))
    }

    /// Value of a matrix expression.
    pub fn eval(&self, e: &MatExpr) -> Result<Mat, SdpError> {
        e.check()?;
        for a in &e.entries {
            self.check_range(a)?;
        }
        Ok(Mat::from_fn(e.rows, e.cols, |i, j| {
            e.at(i, j).eval_at(&self.x)
        }))
    }

    fn check_range(&self, e: &Affine) -> Result<(), SdpError> {
        match e.terms.last() {
            Some(&(index, _)) if index >= self.x.len() => Err(SdpError::UnknownVariable {
                index,
                count: self.x.len(),
            }),
            _ => Ok(()),
        }
    }

    /// The raw primal vector (all unknowns, in creation order).
    pub fn unknowns(&self) -> &[f64] {
        &self.x
    }

    /// Clarabel's dual variable of a constraint as a matrix (`None` for an unknown id).
    ///
    /// An LMI `E ⪰ 0` gives the symmetric multiplier `Y ⪰ 0` with `<Y, E(x)>` its contribution
    /// to the Lagrangian (Clarabel's `svec` unscaled); a scalar constraint a `1 x 1` matrix; a
    /// matrix equality the multiplier of each entry (for a symmetric equality imposed on the
    /// upper triangle, `Y` is symmetric with `<Y, E> = sum_{i<=j} y_ij E_ij`).
    pub fn dual(&self, c: &ConstraintId) -> Option<Mat> {
        let &(start, layout) = self.row_starts.get(c.0)?;
        let z = &self.z;
        let get = |k: usize| z.get(start + k).copied().unwrap_or(f64::NAN);
        Some(match layout {
            Layout::Full(r, cc) => Mat::from_fn(r, cc, |i, j| get(j * r + i)),
            Layout::Upper(n) | Layout::Svec(n) => {
                let off = if matches!(layout, Layout::Svec(_)) {
                    std::f64::consts::FRAC_1_SQRT_2
                } else {
                    0.5
                };
                Mat::from_fn(n, n, |i, j| {
                    let (r, cc) = if i <= j { (i, j) } else { (j, i) };
                    let v = get(cc * (cc + 1) / 2 + r);
                    if r == cc { v } else { off * v }
                })
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compile_builds_expected_rows() {
        // x >= 1, S = [[s0, s1], [s1, s2]] ⪰ 0, s0 + s2 == x; min x.
        let mut m = Model::new();
        let x = m.scalar_var();
        let s = m.sym_var(2);
        m.greater_eq(x, 1.0).unwrap();
        let se = s.expr();
        m.psd(&se).unwrap();
        m.equal(se.trace(), x).unwrap();
        m.minimise(x).unwrap();
        let Compiled {
            p,
            q,
            a,
            b,
            cones,
            offset: off,
        } = m.compile();
        assert_eq!(p.nnz(), 0);
        assert_eq!(q, vec![1.0, 0.0, 0.0, 0.0]);
        assert_eq!(off, 0.0);
        assert_eq!(a.m, 5);
        assert_eq!(b, vec![-1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(cones.len(), 3);
        // Column of s1 (unknown 2): row 2 (svec off-diagonal, -sqrt 2).
        let col = a.colptr[2]..a.colptr[3];
        assert_eq!(&a.rowval[col.clone()], &[2]);
        assert!((a.nzval[col.start] + std::f64::consts::SQRT_2).abs() < 1e-15);
        // Column of x: rows 0 (x - 1 >= 0 → A = -1) and 4 (s0 + s2 - x == 0 → A = +1).
        let col = a.colptr[0]..a.colptr[1];
        assert_eq!(&a.rowval[col.clone()], &[0, 4]);
        assert_eq!(&a.nzval[col], &[-1.0, 1.0]);
    }

    #[test]
    fn square_penalty_gives_upper_triangular_p() {
        let mut m = Model::new();
        let x = m.scalar_var();
        let y = m.scalar_var();
        m.add_square_penalty(&(x + y + 1.0), 2.0).unwrap();
        let Compiled { p, q, .. } = m.compile();
        // P = 2 [1 1; 1 1] upper: (0,0)=2, (0,1)=2, (1,1)=2; q = 2 * 1 * [1, 1].
        assert_eq!(p.colptr, vec![0, 1, 3]);
        assert_eq!(p.rowval, vec![0, 0, 1]);
        assert_eq!(p.nzval, vec![2.0, 2.0, 2.0]);
        assert_eq!(q, vec![2.0, 2.0]);
    }

    #[test]
    fn symmetric_equalities_use_the_upper_triangle() {
        let mut m = Model::new();
        let s = m.sym_var(3);
        let a = Mat::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -1.0, -2.0, -3.0]);
        let e = &a * &s.expr() + &s.expr() * &a.transpose() + &Mat::identity(3, 3);
        m.mat_eq_zero(&e).unwrap();
        assert_eq!(m.num_rows(), 6);
        let x = m.mat_var(2, 3);
        m.mat_eq_zero(&x.expr()).unwrap();
        assert_eq!(m.num_rows(), 12);
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let mut m = Model::new();
        let x = m.mat_var(2, 2);
        assert!(matches!(
            m.psd(&x.expr()),
            Err(SdpError::NotSymmetric { .. })
        ));
        assert!(m.psd_symmetrised(&x.expr()).is_ok());
        let y = m.mat_var(2, 3);
        assert!(matches!(m.psd(&y.expr()), Err(SdpError::Dimension { .. })));
        let bad = &x.expr() + &MatExpr::zeros(3, 3);
        assert!(matches!(
            m.mat_eq_zero(&bad),
            Err(SdpError::Dimension { .. })
        ));
        assert!(matches!(
            m.equal(x.expr().entry(0, 0) * f64::NAN, 0.0),
            Err(SdpError::NonFinite { .. })
        ));
        let mut other = Model::new();
        let far = other.sym_var(10);
        assert!(matches!(
            m.psd(&far.expr()),
            Err(SdpError::UnknownVariable { .. })
        ));
        assert!(m.add_square_penalty(&Affine::zero(), -1.0).is_err());
        let s = SdpSettings {
            eps_abs: 0.0,
            ..SdpSettings::default()
        };
        assert!(matches!(m.solve(&s), Err(SdpError::InvalidSettings(_))));
    }
}
