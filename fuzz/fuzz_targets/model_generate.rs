//! Model JSON files and generation: what loads must generate finite signals over and beyond
//! its ξ range.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tasl::lfd::model::LearnedModel;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(m) = LearnedModel::from_json_str("fuzz.json", text) else {
        return;
    };
    let (lo, hi) = m.xi_range();
    for xi in [lo - 1.0, lo, 0.5 * (lo + hi), hi, hi + 1.0] {
        let g = m.generate(xi, &vec![0.5; m.latent_dim()]);
        assert!(g.position.iter().all(|x| x.is_finite()) && g.xidot.is_finite());
    }
});
