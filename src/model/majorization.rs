//! CDF majorization of each `φ_d` against its Gaussian bound `N(0, P̂_d)`
//! (the paper's Definition of majorization, Lemma 3).
//!
//! For each `d`, on radii `r_k = k·c√P̂_d/(R−1)`, `F_d(r) = ∫_{|x|≤r} φ_d*`
//! (of the symmetric decreasing rearrangement `φ_d*`) is compared with
//! `F̂_d(r) = erf(r/√(2P̂_d))`. When `φ_d` is symmetric and non-increasing
//! in `|x|` (checked on an 8× spectrally upsampled grid) `φ_d* = φ_d` and
//! `F_d` comes from the closed-form integral of the spectral interpolant;
//! otherwise from the level sets of the upsampled samples
//! (`etde_kernels::rearrange`), which is second-order accurate.

use crate::engine::scalar::{central_mass, upsample, Density1};
use crate::error::EtdeError;
use etde_kernels::{normal, rearrange};

/// Settings of the comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MajorizeParams {
    /// Radius points per `d` (including `r = 0`).
    pub radius_points: usize,
    /// The radius grid reaches `radius_sigmas·√P̂_d`.
    pub radius_sigmas: f64,
    /// Upsampling factor for the shape check and numerical rearrangement.
    pub upsample: usize,
}

impl Default for MajorizeParams {
    fn default() -> Self {
        Self { radius_points: 201, radius_sigmas: 6.0, upsample: 8 }
    }
}

/// The comparison for one `d`.
#[derive(Debug, Clone, PartialEq)]
pub struct MajorizationRow {
    /// Radii.
    pub radius: Vec<f64>,
    /// `F_d(r)` of the rearranged density.
    pub cdf: Vec<f64>,
    /// `F̂_d(r)` of `N(0, P̂_d)`.
    pub cdf_bound: Vec<f64>,
    /// `min_{r > 0} (F_d − F̂_d)` over the radius grid.
    pub margin: f64,
    /// Where the minimum is.
    pub margin_radius: f64,
    /// Whether `F_d ≥ F̂_d − tol` everywhere, `tol` the CDF error estimate.
    pub holds: bool,
    /// Whether `φ_d` needed a numerical rearrangement (not symmetric
    /// non-increasing).
    pub rearranged_numerically: bool,
}

/// Whether grid samples are symmetric and non-increasing in `|x|`.
pub(crate) fn is_symmetric_decreasing(values: &[f64], rel_tol: f64) -> bool {
    let n = values.len();
    let c = n / 2;
    let peak = crate::reduce::max_nan(values.iter().copied());
    let tol = rel_tol * peak;
    (1..c).all(|j| {
        (values[c + j] - values[c - j]).abs() <= tol
            && values[c + j] <= values[c + j - 1] + tol
            && values[c - j] <= values[c - j + 1] + tol
    })
}

/// Compare two CDFs on the same radii: `(margin, where, holds)`, with the
/// margin taken over `r > 0`. A NaN anywhere (or no radius `r > 0`) gives a
/// NaN margin and `holds = false`: nothing undetermined reads as holding.
pub fn compare(radius: &[f64], cdf: &[f64], cdf_bound: &[f64], tol: f64) -> (f64, f64, bool) {
    let mut margin = f64::INFINITY;
    let mut at = f64::NAN;
    for ((&r, &f), &g) in radius.iter().zip(cdf).zip(cdf_bound).skip(1) {
        let m = f - g;
        if m.is_nan() {
            return (f64::NAN, r, false);
        }
        if m < margin {
            margin = m;
            at = r;
        }
    }
    if margin.is_infinite() || tol.is_nan() {
        return (f64::NAN, at, false);
    }
    (margin, at, margin >= -tol)
}

/// The radius grid of the check: `0..c√P̂_d`, stopping at `cap` (the
/// resolved radius of windowed long-horizon densities, whose rearranged CDF
/// is then a lower bound of the true one: the taper only lowers a density).
pub(crate) fn radius_grid(p_hat: f64, cap: f64, params: &MajorizeParams) -> Result<Vec<f64>, EtdeError> {
    let rmax = (params.radius_sigmas * p_hat.sqrt()).min(cap);
    if !(rmax.is_finite() && rmax > 0.0) {
        return Err(EtdeError::Numerics(format!(
            "the radius grid of the majorization check is not finite (variance bound {p_hat:e})"
        )));
    }
    let k = params.radius_points.max(2);
    Ok((0..k).map(|i| rmax * i as f64 / (k - 1) as f64).collect())
}

/// Compare `φ_d` (variance bound `p_hat`) with `N(0, p_hat)`.
pub fn majorize_density(
    den: &Density1,
    p_hat: f64,
    params: &MajorizeParams,
    tol: f64,
) -> Result<MajorizationRow, EtdeError> {
    let radius = radius_grid(p_hat, den.resolved.unwrap_or(f64::INFINITY), params)?;
    majorize_density_at(den, p_hat, params, tol, radius)
}

/// As [`majorize_density`] on given radii.
pub(crate) fn majorize_density_at(
    den: &Density1,
    p_hat: f64,
    params: &MajorizeParams,
    tol: f64,
    radius: Vec<f64>,
) -> Result<MajorizationRow, EtdeError> {
    let (fine, fine_values) = upsample(den, params.upsample)?;
    let shape_ok = is_symmetric_decreasing(&fine_values, crate::tolerances::MAJORIZE_SHAPE_TOL);
    let cdf = if shape_ok {
        central_mass(den, &radius)?
    } else {
        rearrange::rearranged_cdf(&fine_values, fine.h(), &radius)
    };
    let cdf: Vec<f64> = cdf.into_iter().map(|v| v.clamp(0.0, 1.0)).collect();
    let cdf_bound: Vec<f64> = radius.iter().map(|&r| normal::central_mass(r, p_hat)).collect();
    let (margin, margin_radius, holds) = compare(&radius, &cdf, &cdf_bound, tol);
    Ok(MajorizationRow {
        radius,
        cdf,
        cdf_bound,
        margin,
        margin_radius,
        holds,
        rearranged_numerically: !shape_ok,
    })
}
