//! The time-parallel run against the per-sample `step` (the serial recurrence
//! the steppers use), bit for bit, for every instruction set the CPU has,
//! several thread counts and block lengths small enough to put block, group,
//! tile and tail boundaries everywhere in inputs up to 10^4 samples.
use super::*;
use crate::operator::Operator;
use crate::play::Play;
use crate::prandtl_ishlinskii::PrandtlIshlinskiiRef;
use proptest::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::{vec, vec::Vec};

/// Runs that fell back to the serial recurrence (none may).
pub(super) static FALLBACKS: AtomicUsize = AtomicUsize::new(0);
/// Groups whose trajectories met, and groups whose did not (both must occur).
static MET: AtomicUsize = AtomicUsize::new(0);
static UNMET: AtomicUsize = AtomicUsize::new(0);

pub(super) fn count_meeting(met: bool) {
    if met { &MET } else { &UNMET }.fetch_add(1, Ordering::Relaxed);
}

/// Equal bit for bit, except that any NaN equals any NaN (vector and scalar
/// code may propagate different NaN payloads).
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

fn assert_same(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len());
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(same(*g, *w), "{what}: sample {i}: {g:?} vs {w:?}");
    }
}

/// Every tuning tried: each instruction set, 1 and 3 threads, tiny and
/// moderate blocks.
fn tunings() -> Vec<Tuning> {
    let mut t = Vec::new();
    for isa in Isa::available() {
        for threads in [1, 3] {
            for (block, min_block) in [(5, 1), (37, 3), (300, 16)] {
                t.push(Tuning {
                    block,
                    min_block,
                    threads,
                    isa,
                });
            }
        }
    }
    t
}

/// What a blocked run must report having seen of the play inputs `f`
/// (computed here one by one): all finite, and the largest `|f|`.
fn seen_by_hand(f: impl Iterator<Item = f64>) -> Seen {
    let f: Vec<f64> = f.collect();
    Seen {
        finite: f.iter().all(|v| v.is_finite()),
        f_abs: f
            .iter()
            .filter(|v| v.is_finite())
            .map(|v| v.abs())
            .fold(0.0, f64::max),
    }
}

/// Run `blocked` under every tuning and compare outputs and final state with
/// stepping `op` sample by sample from `init`, and what a blocked run saw of
/// its play inputs with `seen`.
fn check<O: Operator>(
    op: &O,
    init: &[f64],
    u: &[f64],
    blocked: impl Fn(&mut [f64], &[f64], &mut [f64], &mut [f64], &Tuning) -> Option<Seen>,
    n: usize,
    seen: Seen,
) {
    let mut s_want = init.to_vec();
    let want: Vec<f64> = u.iter().map(|&x| op.step(&mut s_want, x)).collect();
    for t in tunings() {
        let mut s = init.to_vec();
        let mut y = vec![0.0; u.len()];
        let mut scratch = vec![0.0; scratch_len(n, u.len(), &t)];
        if let Some(got) = blocked(&mut s, u, &mut y, &mut scratch, &t) {
            assert_eq!(got.finite, seen.finite, "finite, {t:?}");
            if seen.finite {
                assert_eq!(got.f_abs, seen.f_abs, "largest |f|, {t:?}");
            }
        }
        assert_same(&std::format!("output {t:?}"), &y, &want);
        assert_same(&std::format!("state {t:?}"), &s, &s_want);
        assert_eq!(
            FALLBACKS.load(Ordering::Relaxed),
            0,
            "a check of pass 3 failed"
        );
    }
}

fn check_pi(op: &PrandtlIshlinskiiRef<'_>, init: &[f64], u: &[f64]) {
    let run = |s: &mut [f64], u: &[f64], y: &mut [f64], sc: &mut [f64], t: &Tuning| {
        op.run_block(s, u, y, sc, BlockRun::Tuned(*t))
    };
    let seen = seen_by_hand(u.iter().map(|&x| op.g0 * x + op.g1));
    check(&PiStep(op), init, u, run, op.thresholds.len(), seen);
}

fn check_play(p: &Play, u: &[f64]) {
    let run = |s: &mut [f64], u: &[f64], y: &mut [f64], sc: &mut [f64], t: &Tuning| {
        p.run_block(s, u, y, sc, BlockRun::Tuned(*t))
    };
    check(
        p,
        &[p.initial()],
        u,
        run,
        1,
        seen_by_hand(u.iter().copied()),
    );
}

/// A borrowed P-I operator seen through [`Operator`] (its `step`).
struct PiStep<'a>(&'a PrandtlIshlinskiiRef<'a>);

impl Operator for PiStep<'_> {
    fn state_len(&self) -> usize {
        self.0.thresholds.len()
    }
    fn init_state(&self, state: &mut [f64]) {
        state.fill(0.0);
    }
    fn step(&self, state: &mut [f64], x: f64) -> f64 {
        self.0.step(state, x)
    }
}

/// An input: a random walk of step `amp` around `mid`, with occasional
/// specials (signed zeros, NaN, infinities) when `specials`.
fn walk(steps: &[f64], amp: f64, mid: f64, specials: &[(usize, f64)]) -> Vec<f64> {
    let mut x = mid;
    let mut u: Vec<f64> = steps
        .iter()
        .map(|s| {
            x = (x + amp * s).clamp(mid - 20.0 * amp, mid + 20.0 * amp);
            x
        })
        .collect();
    for &(i, v) in specials {
        if let Some(e) = u.get_mut(i) {
            *e = v;
        }
    }
    u
}

/// Operator parameters: thresholds from gaps (the first may be 0), weights
/// of both signs, the affine maps.
fn params(n: usize, raw: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut r = if raw[0] < 0.2 { 0.0 } else { raw[0] };
    let thr: Vec<f64> = (0..n)
        .map(|j| {
            let t = r;
            r += 0.01 + raw[(j + 1) % raw.len()];
            t
        })
        .collect();
    let w = (0..n).map(|j| raw[(3 * j + 2) % raw.len()] - 0.3).collect();
    (thr, w)
}

const SPECIALS: [f64; 5] = [0.0, -0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];

fn arb_specials() -> impl Strategy<Value = Vec<(usize, f64)>> {
    prop::collection::vec(
        (0usize..10_000, prop::sample::select(SPECIALS.to_vec())),
        0..4,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn pi_bit_identical(n in prop::sample::select(vec![1usize, 3, 8, 16, 32, 33]),
                        raw in prop::collection::vec(0.0f64..1.0, 8),
                        steps in prop::collection::vec(-1.0f64..1.0, 0..3000),
                        amp in prop::sample::select(vec![1e-3, 0.05, 0.5]),
                        specials in arb_specials(),
                        g0 in prop::sample::select(vec![1.0, -0.7, 2.5])) {
        let (thr, w) = params(n, &raw);
        let op = PrandtlIshlinskiiRef { thresholds: &thr, weights: &w, k: 0.6, g0, g1: 0.1, offset: -0.3 };
        let init: Vec<f64> = (0..n).map(|j| raw[j % 8] - 0.5).collect();
        let u = walk(&steps, amp, raw[1], &specials);
        check_pi(&op, &init, &u);
    }

    #[test]
    fn play_bit_identical(r in prop::sample::select(vec![0.0, -0.0, 0.05, 1.0]),
                          y0 in -1.0f64..1.0,
                          steps in prop::collection::vec(-1.0f64..1.0, 0..3000),
                          amp in prop::sample::select(vec![1e-3, 0.1]),
                          specials in arb_specials()) {
        // -0.0 passes the "r >= 0" check: the play must treat it as the
        // serial recurrence does.
        let p = Play::new(r, y0).unwrap();
        check_play(&p, &walk(&steps, amp, 0.0, &specials));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// `step_block_finite` is true exactly when every input and every output
    /// of the serial recurrence is finite, and then its outputs are the
    /// serial ones: weights of ordinary size (the bound decides), of 1e306
    /// (the bound fails, the output is scanned, nothing overflows) and of
    /// 1e308 (outputs overflow); inputs long enough to run blocked.
    #[test]
    fn finite_check_matches_a_scan(n in prop::sample::select(vec![3usize, 8]),
                                   raw in prop::collection::vec(0.0f64..1.0, 8),
                                   steps in prop::collection::vec(-1.0f64..1.0, 0..9000),
                                   specials in arb_specials(),
                                   scale in prop::sample::select(vec![1.0, 1e306, 1e308])) {
        let (thr, w) = params(n, &raw);
        let w: Vec<f64> = w.iter().map(|v| v * scale).collect();
        let op = PrandtlIshlinskiiRef { thresholds: &thr, weights: &w, k: 0.6, g0: 1.0, g1: 0.1, offset: -0.3 };
        let u = walk(&steps, 0.05, raw[1], &specials);
        let mut s_want = vec![0.0; n];
        let want: Vec<f64> = u.iter().map(|&x| op.step(&mut s_want, x)).collect();
        let expect = u.iter().chain(&want).all(|v| v.is_finite());
        let mut s = vec![0.0; n];
        let mut y = vec![0.0; u.len()];
        prop_assert_eq!(op.step_block_finite(&mut s, &u, &mut y), expect);
        if expect {
            assert_same("output", &y, &want);
            assert_same("state", &s, &s_want);
        }
    }
}

/// A P-I over `thr` and `w` with linear gain `k`, `f = u` and no offset.
fn plain<'a>(thr: &'a [f64], w: &'a [f64], k: f64) -> PrandtlIshlinskiiRef<'a> {
    PrandtlIshlinskiiRef {
        thresholds: thr,
        weights: w,
        k,
        g0: 1.0,
        g1: 0.0,
        offset: 0.0,
    }
}

/// Every length from 0 to 10^4 in steps that hit each boundary class, for the
/// fast (n = 8) and generic (n = 5) paths, converging and never-converging.
#[test]
fn lengths_up_to_ten_thousand() {
    let raw = [0.3, 0.2, 0.5, 0.1, 0.9, 0.05, 0.7, 0.4];
    let steps: Vec<f64> = (0..10_000)
        .map(|i| libm::sin(i as f64 * 0.37) + 0.3 * libm::sin(i as f64 * 2.1))
        .collect();
    for n in [5, 8] {
        let (thr, w) = params(n, &raw);
        let op = plain(&thr, &w, 0.9);
        for amp in [1e-4, 3.0] {
            let u = walk(&steps, amp, 0.0, &[]);
            let before = (MET.load(Ordering::Relaxed), UNMET.load(Ordering::Relaxed));
            for len in (0..200)
                .chain((200..10_000).step_by(397))
                .chain([9_999, 10_000])
            {
                check_pi(&op, &vec![0.0; n], &u[..len]);
            }
            // Both kinds of group ran: the speculative shortcut with the
            // large amplitude, the full composition with the small one.
            let counter = if amp > 1.0 { &MET } else { &UNMET };
            let was = if amp > 1.0 { before.0 } else { before.1 };
            assert!(counter.load(Ordering::Relaxed) > was, "amp {amp}");
        }
    }
}

/// Zeros of both signs where the bands' edges are zero: ties between the
/// state and an edge, the case where the selection matters bit for bit.
#[test]
fn signed_zero_ties() {
    let u: Vec<f64> = (0..5000)
        .map(|i| match i % 7 {
            0 => 0.0,
            1 => -0.0,
            2 => 1.0,
            3 => -1.0,
            4 => -0.0,
            5 => 0.5,
            _ => -0.5,
        })
        .collect();
    for r in [0.0, -0.0, 0.5, 1.0] {
        check_play(&Play::new(r, -0.0).unwrap(), &u);
        let thr = [r.abs(), 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5];
        let w = [1.0; 8];
        let op = plain(&thr, &w, 0.0);
        check_pi(&op, &[-0.0; 8], &u);
    }
}

#[test]
fn block_lengths_avoid_4k_multiples() {
    for b in [1024, 4096, 4097, 8192, 8263, 100_000] {
        let t = trim(b);
        assert!(t <= b && b - t < 1024, "{b} -> {t}");
        assert_eq!(t % 512, 72, "{b} -> {t}");
    }
    assert_eq!(trim(700), 700);
}

#[test]
fn short_scratch_still_exact() {
    let raw = [0.3, 0.2, 0.5, 0.1, 0.9, 0.05, 0.7, 0.4];
    let (thr, w) = params(8, &raw);
    let op = plain(&thr, &w, 0.9);
    let steps: Vec<f64> = (0..20_000).map(|i| libm::sin(i as f64 * 0.01)).collect();
    let mut s_want = [0.0; 8];
    let want: Vec<f64> = steps.iter().map(|&x| op.step(&mut s_want, x)).collect();
    for room in [0, 8, 9, 200, 2000] {
        let mut s = [0.0; 8];
        let mut y = vec![0.0; steps.len()];
        op.run_block(
            &mut s,
            &steps,
            &mut y,
            &mut vec![0.0; room],
            BlockRun::Scratch,
        );
        assert_same("output", &y, &want);
        assert_same("state", &s, &s_want);
    }
}

/// Every [`BlockRun`] choice, on inputs long enough for the stack's
/// time-parallel run, is the serial recurrence bit for bit (outputs and final
/// state), for the P-I's fixed-size and generic kernels and for a lone play.
#[test]
fn every_block_run_choice_is_the_serial_recurrence() {
    let raw = [
        0.3, 0.2, 0.5, 0.1, 0.9, 0.05, 0.7, 0.4, 0.6, 0.15, 0.35, 0.8,
    ];
    let u: Vec<f64> = (0..BLOCKED_MIN + 777)
        .map(|i| 2.0 * libm::sin(i as f64 * 0.003) + 0.1 * libm::sin(i as f64 * 0.7))
        .collect();
    let tuned = Tuning {
        block: 300,
        min_block: 64,
        threads: 1,
        isa: Isa::Portable,
    };
    let choices = [
        BlockRun::Serial,
        BlockRun::Stack,
        BlockRun::Scratch,
        BlockRun::Tuned(tuned),
    ];
    for n in [3, 8, 12] {
        let (thr, w) = params(n, &raw);
        let op = PrandtlIshlinskiiRef {
            thresholds: &thr,
            weights: &w,
            k: 0.9,
            g0: 1.1,
            g1: 0.05,
            offset: -0.2,
        };
        let mut s_want = vec![0.0; n];
        let want: Vec<f64> = u.iter().map(|&x| op.step(&mut s_want, x)).collect();
        for how in choices {
            let (mut s, mut y) = (vec![0.0; n], vec![0.0; u.len()]);
            let mut scratch =
                vec![0.0; scratch_len_for(n, u.len()).max(scratch_len(n, u.len(), &tuned))];
            op.run_block(&mut s, &u, &mut y, &mut scratch, how);
            assert_same("output", &y, &want);
            assert_same("state", &s, &s_want);
        }
    }
    let p = Play::new(0.4, 0.1).unwrap();
    let mut s_want = [p.initial()];
    let want: Vec<f64> = u.iter().map(|&x| p.step(&mut s_want, x)).collect();
    for how in choices {
        let (mut s, mut y) = ([p.initial()], vec![0.0; u.len()]);
        let mut scratch =
            vec![0.0; scratch_len_for(1, u.len()).max(scratch_len(1, u.len(), &tuned))];
        p.run_block(&mut s, &u, &mut y, &mut scratch, how);
        assert_same("output", &y, &want);
        assert_same("state", &s, &s_want);
    }
}

#[cfg(feature = "std")]
#[test]
fn threads_setting() {
    assert!(threads() >= 1);
    assert_eq!(set_threads(0), Err(crate::Error::NotPositive("n")));
    assert_eq!(
        set_threads(MAX_THREADS + 1),
        Err(crate::Error::AtMost("n", MAX_THREADS, "threads"))
    );
}
