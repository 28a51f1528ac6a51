//! HDF5 and stdout of `etde majorize`.

use super::{write_evolve, H5Writer};
use crate::error::EtdeError;
use crate::runs::MajorizeOutput;
use std::io::Write;

/// The evolve layout plus `/majorization/…` (under `/loop_k/` for `[[systems]]`).
pub(crate) fn write_majorize(w: &H5Writer, out: &MajorizeOutput) -> Result<(), EtdeError> {
    write_evolve(w, &out.evolve)?;
    for (k, rows) in out.rows.iter().enumerate() {
        let p = if out.evolve.job.heterogeneous { format!("/loop_{}", k + 1) } else { String::new() };
        let nd = rows.len();
        let nr = rows.first().map(|r| r.radius.len()).unwrap_or(0);
        let flat = |f: &dyn Fn(&crate::model::majorization::MajorizationRow) -> &Vec<f64>| -> Vec<f64> {
            rows.iter().flat_map(|r| f(r).iter().copied()).collect()
        };
        let g = format!("{p}/majorization");
        w.f64_2d(
            &format!("{g}/radius"),
            &flat(&|r| &r.radius),
            nd,
            nr,
            "state",
            "radius grid per d (d = 0..D rows), 0..c sqrt(P_hat_d), stopping at evolution/resolved_radius for the windowed densities of long horizons",
        )?;
        w.f64_2d(
            &format!("{g}/cdf"),
            &flat(&|r| &r.cdf),
            nd,
            nr,
            "1",
            "F_d(r) = mass of the symmetric decreasing rearrangement of phi_d within |x| <= r; d = 0..D rows",
        )?;
        w.f64_2d(
            &format!("{g}/cdf_bound"),
            &flat(&|r| &r.cdf_bound),
            nd,
            nr,
            "1",
            "F_hat_d(r) = P(|x| <= r), x ~ N(0, P_hat_d); d = 0..D rows",
        )?;
        let holds: Vec<u8> = rows.iter().map(|r| u8::from(r.holds)).collect();
        w.u8_1d(
            &format!("{g}/holds"),
            &holds,
            "1",
            "1 if F_d >= F_hat_d - error estimate at every radius (phi_d majorizes phi_hat_d); d = 0..D",
        )?;
        let margin: Vec<f64> = rows.iter().map(|r| r.margin).collect();
        w.f64_1d(&format!("{g}/margin"), &margin, "1", "min over r > 0 of F_d(r) - F_hat_d(r); d = 0..D")?;
        let at: Vec<f64> = rows.iter().map(|r| r.margin_radius).collect();
        w.f64_1d(&format!("{g}/margin_radius"), &at, "state", "radius of the smallest margin; d = 0..D")?;
        w.f64_1d(
            &format!("{g}/cdf_error_estimate"),
            &out.cdf_error[k],
            "1",
            "max |F_d(base) - F_d(refined run)| over the radii; d = 0..D",
        )?;
        let num: Vec<u8> = rows.iter().map(|r| u8::from(r.rearranged_numerically)).collect();
        w.u8_1d(
            &format!("{g}/rearranged_numerically"),
            &num,
            "1",
            "1 if phi_d was not symmetric non-increasing and was rearranged from level sets (second order); d = 0..D",
        )?;
    }
    Ok(())
}

/// The stdout table.
pub(crate) fn print_majorize_table(out: &MajorizeOutput, mut to: impl Write) -> std::io::Result<()> {
    super::print_evolve_table(&out.evolve, &mut to)?;
    for (k, rows) in out.rows.iter().enumerate() {
        if out.evolve.job.heterogeneous {
            writeln!(to, "loop {}:", k + 1)?;
        }
        writeln!(to, "majorization of phi_d by N(0, P_hat_d) (min over r of F_d - F_hat_d):")?;
        writeln!(
            to,
            "{:>3} {:>14} {:>12} {:>10} {:>8} {:>12}",
            "d", "margin", "at r", "cdf +-", "holds", "rearranged"
        )?;
        for (d, r) in rows.iter().enumerate() {
            writeln!(
                to,
                "{:>3} {:>14.6e} {:>12.6} {:>10.1e} {:>8} {:>12}",
                d,
                r.margin,
                r.margin_radius,
                out.cdf_error[k][d],
                if r.holds { "yes" } else { "NO" },
                if r.rearranged_numerically { "numerical" } else { "exact" }
            )?;
        }
    }
    Ok(())
}
