//! Nanoseconds per sample of Shan & Leang's full loop (PID + RC + H^-1 + H + G of
//! order 4) in the core: `cargo run --release -p hystcomp --example loop_throughput`.
use hystcomp::closed_loop::{ClosedLoop, LoopSignals};
use hystcomp::controller::{CompensatorAt, Controller};
use hystcomp::discrete_tf::DiscreteTF;
use hystcomp::pid::Pid;
use hystcomp::repetitive::{q_from_cutoff, RepetitiveControl};
use hystcomp::AnyOperator;
use std::time::Instant;

fn main() {
    let h = hystcomp::papers::SHAN_LEANG_PI
        .build()
        .expect("Shan & Leang P-I");
    let hinv = h.inverse().expect("inverse");
    // A 4th-order stable plant, strictly proper.
    let g = DiscreteTF::new(
        &[0.0, 0.02, 0.03, 0.01, 0.005],
        &[1.0, -2.2, 2.0, -0.9, 0.16],
    )
    .expect("plant");
    let pid = Pid::new(0.015, 0.015, 0.06).expect("pid");
    let n_per = 400;
    let q = q_from_cutoff(250.0, 1e-4).expect("q");
    let rc = RepetitiveControl::new(n_per, 1.5, q, 6, 0).expect("rc");
    let c = Controller::new(
        pid,
        Some(rc),
        Some(AnyOperator::PrandtlIshlinskii(hinv)),
        1e-4,
        0,
        f64::NEG_INFINITY,
        f64::INFINITY,
    )
    .and_then(|c| c.with_compensator_at(CompensatorAt::Command))
    .expect("controller");
    let h = AnyOperator::PrandtlIshlinskii(h);
    let lp = ClosedLoop::new(&c, &g).expect("loop").with_hysteresis(&h);
    let n = 1 << 20;
    let r: Vec<f64> = (0..n)
        .map(|k| 4.0 * ((k % n_per) as f64 / n_per as f64 * 2.0 - 1.0).abs() - 2.0)
        .collect();
    let (mut y, mut u, mut e) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut best = f64::INFINITY;
    for _ in 0..7 {
        let t = Instant::now();
        let out = LoopSignals {
            y: &mut y,
            u: &mut u,
            e: &mut e,
        };
        lp.simulate(&r, None, out).expect("simulate");
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!(
        "full loop: {:.1} ns/sample (best of 7, {} samples)",
        best / n as f64 * 1e9,
        n
    );
}
