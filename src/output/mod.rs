//! Output: HDF5 (one writer) and the evolve result layout.

mod design_out;
mod evolve_out;
pub mod figures;
mod files;
mod h5;
mod horizon_out;
mod majorize_out;
mod network_out;
pub mod plot;
mod region_out;
mod simulate_out;
mod stability_out;
mod thresholds_out;
mod vector_out;

pub use design_out::{print_design, write_design};
pub use evolve_out::{print_evolve_table, write_evolve};
pub use files::{install_signal_cleanup, OutputSet};
pub use h5::{H5Writer, Item, ItemValue};
pub(crate) use horizon_out::{num, table_rows};
pub use horizon_out::{print_horizon, write_horizon};
pub use majorize_out::{print_majorize_table, write_majorize};
pub use network_out::write_joint;
pub use region_out::{print_region, write_region};
pub use simulate_out::{print_simulate, write_simulate};
pub use stability_out::{print_stability, write_stability};
pub use thresholds_out::{print_thresholds_table, write_thresholds, write_thresholds_csv};
pub use vector_out::{print_vector, write_vector};
