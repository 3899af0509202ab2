//! Lexicographic priorities: three levels on five variables against the analytic null-space
//! solution (Siciliano & Slotine's recursion with pseudo-inverses, computed here with
//! nalgebra's SVD), and a hard bound that the levels must respect.

use nalgebra::{DMatrix, DVector};
use tasl::solver::{DenseRows, LexicographicQp, PriorityLevel, SolverSettings};

fn level(rows: &[&[f64]], r: &[f64]) -> PriorityLevel {
    PriorityLevel {
        rows: DenseRows {
            a: rows.iter().flat_map(|row| row.iter().copied()).collect(),
            b: r.to_vec(),
        },
        weights: vec![1.0; r.len()],
        ..PriorityLevel::default()
    }
}

fn matrix(l: &PriorityLevel, n: usize) -> (DMatrix<f64>, DVector<f64>) {
    (
        DMatrix::from_row_slice(l.rows.b.len(), n, &l.rows.a),
        DVector::from_column_slice(&l.rows.b),
    )
}

fn pinv(m: &DMatrix<f64>) -> DMatrix<f64> {
    m.clone().pseudo_inverse(1e-10).unwrap()
}

/// x₁ = J₁⁺ r₁, then xₖ = xₖ₋₁ + (Jₖ Nₖ₋₁)⁺ (rₖ − Jₖ xₖ₋₁), Nₖ = Nₖ₋₁ − (Jₖ Nₖ₋₁)⁺ (Jₖ Nₖ₋₁).
fn null_space_solution(levels: &[PriorityLevel], n: usize) -> DVector<f64> {
    let mut x = DVector::zeros(n);
    let mut null = DMatrix::identity(n, n);
    for l in levels {
        let (j, r) = matrix(l, n);
        let jn = &j * &null;
        let jn_pinv = pinv(&jn);
        x += &jn_pinv * (r - &j * &x);
        null -= &jn_pinv * &jn;
    }
    x
}

fn three_levels() -> Vec<PriorityLevel> {
    vec![
        // Level 1: one row.
        level(&[&[1.0, 1.0, 0.0, 0.0, 0.5]], &[1.0]),
        // Level 2: two rows, one of which conflicts with level 1.
        level(
            &[&[1.0, 1.0, 0.0, 0.0, 0.5], &[0.0, 1.0, -1.0, 0.3, 0.0]],
            &[3.0, 2.0],
        ),
        // Level 3: every variable to a target: more rows than the freedom left.
        level(
            &[
                &[1.0, 0.0, 0.0, 0.0, 0.0],
                &[0.0, 1.0, 0.0, 0.0, 0.0],
                &[0.0, 0.0, 1.0, 0.0, 0.0],
                &[0.0, 0.0, 0.0, 1.0, 0.0],
                &[0.0, 0.0, 0.0, 0.0, 1.0],
            ],
            &[0.4, -0.3, 0.8, 0.1, -0.6],
        ),
    ]
}

#[test]
fn three_levels_match_the_null_space_solution() {
    let n = 5;
    let levels = three_levels();
    let expected = null_space_solution(&levels, n);
    let mut lex =
        LexicographicQp::new(n, 0, 0, &[1, 2, 5], 1e-10, &SolverSettings::default()).unwrap();
    let none = DenseRows::default();
    let x = lex.solve(&none, &none, &levels).unwrap().to_vec();
    for (a, b) in x.iter().zip(expected.iter()) {
        assert!((a - b).abs() < 1e-6, "{x:?} vs {expected}");
    }
    // Level 1 holds exactly despite level 2's conflicting row.
    let r1 = x[0] + x[1] + 0.5 * x[4];
    assert!((r1 - 1.0).abs() < 1e-9, "{r1}");
    // A flat weighted sum would give something else: the priorities matter here.
    let (j, r): (Vec<DMatrix<f64>>, Vec<DVector<f64>>) =
        levels.iter().map(|l| matrix(l, n)).unzip();
    let stacked = DMatrix::from_rows(
        &j.iter()
            .flat_map(|m| m.row_iter().map(|r| r.into_owned()).collect::<Vec<_>>())
            .collect::<Vec<_>>(),
    );
    let rhs = DVector::from_vec(r.iter().flat_map(|v| v.iter().copied()).collect());
    let flat = pinv(&stacked) * rhs;
    assert!((flat - &expected).norm() > 1e-2);
    // Solving again (warm) gives the same.
    let again = lex.solve(&none, &none, &levels).unwrap().to_vec();
    for (a, b) in again.iter().zip(&x) {
        assert!((a - b).abs() < 1e-9);
    }
}

#[test]
fn hard_bounds_hold_at_every_level() {
    // x₀ ≤ 0.2 as a hard row: level 1 then gets what it can within it.
    let n = 5;
    let levels = three_levels();
    let mut lex =
        LexicographicQp::new(n, 0, 1, &[1, 2, 5], 1e-10, &SolverSettings::default()).unwrap();
    let bound = DenseRows {
        a: vec![1.0, 0.0, 0.0, 0.0, 0.0],
        b: vec![0.2],
    };
    let x = lex
        .solve(&DenseRows::default(), &bound, &levels)
        .unwrap()
        .to_vec();
    assert!(x[0] <= 0.2 + 1e-9, "{x:?}");
    // Level 1 is still met exactly: x₁ and x₄ are free to do it.
    assert!((x[0] + x[1] + 0.5 * x[4] - 1.0).abs() < 1e-9);
    // Wrong dimensions are an error, not a panic.
    assert!(lex
        .solve(&DenseRows::default(), &bound, &levels[..2])
        .is_err());
}

/// The same levels on Clarabel, level by level, agree with the fast path.
#[test]
fn levels_on_clarabel_agree_with_the_fast_path() {
    use tasl::solver::{ClarabelQp, LevelShape};
    let n = 5;
    let levels = three_levels();
    let shapes: Vec<LevelShape> = [1, 2, 5]
        .iter()
        .map(|&m| LevelShape {
            equalities: m,
            bands: Vec::new(),
        })
        .collect();
    let bound = DenseRows {
        a: vec![1.0, 0.0, 0.0, 0.0, 0.0],
        b: vec![0.2],
    };
    for hard in [DenseRows::default(), bound] {
        let rows = hard.b.len();
        let mut fast =
            LexicographicQp::new(n, 0, rows, &[1, 2, 5], 1e-10, &SolverSettings::default())
                .unwrap();
        let mut ipm = LexicographicQp::<ClarabelQp>::with_shapes(
            n,
            0,
            rows,
            &shapes,
            1e-10,
            &SolverSettings::default(),
        )
        .unwrap();
        let none = DenseRows::default();
        let x = fast.solve(&none, &hard, &levels).unwrap().to_vec();
        let y = ipm.solve(&none, &hard, &levels).unwrap().to_vec();
        for (a, b) in x.iter().zip(&y) {
            assert!((a - b).abs() < 1e-7, "{x:?} vs {y:?}");
        }
    }
}

/// A band level: `x₂ ≤ −0.5` and `0.3 ≤ x₃` at level 2, against level 1's row and level 3's
/// targets. Level 2 meets both in level 1's null space; level 3 (every variable to a target
/// on the other side of the bands) is held at both bounds; Clarabel agrees.
#[test]
fn a_band_level_is_met_and_held_on_both_backends() {
    use tasl::solver::{BandRows, BandSides, ClarabelQp, LevelShape};
    let n = 5;
    let mut levels = three_levels();
    levels[1] = PriorityLevel {
        bands: BandRows {
            a: vec![
                0.0, 0.0, 1.0, 0.0, 0.0, //
                0.0, 0.0, 0.0, 1.0, 0.0,
            ],
            lower: vec![f64::NEG_INFINITY, 0.3],
            upper: vec![-0.5, f64::INFINITY],
        },
        band_weights: vec![1.0, 1.0],
        ..PriorityLevel::default()
    };
    let shapes = vec![
        LevelShape {
            equalities: 1,
            bands: Vec::new(),
        },
        LevelShape {
            equalities: 0,
            bands: vec![
                BandSides {
                    lower: false,
                    upper: true,
                },
                BandSides {
                    lower: true,
                    upper: false,
                },
            ],
        },
        LevelShape {
            equalities: 5,
            bands: Vec::new(),
        },
    ];
    let none = DenseRows::default();
    let settings = SolverSettings::default();
    let mut fast = LexicographicQp::<tasl::solver::ActiveSetQp>::with_shapes(
        n, 0, 0, &shapes, 1e-10, &settings,
    )
    .unwrap();
    let x = fast.solve(&none, &none, &levels).unwrap().to_vec();
    // Level 3 wants x₂ = 0.8 and x₃ = 0.1: both bands hold it at their bounds.
    assert!((x[2] + 0.5).abs() < 1e-8, "{x:?}");
    assert!((x[3] - 0.3).abs() < 1e-8, "{x:?}");
    assert!((x[0] + x[1] + 0.5 * x[4] - 1.0).abs() < 1e-9, "{x:?}");
    // The rest is the null-space solution of level 3 with x₂, x₃ fixed: x₀, x₁, x₄ as close
    // to (0.4, −0.3, −0.6) as the level-1 row allows.
    let j = DMatrix::from_row_slice(1, 3, &[1.0, 1.0, 0.5]);
    let target = DVector::from_column_slice(&[0.4, -0.3, -0.6]);
    let free = &target + pinv(&j) * (DVector::from_element(1, 1.0) - &j * &target);
    for (i, c) in [0, 1, 4].into_iter().enumerate() {
        assert!((x[c] - free[i]).abs() < 1e-7, "{x:?} against {free}");
    }
    let mut ipm =
        LexicographicQp::<ClarabelQp>::with_shapes(n, 0, 0, &shapes, 1e-10, &settings).unwrap();
    let y = ipm.solve(&none, &none, &levels).unwrap().to_vec();
    for (a, b) in x.iter().zip(&y) {
        assert!((a - b).abs() < 1e-7, "{x:?} vs {y:?}");
    }
    // A band whose bounds cross is refused, not solved.
    levels[1].bands.lower[1] = 0.3;
    levels[1].bands.upper[1] = 0.2;
    let mut both = shapes.clone();
    both[1].bands[1].upper = true;
    let mut crossed =
        LexicographicQp::<tasl::solver::ActiveSetQp>::with_shapes(n, 0, 0, &both, 1e-10, &settings)
            .unwrap();
    assert!(crossed.solve(&none, &none, &levels).is_err());
}
