//! One-dimensional root finding on a bracket, in one place: each solver
//! returns a [`Root`] (the estimate, the iterations spent, and why it
//! stopped, as data) and takes its stopping rule as a parameter, so that
//! every caller keeps its own iteration bit for bit.
//!
//! * [`bisect`]: bisection on a predicate (`true`: the root lies above).
//! * [`newton_bisect`]: a Newton step where it stays inside the bracket,
//!   bisection elsewhere.
//! * [`illinois`]: regula falsi that halves the stale end's value.
//! * [`brent`]: Brent's method (bisection-safeguarded inverse quadratic
//!   interpolation).

/// Why a root finder stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The stopping rule was met.
    Converged,
    /// The iteration budget ran out first (the estimate is the last one).
    MaxIters,
}

/// A root finder's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Root {
    /// The estimate.
    pub x: f64,
    /// Iterations done.
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// The function's value at `x` where the solver knows it (NaN
    /// otherwise).
    pub value: f64,
}

/// Stopping rule of [`bisect`]: at most `max_iters` halvings, fewer once
/// the bracket is at most `width` wide.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bisection {
    /// Bracket width at which to stop (0: only the iteration count).
    pub width: f64,
    /// Halvings at most.
    pub max_iters: usize,
}

/// Bisection of `[lo, hi]`: `above(mid)` says the root lies above `mid`.
/// Returns the bracket's midpoint.
pub fn bisect(mut lo: f64, mut hi: f64, mut above: impl FnMut(f64) -> bool, stop: Bisection) -> Root {
    let mut iterations = 0;
    while hi - lo > stop.width {
        if iterations == stop.max_iters {
            return Root {
                x: 0.5 * (lo + hi),
                iterations,
                termination: Termination::MaxIters,
                value: f64::NAN,
            };
        }
        let mid = 0.5 * (lo + hi);
        if above(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
        iterations += 1;
    }
    Root { x: 0.5 * (lo + hi), iterations, termination: Termination::Converged, value: f64::NAN }
}

/// Stopping rule of [`newton_bisect`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonStop {
    /// Stop at `x` once `|residual(x)| ≤ residual` (`None`: no such test).
    pub residual: Option<f64>,
    /// Stop at the next estimate once it moves by at most
    /// `step · max(x, step_floor)` (`step · x` without a floor).
    pub step: f64,
    /// See `step`.
    pub step_floor: Option<f64>,
    /// Or once the bracket is at most `width · hi` wide.
    pub width: f64,
    /// Iterations at most.
    pub max_iters: usize,
}

/// A safeguarded Newton iteration on `[lo, hi]` from `x0`: `f(x)` gives
/// the residual (positive: the root lies above `x`) and the Newton
/// estimate (NaN where there is none); the estimate is taken where it lies
/// strictly inside the bracket, the midpoint otherwise.
pub fn newton_bisect(
    mut lo: f64,
    mut hi: f64,
    x0: f64,
    mut f: impl FnMut(f64) -> (f64, f64),
    stop: NewtonStop,
) -> Root {
    let mut x = x0;
    for iterations in 0..stop.max_iters {
        let (residual, newton) = f(x);
        if stop.residual.is_some_and(|tol| residual.abs() <= tol) {
            return Root { x, iterations, termination: Termination::Converged, value: f64::NAN };
        }
        if residual > 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let next = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        let scale = stop.step_floor.map_or(x, |floor| x.max(floor));
        if (next - x).abs() <= stop.step * scale || hi - lo <= stop.width * hi {
            return Root {
                x: next,
                iterations: iterations + 1,
                termination: Termination::Converged,
                value: f64::NAN,
            };
        }
        x = next;
    }
    Root { x, iterations: stop.max_iters, termination: Termination::MaxIters, value: f64::NAN }
}

/// The Illinois iteration (regula falsi that halves the value at an end
/// kept twice) on the bracket `(xa, fa)`, `(xb, fb)` with values of
/// opposite signs: `f(x)` gives the value at `x` and whether `x` is close
/// enough (the caller's test). Stops at `x` when it is, when the value is
/// zero, or when the bracket is at most `width · x` wide; after
/// `max_iters` evaluations the estimate is the bracket's midpoint.
pub fn illinois<E>(
    (mut xa, mut fa): (f64, f64),
    (mut xb, mut fb): (f64, f64),
    mut f: impl FnMut(f64) -> Result<(f64, bool), E>,
    width: f64,
    max_iters: usize,
) -> Result<Root, E> {
    let mut side = 0;
    for iterations in 0..max_iters {
        let xc = if (fa - fb).abs() > 0.0 { xb - fb * (xb - xa) / (fb - fa) } else { 0.5 * (xa + xb) };
        let xc = if xc > xa.min(xb) && xc < xa.max(xb) { xc } else { 0.5 * (xa + xb) };
        let (fc, close) = f(xc)?;
        if close || fc == 0.0 || (xb - xa).abs() <= width * xc {
            return Ok(Root {
                x: xc,
                iterations: iterations + 1,
                termination: Termination::Converged,
                value: f64::NAN,
            });
        }
        if (fc > 0.0) == (fa > 0.0) {
            xa = xc;
            fa = fc;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        } else {
            xb = xc;
            fb = fc;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        }
    }
    Ok(Root {
        x: 0.5 * (xa + xb),
        iterations: max_iters,
        termination: Termination::MaxIters,
        value: f64::NAN,
    })
}

/// Brent's method on the bracket `(a, fa)`, `(b, fb)` (values of opposite
/// signs, `|fb|` the smaller is not required): stops once `|f(b)| ≤ tol`
/// or the bracket's half-width is within `2ε|b| + tol/2`, or after
/// `max_evals` evaluations of `f` (the value at the answer is
/// [`Root::value`]).
pub fn brent<E>(
    (mut a, mut fa): (f64, f64),
    (mut b, mut fb): (f64, f64),
    mut f: impl FnMut(f64) -> Result<f64, E>,
    tol: f64,
    max_evals: usize,
) -> Result<Root, E> {
    let (mut c, mut fc) = (a, fa);
    let (mut d, mut e) = (b - a, b - a);
    let mut evals = 0;
    loop {
        if fb.signum() == fc.signum() {
            (c, fc) = (a, fa);
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            (a, fa) = (b, fb);
            (b, fb) = (c, fc);
            (c, fc) = (a, fa);
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let xm = 0.5 * (c - b);
        if fb.abs() <= tol || xm.abs() <= tol1 {
            return Ok(Root { x: b, iterations: evals, termination: Termination::Converged, value: fb });
        }
        if evals >= max_evals {
            return Ok(Root { x: b, iterations: evals, termination: Termination::MaxIters, value: fb });
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if (a - c).abs() < f64::MIN_POSITIVE {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            }
            p = p.abs();
            if 2.0 * p < (3.0 * xm * q - (tol1 * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        (a, fa) = (b, fb);
        b += if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        fb = f(b)?;
        evals += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cubic(x: f64) -> f64 {
        x * x * x - 2.0 * x - 5.0 // root 2.0945514815423265
    }
    const ROOT: f64 = 2.094_551_481_542_326_5;

    #[test]
    fn bisection_stops_at_the_width_or_the_budget() {
        let r = bisect(2.0, 3.0, |x| cubic(x) < 0.0, Bisection { width: 1e-12, max_iters: 1000 });
        assert_eq!(r.termination, Termination::Converged);
        assert!((r.x - ROOT).abs() < 1e-12 && r.iterations == 40, "{r:?}");
        let r = bisect(2.0, 3.0, |x| cubic(x) < 0.0, Bisection { width: 0.0, max_iters: 5 });
        assert_eq!((r.termination, r.iterations), (Termination::MaxIters, 5));
        assert!((r.x - ROOT).abs() < 1.0 / 64.0);
    }

    #[test]
    fn newton_bisect_converges_and_reports_a_spent_budget() {
        let f = |x: f64| {
            let fx = -cubic(x); // positive below the root
            (fx, x + fx / (3.0 * x * x - 2.0))
        };
        let stop =
            NewtonStop { residual: Some(1e-14), step: 1e-16, step_floor: None, width: 1e-15, max_iters: 50 };
        let r = newton_bisect(2.0, 3.0, 2.9, f, stop);
        assert_eq!(r.termination, Termination::Converged);
        assert!((r.x - ROOT).abs() < 1e-14 && r.iterations < 10, "{r:?}");
        let r = newton_bisect(2.0, 3.0, 2.9, f, NewtonStop { max_iters: 1, ..stop });
        assert_eq!(r.termination, Termination::MaxIters);
    }

    #[test]
    fn illinois_and_brent_find_the_root() {
        let r = illinois::<()>((2.0, cubic(2.0)), (3.0, cubic(3.0)), |x| Ok((cubic(x), false)), 1e-15, 100)
            .unwrap_or_else(|()| unreachable!());
        assert_eq!(r.termination, Termination::Converged);
        assert!((r.x - ROOT).abs() < 1e-13, "{r:?}");
        let r = brent::<()>((2.0, cubic(2.0)), (3.0, cubic(3.0)), |x| Ok(cubic(x)), 1e-14, 100)
            .unwrap_or_else(|()| unreachable!());
        assert_eq!(r.termination, Termination::Converged);
        assert!((r.x - ROOT).abs() < 1e-13 && r.value.abs() < 1e-13, "{r:?}");
        let r = brent::<()>((2.0, cubic(2.0)), (3.0, cubic(3.0)), |x| Ok(cubic(x)), 1e-14, 1)
            .unwrap_or_else(|()| unreachable!());
        assert_eq!((r.termination, r.iterations), (Termination::MaxIters, 1));
    }
}
