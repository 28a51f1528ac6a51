//! The density-evolution engines: the scalar engine on FFT grids
//! ([`scalar`]), the order-n engines ([`vector`]: Gaussian mixture +
//! quadrature, grids, particles) and the idle-state chain π(I,d) they
//! share ([`markov`]). Engines know nothing of job files, networks or
//! output: they take numbers and parameter structs and return results with
//! their error estimates.

pub mod markov;
pub mod scalar;
mod schedule;
pub mod vector;

pub use schedule::{Horizon, Schedule};
