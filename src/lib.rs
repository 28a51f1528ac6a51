//! # etde — event-triggered density evolution
//!
//! Control loops share a p-persistent CSMA network; each sensor sends when
//! its prediction error leaves a ball of radius `Δ_d`, where `d` is the
//! number of periods since the last delivered packet. etde propagates the
//! predicted-error density `φ_d` through the non-event / event / idle
//! states, with error estimates, and writes self-describing HDF5.
//!
//! ## Conventions
//!
//! * `d` = periods since the last delivery. `φ_0 = N(0, Σw)` is the
//!   predicted error one period after a delivery; arrays indexed by `d`
//!   hold `d = 0..=D` (densities, variances, `π(I,d)`) or `d = 1..=D`
//!   (thresholds `Δ_d`, event probabilities `p_γ,d`), as each field says.
//! * The event at delay `d` is `|x̃| > Δ_d` with `x̃ ~ φ_{d−1}`
//!   (the mass *outside* the ball: the paper's threshold recipe in §4
//!   writes the mass inside, `∫_{|x|≤Δ_d} φ = p_γ`, which is the
//!   complement).
//! * `s` is the probability that an event is delivered within its period;
//!   with a fixed busy probability `p` and persistence `pα`, `s = pα(1 − p)`.
//! * Densities have unit mass; units are those of the plant state (`x` in
//!   "state", densities in "1/state", variances in "state²").
//! * Fourier transforms are `F(ν) = ∫ f(x) e^{−iνx} dx`.
//!
//! ## Layout
//!
//! Layers, lowest first (a module uses only its own layer and those below;
//! `ARCHITECTURE.md` draws them and `tests/architecture.rs` checks them):
//!
//! 0. [`error`], [`tolerances`], [`par`], [`progress`], [`reduce`], [`limits`]
//!    (numerical primitives: the `etde-kernels` crate);
//! 1. [`engine`]: the density-evolution engines (scalar, order n) and the
//!    idle-state chain;
//! 2. [`model`]: policies, network models, the fixed point, stability,
//!    certificates, majorization, the design region;
//! 3. [`simulate`]: the Monte Carlo of the real network;
//! 4. [`config`]: job files → validated jobs;
//! 5. [`runs`]: one run per command, validated job → output type;
//! 6. [`design`]: joint design;
//! 7. [`output`]: HDF5, tables, figures, temporary-then-rename outputs;
//! 8. [`commands`]: the command registry the CLI, batch and library share;
//! 9. [`batch`]: sweeps, shards, merge, Slurm;
//! 10. [`cli`]: the command line.

pub mod batch;
pub mod cli;
pub mod commands;
pub mod config;
pub mod design;
pub mod engine;
pub mod error;
pub mod limits;
pub mod model;
pub mod output;
pub mod par;
pub mod progress;
pub mod reduce;
pub mod runs;
pub mod simulate;
pub mod tolerances;

pub use error::EtdeError;
