//! A signal group that never really varies: its tracker noise, scaled to the weight of the real
//! signals, must not silently take over the choice of M.
use nalgebra::{Rotation3, UnitQuaternion};
use tasl::lfd::synth::{synthesize, synthesize_linear, LinearSynthConfig, SynthConfig};
use tasl::lfd::{learn, LatentChoice, LearnOptions};
use tasl::support::random::SplitMix64 as Rng;

/// Demonstrations of the M = 3 ground truth (constant orientation) with tracker orientation
/// noise of `sigma` rad per axis on every sample from `first_noisy` on.
fn noisy_orientation(
    demos: usize,
    sigma: f64,
    first_noisy: usize,
) -> Vec<tasl::lfd::Demonstration> {
    let (mut demos, _) = synthesize_linear(&LinearSynthConfig {
        demos,
        samples_per_segment: 200,
        ..LinearSynthConfig::default()
    });
    let mut rng = Rng::new(99);
    for d in &mut demos {
        for q in d.orientation.iter_mut().skip(first_noisy) {
            let noise = Rotation3::new(rng.normal3(sigma));
            *q *= UnitQuaternion::from_rotation_matrix(&noise);
        }
    }
    demos
}

fn warnings(demos: &[tasl::lfd::Demonstration], latent: LatentChoice) -> (usize, Vec<String>) {
    let o = LearnOptions {
        latent,
        ..LearnOptions::default()
    };
    let (_, report) = learn(demos, &o).unwrap();
    (report.latent_dim, report.warnings)
}

#[test]
fn noise_only_orientation_warns_and_held_out_likelihood_finds_m_3() {
    let demos = noisy_orientation(20, 1e-3, 1);
    let (m_var, w) = warnings(&demos, LatentChoice::Variance(0.95));
    assert!(
        w.iter()
            .any(|w| w.contains("orientation group") && w.contains("noise level")),
        "M = {m_var}: {w:?}"
    );
    // The variance criterion is fooled (noise scaled to unit weight), the held-out one is not.
    assert!(m_var > 3, "M = {m_var}");
    let (m_auto, _) = warnings(&demos, LatentChoice::HeldOut);
    println!(
        "noise-only orientation: --variance 0.95 gives M = {m_var}, --latent auto M = {m_auto}"
    );
    assert_eq!(m_auto, 3);
}

#[test]
fn groups_that_really_vary_do_not_warn() {
    // The approach-and-contact demonstrations rotate by tenths of a radian.
    let demos = synthesize(&SynthConfig::default());
    let (_, w) = warnings(&demos, LatentChoice::Fixed(4));
    assert!(w.is_empty(), "{w:?}");
    // Without any orientation noise the group has no spread at all: nothing to warn about.
    let demos = noisy_orientation(8, 0.0, 0);
    let (_, w) = warnings(&demos, LatentChoice::Fixed(3));
    assert!(w.is_empty(), "{w:?}");
    // Held-out likelihood on noise-free ground truth finds M = 3 too.
    let (m, _) = warnings(&demos, LatentChoice::HeldOut);
    assert_eq!(m, 3);
}
