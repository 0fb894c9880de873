//! The smallest eigenpair of a small symmetric positive semi-definite matrix: the normal
//! matrices `MᵀM` of the linear pose solvers (plane homography 9×9, calibrated DLT 12×12,
//! in `pnp`), whose null vector is the solution. The line-plane solver reports all
//! singular values, so it keeps nalgebra's full decomposition
//! ([`SmallSymmetric::eigen_decomposition`]): for its 9×9 that is faster on the clock than
//! eigenvalues plus inverse iteration, whose triangular solves are serial (measured with
//! the `estimate_profile` example: 1.06–1.15 s against 1.20–1.26 s user time for 200,000
//! `solve_lines`, although it executes 10 % more instructions).
//!
//! The pose solvers need no eigenvalue at all: [`certified_null_vector`] (below) is tried
//! first. When it declines, the fallback is the following.
//!
//! The eigenvalues come from nalgebra's implicit symmetric QR (Householder
//! tridiagonalisation, Wilkinson shifts) *without* accumulating the eigenvectors, which
//! is most of the cost of a full decomposition at these sizes. The eigenvector of the
//! smallest eigenvalue `λ₁` then follows by inverse iteration (Golub & Van Loan, *Matrix
//! Computations*, §8.2.2),
//!
//! ```text
//!     (A − μ I) x_{k+1} = x_k / ‖x_k‖,    μ = λ₁ − τ,    τ = 1e-12 · λ_max,
//! ```
//!
//! by Cholesky (A − μI is positive definite: τ is far above the eigenvalues' rounding
//! error ε·λ_max). Each step shrinks the other components by `τ / (λ₂ − λ₁ + τ)`; with the
//! gap `λ₂ − λ₁ ≥ 1e-6 λ_max` required here that is ≤ 1e-6, so two or three steps reach
//! working precision. The vector is the one the full decomposition returns, up to its sign
//! and rounding. A smaller gap (the null vector is then ill-determined anyway) returns
//! `None` and the caller takes the full decomposition or an SVD.

use nalgebra::{Cholesky, SMatrix, SVector};

/// Relative shift below the smallest eigenvalue.
const SHIFT: f64 = 1e-12;
/// Smallest accepted gap `(λ₂ − λ₁) / λ_max` for inverse iteration.
const MIN_GAP: f64 = 1e-6;
/// Inverse-iteration steps at most (two or three are the rule, see the module doc).
const MAX_STEPS: usize = 8;

/// The decompositions nalgebra offers for the sizes the solvers use (its symmetric QR
/// needs a concrete dimension).
pub(crate) trait SmallSymmetric<const K: usize> {
    /// Eigenvalues, ascending (entries must be finite).
    fn eigenvalues_ascending(&self) -> SVector<f64, K>;
    /// The eigenvector of the smallest eigenvalue from the full decomposition.
    fn full_smallest_eigenvector(&self) -> SVector<f64, K>;
    /// The full decomposition: eigenvalues (unsorted) and eigenvectors (columns).
    fn eigen_decomposition(&self) -> (SVector<f64, K>, SMatrix<f64, K, K>);
    /// [`certified_null_vector`] (its shifted solves need an LU of a concrete size).
    fn certified_null_vector(&self) -> Option<SVector<f64, K>>;
}

macro_rules! small_symmetric {
    ($($k:literal),*) => {$(
        impl SmallSymmetric<$k> for SMatrix<f64, $k, $k> {
            fn eigenvalues_ascending(&self) -> SVector<f64, $k> {
                let mut v = self.symmetric_eigenvalues();
                v.as_mut_slice().sort_by(f64::total_cmp);
                v
            }
            fn full_smallest_eigenvector(&self) -> SVector<f64, $k> {
                let eig = nalgebra::SymmetricEigen::new(*self);
                let mut k = 0;
                for i in 1..$k {
                    if eig.eigenvalues[i] < eig.eigenvalues[k] {
                        k = i;
                    }
                }
                eig.eigenvectors.column(k).into_owned()
            }
            fn eigen_decomposition(&self) -> (SVector<f64, $k>, SMatrix<f64, $k, $k>) {
                let e = nalgebra::SymmetricEigen::new(*self);
                (e.eigenvalues, e.eigenvectors)
            }
            fn certified_null_vector(&self) -> Option<SVector<f64, $k>> {
                certified_null_vector(self, |m| {
                    let lu = m.lu();
                    move |x: &SVector<f64, $k>| lu.solve(x)
                })
            }
        }
    )*};
}
small_symmetric!(3, 6, 9, 12);

/// The eigenvector of the smallest eigenvalue of the symmetric PSD matrix `a`, when the
/// eigenvalues themselves are not wanted (the pose solvers): by
/// [`SmallSymmetric::certified_null_vector`], else by inverse iteration after the eigenvalues, else from
/// the full decomposition.
pub(crate) fn null_vector<const K: usize>(a: &SMatrix<f64, K, K>) -> SVector<f64, K>
where
    SMatrix<f64, K, K>: SmallSymmetric<K>,
{
    if let Some(v) = a.certified_null_vector() {
        return v;
    }
    let ascending = a.eigenvalues_ascending();
    smallest_eigenvector(a, &ascending).unwrap_or_else(|| a.full_smallest_eigenvector())
}

/// Unshifted inverse-iteration steps that give the Rayleigh quotient used as the shift.
const WARM_STEPS: usize = 3;
/// Relative margin below the final Rayleigh quotient at which positive definiteness
/// certifies that no smaller eigenvalue exists.
const CERTIFY_MARGIN: f64 = 1e-9;

/// The smallest eigenpair without any eigenvalue decomposition: a few steps of inverse
/// iteration on `A + τI` (τ = 1e-12 tr A keeps it positive definite) give a Rayleigh
/// quotient ρ close to λ₁ (its error shrinks by (λ₁/λ₂)² per step); inverse iteration
/// shifted by σ = ρ + τ (LU: A − σI is indefinite) then converges in two or three steps.
/// Inverse iteration can settle on another eigenvector when the start is unlucky, so the
/// result is *certified*: its residual ‖Ax − ρx‖ must be at rounding level and `A − (ρ −
/// m)I` (m = 1e-9 tr A) must have a Cholesky factor, which by Sylvester's law of inertia
/// means no eigenvalue lies below ρ − m. `None` when a step or the certificate fails.
/// `lu` factors a matrix and returns its solver.
fn certified_null_vector<const K: usize, S>(
    a: &SMatrix<f64, K, K>,
    lu: impl FnOnce(SMatrix<f64, K, K>) -> S,
) -> Option<SVector<f64, K>>
where
    S: Fn(&SVector<f64, K>) -> Option<SVector<f64, K>>,
{
    let trace = a.trace();
    if !(trace > 0.0 && trace.is_finite()) {
        return None;
    }
    let mut shifted = *a;
    for k in 0..K {
        shifted[(k, k)] += SHIFT * trace;
    }
    let ch = Cholesky::new(shifted)?;
    let mut x = SVector::<f64, K>::repeat(1.0 / (K as f64).sqrt());
    for _ in 0..WARM_STEPS {
        let y = ch.solve(&x);
        let norm = y.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        x = y / norm;
    }
    // ρ ≥ λ₁; the shift sits τ above it so that A − σI is never exactly singular.
    let sigma = x.dot(&(a * x)) + SHIFT * trace;
    let mut shifted = *a;
    for k in 0..K {
        shifted[(k, k)] -= sigma;
    }
    let solve = lu(shifted);
    let mut settled = false;
    for _ in 0..MAX_STEPS {
        let mut y = solve(&x)?;
        let norm = y.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        y /= norm;
        if y.dot(&x) < 0.0 {
            y = -y;
        }
        let change = (y - x).amax();
        x = y;
        if change <= 4.0 * f64::EPSILON {
            settled = true;
            break;
        }
    }
    if !settled {
        return None;
    }
    let ax = a * x;
    let rho = x.dot(&ax);
    if !((ax - x * rho).norm() <= 1e-12 * trace) {
        return None;
    }
    let mut below = *a;
    for k in 0..K {
        below[(k, k)] -= rho - CERTIFY_MARGIN * trace;
    }
    Cholesky::new(below).map(|_| x)
}

/// The unit eigenvector of the smallest eigenvalue of the symmetric PSD matrix `a`, whose
/// eigenvalues `ascending` are given (from [`SmallSymmetric::eigenvalues_ascending`]); `None` when the
/// two smallest are too close for inverse iteration or it fails.
pub(crate) fn smallest_eigenvector<const K: usize>(
    a: &SMatrix<f64, K, K>,
    ascending: &SVector<f64, K>,
) -> Option<SVector<f64, K>> {
    if K < 2 {
        return None;
    }
    let top = ascending[K - 1];
    // Written to reject NaN as well.
    let gap_ok = ascending[1] - ascending[0] >= MIN_GAP * top;
    if !(top > 0.0 && top.is_finite() && gap_ok) {
        return None;
    }
    let mu = ascending[0] - SHIFT * top;
    let mut shifted = *a;
    for k in 0..K {
        shifted[(k, k)] -= mu;
    }
    let ch = Cholesky::new(shifted)?;
    let mut x = SVector::<f64, K>::repeat(1.0 / (K as f64).sqrt());
    for _ in 0..MAX_STEPS {
        let mut y = ch.solve(&x);
        let norm = y.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        y /= norm;
        if y.dot(&x) < 0.0 {
            y = -y;
        }
        let change = (y - x).amax();
        x = y;
        if change <= 4.0 * f64::EPSILON {
            return Some(x);
        }
    }
    // Not settled to the last bits: still accurate to the convergence of the last step,
    // but say so by falling back to the full decomposition.
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SymmetricEigen;

    /// A PSD matrix Q diag(λ) Qᵀ with a random orthogonal Q.
    fn psd<const K: usize>(seed: u64, lambdas: [f64; K]) -> SMatrix<f64, K, K> {
        let mut rng = crate::scene::SceneRng::new(seed);
        let g = nalgebra::DMatrix::<f64>::from_fn(K, K, |_, _| rng.gaussian());
        let qd = g.qr().q();
        let q = SMatrix::<f64, K, K>::from_fn(|i, j| qd[(i, j)]);
        q * SMatrix::<f64, K, K>::from_diagonal(&SVector::from(lambdas)) * q.transpose()
    }

    #[test]
    fn matches_the_full_decomposition() {
        for seed in 0..50 {
            let mut l = [0.0; 9];
            for (k, v) in l.iter_mut().enumerate() {
                // 1e-2 … 1e2: the gap above the smallest is 3e-4 of the largest.
                *v = 10f64.powf((k as f64 - 4.0) / 2.0);
            }
            l[0] = if seed % 2 == 0 { 0.0 } else { 1e-9 };
            let a = psd::<9>(seed, l);
            let vals = a.eigenvalues_ascending();
            let v = smallest_eigenvector(&a, &vals).unwrap();
            let full = SymmetricEigen::new(a);
            let k = full.eigenvalues.imin();
            let w = full.eigenvectors.column(k).into_owned();
            let err = (v - w).norm().min((v + w).norm());
            let c = null_vector(&a);
            assert!((c - w).norm().min((c + w).norm()) < 1e-10, "seed {seed}: certified");
            assert!(err < 1e-10, "seed {seed}: {err:.2e}");
            let mut sorted = full.eigenvalues;
            sorted.as_mut_slice().sort_by(f64::total_cmp);
            assert_eq!(vals, sorted, "the eigenvalues are the same numbers");
            let residual = (a * v - v * vals[0]).norm();
            assert!(residual <= 1e-12 * vals[8], "residual {residual:.2e}");
        }
    }

    #[test]
    fn small_gap_is_declined() {
        let a = psd::<6>(3, [1e-3, 1e-3 + 1e-10, 0.1, 1.0, 2.0, 3.0]);
        let vals = a.eigenvalues_ascending();
        assert!(smallest_eigenvector(&a, &vals).is_none());
        // Any unit vector of the two-dimensional eigenspace near 1e-3 is a right answer.
        let v = null_vector(&a);
        assert!((a * v).norm() < 1.01e-3);
        // Without any decomposition: the smallest of a diagonal matrix is the z axis.
        let b = SMatrix::<f64, 3, 3>::from_diagonal(&SVector::from([2.0, 3.0, 1e-3]));
        let v = b.certified_null_vector().unwrap();
        assert!((v.z.abs() - 1.0).abs() < 1e-12, "{v}");
        assert!(smallest_eigenvector(&SMatrix::<f64, 4, 4>::zeros(), &SVector::zeros()).is_none());
    }
}
