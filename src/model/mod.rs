//! The paper's model over the engines: trigger policies, the CSMA network
//! models (Bianchi and exact), the busy-channel fixed point and its joint
//! coupling with the density evolution, the stability conditions and
//! certificates, CDF majorization against the Gaussian bound, and the
//! constant-policy design region.

pub mod anderson;
pub mod certificate;
pub mod certified_variance;
pub mod coupled;
pub mod fixed_point;
pub mod joint;
pub mod majorization;
pub mod network;
pub mod policy;
pub mod rate;
pub mod region;
pub mod stability;
pub mod steady;
pub mod verdict;
