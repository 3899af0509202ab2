//! Learning on 5 demonstrations of 10,000 samples each.
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use tasl::lfd::synth::{synthesize, SynthConfig};
use tasl::lfd::{learn, LatentChoice, LearnOptions};

fn bench_learn(c: &mut Criterion) {
    let demos = synthesize(&SynthConfig {
        demos: 5,
        target_samples: Some(10_000),
        ..SynthConfig::default()
    });
    let options = LearnOptions {
        latent: LatentChoice::Fixed(4),
        ..LearnOptions::default()
    };
    c.bench_function("learn_5x10000", |b| {
        b.iter(|| learn(black_box(&demos), &options).expect("learning succeeds"))
    });
}

criterion_group!(benches, bench_learn);
criterion_main!(benches);
