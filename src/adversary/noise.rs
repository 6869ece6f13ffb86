//! The adversary's sensor noise (Section V-B): "deterministic noise composed of 5 sinusoids,
//! with frequencies between 0 and 1/(2 pi) and magnitudes equal to 0.01", on every sensor.
//!
//! Interpretation: sensor `i` reads `n_i(t) = sum_k magnitude * sin(2 pi f_ik t + phi_ik)`,
//! with the frequencies `f_ik` in cycles per unit time drawn uniformly from `(0, max_freq_hz]`
//! (so the angular frequencies `2 pi f` lie in `(0, 1]` rad per unit time for the paper's
//! `1/(2 pi)`) and the phases `phi_ik` uniformly from `[0, 2 pi)`. "Magnitude" is read as the
//! amplitude of each sinusoid. The draws come from `ChaCha8Rng::seed_from_u64(seed)`, sensor by
//! sensor, each sinusoid drawing its frequency and then its phase, so a seed fixes the noise on
//! every platform.

use crate::Vector;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Errors of the noise model (a leaf: the simulation layer turns them into its own
/// [`super::SimulationError::InvalidSetting`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NoiseError {
    /// A noise parameter is out of range.
    #[error("invalid setting {what} = {value}")]
    InvalidSetting {
        /// Which parameter.
        what: &'static str,
        /// Its value.
        value: f64,
    },
}

/// Parameters of the sum-of-sinusoids noise; the default is the paper's (5 sinusoids,
/// frequencies up to `1/(2 pi)`, amplitude 0.01).
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseSettings {
    /// Sinusoids per sensor.
    pub count: usize,
    /// Largest frequency, in cycles per unit time.
    pub max_freq_hz: f64,
    /// Amplitude of each sinusoid.
    pub magnitude: f64,
}

impl Default for NoiseSettings {
    fn default() -> Self {
        Self {
            count: 5,
            max_freq_hz: 1.0 / (2.0 * PI),
            magnitude: 0.01,
        }
    }
}

/// A deterministic sum of sinusoids on each of `p` sensors.
#[derive(Debug, Clone, PartialEq)]
pub struct SinusoidNoise {
    /// `frequencies[i][k]`, cycles per unit time.
    frequencies: Vec<Vec<f64>>,
    /// `phases[i][k]`, radians.
    phases: Vec<Vec<f64>>,
    magnitude: f64,
}

impl SinusoidNoise {
    /// Draw `count` sinusoids per sensor for `p` sensors (see the module docs for the law).
    ///
    /// Fails when `max_freq_hz` is not positive and finite or `magnitude` is not finite.
    pub fn new(
        p: usize,
        count: usize,
        max_freq_hz: f64,
        magnitude: f64,
        seed: u64,
    ) -> Result<Self, NoiseError> {
        let valid = |what, value, ok: bool| {
            ok.then_some(())
                .ok_or(NoiseError::InvalidSetting { what, value })
        };
        valid(
            "noise max_freq_hz",
            max_freq_hz,
            max_freq_hz.is_finite() && max_freq_hz > 0.0,
        )?;
        valid("noise magnitude", magnitude, magnitude.is_finite())?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut frequencies = Vec::with_capacity(p);
        let mut phases = Vec::with_capacity(p);
        for _ in 0..p {
            let mut f = Vec::with_capacity(count);
            let mut ph = Vec::with_capacity(count);
            for _ in 0..count {
                // random() is uniform on [0, 1): 1 - u is uniform on (0, 1].
                let u: f64 = rng.random();
                f.push((1.0 - u) * max_freq_hz);
                let v: f64 = rng.random();
                ph.push(2.0 * PI * v);
            }
            frequencies.push(f);
            phases.push(ph);
        }
        Ok(Self {
            frequencies,
            phases,
            magnitude,
        })
    }

    /// [`SinusoidNoise::new`] from [`NoiseSettings`].
    pub fn from_settings(
        p: usize,
        settings: &NoiseSettings,
        seed: u64,
    ) -> Result<Self, NoiseError> {
        Self::new(
            p,
            settings.count,
            settings.max_freq_hz,
            settings.magnitude,
            seed,
        )
    }

    /// Number of sensors.
    pub fn sensors(&self) -> usize {
        self.frequencies.len()
    }

    /// `frequencies()[i][k]`: frequency (cycles per unit time) of sinusoid `k` on sensor `i`.
    pub fn frequencies(&self) -> &[Vec<f64>] {
        &self.frequencies
    }

    /// `phases()[i][k]`: phase (radians) of sinusoid `k` on sensor `i`.
    pub fn phases(&self) -> &[Vec<f64>] {
        &self.phases
    }

    /// Amplitude of each sinusoid.
    pub fn magnitude(&self) -> f64 {
        self.magnitude
    }

    /// The noise vector `n(t)` (one entry per sensor).
    pub fn eval(&self, t: f64) -> Vector {
        Vector::from_iterator(
            self.sensors(),
            self.frequencies.iter().zip(&self.phases).map(|(f, ph)| {
                f.iter()
                    .zip(ph)
                    .map(|(&fk, &pk)| self.magnitude * (2.0 * PI * fk * t + pk).sin())
                    .sum::<f64>()
            }),
        )
    }
}
