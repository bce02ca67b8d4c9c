//! Learning the target's linear operator from its own measurements (Sections 3.2–3.5).
//!
//! Conventions (docs/design.md, "Learning the operator"): a snapshot pair (x_j, y_j) is two
//! valid measurements exactly one
//! period Ts apart — a gap breaks the chain. With n pairs (oldest j = 0) and forgetting factor
//! 0 < ρ ≤ 1, pair j gets squared-residual weight w_j = ρ^(n−1−j), and
//!
//! 𝒜 = argmin Σ_j w_j ‖y_j − 𝒜 x_j‖² = Q P,  Q = Σ w_j y_j x_jᵀ,  P = (Σ w_j x_j x_jᵀ)⁻¹.
//!
//! The observable is either the position itself (a 2×2 operator, the dissertation's) or the
//! affine lifting [p; 1] (a 3×3 operator with last row [0 0 1]), which makes the fit independent
//! of where the world origin is. In both cases what is regressed is the 2×d map from the
//! observable to the next position; the lifted operator adds the constant row.
//!
//! - [`fit_batch`]: the weighted least-squares fit (3.3)–(3.7) via the pseudo-inverse (3.4);
//! - [`OnlineDmd`]: batch initialisation, then rank-1 updates (3.18)–(3.19);
//! - noise-bias correction (3.8) and the stability-constrained fit (3.9)–(3.13) are options of
//!   both, applied by [`DmdOptions`] in that order.

use nalgebra::{Complex, DMatrix, DVector, Vector2};

use crate::ControlError;
use crate::linalg::{eigenvalues, ensure_finite, spectral_radius};

/// A data matrix whose Gram matrix has condition number above this is treated as singular.
const MAX_GRAM_CONDITION: f64 = 1e12;
/// The constrained fit stops once the spectral radius is within this of 1 (QP accuracy).
pub const STABILITY_TOLERANCE: f64 = 1e-6;
/// Largest ρ(W σ² D (X Xᵀ)⁻¹) for which the first-order noise correction (3.8) is applied: the
/// neglected second-order term is then at most ~1 % of the correction.
pub const MAX_NOISE_CORRECTION: f64 = 0.1;
/// Most constraints the constraint generation may add before giving up.
const MAX_STABILITY_CONSTRAINTS: usize = 200;

/// Two valid measurements of the target's planar position, `y` one period after `x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SnapshotPair {
    /// Position at t (m, ENU).
    pub x: Vector2<f64>,
    /// Position at t + Ts (m, ENU).
    pub y: Vector2<f64>,
}

/// What the operator acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Observable {
    /// z = p, a 2×2 operator (the dissertation's).
    #[default]
    Position,
    /// z = [p; 1], a 3×3 operator with last row [0 0 1].
    Affine,
}

impl Observable {
    /// Dimension d of the observable.
    pub fn dim(self) -> usize {
        match self {
            Observable::Position => 2,
            Observable::Affine => 3,
        }
    }

    /// z for a position p.
    pub fn lift(self, p: &Vector2<f64>) -> DVector<f64> {
        match self {
            Observable::Position => DVector::from_column_slice(&[p[0], p[1]]),
            Observable::Affine => DVector::from_column_slice(&[p[0], p[1], 1.0]),
        }
    }

    /// The position part of z.
    pub fn position(self, z: &DVector<f64>) -> Vector2<f64> {
        Vector2::new(z[0], z[1])
    }

    /// The 2×d matrix C with p = C z.
    pub fn position_map(self) -> DMatrix<f64> {
        DMatrix::identity(2, self.dim())
    }
}

/// How the operator is learned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DmdOptions {
    /// Forgetting factor ρ, 0 < ρ ≤ 1 (1: all pairs weigh the same).
    pub rho: f64,
    /// The observable the operator acts on.
    pub observable: Observable,
    /// Measurement noise variance σ_N² (m²) per axis for the bias correction (3.8); `None`: off.
    pub noise_var: Option<f64>,
    /// Enforce spectral radius ≤ 1 by constraint generation (3.9)–(3.13).
    pub stable: bool,
}

impl Default for DmdOptions {
    fn default() -> Self {
        Self {
            rho: 1.0,
            observable: Observable::Position,
            noise_var: None,
            stable: false,
        }
    }
}

impl DmdOptions {
    /// Checks the parameter ranges.
    pub fn validate(&self) -> Result<(), ControlError> {
        if !(self.rho > 0.0 && self.rho <= 1.0) {
            return Err(ControlError::InvalidParameter {
                name: "rho",
                reason: format!("the forgetting factor must lie in (0, 1], got {}", self.rho),
            });
        }
        if let Some(s2) = self.noise_var
            && !(s2.is_finite() && s2 >= 0.0)
        {
            return Err(ControlError::InvalidParameter {
                name: "noise_var",
                reason: format!("the noise variance must be a finite number ≥ 0, got {s2}"),
            });
        }
        Ok(())
    }
}

/// A learned operator and what is known about it.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedOperator {
    /// The observable it acts on.
    pub observable: Observable,
    /// The d×d operator 𝒜 with z_{k+1} = 𝒜 z_k.
    pub matrix: DMatrix<f64>,
    /// Eigenvalues of `matrix` (the affine lifting always contributes 1).
    pub eigenvalues: Vec<Complex<f64>>,
    /// Spectral radius of `matrix`.
    pub spectral_radius: f64,
    /// Spectral radius of the 2×2 linear part (equals `spectral_radius` for `Position`).
    pub linear_spectral_radius: f64,
    /// Number of stability constraints (3.13) generated (0: the fit was already stable or the
    /// option was off).
    pub stability_constraints: usize,
    /// Whether the noise correction (3.8) was applied (it is skipped when the data are too noisy
    /// for a first-order correction; see [`MAX_NOISE_CORRECTION`]).
    pub noise_corrected: bool,
    /// Number of pairs behind it.
    pub pairs: usize,
}

impl LearnedOperator {
    /// Wraps a known d×d operator (for Position, 2×2; for Affine, 3×3 with last row [0 0 1]).
    pub fn from_matrix(observable: Observable, matrix: DMatrix<f64>) -> Result<Self, ControlError> {
        let d = observable.dim();
        crate::linalg::ensure_shape(&matrix, d, d, "operator")?;
        let sums = GramSums::new(d);
        finish(
            matrix.rows(0, 2).into_owned(),
            &sums,
            &DmdOptions {
                observable,
                ..DmdOptions::default()
            },
        )
    }

    /// One-step prediction 𝒜 z.
    pub fn predict(&self, z: &DVector<f64>) -> DVector<f64> {
        &self.matrix * z
    }
}

/// Snapshot pairs from a timestamped sequence: each valid sample paired with the valid sample
/// exactly `ts_s` later (relative tolerance 1e-6 of Ts). For a regularly sampled stream this is
/// every two consecutive valid measurements; a gap breaks the chain. Oldest first.
pub fn snapshot_pairs(samples: &[(f64, Option<Vector2<f64>>)], ts_s: f64) -> Vec<SnapshotPair> {
    let tol = 1e-6 * ts_s;
    let mut pairs = Vec::new();
    for (i, &(t, x)) in samples.iter().enumerate() {
        let Some(x) = x else { continue };
        let later = samples[i + 1..]
            .iter()
            .take_while(|(t2, _)| *t2 <= t + ts_s + tol)
            .find(|(t2, _)| (*t2 - t - ts_s).abs() <= tol);
        if let Some(&(_, Some(y))) = later {
            pairs.push(SnapshotPair { x, y });
        }
    }
    pairs
}

/// Weights ρ^(n−1−j) of n pairs, oldest first.
pub fn pair_weights(n: usize, rho: f64) -> Vec<f64> {
    (0..n).map(|j| rho.powi((n - 1 - j) as i32)).collect()
}

/// Weighted Frobenius residual sqrt(Σ_j w_j ‖y_j − C 𝒜 z(x_j)‖²) of an operator on its pairs.
pub fn weighted_residual(pairs: &[SnapshotPair], op: &LearnedOperator, rho: f64) -> f64 {
    let c = op.observable.position_map();
    pairs
        .iter()
        .zip(pair_weights(pairs.len(), rho))
        .map(|(p, w)| {
            let pred = &c * op.predict(&op.observable.lift(&p.x));
            w * (Vector2::new(pred[0], pred[1]) - p.y).norm_squared()
        })
        .sum::<f64>()
        .sqrt()
}

/// The weighted Gram sums Σ w x xᵀ, Σ w y xᵀ and Σ w, kept so that the noise correction and the
/// stability-constrained fit can be applied to any fit, batch or online.
#[derive(Debug, Clone, PartialEq)]
struct GramSums {
    sxx: DMatrix<f64>,
    syx: DMatrix<f64>,
    weight: f64,
    pairs: usize,
}

impl GramSums {
    fn new(d: usize) -> Self {
        Self {
            sxx: DMatrix::zeros(d, d),
            syx: DMatrix::zeros(2, d),
            weight: 0.0,
            pairs: 0,
        }
    }

    fn push(&mut self, rho: f64, z: &DVector<f64>, y: &Vector2<f64>) {
        let y = DVector::from_column_slice(y.as_slice());
        self.sxx = &self.sxx * rho + z * z.transpose();
        self.syx = &self.syx * rho + y * z.transpose();
        self.weight = self.weight * rho + 1.0;
        self.pairs += 1;
    }

    /// Σ w x xᵀ inverted, or a typed error when it is (numerically) singular.
    fn inverse_gram(&self) -> Result<DMatrix<f64>, ControlError> {
        let d = self.sxx.nrows();
        if self.pairs < d {
            return Err(ControlError::DegenerateData(format!(
                "{} snapshot pair(s), at least {d} are needed",
                self.pairs
            )));
        }
        let eig = self.sxx.symmetric_eigenvalues();
        if eig.min().is_nan() || eig.min() <= eig.max() / MAX_GRAM_CONDITION {
            return Err(ControlError::DegenerateData(
                "X Xᵀ is singular: the target is parked or its positions are collinear with the origin"
                    .into(),
            ));
        }
        self.sxx
            .clone()
            .try_inverse()
            .ok_or(ControlError::Singular("X Xᵀ"))
    }
}

/// The weighted batch fit over all `pairs`, then the options' correction and constraint.
pub fn fit_batch(
    pairs: &[SnapshotPair],
    options: &DmdOptions,
) -> Result<LearnedOperator, ControlError> {
    options.validate()?;
    let obs = options.observable;
    let d = obs.dim();
    let n = pairs.len();
    let mut sums = GramSums::new(d);
    for p in pairs {
        ensure_finite(
            &DMatrix::from_column_slice(2, 1, p.x.as_slice()),
            "snapshot",
        )?;
        ensure_finite(
            &DMatrix::from_column_slice(2, 1, p.y.as_slice()),
            "snapshot",
        )?;
        sums.push(options.rho, &obs.lift(&p.x), &p.y);
    }
    // Degeneracy is judged on the Gram matrix, as for the online fit.
    sums.inverse_gram()?;
    // (3.7): columns scaled by sqrt(w_j); (3.4): 𝒜 = Ỹ X̃⁺.
    let mut x = DMatrix::zeros(d, n);
    let mut y = DMatrix::zeros(2, n);
    for (j, (p, w)) in pairs.iter().zip(pair_weights(n, options.rho)).enumerate() {
        let s = w.sqrt();
        x.set_column(j, &(obs.lift(&p.x) * s));
        y.set_column(j, &(DVector::from_column_slice(p.y.as_slice()) * s));
    }
    let x_pinv = x
        .pseudo_inverse(1e-300)
        .map_err(|e| ControlError::DegenerateData(e.to_string()))?;
    let regression = y * x_pinv;
    finish(regression, &sums, options)
}

/// Noise correction, stability constraint and assembly of the d×d operator.
fn finish(
    regression: DMatrix<f64>,
    sums: &GramSums,
    options: &DmdOptions,
) -> Result<LearnedOperator, ControlError> {
    let obs = options.observable;
    let d = obs.dim();
    let mut regression = regression;
    let mut noise_corrected_fit = false;
    if let Some(s2) = options.noise_var
        && let Some(corrected) = noise_corrected(&regression, sums, s2)?
    {
        regression = corrected;
        noise_corrected_fit = true;
    }
    let mut stability_constraints = 0;
    if options.stable {
        (regression, stability_constraints) = stabilize(&regression, &sums.sxx)?;
    }
    ensure_finite(&regression, "learned operator")?;
    let mut matrix = DMatrix::zeros(d, d);
    matrix.rows_mut(0, 2).copy_from(&regression);
    if obs == Observable::Affine {
        matrix[(2, 2)] = 1.0;
    }
    let eig = eigenvalues(&matrix)?;
    let spectral = eig.iter().map(|l| l.norm()).fold(0.0, f64::max);
    let linear_spectral_radius = spectral_radius(&matrix.view((0, 0), (2, 2)).into_owned())?;
    Ok(LearnedOperator {
        observable: obs,
        matrix,
        eigenvalues: eig,
        spectral_radius: spectral,
        linear_spectral_radius,
        stability_constraints,
        noise_corrected: noise_corrected_fit,
        pairs: sums.pairs,
    })
}

/// Noise-bias correction (3.8): 𝒜_c = 𝒜 (I + W σ_N² D (X Xᵀ)⁻¹), or `None` when the data are
/// too noisy for a first-order correction.
///
/// With noisy regressors E[X Xᵀ] = X_g X_gᵀ + W σ_N² D (W = Σ w_j, which is the pair count n
/// for ρ = 1 as in (3.8); D = I on the position, 0 on the noiseless constant of the affine
/// lifting), so 𝒜_g = Y Xᵀ (X Xᵀ − W σ_N² D)⁻¹ = 𝒜 (I − E)⁻¹ with E = W σ_N² D (X Xᵀ)⁻¹
/// (D on the left: with the affine lifting the order matters), and (3.8) keeps the first term of
/// the Neumann series I + E + E² + …. That is only meaningful when ρ(E) is small; above
/// [`MAX_NOISE_CORRECTION`] the bias is not small (Lemma 1: SNR too low, or data nearly
/// degenerate, e.g. a straight track in the affine lifting) and the correction is skipped. The
/// noise in Y does not bias the fit: it is a shifted copy, independent of the column it is
/// paired with.
fn noise_corrected(
    regression: &DMatrix<f64>,
    sums: &GramSums,
    noise_var: f64,
) -> Result<Option<DMatrix<f64>>, ControlError> {
    let d = regression.ncols();
    let mut dmask = DMatrix::<f64>::identity(d, d);
    if d == 3 {
        dmask[(2, 2)] = 0.0;
    }
    let e = dmask * sums.inverse_gram()? * (sums.weight * noise_var);
    if spectral_radius(&e)? > MAX_NOISE_CORRECTION {
        return Ok(None);
    }
    Ok(Some(regression * (DMatrix::<f64>::identity(d, d) + e)))
}

/// Stability by constraint generation (3.9)–(3.13) on the 2×2 linear part L of the 2×d map A.
///
/// Minimises tr((A − A₀) S (A − A₀)ᵀ) with S = Σ w x xᵀ — the weighted residual of (3.9) up to a
/// constant when A₀ is the least-squares fit — subject to ⟨u₁v₁ᵀ, L⟩ ≤ 1 for the top singular
/// pair of each unstable iterate. Each constraint holds for every L with σ_max ≤ 1, so the
/// feasible set always contains that ball. Returns A₀ unchanged when already stable.
fn stabilize(a0: &DMatrix<f64>, sxx: &DMatrix<f64>) -> Result<(DMatrix<f64>, usize), ControlError> {
    let d = a0.ncols();
    let linear_radius = |a: &DMatrix<f64>| spectral_radius(&a.columns(0, 2).into_owned());
    if linear_radius(a0)? <= 1.0 + STABILITY_TOLERANCE {
        return Ok((a0.clone(), 0));
    }
    let nv = 2 * d;
    // Objective in a = vec(A) (column-major): (a − a₀)ᵀ (S ⊗ I₂) (a − a₀), scaled to O(1).
    let h = sxx.kronecker(&DMatrix::<f64>::identity(2, 2));
    let scale = h.amax().max(f64::MIN_POSITIVE);
    let h = h / scale;
    let a0v = DVector::from_column_slice(a0.as_slice());
    let p_dense = &h * 2.0;
    let q: Vec<f64> = (&h * &a0v * -2.0).iter().copied().collect();
    let p_csc = dense_to_csc(&p_dense).to_triu();

    let mut constraints: Vec<DVector<f64>> = Vec::new();
    let mut current = a0.clone();
    while constraints.len() < MAX_STABILITY_CONSTRAINTS {
        let svd = current.columns(0, 2).into_owned().svd(true, true);
        let (u, vt) = match (svd.u, svd.v_t) {
            (Some(u), Some(vt)) => (u, vt),
            _ => return Err(ControlError::StableFit("SVD failed".into())),
        };
        let top = svd.singular_values.imax();
        let g_mat = u.column(top) * vt.row(top); // u₁ v₁ᵀ, 2×2
        let mut g = DVector::zeros(nv);
        for j in 0..2 {
            for i in 0..2 {
                g[i + 2 * j] = g_mat[(i, j)];
            }
        }
        constraints.push(g);
        let mut g_dense = DMatrix::zeros(constraints.len(), nv);
        for (row, c) in constraints.iter().enumerate() {
            g_dense.set_row(row, &c.transpose());
        }
        let x = solve_qp(&p_csc, &q, &g_dense)?;
        current = DMatrix::from_column_slice(2, d, &x);
        if linear_radius(&current)? <= 1.0 + STABILITY_TOLERANCE {
            return Ok((current, constraints.len()));
        }
    }
    Err(ControlError::StableFit(format!(
        "still unstable after {MAX_STABILITY_CONSTRAINTS} generated constraints"
    )))
}

/// min ½xᵀPx + qᵀx subject to G x ≤ 1 with clarabel.
fn solve_qp(
    p: &clarabel::algebra::CscMatrix<f64>,
    q: &[f64],
    g: &DMatrix<f64>,
) -> Result<Vec<f64>, ControlError> {
    use clarabel::solver::{
        DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
    };
    let b = vec![1.0; g.nrows()];
    let cones = [NonnegativeConeT(g.nrows())];
    let settings = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(p, q, &dense_to_csc(g), &b, &cones, settings)
        .map_err(|e| ControlError::StableFit(format!("{e:?}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(solver.solution.x.clone()),
        other => Err(ControlError::StableFit(format!(
            "QP solver ended with {other:?}"
        ))),
    }
}

fn dense_to_csc(m: &DMatrix<f64>) -> clarabel::algebra::CscMatrix<f64> {
    let (rows, cols) = m.shape();
    let mut colptr = Vec::with_capacity(cols + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for j in 0..cols {
        for i in 0..rows {
            if m[(i, j)] != 0.0 {
                rowval.push(i);
                nzval.push(m[(i, j)]);
            }
        }
        colptr.push(rowval.len());
    }
    clarabel::algebra::CscMatrix::new(rows, cols, colptr, rowval, nzval)
}

/// What one learner shares with its team ([`OnlineDmd::shared`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SharedModel {
    /// The raw regression 𝒜 (2×d).
    pub regression: DMatrix<f64>,
    /// C = Σ ρ^age x xᵀ (d×d).
    pub gram: DMatrix<f64>,
    /// G = Σ ρ^age y xᵀ (2×d).
    pub cross: DMatrix<f64>,
}

/// Online DMD: a batch initialisation, then one rank-1 update per new pair, (3.18)–(3.19).
///
/// Stores the 2×d regression 𝒜 and P̂ = (Σ w x xᵀ)⁻¹ / ρ, never the snapshots. The Gram sums
/// are kept as well (d×d, cheap) so that the noise correction and the stability constraint can
/// be applied to the current fit.
#[derive(Debug, Clone, PartialEq)]
pub struct OnlineDmd {
    options: DmdOptions,
    sums: GramSums,
    state: Option<OnlineState>,
}

#[derive(Debug, Clone, PartialEq)]
struct OnlineState {
    regression: DMatrix<f64>,
    p_hat: DMatrix<f64>,
}

impl OnlineDmd {
    /// An empty learner.
    pub fn new(options: DmdOptions) -> Result<Self, ControlError> {
        options.validate()?;
        Ok(Self {
            options,
            sums: GramSums::new(options.observable.dim()),
            state: None,
        })
    }

    /// Pairs seen so far.
    pub fn pairs(&self) -> usize {
        self.sums.pairs
    }

    /// Whether the batch initialisation has happened.
    pub fn is_initialized(&self) -> bool {
        self.state.is_some()
    }

    /// Adds a pair: accumulates it, and once initialised applies the rank-1 update
    /// 𝒜 ← 𝒜 + γ (y − 𝒜x) xᵀ P̂ (3.18), P̂ ← (P̂ − γ P̂ x xᵀ P̂)/ρ (3.19a),
    /// γ = 1/(1 + xᵀ P̂ x) (3.19b).
    pub fn push(&mut self, pair: &SnapshotPair) -> Result<(), ControlError> {
        if !(pair.x.iter().chain(pair.y.iter()).all(|v| v.is_finite())) {
            return Err(ControlError::NonFinite("snapshot"));
        }
        let z = self.options.observable.lift(&pair.x);
        self.sums.push(self.options.rho, &z, &pair.y);
        if let Some(st) = &mut self.state {
            let y = DVector::from_column_slice(pair.y.as_slice());
            let pz = &st.p_hat * &z;
            let gamma = 1.0 / (1.0 + z.dot(&pz));
            let innovation = y - &st.regression * &z;
            st.regression += innovation * pz.transpose() * gamma;
            let p_new = (&st.p_hat - &pz * pz.transpose() * gamma) / self.options.rho;
            st.p_hat = crate::linalg::symmetrize(&p_new);
        }
        Ok(())
    }

    /// Batch initialisation on the pairs pushed so far: 𝒜 = Q P, P̂ = P/ρ.
    pub fn initialize(&mut self) -> Result<(), ControlError> {
        let p = self.sums.inverse_gram()?;
        self.state = Some(OnlineState {
            regression: &self.sums.syx * &p,
            p_hat: p / self.options.rho,
        });
        Ok(())
    }

    /// ‖y − C 𝒜 z(x)‖ of the current (uncorrected, unconstrained) fit on `pair`; `None` before
    /// the initialisation.
    pub fn residual_m(&self, pair: &SnapshotPair) -> Option<f64> {
        let st = self.state.as_ref()?;
        let predicted = &st.regression * self.options.observable.lift(&pair.x);
        Some((Vector2::new(predicted[0], predicted[1]) - pair.y).norm())
    }

    /// What a team member shares: the raw regression 𝒜 (2×d, before correction and
    /// constraint) and the forgetting-weighted sums C = Σρ x xᵀ (d×d), G = Σρ y xᵀ (2×d);
    /// `None` before the initialisation.
    pub fn shared(&self) -> Option<SharedModel> {
        let st = self.state.as_ref()?;
        Some(SharedModel {
            regression: st.regression.clone(),
            gram: self.sums.sxx.clone(),
            cross: self.sums.syx.clone(),
        })
    }

    /// Continues from an agreed regression 𝒜 (consensus on operators): later pairs update it
    /// by (3.18) with this learner's own P̂.
    pub fn adopt_regression(&mut self, regression: &DMatrix<f64>) -> Result<(), ControlError> {
        let st = self.state.as_mut().ok_or_else(|| {
            ControlError::DegenerateData("the online fit has not been initialised".into())
        })?;
        if regression.shape() != st.regression.shape() {
            return Err(ControlError::Dimension("agreed regression".into()));
        }
        ensure_finite(regression, "agreed regression")?;
        st.regression = regression.clone();
        Ok(())
    }

    /// Continues from agreed sums C, G (consensus on the data): 𝒜 = G C⁻¹, P̂ = C⁻¹/ρ, and
    /// later pairs are added to these sums.
    pub fn adopt_sums(
        &mut self,
        gram: &DMatrix<f64>,
        cross: &DMatrix<f64>,
    ) -> Result<(), ControlError> {
        if gram.shape() != self.sums.sxx.shape() || cross.shape() != self.sums.syx.shape() {
            return Err(ControlError::Dimension("agreed sums".into()));
        }
        ensure_finite(gram, "agreed Gram sum")?;
        ensure_finite(cross, "agreed cross sum")?;
        let mut sums = self.sums.clone();
        sums.sxx = crate::linalg::symmetrize(gram);
        sums.syx = cross.clone();
        let p = sums.inverse_gram()?;
        self.state = Some(OnlineState {
            regression: &sums.syx * &p,
            p_hat: p / self.options.rho,
        });
        self.sums = sums;
        Ok(())
    }

    /// The current operator with the options' correction and constraint applied.
    pub fn operator(&self) -> Result<LearnedOperator, ControlError> {
        let st = self.state.as_ref().ok_or_else(|| {
            ControlError::DegenerateData("the online fit has not been initialised".into())
        })?;
        finish(st.regression.clone(), &self.sums, &self.options)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{SeedableRng, rngs::StdRng};
    use rand_distr::{Distribution, Normal};

    /// A stable spiral p_{k+1} = 0.99 R(0.08) p_k from (150, 20) (docs/design.md, "Reference numbers").
    fn spiral(steps: usize) -> Vec<Vector2<f64>> {
        let (s, c) = 0.08f64.sin_cos();
        let a = nalgebra::Matrix2::new(c, -s, s, c) * 0.99;
        let mut p = Vector2::new(150.0, 20.0);
        (0..steps)
            .map(|_| {
                let out = p;
                p = a * p;
                out
            })
            .collect()
    }

    fn pairs_of(points: &[Vector2<f64>]) -> Vec<SnapshotPair> {
        points
            .windows(2)
            .map(|w| SnapshotPair { x: w[0], y: w[1] })
            .collect()
    }

    #[test]
    fn exact_linear_data_recovers_the_operator() {
        let fit = fit_batch(&pairs_of(&spiral(12)), &DmdOptions::default()).unwrap();
        let (s, c) = 0.08f64.sin_cos();
        let want = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]) * 0.99;
        assert!((&fit.matrix - &want).norm() < 1e-12);
        assert!((fit.spectral_radius - 0.99).abs() < 1e-12);
    }

    #[test]
    fn constant_velocity_gives_the_jordan_block() {
        // p_k = p0 + k d: A d = d, A p0 = p0 + d — eigenvalue 1 twice.
        let pts: Vec<_> = (0..8)
            .map(|k| Vector2::new(100.0, 40.0) + Vector2::new(12.0, 6.0) * k as f64)
            .collect();
        let fit = fit_batch(&pairs_of(&pts), &DmdOptions::default()).unwrap();
        for l in &fit.eigenvalues {
            assert!((l - Complex::new(1.0, 0.0)).norm() < 1e-6, "{l}");
        }
        let a_minus_i = &fit.matrix - DMatrix::identity(2, 2);
        assert!((&a_minus_i * &a_minus_i).norm() < 1e-10, "(A − I)² = 0");
    }

    #[test]
    fn weights_follow_the_design_convention() {
        // With ρ = 0.5 and three pairs, weights are 1/4, 1/2, 1 (oldest first). Check the fit
        // against the weighted normal equations written out by hand.
        let pts = [
            Vector2::new(3.0, 1.0),
            Vector2::new(4.0, 3.0),
            Vector2::new(2.0, 5.0),
            Vector2::new(-1.0, 4.0),
        ];
        let pairs = pairs_of(&pts);
        assert_eq!(pair_weights(3, 0.5), vec![0.25, 0.5, 1.0]);
        let opts = DmdOptions {
            rho: 0.5,
            ..Default::default()
        };
        let fit = fit_batch(&pairs, &opts).unwrap();
        let mut q = nalgebra::Matrix2::zeros();
        let mut s = nalgebra::Matrix2::zeros();
        for (p, w) in pairs.iter().zip([0.25, 0.5, 1.0]) {
            q += p.y * p.x.transpose() * w;
            s += p.x * p.x.transpose() * w;
        }
        let want = q * s.try_inverse().unwrap();
        for i in 0..2 {
            for j in 0..2 {
                assert!((fit.matrix[(i, j)] - want[(i, j)]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn online_equals_batch() {
        let mut rng = StdRng::seed_from_u64(7);
        let noise = Normal::new(0.0, 2.0).unwrap();
        let pts: Vec<_> = spiral(40)
            .into_iter()
            .map(|p| p + Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng)))
            .collect();
        let pairs = pairs_of(&pts);
        for observable in [Observable::Position, Observable::Affine] {
            for rho in [1.0, 0.9, 0.7] {
                let opts = DmdOptions {
                    rho,
                    observable,
                    ..Default::default()
                };
                let mut online = OnlineDmd::new(opts).unwrap();
                for p in &pairs[..6] {
                    online.push(p).unwrap();
                }
                online.initialize().unwrap();
                for p in &pairs[6..] {
                    online.push(p).unwrap();
                }
                let a_online = online.operator().unwrap().matrix;
                let a_batch = fit_batch(&pairs, &opts).unwrap().matrix;
                let diff = (&a_online - &a_batch).amax();
                assert!(diff < 1e-9, "{observable:?} rho {rho}: {diff}");
            }
        }
    }

    #[test]
    fn noise_correction_removes_most_of_the_bias() {
        // Monte Carlo: σ² = 4 m² on the spiral; bias of the mean fitted operator with and without
        // (3.8), against the true operator, for both observables. The reference check (docs/design.md,
        // "Reference numbers") found the
        // correction cuts it ~20×.
        let (s, c) = 0.08f64.sin_cos();
        let clean = spiral(30);
        let noise = Normal::new(0.0, 2.0).unwrap();
        for observable in [Observable::Position, Observable::Affine] {
            let mut truth = DMatrix::identity(observable.dim(), observable.dim());
            truth
                .view_mut((0, 0), (2, 2))
                .copy_from(&(DMatrix::from_row_slice(2, 2, &[c, -s, s, c]) * 0.99));
            let mut rng = StdRng::seed_from_u64(11);
            let trials = 4000;
            let mut mean_raw = DMatrix::zeros(truth.nrows(), truth.ncols());
            let mut mean_cor = mean_raw.clone();
            let raw_opts = DmdOptions {
                observable,
                ..Default::default()
            };
            let cor_opts = DmdOptions {
                noise_var: Some(4.0),
                ..raw_opts
            };
            for _ in 0..trials {
                let pts: Vec<_> = clean
                    .iter()
                    .map(|p| p + Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng)))
                    .collect();
                let pairs = pairs_of(&pts);
                mean_raw += fit_batch(&pairs, &raw_opts).unwrap().matrix;
                let corrected = fit_batch(&pairs, &cor_opts).unwrap();
                assert!(corrected.noise_corrected);
                mean_cor += corrected.matrix;
            }
            let bias_raw = (mean_raw / trials as f64 - &truth).norm();
            let bias_cor = (mean_cor / trials as f64 - &truth).norm();
            assert!(
                bias_cor * 5.0 < bias_raw,
                "{observable:?}: raw {bias_raw:e}, corrected {bias_cor:e}"
            );
        }
    }

    #[test]
    fn noise_correction_is_skipped_where_first_order_is_meaningless() {
        // A straight track in the affine lifting: X Xᵀ is nearly singular, so W σ² (X Xᵀ)⁻¹ is
        // not small and (3.8) would blow the fit up.
        let mut rng = StdRng::seed_from_u64(5);
        let noise = Normal::new(0.0, 1.0).unwrap();
        let pts: Vec<_> = (0..10)
            .map(|k| {
                Vector2::new(100.0, 40.0)
                    + Vector2::new(12.0, 6.0) * k as f64
                    + Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng))
            })
            .collect();
        let opts = DmdOptions {
            observable: Observable::Affine,
            noise_var: Some(1.0),
            ..Default::default()
        };
        let fit = fit_batch(&pairs_of(&pts), &opts).unwrap();
        assert!(!fit.noise_corrected);
        let plain = fit_batch(
            &pairs_of(&pts),
            &DmdOptions {
                noise_var: None,
                ..opts
            },
        )
        .unwrap();
        assert_eq!(fit.matrix, plain.matrix);
    }

    #[test]
    fn stable_fit_is_stable_and_keeps_stable_fits() {
        // An expanding spiral: the unconstrained fit has ρ = 1.05.
        let (s, c) = 0.2f64.sin_cos();
        let a = nalgebra::Matrix2::new(c, -s, s, c) * 1.05;
        let mut p = Vector2::new(30.0, -10.0);
        let pts: Vec<_> = (0..15)
            .map(|_| {
                let out = p;
                p = a * p;
                out
            })
            .collect();
        let pairs = pairs_of(&pts);
        let free = fit_batch(&pairs, &DmdOptions::default()).unwrap();
        assert!((free.spectral_radius - 1.05).abs() < 1e-9);
        let opts = DmdOptions {
            stable: true,
            ..Default::default()
        };
        let stable = fit_batch(&pairs, &opts).unwrap();
        assert!(stable.spectral_radius <= 1.0 + STABILITY_TOLERANCE);
        assert!(stable.stability_constraints >= 1);
        // No worse than the scaled-down σ_max ≤ 1 candidate A/σ_max(A) (here σ_max = ρ): the
        // constrained optimum over a superset of that ball.
        let scaled = LearnedOperator {
            matrix: &free.matrix / 1.05,
            ..free.clone()
        };
        assert!(weighted_residual(&pairs, &stable, 1.0) <= weighted_residual(&pairs, &scaled, 1.0));
        // A stable fit is returned unchanged.
        let already = fit_batch(&pairs_of(&spiral(12)), &opts).unwrap();
        assert_eq!(already.stability_constraints, 0);
        let plain = fit_batch(&pairs_of(&spiral(12)), &DmdOptions::default()).unwrap();
        assert_eq!(already.matrix, plain.matrix);
    }

    #[test]
    fn affine_fit_is_origin_independent() {
        let shift = Vector2::new(-500.0, 320.0);
        let pts = spiral(20);
        let moved: Vec<_> = pts.iter().map(|p| p + shift).collect();
        let opts = DmdOptions {
            observable: Observable::Affine,
            ..Default::default()
        };
        let a = fit_batch(&pairs_of(&pts), &opts).unwrap();
        let b = fit_batch(&pairs_of(&moved), &opts).unwrap();
        // Same linear part, same prediction residual (zero), eigenvalues {0.99 e^{±0.08i}, 1}.
        assert!((a.matrix.view((0, 0), (2, 2)) - b.matrix.view((0, 0), (2, 2))).norm() < 1e-9);
        assert!((a.linear_spectral_radius - 0.99).abs() < 1e-9);
        assert!((a.spectral_radius - 1.0).abs() < 1e-12);
        assert_eq!(
            a.matrix.row(2).iter().copied().collect::<Vec<_>>(),
            vec![0.0, 0.0, 1.0]
        );
        assert!(weighted_residual(&pairs_of(&moved), &b, 1.0) < 1e-8);
        // The position-only fit is not: the moved data is no longer a linear map of itself.
        let plain = fit_batch(&pairs_of(&moved), &DmdOptions::default()).unwrap();
        assert!(weighted_residual(&pairs_of(&moved), &plain, 1.0) > 1.0);
    }

    #[test]
    fn degenerate_data_is_a_typed_error() {
        let parked = vec![
            SnapshotPair {
                x: Vector2::new(5.0, 5.0),
                y: Vector2::new(5.0, 5.0)
            };
            10
        ];
        assert!(matches!(
            fit_batch(&parked, &DmdOptions::default()),
            Err(ControlError::DegenerateData(_))
        ));
        let through_origin: Vec<_> = (1..10)
            .map(|k| SnapshotPair {
                x: Vector2::new(k as f64, 2.0 * k as f64),
                y: Vector2::new(k as f64 + 1.0, 2.0 * k as f64 + 2.0),
            })
            .collect();
        assert!(matches!(
            fit_batch(&through_origin, &DmdOptions::default()),
            Err(ControlError::DegenerateData(_))
        ));
        assert!(matches!(
            fit_batch(&through_origin[..1], &DmdOptions::default()),
            Err(ControlError::DegenerateData(_))
        ));
        let mut online = OnlineDmd::new(DmdOptions::default()).unwrap();
        for p in &parked {
            online.push(p).unwrap();
        }
        assert!(online.initialize().is_err());
        assert!(online.operator().is_err());
        let bad = DmdOptions {
            rho: 0.0,
            ..Default::default()
        };
        assert!(OnlineDmd::new(bad).is_err());
    }

    #[test]
    fn pairs_never_span_a_gap() {
        let p = |x: f64| Some(Vector2::new(x, 0.0));
        let samples = [
            (0.0, p(0.0)),
            (2.0, p(1.0)),
            (4.0, None),
            (6.0, p(3.0)),
            (8.0, p(4.0)),
            (12.0, p(6.0)),
        ];
        let pairs = snapshot_pairs(&samples, 2.0);
        assert_eq!(pairs.len(), 2);
        assert_eq!(pairs[0].x[0], 0.0);
        assert_eq!(pairs[1].x[0], 3.0);
    }
}
