//! One replication: the scalar or the order-n period loop, by the plan's
//! loops.

use super::{AttemptTables, ReplicationOut, RunPlan};
use etde_kernels::rng::BatchStream;

/// Run one replication with its own stream.
pub fn run(plan: &RunPlan<'_>, rng: &mut BatchStream) -> ReplicationOut {
    let tables = AttemptTables::new(plan.persistence, plan.nodes.len());
    let plan = &RunPlan { tables, ..plan.clone() };
    if plan.nodes.iter().all(|n| n.n == 1 && n.m == 1) {
        super::scalar::run_scalar(plan, rng)
    } else {
        super::vector::run_vector(plan, rng)
    }
}
