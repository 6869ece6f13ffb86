//! Numerical validation of a problem (shared by problem files and [`Problem::new`]): shapes,
//! finiteness, symmetry, definiteness, the optional tables and the PBH stabilizability test.

use super::{
    Controllability, DesignDefaults, ModelError, PD_TOL, PSD_TOL, Problem, SYMMETRY_TOL,
    SimulationDefaults, TimeDomain,
};
use crate::Mat;
use crate::linalg::{self, pbh};

/// Validate the matrices and settings of `raw` (messages name `raw.origin` and the file keys);
/// its `controllability` is found here by the PBH test (whatever `raw` holds is ignored).
pub(super) fn validate(raw: Problem) -> Result<Problem, ModelError> {
    let Problem {
        name,
        a,
        b,
        c,
        q,
        r,
        v,
        design,
        simulation,
        origin,
        time_domain,
        cross,
        v_semidefinite,
        ..
    } = raw;
    let file = origin.as_str();
    for (m, key) in [
        (&a, "plant.A"),
        (&b, "plant.B"),
        (&c, "adversary.C"),
        (&q, "weights.Q"),
        (&r, "weights.R"),
        (&v, "weights.V"),
    ] {
        check_entries(file, m, key)?;
    }
    check_a(file, &a)?;
    let n = a.nrows();
    check_b(file, &b, n)?;
    let m = b.ncols();
    if c.ncols() != n {
        return Err(dim(
            file,
            "adversary.C",
            format!("{n} columns"),
            &c,
            format!("one column per state; A is {n} x {n}"),
        ));
    }
    check_square(
        file,
        &[
            (&q, "weights.Q", n, STATES),
            (&r, "weights.R", m, INPUTS),
            (&v, "weights.V", n, STATES),
        ],
    )?;
    let q = symmetric(file, q, "weights.Q")?;
    let r = symmetric(file, r, "weights.R")?;
    let v = symmetric(file, v, "weights.V")?;
    check_psd(file, &q, "weights.Q")?;
    check_pd(file, &r, "weights.R")?;
    if v_semidefinite {
        // V = EE' from weights.V_factor: positive semidefinite is enough for Problem 1.
        check_psd(file, &v, "weights.V")?;
    } else {
        check_pd(file, &v, "weights.V")?;
    }
    check_design(file, &design)?;
    check_simulation(file, &simulation, n, time_domain)?;
    if let TimeDomain::Discrete { dt } = time_domain {
        positive(file, "plant.dt", Some(dt))?;
    }
    let cross = match cross {
        Some(nw) => check_cross(file, nw, &q, &r)?,
        None => None,
    };
    let controllability = controllability(file, &a, &b, time_domain)?;
    Ok(Problem {
        name,
        a,
        b,
        c,
        q,
        r,
        v,
        design,
        simulation,
        origin,
        controllability,
        time_domain,
        cross,
        v_semidefinite,
    })
}

/// `weights.N`: `n x m`, finite, and `[[Q, N], [N', R]]` positive semidefinite ([`PSD_TOL`]
/// relative to its largest eigenvalue). Returns `None` for a zero `N`.
fn check_cross(file: &str, nw: Mat, q: &Mat, r: &Mat) -> Result<Option<Mat>, ModelError> {
    check_entries(file, &nw, "weights.N")?;
    let (n, m) = (q.nrows(), r.nrows());
    if nw.nrows() != n || nw.ncols() != m {
        return Err(dim(
            file,
            "weights.N",
            format!("{n} x {m}"),
            &nw,
            format!("n x m: one row per state, one column per input (n = {n}, m = {m})"),
        ));
    }
    if nw.iter().all(|&x| x == 0.0) {
        return Ok(None);
    }
    let joint = Mat::from_fn(n + m, n + m, |i, j| match (i < n, j < n) {
        (true, true) => q[(i, j)],
        (true, false) => nw[(i, j - n)],
        (false, true) => nw[(j, i - n)],
        (false, false) => r[(i - n, j - n)],
    });
    if let Some((min, tol)) = psd_violation(&joint) {
        return Err(ModelError::InvalidValue {
            file: file.to_string(),
            key: "weights.N".into(),
            message: format!(
                "the stage weight [[Q, N], [N', R]] is not positive semidefinite: smallest \
                 eigenvalue {min:.6e} is below -{tol:.1e} (the cost x'Qx + 2x'Nu + u'Ru must be \
                 >= 0)"
            ),
        });
    }
    Ok(Some(nw))
}

/// Non-empty and finite (first non-finite entry reported with its 1-based position).
pub(super) fn check_entries(file: &str, m: &Mat, key: &str) -> Result<(), ModelError> {
    if m.is_empty() {
        return Err(ModelError::Empty {
            file: file.to_string(),
            key: key.to_string(),
        });
    }
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            let x = m[(i, j)];
            if !x.is_finite() {
                return Err(ModelError::NonFinite {
                    file: file.to_string(),
                    key: key.to_string(),
                    row: i + 1,
                    col: j + 1,
                    value: x,
                });
            }
        }
    }
    Ok(())
}

pub(super) fn check_a(file: &str, a: &Mat) -> Result<(), ModelError> {
    if a.nrows() != a.ncols() {
        return Err(dim(
            file,
            "plant.A",
            "a square n x n matrix".into(),
            a,
            "A is the state matrix".into(),
        ));
    }
    Ok(())
}

pub(super) fn check_b(file: &str, b: &Mat, n: usize) -> Result<(), ModelError> {
    if b.nrows() != n {
        return Err(dim(
            file,
            "plant.B",
            format!("{n} rows"),
            b,
            format!("one row per state; A is {n} x {n}"),
        ));
    }
    Ok(())
}

/// What `n` is, in a dimension error of a weight.
const STATES: &str = "n = number of states";
/// What `m` is, in a dimension error of a weight.
const INPUTS: &str = "m = number of inputs, the columns of B";

/// Each `(matrix, key, d, what)` must be `d x d` (`what` says what `d` is); the first that is
/// not is the error.
fn check_square(file: &str, mats: &[(&Mat, &str, usize, &str)]) -> Result<(), ModelError> {
    for &(mat, key, d, what) in mats {
        if mat.nrows() != d || mat.ncols() != d {
            return Err(dim(file, key, format!("{d} x {d}"), mat, what.to_string()));
        }
    }
    Ok(())
}

fn dim(file: &str, key: &str, expected: String, got: &Mat, reason: String) -> ModelError {
    ModelError::Dimension {
        file: file.to_string(),
        key: key.to_string(),
        expected,
        got: format!("{} x {}", got.nrows(), got.ncols()),
        reason,
    }
}

/// Symmetric to [`SYMMETRY_TOL`] relative to `max|M|`; returns `(M + M') / 2`.
pub(super) fn symmetric(file: &str, m: Mat, key: &str) -> Result<Mat, ModelError> {
    let scale = m.amax();
    let tol = SYMMETRY_TOL * scale;
    for i in 0..m.nrows() {
        for j in (i + 1)..m.ncols() {
            if (m[(i, j)] - m[(j, i)]).abs() > tol {
                return Err(ModelError::NotSymmetric {
                    file: file.to_string(),
                    key: key.to_string(),
                    row: i + 1,
                    col: j + 1,
                    upper: m[(i, j)],
                    lower: m[(j, i)],
                });
            }
        }
    }
    Ok(linalg::symmetrize(&m))
}

/// `(lambda_min, tol)` when symmetric `m` is not positive semidefinite to the tolerance
/// `tol = PSD_TOL max(1, max |lambda|)` (or its smallest eigenvalue is not finite).
fn psd_violation(m: &Mat) -> Option<(f64, f64)> {
    let ev = linalg::sym_eigenvalues(m);
    let min = ev.last().copied().unwrap_or(0.0);
    let max_abs = ev.iter().fold(0.0f64, |acc, x| acc.max(x.abs()));
    let tol = PSD_TOL * max_abs.max(1.0);
    (min < -tol || !min.is_finite()).then_some((min, tol))
}

fn check_psd(file: &str, m: &Mat, key: &str) -> Result<(), ModelError> {
    if let Some((min, tol)) = psd_violation(m) {
        return Err(ModelError::NotPsd {
            file: file.to_string(),
            key: key.to_string(),
            min_eig: min,
            tol,
        });
    }
    Ok(())
}

pub(super) fn check_pd(file: &str, m: &Mat, key: &str) -> Result<(), ModelError> {
    let ev = linalg::sym_eigenvalues(m);
    let (max, min) = (
        ev.first().copied().unwrap_or(0.0),
        ev.last().copied().unwrap_or(0.0),
    );
    if min.is_nan() || min <= PD_TOL * max {
        return Err(ModelError::NotPd {
            file: file.to_string(),
            key: key.to_string(),
            min_eig: min,
            max_eig: max,
        });
    }
    Ok(())
}

pub(super) fn check_design(file: &str, d: &DesignDefaults) -> Result<(), ModelError> {
    for (key, v) in [
        ("design.lambda", d.lambda),
        ("design.epsilon", d.epsilon),
        ("design.delta", d.delta),
    ] {
        positive(file, key, v)?;
    }
    if d.max_iterations == Some(0) {
        return Err(ModelError::InvalidValue {
            file: file.to_string(),
            key: "design.max_iterations".into(),
            message: "must be at least 1, got 0".into(),
        });
    }
    Ok(())
}

fn positive(file: &str, key: &str, v: Option<f64>) -> Result<(), ModelError> {
    match v {
        Some(x) if !(x.is_finite() && x > 0.0) => Err(ModelError::NotPositive {
            file: file.to_string(),
            key: key.to_string(),
            value: x,
        }),
        _ => Ok(()),
    }
}

pub(super) fn check_simulation(
    file: &str,
    s: &SimulationDefaults,
    n: usize,
    time_domain: TimeDomain,
) -> Result<(), ModelError> {
    for (key, list) in [
        ("simulation.x0", &s.x0),
        ("simulation.observer_poles", &s.observer_poles),
    ] {
        let Some(list) = list else { continue };
        if list.len() != n {
            return Err(ModelError::Dimension {
                file: file.to_string(),
                key: key.to_string(),
                expected: format!("{n} entries"),
                got: format!("{}", list.len()),
                reason: format!("one per state; A is {n} x {n}"),
            });
        }
        if let Some((j, &x)) = list.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(ModelError::NonFinite {
                file: file.to_string(),
                key: key.to_string(),
                row: 1,
                col: j + 1,
                value: x,
            });
        }
    }
    if let Some(poles) = &s.observer_poles
        && time_domain.is_discrete()
        && let Some((j, &x)) = poles.iter().enumerate().find(|(_, x)| !(x.abs() < 1.0))
    {
        return Err(ModelError::InvalidValue {
            file: file.to_string(),
            key: "simulation.observer_poles".into(),
            message: format!(
                "pole {} = {x:?} is not inside the unit disc (a discrete-time plant, [plant] dt: \
                 observer poles must satisfy |z| < 1)",
                j + 1
            ),
        });
    }
    if let Some(poles) = &s.observer_poles
        && !time_domain.is_discrete()
        && let Some((j, &x)) = poles.iter().enumerate().find(|(_, x)| **x >= 0.0)
    {
        return Err(ModelError::InvalidValue {
            file: file.to_string(),
            key: "simulation.observer_poles".into(),
            message: format!(
                "pole {} = {x:?} is not in the open left half-plane (observer poles must be < 0)",
                j + 1
            ),
        });
    }
    positive(file, "simulation.t_end", s.t_end)
}

/// PBH test: reject unstable uncontrollable modes (`Re >= 0`, or `|l| >= 1` in discrete
/// time), record stable ones (Assumption 1).
pub(super) fn controllability(
    file: &str,
    a: &Mat,
    b: &Mat,
    time_domain: TimeDomain,
) -> Result<Controllability, ModelError> {
    let numerical = |e: linalg::LinalgError| ModelError::Numerical {
        file: file.to_string(),
        key: "plant".into(),
        message: format!("PBH controllability test: {e}"),
    };
    let modes = pbh::uncontrollable_modes(a, b, pbh::DEFAULT_PBH_TOL).map_err(numerical)?;
    if modes.is_empty() {
        return Ok(Controllability::Controllable);
    }
    if time_domain.is_discrete() {
        // Outside the open unit disc, with the same relative margin as in continuous time.
        let margin = pbh::STABILITY_MARGIN * a.norm().max(1.0);
        let mut outside: Vec<(f64, f64)> = modes
            .iter()
            .copied()
            .filter(|l| l.0.hypot(l.1) >= 1.0 - margin)
            .collect();
        outside.sort_by(|x, y| y.0.hypot(y.1).total_cmp(&x.0.hypot(x.1)));
        if let Some(&eigenvalue) = outside.first() {
            return Err(ModelError::NotSchurStabilizable {
                file: file.to_string(),
                eigenvalue,
            });
        }
        return Ok(Controllability::StabilizableOnly {
            uncontrollable_eigenvalues: modes,
        });
    }
    let unstable = pbh::unstable_of(a, modes.clone());
    // Sorted by real part, descending: the first is the most unstable.
    if let Some(&eigenvalue) = unstable.first() {
        return Err(ModelError::NotStabilizable {
            file: file.to_string(),
            eigenvalue,
        });
    }
    Ok(Controllability::StabilizableOnly {
        uncontrollable_eigenvalues: modes,
    })
}

/// The checks of [`validate`] that concern `(A, B, Q, R)` alone (a continuous-time LQR problem:
/// no adversary, no `V`), with the same keys and messages (`plant.A`, `weights.Q`, ...). Returns
/// the symmetrised `Q` and `R`.
pub(super) fn validate_lqr(
    file: &str,
    a: &Mat,
    b: &Mat,
    q: Mat,
    r: Mat,
) -> Result<(Mat, Mat), ModelError> {
    for (m, key) in [
        (a, "plant.A"),
        (b, "plant.B"),
        (&q, "weights.Q"),
        (&r, "weights.R"),
    ] {
        check_entries(file, m, key)?;
    }
    check_a(file, a)?;
    let n = a.nrows();
    check_b(file, b, n)?;
    let m = b.ncols();
    check_square(
        file,
        &[(&q, "weights.Q", n, STATES), (&r, "weights.R", m, INPUTS)],
    )?;
    let q = symmetric(file, q, "weights.Q")?;
    let r = symmetric(file, r, "weights.R")?;
    check_psd(file, &q, "weights.Q")?;
    check_pd(file, &r, "weights.R")?;
    controllability(file, a, b, TimeDomain::Continuous)?;
    Ok((q, r))
}
