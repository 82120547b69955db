//! Throughput of the Preisach memory-curve simulation (forward and inverse).
//!
//! `cargo run --release -p hystcomp --example preisach_throughput`
//!
//! Input: a 10 Hz sinusoid over 90 % of the range sampled at 10 kHz plus
//! uniform noise of 0.1 % of the range (so nearly every sample reverses).
use std::time::Instant;

use hystcomp::preisach::{GaussianShape, Preisach, PreisachConfig};
use hystcomp::Operator;

fn main() {
    let n = 5_000_000;
    let mut seed = 1u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let u: Vec<f64> = (0..n)
        .map(|k| {
            let t = k as f64 / 10_000.0;
            0.5 + 0.45 * (2.0 * std::f64::consts::PI * 10.0 * t).sin() + 0.001 * (rnd() - 0.5)
        })
        .collect();
    println!(
        "{:>6} {:>14} {:>14} {:>10}",
        "L", "forward Ms/s", "inverse Ms/s", "ns/sample"
    );
    for l in [50usize, 100, 400, 1000] {
        let p = Preisach::gaussian(
            l,
            0.0,
            1.0,
            50.0,
            12.0,
            GaussianShape::default(),
            PreisachConfig::default(),
        )
        .unwrap();
        let mut s = vec![0.0; p.state_len()];
        p.init_state(&mut s);
        let mut out = vec![0.0; n];
        p.step_block(&mut s, &u, &mut out);
        p.init_state(&mut s);
        let t0 = Instant::now();
        p.step_block(&mut s, &u, &mut out);
        let dt = t0.elapsed().as_secs_f64();
        let inv = p.inverse();
        let mut si = vec![0.0; inv.state_len()];
        inv.init_state(&mut si);
        let m = n / 5;
        let mut back = vec![0.0; m];
        let t1 = Instant::now();
        inv.step_block(&mut si, &out[..m], &mut back);
        let di = t1.elapsed().as_secs_f64();
        let err = back
            .iter()
            .zip(&u[..m])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!(
            "{:>6} {:>14.1} {:>14.2} {:>10.1}   (inverse max |u - u0| = {:.1e})",
            l,
            n as f64 / dt / 1e6,
            m as f64 / di / 1e6,
            dt / n as f64 * 1e9,
            err
        );
    }
}
