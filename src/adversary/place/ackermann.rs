//! Ackermann's closed-form single-input pole placement, kept as an independent cross-check of
//! the robust method.

use nalgebra::DVector;

use super::poles::group_poles;
use super::robust::singular_values;
use super::{PlaceError, PlaceSettings, Role, check_inputs};
use crate::Mat;

/// Ackermann's formula for a single input: `F = e_n' [b, Ab, .., A^{n-1} b]^-1 phi(A)`, with
/// `phi` the monic polynomial whose roots are `poles`; `eig(A - b F)` = poles (`u = -F x`).
///
/// Closed form, exact in exact arithmetic for any pole multiplicities, but numerically
/// unstable for large `n` (it inverts the controllability matrix); use [`place`] in practice.
pub fn ackermann(a: &Mat, b: &Mat, poles: &[(f64, f64)]) -> Result<Mat, PlaceError> {
    let n = a.nrows();
    crate::linalg::check_square(a, n, "A")?;
    crate::linalg::check_shape(b, n, 1, "b (Ackermann is single-input)")?;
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
