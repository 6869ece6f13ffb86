//! The adversary in action (paper, Section V-B, Figure 4): an eavesdropper who knows the
//! closed-loop matrix `A + B K` (but not the input `u`) and reads `y = C x + n(t)` runs a
//! Luenberger observer; how well it reconstructs `x` is what the designs of Problems 1 and 2
//! are meant to spoil.
//!
//! - [`place`]: pole placement, `F` with `eig(A - B F)` given (`u = -F x`, unlike the paper's
//!   `u = K x`) and the observer gain `L` with `eig(A - L C)` given (Kautsky–Nichols–Van Dooren
//!   with Tits–Yang pairs), plus Ackermann's formula as a cross-check;
//! - [`noise`]: the adversary's sensor noise (a seeded sum of sinusoids per sensor), a leaf
//!   module with its own [`NoiseError`];
//! - [`simulate`]: exact (first-order-hold) simulation of the plant and the observer, the
//!   running LQ cost and summary statistics of the estimation error; for a discrete-time plant
//!   the exact recursion `x_hat_{k+1} = (A + BK) x_hat_k + L (y_k - C x_hat_k)` on the sampled
//!   noise (observer poles inside the unit disc). It uses [`noise`] and [`place`]; neither uses
//!   it;
//! - [`experiment`]: the Figure 4 experiment (setup, one gain, the three-gain comparison) in
//!   both time domains.

pub mod experiment;
pub mod noise;
pub mod place;
pub mod simulate;

pub use noise::{NoiseError, NoiseSettings, SinusoidNoise};
pub use place::{
    PlaceError, PlaceSettings, Placement, ackermann, place, place_observer, place_observer_with,
    place_with,
};
pub use simulate::{
    AdversaryRun, Sampled, Scenario, SimulationError, SimulationSettings, Summary, Trajectory,
    draw_initial_state, simulate, simulate_adversary, simulate_adversary_sampled, simulate_sampled,
    simulate_sampled_with_noise, simulate_with_noise,
};
