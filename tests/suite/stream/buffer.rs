//! The chunk buffer: a new chunk replaces the rest of the old one, a late chunk is joined from
//! the current reference over the blend time, a chunk entirely in the past is dropped, and the
//! reference never jumps.

use tasl::stream::{Arrival, Chunk, ChunkBuffer, Lookup, Sample};

/// A chunk of grip-width samples of `f` at the given times.
fn chunk(times: &[f64], f: impl Fn(f64) -> f64) -> Chunk {
    Chunk::new(
        times
            .iter()
            .map(|&t| Sample {
                grip_width: Some(f(t)),
                ..Sample::at(t)
            })
            .collect(),
    )
    .unwrap()
}

fn grid(a: f64, b: f64, step: f64) -> Vec<f64> {
    let n = ((b - a) / step).round() as usize;
    (0..=n).map(|k| a + k as f64 * step).collect()
}

fn at(b: &ChunkBuffer, t: f64) -> f64 {
    match b.lookup(t) {
        Lookup::Value(s) => s.grip_width.unwrap(),
        other => panic!("at {t}: {other:?}"),
    }
}

#[test]
fn a_new_chunk_replaces_the_rest_of_the_old_one_from_its_start() {
    let mut b = ChunkBuffer::new(0.1).unwrap();
    let old = |t: f64| t;
    let new = |t: f64| 10.0 - t;
    assert_eq!(
        b.push(0.0, &chunk(&grid(0.0, 2.0, 0.1), old)),
        Arrival::OnTime
    );
    let before = at(&b, 0.5);
    assert_eq!(
        b.push(0.5, &chunk(&grid(1.0, 3.0, 0.1), new)),
        Arrival::OnTime
    );
    // At the arrival the reference is where it was; up to the chunk's start it moves linearly
    // to the chunk's first sample; from there on it is the new chunk (no trace of the old).
    assert!((at(&b, 0.5) - before).abs() < 1e-12);
    for t in grid(0.5, 1.0, 0.01) {
        let expect = old(0.5) + (t - 0.5) / 0.5 * (new(1.0) - old(0.5));
        assert!((at(&b, t) - expect).abs() < 1e-9, "t = {t}");
    }
    for t in grid(1.0, 3.0, 0.01) {
        assert!((at(&b, t) - new(t)).abs() < 1e-9, "t = {t}");
    }
    assert_eq!(b.lookup(3.01), Lookup::Exhausted { end: 3.0 });
}

#[test]
fn a_late_chunk_is_joined_over_the_blend_time_without_a_jump() {
    let blend = 0.1;
    let mut b = ChunkBuffer::new(blend).unwrap();
    let old = |t: f64| t;
    let late = |t: f64| 20.0 + t;
    b.push(0.0, &chunk(&grid(0.0, 2.0, 0.1), old));
    let now = 1.0;
    let before = at(&b, now);
    let arrival = b.push(now, &chunk(&grid(0.6, 2.0, 0.05), late));
    assert!(matches!(arrival, Arrival::Late { by } if (by - 0.4).abs() < 1e-12));
    assert!(
        (at(&b, now) - before).abs() < 1e-12,
        "jumped at the arrival"
    );
    for t in grid(now, now + blend, 0.01) {
        let expect = old(now) + (t - now) / blend * (late(now + blend) - old(now));
        assert!((at(&b, t) - expect).abs() < 1e-9, "t = {t}");
    }
    for t in grid(now + blend, 2.0, 0.01) {
        assert!((at(&b, t) - late(t)).abs() < 1e-9, "t = {t}");
    }
    assert_eq!(b.counts().late, 1);
    assert_eq!(b.counts().on_time, 1);
}

#[test]
fn a_late_chunk_shorter_than_the_blend_is_joined_at_its_end() {
    let mut b = ChunkBuffer::new(0.1).unwrap();
    b.push(0.0, &chunk(&grid(0.0, 2.0, 0.1), |t| t));
    b.push(1.0, &chunk(&[0.9, 1.05], |_| 5.0));
    assert!((at(&b, 1.025) - (1.0 + 0.5 * (5.0 - 1.0))).abs() < 1e-9);
    assert!((at(&b, 1.05) - 5.0).abs() < 1e-12);
    assert!(matches!(b.lookup(1.06), Lookup::Exhausted { .. }));
}

#[test]
fn a_chunk_entirely_in_the_past_is_dropped_and_counted() {
    let mut b = ChunkBuffer::new(0.1).unwrap();
    b.push(0.0, &chunk(&grid(0.0, 3.0, 0.1), |t| t));
    let before: Vec<f64> = grid(2.5, 3.0, 0.05).iter().map(|&t| at(&b, t)).collect();
    assert_eq!(
        b.push(2.5, &chunk(&grid(1.0, 2.5, 0.1), |_| 99.0)),
        Arrival::Dropped
    );
    let after: Vec<f64> = grid(2.5, 3.0, 0.05).iter().map(|&t| at(&b, t)).collect();
    assert_eq!(before, after);
    assert_eq!(b.counts().dropped, 1);
}

#[test]
fn the_first_chunk_is_held_at_its_first_sample_until_it_starts() {
    let mut b = ChunkBuffer::new(0.1).unwrap();
    assert_eq!(b.lookup(0.0), Lookup::Empty);
    b.push(0.0, &chunk(&[0.5, 1.0], |t| 2.0 * t));
    assert_eq!(at(&b, 0.2), 1.0);
    assert!((at(&b, 0.75) - 1.5).abs() < 1e-12);
    // A first chunk that is late starts where it is at the arrival.
    let mut b = ChunkBuffer::new(0.1).unwrap();
    b.push(0.7, &chunk(&[0.5, 1.0], |t| 2.0 * t));
    assert!((at(&b, 0.7) - 1.4).abs() < 1e-12);
}

/// A policy at 10 Hz whose chunks are 30 ms late and disagree with each other by up to 1 cm:
/// ticking at 1 kHz, the reference moves at most (trajectory speed + disagreement / blend)·dt
/// per tick. Switching straight to each chunk would jump by the disagreement.
#[test]
fn the_reference_never_jumps_under_late_disagreeing_chunks() {
    let blend = 0.1;
    let dt = 0.001;
    let mut b = ChunkBuffer::new(blend).unwrap();
    let speed = 0.05; // m/s, the trajectory's largest slope
    let traj = |t: f64| 0.02 * (t * speed / 0.02).sin();
    let mut last: Option<f64> = None;
    let mut worst_step: f64 = 0.0;
    let mut worst_disagreement: f64 = 0.0;
    for k in 0..3000 {
        let t = k as f64 * dt;
        if k % 100 == 0 {
            let offset = 0.01 * ((k / 100) as f64 * 2.3).sin();
            let start = t - 0.03;
            let c = chunk(&grid(start, start + 1.0, 0.05), |s| traj(s) + offset);
            if let (Some(prev), Lookup::Value(_)) = (last, b.lookup(t)) {
                worst_disagreement =
                    worst_disagreement.max((c.sample(t).grip_width.unwrap() - prev).abs());
            }
            b.push(t, &c);
        }
        let x = at(&b, t);
        if let Some(p) = last {
            worst_step = worst_step.max((x - p).abs());
        }
        last = Some(x);
    }
    assert!(
        worst_disagreement > 0.009,
        "the chunks must disagree: {worst_disagreement}"
    );
    let bound = (speed + 0.02 / blend) * dt * 1.01;
    assert!(worst_step < bound, "step {worst_step} > {bound}");
}
