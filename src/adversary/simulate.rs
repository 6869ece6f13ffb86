//! Closed-loop simulation of the plant and the adversary's observer (Section V-B, Figure 4).
//!
//! The plant runs under the operator's feedback `u = K x` (the paper's convention) and an
//! adversary who knows `A + B K` (not `u`) and reads `y = C x + n(t)` runs the Luenberger
//! observer started at `x_hat(0) = 0`:
//! ```text
//! dx/dt     = (A + B K) x
//! dx_hat/dt = (A + B K) x_hat + L (y - C x_hat),     y = C x + n(t)
//! ```
//! i.e. `dz/dt = F z + G n(t)` for `z = (x, x_hat)`, `F = [[A+BK, 0], [LC, A+BK-LC]]`,
//! `G = [0; L]`. The estimation error `e = x - x_hat` obeys `de/dt = (A+BK-LC) e - L n(t)`.
//!
//! **Integrator: exact first-order-hold discretisation.** The noise is sampled on the time
//! grid and interpolated linearly in between; for that piecewise-linear input the step
//! `z_{k+1} = Phi z_k + Gamma0 n_k + Gamma1 n_{k+1}` is exact (no step-size error at all,
//! whatever the stiffness: the observer pole at -15 needs no small step). `Phi = e^{F h}` and
//! the two input matrices come from one matrix exponential (Van Loan 1978) of
//! `[[F h, G h, 0], [0, 0, I], [0, 0, 0]]`: its first block row is `[Phi, E12, E13]`, and
//! `Gamma0 = E12 - E13`, `Gamma1 = E13`. The only approximation is the linear interpolation of
//! the noise: for a sinusoid of angular frequency `w` it deviates from the true signal by at
//! most `(w h)^2 / 8` of its amplitude, i.e. `1.25e-5 * 0.01 ~ 1.3e-7` absolute for the paper's
//! noise (`w <= 1`, amplitude 0.01) at `h = 0.01`; the response error is of the same relative
//! size and decreases as `h^2`. The true state `x` does not see the noise and is exact.
//!
//! **Running cost** `J(t) = int_0^t x'Q x + u'R u ds = int_0^t x'(Q + K'RK) x ds` is integrated
//! exactly as well: within a step `x(t_k + s) = e^{M s} x_k` (`M = A + BK`), so the increment is
//! `x_k' W_h x_k` with `W_h = int_0^h e^{M's} (Q + K'RK) e^{Ms} ds = E22' E12` from the exponential
//! of `[[-M' h, (Q + K'RK) h], [0, M h]]` (Van Loan). As `t -> inf`, `J(t) -> x0' P x0` with
//! `M'P + PM + Q + K'RK = 0` (eq. (3), the paper's cost matrix).
//!
//! The grid is uniform: `N = ceil(t_end / dt)` steps of `h = t_end / N <= dt`.
//! [`Trajectory`] stores one row per time sample (`N + 1` rows), as `Vec<Vec<f64>>`.
//!
//! **Discrete time** ([`simulate_sampled`], for a plant `x_{k+1} = A x_k + B u_k` with sample
//! time `dt`, `[plant] dt`): the adversary reads the samples `y_k = C x_k + v_k` with the
//! sampled noise `v_k = n(k dt)` and runs the discrete Luenberger observer, again from
//! `x_hat_0 = 0`:
//! ```text
//! x_{k+1}     = (A + B K) x_k
//! x_hat_{k+1} = (A + B K) x_hat_k + L (y_k - C x_hat_k)
//! ```
//! so the error obeys `e_{k+1} = (A + BK - LC) e_k - L v_k`; both `A + BK` and `A + BK - LC`
//! must be Schur stable (spectral radius < 1). The recursion is the plant itself, exact: no
//! integrator and no step size (the horizon is `N = ceil(t_end / dt)` samples, `t_k = k dt`).
//! The running cost is the sum of the stage costs `J_k = sum_{j<k} x_j' Q_K x_j`,
//! `Q_K = Q + NK + K'N' + K'RK` (the cross weight `N` of `[weights] N` included), whose limit is
//! `x_0' P x_0` with the cost matrix `P = M'PM + Q_K` (docs/discrete-time.md, section 0).

use super::noise::{NoiseError, NoiseSettings, SinusoidNoise};
use super::place::{PlaceError, Placement, place_observer};
use crate::linalg::{LinalgError, check_finite, check_shape};
use crate::{Mat, Vector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Largest number of time steps a simulation may take.
pub const MAX_STEPS: usize = 10_000_000;

/// Largest `||M|| dt` of a one-step matrix exponential (nalgebra's `exp` hangs from ~1e37).
const MAX_STEP_NORM: f64 = 1e30;

/// Errors of the simulation layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulationError {
    /// An operand is misshapen or holds NaN or infinity (the shape checks shared with the
    /// linear-algebra layer, [`crate::linalg::check_shape`]).
    #[error(transparent)]
    Input(#[from] LinalgError),
    /// A setting is out of range (`t_end`, `dt`, noise parameters).
    #[error("invalid setting {what} = {value}")]
    InvalidSetting {
        /// Which setting.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// The time grid would exceed [`MAX_STEPS`].
    #[error("too many time steps: {steps} > {max} (increase dt or decrease t_end)")]
    TooManySteps {
        /// Steps requested, `ceil(t_end / dt)`.
        steps: f64,
        /// The limit.
        max: usize,
    },
    /// A matrix that must be Hurwitz is not.
    #[error("{what} is not Hurwitz: max real part of eigenvalues = {max_real:.3e}")]
    NotHurwitz {
        /// `"A + BK"` or `"A + BK - LC"`.
        what: &'static str,
        /// Largest real part of its eigenvalues.
        max_real: f64,
    },
    /// A matrix that must be Schur stable (discrete time) is not.
    #[error("{what} is not Schur stable: spectral radius = {spectral_radius:.6e} >= 1")]
    NotSchurStable {
        /// `"A + BK"` or `"A + BK - LC"`.
        what: &'static str,
        /// Largest modulus of its eigenvalues.
        spectral_radius: f64,
    },
    /// The covariance `V` is not symmetric positive definite.
    #[error("V is not symmetric positive definite")]
    NotPositiveDefinite,
    /// Observer design failed.
    #[error("observer pole placement failed: {0}")]
    Place(#[from] PlaceError),
}

/// A noise parameter out of range is an invalid setting of the simulation (same message).
impl From<NoiseError> for SimulationError {
    fn from(e: NoiseError) -> Self {
        match e {
            NoiseError::InvalidSetting { what, value } => {
                SimulationError::InvalidSetting { what, value }
            }
        }
    }
}

/// Settings of a simulation; the defaults are the paper's Figure 4 set-up.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationSettings {
    /// Final time (default 20).
    pub t_end: f64,
    /// Largest time step (default 0.01); the grid uses `t_end / ceil(t_end / dt)`.
    pub dt: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// The sensor noise.
    pub noise: NoiseSettings,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        Self {
            t_end: 20.0,
            dt: 0.01,
            seed: 0,
            noise: NoiseSettings::default(),
        }
    }
}

/// The plant, the operator's gain and the adversary's sensors (borrowed).
#[derive(Debug, Clone, Copy)]
pub struct Scenario<'a> {
    /// `A` (n x n).
    pub a: &'a Mat,
    /// `B` (n x m).
    pub b: &'a Mat,
    /// The operator's gain `K` (m x n), paper convention `u = K x`.
    pub k: &'a Mat,
    /// The adversary's sensors `C` (p x n).
    pub c: &'a Mat,
    /// State weight `Q` (n x n).
    pub q: &'a Mat,
    /// Input weight `R` (m x m).
    pub r: &'a Mat,
}

impl Scenario<'_> {
    /// `A + B K`.
    pub fn closed_loop(&self) -> Mat {
        self.a + self.b * self.k
    }

    fn validate(&self) -> Result<(), SimulationError> {
        let n = self.a.nrows();
        let m = self.b.ncols();
        let p = self.c.nrows();
        for (mat, rows, cols, what) in [
            (self.a, n, n, "A"),
            (self.b, n, m, "B"),
            (self.k, m, n, "K"),
            (self.c, p, n, "C"),
            (self.q, n, n, "Q"),
            (self.r, m, m, "R"),
        ] {
            check_shape(mat, rows, cols, what)?;
            check_finite(mat, what)?;
        }
        Ok(())
    }

    /// The gain, the observer gain and the initial state checked against the scenario.
    fn validate_run(&self, l: &Mat, x0: &Vector) -> Result<(), SimulationError> {
        self.validate()?;
        let n = self.a.nrows();
        check_shape(l, n, self.c.nrows(), "L")?;
        check_finite(l, "L")?;
        check_vector(x0, n, "x0")
    }
}

/// A discrete-time plant's extra data: the sample time and the cross weight `N` (n x m) of the
/// stage cost `x'Qx + 2x'Nu + u'Ru` (the scenario's `Q`, `R` are the discrete weights).
#[derive(Debug, Clone, Copy)]
pub struct Sampled<'a> {
    /// Sample time `dt > 0`.
    pub dt: f64,
    /// Cross weight `N`, when the problem has one.
    pub cross: Option<&'a Mat>,
}

/// `v` has `len` entries, all finite.
fn check_vector(v: &Vector, len: usize, what: &'static str) -> Result<(), SimulationError> {
    if v.len() != len {
        return Err(LinalgError::Dimension {
            what,
            expected: format!("{len} entries"),
            got: format!("{} entries", v.len()),
        }
        .into());
    }
    if !v.iter().all(|x| x.is_finite()) {
        return Err(LinalgError::NonFinite { what }.into());
    }
    Ok(())
}

/// A simulated run, one row per time sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Sample times `t_k = k h`, `k = 0..=N`.
    pub t: Vec<f64>,
    /// True state `x(t_k)` (rows of length n).
    pub x: Vec<Vec<f64>>,
    /// The adversary's estimate `x_hat(t_k)`.
    pub x_hat: Vec<Vec<f64>>,
    /// Estimation error `e = x - x_hat`.
    pub error: Vec<Vec<f64>>,
    /// Sensor noise samples `n(t_k)` (rows of length p).
    pub noise: Vec<Vec<f64>>,
    /// Running LQ cost `int_0^{t_k} x'Qx + u'Ru ds`.
    pub cost: Vec<f64>,
    /// The step `h` actually used (in discrete time: the sample time `dt`).
    pub step: f64,
    /// `true` for a discrete-time plant: the rows are the samples `x_k` at `t_k = k dt` (drawn
    /// as stairs and markers), not a fine grid of a continuous trajectory.
    pub sampled: bool,
}

/// Summary statistics of a [`Trajectory`] (RMS values are over the samples).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// `sqrt(mean_k e_i(t_k)^2)` for each state `i`.
    pub rms_error_per_state: Vec<f64>,
    /// `max_k |e_i(t_k)|`.
    pub peak_error_per_state: Vec<f64>,
    /// RMS over the samples with `t_k >= t_end / 2` (the steady, noise-driven part).
    pub rms_error_second_half_per_state: Vec<f64>,
    /// The running cost at `t_end`.
    pub final_cost: f64,
}

impl Trajectory {
    /// Summary statistics of the estimation error and the final cost.
    pub fn summary(&self) -> Summary {
        let n = self.error.first().map_or(0, |r| r.len());
        let t_end = self.t.last().copied().unwrap_or(0.0);
        let half = t_end / 2.0;
        let mut sq = vec![0.0; n];
        let mut sq2 = vec![0.0; n];
        let mut peak = vec![0.0f64; n];
        let mut count2 = 0usize;
        for (row, &t) in self.error.iter().zip(&self.t) {
            let second = t >= half - 1e-12 * t_end.abs();
            if second {
                count2 += 1;
            }
            for i in 0..n {
                let e = row[i];
                sq[i] += e * e;
                peak[i] = peak[i].max(e.abs());
                if second {
                    sq2[i] += e * e;
                }
            }
        }
        let count = self.error.len().max(1) as f64;
        let count2 = count2.max(1) as f64;
        Summary {
            rms_error_per_state: sq.iter().map(|s| (s / count).sqrt()).collect(),
            peak_error_per_state: peak,
            rms_error_second_half_per_state: sq2.iter().map(|s| (s / count2).sqrt()).collect(),
            final_cost: self.cost.last().copied().unwrap_or(0.0),
        }
    }
}

/// Simulate with the seeded sum-of-sinusoids noise of `settings` (see the module docs).
///
/// `l` is the adversary's observer gain (n x p, `eig(A + BK - LC)` stable), `x0` the initial
/// state; the observer starts at 0.
pub fn simulate(
    scenario: &Scenario,
    l: &Mat,
    x0: &Vector,
    settings: &SimulationSettings,
) -> Result<Trajectory, SimulationError> {
    let noise = SinusoidNoise::from_settings(scenario.c.nrows(), &settings.noise, settings.seed)?;
    simulate_with_noise(scenario, l, x0, settings, &|t| noise.eval(t))
}

/// Simulate with an arbitrary sensor noise `noise(t)` (p entries), sampled on the grid and
/// interpolated linearly; `settings.seed` and `settings.noise` are ignored.
pub fn simulate_with_noise(
    scenario: &Scenario,
    l: &Mat,
    x0: &Vector,
    settings: &SimulationSettings,
    noise: &dyn Fn(f64) -> Vector,
) -> Result<Trajectory, SimulationError> {
    scenario.validate_run(l, x0)?;
    let n = scenario.a.nrows();
    let p = scenario.c.nrows();
    let (steps, h) = grid(settings)?;

    let m_cl = scenario.closed_loop();
    let lc = l * scenario.c;
    let m_obs = &m_cl - &lc;
    for (mat, what) in [(&m_cl, "A + BK"), (&m_obs, "A + BK - LC")] {
        let max_real = crate::linalg::max_real_eigenvalue(mat);
        if max_real.is_nan() || max_real >= 0.0 {
            return Err(SimulationError::NotHurwitz { what, max_real });
        }
    }

    // Steps with ||M|| dt beyond MAX_STEP_NORM are meaningless (and beyond the exponential's
    // scaling range): refused before the exponentials.
    let too_large = |m: &Mat| !(m.norm() * h <= MAX_STEP_NORM);
    if too_large(&m_cl) || too_large(&m_obs) || too_large(&lc) || too_large(l) {
        return Err(SimulationError::InvalidSetting {
            what: "dt (||(A + BK) dt|| or the observer's is beyond the matrix exponential's range)",
            value: h,
        });
    }
    // Van Loan: exp([[F h, G h, 0], [0, 0, I], [0, 0, 0]]).
    let nz = 2 * n;
    let dim = nz + 2 * p;
    let mut aug = Mat::zeros(dim, dim);
    aug.view_mut((0, 0), (n, n)).copy_from(&(&m_cl * h));
    aug.view_mut((n, 0), (n, n)).copy_from(&(&lc * h));
    aug.view_mut((n, n), (n, n)).copy_from(&(&m_obs * h));
    aug.view_mut((n, nz), (n, p)).copy_from(&(l * h));
    aug.view_mut((nz, nz + p), (p, p))
        .copy_from(&Mat::identity(p, p));
    let e = crate::linalg::expm(&aug).ok_or(SimulationError::InvalidSetting {
        what: "dt (the matrix exponential of the closed loop and observer over one step failed)",
        value: h,
    })?;
    let phi = e.view((0, 0), (nz, nz)).into_owned();
    let e12 = e.view((0, nz), (nz, p)).into_owned();
    let gamma1 = e.view((0, nz + p), (nz, p)).into_owned();
    let gamma0 = &e12 - &gamma1;

    // Van Loan for the cost: exp([[-M' h, Qbar h], [0, M h]]), W_h = E22' E12.
    let qbar =
        crate::linalg::symmetrize(&(scenario.q + scenario.k.transpose() * scenario.r * scenario.k));
    if too_large(&qbar) {
        return Err(SimulationError::InvalidSetting {
            what: "dt (||(Q + K'RK) dt|| is beyond the matrix exponential's range)",
            value: h,
        });
    }
    let mut caug = Mat::zeros(nz, nz);
    caug.view_mut((0, 0), (n, n))
        .copy_from(&(-m_cl.transpose() * h));
    caug.view_mut((0, n), (n, n)).copy_from(&(&qbar * h));
    caug.view_mut((n, n), (n, n)).copy_from(&(&m_cl * h));
    let ce = crate::linalg::expm(&caug).ok_or(SimulationError::InvalidSetting {
        what: "dt (the matrix exponential of the cost's Van Loan matrix over one step failed)",
        value: h,
    })?;
    let w_h =
        crate::linalg::symmetrize(&(ce.view((n, n), (n, n)).transpose() * ce.view((0, n), (n, n))));

    let mut z = Vector::zeros(nz);
    z.rows_mut(0, n).copy_from(x0);
    let mut nk = sample_noise(noise, 0.0, p)?;
    let mut cost = 0.0;
    let rows = steps + 1;
    let mut traj = Trajectory::with_capacity(rows, h, false);
    record(
        &mut traj,
        0.0,
        &z.as_slice()[..n],
        &z.as_slice()[n..],
        &nk,
        cost,
    );
    for k in 0..steps {
        let t_next = if k + 1 == steps {
            settings.t_end
        } else {
            (k + 1) as f64 * h
        };
        let n_next = sample_noise(noise, t_next, p)?;
        let xk = z.rows(0, n);
        cost += (xk.transpose() * &w_h * xk)[(0, 0)];
        z = &phi * &z + &gamma0 * &nk + &gamma1 * &n_next;
        nk = n_next;
        record(
            &mut traj,
            t_next,
            &z.as_slice()[..n],
            &z.as_slice()[n..],
            &nk,
            cost,
        );
    }
    Ok(traj)
}

fn sample_noise(
    noise: &dyn Fn(f64) -> Vector,
    t: f64,
    p: usize,
) -> Result<Vector, SimulationError> {
    let v = noise(t);
    check_vector(&v, p, "noise(t)")?;
    Ok(v)
}

impl Trajectory {
    fn with_capacity(rows: usize, step: f64, sampled: bool) -> Trajectory {
        Trajectory {
            t: Vec::with_capacity(rows),
            x: Vec::with_capacity(rows),
            x_hat: Vec::with_capacity(rows),
            error: Vec::with_capacity(rows),
            noise: Vec::with_capacity(rows),
            cost: Vec::with_capacity(rows),
            step,
            sampled,
        }
    }
}

fn record(traj: &mut Trajectory, t: f64, x: &[f64], x_hat: &[f64], noise: &Vector, cost: f64) {
    traj.error
        .push(x.iter().zip(x_hat).map(|(a, b)| a - b).collect());
    traj.x.push(x.to_vec());
    traj.x_hat.push(x_hat.to_vec());
    traj.noise.push(noise.iter().copied().collect());
    traj.cost.push(cost);
    traj.t.push(t);
}

/// Number of steps `N = ceil(t_end / dt)` and the step `h = t_end / N`.
fn grid(settings: &SimulationSettings) -> Result<(usize, f64), SimulationError> {
    let (t_end, dt) = (settings.t_end, settings.dt);
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(SimulationError::InvalidSetting {
            what: "t_end",
            value: t_end,
        });
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SimulationError::InvalidSetting {
            what: "dt",
            value: dt,
        });
    }
    // Tolerate t_end / dt being an integer up to rounding (20 / 0.01 = 2000.0000000000002).
    let ratio = t_end / dt;
    let steps = (ratio * (1.0 - 1e-12)).ceil().max(1.0);
    if steps > MAX_STEPS as f64 {
        return Err(SimulationError::TooManySteps {
            steps,
            max: MAX_STEPS,
        });
    }
    let steps = steps as usize;
    Ok((steps, t_end / steps as f64))
}

/// Simulate a discrete-time plant with the seeded sum-of-sinusoids noise of `settings`, sampled
/// at `t_k = k dt` (see the module docs). `settings.dt` does not apply (the step is the plant's
/// sample time `sampled.dt`).
pub fn simulate_sampled(
    scenario: &Scenario,
    sampled: &Sampled,
    l: &Mat,
    x0: &Vector,
    settings: &SimulationSettings,
) -> Result<Trajectory, SimulationError> {
    let noise = SinusoidNoise::from_settings(scenario.c.nrows(), &settings.noise, settings.seed)?;
    simulate_sampled_with_noise(scenario, sampled, l, x0, settings.t_end, &|t| noise.eval(t))
}

/// Simulate a discrete-time plant with an arbitrary sensor noise `noise(t)` (p entries), read
/// at the sample times `t_k = k dt`, `k = 0..=N`, `N = ceil(t_end / dt)`: the exact recursion
/// of the module docs, `x_hat_0 = 0`.
pub fn simulate_sampled_with_noise(
    scenario: &Scenario,
    sampled: &Sampled,
    l: &Mat,
    x0: &Vector,
    t_end: f64,
    noise: &dyn Fn(f64) -> Vector,
) -> Result<Trajectory, SimulationError> {
    scenario.validate_run(l, x0)?;
    let n = scenario.a.nrows();
    let p = scenario.c.nrows();
    let dt = sampled.dt;
    let (steps, _) = grid(&SimulationSettings {
        t_end,
        dt,
        ..SimulationSettings::default()
    })?;
    if let Some(nw) = sampled.cross {
        check_shape(nw, n, scenario.b.ncols(), "N")?;
        check_finite(nw, "N")?;
    }
    let m_cl = scenario.closed_loop();
    let m_obs = &m_cl - l * scenario.c;
    for (mat, what) in [(&m_cl, "A + BK"), (&m_obs, "A + BK - LC")] {
        let spectral_radius = crate::metrics::spectral_radius(mat);
        if !(spectral_radius < 1.0) {
            return Err(SimulationError::NotSchurStable {
                what,
                spectral_radius,
            });
        }
    }
    let stage = crate::metrics::stage_weight(scenario.k, scenario.q, scenario.r, sampled.cross);
    let mut x = x0.clone();
    let mut x_hat = Vector::zeros(n);
    let mut cost = 0.0;
    let mut traj = Trajectory::with_capacity(steps + 1, dt, true);
    for k in 0..=steps {
        let t = k as f64 * dt;
        let v = sample_noise(noise, t, p)?;
        record(&mut traj, t, x.as_slice(), x_hat.as_slice(), &v, cost);
        cost += (x.transpose() * &stage * &x)[(0, 0)];
        let innovation = scenario.c * (&x - &x_hat) + &v;
        x_hat = &m_cl * &x_hat + l * innovation;
        x = &m_cl * &x;
    }
    Ok(traj)
}

/// A seeded draw `x0 ~ N(0, V)`: `x0 = L z` with `V = L L'` (Cholesky) and `z` standard normal
/// from `ChaCha8Rng::seed_from_u64(seed)`.
pub fn draw_initial_state(v: &Mat, seed: u64) -> Result<Vector, SimulationError> {
    let n = v.nrows();
    check_shape(v, n, n, "V")?;
    check_finite(v, "V")?;
    let asym = (v - v.transpose()).norm();
    if asym > 1e-10 * v.norm().max(f64::MIN_POSITIVE) {
        return Err(SimulationError::NotPositiveDefinite);
    }
    let chol = nalgebra::Cholesky::new(crate::linalg::symmetrize(v))
        .ok_or(SimulationError::NotPositiveDefinite)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let z = Vector::from_fn(n, |_, _| StandardNormal.sample(&mut rng));
    Ok(chol.l() * z)
}

/// An observer design and its simulation: what the CLI's `simulate` reports.
#[derive(Debug, Clone)]
pub struct AdversaryRun {
    /// The adversary's observer gain `L` (in `gain`) with `eig(A + BK - LC)` = the poles.
    pub observer: Placement,
    /// The simulated trajectory.
    pub trajectory: Trajectory,
    /// Its summary.
    pub summary: Summary,
}

/// Place the adversary's observer poles for `A + BK` (Section V-B: `-15, -5, -2, -2, -1` for
/// ADMIRE) and simulate with the seeded sinusoidal noise.
pub fn simulate_adversary(
    scenario: &Scenario,
    observer_poles: &[(f64, f64)],
    x0: &Vector,
    settings: &SimulationSettings,
) -> Result<AdversaryRun, SimulationError> {
    adversary_run(scenario, observer_poles, |l| {
        simulate(scenario, l, x0, settings)
    })
}

/// [`simulate_adversary`] for a discrete-time plant: the observer poles (inside the unit disc)
/// are placed for `A + BK` and the plant is simulated by [`simulate_sampled`].
pub fn simulate_adversary_sampled(
    scenario: &Scenario,
    sampled: &Sampled,
    observer_poles: &[(f64, f64)],
    x0: &Vector,
    settings: &SimulationSettings,
) -> Result<AdversaryRun, SimulationError> {
    adversary_run(scenario, observer_poles, |l| {
        simulate_sampled(scenario, sampled, l, x0, settings)
    })
}

/// Place the observer poles for `A + BK` (the pole-placement problem is the same in both time
/// domains) and simulate with the placed gain.
fn adversary_run(
    scenario: &Scenario,
    observer_poles: &[(f64, f64)],
    run: impl FnOnce(&Mat) -> Result<Trajectory, SimulationError>,
) -> Result<AdversaryRun, SimulationError> {
    scenario.validate()?;
    let observer = place_observer(&scenario.closed_loop(), scenario.c, observer_poles)?;
    let trajectory = run(&observer.gain)?;
    let summary = trajectory.summary();
    Ok(AdversaryRun {
        observer,
        trajectory,
        summary,
    })
}
