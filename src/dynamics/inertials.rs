//! Physical consistency of a URDF's `<inertial>`s: what the dynamics would silently get
//! wrong (a negative mass, an inertia no rigid body can have).
use crate::robot::RobotModel;
use nalgebra::SymmetricEigen;
use std::fmt;

/// One non-physical `<inertial>`, naming the link.
#[derive(Clone, Debug, PartialEq)]
pub struct InertialProblem {
    /// The link, as named in the URDF.
    pub link: String,
    /// What is wrong, in the URDF's terms.
    pub what: String,
}

impl fmt::Display for InertialProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "link '{}': {}", self.link, self.what)
    }
}

/// Every link whose mass is not positive (a massless link is given by omitting
/// `<inertial>`, or by mass 0 with a zero inertia), whose inertia is not positive definite,
/// or whose principal moments violate the triangle inequality (I₁ + I₂ ≥ I₃ for every
/// ordering, which any distribution of mass satisfies), with a relative tolerance of 1e-9 for
/// the rounding of published values.
pub fn check_inertials(model: &RobotModel) -> Vec<InertialProblem> {
    let mut problems = Vec::new();
    for link in model.links() {
        let Some(inertial) = &link.inertial else {
            continue;
        };
        let mut problem = |what: String| {
            problems.push(InertialProblem {
                link: link.name.clone(),
                what,
            })
        };
        let m = inertial.mass;
        let i = inertial.inertia;
        let scale = i.abs().max();
        if !(m.is_finite() && i.iter().all(|x| x.is_finite())) {
            problem("the mass or inertia is not a finite number".into());
            continue;
        }
        if m < 0.0 {
            problem(format!("mass {m} kg is negative"));
            continue;
        }
        if m == 0.0 {
            if scale > 0.0 {
                problem(
                    "mass 0 kg with a non-zero inertia (omit <inertial> for a massless link)"
                        .into(),
                );
            }
            continue;
        }
        let eig = SymmetricEigen::new(i).eigenvalues;
        let mut p = [eig[0], eig[1], eig[2]];
        p.sort_by(f64::total_cmp);
        let tol = 1e-9 * scale.max(f64::MIN_POSITIVE);
        if p[0] <= tol {
            problem(format!(
                "the inertia is not positive definite (principal moments {:.6e}, {:.6e}, {:.6e} kg·m²)",
                p[0], p[1], p[2]
            ));
        } else if p[0] + p[1] < p[2] - tol {
            problem(format!(
                "the principal moments {:.6e}, {:.6e}, {:.6e} kg·m² violate the triangle inequality ({:.6e} + {:.6e} < {:.6e}): no rigid body has this inertia",
                p[0], p[1], p[2], p[0], p[1], p[2]
            ));
        }
    }
    problems
}
