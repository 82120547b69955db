//! Criterion benchmarks of the core operators: throughput of the block form
//! (samples per second) and the per-sample step, on a 65 536-sample input.
//!
//! `cargo bench -p hystcomp --bench operators`
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use hystcomp::{InversePlay, Operator, Play, PrandtlIshlinskii};

const LEN: usize = 1 << 16;

/// A decaying sine of a few periods, in volts: every play switches often.
fn input() -> Vec<f64> {
    (0..LEN)
        .map(|i| {
            let t = i as f64 / LEN as f64;
            2.0 * (1.0 - 0.5 * t) * (2.0 * std::f64::consts::PI * 37.0 * t).sin()
        })
        .collect()
}

/// Shan & Leang's forward P-I model (n = 8).
fn seed_pi() -> PrandtlIshlinskii {
    hystcomp::papers::SHAN_LEANG_PI.build().unwrap()
}

fn block<O: Operator>(c: &mut Criterion, group: &str, name: &str, op: &O, u: &[f64]) {
    let mut g = c.benchmark_group(group);
    g.throughput(Throughput::Elements(u.len() as u64));
    let mut state = vec![0.0; op.state_len()];
    let mut out = vec![0.0; u.len()];
    g.bench_function(BenchmarkId::new(name, "block"), |b| {
        b.iter(|| {
            op.init_state(&mut state);
            op.step_block(&mut state, black_box(u), &mut out);
            black_box(&out);
        })
    });
    g.bench_function(BenchmarkId::new(name, "step"), |b| {
        b.iter(|| {
            op.init_state(&mut state);
            for (y, &x) in out.iter_mut().zip(black_box(u)) {
                *y = op.step(&mut state, x);
            }
            black_box(&out);
        })
    });
    g.finish();
}

fn operators(c: &mut Criterion) {
    let u = input();
    let pi = seed_pi();
    let v = {
        let mut s = vec![0.0; 8];
        let mut v = vec![0.0; LEN];
        pi.step_block(&mut s, &u, &mut v);
        v
    };
    block(c, "play", "r=0.5", &Play::new(0.5, 0.0).unwrap(), &u);
    block(c, "prandtl_ishlinskii", "n=8", &pi, &u);
    block(
        c,
        "prandtl_ishlinskii",
        "inverse n=8",
        &pi.inverse().unwrap(),
        &v,
    );
    let ip = InversePlay::exponential(8, 0.0919, 0.0211, 6.2904, 1.0, 1.26, 0.0).unwrap();
    block(c, "inverse_play", "n=8", &ip, &v);
    let pi32 =
        PrandtlIshlinskii::exponential(32, 0.0229, 0.0211, -6.2904, 1.0, 0.7938, 0.0295, 0.0)
            .unwrap();
    block(c, "prandtl_ishlinskii", "n=32", &pi32, &u);
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(300))
        .measurement_time(std::time::Duration::from_secs(1))
        .sample_size(20);
    targets = operators
}
criterion_main!(benches);
