//! Demonstration CSVs and learning: the input is up to four CSV documents separated by a line
//! `---`; whatever parses is learned (M = 1) and the model is sampled.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tasl::lfd::{learn, Demonstration, LatentChoice, LearnOptions, PreprocessOptions};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let demos: Vec<Demonstration> = text
        .split("\n---\n")
        .take(4)
        .filter_map(|t| Demonstration::from_csv_str("fuzz.csv", t).ok())
        .collect();
    if demos.len() < 2 {
        return;
    }
    let options = LearnOptions {
        preprocess: PreprocessOptions {
            samples: 8,
            ..PreprocessOptions::default()
        },
        latent: LatentChoice::Fixed(1),
        ..LearnOptions::default()
    };
    if let Ok((model, _)) = learn(&demos, &options) {
        let g = model.generate(0.5, &[0.3]);
        assert!(g.position.iter().all(|x| x.is_finite()));
    }
});
