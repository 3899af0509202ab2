//! Strict priorities among least-squares levels, as a sequence of warm-started QPs.
//!
//! Level 0 is the hard rows (equalities and inequalities, e.g. joint limits). Level `k ≥ 1` is a
//! set of soft rows with weights: equalities `J x ≈ r` and bands `lo ≤ J x ≤ hi` (a side may be
//! absent), each with one slack `ε` (`J x − ε = r`, `lo ≤ J x − ε ≤ hi`). Level k minimizes the
//! weighted `½ Σ w ε²` of its own rows without worsening any level above it: this is the
//! hierarchy of Kanoun, Lamiraux and Wieber (IEEE T-RO 27(4), 2011) with inequalities at every
//! level, as Escande, Mansard and Wieber state it for hierarchical QPs (IJRR 33(7), 2014). Each
//! level is one QP of the backend `B`, in the variable `Δ = x − x*ₖ₋₁` (the change from the
//! level above, `x*₀ = 0`):
//!
//! ```text
//! minimize ½ Σ w ε² + ½ Δᵀ Dₖ Δ
//! subject to the hard rows, this level's rows with their slacks, and every higher level j:
//!   equality rows   J_j Δ = 0                        (held where level j left them)
//!   band rows       lo*_j ≤ J_j (x*ₖ₋₁ + Δ) ≤ hi*_j,  lo*_j = min(lo, J_j x*_j), hi*_j = max(hi, J_j x*_j)
//! ```
//!
//! A band is held relaxed by exactly the violation its level could not remove (the level's
//! optimal slack fixed, as in both papers). That slack is unique (the objective is strictly
//! convex in `ε`), so the points that keep every row of the level within its relaxed band (or,
//! for an equality, at its reached value) are exactly those that do not worsen the level.
//!
//! `Dₖ` is the level's own diagonal regularization of the change it makes: a small `μ` by
//! default (it makes each QP strictly convex and biases level k by O(μ)), or the controller's
//! joint weights with its singularity-robust damping for that level's task error
//! ([`LexicographicQp::set_level_regularization`]). Regularizing `Δ` rather than `x` is the
//! damped task-priority recursion of Chiaverini (IEEE T-RA 13(3), 1997): with equality levels
//! only and no active hard rows, level k's change is the damped pseudo-inverse of `Jₖ Nₖ₋₁` applied to
//! what the level still asks, `Δₖ = (Jₖ Nₖ₋₁)⁺_D (rₖ − Jₖ x*ₖ₋₁)`, which stays bounded near a
//! singularity of `Jₖ Nₖ₋₁` and tends to the undamped null-space solution as `D → 0`.
//!
//! A sequence of QPs rather than null-space projection because the hard inequalities (limits)
//! then stay exact constraints at every level; the rows held from higher levels are often
//! linearly dependent, which the dual method's dependent-equality rule handles (and an
//! interior-point backend's regularized KKT system absorbs). Each level has its own backend, so
//! the fast path's active set of each level is warm at the next tick.

use super::{ActiveSetQp, QpBackend, QpError, QpStructure, SolverSettings};

/// Dense rows `A x (= or ≤) b`, row-major.
#[derive(Clone, Debug, Default)]
pub struct DenseRows {
    /// Row-major coefficients, `rows × n`.
    pub a: Vec<f64>,
    /// Right-hand sides, one per row.
    pub b: Vec<f64>,
}

/// Dense band rows `lower ≤ A x ≤ upper`, row-major. The sides a row has are fixed when the
/// solver is made ([`BandSides`]); the bound of an absent side is not read.
#[derive(Clone, Debug, Default)]
pub struct BandRows {
    /// Row-major coefficients, `rows × n`.
    pub a: Vec<f64>,
    /// Lower bounds, one per row.
    pub lower: Vec<f64>,
    /// Upper bounds, one per row.
    pub upper: Vec<f64>,
}

/// Which sides of a band row exist.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct BandSides {
    /// `lower ≤ a x`.
    pub lower: bool,
    /// `a x ≤ upper`.
    pub upper: bool,
}

/// The rows of one priority level, fixed when the solver is made.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LevelShape {
    /// Equality rows.
    pub equalities: usize,
    /// Band rows and their sides.
    pub bands: Vec<BandSides>,
}

/// One priority level: equality rows `J x ≈ r` and band rows `lo ≤ J x ≤ hi`, each with a
/// weight.
#[derive(Clone, Debug, Default)]
pub struct PriorityLevel {
    /// `J` and `r` of the equality rows.
    pub rows: DenseRows,
    /// Weight of each equality row (≥ 0).
    pub weights: Vec<f64>,
    /// The band rows.
    pub bands: BandRows,
    /// Weight of each band row (≥ 0).
    pub band_weights: Vec<f64>,
}

/// Where a row of a level's QP comes from.
#[derive(Copy, Clone, Debug)]
enum Source {
    /// This level's equality row `i`.
    Equality(usize),
    /// Equality row `i` of the higher level `j`, held.
    HeldEquality(usize, usize),
    /// Hard equality `i`.
    HardEquality(usize),
    /// Hard inequality `i`.
    HardInequality(usize),
    /// One side (`true`: upper) of this level's band row `i`.
    Band(usize, bool),
    /// One side of band row `i` of the higher level `j`, held relaxed.
    HeldBand(usize, usize, bool),
}

/// One level's QP.
#[derive(Debug)]
struct LevelQp<B> {
    sources: Vec<Source>,
    qp: B,
    /// Diagonal of `P`: `Dₖ`, then the equality slacks' weights, then the band slacks'.
    p: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    equalities: usize,
    bands: Vec<BandSides>,
}

/// Iterations and fallbacks of the last [`LexicographicQp::solve`], summed over the levels.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct LevelsInfo {
    /// Iterations the levels' backends report ([`QpBackend::info`]).
    pub iterations: u32,
    /// Levels whose fast path failed and whose answer (or error) came from Clarabel.
    pub fallbacks: u32,
}

/// The lexicographic solver for fixed dimensions (see the module documentation), each level
/// solved by a backend `B` (the fast path, [`ActiveSetQp`], unless told otherwise).
#[derive(Debug)]
pub struct LexicographicQp<B: QpBackend = ActiveSetQp> {
    n: usize,
    hard_eq: usize,
    hard_ineq: usize,
    levels: Vec<LevelQp<B>>,
    /// `(lo*, hi*)` of each band row of each level, set when the level is solved.
    held_bands: Vec<Vec<(f64, f64)>>,
    x: Vec<f64>,
    info: LevelsInfo,
}

impl LexicographicQp<ActiveSetQp> {
    /// A fast-path solver for `n` variables, `hard_eq` hard equalities, `hard_ineq` hard
    /// inequalities and equality-only levels of `level_rows[k]` rows each; `regularization` is
    /// `μ` (> 0).
    pub fn new(
        n: usize,
        hard_eq: usize,
        hard_ineq: usize,
        level_rows: &[usize],
        regularization: f64,
        settings: &SolverSettings,
    ) -> Result<LexicographicQp, QpError> {
        let shapes: Vec<LevelShape> = level_rows
            .iter()
            .map(|&m| LevelShape {
                equalities: m,
                bands: Vec::new(),
            })
            .collect();
        LexicographicQp::with_shapes(n, hard_eq, hard_ineq, &shapes, regularization, settings)
    }
}

impl<B: QpBackend> LexicographicQp<B> {
    /// A solver for `n` variables, `hard_eq` hard equalities, `hard_ineq` hard inequalities and
    /// levels of the given shapes, each solved by a backend `B` made with `settings`;
    /// `regularization` is `μ` (> 0).
    pub fn with_shapes(
        n: usize,
        hard_eq: usize,
        hard_ineq: usize,
        shapes: &[LevelShape],
        regularization: f64,
        settings: &SolverSettings,
    ) -> Result<LexicographicQp<B>, QpError> {
        if !(regularization.is_finite() && regularization > 0.0) {
            return Err(QpError::Settings {
                name: "regularization",
                rule: "positive and finite",
                value: regularization,
            });
        }
        if let Some(k) = shapes
            .iter()
            .position(|s| s.bands.iter().any(|b| !b.lower && !b.upper))
        {
            return Err(QpError::Setup(format!(
                "level {} has a band row without sides",
                k + 1
            )));
        }
        let mut levels = Vec::new();
        for (k, shape) in shapes.iter().enumerate() {
            let above = &shapes[..k];
            // Equalities: this level's, the held ones, the hard ones; then the inequalities:
            // the hard ones, this level's band sides, the held band sides.
            let mut sources: Vec<Source> = (0..shape.equalities).map(Source::Equality).collect();
            for (j, s) in above.iter().enumerate() {
                sources.extend((0..s.equalities).map(|i| Source::HeldEquality(j, i)));
            }
            sources.extend((0..hard_eq).map(Source::HardEquality));
            let n_eq = sources.len();
            sources.extend((0..hard_ineq).map(Source::HardInequality));
            // The slack column of each band side's row (upper before lower: ascending rows).
            let mut band_rows: Vec<Vec<usize>> = vec![Vec::new(); shape.bands.len()];
            for (i, sides) in shape.bands.iter().enumerate() {
                for (present, upper) in [(sides.upper, true), (sides.lower, false)] {
                    if present {
                        band_rows[i].push(sources.len());
                        sources.push(Source::Band(i, upper));
                    }
                }
            }
            for (j, s) in above.iter().enumerate() {
                for (i, sides) in s.bands.iter().enumerate() {
                    for (present, upper) in [(sides.upper, true), (sides.lower, false)] {
                        if present {
                            sources.push(Source::HeldBand(j, i, upper));
                        }
                    }
                }
            }
            let rows = sources.len();
            let me = shape.equalities;
            let nx = n + me + shape.bands.len();
            let mut a_colptr = vec![0];
            let mut a_rowval = Vec::new();
            for _ in 0..n {
                a_rowval.extend(0..rows);
                a_colptr.push(a_rowval.len());
            }
            for s in 0..me {
                a_rowval.push(s);
                a_colptr.push(a_rowval.len());
            }
            for r in &band_rows {
                a_rowval.extend(r);
                a_colptr.push(a_rowval.len());
            }
            let structure = QpStructure {
                nx,
                n_eq,
                n_ineq: rows - n_eq,
                a_colptr,
                a_rowval,
                slacks: (n..nx).collect(),
            };
            let qp = B::new(&structure, settings)?;
            // The slack entries are constants: −1 in `J x − ε`, +1 in a lower side's
            // `−J x + ε ≤ −lo`.
            let mut a = vec![0.0; structure.nnz()];
            let mut at = n * rows;
            for _ in 0..me {
                a[at] = -1.0;
                at += 1;
            }
            for r in &band_rows {
                for &q in r {
                    a[at] = match sources[q] {
                        Source::Band(_, false) => 1.0,
                        _ => -1.0,
                    };
                    at += 1;
                }
            }
            levels.push(LevelQp {
                sources,
                qp,
                p: vec![regularization; nx],
                a,
                b: vec![0.0; rows],
                equalities: me,
                bands: shape.bands.clone(),
            });
        }
        Ok(LexicographicQp {
            n,
            hard_eq,
            hard_ineq,
            held_bands: shapes
                .iter()
                .map(|s| vec![(f64::NEG_INFINITY, f64::INFINITY); s.bands.len()])
                .collect(),
            levels,
            x: vec![0.0; n],
            info: LevelsInfo::default(),
        })
    }

    /// Sets the regularization `Dₖ` of every level (`n` values, each ≥ 0 and finite) for the
    /// next solves, in place of the uniform `μ`: the controller's own diagonal of `P`.
    pub fn set_regularization(&mut self, diagonal: &[f64]) -> Result<(), QpError> {
        for k in 0..self.levels.len() {
            self.set_level_regularization(k, diagonal)?;
        }
        Ok(())
    }

    /// Sets the regularization `Dₖ` of level `k` (0 = the highest soft level) for the next
    /// solves: `n` values, each ≥ 0 and finite.
    pub(crate) fn set_level_regularization(
        &mut self,
        k: usize,
        diagonal: &[f64],
    ) -> Result<(), QpError> {
        let n = self.n;
        let Some(level) = self.levels.get_mut(k) else {
            return Err(QpError::Update(format!("no priority level {}", k + 1)));
        };
        if diagonal.len() != n {
            return Err(QpError::Update(
                "regularization does not match the dimensions".to_string(),
            ));
        }
        if let Some(w) = diagonal.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
            return Err(QpError::Update(format!("regularization {w}")));
        }
        level.p[..n].copy_from_slice(diagonal);
        Ok(())
    }

    /// Iterations and fallbacks of the last solve.
    pub fn info(&self) -> LevelsInfo {
        self.info
    }

    /// The backend of level `k` (0 = the highest soft level), for what it reports about itself.
    pub fn level_backend(&self, k: usize) -> Option<&B> {
        self.levels.get(k).map(|l| &l.qp)
    }

    /// Solves the levels in order; returns `x` of the last one.
    pub fn solve(
        &mut self,
        hard_eq: &DenseRows,
        hard_ineq: &DenseRows,
        levels: &[PriorityLevel],
    ) -> Result<&[f64], QpError> {
        self.check(hard_eq, hard_ineq, levels)?;
        let n = self.n;
        self.info = LevelsInfo::default();
        self.x.fill(0.0);
        for k in 0..levels.len() {
            let level = &levels[k];
            let lq = &mut self.levels[k];
            let rows = lq.b.len();
            for (q, source) in lq.sources.iter().enumerate() {
                // (coefficients, their sign, the row's bound on J x; none for a held equality)
                let (coefficients, sign, bound) = match *source {
                    Source::Equality(i) => (row(&level.rows.a, n, i), 1.0, Some(level.rows.b[i])),
                    Source::HeldEquality(j, i) => (row(&levels[j].rows.a, n, i), 1.0, None),
                    Source::HardEquality(i) => (row(&hard_eq.a, n, i), 1.0, Some(hard_eq.b[i])),
                    Source::HardInequality(i) => {
                        (row(&hard_ineq.a, n, i), 1.0, Some(hard_ineq.b[i]))
                    }
                    Source::Band(i, upper) => {
                        let b = &level.bands;
                        let bound = if upper { b.upper[i] } else { -b.lower[i] };
                        (row(&b.a, n, i), if upper { 1.0 } else { -1.0 }, Some(bound))
                    }
                    Source::HeldBand(j, i, upper) => {
                        let (lo, hi) = self.held_bands[j][i];
                        let bound = if upper { hi } else { -lo };
                        (
                            row(&levels[j].bands.a, n, i),
                            if upper { 1.0 } else { -1.0 },
                            Some(bound),
                        )
                    }
                };
                let mut ax = 0.0;
                for (c, &v) in coefficients.iter().enumerate() {
                    lq.a[c * rows + q] = sign * v;
                    ax += sign * v * self.x[c];
                }
                // A held equality stays where the level above left it: exactly 0 in Δ.
                lq.b[q] = bound.map_or(0.0, |b| b - ax);
            }
            let me = lq.equalities;
            for (s, &w) in level.weights.iter().chain(&level.band_weights).enumerate() {
                // A zero weight leaves the row out of its level (as in the single QP).
                if !(w.is_finite() && w >= 0.0) {
                    return Err(QpError::Update(format!("level {} weight {w}", k + 1)));
                }
                lq.p[n + s] = w;
            }
            debug_assert_eq!(lq.p.len(), n + me + lq.bands.len());
            let failed = match lq.qp.solve(&lq.p, &lq.a, &lq.b) {
                Ok(delta) => {
                    for (x, d) in self.x.iter_mut().zip(delta) {
                        *x += d;
                    }
                    None
                }
                Err(e) => Some(e),
            };
            let info = lq.qp.info();
            self.info.iterations += info.iterations;
            self.info.fallbacks += u32::from(info.fallback);
            if let Some(e) = failed {
                return Err(e);
            }
            // Hold this level's bands relaxed by exactly the violation left.
            for (i, held) in self.held_bands[k].iter_mut().enumerate() {
                let ax: f64 = row(&level.bands.a, n, i)
                    .iter()
                    .zip(&self.x)
                    .map(|(a, x)| a * x)
                    .sum();
                let sides = lq.bands[i];
                *held = (
                    if sides.lower {
                        level.bands.lower[i].min(ax)
                    } else {
                        f64::NEG_INFINITY
                    },
                    if sides.upper {
                        level.bands.upper[i].max(ax)
                    } else {
                        f64::INFINITY
                    },
                );
            }
        }
        Ok(&self.x)
    }

    /// The data's dimensions match the solver's, and the band bounds that exist are finite
    /// and ordered.
    fn check(
        &self,
        hard_eq: &DenseRows,
        hard_ineq: &DenseRows,
        levels: &[PriorityLevel],
    ) -> Result<(), QpError> {
        let n = self.n;
        let bad = |what: &str| QpError::Update(format!("{what} do not match the dimensions"));
        if hard_eq.a.len() != self.hard_eq * n
            || hard_eq.b.len() != self.hard_eq
            || hard_ineq.a.len() != self.hard_ineq * n
            || hard_ineq.b.len() != self.hard_ineq
        {
            return Err(bad("hard rows"));
        }
        if levels.len() != self.levels.len()
            || levels.iter().zip(&self.levels).any(|(l, lq)| {
                let (me, mb) = (lq.equalities, lq.bands.len());
                l.rows.a.len() != me * n
                    || l.rows.b.len() != me
                    || l.weights.len() != me
                    || l.bands.a.len() != mb * n
                    || l.bands.lower.len() != mb
                    || l.bands.upper.len() != mb
                    || l.band_weights.len() != mb
            })
        {
            return Err(bad("levels"));
        }
        for (k, (l, lq)) in levels.iter().zip(&self.levels).enumerate() {
            for (i, sides) in lq.bands.iter().enumerate() {
                let (lo, hi) = (l.bands.lower[i], l.bands.upper[i]);
                let lo_ok = !sides.lower || lo.is_finite();
                let hi_ok = !sides.upper || hi.is_finite();
                if !(lo_ok && hi_ok) || (sides.lower && sides.upper && lo > hi) {
                    return Err(QpError::Update(format!(
                        "level {} band row {i}: bounds [{lo}, {hi}]",
                        k + 1
                    )));
                }
            }
        }
        Ok(())
    }
}

/// Row `i` of a row-major matrix with `n` columns.
fn row(a: &[f64], n: usize, i: usize) -> &[f64] {
    &a[i * n..(i + 1) * n]
}
