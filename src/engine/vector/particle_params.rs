//! The particle engine's settings (apart from the engine, so that a
//! request can name them without depending on it).

/// Tuning of the particle engine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleParams {
    /// Particles per replication.
    pub particles: usize,
    /// Independent replications (standard errors from their spread).
    pub replications: usize,
    /// Seed of the streams.
    pub seed: u64,
}

impl Default for ParticleParams {
    fn default() -> Self {
        Self { particles: 20_000, replications: 16, seed: 1 }
    }
}
