//! Batch sweeps on servers and clusters: `etde batch` runs the points of a
//! sweep file (a base job, axes over dotted job keys) in parallel, in
//! shards (`--shard i/n`, Slurm array tasks), into a folder of atomic part
//! files that a rerun resumes from; `etde merge` stacks the results along
//! the sweep's dimensions into one self-describing HDF5 file. Design notes:
//! `src/batch/README.md`.

pub mod merge;
pub mod point;
pub mod run;
pub mod shard;
pub mod slurm;
pub mod store;
pub mod sweep;

pub use merge::{merge, MergeReport};
pub use run::{run_batch, validate_points, BatchOutcome, BatchParams, Checked, Stop};
pub(crate) use run::{EXIT_SOME_FAILED, EXIT_STOPPED};
pub use shard::Shard;
pub use sweep::{BatchCommand, Point, Sweep};
