//! The dual-mode gripper controller (seed 001, section 4.4): the switching rule, the output
//! limits across switches, anti-windup under saturation, and the closed loop against a
//! simulated compliant object (a spring, a motor with a first-order lag, a noisy force
//! estimate at the controller's 25 Hz).
use tasl::backends::gripper::{DualModeGripper, GripMode, GripperError, GripperSettings};
use tasl::support::random::SplitMix64;

#[test]
fn force_control_only_when_target_and_measurement_are_below_the_threshold() {
    let mut g = DualModeGripper::new(GripperSettings::default(), 0.05).unwrap();
    // (target force, measured force) → mode, with the seed's −0.5 N.
    for (fd, f, mode) in [
        (-5.0, -0.2, GripMode::Position),
        (-0.2, -5.0, GripMode::Position),
        (-5.0, -0.6, GripMode::Force),
        (-0.4, -0.6, GripMode::Position),
        (-5.0, -5.0, GripMode::Force),
        (0.0, 0.0, GripMode::Position),
    ] {
        g.update(0.05, fd, f).unwrap();
        assert_eq!(g.mode(), mode, "f_d {fd}, f {f}");
    }
    let err = g.update(0.05, f64::NAN, -1.0).unwrap_err();
    assert!(matches!(
        err,
        GripperError::NonFinite {
            what: "target force",
            ..
        }
    ));
    assert!(DualModeGripper::new(
        GripperSettings {
            period: 0.0,
            ..GripperSettings::default()
        },
        0.05
    )
    .is_err());
}

/// Random targets and measurements switching the mode back and forth: the command never moves
/// by more than max_speed·period and never leaves the range.
#[test]
fn the_command_never_jumps_across_switches() {
    let s = GripperSettings::default();
    let step = s.max_speed * s.period;
    let mut g = DualModeGripper::new(s.clone(), 0.05).unwrap();
    let mut seed = SplitMix64::new(3);
    let mut switches = 0;
    let mut last_mode = g.mode();
    let mut last = g.command();
    for _ in 0..5000 {
        let gd = 0.12 * seed.uniform() - 0.01;
        let fd = -10.0 * seed.uniform();
        let f = -10.0 * seed.uniform();
        let c = g.update(gd, fd, f).unwrap();
        assert!(
            (c - last).abs() <= step * (1.0 + 1e-12),
            "jump {} > {step}",
            (c - last).abs()
        );
        assert!(c >= s.width_range.0 && c <= s.width_range.1);
        switches += usize::from(g.mode() != last_mode);
        last_mode = g.mode();
        last = c;
    }
    assert!(switches > 500, "the modes alternated {switches} times");
}

/// A grip that cannot reach its force (the fingers on a rigid stop): the output saturates,
/// the integral stays bounded by step/K_I, and when the force becomes reachable the command
/// turns around at once instead of unwinding a huge integral.
#[test]
fn the_integral_does_not_wind_up_under_saturation() {
    let s = GripperSettings::default();
    let bound = s.max_speed * s.period / s.ki;
    let mut g = DualModeGripper::new(s.clone(), 0.05).unwrap();
    for _ in 0..2000 {
        g.update(0.05, -40.0, -1.0).unwrap();
        assert!(
            g.integral().abs() <= bound * (1.0 + 1e-12),
            "integral {}",
            g.integral()
        );
    }
    // Now the measured grip exceeds the target: within two updates the command opens.
    let before = g.command();
    g.update(0.05, -5.0, -8.0).unwrap();
    let after = g.update(0.05, -5.0, -8.0).unwrap();
    assert!(after > before, "opens at once: {before} → {after}");
}

/// The closed loop: an object 40 mm wide with a grip stiffness k, a motor that follows the
/// width command with a 20 ms lag (simulated at 1 kHz), a force estimate with ±0.05 N of noise
/// at 25 Hz. The policy asks for a 30 mm width (inside the object) and −5 N. The documented
/// behaviour (src/gripper.rs): within 0.5 s of the switch to force control the force is within
/// 5 % of its target and stays there; the overshoot is at most 5 % for k up to 2000 N/m, and
/// for stiffer objects at most the contact transient k·v·(T + τ) of the closing speed v.
#[test]
fn closed_loop_force_reaches_its_target_without_overshoot() {
    let s = GripperSettings::default();
    for k in [1000.0, 2000.0] {
        closed_loop(k, 0.25);
    }
    closed_loop(4000.0, 4000.0 * s.max_speed * (s.period + 0.02));
}

fn closed_loop(k: f64, allowed_overshoot: f64) {
    let s = GripperSettings::default();
    let object = 0.040;
    let (tau, h) = (0.02, 0.001);
    let mut width = 0.08;
    let mut g = DualModeGripper::new(s.clone(), width).unwrap();
    let mut seed = SplitMix64::new(9);
    let force = |w: f64| -k * (object - w).max(0.0);
    let mut switch_at = None;
    let mut worst_overshoot = 0.0f64;
    let mut settled_at = None;
    let per_update = (s.period / h).round() as usize;
    for k_update in 0..150 {
        let t = k_update as f64 * s.period;
        let measured = force(width) + 0.05 * (2.0 * seed.uniform() - 1.0);
        let cmd = g.update(0.030, -5.0, measured).unwrap();
        if g.mode() == GripMode::Force && switch_at.is_none() {
            switch_at = Some(t);
        }
        for _ in 0..per_update {
            width += h / tau * (cmd - width);
        }
        let f = force(width);
        if let Some(t0) = switch_at {
            worst_overshoot = worst_overshoot.max(-f - 5.0);
            let inside = (f + 5.0).abs() <= 0.25;
            match (inside, settled_at) {
                (true, None) => settled_at = Some(t - t0),
                (false, Some(_)) if t - t0 > 0.5 => panic!("left the 5 % band at t = {t}: {f} N"),
                (false, Some(_)) => settled_at = None,
                _ => {}
            }
        }
    }
    let settled = settled_at.expect("the force settles");
    eprintln!(
        "k = {k} N/m: force control from {:.2} s; within 5 % after {settled:.2} s; overshoot {worst_overshoot:.3} N",
        switch_at.unwrap()
    );
    assert!(settled <= 0.5, "k = {k}: settled after {settled} s");
    assert!(
        worst_overshoot <= allowed_overshoot,
        "k = {k}: overshoot {worst_overshoot} N"
    );
}
