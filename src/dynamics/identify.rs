//! Identification of the dynamic parameters from joint torques (seed 000, appendix, eqs. 10–12).
//!
//! τ is linear in each link's ten inertial parameters taken about the link origin, in the link
//! frame: the mass m, the first moment h = m c (3), and the inertia about the origin I_o (6)
//! (Atkeson, An and Hollerbach 1986). So τ = Y(q, q̇, q̈) π, and the gravity torques alone
//! G(q) = Y_g(q) φ with φ the four barycentric parameters (m, h) per link. Friction adds two
//! parameters per joint: τ_f = f_v q̇ + f_c sign(q̇).
//!
//! The fits are ridge-regularized least squares, π̂ = (YᵀY + λ²I)⁻¹Yᵀτ, with the columns scaled
//! to unit norm first so that λ means the same for masses and inertias: parameter combinations
//! that the data cannot see (a regressor's null space: the base link, products of inertia a
//! planar motion never excites) shrink to zero instead of blowing up, while the combinations
//! that matter for the torques are fitted. Only those combinations are meaningful; the raw
//! parameters of an identified model are not the URDF's.
use super::{drive, DynamicsError, Motion};
use crate::robot::{JointKind, RobotModel};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Parameters per link in [`LinkParams::to_vector`] order.
pub const PARAMS_PER_LINK: usize = 10;
/// Barycentric (gravity) parameters per link: m, h.
pub(crate) const GRAVITY_PARAMS_PER_LINK: usize = 4;
/// The default ridge parameter λ (on unit-norm columns).
pub const DEFAULT_RIDGE: f64 = 1e-6;

/// A link's inertial parameters in the linear form, link frame, about the link origin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkParams {
    /// Mass m, kg.
    pub mass: f64,
    /// First moment h = m·c, kg·m.
    pub first_moment: [f64; 3],
    /// Inertia about the link origin [Ixx, Ixy, Ixz, Iyy, Iyz, Izz], kg·m².
    pub inertia: [f64; 6],
}

impl LinkParams {
    /// From a URDF `<inertial>` (mass, centre-of-mass frame, inertia about the centre of mass),
    /// by the parallel-axis theorem.
    pub fn from_inertial(i: &crate::robot::Inertial) -> LinkParams {
        let c = i.origin.translation.vector;
        let r = i.origin.rotation.to_rotation_matrix();
        let io = r.matrix() * i.inertia * r.matrix().transpose()
            + i.mass * (Matrix3::identity() * c.norm_squared() - c * c.transpose());
        let h = c * i.mass;
        LinkParams {
            mass: i.mass,
            first_moment: [h.x, h.y, h.z],
            inertia: [
                io[(0, 0)],
                io[(0, 1)],
                io[(0, 2)],
                io[(1, 1)],
                io[(1, 2)],
                io[(2, 2)],
            ],
        }
    }

    /// [m, hx, hy, hz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz].
    pub fn to_vector(&self) -> [f64; PARAMS_PER_LINK] {
        let [hx, hy, hz] = self.first_moment;
        let [a, b, c, d, e, f] = self.inertia;
        [self.mass, hx, hy, hz, a, b, c, d, e, f]
    }

    /// The inverse of [`to_vector`](Self::to_vector).
    pub fn from_vector(v: &[f64]) -> LinkParams {
        LinkParams {
            mass: v[0],
            first_moment: [v[1], v[2], v[3]],
            inertia: [v[4], v[5], v[6], v[7], v[8], v[9]],
        }
    }

    fn h(&self) -> Vector3<f64> {
        Vector3::from(self.first_moment)
    }

    fn inertia_matrix(&self) -> Matrix3<f64> {
        let [a, b, c, d, e, f] = self.inertia;
        Matrix3::new(a, b, c, b, d, e, c, e, f)
    }
}

/// Identified (or URDF) dynamics: one [`LinkParams`] per link, friction per joint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DynamicsParams {
    /// Link names, in the URDF's link order.
    pub links: Vec<String>,
    /// Parameters of each link.
    pub params: Vec<LinkParams>,
    /// Independent joint names, column order.
    pub joints: Vec<String>,
    /// Viscous friction per joint, N·m·s/rad (or N·s/m).
    pub viscous: Vec<f64>,
    /// Coulomb friction per joint, N·m (or N).
    pub coulomb: Vec<f64>,
}

impl DynamicsParams {
    /// The URDF's own parameters, without friction (massless links get zeros).
    pub fn from_urdf(model: &RobotModel) -> DynamicsParams {
        let zero = LinkParams {
            mass: 0.0,
            first_moment: [0.0; 3],
            inertia: [0.0; 6],
        };
        let n = model.dof();
        DynamicsParams {
            links: model.links().iter().map(|l| l.name.clone()).collect(),
            params: model
                .links()
                .iter()
                .map(|l| {
                    l.inertial
                        .as_ref()
                        .map_or(zero.clone(), LinkParams::from_inertial)
                })
                .collect(),
            joints: model
                .independent_joints()
                .iter()
                .map(|&j| model.joints()[j].name.clone())
                .collect(),
            viscous: vec![0.0; n],
            coulomb: vec![0.0; n],
        }
    }

    /// Whether these parameters belong to `model` (same links and joints, same order).
    pub fn fits(&self, model: &RobotModel) -> Result<(), String> {
        let links: Vec<&str> = model.links().iter().map(|l| l.name.as_str()).collect();
        if self
            .links
            .iter()
            .map(String::as_str)
            .ne(links.iter().copied())
            || self.params.len() != links.len()
        {
            return Err(format!(
                "the parameters are for the links [{}], {} has [{}]",
                self.links.join(", "),
                model.source(),
                links.join(", ")
            ));
        }
        let joints: Vec<&str> = model
            .independent_joints()
            .iter()
            .map(|&j| model.joints()[j].name.as_str())
            .collect();
        if self
            .joints
            .iter()
            .map(String::as_str)
            .ne(joints.iter().copied())
            || self.viscous.len() != joints.len()
            || self.coulomb.len() != joints.len()
        {
            return Err(format!(
                "the parameters are for the joints [{}], {} has [{}]",
                self.joints.join(", "),
                model.source(),
                joints.join(", ")
            ));
        }
        Ok(())
    }
}

/// The sign of a velocity, 0 at rest (Coulomb friction's direction).
fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The outward pass of the RNEA: each link's pose, and its angular velocity ω, angular
/// acceleration α and origin's linear acceleration a_o (gravity as an upward acceleration of
/// the root), root axes; each joint's axis. It depends on the motion only, not on the
/// parameters, so a regressor computes it once for all its columns.
struct LinkMotion {
    poses: Vec<nalgebra::Isometry3<f64>>,
    axes: Vec<Vector3<f64>>,
    w: Vec<Vector3<f64>>,
    wd: Vec<Vector3<f64>>,
    a: Vec<Vector3<f64>>,
}

fn link_motion(
    model: &RobotModel,
    motion: &Motion<'_>,
    gravity: &Vector3<f64>,
) -> Result<LinkMotion, DynamicsError> {
    let Motion { q, qd, qdd } = *motion;
    let poses = model.forward_kinematics(q)?;
    super::check(model, "velocity", qd)?;
    super::check(model, "acceleration", qdd)?;
    let links = model.links().len();
    let mut w = vec![Vector3::zeros(); links];
    let mut wd = vec![Vector3::zeros(); links];
    let mut a = vec![Vector3::zeros(); links];
    a[model.root()] = -gravity;
    let mut axes = vec![Vector3::zeros(); model.joints().len()];
    for (k, j) in model.joints().iter().enumerate() {
        let (p, c) = (j.parent, j.child);
        let axis = (poses[p] * j.origin).rotation * j.axis;
        axes[k] = axis;
        let r = poses[c].translation.vector - poses[p].translation.vector;
        let (td, tdd) = drive(model, k).map_or((0.0, 0.0), |(col, f)| (f * qd[col], f * qdd[col]));
        w[c] = w[p];
        wd[c] = wd[p];
        a[c] = a[p] + wd[p].cross(&r) + w[p].cross(&w[p].cross(&r));
        match j.kind {
            JointKind::Revolute | JointKind::Continuous => {
                w[c] += axis * td;
                wd[c] += axis * tdd + w[p].cross(&(axis * td));
            }
            JointKind::Prismatic => {
                a[c] += axis * tdd + 2.0 * w[p].cross(&(axis * td));
            }
            _ => {}
        }
    }
    Ok(LinkMotion {
        poses,
        axes,
        w,
        wd,
        a,
    })
}

/// The inward pass of the RNEA: the joint torques of `params` moving as `m`.
fn joint_torques(model: &RobotModel, m: &LinkMotion, params: &[LinkParams]) -> DVector<f64> {
    let links = model.links().len();
    let mut f = vec![Vector3::zeros(); links];
    let mut n = vec![Vector3::zeros(); links];
    for (i, p) in params.iter().enumerate().take(links) {
        let r = m.poses[i].rotation.to_rotation_matrix();
        let h = r * p.h();
        let io = r.matrix() * p.inertia_matrix() * r.matrix().transpose();
        let (w, wd, a) = (m.w[i], m.wd[i], m.a[i]);
        f[i] = p.mass * a + wd.cross(&h) + w.cross(&w.cross(&h));
        n[i] = io * wd + w.cross(&(io * w)) + h.cross(&a);
    }
    let mut tau_joint = vec![0.0; model.joints().len()];
    for (k, j) in model.joints().iter().enumerate().rev() {
        let (p, c) = (j.parent, j.child);
        tau_joint[k] = match j.kind {
            JointKind::Revolute | JointKind::Continuous => m.axes[k].dot(&n[c]),
            JointKind::Prismatic => m.axes[k].dot(&f[c]),
            _ => 0.0,
        };
        let r = m.poses[c].translation.vector - m.poses[p].translation.vector;
        let (fc, nc) = (f[c], n[c]);
        f[p] += fc;
        n[p] += nc + r.cross(&fc);
    }
    let mut tau = DVector::zeros(model.dof());
    for (k, t) in tau_joint.iter().enumerate() {
        if let Some((col, factor)) = drive(model, k) {
            tau[col] += factor * t;
        }
    }
    tau
}

/// τ = M q̈ + C q̇ + G for per-link parameters in the linear form (friction not included):
/// the RNEA with each link's wrench about its origin,
/// f = m a_o + α × h + ω × (ω × h), n = I_o α + ω × (I_o ω) + h × a_o (root axes).
pub fn rnea_linear(
    model: &RobotModel,
    params: &[LinkParams],
    motion: &Motion<'_>,
    gravity: &Vector3<f64>,
) -> Result<DVector<f64>, DynamicsError> {
    Ok(joint_torques(
        model,
        &link_motion(model, motion, gravity)?,
        params,
    ))
}

/// The first `per_link` columns of each link's block of the regressor: one outward pass,
/// then one inward pass per unit parameter (τ is linear in the parameters).
fn regressor_columns(
    model: &RobotModel,
    motion: &Motion<'_>,
    gravity: &Vector3<f64>,
    per_link: usize,
) -> Result<DMatrix<f64>, DynamicsError> {
    let m = link_motion(model, motion, gravity)?;
    let links = model.links().len();
    let mut y = DMatrix::zeros(model.dof(), per_link * links);
    let zero = LinkParams::from_vector(&[0.0; PARAMS_PER_LINK]);
    let mut params = vec![zero.clone(); links];
    for l in 0..links {
        for k in 0..per_link {
            let mut unit = [0.0; PARAMS_PER_LINK];
            unit[k] = 1.0;
            params[l] = LinkParams::from_vector(&unit);
            y.set_column(per_link * l + k, &joint_torques(model, &m, &params));
        }
        params[l] = zero.clone();
    }
    Ok(y)
}

/// The full regressor Y(q, q̇, q̈): n × 10·links, column 10·l + k the torque of a unit value of
/// link l's parameter k (order of [`LinkParams::to_vector`]), so τ = Y π.
pub fn regressor(
    model: &RobotModel,
    motion: &Motion<'_>,
    gravity: &Vector3<f64>,
) -> Result<DMatrix<f64>, DynamicsError> {
    regressor_columns(model, motion, gravity, PARAMS_PER_LINK)
}

/// The gravity regressor Y_g(q): n × 4·links, G(q) = Y_g φ with φ = (m, h) per link (the
/// first four parameters of each link; at rest the inertia's columns vanish).
pub(crate) fn gravity_regressor(
    model: &RobotModel,
    q: &[f64],
    gravity: &Vector3<f64>,
) -> Result<DMatrix<f64>, DynamicsError> {
    let zero = vec![0.0; model.dof()];
    let motion = Motion {
        q,
        qd: &zero,
        qdd: &zero,
    };
    regressor_columns(model, &motion, gravity, GRAVITY_PARAMS_PER_LINK)
}

/// Ridge least squares on unit-norm columns: argmin ‖Yπ − τ‖² + λ²‖Dπ‖², D the column norms.
/// Columns that are zero (parameters no sample moves) get 0.
pub fn ridge(y: &DMatrix<f64>, tau: &DVector<f64>, lambda: f64) -> DVector<f64> {
    let norms: Vec<f64> = (0..y.ncols()).map(|c| y.column(c).norm()).collect();
    let mut scaled = y.clone();
    for (c, &s) in norms.iter().enumerate() {
        if s > 0.0 {
            scaled.column_mut(c).scale_mut(1.0 / s);
        }
    }
    let mut a = scaled.transpose() * &scaled;
    for c in 0..a.ncols() {
        a[(c, c)] += if norms[c] > 0.0 { lambda * lambda } else { 1.0 };
    }
    let rhs = scaled.transpose() * tau;
    let x = match a.clone().cholesky() {
        Some(ch) => ch.solve(&rhs),
        None => a.svd(true, true).solve(&rhs, 1e-14).unwrap_or(rhs * 0.0),
    };
    DVector::from_iterator(
        x.len(),
        x.iter()
            .zip(&norms)
            .map(|(v, &s)| if s > 0.0 { v / s } else { 0.0 }),
    )
}

/// One recorded sample: joint positions, velocities, accelerations and measured torques
/// (column order of the model's independent joints).
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Positions.
    pub q: Vec<f64>,
    /// Velocities.
    pub qd: Vec<f64>,
    /// Accelerations.
    pub qdd: Vec<f64>,
    /// Measured joint torques.
    pub tau: Vec<f64>,
}

/// Settings of [`identify`].
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifyOptions {
    /// Ridge parameter λ on unit-norm regressor columns.
    pub ridge: f64,
    /// A sample is static (used for the gravity fit) when every |q̇| is below this (rad/s)…
    pub static_velocity: f64,
    /// …and every |q̈| below this (rad/s²).
    pub static_acceleration: f64,
    /// Gravity in the root frame.
    pub gravity: Vector3<f64>,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        IdentifyOptions {
            ridge: DEFAULT_RIDGE,
            static_velocity: 1e-3,
            static_acceleration: 1e-2,
            gravity: super::standard_gravity(),
        }
    }
}

/// What [`identify`] fitted, and how well.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IdentifyReport {
    /// Static samples (gravity fit).
    pub static_samples: usize,
    /// Moving samples (inertia and friction fit).
    pub moving_samples: usize,
    /// RMS torque residual of the gravity fit per joint (N·m).
    pub gravity_rms: Vec<f64>,
    /// RMS torque residual of the full model on the moving samples per joint (N·m).
    pub full_rms: Vec<f64>,
    /// The ridge parameter used.
    pub ridge: f64,
}

/// Identified dynamics: the gravity parameters fitted on static samples, and the inertial
/// and friction parameters fitted on moving ones after the gravity estimate is subtracted
/// (the appendix's two steps).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IdentifiedDynamics {
    /// The inertial parameters (their masses and first moments act through the motion only:
    /// gravity is [`gravity`](Self::gravity)'s), and the friction.
    pub inertial: DynamicsParams,
    /// The barycentric parameters (m, hx, hy, hz) of each link, for G(q) = Y_g φ.
    pub gravity: Vec<[f64; GRAVITY_PARAMS_PER_LINK]>,
    /// Gravity in the root frame during identification, m/s².
    pub gravity_vector: [f64; 3],
    /// The fit's report.
    pub report: IdentifyReport,
}

/// Why the parameters cannot be identified.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    /// Too few static samples for the gravity fit.
    #[error("{found} static samples (every |q̇| below {velocity} and |q̈| below {acceleration}): the gravity fit needs at least {needed}; hold the robot still at more poses")]
    TooFewStatic {
        /// Found.
        found: usize,
        /// Needed.
        needed: usize,
        /// The velocity threshold.
        velocity: f64,
        /// The acceleration threshold.
        acceleration: f64,
    },
    /// No moving sample for the inertia fit.
    #[error("no moving sample: the inertial fit needs the robot in motion")]
    NoMoving,
    /// The dynamics could not be evaluated at a sample.
    #[error("sample at t = {t} s: {source}")]
    Sample {
        /// The sample's time.
        t: f64,
        /// What failed.
        #[source]
        source: DynamicsError,
    },
}

fn rms_per_joint(residuals: &[Vec<f64>], n: usize) -> Vec<f64> {
    (0..n)
        .map(|j| {
            let s: f64 = residuals.iter().map(|r| r[j] * r[j]).sum();
            (s / residuals.len().max(1) as f64).sqrt()
        })
        .collect()
}

/// Fits the dynamics of `model` to `samples` (seed 000, appendix): φ from the static samples
/// by ridge least squares on Y_g(q); then, with the gravity estimate subtracted, π and the
/// friction from the moving samples on Y(q, q̇, q̈) without gravity.
pub fn identify(
    model: &RobotModel,
    samples: &[Sample],
    options: &IdentifyOptions,
) -> Result<IdentifiedDynamics, IdentifyError> {
    identify_split(model, samples, samples, options)
}

/// [`identify`] with the gravity fitted on the static samples of `stops` (a run that stops
/// at poses, the appendix's first mode) and the inertia and friction on the moving samples of
/// `moving` (the same trajectories executed without stopping): transients between stops,
/// whose accelerations differentiation estimates poorly, stay out of the inertial fit.
pub fn identify_split(
    model: &RobotModel,
    stops: &[Sample],
    moving: &[Sample],
    options: &IdentifyOptions,
) -> Result<IdentifiedDynamics, IdentifyError> {
    let n = model.dof();
    let links = model.links().len();
    let is_static = |s: &Sample| {
        s.qd.iter().all(|v| v.abs() < options.static_velocity)
            && s.qdd.iter().all(|v| v.abs() < options.static_acceleration)
    };
    let stat: Vec<&Sample> = stops.iter().filter(|s| is_static(s)).collect();
    let moving: Vec<&Sample> = moving.iter().filter(|s| !is_static(s)).collect();
    let needed = (GRAVITY_PARAMS_PER_LINK * links)
        .div_ceil(n.max(1))
        .clamp(2, 10);
    if stat.len() < needed {
        return Err(IdentifyError::TooFewStatic {
            found: stat.len(),
            needed,
            velocity: options.static_velocity,
            acceleration: options.static_acceleration,
        });
    }
    if moving.is_empty() {
        return Err(IdentifyError::NoMoving);
    }
    let at = |s: &Sample| {
        let t = s.t;
        move |source| IdentifyError::Sample { t, source }
    };
    // Step 1: gravity.
    let mut yg = DMatrix::zeros(n * stat.len(), GRAVITY_PARAMS_PER_LINK * links);
    let mut tg = DVector::zeros(n * stat.len());
    for (k, s) in stat.iter().enumerate() {
        let y = gravity_regressor(model, &s.q, &options.gravity).map_err(at(s))?;
        yg.view_mut((n * k, 0), (n, y.ncols())).copy_from(&y);
        tg.rows_mut(n * k, n).copy_from_slice(&s.tau);
    }
    let phi = ridge(&yg, &tg, options.ridge);
    let gres = &yg * &phi - &tg;
    let gravity_rms = rms_per_joint(
        &(0..stat.len())
            .map(|k| gres.rows(n * k, n).iter().copied().collect())
            .collect::<Vec<_>>(),
        n,
    );
    // Step 2: inertia and friction on the moving samples, gravity subtracted.
    let cols = PARAMS_PER_LINK * links + 2 * n;
    let mut yf = DMatrix::zeros(n * moving.len(), cols);
    let mut tf = DVector::zeros(n * moving.len());
    for (k, s) in moving.iter().enumerate() {
        let motion = Motion {
            q: &s.q,
            qd: &s.qd,
            qdd: &s.qdd,
        };
        let y = regressor(model, &motion, &Vector3::zeros()).map_err(at(s))?;
        yf.view_mut((n * k, 0), (n, y.ncols())).copy_from(&y);
        for j in 0..n {
            yf[(n * k + j, PARAMS_PER_LINK * links + j)] = s.qd[j];
            yf[(n * k + j, PARAMS_PER_LINK * links + n + j)] = sign(s.qd[j]);
        }
        let g = gravity_regressor(model, &s.q, &options.gravity).map_err(at(s))? * &phi;
        for j in 0..n {
            tf[n * k + j] = s.tau[j] - g[j];
        }
    }
    let pi = ridge(&yf, &tf, options.ridge);
    let fres = &yf * &pi - &tf;
    let full_rms = rms_per_joint(
        &(0..moving.len())
            .map(|k| fres.rows(n * k, n).iter().copied().collect())
            .collect::<Vec<_>>(),
        n,
    );
    let mut inertial = DynamicsParams::from_urdf(model);
    for l in 0..links {
        inertial.params[l] =
            LinkParams::from_vector(&pi.as_slice()[PARAMS_PER_LINK * l..PARAMS_PER_LINK * (l + 1)]);
    }
    let base = PARAMS_PER_LINK * links;
    inertial.viscous = pi.as_slice()[base..base + n].to_vec();
    inertial.coulomb = pi.as_slice()[base + n..base + 2 * n].to_vec();
    let gravity = (0..links)
        .map(|l| {
            let v = &phi.as_slice()[GRAVITY_PARAMS_PER_LINK * l..GRAVITY_PARAMS_PER_LINK * (l + 1)];
            [v[0], v[1], v[2], v[3]]
        })
        .collect();
    Ok(IdentifiedDynamics {
        inertial,
        gravity,
        gravity_vector: [options.gravity.x, options.gravity.y, options.gravity.z],
        report: IdentifyReport {
            static_samples: stat.len(),
            moving_samples: moving.len(),
            gravity_rms,
            full_rms,
            ridge: options.ridge,
        },
    })
}

impl IdentifiedDynamics {
    /// The torques the identified model predicts for a motion: Y_g φ + RNEA(π, no gravity)
    /// + friction.
    pub fn torques(
        &self,
        model: &RobotModel,
        motion: &Motion<'_>,
    ) -> Result<DVector<f64>, DynamicsError> {
        let g = Vector3::from(self.gravity_vector);
        let phi = DVector::from_iterator(
            GRAVITY_PARAMS_PER_LINK * self.gravity.len(),
            self.gravity.iter().flatten().copied(),
        );
        let mut tau = gravity_regressor(model, motion.q, &g)? * phi
            + rnea_linear(model, &self.inertial.params, motion, &Vector3::zeros())?;
        for j in 0..tau.len() {
            tau[j] += self.inertial.viscous[j] * motion.qd[j]
                + self.inertial.coulomb[j] * sign(motion.qd[j]);
        }
        Ok(tau)
    }

    /// Whether these parameters belong to `model`.
    pub fn fits(&self, model: &RobotModel) -> Result<(), String> {
        self.inertial.fits(model)?;
        if self.gravity.len() != model.links().len() {
            return Err("the gravity parameters do not match the links".into());
        }
        Ok(())
    }
}
