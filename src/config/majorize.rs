//! `[majorize]`: the radius grid of `etde majorize`.

use super::job::JobFile;
use super::range::{int_in, number_in};
use crate::error::EtdeError;
use crate::model::majorization::MajorizeParams;

/// The `[majorize]` settings of a job (defaults: [`MajorizeParams::default`]).
pub fn majorize_params(job: &JobFile) -> Result<MajorizeParams, EtdeError> {
    let mut p = MajorizeParams::default();
    if let Some(m) = &job.majorize {
        if let Some(v) = m.radius_points {
            p.radius_points = int_in("majorize.radius_points", v, 3, 100_000)?;
        }
        if let Some(v) = m.radius_sigmas {
            p.radius_sigmas = number_in("majorize.radius_sigmas", v, 1.0, 40.0, false)?;
        }
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radius_settings_are_checked_and_defaulted() {
        let job = |t: &str| super::super::parse(t).expect("a job");
        assert_eq!(majorize_params(&job("")).ok(), Some(MajorizeParams::default()));
        let p = majorize_params(&job("[majorize]\nradius_points = 8\n")).expect("valid");
        assert_eq!(p.radius_points, 8);
        let e = majorize_params(&job("[majorize]\nradius_points = 2\n")).expect_err("too few").to_string();
        assert!(e.contains("majorize.radius_points") && e.contains("3..=100000"), "{e}");
        let e =
            majorize_params(&job("[majorize]\nradius_sigmas = 50.0\n")).expect_err("too wide").to_string();
        assert!(e.contains("majorize.radius_sigmas") && e.contains("[1, 40]"), "{e}");
    }
}
