//! Cooperative cancellation and deadlines of long runs: a shared flag that a caller sets (e.g.
//! the Python package on Ctrl-C), a wall-clock deadline, and the [`Budget`] that carries both to
//! the iterative methods, which read it between steps.
//!
//! Algorithm 2 (`design::trace_inverse_ccp`) checks it before every subproblem and hands it to
//! the conic solver, which checks the flag at every interior-point iteration (Clarabel's
//! termination callback, [`crate::sdp::Model::solve_cancellable`]) and stops at the deadline
//! (Clarabel's `time_limit`, [`Budget::sdp_settings`]); Algorithm 1 (`design::trace_sdp`) hands it
//! to the conic solver; the dual searches check it before every Riccati solve, the gradient
//! methods before every iteration. A cancelled run ends with
//! [`crate::design::Status::Cancelled`] (and the best feasible iterate so far) or with
//! [`crate::design::DesignError::Cancelled`] when there is nothing to return; a run past its
//! deadline with [`crate::design::Status::TimeLimit`] and its best feasible result (at least
//! `K*`).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A cancellation flag shared between the caller and a run (cheap to clone: one `Arc`).
#[derive(Debug, Clone, Default)]
pub struct CancelToken(Arc<AtomicBool>);

impl CancelToken {
    /// A flag that is not set.
    pub fn new() -> CancelToken {
        CancelToken::default()
    }

    /// Ask every run holding a clone of this token to stop at its next check.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// `true` once [`CancelToken::cancel`] was called on any clone.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// `true` when `token` is given and set.
pub fn is_cancelled(token: Option<&CancelToken>) -> bool {
    token.is_some_and(CancelToken::is_cancelled)
}

/// Why a run must stop before it finished ([`Budget::interrupted`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interrupt {
    /// The caller set the [`CancelToken`].
    Cancelled,
    /// The wall-clock deadline passed.
    TimeLimit,
}

/// Smallest time limit handed to the conic solver (Clarabel rejects a zero limit): a solve
/// started at the deadline stops after its first interior-point iteration.
const MIN_SOLVER_SECONDS: f64 = 1e-3;

/// When a run must stop early: the caller's cancellation flag and a wall-clock deadline. The one
/// mechanism every iterative method checks at its loop heads (the dual searches between Riccati
/// solves, Algorithm 2 before every subproblem, the gradient methods before every iteration) and
/// hands to the conic solver ([`Budget::sdp_settings`]: Clarabel's own `time_limit`, and the
/// token through its termination callback). Cheap to clone.
#[derive(Debug, Clone, Default)]
pub struct Budget {
    /// Stop when this flag is set.
    pub cancel: Option<CancelToken>,
    /// Stop at this instant.
    pub deadline: Option<Instant>,
}

impl Budget {
    /// A budget with `cancel` and the earlier of `deadline` and `now + time_limit`.
    pub fn new(
        cancel: Option<CancelToken>,
        deadline: Option<Instant>,
        time_limit: Option<Duration>,
    ) -> Budget {
        let from_limit = time_limit.and_then(|d| Instant::now().checked_add(d));
        let deadline = match (deadline, from_limit) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        Budget { cancel, deadline }
    }

    /// A budget that only ends at `deadline`.
    pub fn until(deadline: Option<Instant>) -> Budget {
        Budget {
            cancel: None,
            deadline,
        }
    }

    /// Whether the run must stop now: [`Interrupt::Cancelled`] first, then
    /// [`Interrupt::TimeLimit`].
    pub fn interrupted(&self) -> Option<Interrupt> {
        if is_cancelled(self.cancel.as_ref()) {
            Some(Interrupt::Cancelled)
        } else if self.deadline.is_some_and(|d| Instant::now() >= d) {
            Some(Interrupt::TimeLimit)
        } else {
            None
        }
    }

    /// Time left before the deadline (`None`: no deadline; zero once it passed).
    pub fn remaining(&self) -> Option<Duration> {
        self.deadline
            .map(|d| d.saturating_duration_since(Instant::now()))
    }

    /// The cancellation flag, if any.
    pub fn token(&self) -> Option<&CancelToken> {
        self.cancel.as_ref()
    }

    /// `settings` with Clarabel's time limit lowered to the time left (at least
    /// [`MIN_SOLVER_SECONDS`]).
    pub fn sdp_settings(&self, settings: &crate::sdp::SdpSettings) -> crate::sdp::SdpSettings {
        let mut s = settings.clone();
        if let Some(left) = self.remaining() {
            let left = left.as_secs_f64().max(MIN_SOLVER_SECONDS);
            s.time_limit = Some(s.time_limit.map_or(left, |t| t.min(left)));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_the_flag() {
        let a = CancelToken::new();
        let b = a.clone();
        assert!(!b.is_cancelled() && !is_cancelled(Some(&a)) && !is_cancelled(None));
        a.cancel();
        assert!(b.is_cancelled() && is_cancelled(Some(&b)));
    }

    #[test]
    fn a_budget_takes_the_earlier_deadline_and_reports_cancellation_first() {
        assert_eq!(Budget::default().interrupted(), None);
        assert_eq!(Budget::default().remaining(), None);
        let late = Instant::now() + Duration::from_secs(3600);
        let b = Budget::new(None, Some(late), Some(Duration::from_secs(60)));
        assert!(b.remaining().unwrap() <= Duration::from_secs(60));
        assert_eq!(b.interrupted(), None);
        let past = Budget::until(Some(Instant::now()));
        assert_eq!(past.interrupted(), Some(Interrupt::TimeLimit));
        assert_eq!(past.remaining(), Some(Duration::ZERO));
        let s = past.sdp_settings(&crate::sdp::SdpSettings::default());
        assert_eq!(s.time_limit, Some(MIN_SOLVER_SECONDS));
        let token = CancelToken::new();
        token.cancel();
        let both = Budget {
            cancel: Some(token),
            ..past
        };
        assert_eq!(both.interrupted(), Some(Interrupt::Cancelled));
    }
}
