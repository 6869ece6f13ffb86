//! The active-set boundary phase of the L-BFGS method and the final search that puts an active
//! constraint on `E = lambda` (to [`super::BOUNDARY_TOLERANCE`]).

use super::eval::{Iterate, Point};
use super::lbfgs::Lbfgs;
use super::{ACTIVE_BAND, BOUNDARY_TOLERANCE, DesignError, Run, StartOutcome, Stop, count_stall};
use crate::Mat;
use std::collections::VecDeque;

impl Run<'_> {
    /// The boundary phase (active-set L-BFGS, no barrier), continuing from the barrier stages'
    /// iterate `x`, L-BFGS memory and progress window: minimise `f = -ln T` subject to
    /// `E <= lambda` with the constraint either inactive (plain L-BFGS steps, cut at the
    /// boundary) or active (steps in the `H`-tangent space of `E = lambda`, `H` the L-BFGS
    /// operator, pulled back into the band `[lambda (1 - ACTIVE_BAND), lambda)` along `H grad E`
    /// by a secant iteration). On the boundary a straight barrier step is cut short by the
    /// constraint's curvature (at `rand_n40`, 3.5 evaluations per iteration at `mu <= 1e-5`);
    /// the restoration takes about one extra evaluation per step.
    pub(super) fn boundary_phase(
        &mut self,
        x0: Iterate,
        mut lbfgs: Lbfgs,
        mut best: Iterate,
        mut best_ln_t: VecDeque<f64>,
    ) -> Result<StartOutcome, DesignError> {
        let s = self.settings;
        let lambda = self.ctx.lambda;
        let constrained = lambda.is_finite();
        // The band [lambda - band, lambda) counts as "on the boundary".
        let band = ACTIVE_BAND * lambda;
        let mut x = x0;
        let mut stall = 0usize;
        let pre = |q: &Mat| self.ctx.precondition(q);
        let stop = loop {
            if let Some(stop) = self.out_of_budget() {
                break stop;
            }
            let scale = self.ctx.scale(&x.p.k);
            let fgrad = -&x.glt;
            let hg = lbfgs.apply(&fgrad, pre);
            let on_boundary = constrained && x.slack(lambda) <= band;
            // Multiplier of `min f s.t. E <= lambda` in the H metric; the constraint stays active
            // only while it holds the iterate back (nu > 0).
            let mut active = None;
            if on_boundary {
                let ha = lbfgs.apply(&x.ge, pre);
                let aha = x.ge.dot(&ha);
                if aha > 0.0 {
                    let nu = -x.ge.dot(&hg) / aha;
                    if nu > 0.0 {
                        active = Some((nu, ha));
                    }
                }
            }
            let (nu, d, normal) = match active {
                Some((nu, ha)) => (nu, -(&hg + &ha * nu), Some(ha)),
                None => (0.0, -hg, None),
            };
            let lag_grad = &fgrad + &x.ge * nu;
            if lag_grad.norm() * scale <= 0.1 * s.tolerance {
                break Stop::Converged;
            }
            let slope = fgrad.dot(&d);
            if !(slope < 0.0) {
                if lbfgs.is_empty() {
                    break Stop::Converged;
                }
                lbfgs.clear();
                continue;
            }
            let alpha0 = if lbfgs.is_empty() {
                (1e-2 * scale / d.norm()).min(1.0)
            } else {
                1.0
            };
            let Some(new) = self.active_line_search(&x, &d, slope, normal.as_ref(), alpha0) else {
                if lbfgs.is_empty() {
                    // No descent at working precision even along the preconditioned gradient.
                    break Stop::Converged;
                }
                lbfgs.clear();
                continue;
            };
            let new = self.ctx.iterate(new)?;
            self.iterations += 1;
            // Curvature pair of the Lagrangian f + nu E (nu of this step).
            let y = (&new.ge - &x.ge) * nu - (&new.glt - &x.glt);
            lbfgs.push(&new.p.k - &x.p.k, y);
            let f_old = -x.ln_t();
            let f_new = -new.ln_t();
            self.accept(&mut x, new, &mut best);
            count_stall(&mut stall, f_old, f_new, s);
            if stall >= s.stall_iterations {
                break Stop::Converged;
            }
            best_ln_t.push_back(best.ln_t());
            if best_ln_t.len() > s.progress_window + 1 {
                best_ln_t.pop_front();
            }
            if best_ln_t.len() > s.progress_window
                && best_ln_t.back().copied().unwrap_or(0.0)
                    - best_ln_t.front().copied().unwrap_or(0.0)
                    < s.progress_tolerance
            {
                break Stop::Progress;
            }
        };
        if x.p.t >= best.p.t {
            best = x;
        }
        Ok(StartOutcome { best, stop })
    }

    /// Backtracking (Armijo) search along `d` for the active-set method. With `normal = Some(v)`
    /// (active constraint) each trial `K + alpha d` is restored onto the boundary along `v`;
    /// otherwise a trial beyond the boundary is replaced by the boundary point on the segment.
    fn active_line_search(
        &self,
        x: &Iterate,
        d: &Mat,
        slope: f64,
        normal: Option<&Mat>,
        alpha0: f64,
    ) -> Option<Point> {
        const C1: f64 = 1e-4;
        let lambda = self.ctx.lambda;
        let f0 = -x.ln_t();
        let min_alpha = 1e-15 * self.ctx.scale(&x.p.k) / d.norm();
        let mut alpha = alpha0;
        while alpha > min_alpha {
            let trial = &x.p.k + d * alpha;
            let cand = match normal {
                Some(v) => self.restore(trial, v, &x.ge),
                None => match self.ctx.point(trial) {
                    Some(p) if p.excess < lambda => Some(p),
                    Some(_) => self.boundary_on_segment(x, d, alpha),
                    None => None,
                },
            };
            if let Some(p) = cand {
                let f = -p.t.ln();
                if f <= f0 + C1 * alpha * slope {
                    return Some(p);
                }
                // Quadratic interpolation of the decrease, safeguarded.
                let denom = 2.0 * (f - f0 - slope * alpha);
                let aq = if denom > 0.0 {
                    -slope * alpha * alpha / denom
                } else {
                    0.5 * alpha
                };
                alpha = aq.clamp(0.1 * alpha, 0.5 * alpha);
            } else {
                alpha *= 0.25;
            }
        }
        None
    }

    /// Move `k` onto the boundary band along `v` (secant iteration on `E(k + beta v) = target`,
    /// started from the linearisation with `grad E` at the previous iterate).
    pub(super) fn restore(&self, k: Mat, v: &Mat, ge: &Mat) -> Option<Point> {
        let band = ACTIVE_BAND * self.ctx.lambda;
        self.restore_to(k, v, ge, self.ctx.lambda - 0.55 * band, 0.45 * band)
    }

    /// Move `k` along `v` until `|E - target| <= half` (secant iteration on
    /// `E(k + beta v) = target`, started from the linearisation with `ge`).
    pub(super) fn restore_to(
        &self,
        k: Mat,
        v: &Mat,
        ge: &Mat,
        target: f64,
        half: f64,
    ) -> Option<Point> {
        let p0 = self.ctx.point(k.clone())?;
        let e0 = p0.excess - target;
        if e0.abs() <= half {
            return Some(p0);
        }
        let slope = ge.dot(v);
        if !(slope > 0.0) {
            return None;
        }
        let (mut b_prev, mut e_prev) = (0.0, e0);
        let mut b = -e0 / slope;
        for _ in 0..8 {
            let p = self.ctx.point(&k + v * b)?;
            let e = p.excess - target;
            if e.abs() <= half {
                return Some(p);
            }
            let denom = e - e_prev;
            if denom == 0.0 {
                return None;
            }
            let next = b - e * (b - b_prev) / denom;
            (b_prev, e_prev) = (b, e);
            b = next;
        }
        None
    }

    /// The point on `x + t d`, `0 < t < alpha`, where the excess enters the boundary band
    /// (regula falsi; `K + alpha d` is stabilizing and beyond the boundary).
    fn boundary_on_segment(&self, x: &Iterate, d: &Mat, alpha: f64) -> Option<Point> {
        let lambda = self.ctx.lambda;
        let band = ACTIVE_BAND * lambda;
        let (target, half) = (lambda - 0.55 * band, 0.45 * band);
        let mut bracket = Illinois::new((0.0, x.p.excess - target), (alpha, f64::NAN));
        for _ in 0..40 {
            let t = bracket.trial();
            match self.ctx.point(&x.p.k + d * t) {
                Some(p) if (p.excess - target).abs() <= half => return Some(p),
                Some(p) if p.excess < target => bracket.low(t, p.excess - target),
                Some(p) => bracket.high(t, p.excess - target),
                None => bracket.unusable(t),
            }
        }
        None
    }

    /// Move an iterate whose constraint is active onto the boundary `E = lambda` along
    /// `grad ln T` (falling back to `grad E`), keeping `0 <= lambda - E <= tol lambda`.
    pub(super) fn push_to_boundary(&mut self, x: &Iterate) -> Option<Iterate> {
        let lambda = self.ctx.lambda;
        // Aim at lambda (1 - BOUNDARY_TOLERANCE / 10), to within 0.4 BOUNDARY_TOLERANCE: the
        // margin keeps the result feasible when the excess is recomputed by another formula
        // (rounding differences ~1e-13 lambda).
        let margin = 0.1 * BOUNDARY_TOLERANCE * lambda;
        let tol = 0.4 * BOUNDARY_TOLERANCE * lambda;
        let lambda = lambda - margin;
        for dir in [&x.glt, &x.ge] {
            let dn = dir.norm();
            let slope = x.ge.dot(dir);
            if !(dn > 0.0 && slope > 0.0) {
                continue;
            }
            let h = |p: &Point| p.excess - lambda;
            let g0 = x.slack(lambda);
            // Bracket: lo feasible (h < 0), hi infeasible or h >= 0.
            let (mut t_lo, mut h_lo) = (0.0, -g0);
            let mut lo_point = x.p.clone();
            let mut t_hi = f64::NAN;
            let mut h_hi = f64::NAN;
            let mut t = g0 / slope;
            for _ in 0..60 {
                match self.ctx.point(&x.p.k + dir * t) {
                    Some(p) if h(&p) < 0.0 => {
                        (t_lo, h_lo) = (t, h(&p));
                        lo_point = p;
                        t *= 2.0;
                    }
                    Some(p) => {
                        (t_hi, h_hi) = (t, h(&p));
                        break;
                    }
                    None => {
                        t_hi = t;
                        break;
                    }
                }
            }
            if t_hi.is_nan() {
                continue;
            }
            // Illinois regula falsi (bisection when the far end is not stabilizing).
            let mut bracket = Illinois::new((t_lo, h_lo), (t_hi, h_hi));
            for _ in 0..200 {
                if -h_lo <= tol {
                    break;
                }
                let tn = bracket.trial();
                if !(tn > bracket.lo && tn < bracket.hi) {
                    break;
                }
                match self.ctx.point(&x.p.k + dir * tn) {
                    Some(p) if h(&p) < 0.0 => {
                        h_lo = h(&p);
                        bracket.low(tn, h_lo);
                        lo_point = p;
                    }
                    Some(p) => bracket.high(tn, h(&p)),
                    None => bracket.unusable(tn),
                }
            }
            if -h_lo <= tol && lo_point.t >= x.p.t {
                return self.ctx.iterate(lo_point).ok();
            }
        }
        None
    }
}

/// A bracket `lo < hi` of a root of a function `h` with `h(lo) < 0` for the Illinois variant of
/// regula falsi: `w_lo`, `w_hi` are the end values, the one at an end that stays put twice in a
/// row halved; `w_hi` is NaN while the far end is not stabilizing (then the step bisects).
struct Illinois {
    lo: f64,
    w_lo: f64,
    hi: f64,
    w_hi: f64,
    /// The end moved last (`-1`: `lo`, `1`: `hi`, `0`: neither or an unusable `hi`).
    side: i32,
}

impl Illinois {
    fn new((lo, w_lo): (f64, f64), (hi, w_hi): (f64, f64)) -> Self {
        Illinois {
            lo,
            w_lo,
            hi,
            w_hi,
            side: 0,
        }
    }

    /// The next trial point: the regula-falsi point when it is inside the bracket, else the
    /// midpoint.
    fn trial(&self) -> f64 {
        if self.w_hi.is_finite() {
            let c = self.lo - self.w_lo * (self.hi - self.lo) / (self.w_hi - self.w_lo);
            if c > self.lo && c < self.hi {
                return c;
            }
        }
        0.5 * (self.lo + self.hi)
    }

    /// `h(t) = w < 0`: `t` is the new `lo`.
    fn low(&mut self, t: f64, w: f64) {
        (self.lo, self.w_lo) = (t, w);
        if self.side == -1 {
            self.w_hi *= 0.5;
        }
        self.side = -1;
    }

    /// `h(t) = w >= 0`: `t` is the new `hi`.
    fn high(&mut self, t: f64, w: f64) {
        (self.hi, self.w_hi) = (t, w);
        if self.side == 1 {
            self.w_lo *= 0.5;
        }
        self.side = 1;
    }

    /// `h` cannot be evaluated at `t` (not stabilizing): `t` is the new `hi`, bisect from it.
    fn unusable(&mut self, t: f64) {
        (self.hi, self.w_hi) = (t, f64::NAN);
        self.side = 0;
    }
}
