//! Zero-order-hold discretisation of a continuous problem ([`Problem::c2d`]; issue 16,
//! `docs/discrete-time.md` (e)).
//!
//! With sample time `h` and the input held constant on `[kh, (k+1)h)`:
//!
//! - **Plant**, by the exact matrix exponential of the augmented generator
//!   `F = [[A, B], [0, 0]]` ((n+m) x (n+m)): `e^{Fh} = [[A_d, B_d], [0, I]]`, so
//!   `A_d = e^{Ah}` and `B_d = int_0^h e^{As} ds B`.
//! - **Weights**, by Van Loan's integral (Van Loan 1978, "Computing integrals involving the
//!   matrix exponential"): the continuous cost of the held input over one interval is
//!   `[x_k; u_k]' G_d [x_k; u_k]` with
//!   `G_d = [[Q_d, N_d], [N_d', R_d]] = int_0^h e^{F's} G e^{Fs} ds`, `G = [[Q, N], [N', R]]`,
//!   read off `exp([[-F', G], [0, F]] h) = [[E11, E12], [0, E22]]` as `G_d = E22' E12`. The
//!   discrete cost `sum_k (x_k'Q_d x_k + 2 x_k'N_d u_k + u_k'R_d u_k)` then **equals** the
//!   continuous cost of the held input, so `lambda` carries over unchanged.
//! - `C` and `V` are kept (the adversary reads the samples `y_k = C x_k`; `x_0 ~ (0, V)`), as
//!   are the name and the `[design]` table. The `[simulation]` table is kept with its observer
//!   poles mapped to the `z`-plane by `z = exp(s h)` (the poles of the sampled error dynamics of
//!   a continuous observer with poles `s`), so the adversary of the sampled problem is the
//!   continuous one's counterpart; `x0`, `t_end` and `seed` are kept as they are.
//!
//! The matrix exponential is [`crate::linalg::expm`] (scaling and squaring with a Padé
//! approximant, accurate to rounding for the moderate `||F|| h` of a sampling step; a step with
//! `||F|| h > 1e30` is refused beforehand, and a failed exponential is `None`).

use super::{ModelError, Problem, SimulationDefaults, TimeDomain};
use crate::Mat;

/// Largest `||F||_F h` accepted (module docs).
const MAX_EXPONENT_NORM: f64 = 1e30;

/// The zero-order-hold samples of a continuous plant and cost (module docs): `A_d`, `B_d`
/// and the sampled-data weights `Q_d`, `N_d`, `R_d`.
#[derive(Debug, Clone)]
pub struct ZeroOrderHold {
    /// `e^{Ah}`.
    pub a: Mat,
    /// `int_0^h e^{As} ds B`.
    pub b: Mat,
    /// `Q_d` (n x n).
    pub q: Mat,
    /// `N_d` (n x m).
    pub n: Mat,
    /// `R_d` (m x m).
    pub r: Mat,
}

/// Zero-order hold of `(A, B)` and the weight `[[Q, N], [N', R]]` over `h` (module docs).
/// `None` when the shapes do not fit (`A` n x n, `B` n x m, `Q` n x n, `R` m x m, `N` n x m),
/// `h` is not finite and nonnegative, `||F|| h` or `||G|| h` is beyond the exponential's range
/// or a result is not finite.
pub fn zero_order_hold(
    a: &Mat,
    b: &Mat,
    q: &Mat,
    r: &Mat,
    nw: &Mat,
    h: f64,
) -> Option<ZeroOrderHold> {
    let (n, m) = (a.nrows(), b.ncols());
    if a.ncols() != n
        || b.nrows() != n
        || q.shape() != (n, n)
        || r.shape() != (m, m)
        || nw.shape() != (n, m)
        || !(h.is_finite() && h >= 0.0)
    {
        return None;
    }
    let d = n + m;
    let mut f = Mat::zeros(d, d);
    f.view_mut((0, 0), (n, n)).copy_from(a);
    f.view_mut((0, n), (n, m)).copy_from(b);
    let mut g = Mat::zeros(d, d);
    g.view_mut((0, 0), (n, n)).copy_from(q);
    g.view_mut((0, n), (n, m)).copy_from(nw);
    g.view_mut((n, 0), (m, n)).copy_from(&nw.transpose());
    g.view_mut((n, n), (m, m)).copy_from(r);
    if !(f.norm() * h <= MAX_EXPONENT_NORM && g.norm() * h <= MAX_EXPONENT_NORM) {
        return None;
    }
    let ef = crate::linalg::expm(&(&f * h))?;
    let mut vl = Mat::zeros(2 * d, 2 * d);
    vl.view_mut((0, 0), (d, d)).copy_from(&(-f.transpose() * h));
    vl.view_mut((0, d), (d, d)).copy_from(&(&g * h));
    vl.view_mut((d, d), (d, d)).copy_from(&(&f * h));
    let e = crate::linalg::expm(&vl)?;
    let gd =
        crate::linalg::symmetrize(&(e.view((d, d), (d, d)).transpose() * e.view((0, d), (d, d))));
    let out = ZeroOrderHold {
        a: ef.view((0, 0), (n, n)).into_owned(),
        b: ef.view((0, n), (n, m)).into_owned(),
        q: gd.view((0, 0), (n, n)).into_owned(),
        n: gd.view((0, n), (n, m)).into_owned(),
        r: gd.view((n, n), (m, m)).into_owned(),
    };
    let finite = |x: &Mat| x.iter().all(|v| v.is_finite());
    (finite(&out.a) && finite(&out.b) && finite(&out.q) && finite(&out.n) && finite(&out.r))
        .then_some(out)
}

impl Problem {
    /// The discrete-time problem of this continuous one under zero-order hold with sample time
    /// `dt` (module docs), validated like a problem file (`[plant] dt`, `[weights] N`).
    ///
    /// Errors: a plant that is already discrete, `dt` not positive and finite (key `--dt`), a
    /// step beyond the matrix exponential's range, or a sampled problem that fails validation
    /// (e.g. sampling at a pathological `dt` loses stabilizability).
    pub fn c2d(&self, dt: f64) -> Result<Problem, ModelError> {
        if let TimeDomain::Discrete { dt: old } = self.time_domain {
            return Err(ModelError::InvalidValue {
                file: self.origin.clone(),
                key: "plant.dt".into(),
                message: format!(
                    "the plant is already discrete time (dt = {old}); c2d needs a continuous \
                     plant (remove `dt` from [plant])"
                ),
            });
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ModelError::NotPositive {
                file: self.origin.clone(),
                key: "--dt".into(),
                value: dt,
            });
        }
        let zoh = zero_order_hold(&self.a, &self.b, &self.q, &self.r, &self.cross_weight(), dt)
            .ok_or_else(|| ModelError::InvalidValue {
                file: self.origin.clone(),
                key: "--dt".into(),
                message: format!(
                    "dt = {dt} is beyond the matrix exponential's range for this plant \
                     (||[[A, B], [0, 0]]|| dt or ||[[Q, N], [N', R]]|| dt too large)"
                ),
            })?;
        let mut p = self.clone();
        p.a = zoh.a;
        p.b = zoh.b;
        p.q = zoh.q;
        p.r = zoh.r;
        p.simulation = SimulationDefaults {
            observer_poles: self
                .simulation
                .observer_poles
                .as_ref()
                .map(|poles| poles.iter().map(|s| (s * dt).exp()).collect()),
            ..self.simulation.clone()
        };
        p.with_time_domain(TimeDomain::Discrete { dt }, Some(zoh.n))
    }
}
