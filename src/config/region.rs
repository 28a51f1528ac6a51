//! Validation of a job for `etde region`.

use super::evolve::scalar_plant;
use super::job::JobFile;
use super::network::{network, NetworkRules};
use super::numerics::max_memory;
use super::numerics::numerics;
use super::range::{finite, int_or};
use crate::error::{invalid, EtdeError};
use crate::model::network::{Csma, NetworkModel};
use crate::model::region::coupled::CoupledRegion;
use crate::model::region::RegionProblem;

fn range(key: &str, v: Option<&Vec<f64>>, default: [f64; 2]) -> Result<[f64; 2], EtdeError> {
    let r = match v {
        None => return Ok(default),
        Some(r) => r,
    };
    if r.len() != 2 || !r.iter().all(|x| x.is_finite()) || !(0.0 < r[0] && r[0] <= r[1] && r[1] <= 1.0) {
        return Err(invalid(key, format!("{r:?}"), "[min, max] with 0 < min <= max <= 1"));
    }
    Ok([r[0], r[1]])
}

fn linspace(r: [f64; 2], n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![r[0]];
    }
    (0..n).map(|k| r[0] + (r[1] - r[0]) * k as f64 / (n - 1) as f64).collect()
}

/// Validate a parsed job for `region`.
pub fn region_job(job: &JobFile) -> Result<RegionProblem, EtdeError> {
    if job.systems.is_some() {
        return Err(EtdeError::Unsupported(
            "[[systems]] in `region`: the sweep is for M identical loops; compare plants with region.compare_a".into(),
        ));
    }
    for (k, present) in [("policy", job.policy.is_some()), ("thresholds", job.thresholds.is_some())] {
        if present {
            return Err(invalid(
                k,
                crate::error::GIVEN,
                "not used by `region` (it sweeps the constant policy's p_event); remove it",
            ));
        }
    }
    let system = job.system.as_ref().ok_or_else(|| EtdeError::Missing {
        key: "system".into(),
        why: "`region` needs the plant: [system] with A and noise_cov".into(),
    })?;
    let (a, noise_var) = scalar_plant(system, "system")?;
    let net = network(job.network.as_ref(), &NetworkRules::REGION, None)?;
    let attempts = net.attempts;
    let (Csma { model, .. }, nodes) = net.into_csma()?;
    let spec = job.region.clone().unwrap_or_default();
    let coupled = coupled_region(job, &spec, model, noise_var)?;
    // Each point of the coupled model is a fixed point of evolutions, not
    // a closed form: a coarser default grid.
    let points = if coupled.is_some() { COUPLED_POINTS } else { 101 };
    let p = int_or(spec.p_event_points, "region.p_event_points", 1, 100_000, points)?;
    let q = int_or(spec.persistence_points, "region.persistence_points", 1, 100_000, points)?;
    // P × Q cells of seven float arrays each, plus the compared masks, held
    // in memory and written: checked before anything is allocated.
    let plants = 1.0 + spec.compare_a.as_ref().map_or(0, |v| v.len()) as f64;
    // The coupled model adds per plant lambda*, its model error, the failed
    // flag and the point's result (about 8 numbers), and two more maps.
    let planes = 7.0 + 2.0 * plants + if coupled.is_some() { 8.0 * plants + 2.0 } else { 0.0 };
    let bytes = 8.0 * planes * p as f64 * q as f64;
    crate::limits::check_memory(
        "region.p_event_points",
        format!("{p} (x persistence_points {q})"),
        bytes,
        max_memory(job)?,
    )?;
    let pr = range("region.p_event_range", spec.p_event_range.as_ref(), [0.01, 1.0])?;
    let qr = range("region.persistence_range", spec.persistence_range.as_ref(), [0.01, 1.0])?;
    let mut rho = vec![a.abs()];
    for (i, &x) in spec.compare_a.iter().flatten().enumerate() {
        rho.push(finite(&format!("region.compare_a.{}", i + 1), x)?.abs());
    }
    Ok(RegionProblem {
        p_event: linspace(pr, p),
        persistence: linspace(qr, q),
        nodes,
        attempts,
        model,
        rho,
        coupled,
    })
}

/// Points along each axis by default under the coupled model.
const COUPLED_POINTS: usize = 11;

/// The coupled model's inputs: `region.delays` (only read under it) and
/// the numerics.
fn coupled_region(
    job: &JobFile,
    spec: &crate::config::job::RegionSpec,
    model: NetworkModel,
    noise_var: f64,
) -> Result<Option<CoupledRegion>, EtdeError> {
    if model != NetworkModel::Coupled {
        if let Some(d) = spec.delays {
            return Err(invalid(
                "region.delays",
                d,
                "only read under network.model = \"coupled\" (Bianchi's and the exact model's maps are closed \
                 forms with no horizon); remove it",
            ));
        }
        return Ok(None);
    }
    let params = numerics(job)?;
    let delays = int_or(spec.delays, "region.delays", 1, params.max_delays as i64, 12)?;
    Ok(Some(CoupledRegion { noise_var, delays, params }))
}
