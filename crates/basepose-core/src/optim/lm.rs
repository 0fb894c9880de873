//! The one Levenberg-Marquardt loop of the crate (`lm_minimise`, Marquardt 1963 with
//! Nielsen's damping schedule) on any fixed-size `LeastSquares` problem, its options and
//! why it stopped. The single-view refinement, the fused base pose and the hand-eye
//! refinement implement the trait; the multi-view calibration reuses `Damping`.

use nalgebra::{Cholesky, SMatrix, SVector};

use super::loss::RobustLoss;
use crate::error::{check_positive, Error, Result};

/// Iterations a start runs before it may be merged into a known minimum.
pub(crate) const MERGE_AFTER_ITERATIONS: usize = 2;
/// Iterations a start runs before it is pruned when its cost is still far above the best
/// minimum. One suffices: with two, or with a Gauss-Newton bound on the reachable cost
/// after one, the 500-trial accuracy tests and the stress tests give the same minima.
pub(crate) const PRUNE_AFTER_ITERATIONS: usize = 1;

/// Damping above which LM gives up looking for a decrease.
pub(crate) const MAX_DAMPING: f64 = 1e16;

/// The Levenberg-Marquardt damping schedule of Nielsen (1999), shared by the fixed-size
/// solver here and the multi-view one in `calibrate`: after an accepted step with gain
/// ratio ρ, `λ ← λ · max(1 − (2ρ − 1)³, 1/3)` and `ν ← 2`; after a rejected one (or a
/// failed factorisation), `λ ← λ · ν` and `ν ← 2ν`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Damping {
    /// The current λ.
    pub(crate) lambda: f64,
    pub(crate) nu: f64,
}

impl Damping {
    pub(crate) fn new(initial: f64) -> Self {
        Self {
            lambda: initial,
            nu: 2.0,
        }
    }

    /// After an accepted step with gain ratio `rho`.
    pub(crate) fn accept(&mut self, rho: f64) {
        self.lambda *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
        self.nu = 2.0;
    }

    /// After a rejected step; false once λ passes [`MAX_DAMPING`] (no decrease to find).
    pub(crate) fn reject(&mut self) -> bool {
        self.lambda *= self.nu;
        self.nu *= 2.0;
        self.lambda <= MAX_DAMPING
    }
}

/// Options of the Levenberg-Marquardt refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct LmOptions {
    /// Maximum number of iterations (each solves the normal equations at least once).
    pub max_iterations: usize,
    /// Stop when an accepted step lowers the cost by less than this fraction.
    pub cost_tolerance: f64,
    /// Stop when every step component is below this times (|parameter| + 1).
    pub step_tolerance: f64,
    /// Stop when every gradient component is below this times ‖J column‖·‖r‖ (the cosine
    /// between the residual and each Jacobian column, as MINPACK's gtol).
    pub gradient_tolerance: f64,
    /// The initial damping λ (relative to the diagonal of JᵀJ).
    pub initial_damping: f64,
    /// The loss on each point's reprojection distance.
    pub loss: RobustLoss,
}

crate::builder::with_methods!(LmOptions {
    with_max_iterations => max_iterations: usize,
    with_cost_tolerance => cost_tolerance: f64,
    with_step_tolerance => step_tolerance: f64,
    with_gradient_tolerance => gradient_tolerance: f64,
    with_initial_damping => initial_damping: f64,
    with_loss => loss: RobustLoss,
});

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_iterations: 500,
            cost_tolerance: 1e-10,
            step_tolerance: 1e-12,
            gradient_tolerance: 1e-10,
            initial_damping: 1e-4,
            loss: RobustLoss::None,
        }
    }
}

impl LmOptions {
    pub(crate) fn validate(&self) -> Result<()> {
        if self.max_iterations == 0 {
            return Err(Error::InvalidValue {
                argument: "lm.max_iterations",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        for (argument, value) in [
            ("lm.cost_tolerance", self.cost_tolerance),
            ("lm.step_tolerance", self.step_tolerance),
            ("lm.gradient_tolerance", self.gradient_tolerance),
        ] {
            if !value.is_finite() || value < 0.0 {
                return Err(Error::InvalidValue {
                    argument,
                    value,
                    reason: "must be finite and >= 0",
                });
            }
        }
        check_positive("lm.initial_damping", self.initial_damping)?;
        match self.loss {
            RobustLoss::None => Ok(()),
            RobustLoss::Huber { scale_px } | RobustLoss::Cauchy { scale_px } => {
                check_positive("lm.loss.scale_px", scale_px)
            }
        }
    }
}

/// Why the refinement stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum StopReason {
    /// The relative cost decrease fell below `cost_tolerance` (or the cost reached zero).
    CostConverged,
    /// The step fell below `step_tolerance`.
    StepConverged,
    /// The gradient fell below `gradient_tolerance`.
    GradientConverged,
    /// No damping found a decrease: a minimum to working precision.
    NoFurtherDecrease,
    /// `max_iterations` was reached: not converged.
    MaxIterations,
}

impl StopReason {
    /// Whether the reason counts as convergence.
    pub fn converged(&self) -> bool {
        !matches!(self, StopReason::MaxIterations)
    }
    /// A short name for reports.
    pub fn name(&self) -> &'static str {
        match self {
            StopReason::CostConverged => "cost converged",
            StopReason::StepConverged => "step converged",
            StopReason::GradientConverged => "gradient converged",
            StopReason::NoFurtherDecrease => "no further decrease",
            StopReason::MaxIterations => "maximum iterations reached",
        }
    }
}

/// The outcome of one LM run.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LmCore {
    /// Iterations taken.
    pub(crate) iterations: usize,
    /// Cost at the start.
    pub(crate) initial_cost: f64,
    /// Cost at the end.
    pub(crate) final_cost: f64,
    /// Why it stopped.
    pub(crate) stop: StopReason,
    /// The run was stopped early, not at a minimum: on its way into the basin of an
    /// already converged minimum, or pruned as far above the best one.
    pub(crate) merged: bool,
}

/// A least-squares problem on `P` parameters for `lm_minimise`, the one
/// Levenberg-Marquardt loop of the crate: the single-camera refinement here and the fused
/// multi-view base pose ([`crate::multiview::fuse`]) implement it. States live on a manifold (poses);
/// `apply` is the chart's retraction.
pub(crate) trait LeastSquares<const P: usize> {
    /// A point of the parameter space.
    type State: Copy;
    /// The cost `½ Σ ρ(‖r‖²)`; `None` when the state cannot be evaluated (a point behind
    /// a camera).
    fn cost(&self, x: &Self::State) -> Option<f64>;
    /// The weighted normal matrix `JᵀWJ`, the gradient `JᵀWr` and the cost at `x`.
    #[allow(clippy::type_complexity)]
    fn linearise(&self, x: &Self::State) -> Option<(SMatrix<f64, P, P>, SVector<f64, P>, f64)>;
    /// `x` moved by the step `delta`; `None` when the step leaves the valid domain.
    fn apply(&self, x: &Self::State, delta: &SVector<f64, P>) -> Option<Self::State>;
    /// `|x_k| + 1` per coordinate: the scale of the step test.
    fn magnitude(&self, x: &Self::State) -> SVector<f64, P>;
    /// The cost below which the data are exact to double precision.
    fn zero_cost(&self) -> f64;
    /// Whether the run at `x` (cost `cost`) heads into an already known minimum and may
    /// stop there (the multi-start's dedupe); never by default.
    fn heads_to_known(&self, _x: &Self::State, _cost: f64) -> bool {
        false
    }
    /// A cost above which a run is abandoned after its first iteration (the multi-start's
    /// pruning of starts far above the best minimum); never by default.
    fn prune_above(&self) -> f64 {
        f64::INFINITY
    }
}

/// Levenberg-Marquardt (Marquardt 1963, Nielsen's damping update) on any
/// `LeastSquares` problem of fixed size `P`: damped normal equations
/// `(A + λ diag(A)) δ = −g` by Cholesky, a step kept only when the cost falls.
pub(crate) fn lm_minimise<const P: usize, M: LeastSquares<P>>(
    model: &M,
    x0: M::State,
    opts: &LmOptions,
) -> Result<(M::State, LmCore)> {
    let Some((mut a, mut g, mut cost)) = model.linearise(&x0) else {
        return Err(Error::Degenerate {
            what: "Levenberg-Marquardt",
            reason: "the start cannot be projected".into(),
        });
    };
    let mut x = x0;
    let initial_cost = cost;
    let mut damping = Damping::new(opts.initial_damping);
    let mut stop = StopReason::MaxIterations;
    let mut iterations = 0;
    let zero_cost = model.zero_cost();
    let mut merged = false;
    // The coordinate magnitudes of x, for the step test.
    let mut xv = model.magnitude(&x);
    'outer: while iterations < opts.max_iterations {
        if cost <= zero_cost {
            stop = StopReason::CostConverged;
            break;
        }
        if iterations >= MERGE_AFTER_ITERATIONS && model.heads_to_known(&x, cost) {
            merged = true;
            stop = StopReason::CostConverged;
            break;
        }
        let mut gmax: f64 = 0.0;
        let mut dmax: f64 = 0.0;
        for k in 0..P {
            let d = a[(k, k)];
            dmax = dmax.max(d);
            if d > 0.0 {
                gmax = gmax.max(g[k].abs() / (d * 2.0 * cost).sqrt());
            }
        }
        if gmax <= opts.gradient_tolerance {
            stop = StopReason::GradientConverged;
            break;
        }
        // Columns that do not act on the data get a small floor so the system stays SPD.
        let floor = 1e-12 * dmax.max(f64::MIN_POSITIVE);
        if iterations >= PRUNE_AFTER_ITERATIONS && cost > model.prune_above() {
            merged = true;
            stop = StopReason::CostConverged;
            break;
        }
        iterations += 1;
        loop {
            let mut diag = SVector::<f64, P>::zeros();
            let mut m = a;
            for k in 0..P {
                diag[k] = a[(k, k)].max(floor);
                m[(k, k)] += damping.lambda * diag[k];
            }
            let Some(ch) = Cholesky::new(m) else {
                if !damping.reject() {
                    stop = StopReason::NoFurtherDecrease;
                    break 'outer;
                }
                continue;
            };
            let delta = -ch.solve(&g);
            let small = (0..P).all(|k| delta[k].abs() <= opts.step_tolerance * xv[k]);
            // The cost alone decides; the Jacobian is only built for an accepted step that
            // does not end the run (the last linearisation would only be thrown away).
            let cand = model
                .apply(&x, &delta)
                .and_then(|c| model.cost(&c).filter(|new_cost| *new_cost < cost).map(|nc| (c, nc)));
            if let Some((c, new_cost)) = cand {
                let done = if small {
                    Some(StopReason::StepConverged)
                } else if cost - new_cost <= opts.cost_tolerance * cost {
                    Some(StopReason::CostConverged)
                } else {
                    None
                };
                let lin = match done {
                    Some(_) => None,
                    None => model.linearise(&c).filter(|l| l.2 < cost),
                };
                if done.is_some() || lin.is_some() {
                    let predicted = 0.5 * (damping.lambda * delta.component_mul(&diag).dot(&delta) - delta.dot(&g));
                    let rho = (cost - new_cost) / predicted.max(f64::MIN_POSITIVE);
                    x = c;
                    cost = new_cost;
                    if let Some(reason) = done {
                        stop = reason;
                        break 'outer;
                    }
                    if let Some((a2, g2, lin_cost)) = lin {
                        a = a2;
                        g = g2;
                        cost = lin_cost;
                    }
                    xv = model.magnitude(&x);
                    damping.accept(rho);
                    break;
                }
            }
            if small {
                stop = StopReason::StepConverged;
                break 'outer;
            }
            if !damping.reject() {
                stop = StopReason::NoFurtherDecrease;
                break 'outer;
            }
        }
    }
    Ok((
        x,
        LmCore {
            iterations,
            initial_cost,
            final_cost: cost,
            stop,
            merged,
        },
    ))
}
