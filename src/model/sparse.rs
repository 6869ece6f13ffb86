//! Sparse problem files (issue #18): a problem whose `A` is a coordinate-format Matrix Market
//! file is kept sparse and solved in low-rank form ([`crate::lowrank`]).
//!
//! ```toml
//! [plant]
//! A = { file = "A.mtx" }          # coordinate format: the problem is sparse
//! B = { file = "B.mtx" }          # n x m (array or coordinate format), or inline
//! [adversary]
//! C = { file = "C.mtx" }          # p x n, or `states = [...]`
//! [weights]
//! Q_factor = { file = "Cq.mtx" }  # Cq (q x n), Q = Cq'Cq
//! R = 1.0
//! V_factor = { file = "E.mtx" }   # E (n x r), V = EE'
//! ```
//!
//! Paths are relative to the problem file. A sparse problem needs the factors `Q_factor` and
//! `V_factor` (an `n x n` `Q` or `V` is dense); `[simulation]` is not supported. Dense problem
//! files may use `{ file = ... }` and the factors too ([`crate::model`]).
//!
//! # What is checked, and what cannot be at large `n`
//!
//! Checked: every shape (`A` square, `B` `n x m`, `C` `p x n`, `Cq` `q x n`, `E` `n x r`,
//! `R` `m x m`), every entry finite (the Matrix Market reader rejects NaN and infinity with its
//! line and column), `R` symmetric positive definite. The PBH stabilizability test of dense
//! problems runs when it is affordable: a symmetric `A` up to [`SCREEN_MAX_N_SYMMETRIC`] states
//! (one symmetric eigendecomposition), any `A` up to [`SCREEN_MAX_N_GENERAL`]. Beyond that
//! stabilizability is not checked up front (it needs the rightmost eigenvalues of `A` and their
//! eigenvectors): the low-rank Riccati solver then fails with a typed non-convergence error
//! instead, and every returned gain is certified by its own converged Lyapunov solves.

use std::path::Path;

use ::toml::{Table, Value};

use super::toml::{Parser, check_b, check_entries, parse_table};
use super::validate::{check_design, check_pd, controllability, symmetric, validate};
use super::{Controllability, DENSE_MAX_N, DesignDefaults, ModelError, Problem, TimeDomain};
use crate::Mat;
use crate::lowrank::mtx::MtxMatrix;
use crate::lowrank::{LowRankProblem, ShiftPoolSettings, SparseMat};

/// Largest symmetric sparse `A` whose stabilizability is screened by the dense PBH test (one
/// symmetric eigendecomposition, `O(n^3)`: seconds at this size).
pub const SCREEN_MAX_N_SYMMETRIC: usize = 2000;

/// Largest non-symmetric sparse `A` whose stabilizability is screened by the dense PBH test (one
/// complex SVD per eigenvalue when the staircase is inconclusive, `O(n^4)`).
pub const SCREEN_MAX_N_GENERAL: usize = 100;

/// A loaded problem file: dense ([`Problem`]) or sparse ([`SparseProblem`]), decided by the
/// storage of `plant.A` (a coordinate Matrix Market file makes it sparse).
#[derive(Debug)]
#[allow(clippy::large_enum_variant)] // one value per loaded file: its size does not matter
pub enum LoadedProblem {
    /// Dense matrices (inline, or array/coordinate files of moderate size).
    Dense(Problem),
    /// Sparse `A` with low-rank weights.
    Sparse(SparseProblem),
}

/// A validated sparse problem: the low-rank Problem 1 data ([`LowRankProblem`]) with the file's
/// name, origin and `[design]` defaults.
#[derive(Debug)]
pub struct SparseProblem {
    /// Optional name (`name = "..."` in the file).
    pub name: Option<String>,
    /// Where it came from (the file name); used in messages.
    pub origin: String,
    /// Optional defaults from the `[design]` table.
    pub design: DesignDefaults,
    /// The matrices, validated, with the factorisation pool of `A`.
    pub problem: LowRankProblem,
    controllability: Option<Controllability>,
}

impl LoadedProblem {
    /// Read and validate a problem file, dense or sparse (module docs).
    pub fn load(path: &Path) -> Result<LoadedProblem, ModelError> {
        let (text, origin) = super::toml::read_problem_file(path)?;
        LoadedProblem::from_toml_str_in(&text, &origin, path.parent())
    }

    /// [`LoadedProblem::load`] from text; matrix files are relative to `base`.
    pub fn from_toml_str_in(
        text: &str,
        origin: &str,
        base: Option<&Path>,
    ) -> Result<LoadedProblem, ModelError> {
        let table = parse_table(text, origin)?;
        let p = Parser { file: origin, base };
        let a_value = match table.get("plant") {
            Some(Value::Table(t)) => t.get("A"),
            _ => None,
        };
        if let Some(v) = a_value
            && let Some(path) = p.matrix_path(v, "plant.A")?
            && let MtxMatrix::Sparse(a) = p.read_mtx(&path, "plant.A")?
        {
            return sparse_problem(&p, &table, a).map(LoadedProblem::Sparse);
        }
        Problem::from_table(&table, origin, base).map(LoadedProblem::Dense)
    }

    /// Number of states.
    pub fn n(&self) -> usize {
        match self {
            LoadedProblem::Dense(p) => p.n(),
            LoadedProblem::Sparse(p) => p.problem.n(),
        }
    }

    /// The `[design]` defaults.
    pub fn design(&self) -> &DesignDefaults {
        match self {
            LoadedProblem::Dense(p) => &p.design,
            LoadedProblem::Sparse(p) => &p.design,
        }
    }

    /// The problem's name.
    pub fn name(&self) -> Option<&str> {
        match self {
            LoadedProblem::Dense(p) => p.name.as_deref(),
            LoadedProblem::Sparse(p) => p.name.as_deref(),
        }
    }

    /// The controllability found during validation (`None`: not checked at this size).
    pub fn controllability(&self) -> Option<&Controllability> {
        match self {
            LoadedProblem::Dense(p) => Some(p.controllability()),
            LoadedProblem::Sparse(p) => p.controllability(),
        }
    }
}

impl SparseProblem {
    /// The controllability of `(A, B)` when the PBH screen ran (module docs), else `None`.
    pub fn controllability(&self) -> Option<&Controllability> {
        self.controllability.as_ref()
    }

    /// The same problem with dense storage (`Q = Cq'Cq`, `V = EE'` positive semidefinite), for
    /// the dense methods; validated like a dense file. At most [`DENSE_MAX_N`] states.
    pub fn to_dense(&self) -> Result<Problem, ModelError> {
        let lr = &self.problem;
        let n = lr.n();
        if n > DENSE_MAX_N {
            return Err(ModelError::InvalidValue {
                file: self.origin.clone(),
                key: "plant.A".into(),
                message: format!(
                    "n = {n} states is too many for the dense methods (at most {DENSE_MAX_N}); \
                     use the low-rank dual search (--method dual-lowrank, the default for \
                     sparse problems)"
                ),
            });
        }
        let cq = lr.cq();
        let e = lr.e();
        let mut raw = Problem::unvalidated(
            &self.origin,
            self.name.clone(),
            [
                crate::lowrank::sparse::to_dense(lr.a()),
                lr.b().clone(),
                lr.c().clone(),
                crate::linalg::symmetrize(&(cq.transpose() * cq)),
                lr.r().clone(),
                crate::linalg::symmetrize(&(e * e.transpose())),
            ],
            self.design.clone(),
        );
        raw.v_semidefinite = true;
        validate(raw)
    }
}

/// A factor `F` with `F F' = M` for a symmetric positive semidefinite `M` (`n x r`, `r` the
/// numerical rank: eigenvalues above `1e-14 * max` kept), from its eigendecomposition.
pub fn psd_factor(m: &Mat) -> Mat {
    let n = m.nrows();
    let eig = nalgebra::SymmetricEigen::new(crate::linalg::symmetrize(m));
    let max = eig.eigenvalues.iter().fold(0.0f64, |a, &x| a.max(x));
    let keep: Vec<usize> = (0..n)
        .filter(|&i| eig.eigenvalues[i] > 1e-14 * max && max > 0.0)
        .collect();
    Mat::from_fn(n, keep.len(), |i, j| {
        eig.eigenvectors[(i, keep[j])] * eig.eigenvalues[keep[j]].sqrt()
    })
}

/// A dense problem in low-rank form (`Cq` and `E` from [`psd_factor`]): the input of the
/// low-rank dual search on a dense file (`--method dual-lowrank`).
pub fn low_rank_of(problem: &Problem) -> Result<LowRankProblem, crate::lowrank::LowRankError> {
    let (cq, e) = (psd_factor(&problem.q).transpose(), psd_factor(&problem.v));
    LowRankProblem::new(
        problem.name.clone(),
        crate::lowrank::sparse::from_dense(&problem.a),
        [
            problem.b.clone(),
            problem.c.clone(),
            cq,
            problem.r.clone(),
            e,
        ],
        ShiftPoolSettings::default(),
    )
}

fn sparse_problem(
    p: &Parser<'_>,
    table: &Table,
    a: SparseMat,
) -> Result<SparseProblem, ModelError> {
    let file = p.file;
    let unsupported = |key: &str, why: &str| ModelError::InvalidValue {
        file: file.to_string(),
        key: key.to_string(),
        message: format!(
            "not supported for a sparse problem (plant.A is a coordinate Matrix Market file): {why}"
        ),
    };
    p.check_keys(table, "")?;
    let name = p.name(table)?;
    if table.contains_key("simulation") {
        return Err(unsupported(
            "simulation",
            "the simulations need the dense matrices",
        ));
    }
    let plant = p.required_table(table, "plant")?;
    p.check_keys(plant, "plant")?;
    if let Some(k) = plant.keys().find(|k| !["A", "B"].contains(&k.as_str())) {
        return Err(unsupported(&format!("plant.{k}"), "continuous time only"));
    }
    let n = a.nrows();
    if a.ncols() != n {
        return Err(ModelError::Dimension {
            file: file.to_string(),
            key: "plant.A".into(),
            expected: "a square n x n matrix".into(),
            got: format!("{} x {}", a.nrows(), a.ncols()),
            reason: "A is the state matrix".into(),
        });
    }
    let b = p.matrix(p.required(plant, "plant", "B", "")?, "plant.B")?;
    check_entries(file, &b, "plant.B")?;
    check_b(file, &b, n)?;
    let m = b.ncols();

    let adversary = p.required_table(table, "adversary")?;
    p.check_keys(adversary, "adversary")?;
    let c = p.sensing(adversary, n)?;
    check_entries(file, &c, "adversary.C")?;
    if c.ncols() != n {
        return Err(ModelError::Dimension {
            file: file.to_string(),
            key: "adversary.C".into(),
            expected: format!("{n} columns"),
            got: format!("{} x {}", c.nrows(), c.ncols()),
            reason: format!("one column per state; A is {n} x {n}"),
        });
    }

    let weights = p.required_table(table, "weights")?;
    p.check_keys(weights, "weights")?;
    if weights.contains_key("N") {
        return Err(unsupported(
            "weights.N",
            "no cross weight in the low-rank setting",
        ));
    }
    let factor = |name: &str, what: &str| -> Result<Mat, ModelError> {
        p.factor(weights, name, n)?
            .ok_or_else(|| ModelError::MissingKey {
                file: file.to_string(),
                key: format!("weights.{name}_factor"),
                hint: format!(
                    " (a sparse problem needs the factor {what} instead of the dense n x n \
                 `{name}`; n = {n})"
                ),
            })
    };
    let cq = factor("Q", "Cq with Q = Cq'Cq")?;
    let e = factor("V", "E with V = EE'")?;
    let r = p.weight(weights, "R", m, "m", "inputs")?;
    check_entries(file, &r, "weights.R")?;
    if r.nrows() != m || r.ncols() != m {
        return Err(ModelError::Dimension {
            file: file.to_string(),
            key: "weights.R".into(),
            expected: format!("{m} x {m}"),
            got: format!("{} x {}", r.nrows(), r.ncols()),
            reason: "m = number of inputs, the columns of B".into(),
        });
    }
    let r = symmetric(file, r, "weights.R")?;
    check_pd(file, &r, "weights.R")?;
    let design = p.design_table(table)?;
    check_design(file, &design)?;

    let screen = n <= SCREEN_MAX_N_GENERAL
        || (n <= SCREEN_MAX_N_SYMMETRIC && crate::lowrank::sparse::is_symmetric(&a));
    let controllability = if screen {
        Some(controllability(
            file,
            &crate::lowrank::sparse::to_dense(&a),
            &b,
            TimeDomain::Continuous,
        )?)
    } else {
        None
    };
    let problem = LowRankProblem::new(
        name.clone(),
        a,
        [b, c, cq, r, e],
        ShiftPoolSettings::default(),
    )
    .map_err(|e| ModelError::Numerical {
        file: file.to_string(),
        key: "plant".into(),
        message: e.to_string(),
    })?;
    Ok(SparseProblem {
        name,
        origin: file.to_string(),
        design,
        problem,
        controllability,
    })
}
