//! `tasl run --gripper JOINT`: the options of the dual-mode gripper (seed 001, section 4.4) on
//! a joint of the task, run by the library (`tasl::backends::gripper`); `gripper.csv`
//! records it.

use super::parse::{parse_finite, parse_positive};
use clap::Args;
use tasl::backends::gripper::{GraspedObject, GripperConfig, GripperSettings};

/// The gripper options of `tasl run`.
#[derive(Debug, Clone, Default, Args)]
pub struct GripperArgs {
    /// Run the dual-mode gripper controller on this joint (a prismatic finger, or the leading
    /// joint of a mimic pair); its targets come from the scalar inputs `grip_width` and
    /// `grip_force` (e.g. streamed), its measured force from `grip_force_measured`.
    #[arg(long = "gripper", value_name = "JOINT")]
    pub gripper: Option<String>,
    /// With --gripper: the gripper width per unit of the joint's position (2 for a symmetric
    /// mimic pair of fingers).
    #[arg(long = "gripper-scale", value_name = "F", default_value_t = 1.0, value_parser = parse_positive, requires = "gripper")]
    pub gripper_scale: f64,
    /// With --gripper: the scalar inputs of the target width, the target force and the
    /// measured force.
    #[arg(long = "gripper-inputs", value_name = "WIDTH,FORCE,MEASURED", value_parser = parse_inputs, requires = "gripper")]
    pub gripper_inputs: Option<(String, String, String)>,
    /// With --gripper: the controller's rate (Hz).
    #[arg(long = "gripper-rate", value_name = "HZ", default_value_t = 25.0, value_parser = parse_positive, requires = "gripper")]
    pub gripper_rate: f64,
    /// With --gripper: the contact threshold (N; force control when both the target and the
    /// measured force are below it; grip forces are negative).
    #[arg(long = "gripper-threshold", value_name = "N", default_value_t = -0.5, allow_negative_numbers = true, value_parser = parse_finite, requires = "gripper")]
    pub gripper_threshold: f64,
    /// With --gripper: a simulated compliant object between the fingers, its width (m) and
    /// stiffness (N/m); it feeds the measured-force input.
    #[arg(long = "grip-object", value_name = "WIDTH,STIFFNESS", value_parser = parse_object, requires = "gripper")]
    pub grip_object: Option<GraspedObject>,
}

fn parse_inputs(s: &str) -> Result<(String, String, String), String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    match parts.as_slice() {
        [w, f, m] if !w.is_empty() && !f.is_empty() && !m.is_empty() => {
            Ok((w.to_string(), f.to_string(), m.to_string()))
        }
        _ => Err(format!(
            "expected WIDTH,FORCE,MEASURED input names, got `{s}`"
        )),
    }
}

fn parse_object(s: &str) -> Result<GraspedObject, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("expected WIDTH,STIFFNESS (m, N/m), got `{s}`"))?;
    match v.as_slice() {
        [w, k] if w.is_finite() && *w >= 0.0 && k.is_finite() && *k > 0.0 => Ok(GraspedObject {
            width: *w,
            stiffness: *k,
        }),
        _ => Err(format!(
            "expected WIDTH >= 0 and STIFFNESS > 0 (m, N/m), got `{s}`"
        )),
    }
}

/// The gripper's configuration, if `--gripper` is given.
pub fn config(args: &GripperArgs) -> Option<GripperConfig> {
    let joint = args.gripper.as_ref()?;
    let mut c = GripperConfig::new(joint);
    c.width_per_position = args.gripper_scale;
    if let Some((w, f, m)) = &args.gripper_inputs {
        (c.width_input, c.force_input, c.measured_input) = (w.clone(), f.clone(), m.clone());
    }
    c.settings = GripperSettings {
        period: 1.0 / args.gripper_rate,
        threshold: args.gripper_threshold,
        ..GripperSettings::default()
    };
    c.object = args.grip_object;
    Some(c)
}
