//! Bad input never panics, for the file formats other than task files (those are in
//! `lang_fuzz.rs`): URDFs, demonstration CSVs and model files. Every shipped or generated file
//! is truncated at regular offsets and mutated one character at a time; each variant must load
//! or give an error, and whatever loads must survive the next step of the pipeline (kinematics
//! of every link, learning, generating) without a panic or a non-finite result.

use std::panic::{catch_unwind, AssertUnwindSafe};
use tasl::lfd::model::LearnedModel;
use tasl::lfd::synth::{synthesize, SynthConfig};
use tasl::lfd::{learn, Demonstration, LatentChoice, LearnOptions, PreprocessOptions};
use tasl::robot::RobotModel;

/// Truncations at every `step`-th byte that land on a character boundary.
fn truncations(text: &str, step: usize) -> impl Iterator<Item = (String, &str)> {
    (0..text.len())
        .step_by(step)
        .filter(|&cut| text.is_char_boundary(cut))
        .map(move |cut| (format!("cut at byte {cut}"), &text[..cut]))
}

/// Deletion, duplication and replacement of every `step`-th character.
fn mutations(text: &str, step: usize, replacements: &[char]) -> Vec<(String, String)> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    for (n, i) in (0..chars.len()).step_by(step).enumerate() {
        let mut del = chars.clone();
        del.remove(i);
        let mut dup = chars.clone();
        dup.insert(i, chars[i]);
        let mut rep = chars.clone();
        rep[i] = replacements[n % replacements.len()];
        for (kind, m) in [("delete", del), ("duplicate", dup), ("replace", rep)] {
            out.push((format!("{kind} at char {i}"), m.into_iter().collect()));
        }
    }
    out
}

/// Runs `f`, turning a panic into a test failure that shows the input.
fn no_panic<T>(what: &str, input: &str, f: impl FnOnce() -> T) -> T {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(v) => v,
        Err(_) => {
            let shown: String = input.chars().take(2000).collect();
            panic!("{what}: panicked on:\n-----\n{shown}\n-----")
        }
    }
}

/// Loads a URDF variant; if it loads, forward kinematics and Jacobians of every link at a
/// non-zero configuration must be finite.
fn urdf_variant(what: &str, text: &str) {
    no_panic(what, text, || {
        let Ok(robot) = RobotModel::from_str(text, "fuzz.urdf") else {
            return;
        };
        let q: Vec<f64> = (0..robot.dof()).map(|i| 0.1 + 0.05 * i as f64).collect();
        let poses = robot
            .forward_kinematics(&q)
            .expect("q has one value per joint");
        for (link, pose) in poses.iter().enumerate() {
            assert!(
                pose.translation.vector.iter().all(|x| x.is_finite())
                    && pose.rotation.coords.iter().all(|x| x.is_finite()),
                "{what}: non-finite pose of link {link}"
            );
            let j = robot.jacobian(&q, link).expect("link index in range");
            assert!(
                j.iter().all(|x| x.is_finite()),
                "{what}: non-finite Jacobian"
            );
        }
    });
}

#[test]
fn urdf_truncations_and_mutations_never_panic() {
    const REPLACEMENTS: [char; 10] = ['<', '>', '"', '/', '=', '-', '0', 'e', ' ', 'x'];
    let mut files: Vec<_> = std::fs::read_dir("urdf")
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "urdf"))
        .collect();
    files.sort();
    assert!(files.len() >= 3, "shipped URDFs not found");
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        RobotModel::from_str(&text, "fuzz.urdf").expect("the shipped file itself loads");
        for (what, t) in truncations(&text, 13) {
            urdf_variant(&format!("{} {what}", path.display()), t);
        }
        for (what, t) in mutations(&text, 17, &REPLACEMENTS) {
            urdf_variant(&format!("{} {what}", path.display()), &t);
        }
    }
}

#[test]
fn demonstration_csv_truncations_and_mutations_never_panic() {
    const REPLACEMENTS: [char; 10] = [',', '-', '.', 'e', '9', ' ', '\n', 'n', '"', '0'];
    // Five short demonstrations, so that each variant can be learned with the other four.
    let demos = synthesize(&SynthConfig {
        demos: 5,
        seed: 3,
        target_samples: Some(60),
        ..SynthConfig::default()
    });
    let options = LearnOptions {
        preprocess: PreprocessOptions {
            samples: 8,
            ..PreprocessOptions::default()
        },
        latent: LatentChoice::Fixed(2),
        ..LearnOptions::default()
    };
    let text = demos[0].to_csv_string(5);
    let others = &demos[1..];
    let mut learned = 0;
    let mut variant = |what: &str, t: &str| {
        no_panic(what, t, || {
            let Ok(d) = Demonstration::from_csv_str("fuzz.csv", t) else {
                return;
            };
            let mut set = vec![d];
            set.extend_from_slice(others);
            if let Ok((model, _)) = learn(&set, &options) {
                learned += 1;
                let g = model.generate(0.5, &[0.3, -0.2]);
                assert!(g.position.iter().all(|x| x.is_finite()), "{what}");
            }
        })
    };
    for (what, t) in truncations(&text, 29) {
        variant(&what, t);
    }
    for (what, t) in mutations(&text, 23, &REPLACEMENTS) {
        variant(&what, &t);
    }
    eprintln!("{learned} CSV variants learned");
    // The checks above only mean something if many variants get through to learning.
    assert!(learned > 100, "only {learned} variants were learned");
}

#[test]
fn model_file_truncations_and_mutations_never_panic() {
    const REPLACEMENTS: [char; 10] = ['"', ',', ']', '[', '-', 'e', '9', ':', '}', '0'];
    let demos = synthesize(&SynthConfig {
        demos: 4,
        seed: 5,
        target_samples: Some(60),
        ..SynthConfig::default()
    });
    let options = LearnOptions {
        preprocess: PreprocessOptions {
            samples: 5,
            ..PreprocessOptions::default()
        },
        latent: LatentChoice::Fixed(1),
        ..LearnOptions::default()
    };
    let (model, _) = learn(&demos, &options).unwrap();
    let text = model.to_json();
    let mut loaded = 0;
    let mut variant = |what: &str, t: &str| {
        no_panic(what, t, || {
            let Ok(m) = LearnedModel::from_json_str("fuzz.json", t) else {
                return;
            };
            loaded += 1;
            let (lo, hi) = m.xi_range();
            for xi in [lo - 1.0, lo, 0.5 * (lo + hi), hi, hi + 1.0] {
                let g = m.generate(xi, &vec![0.5; m.latent_dim()]);
                assert!(
                    g.position.iter().all(|x| x.is_finite()) && g.xidot.is_finite(),
                    "{what}: non-finite output at xi = {xi}"
                );
            }
        })
    };
    for (what, t) in truncations(&text, 41) {
        variant(&what, t);
    }
    for (what, t) in mutations(&text, 37, &REPLACEMENTS) {
        variant(&what, &t);
    }
    eprintln!("{loaded} model variants loaded");
    assert!(loaded > 50, "only {loaded} variants loaded");
}

#[test]
fn input_replay_csv_truncations_and_mutations_never_panic() {
    use tasl::control::{Controller, ControllerSettings};
    use tasl::runtime::replay::InputReplay;
    use tasl::runtime::{InputSource, JointState, Stepper, StepperSettings};
    const REPLACEMENTS: [char; 10] = [',', '-', '.', 'e', '9', ' ', '\n', 'n', '"', '\t'];
    let task = "feature s = 0\ninput target: scalar = 0\ninput pose: frame\n\
                constraint follow: error s - target gain 5\nduration 1\n";
    let loaded = tasl::lang::load_source(
        std::path::Path::new("fuzz.task"),
        task,
        std::path::Path::new("."),
        &[],
    )
    .unwrap();
    let ctrl = Controller::new(loaded.task, &ControllerSettings::default()).unwrap();
    let mut stepper = Stepper::new(ctrl, vec![], StepperSettings::default()).unwrap();
    let mut text = String::from("time,target,pose.x,pose.y,pose.z,pose.rx,pose.ry,pose.rz\n");
    for k in 0..20 {
        let t = k as f64 * 0.05;
        text += &format!("{t},{},0.1,0.2,0.3,0.0,{},0.5\n", t.sin(), 0.1 * t);
    }
    let mut parsed = 0;
    let mut variant = |what: &str, t: &str| {
        no_panic(what, t, || {
            let Ok(mut replay) = InputReplay::from_csv_str("fuzz.csv", t, stepper.controller())
            else {
                return;
            };
            parsed += 1;
            for k in 0..25 {
                let t = k as f64 * 0.04;
                replay.poll(t, &mut stepper);
                let step = stepper.step(t, JointState::positions(&[])).unwrap();
                if step.failure.is_some() {
                    assert!(stepper.velocities().iter().all(|v| *v == 0.0), "{what}");
                }
                assert!(stepper.velocities().iter().all(|v| v.is_finite()), "{what}");
                stepper.advance(0.04);
            }
        })
    };
    for (what, t) in truncations(&text, 17) {
        variant(&what, t);
    }
    for (what, t) in mutations(&text, 13, &REPLACEMENTS) {
        variant(&what, &t);
    }
    assert!(parsed > 50, "only {parsed} variants parsed");
}
