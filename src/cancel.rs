//! Cooperative cancellation of long runs: a shared flag that a caller sets (e.g. the Python
//! package on Ctrl-C) and the iterative methods read between steps.
//!
//! Algorithm 2 (`design::trace_inverse_ccp`) checks it before every subproblem and hands it to
//! the conic solver, which checks it at every interior-point iteration (Clarabel's termination
//! callback, [`crate::sdp::Model::solve_cancellable`]); Algorithm 1 (`design::trace_sdp`) hands
//! it to the conic solver. A cancelled run ends with
//! [`crate::design::Status::Cancelled`] (and the best feasible iterate so far) or with
//! [`crate::design::DesignError::Cancelled`] when there is nothing to return.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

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
}
