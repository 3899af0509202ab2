//! Demonstrations with a retract phase: approach → contact → retract (A = 3), and demonstrations
//! whose segment count does not match.
use tasl::lfd::preprocess::relative_pose;
use tasl::lfd::synth::{synthesize, SynthConfig};
use tasl::lfd::{learn, LatentChoice, LearnOptions, LfdError, PreprocessOptions};

fn with_retract(seed: u64, demos: usize) -> Vec<tasl::lfd::Demonstration> {
    synthesize(&SynthConfig {
        seed,
        demos,
        retract_duration: Some((1.0, 1.5)),
        ..SynthConfig::default()
    })
}

fn options(segments: usize) -> LearnOptions {
    LearnOptions {
        latent: LatentChoice::Fixed(3),
        preprocess: PreprocessOptions {
            segments,
            ..PreprocessOptions::default()
        },
        ..LearnOptions::default()
    }
}

#[test]
fn three_segments_are_detected_and_learned_over_0_to_3() {
    let demos = with_retract(4, 5);
    let o = options(3);
    let (model, report) = learn(&demos, &o).unwrap();
    assert_eq!(model.xi_range(), (0.0, 3.0));
    assert_eq!(model.data().xi.len(), 3 * o.preprocess.samples);
    for (d, r) in demos.iter().zip(&report.demonstrations) {
        let names: Vec<&str> = r.segments.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["approach", "contact", "retract"]);
        // Brute-force check of the boundaries against the raw wrench: the contact segment is
        // where |f| or |m| exceeds its threshold, the retract starts at the first free sample of a
        // run at least `debounce` long.
        let f = |i: usize| {
            d.force[i].norm() > o.preprocess.force_threshold
                || d.moment[i].norm() > o.preprocess.moment_threshold
        };
        let (c, e) = (r.segments[1].start_index, r.segments[2].start_index);
        assert_eq!(r.segments[1].end_index, e);
        assert!(!f(c - 1) && (c..c + 5).all(f), "contact start {c}");
        assert!(f(e - 1) && (e..e + 5).all(|i| !f(i)), "retract start {e}");
        assert!((e..d.len()).all(|i| !f(i)));
    }
    // The generated retract ends where the demonstrations end, on average, and lifts off.
    let (n, m) = (demos.len() as f64, model.latent_dim());
    let mean_end = demos
        .iter()
        .map(|d| *relative_pose(d).0.last().unwrap())
        .sum::<nalgebra::Vector3<f64>>()
        / n;
    let chi = vec![0.0; m];
    let end = model.generate(3.0, &chi).position;
    assert!((end - mean_end).norm() < 2e-3, "{end} vs {mean_end}");
    let contact_end = model.generate(2.0, &chi).position;
    // 3–5 cm lift (the demonstrations' initial frame is upside down: R0 = rot_x(π) · …).
    assert!((end - contact_end).norm() > 0.025, "{end} vs {contact_end}");
    // No force in the retract, full force in the contact.
    assert!(model.generate(2.5, &chi).force.norm() < 0.5);
    assert!(model.generate(1.5, &chi).force.norm() > 5.0);
}

#[test]
fn a_retract_is_not_learned_as_part_of_the_contact() {
    let demos = with_retract(4, 5);
    let err = learn(&demos, &options(2)).unwrap_err();
    let text = err.to_string();
    assert!(
        matches!(err, LfdError::SegmentCount { expected: 2, .. }),
        "{text}"
    );
    for d in &demos {
        assert!(text.contains(&format!("{}: 3", d.source)), "{text}");
    }
}

#[test]
fn different_segment_counts_name_each_file() {
    let mut demos = with_retract(4, 4);
    let mut plain = synthesize(&SynthConfig {
        seed: 9,
        demos: 1,
        ..SynthConfig::default()
    });
    plain[0].source = "no_retract.csv".into();
    demos.extend(plain);
    let err = learn(&demos, &options(3)).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("no_retract.csv: 2"), "{text}");
    assert!(
        text.contains("synthetic-0: 3") && text.contains("synthetic-3: 3"),
        "{text}"
    );
    assert!(text.contains("--segments 3"), "{text}");
}
