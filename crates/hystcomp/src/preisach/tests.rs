//! Tests of the Preisach model against slow references written here: an
//! explicit loop over relays, and a fine sub-grid of relays for "cell".
use alloc::vec::Vec;

use proptest::prelude::*;
use std::vec;

use super::*;
use crate::error::Error;
use crate::operator::{run_steps, steps_and_block, Operator};

/// The explicit relay sum of docs/preisach.md: relay (i, j), i >= j, at
/// alpha_i = u_min + (i + 0.5) d, beta_j = u_min + (j + 0.5) d.
struct RelayLoop {
    l: usize,
    u_min: f64,
    d: f64,
    w: Vec<f64>,
    r: Vec<f64>,
}

impl RelayLoop {
    fn new(w: &[f64], l: usize, u_min: f64, u_max: f64, positive: bool) -> Self {
        RelayLoop {
            l,
            u_min,
            d: (u_max - u_min) / l as f64,
            w: w.to_vec(),
            r: alloc::vec![if positive { 1.0 } else { -1.0 }; l * l],
        }
    }
    fn step(&mut self, x: f64) -> f64 {
        let mut v = 0.0;
        for i in 0..self.l {
            let alpha = self.u_min + (i as f64 + 0.5) * self.d;
            for j in 0..=i {
                let beta = self.u_min + (j as f64 + 0.5) * self.d;
                let k = i * self.l + j;
                if x > alpha {
                    self.r[k] = 1.0;
                } else if x < beta {
                    self.r[k] = -1.0;
                }
                v += self.w[k] * self.r[k];
            }
        }
        v
    }
}

/// Each cell split into s x s sub-relays of weight w / s^2; on the diagonal
/// only the upper-left half (sub-relays with a > b at 2 w / s^2, a == b at w / s^2).
struct SubGrid {
    alpha: Vec<f64>,
    beta: Vec<f64>,
    w: Vec<f64>,
    r: Vec<f64>,
}

impl SubGrid {
    fn new(w: &[f64], l: usize, u_min: f64, u_max: f64, s: usize, positive: bool) -> Self {
        let d = (u_max - u_min) / l as f64;
        let h = d / s as f64;
        let mut g = SubGrid {
            alpha: Vec::new(),
            beta: Vec::new(),
            w: Vec::new(),
            r: Vec::new(),
        };
        let s2 = (s * s) as f64;
        for i in 0..l {
            for j in 0..=i {
                let wc = w[i * l + j];
                for a in 0..s {
                    for b in 0..s {
                        let ww = if i != j {
                            wc / s2
                        } else if a > b {
                            2.0 * wc / s2
                        } else if a == b {
                            wc / s2
                        } else {
                            continue;
                        };
                        g.alpha.push(u_min + i as f64 * d + (a as f64 + 0.5) * h);
                        g.beta.push(u_min + j as f64 * d + (b as f64 + 0.5) * h);
                        g.w.push(ww);
                        g.r.push(if positive { 1.0 } else { -1.0 });
                    }
                }
            }
        }
        g
    }
    fn step(&mut self, x: f64) -> f64 {
        let mut v = 0.0;
        for k in 0..self.w.len() {
            if x > self.alpha[k] {
                self.r[k] = 1.0;
            } else if x < self.beta[k] {
                self.r[k] = -1.0;
            }
            v += self.w[k] * self.r[k];
        }
        v
    }
}

fn cfg(density: Density, initial: Initial) -> PreisachConfig {
    PreisachConfig {
        density,
        initial,
        ..PreisachConfig::default()
    }
}

fn run(p: &Preisach, u: &[f64]) -> Vec<f64> {
    let mut s = alloc::vec![0.0; p.state_len()];
    p.init_state(&mut s);
    u.iter().map(|&x| p.step(&mut s, x)).collect()
}

/// A small deterministic generator for long noisy inputs.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The largest `|a_k - b_k|`.
fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn lower(l: usize, vals: &[f64]) -> Vec<f64> {
    let mut w = alloc::vec![0.0; l * l];
    let mut it = vals.iter().cycle();
    for i in 0..l {
        for j in 0..=i {
            w[i * l + j] = *it.next().unwrap();
        }
    }
    w
}

fn grid_strategy() -> impl Strategy<Value = (usize, Vec<f64>)> {
    (1usize..6).prop_flat_map(|l| {
        (
            Just(l),
            prop::collection::vec(
                prop_oneof![3 => 0.0f64..2.0, 1 => Just(0.0)],
                l * (l + 1) / 2,
            ),
        )
    })
}

fn input_strategy(u_min: f64, u_max: f64, l: usize) -> impl Strategy<Value = Vec<f64>> {
    let d = (u_max - u_min) / l as f64;
    // continuous values, values exactly on relay thresholds and on grid lines,
    // and values outside the range
    let v = prop_oneof![
        4 => (u_min - 0.3)..(u_max + 0.3),
        1 => (0..l).prop_map(move |k| u_min + (k as f64 + 0.5) * d),
        1 => (0..=l).prop_map(move |k| u_min + k as f64 * d),
    ];
    prop::collection::vec(v, 1..80)
}

// ---------------------------------------------------------------- hand-computed

#[test]
fn hand_computed_l2() {
    // L = 2 on [0, 2], d = 1: relays at 0.5 and 1.5; w00 = 1, w10 = 2, w11 = 3, W = 6.
    let w = [1.0, 0.0, 2.0, 3.0];
    let relay = Preisach::new(&w, 2, 0.0, 2.0, cfg(Density::Relay, Initial::Negative)).unwrap();
    let u = [1.0, 2.0, 1.0, 0.2, 1.5, 1.6];
    // 1.0: relay (0,0) up: -6 + 2; 2.0: all up; 1.0: beta > 1 down (w11): 6 - 6;
    // 0.2: all down; 1.5: alpha 1.5 not < 1.5: only (0,0); 1.6: all.
    assert_eq!(run(&relay, &u), [-4.0, 6.0, 0.0, -6.0, -4.0, 6.0]);
    let cell = Preisach::new(&w, 2, 0.0, 2.0, cfg(Density::Cell, Initial::Negative)).unwrap();
    let u = [0.5, 1.5, 2.0, 1.0, 0.5, 1.5];
    // 0.5: -6 + 2 (1 * 0.25); 1.5: -6 + 2 (1 + 2 * 0.5 + 3 * 0.25); 2.0: 6;
    // 1.0: 6 - 2 * 3; 0.5: 6 - 2 (0.25 + 1 + 3); 1.5: -2.5 + 2 (0.25 + 0.5 + 0.75)
    let want = [-5.5, -0.5, 6.0, 0.0, -2.5, 0.5];
    for (a, b) in run(&cell, &u).iter().zip(want) {
        assert!((a - b).abs() < 1e-14, "{a} vs {b}");
    }
    assert_eq!(relay.output_range(), 12.0);
    assert_eq!(cell.everett(2.0, 0.0), 6.0);
    assert!((cell.everett(1.5, 0.5) - 1.5).abs() < 1e-15);
    // mu: w / d^2 off the diagonal, 2 w / d^2 on it
    assert_eq!(cell.mu_min(), 2.0);
    assert_eq!(cell.mu_max(), 6.0);
}

#[test]
fn hand_computed_l3_positive_start() {
    #[rustfmt::skip]
    let w = [
        1.0, 0.0, 0.0,
        2.0, 3.0, 0.0,
        4.0, 5.0, 6.0,
    ];
    let p = Preisach::new(&w, 3, 0.0, 3.0, cfg(Density::Relay, Initial::Positive)).unwrap();
    // 21 -> down to 1.0: relays beta > 1 (j >= 1: 3 + 5 + 6) down -> 21 - 28 = -7;
    // up to 2.0: alpha < 2 and beta > 1: (1,1) up -> -1; down to 0: all down -> -21.
    assert_eq!(run(&p, &[1.0, 2.0, 0.0]), [-7.0, -1.0, -21.0]);
}

// ------------------------------------------------------------ relay = relay sum

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn relay_equals_explicit_relay_sum(
        (l, vals) in grid_strategy(),
        positive in any::<bool>(),
        u in input_strategy(-1.0, 2.0, 5),
    ) {
        let w = lower(l, &vals);
        let init = if positive { Initial::Positive } else { Initial::Negative };
        let p = Preisach::new(&w, l, -1.0, 2.0, cfg(Density::Relay, init)).unwrap();
        let mut r = RelayLoop::new(&w, l, -1.0, 2.0, positive);
        let tol = 1e-12 * (1.0 + p.total_weight());
        let mut s = alloc::vec![0.0; p.state_len()];
        p.init_state(&mut s);
        for &x in &u {
            let a = p.step(&mut s, x);
            let b = r.step(x);
            prop_assert!((a - b).abs() <= tol, "{} vs {} at {}", a, b, x);
            prop_assert!(Preisach::stack_len(&s) <= 2 * l + 3);
        }
        prop_assert!(p.check_state(&s).is_ok());
    }
}

#[test]
fn relay_exact_and_bounded_under_long_noise() {
    let l = 6;
    let vals: Vec<f64> = (0..21).map(|k| 0.1 + (k % 7) as f64 * 0.3).collect();
    let w = lower(l, &vals);
    let p = Preisach::new(&w, l, 0.0, 1.0, cfg(Density::Relay, Initial::Negative)).unwrap();
    let mut r = RelayLoop::new(&w, l, 0.0, 1.0, false);
    let mut s = alloc::vec![0.0; p.state_len()];
    p.init_state(&mut s);
    let mut g = Lcg(7);
    let mut x = 0.5;
    let mut max_len = 0;
    for _ in 0..100_000 {
        x = (x + 0.05 * (g.next() - 0.5)).clamp(-0.1, 1.1);
        let y = x + 0.02 * (g.next() - 0.5);
        let a = p.step(&mut s, y);
        assert!((a - r.step(y)).abs() < 1e-12);
        max_len = max_len.max(Preisach::stack_len(&s));
    }
    assert!(max_len <= 2 * l + 3, "{max_len}");
}

// ------------------------------------------------------ cell = fine sub-grid limit

#[test]
fn cell_converges_to_refined_relays() {
    let l = 3;
    let w = lower(l, &[1.0, 0.5, 2.0, 0.25, 1.5, 0.75]);
    let (u_min, u_max) = (-1.0, 1.0);
    let mut g = Lcg(3);
    let mut u = Vec::new();
    let mut x: f64 = 0.0;
    for _ in 0..300 {
        x = (x + 0.6 * (g.next() - 0.5)).clamp(-1.05, 1.05);
        u.push(x);
    }
    for positive in [false, true] {
        let init = if positive {
            Initial::Positive
        } else {
            Initial::Negative
        };
        let p = Preisach::new(&w, l, u_min, u_max, cfg(Density::Cell, init)).unwrap();
        let v = run(&p, &u);
        let mut errs = Vec::new();
        for s in [10, 20, 40] {
            let mut r = SubGrid::new(&w, l, u_min, u_max, s, positive);
            let e = u
                .iter()
                .zip(&v)
                .map(|(&x, &y)| (r.step(x) - y).abs())
                .fold(0.0, f64::max);
            errs.push(e / p.output_range());
        }
        // error of a sub-grid of side h = d / s is O(h): it halves as s doubles,
        // and at s = 40 it is below 1 % of the range
        assert!(errs[2] < 1e-2, "{errs:?}");
        assert!(
            errs[1] < 0.6 * errs[0] && errs[2] < 0.6 * errs[1],
            "{errs:?}"
        );
    }
}

#[test]
fn proposition_1_swept_area() {
    // Leang & Devasia eq. (27): a monotone move changes the output by twice the weight
    // of the swept area. The swept sub-relays of a fine grid measure the area.
    let l = 3;
    let w = lower(l, &[1.0, 0.5, 2.0, 0.25, 1.5, 0.75]);
    let p = Preisach::new(&w, l, 0.0, 3.0, cfg(Density::Cell, Initial::Negative)).unwrap();
    let s = 60;
    let mut r = SubGrid::new(&w, l, 0.0, 3.0, s, false);
    let mut st = alloc::vec![0.0; p.state_len()];
    p.init_state(&mut st);
    let mut last = p.step(&mut st, 0.0);
    r.step(0.0);
    for &x in &[2.2, 0.7, 1.9, 1.1, 2.9, 0.2] {
        let before = r.r.clone();
        r.step(x);
        let swept: f64 = (0..r.w.len())
            .filter(|&k| r.r[k] != before[k])
            .map(|k| r.w[k])
            .sum();
        let v = p.step(&mut st, x);
        let dv = v - last;
        let h = 3.0 / (l * s) as f64;
        // the sub-grid counts the area to within a strip of width h on each side
        assert!(
            (dv.abs() - 2.0 * swept).abs() < 4.0 * p.mu_max() * 3.0 * h,
            "{dv} vs {}",
            2.0 * swept
        );
        last = v;
    }
}

// ------------------------------------------------------------- Preisach properties

fn positive_grid() -> impl Strategy<Value = (usize, Vec<f64>)> {
    (1usize..7).prop_flat_map(|l| {
        (
            Just(l),
            prop::collection::vec(0.05f64..2.0, l * (l + 1) / 2),
        )
    })
}

fn density() -> impl Strategy<Value = Density> {
    prop_oneof![Just(Density::Cell), Just(Density::Relay)]
}

/// Each named initial state.
fn initial() -> impl Strategy<Value = Initial> {
    prop_oneof![
        Just(Initial::Negative),
        Just(Initial::Positive),
        Just(Initial::Demagnetized)
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(120))]

    #[test]
    fn wiping_out(
        (l, vals) in positive_grid(),
        dens in density(),
        prefix in prop::collection::vec(0.0f64..1.0, 1..20),
        rise in 0.01f64..1.0,
        wiggle in prop::collection::vec(0.0f64..1.0, 0..20),
        tail in prop::collection::vec(0.0f64..1.0, 1..20),
    ) {
        let w = lower(l, &vals);
        let p = Preisach::new(&w, l, 0.0, 1.0, cfg(dens, Initial::Negative)).unwrap();
        let last = *prefix.last().unwrap();
        let top = last + rise * (1.0 - last);
        prop_assume!(top > last);
        // history A: prefix, top, wiggle strictly inside (last, top), top, tail
        // history B: prefix, top, tail
        let mut a = prefix.clone();
        a.push(top);
        a.extend(wiggle.iter().map(|&t| last + (0.001 + 0.998 * t) * (top - last)));
        a.push(top);
        a.extend(&tail);
        let mut b = prefix.clone();
        b.push(top);
        b.extend(&tail);
        let va = run(&p, &a);
        let vb = run(&p, &b);
        let tol = 1e-12 * (1.0 + p.total_weight());
        for (x, y) in va[a.len() - tail.len()..].iter().zip(&vb[b.len() - tail.len()..]) {
            prop_assert!((x - y).abs() <= tol);
        }
    }

    #[test]
    fn congruent_minor_loops(
        (l, vals) in positive_grid(),
        dens in density(),
        h1 in prop::collection::vec(0.0f64..1.0, 1..15),
        h2 in prop::collection::vec(0.0f64..1.0, 1..15),
        a in 0.05f64..0.5,
        b in 0.5f64..0.95,
    ) {
        let w = lower(l, &vals);
        let p = Preisach::new(&w, l, 0.0, 1.0, cfg(dens, Initial::Negative)).unwrap();
        let cycle: Vec<f64> = (0..=20).map(|k| a + (b - a) * k as f64 / 20.0)
            .chain((0..=20).map(|k| b - (b - a) * k as f64 / 20.0))
            .collect();
        let loops = |h: &[f64]| {
            let mut u = h.to_vec();
            u.extend(&cycle);
            u.extend(&cycle);
            let v = run(&p, &u);
            let second = &v[v.len() - cycle.len()..];
            second.iter().map(|y| y - second[0]).collect::<Vec<_>>()
        };
        let l1 = loops(&h1);
        let l2 = loops(&h2);
        let tol = 1e-12 * (1.0 + p.total_weight());
        for (x, y) in l1.iter().zip(&l2) {
            prop_assert!((x - y).abs() <= tol);
        }
    }

    #[test]
    fn monotone_branches_and_lemma_2(
        (l, vals) in positive_grid(),
        h in prop::collection::vec(0.0f64..1.0, 0..15),
        mut ramp in prop::collection::vec(0.0f64..1.0, 2..30),
        up in any::<bool>(),
    ) {
        let w = lower(l, &vals);
        for dens in [Density::Cell, Density::Relay] {
            let p = Preisach::new(&w, l, 0.0, 1.0, cfg(dens, Initial::Negative)).unwrap();
            let mut s = alloc::vec![0.0; p.state_len()];
            p.init_state(&mut s);
            for &x in &h {
                p.step(&mut s, x);
            }
            let u0 = Preisach::state_input(&s);
            // a monotone move from the current input
            for x in ramp.iter_mut() {
                *x = if up { u0 + *x * (1.0 - u0) } else { u0 * *x };
            }
            ramp.sort_by(|a, b| a.partial_cmp(b).unwrap());
            if !up {
                ramp.reverse();
            }
            let v: Vec<f64> = ramp.iter().map(|&x| p.step(&mut s, x)).collect();
            for k in 1..v.len() {
                let dv = (v[k] - v[k - 1]) * if up { 1.0 } else { -1.0 };
                prop_assert!(dv >= -1e-12, "not monotone: {:?}", v);
                if dens == Density::Cell {
                    // Leang & Devasia eq. (28), Lemma 2
                    let du = (ramp[k] - ramp[k - 1]).abs();
                    prop_assert!(dv >= p.mu_min() * du * du - 1e-12);
                    prop_assert!(dv <= 2.0 * p.mu_max() * (p.u_max() - p.u_min()) * du + 1e-12);
                }
            }
        }
    }
}

// ------------------------------------------------------------------ initial states

#[test]
fn demagnetized_symmetric_grid_is_centred() {
    for l in [4usize, 10, 25] {
        // symmetric under (alpha, beta) -> (-beta, -alpha): w_ij = w_{L-1-j, L-1-i}
        let mut w = alloc::vec![0.0; l * l];
        let mut g = Lcg(l as u64);
        for i in 0..l {
            for j in 0..=i {
                let (i2, j2) = (l - 1 - j, l - 1 - i);
                if (i2, j2) < (i, j) {
                    w[i * l + j] = w[i2 * l + j2];
                } else {
                    w[i * l + j] = 0.2 + g.next();
                }
            }
        }
        for dens in [Density::Cell, Density::Relay] {
            let p = Preisach::new(&w, l, -5.0, 5.0, cfg(dens, Initial::Demagnetized)).unwrap();
            let s = p.initial_state();
            assert!(p.check_state(s).is_ok());
            assert_eq!(Preisach::state_input(s), 0.0);
            let v = Preisach::state_output(s);
            if dens == Density::Cell {
                // the decaying sinusoid leaves the cell density near zero: what
                // remains is the last half-cycles' sliver, far under 3e-4 of the range
                assert!(v.abs() < 3e-4 * p.output_range(), "{l} {v}");
            } else {
                // relays on the anti-diagonal alpha + beta = 0 are left either way
                // by the last tiny half-cycles; every other relay is paired off
                let anti: f64 = (0..l).map(|i| w[i * l + (l - 1 - i)]).sum();
                assert!(v.abs() <= anti + 1e-12, "{l} {v} {anti}");
            }
            // and far from either saturation
            assert!(v.abs() < 0.1 * p.output_range(), "{l} {dens:?} {v}");
            // the stack holds the staircase (within capacity)
            assert!(Preisach::stack_len(s) <= p.capacity());
        }
    }
}

#[test]
fn demagnetized_cell_state_is_close_to_zero() {
    // a Gaussian stage, symmetric about the middle of the range
    let p = Preisach::gaussian(
        40,
        -5.0,
        5.0,
        50.0,
        12.0,
        GaussianShape::default(),
        cfg(Density::Cell, Initial::Demagnetized),
    )
    .unwrap();
    let v = Preisach::state_output(p.initial_state());
    assert!(v.abs() < 1e-3 * p.output_range(), "{v}");
}

// ---------------------------------------------------------------- bounded memory

#[test]
fn capacity_holds_under_noise() {
    let l = 20;
    let vals: Vec<f64> = (0..l * (l + 1) / 2)
        .map(|k| 0.5 + (k % 5) as f64 * 0.1)
        .collect();
    let w = lower(l, &vals);
    for (dens, cap) in [
        (Density::Cell, None),
        (Density::Cell, Some(8)),
        (Density::Relay, Some(6)),
    ] {
        let c = PreisachConfig {
            density: dens,
            capacity: cap,
            ..PreisachConfig::default()
        };
        let p = Preisach::new(&w, l, 0.0, 1.0, c).unwrap();
        let mut s = alloc::vec![0.0; p.state_len()];
        p.init_state(&mut s);
        let mut g = Lcg(11);
        let mut x = 0.5;
        // the target is 10^7 samples: the default "cell" model gets them
        let n = if cap.is_none() { 10_000_000 } else { 1_000_000 };
        let mut max_len = 0;
        for k in 0..n {
            // a slow random walk plus white noise, occasional bursts of decaying wiggles
            x = (x + 0.01 * (g.next() - 0.5)).clamp(0.0, 1.0);
            let burst = if k % 1000 < 50 {
                0.2 / (1 + k % 1000) as f64
            } else {
                0.0
            };
            let y = x + (0.003 + burst) * (g.next() - 0.5);
            p.step(&mut s, y);
            max_len = max_len.max(Preisach::stack_len(&s));
        }
        assert!(max_len <= p.capacity());
        assert!(p.check_state(&s).is_ok(), "{dens:?} {cap:?}");
    }
}

#[test]
fn merged_errors_are_transient_and_bounded() {
    let l = 10;
    let vals: Vec<f64> = (0..55).map(|k| 0.3 + (k % 4) as f64 * 0.2).collect();
    let w = lower(l, &vals);
    let exact = Preisach::new(
        &w,
        l,
        0.0,
        1.0,
        PreisachConfig {
            capacity: Some(100_000),
            tolerance: Some(0.0),
            ..PreisachConfig::default()
        },
    )
    .unwrap();
    let cap = 10;
    let small = Preisach::new(
        &w,
        l,
        0.0,
        1.0,
        PreisachConfig {
            capacity: Some(cap),
            tolerance: Some(0.0),
            ..PreisachConfig::default()
        },
    )
    .unwrap();
    // a decaying oscillation makes a deep staircase (far more than 10 extrema)
    let u: Vec<f64> = (0..4000)
        .map(|k| {
            let t = k as f64 / 40.0;
            0.5 + 0.5 * (1.0 - t / 100.0) * libm::cos(2.0 * core::f64::consts::PI * t)
        })
        .chain([1.0, 0.3, 0.7])
        .collect();
    let (a, b) = (run(&exact, &u), run(&small, &u));
    let worst = max_abs_diff(&a, &b);
    // one merge costs at most 2 mu_max (2 R / (cap - 1))^2; a handful stack up
    let one = 2.0 * small.mu_max() * (2.0 / (cap - 1) as f64).powi(2);
    // the first merge: the first sample where the stacks differ in length
    let mut sa = alloc::vec![0.0; exact.state_len()];
    let mut sb = alloc::vec![0.0; small.state_len()];
    exact.init_state(&mut sa);
    small.init_state(&mut sb);
    for &x in &u {
        let (ya, yb) = (exact.step(&mut sa, x), small.step(&mut sb, x));
        if Preisach::stack_len(&sa) != Preisach::stack_len(&sb) {
            assert!((ya - yb).abs() <= one, "{} > {one}", (ya - yb).abs());
            break;
        }
        assert_eq!(ya, yb);
    }
    assert!(worst < 0.05 * small.output_range(), "{worst}");
    assert!(worst > 0.0 && worst < 10.0 * one, "{worst} {one}");
    // after u_max wipes everything the two agree exactly again
    let n = u.len();
    for k in n - 3..n {
        assert!((a[k] - b[k]).abs() < 1e-12);
    }
}

#[test]
fn tolerance_band_error_is_quadratic() {
    let l = 8;
    let vals: Vec<f64> = (0..36).map(|k| 0.2 + (k % 3) as f64 * 0.4).collect();
    let w = lower(l, &vals);
    let mk = |tol: f64| {
        Preisach::new(
            &w,
            l,
            0.0,
            1.0,
            PreisachConfig {
                capacity: Some(50_000),
                tolerance: Some(tol),
                ..PreisachConfig::default()
            },
        )
        .unwrap()
    };
    let exact = mk(0.0);
    let tol = 0.02;
    let banded = mk(tol);
    let mut g = Lcg(5);
    let mut x = 0.5;
    let u: Vec<f64> = (0..20_000)
        .map(|_| {
            x = (x + 0.004 * (g.next() - 0.5)).clamp(0.0, 1.0);
            x + 0.03 * (g.next() - 0.5)
        })
        .collect();
    let worst = max_abs_diff(&run(&exact, &u), &run(&banded, &u));
    assert!(
        worst <= banded.mu_max() * tol * tol * (1.0 + 1e-9),
        "{worst}"
    );
    assert!(worst > 0.0);
}

// ------------------------------------------------------------------------ inverse

/// Flat stretches: the off-diagonal cells `(i, j)` with `i + j` even lose
/// their weight (the diagonal keeps it, so the range stays reachable).
fn zero_some_cells(w: &mut [f64], l: usize) {
    for i in 0..l {
        for j in 0..i {
            if (i + j) % 2 == 0 {
                w[i * l + j] = 0.0;
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    #[test]
    fn inverse_round_trip(
        (l, vals) in positive_grid(),
        init in initial(),
        targets in prop::collection::vec(-1.0f64..1.0, 1..60),
        zeros in any::<bool>(),
    ) {
        let mut w = lower(l, &vals);
        if zeros {
            zero_some_cells(&mut w, l);
        }
        let p = Preisach::new(&w, l, -2.0, 3.0, cfg(Density::Cell, init)).unwrap();
        let inv = p.inverse();
        let mut si = alloc::vec![0.0; inv.state_len()];
        inv.init_state(&mut si);
        let range = p.output_range();
        let targets: Vec<f64> = targets.iter().map(|t| t * p.total_weight()).collect();
        let mut inputs = Vec::new();
        for &v in &targets {
            let r = inv.step_full(&mut si, v);
            prop_assert_eq!(r.saturation, Saturation::None);
            prop_assert!((r.output - v).abs() <= 1e-9 * range, "{} vs {}", r.output, v);
            prop_assert!(r.input >= p.u_min() && r.input <= p.u_max());
            inputs.push(r.input);
        }
        // the forward model driven by the inputs gives the targets back
        for (y, v) in run(&p, &inputs).iter().zip(&targets) {
            prop_assert!((y - v).abs() <= 1e-9 * range);
        }
        prop_assert!(inv.check_state(&si).is_ok());
    }

    #[test]
    fn relay_inverse_picks_the_nearest_level(
        (l, vals) in positive_grid(),
        targets in prop::collection::vec(-1.0f64..1.0, 1..30),
    ) {
        let w = lower(l, &vals);
        let p = Preisach::new(&w, l, 0.0, 1.0, cfg(Density::Relay, Initial::Negative)).unwrap();
        let inv = p.inverse();
        let mut si = alloc::vec![0.0; inv.state_len()];
        inv.init_state(&mut si);
        let biggest = vals.iter().cloned().fold(0.0, f64::max);
        for &t in &targets {
            let v = t * p.total_weight();
            let r = inv.step_full(&mut si, v);
            // one relay step of the staircase is at most 2 * (a row of weights)
            prop_assert!((r.output - v).abs() <= 2.0 * biggest * l as f64 + 1e-12);
        }
    }
}

#[test]
fn inverse_saturates_and_says_where() {
    let w = lower(3, &[1.0, 0.5, 2.0, 0.25, 1.5, 0.75]);
    let p = Preisach::new(&w, 3, 0.0, 10.0, cfg(Density::Cell, Initial::Demagnetized)).unwrap();
    let inv = p.inverse();
    let mut s = alloc::vec![0.0; inv.state_len()];
    inv.init_state(&mut s);
    let big = 2.0 * p.total_weight();
    let r = inv.step_full(&mut s, big);
    assert_eq!((r.input, r.saturation), (10.0, Saturation::Upper));
    assert_eq!(PreisachInverse::saturation(&s), Saturation::Upper);
    assert_eq!(r.output, p.total_weight());
    let r = inv.step_full(&mut s, -big);
    assert_eq!((r.input, r.saturation), (0.0, Saturation::Lower));
    let r = inv.step_full(&mut s, 0.3);
    assert_eq!(r.saturation, Saturation::None);
    assert!((r.output - 0.3).abs() < 1e-12);
    assert!(inv.step(&mut s, f64::NAN).is_nan());
}

// ------------------------------------------------------------------------ Gaussian

#[test]
fn gaussian_has_requested_range_and_width() {
    for (l, range, pct, dens) in [
        (30, 50.0, 12.0, Density::Cell),
        (60, 25.0, 5.0, Density::Cell),
        (20, 1.0, 20.0, Density::Cell),
        (40, 10.0, 12.0, Density::Relay),
    ] {
        let p = Preisach::gaussian(
            l,
            0.0,
            100.0,
            range,
            pct,
            GaussianShape::default(),
            cfg(dens, Initial::Negative),
        )
        .unwrap();
        assert!((p.output_range() - range).abs() < 1e-9 * range);
        // measure the major loop by simulation
        let n = 2000;
        let up: Vec<f64> = (0..=n).map(|k| 100.0 * k as f64 / n as f64).collect();
        let asc = run(&p, &up);
        let pos = Preisach::new(p.weights(), l, 0.0, 100.0, cfg(dens, Initial::Positive)).unwrap();
        let down: Vec<f64> = up.iter().rev().cloned().collect();
        let mut desc = run(&pos, &down);
        desc.reverse();
        assert!((asc[n] - asc[0] - range).abs() < 0.005 * range);
        let width = asc
            .iter()
            .zip(&desc)
            .map(|(a, d)| d - a)
            .fold(0.0, f64::max);
        assert!(
            (100.0 * width / range - pct).abs() < 0.5,
            "{l} {pct} {}",
            100.0 * width / range
        );
        assert!(p.mu_min() > 0.0);
    }
    let e = Preisach::gaussian(
        10,
        0.0,
        1.0,
        1.0,
        0.1,
        GaussianShape::default(),
        PreisachConfig::default(),
    );
    assert_eq!(e.unwrap_err(), Error::OutOfRange("hysteresis_percent"));
}

// ------------------------------------------------------------ saturation and errors

#[test]
fn inputs_outside_the_range_saturate_or_fail_in_strict_mode() {
    let w = lower(3, &[1.0, 0.5, 2.0, 0.25, 1.5, 0.75]);
    for dens in [Density::Cell, Density::Relay] {
        let p = Preisach::new(&w, 3, 0.0, 1.0, cfg(dens, Initial::Negative)).unwrap();
        let a = run(&p, &[2.0, -3.0, 0.5, 7.0]);
        let b = run(&p, &[1.0, 0.0, 0.5, 1.0]);
        assert_eq!(a, b);
        assert_eq!(a[0], p.total_weight());
        let strict = Preisach::new(
            &w,
            3,
            0.0,
            1.0,
            PreisachConfig {
                density: dens,
                strict: true,
                ..PreisachConfig::default()
            },
        )
        .unwrap();
        let mut s = alloc::vec![0.0; strict.state_len()];
        strict.init_state(&mut s);
        let mut out = [0.0; 2];
        assert_eq!(
            strict.run(&mut s, &[0.5, 1.5], &mut out),
            Err(Error::OutOfRange("u"))
        );
        assert_eq!(strict.initial_state(), &s[..]);
        assert_eq!(
            p.run(&mut s, &[0.5, f64::NAN], &mut out),
            Err(Error::NonFinite("u"))
        );
        assert!(strict.run(&mut s, &[0.5, 1.0], &mut out).is_ok());
        // step never fails: saturates, and a NaN leaves the state alone
        let before = s.clone();
        assert!(strict.step(&mut s, f64::NAN).is_nan());
        assert_eq!(before, s);
        assert_eq!(strict.step(&mut s, 5.0), strict.total_weight());
    }
}

#[test]
fn rejects_bad_parameters() {
    let w = lower(2, &[1.0, 1.0, 1.0]);
    let c = PreisachConfig::default();
    let e = |r: crate::error::Result<Preisach>| r.unwrap_err();
    assert_eq!(
        e(Preisach::new(&w, 2, 1.0, 0.0, c)),
        Error::Expected("u_max", "u_min < u_max")
    );
    assert_eq!(
        e(Preisach::new(&w, 3, 0.0, 1.0, c)),
        Error::LengthMismatch("weights")
    );
    assert_eq!(
        e(Preisach::new(&[], 0, 0.0, 1.0, c)),
        Error::Empty("weights")
    );
    assert_eq!(
        e(Preisach::new(&[1.0, 1.0, 1.0, 1.0], 2, 0.0, 1.0, c)),
        Error::NotLowerTriangular("weights")
    );
    assert_eq!(
        e(Preisach::new(
            &[1.0, 0.0, f64::INFINITY, 1.0],
            2,
            0.0,
            1.0,
            c
        )),
        Error::NonFinite("weights")
    );
    assert_eq!(
        e(Preisach::new(&[1.0, 0.0, -1.0, 1.0], 2, 0.0, 1.0, c)),
        Error::Negative("weights")
    );
    let c2 = PreisachConfig {
        capacity: Some(2),
        ..c
    };
    assert_eq!(
        e(Preisach::new(&w, 2, 0.0, 1.0, c2)),
        Error::OutOfRange("capacity")
    );
    let c3 = PreisachConfig {
        tolerance: Some(-1.0),
        ..c
    };
    assert_eq!(
        e(Preisach::new(&w, 2, 0.0, 1.0, c3)),
        Error::Negative("tolerance")
    );
    let c4 = PreisachConfig {
        tolerance: Some(f64::NAN),
        ..c
    };
    assert_eq!(
        e(Preisach::new(&w, 2, 0.0, 1.0, c4)),
        Error::NonFinite("tolerance")
    );
}

// ------------------------------------------------------------------- state checks

#[test]
fn recorded_states_restore_and_bad_states_are_refused() {
    let w = lower(4, &[1.0, 0.5, 2.0, 0.25, 1.5, 0.75, 1.0, 0.3, 0.2, 0.9]);
    let p = Preisach::new(&w, 4, 0.0, 1.0, PreisachConfig::default()).unwrap();
    let mut s = alloc::vec![0.0; p.state_len()];
    p.init_state(&mut s);
    for &x in &[0.9, 0.1, 0.8, 0.3, 0.6] {
        p.step(&mut s, x);
    }
    assert!(p.check_state(&s).is_ok());
    let q = p.clone().with_initial_state(&s).unwrap();
    assert_eq!(q.initial_kind(), None);
    let tail = [0.4, 0.7, 0.2];
    let mut s2 = s.clone();
    let a: Vec<f64> = tail.iter().map(|&x| p.step(&mut s2, x)).collect();
    assert_eq!(run(&q, &tail), a);
    let bad = |f: &dyn Fn(&mut Vec<f64>)| {
        let mut t = s.clone();
        f(&mut t);
        p.check_state(&t)
    };
    let refused = Err(Error::BadState("state"));
    assert_eq!(bad(&|t| t.truncate(5)), refused);
    assert_eq!(bad(&|t| t[0] = 1000.0), refused);
    assert_eq!(bad(&|t| t[0] = 2.5), refused);
    assert_eq!(bad(&|t| t[1] = 0.0), refused);
    assert_eq!(bad(&|t| t[2] = 5.0), refused);
    assert_eq!(bad(&|t| t[3] += 1.0), refused);
    assert_eq!(bad(&|t| t[HEADER] = 0.5), refused);
    assert_eq!(bad(&|t| t[HEADER + 2] = 0.05), refused); // breaks alternation
    assert_eq!(bad(&|t| t[HEADER + 4] = 0.95), refused); // breaks nesting
    assert_eq!(bad(&|t| t[HEADER + 3] = f64::NAN), refused);
    assert!(p.clone().with_initial_state(&s[..4]).is_err());
}

proptest! {
    #[test]
    fn step_never_panics_on_garbage(
        garbage in prop::collection::vec(prop_oneof![any::<f64>(), -3.0f64..30.0], 0..80),
        xs in prop::collection::vec(any::<f64>(), 1..10),
    ) {
        let w = lower(3, &[1.0, 0.5, 2.0, 0.25, 1.5, 0.75]);
        for dens in [Density::Cell, Density::Relay] {
            let p = Preisach::new(&w, 3, 0.0, 1.0, PreisachConfig {
                density: dens,
                capacity: Some(20),
                ..PreisachConfig::default()
            }).unwrap();
            let mut s = garbage.clone();
            s.resize(p.state_len(), 0.5);
            for &x in &xs {
                let _ = p.step(&mut s, x);
            }
            let inv = p.inverse();
            let mut si = garbage.clone();
            si.resize(inv.state_len(), 0.5);
            for &x in &xs {
                let _ = inv.step(&mut si, x);
            }
            let _ = p.check_state(&s);
        }
    }
}

#[test]
fn recorded_state_is_accepted_next_to_a_subnormal_u_min() {
    // Found by hypothesis: u_min = -f64::MIN_POSITIVE made e_1 - e_0 round to the
    // same amplitude as the current stretch, and check_state refused the state
    // the stepper itself had written.
    let cfg = PreisachConfig::default();
    let p = Preisach::new(&[0.0], 1, -f64::MIN_POSITIVE, 1.0, cfg).unwrap();
    let mut s = vec![0.0; p.state_len()];
    p.init_state(&mut s);
    p.step(&mut s, 1.0);
    p.step(&mut s, 0.0);
    assert_eq!(p.check_state(&s), Ok(()));
}

/// Inputs that dwell: slow ramps (many samples per grid cell, where the block
/// run's memo of `G` is hit) with reversals, jumps onto grid lines and
/// relay thresholds, and values outside the range.
fn dwelling_input(u_min: f64, u_max: f64, l: usize) -> impl Strategy<Value = Vec<f64>> {
    (input_strategy(u_min, u_max, l), 1usize..40).prop_map(|(knots, per)| {
        let mut out = Vec::new();
        let mut prev = knots[0];
        for &k in &knots {
            for i in 1..=per {
                out.push(prev + (k - prev) * i as f64 / per as f64);
            }
            out.push(k);
            prev = k;
        }
        out
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(120))]

    /// The block runs (forward and inverse) are the step-by-step runs, bit
    /// for bit, states included.
    #[test]
    fn block_runs_are_the_steps(
        (l, vals) in positive_grid(),
        dens in density(),
        init in initial(),
        small in any::<bool>(),
        u in dwelling_input(-2.0, 3.0, 5),
    ) {
        let w = lower(l, &vals);
        let config = PreisachConfig {
            capacity: small.then_some(MIN_CAPACITY + 2),
            ..cfg(dens, init)
        };
        let p = Preisach::new(&w, l, -2.0, 3.0, config).unwrap();
        let [steps, block] = steps_and_block(&p, &u);
        prop_assert_eq!(&steps, &block);
        // the inverse, on targets the forward run reached
        let targets: Vec<f64> = run_steps(&p, &u).iter().map(|&v| 0.9 * v).collect();
        let [steps, block] = steps_and_block(&p.inverse(), &targets);
        prop_assert_eq!(&steps, &block);
    }
}

/// The smallest `x` in `[lo, hi]` with `ok(x)` (`ok` false up to some point
/// and true after it; `hi` when it holds nowhere), by bisection down to
/// adjacent floats.
fn bisect(mut lo: f64, mut hi: f64, ok: impl Fn(f64) -> bool) -> f64 {
    if ok(lo) {
        return lo;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if ok(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    /// The "cell" inverse's block run (which takes a shortcut for targets that
    /// move on along the current stretch) against bisection on the forward
    /// model: each input is where the forward step from the state before it
    /// meets its target, and the inverse's state is the forward model's
    /// state driven by those inputs, bit for bit.
    #[test]
    fn cell_inverse_block_run_matches_bisection_on_the_forward_model(
        (l, vals) in positive_grid(),
        init in initial(),
        zeros in any::<bool>(),
        from_forward in any::<bool>(),
        u in dwelling_input(-2.0, 3.0, 5),
    ) {
        let mut w = lower(l, &vals);
        if zeros {
            zero_some_cells(&mut w, l);
        }
        let p = Preisach::new(&w, l, -2.0, 3.0, cfg(Density::Cell, init)).unwrap();
        let big = p.total_weight();
        let targets: Vec<f64> = if from_forward {
            // reached outputs, scaled: slow ramps along the branches
            run(&p, &u).iter().map(|v| 0.9 * v).collect()
        } else {
            // slow ramps in the output range, across the stored outputs
            u.iter().map(|x| ((x - 0.5) / 2.5 * big).clamp(-0.95 * big, 0.95 * big)).collect()
        };
        let inv = p.inverse();
        let mut si = vec![0.0; inv.state_len()];
        inv.init_state(&mut si);
        let mut inputs = vec![0.0; targets.len()];
        inv.step_block(&mut si, &targets, &mut inputs);
        let eps = 1e-9 * p.output_range();
        let span = p.u_max() - p.u_min();
        let mut s = p.initial_state().to_vec();
        for (&x, &v) in inputs.iter().zip(&targets) {
            // the forward step from the current state, a non-decreasing function of the input
            let f = |y: f64| p.step(&mut s.clone(), y);
            prop_assert!((f(x) - v).abs() <= eps, "{} vs {}", f(x), v);
            if !zeros {
                // strictly increasing but flat at the turning point: the input
                // is determined to about the square root of the rounding
                let want = bisect(p.u_min(), p.u_max(), |y| f(y) >= v);
                prop_assert!((x - want).abs() <= 1e-6 * span, "{} vs {}", x, want);
            }
            p.step(&mut s, x);
        }
        prop_assert_eq!(&si[..p.state_len()], &s[..]);
    }
}
