//! The joint problem of [`super::calibrate_intrinsics`]: its state, the arrow-structured
//! normal equations, their Schur-complement and dense solves, the Levenberg-Marquardt loop
//! and the covariance of the shared block.

use nalgebra::{Cholesky, DMatrix, DVector, Matrix6, SMatrix, SVector, Vector3, Vector6};

use super::{CalibrationView, NormalSolver, SHARED_PARAMETERS};
use crate::camera::{project_with_full_jacobian, Intrinsics, Sensor};
use crate::error::{Error, Result};
use crate::geometry::pose::Pose;
use crate::geometry::rotation::exp_so3;
use crate::solve::refine::{Damping, LmOptions, StopReason};

/// Columns of the 13-parameter point Jacobian that hold the shared parameters f, S and
/// the distortion; the principal point (the last two) has the constant columns
/// `∂u/∂cx = 1`, `∂v/∂cy = 1` and is not in that Jacobian.
const SHARED_COLUMNS: [usize; 7] = [0, 1, 8, 9, 10, 11, 12];

/// Index of cx among the shared parameters (cy follows).
pub(super) const CX: usize = 7;

/// Variance inflation (Jacobi-scaled) above which a shared direction is unobservable.
const UNOBSERVABLE_VIF: f64 = 1e10;

/// A point of the parameter space.
#[derive(Debug, Clone)]
pub(super) struct State {
    /// f, S and distortion.
    pub intr: Intrinsics,
    /// The pixel grid with the current principal point as its centre.
    pub sensor: Sensor,
    /// `ref_from_camera` of each view.
    pub poses: Vec<Pose>,
}

/// The linearised problem at one state: the arrow blocks and the gradient.
pub(super) struct Normal {
    pub u: SMatrix<f64, SHARED_PARAMETERS, SHARED_PARAMETERS>,
    pub w: Vec<SMatrix<f64, SHARED_PARAMETERS, 6>>,
    pub v: Vec<Matrix6<f64>>,
    pub gc: SVector<f64, SHARED_PARAMETERS>,
    pub gv: Vec<Vector6<f64>>,
    pub cost: f64,
}

pub(super) struct Problem<'a> {
    pub views: &'a [CalibrationView],
    pub estimated: [bool; SHARED_PARAMETERS],
    pub lm: LmOptions,
}

impl Problem<'_> {
    fn points(&self) -> usize {
        self.views.iter().map(|v| v.object_points.len()).sum()
    }

    /// The cost, `None` when a point is behind its camera.
    pub fn cost(&self, st: &State) -> Option<f64> {
        let mut c = 0.0;
        for (view, pose) in self.views.iter().zip(&st.poses) {
            for (p, m) in view.object_points.iter().zip(&view.pixels) {
                let pc = pose.inverse_transform_point(p);
                let px = crate::camera::project_in_camera(&st.sensor, &st.intr, &pc)?;
                c += self.lm.loss.rho((px - m).norm_squared()).0;
            }
        }
        Some(0.5 * c)
    }

    /// The (robustly weighted) arrow blocks, gradient and cost; `weighted = false` gives
    /// the plain JᵀJ and Σ‖r‖²/2 of the covariance.
    pub fn linearise(&self, st: &State, weighted: bool) -> Option<Normal> {
        let nv = self.views.len();
        let mut n = Normal {
            u: SMatrix::zeros(),
            w: vec![SMatrix::zeros(); nv],
            v: vec![Matrix6::zeros(); nv],
            gc: SVector::zeros(),
            gv: vec![Vector6::zeros(); nv],
            cost: 0.0,
        };
        for (k, (view, pose)) in self.views.iter().zip(&st.poses).enumerate() {
            for (p, m) in view.object_points.iter().zip(&view.pixels) {
                let (px, j) = project_with_full_jacobian(&st.sensor, &st.intr, pose, p)?;
                let r = px - m;
                let (rho, w) = if weighted {
                    self.lm.loss.rho(r.norm_squared())
                } else {
                    (r.norm_squared(), 1.0)
                };
                n.cost += rho;
                let sw = w.sqrt();
                let jc = SMatrix::<f64, 2, SHARED_PARAMETERS>::from_fn(|row, col| {
                    if !self.estimated[col] {
                        0.0
                    } else if col < CX {
                        j[(row, SHARED_COLUMNS[col])] * sw
                    } else if row == col - CX {
                        sw
                    } else {
                        0.0
                    }
                });
                let jv = SMatrix::<f64, 2, 6>::from_fn(|row, col| j[(row, 2 + col)] * sw);
                let rw = r * sw;
                n.u += jc.transpose() * jc;
                n.w[k] += jc.transpose() * jv;
                n.v[k] += jv.transpose() * jv;
                n.gc += jc.transpose() * rw;
                n.gv[k] += jv.transpose() * rw;
            }
        }
        n.cost *= 0.5;
        Some(n)
    }

    /// `st` moved by the step (shared part `dc`, per-view `dx`); `None` if f or S ≤ 0.
    pub fn apply(&self, st: &State, dc: &SVector<f64, SHARED_PARAMETERS>, dx: &[Vector6<f64>]) -> Option<State> {
        let mut intr = st.intr;
        intr.focal_mm += dc[0];
        intr.scale += dc[1];
        let d = &mut intr.distortion;
        d.k1 += dc[2];
        d.k2 += dc[3];
        d.p1 += dc[4];
        d.p2 += dc[5];
        d.k3 += dc[6];
        if !(intr.focal_mm > 0.0 && intr.scale > 0.0 && intr.focal_mm.is_finite() && intr.scale.is_finite()) {
            return None;
        }
        let mut sensor = st.sensor;
        sensor.cx += dc[CX];
        sensor.cy += dc[CX + 1];
        if !(sensor.cx.is_finite() && sensor.cy.is_finite()) {
            return None;
        }
        let poses = st
            .poses
            .iter()
            .zip(dx)
            .map(|(p, d)| {
                Pose::new(
                    exp_so3(&Vector3::new(d[0], d[1], d[2])) * p.rotation,
                    p.translation + Vector3::new(d[3], d[4], d[5]),
                )
            })
            .collect();
        Some(State { intr, sensor, poses })
    }
}

/// The damped diagonal: `diag(A) · λ` with a floor for columns that do not act on the
/// data (so the system stays positive definite), and 1 on parameters held fixed.
fn damp<const N: usize>(
    a: &SMatrix<f64, N, N>,
    lambda: f64,
    floor: f64,
    free: impl Fn(usize) -> bool,
) -> SMatrix<f64, N, N> {
    let mut m = *a;
    for k in 0..N {
        if free(k) {
            m[(k, k)] += lambda * a[(k, k)].max(floor);
        } else {
            m[(k, k)] = 1.0;
        }
    }
    m
}

/// Solves the damped arrow system by the Schur complement; `None` if a block is not
/// positive definite.
#[allow(clippy::type_complexity)]
pub(super) fn solve_schur(
    n: &Normal,
    lambda: f64,
    floor: f64,
    estimated: &[bool; SHARED_PARAMETERS],
) -> Option<(SVector<f64, SHARED_PARAMETERS>, Vec<Vector6<f64>>)> {
    let mut s = damp(&n.u, lambda, floor, |k| estimated[k]);
    let mut rhs = -n.gc;
    let mut vinv = Vec::with_capacity(n.v.len());
    for ((w, v), gv) in n.w.iter().zip(&n.v).zip(&n.gv) {
        let ch = Cholesky::new(damp(v, lambda, floor, |_| true))?;
        // Y = W V⁻¹ (V symmetric: (V⁻¹ Wᵀ)ᵀ).
        let y = ch.solve(&w.transpose()).transpose();
        s -= y * w.transpose();
        rhs += y * gv;
        vinv.push(ch);
    }
    let dc = Cholesky::new(s)?.solve(&rhs);
    let dx = vinv
        .iter()
        .zip(&n.w)
        .zip(&n.gv)
        .map(|((ch, w), gv)| -ch.solve(&(gv + w.transpose() * dc)))
        .collect();
    Some((dc, dx))
}

/// The same system as one dense Cholesky of the (7 + 6V)² matrix.
#[allow(clippy::type_complexity)]
pub(super) fn solve_dense(
    n: &Normal,
    lambda: f64,
    floor: f64,
    estimated: &[bool; SHARED_PARAMETERS],
) -> Option<(SVector<f64, SHARED_PARAMETERS>, Vec<Vector6<f64>>)> {
    const C: usize = SHARED_PARAMETERS;
    let nv = n.v.len();
    let dim = C + 6 * nv;
    let mut a = DMatrix::<f64>::zeros(dim, dim);
    let mut g = DVector::<f64>::zeros(dim);
    a.fixed_view_mut::<C, C>(0, 0)
        .copy_from(&damp(&n.u, lambda, floor, |k| estimated[k]));
    g.fixed_rows_mut::<C>(0).copy_from(&n.gc);
    for k in 0..nv {
        let o = C + 6 * k;
        a.fixed_view_mut::<C, 6>(0, o).copy_from(&n.w[k]);
        a.fixed_view_mut::<6, C>(o, 0).copy_from(&n.w[k].transpose());
        a.fixed_view_mut::<6, 6>(o, o)
            .copy_from(&damp(&n.v[k], lambda, floor, |_| true));
        g.fixed_rows_mut::<6>(o).copy_from(&n.gv[k]);
    }
    let d = -Cholesky::new(a)?.solve(&g);
    let dc = d.fixed_rows::<C>(0).into_owned();
    let dx = (0..nv).map(|k| d.fixed_rows::<6>(C + 6 * k).into_owned()).collect();
    Some((dc, dx))
}

/// The outcome of the joint LM run.
pub(super) struct LmRun {
    pub iterations: usize,
    pub initial_cost: f64,
    pub final_cost: f64,
    pub stop: StopReason,
}

/// Levenberg-Marquardt on the joint problem from `x0`, with Nielsen's damping update.
pub(super) fn levenberg_marquardt(prob: &Problem, x0: State, solver: NormalSolver) -> Result<(State, LmRun)> {
    let opts = &prob.lm;
    let est = prob.estimated;
    let Some(mut n) = prob.linearise(&x0, true) else {
        return Err(Error::Degenerate {
            what: "calibrate_intrinsics",
            reason: "the start puts a point behind its camera".into(),
        });
    };
    let mut x = x0;
    let initial_cost = n.cost;
    let mut damping = Damping::new(opts.initial_damping);
    let mut stop = StopReason::MaxIterations;
    let mut iterations = 0;
    let zero_cost = 1e-30 * prob.points() as f64;
    'outer: while iterations < opts.max_iterations {
        if n.cost <= zero_cost {
            stop = StopReason::CostConverged;
            break;
        }
        // The gradient test on every free coordinate (cosine of residual and column).
        let mut gmax: f64 = 0.0;
        let mut dmax: f64 = 0.0;
        let mut test = |g: f64, d: f64| {
            dmax = dmax.max(d);
            if d > 0.0 {
                gmax = gmax.max(g.abs() / (d * 2.0 * n.cost).sqrt());
            }
        };
        for k in (0..SHARED_PARAMETERS).filter(|&k| est[k]) {
            test(n.gc[k], n.u[(k, k)]);
        }
        for (v, g) in n.v.iter().zip(&n.gv) {
            for k in 0..6 {
                test(g[k], v[(k, k)]);
            }
        }
        if gmax <= opts.gradient_tolerance {
            stop = StopReason::GradientConverged;
            break;
        }
        iterations += 1;
        let floor = 1e-12 * dmax.max(f64::MIN_POSITIVE);
        loop {
            let lambda = damping.lambda;
            let solved = match solver {
                NormalSolver::Schur => solve_schur(&n, lambda, floor, &est),
                NormalSolver::Dense => solve_dense(&n, lambda, floor, &est),
            };
            let Some((dc, dx)) = solved else {
                if !damping.reject() {
                    stop = StopReason::NoFurtherDecrease;
                    break 'outer;
                }
                continue;
            };
            let small = (0..SHARED_PARAMETERS).all(|k| {
                let v = [
                    x.intr.focal_mm,
                    x.intr.scale,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    x.sensor.cx,
                    x.sensor.cy,
                ][k];
                dc[k].abs() <= opts.step_tolerance * (v.abs() + 1.0)
            }) && dx.iter().zip(&x.poses).all(|(d, p)| {
                (0..6).all(|k| {
                    let v = if k < 3 { 0.0 } else { p.translation[k - 3] };
                    d[k].abs() <= opts.step_tolerance * (v.abs() + 1.0)
                })
            });
            let cand = prob
                .apply(&x, &dc, &dx)
                .filter(|c| prob.cost(c).is_some_and(|new_cost| new_cost < n.cost));
            let lin = cand.as_ref().and_then(|c| prob.linearise(c, true));
            match (cand, lin) {
                (Some(c), Some(n2)) if n2.cost < n.cost => {
                    // Predicted decrease ½ δᵀ(λ D δ − g) of the damped model.
                    let mut predicted = 0.0;
                    for k in (0..SHARED_PARAMETERS).filter(|&k| est[k]) {
                        predicted += dc[k] * (lambda * n.u[(k, k)].max(floor) * dc[k] - n.gc[k]);
                    }
                    for ((d, v), g) in dx.iter().zip(&n.v).zip(&n.gv) {
                        for k in 0..6 {
                            predicted += d[k] * (lambda * v[(k, k)].max(floor) * d[k] - g[k]);
                        }
                    }
                    let rho = (n.cost - n2.cost) / (0.5 * predicted).max(f64::MIN_POSITIVE);
                    let old = n.cost;
                    x = c;
                    n = n2;
                    damping.accept(rho);
                    if small {
                        stop = StopReason::StepConverged;
                        break 'outer;
                    }
                    if old - n.cost <= opts.cost_tolerance * old {
                        stop = StopReason::CostConverged;
                        break 'outer;
                    }
                    break;
                }
                _ => {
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
        }
    }
    Ok((
        x,
        LmRun {
            iterations,
            initial_cost,
            final_cost: n.cost,
            stop,
        },
    ))
}

/// `(U − Σ W V⁻¹ Wᵀ)⁻¹` on the estimated shared parameters (zero elsewhere), and whether
/// a direction is unobservable; `None` when a view's pose block is singular.
#[allow(clippy::type_complexity)]
pub(super) fn shared_unit_covariance(
    n: &Normal,
    estimated: &[bool; SHARED_PARAMETERS],
) -> Option<(SMatrix<f64, SHARED_PARAMETERS, SHARED_PARAMETERS>, bool)> {
    let mut s = n.u;
    for (w, v) in n.w.iter().zip(&n.v) {
        let ch = Cholesky::new(*v)?;
        s -= w * ch.solve(&w.transpose());
    }
    let idx: Vec<usize> = (0..SHARED_PARAMETERS).filter(|&k| estimated[k]).collect();
    let p = idx.len();
    let mut out = SMatrix::<f64, SHARED_PARAMETERS, SHARED_PARAMETERS>::zeros();
    // A direction the data do not determine: a huge variance, never a confident one.
    let unobservable = |mut out: SMatrix<f64, SHARED_PARAMETERS, SHARED_PARAMETERS>| {
        for &k in &idx {
            out[(k, k)] = f64::MAX;
        }
        Some((out, true))
    };
    let mut d = DVector::<f64>::zeros(p);
    for (a, &k) in idx.iter().enumerate() {
        let v = s[(k, k)];
        if !(v > 0.0 && v.is_finite()) {
            return unobservable(out);
        }
        d[a] = 1.0 / v.sqrt();
    }
    let scaled = DMatrix::<f64>::from_fn(p, p, |i, j| s[(idx[i], idx[j])] * d[i] * d[j]);
    let Some(ch) = Cholesky::new(scaled) else {
        return unobservable(out);
    };
    let inv = ch.inverse();
    let vif = (0..p).map(|k| inv[(k, k)]).fold(0.0, f64::max);
    for i in 0..p {
        for j in 0..p {
            out[(idx[i], idx[j])] = inv[(i, j)] * d[i] * d[j];
        }
    }
    Some((out, !(vif <= UNOBSERVABLE_VIF)))
}
