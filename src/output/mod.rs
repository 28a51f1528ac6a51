//! Output: the one HDF5 sink ([`H5Writer`], file or memory) and its
//! reader, the schema of every dataset ([`schema`]), each command's layout
//! (`*_out.rs`), figures, and the one temp-then-rename path ([`files`]).
//! Design notes: `src/output/README.md`.

mod coupled_out;
mod design_out;
mod dims;
mod dimscale;
mod evolve_out;
pub mod figures;
pub mod files;
mod h5;
mod h5_common;
mod h5_file;
mod h5_read;
mod h5_tree;
mod horizon_out;
mod majorize_out;
mod network_out;
pub mod plot;
mod rate_out;
mod region_out;
pub mod schema;
mod simulate_out;
mod stability_out;
mod threshold_design_out;
mod thresholds_in;
mod thresholds_out;
mod vector_out;

pub use coupled_out::Role as CoupledRole;
pub(crate) use design_out::{print_design, write_design};
pub(crate) use dims::dims_in;
pub(crate) use evolve_out::{print_evolve_table, write_evolve};
pub(crate) use files::install_signal_cleanup;
pub use files::{OutputSet, TempFile, TempStyle};
pub use h5::{H5Writer, Item, ItemValue};
pub use h5_common::{Stored, Values};
pub use h5_read::H5Reader;
pub use h5_tree::{Attr, Data, Node, Tree};
pub(crate) use horizon_out::{num, table_rows};
pub(crate) use horizon_out::{print_horizon, write_horizon};
pub(crate) use majorize_out::{print_majorize_table, write_majorize};
pub(crate) use network_out::write_joint;
pub(crate) use rate_out::{print_rate, rate_figure, write_rate, write_rate_csv};
pub(crate) use region_out::{print_region, write_region};
pub(crate) use simulate_out::{print_simulate, write_simulate};
pub(crate) use stability_out::{print_stability, write_stability};
pub(crate) use threshold_design_out::{
    print_threshold_design, threshold_design_figure, write_threshold_design,
};
pub(crate) use thresholds_in::read_thresholds_file;
pub(crate) use thresholds_out::{print_thresholds_table, write_thresholds, write_thresholds_csv};
pub(crate) use vector_out::{print_vector, write_vector};
