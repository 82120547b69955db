//! Nanoseconds per sample of a 3-input, 3-output Hammerstein model (three P-I
//! actuators of 10 plays each, then a 20-state linear part) in the core,
//! against a baseline measured in the same run: the same three P-I steps and
//! the same dense products (`A x`, `B v`, `C x`, `D v`) written as plain loops
//! over row-major arrays. `cargo run --release -p hystcomp --example
//! mimo_throughput [-- --quick]`; `python benchmarks/mimo.py` runs it.
use hystcomp::mimo::{Hammerstein, MimoOperator, StateSpace};
use hystcomp::{AnyOperator, Operator, PrandtlIshlinskii};
use std::hint::black_box;
use std::time::Instant;

const N: usize = 20; // states
const M: usize = 3; // inputs and outputs

/// A deterministic pseudo-random number in [-0.5, 0.5).
fn noise(k: usize) -> f64 {
    let x = (k as u64)
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((x >> 11) as f64 / (1u64 << 53) as f64) - 0.5
}

/// Rows of a `rows x cols` matrix of scaled noise (`a` scaled to be stable:
/// every row's absolute sum below 0.95).
fn matrix(rows: usize, cols: usize, seed: usize, scale: f64) -> Vec<Vec<f64>> {
    (0..rows)
        .map(|i| {
            (0..cols)
                .map(|j| scale * noise(seed + i * cols + j))
                .collect()
        })
        .collect()
}

fn actuator(i: usize) -> PrandtlIshlinskii {
    let r: Vec<f64> = (0..10).map(|j| 0.1 * j as f64).collect();
    let w: Vec<f64> = (0..10).map(|j| 0.3 / (1.0 + j as f64 + i as f64)).collect();
    PrandtlIshlinskii::new(r, w, 0.8, 1.0, 0.0, 0.0).expect("P-I")
}

/// The best of `repeat` runs of `f` over `n` samples, in ns a sample.
fn best_ns(n: usize, repeat: usize, mut f: impl FnMut()) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..repeat {
        let t = Instant::now();
        f();
        best = best.min(t.elapsed().as_secs_f64() * 1e9 / n as f64);
    }
    best
}

/// Row `i` of `[p q] [x; v]`, `p` (`N` columns) and `q` (`M` columns) row-major.
#[inline(always)]
fn row(p: &[f64], q: &[f64], i: usize, x: &[f64; N], v: &[f64; M]) -> f64 {
    let mut s = 0.0;
    for j in 0..N {
        s += p[i * N + j] * x[j];
    }
    for j in 0..M {
        s += q[i * M + j] * v[j];
    }
    s
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (n, repeat) = if quick { (20_000, 1) } else { (1 << 20, 7) };
    let (a, b) = (matrix(N, N, 0, 0.09), matrix(N, M, 1000, 1.0));
    let (c, d) = (matrix(M, N, 2000, 1.0), matrix(M, M, 3000, 0.1));
    let linear = StateSpace::new(&a, &b, &c, &d, &[], 1e-4).expect("linear part");
    let actuators: Vec<AnyOperator> = (0..M)
        .map(|i| AnyOperator::PrandtlIshlinskii(actuator(i)))
        .collect();
    let model = Hammerstein::new(actuators.clone(), linear).expect("model");
    let u: Vec<f64> = (0..n * M)
        .map(|k| 2.0 * ((k / M) as f64 * 0.001 * (1 + k % M) as f64).sin())
        .collect();
    let mut y = vec![0.0; n * M];

    let mut state = vec![0.0; model.state_len()];
    let step = best_ns(n, repeat, || {
        model.init_state(&mut state);
        for (x, o) in u.chunks_exact(M).zip(y.chunks_exact_mut(M)) {
            model.step_vec(&mut state, black_box(x), o);
        }
    });
    let stepped = y.clone();
    let block = best_ns(n, repeat, || {
        model.init_state(&mut state);
        model.step_block_vec(&mut state, black_box(&u), &mut y);
    });
    assert_eq!(stepped, y, "block and steps agree");

    // The baseline: three P-I steps and the products on row-major arrays.
    let flat = |m: &[Vec<f64>]| m.concat();
    let (fa, fb, fc, fd) = (flat(&a), flat(&b), flat(&c), flat(&d));
    let mut pi_states: Vec<Vec<f64>> = actuators.iter().map(|o| vec![0.0; o.state_len()]).collect();
    let mut x = [0.0; N];
    let mut base_y = vec![0.0; n * M];
    let baseline = best_ns(n, repeat, || {
        for (op, s) in actuators.iter().zip(pi_states.iter_mut()) {
            op.init_state(s);
        }
        x = [0.0; N];
        for (uk, yk) in u.chunks_exact(M).zip(base_y.chunks_exact_mut(M)) {
            let mut v = [0.0; M];
            for i in 0..M {
                v[i] = actuators[i].step(&mut pi_states[i], black_box(uk[i]));
            }
            for (i, y) in yk.iter_mut().enumerate() {
                *y = row(&fc, &fd, i, &x, &v);
            }
            let next: [f64; N] = std::array::from_fn(|i| row(&fa, &fb, i, &x, &v));
            x = next;
        }
    });
    let worst = base_y
        .iter()
        .zip(&y)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-9,
        "the baseline computes the same outputs ({worst:e})"
    );

    println!("| 3x3 Hammerstein, 3 P-I (10 plays) + 20 states | ns/sample | x baseline |");
    println!("| --- | ---: | ---: |");
    println!("| step_vec | {step:.1} | {:.2} |", step / baseline);
    println!("| step_block_vec | {block:.1} | {:.2} |", block / baseline);
    println!("| baseline: 3 P-I steps + dense products | {baseline:.1} | 1.00 |");
    println!("({n} samples, best of {repeat})");
}
