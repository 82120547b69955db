//! Time-parallel simulation of the play, the Prandtl-Ishlinskii operator (and
//! so its exact inverse and the inverse-play model), bit for bit equal to the
//! serial recurrence.
//!
//! # The algorithm
//! One play step `y -> clamp(y, f - r, f + r)` only selects among its operands,
//! so a block of steps maps every initial state to either itself (when it stays
//! strictly inside every band of the block) or to where the block takes minus or
//! plus infinity: the block is summarised, without knowing its initial state,
//! by its two end states from `-inf` and `+inf` and by its extreme inputs
//! ([`lanes::compose`]). The input is cut into blocks and
//! 1. every block is run from `-inf` and `+inf` at once; once the two
//!    trajectories meet in every play (the input swept more than `2 r`), the
//!    state is known exactly whatever the initial state, and the run goes on
//!    from there with outputs (the speculative shortcut);
//! 2. a short serial pass composes the blocks' summaries into each block's
//!    true initial state;
//! 3. every block is re-run from its true initial state up to its meeting
//!    point, with outputs, and the state it reaches is checked, bit for bit,
//!    against the one pass 1 (or pass 2) predicted.
//!
//! Passes 1 and 3 treat `L` consecutive blocks as the lanes of SIMD vectors
//! (the instruction set is chosen at run time: AVX-512, AVX2, or the portable
//! build), and split the groups of blocks between threads for long inputs.
//! Each lane performs the serial recurrence's own floating-point operations in
//! its order, so outputs and final state equal the serial ones bit for bit; if
//! a check of pass 3 ever failed, the whole input would be run serially.
//!
//! # Threads
//! Inputs of [`PARALLEL_MIN`] samples or more use [`threads`] threads (with
//! `std`): `HYSTCOMP_THREADS` in the environment sets the count when the first
//! simulation starts, [`set_threads`] at any time; the default is the number of
//! cores. The run itself never allocates (its scratch is the caller's, or the
//! stack's in `step_block`); starting threads does, so a caller that must not
//! allocate (a real-time loop through the C ABI) sets one thread.
mod isa;
mod lanes;

pub(crate) use isa::Isa;
pub(crate) use lanes::Simd;
use lanes::{record_len, Record};

/// One operator's serial recurrence, in the form the lane kernels run: the
/// same floating-point operations, in the same order, on vectors of lanes.
/// Everything is `#[inline(always)]` so that it is compiled for the kernel's
/// instruction set.
pub(crate) trait Recurrence: Sync {
    /// Number of plays (the state length; at most the kernel's `N`).
    fn n(&self) -> usize;
    /// Threshold of play `j`.
    fn r(&self, j: usize) -> f64;
    /// The plays' input for input samples `u`.
    fn input<S: Simd>(&self, u: S) -> S;
    /// One play step, exactly as the serial recurrence does it.
    fn play<S: Simd>(r: S, f: S, y: S) -> S;
    /// The outputs from the play input `f` and the play outputs `p[j]`.
    fn output<S: Simd, const N: usize>(&self, f: S, p: &[S; N]) -> S;
    /// The serial recurrence itself (short inputs, the tail, the fallback).
    fn serial(&self, state: &mut [f64], input: &[f64], output: &mut [f64]);
}

/// The play step `clamp(y, f - r, f + r)` as `minpd` then `maxpd` (the
/// fixed-size P-I path's step, `prandtl_ishlinskii::play_fast`).
#[inline(always)]
pub(crate) fn play_select<S: Simd>(r: S, f: S, y: S) -> S {
    y.lt_pick(f.add(r)).gt_pick(f.sub(r))
}

/// The library play `(f - r).max((f + r).min(y))` ([`crate::play::play`]):
/// the same selections, except that a NaN `f` leaves `y` unchanged.
#[inline(always)]
pub(crate) fn play_std<S: Simd>(r: S, f: S, y: S) -> S {
    r.library_play(f, y)
}

/// The scratch `step_block` keeps on the stack (32 KiB: the full plan for
/// up to 32 plays and a few threads; a longer plan needs fewer groups).
pub const STACK_SCRATCH: usize = 4096;

/// Inputs shorter than this run serially.
pub const BLOCKED_MIN: usize = 4096;
/// Inputs at least this long are split between [`threads`] threads.
pub const PARALLEL_MIN: usize = 1 << 16;
/// Samples per block aimed at.
const BLOCK: usize = 1 << 20;
/// The fewest samples per block.
const MIN_BLOCK: usize = 256;
/// The most groups of blocks (longer inputs get longer blocks).
const MAX_GROUPS: usize = 256;

/// How an input is cut and run: block lengths, threads and instruction set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tuning {
    /// Samples per block aimed at.
    pub(crate) block: usize,
    /// The fewest samples per block.
    pub(crate) min_block: usize,
    /// Threads.
    pub(crate) threads: usize,
    /// Instruction set of the kernels.
    pub(crate) isa: Isa,
}

/// How a block of samples runs: the one choice an operator's block-run entry
/// point (`PrandtlIshlinskiiRef::run_block`, `Play::run_block`) takes beside its
/// buffers. Every choice gives the serial recurrence's outputs and final state,
/// bit for bit; they differ in speed and in where the scratch lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlockRun {
    /// The serial recurrence, sample after sample.
    Serial,
    /// With `std`, inputs of [`BLOCKED_MIN`] samples or more run time-parallel
    /// with a scratch of [`STACK_SCRATCH`] values on the stack (the caller's
    /// scratch is not used); shorter inputs, and every input without `std`,
    /// run serially. What the P-I's `step_block` does.
    Stack,
    /// Time-parallel in the caller's scratch, tuned for the input's length
    /// ([`scratch_len_for`] values for the full plan; a shorter scratch gives
    /// longer blocks or the serial run). No heap, with or without `std`.
    Scratch,
    /// Time-parallel in the caller's scratch with this tuning.
    Tuned(Tuning),
}

impl BlockRun {
    /// The tuning a time-parallel run of `len` samples takes in the caller's
    /// scratch (`None`: serial, or on the stack for [`BlockRun::Stack`]).
    #[inline(always)]
    fn tuning(self, len: usize) -> Option<Tuning> {
        match self {
            BlockRun::Serial | BlockRun::Stack => None,
            BlockRun::Scratch => Some(Tuning::for_len(len)),
            BlockRun::Tuned(t) => Some(t),
        }
    }
}

/// An operator whose block runs time-parallel: its [`Recurrence`] and the
/// run with a given tuning (which picks the kernel, e.g. a fixed-size one for
/// the number of plays).
pub(crate) trait Blocked: Recurrence {
    /// The time-parallel run with tuning `t` in `scratch` (what it saw of the
    /// play inputs when it ran blocked; serial when it could not).
    fn tuned(
        &self,
        state: &mut [f64],
        input: &[f64],
        output: &mut [f64],
        scratch: &mut [f64],
        t: &Tuning,
    ) -> Option<Seen>;
}

/// Run `k` over a block as `how` says (see [`BlockRun`]): the one place the
/// choice is read, for every operator's `run_block`.
#[inline(always)]
pub(crate) fn run_block<K: Blocked>(
    k: &K,
    state: &mut [f64],
    input: &[f64],
    output: &mut [f64],
    scratch: &mut [f64],
    how: BlockRun,
) -> Option<Seen> {
    #[cfg(feature = "std")]
    if how == BlockRun::Stack && input.len() >= BLOCKED_MIN {
        return on_stack(k, state, input, output);
    }
    match how.tuning(input.len().min(output.len())) {
        Some(t) => k.tuned(state, input, output, scratch, &t),
        None => {
            k.serial(state, input, output);
            None
        }
    }
}

/// The time-parallel run with its scratch on the stack. Never inlined: the
/// 32 KiB scratch would otherwise sit in the frame of every short block and
/// single step that does not use it, each paying its stack probes.
#[cfg(feature = "std")]
#[inline(never)]
fn on_stack<K: Blocked>(
    k: &K,
    state: &mut [f64],
    input: &[f64],
    output: &mut [f64],
) -> Option<Seen> {
    let mut scratch = [0.0; STACK_SCRATCH];
    let t = Tuning::for_len(input.len().min(output.len()));
    k.tuned(state, input, output, &mut scratch, &t)
}

impl Tuning {
    /// What a simulation of `len` samples uses.
    pub fn for_len(len: usize) -> Self {
        Tuning {
            block: BLOCK,
            min_block: MIN_BLOCK,
            threads: if len >= PARALLEL_MIN { threads() } else { 1 },
            isa: Isa::detect(),
        }
    }
}

/// Block lengths `b` with `8 b` a multiple of 4 KiB put the lanes' streams on
/// the same cache sets (and make loads alias earlier stores): keep `b` at 72
/// past a multiple of 512, so that eight lanes sit 576 bytes apart.
fn trim(b: usize) -> usize {
    const PAGE: usize = 512;
    const SKEW: usize = 72;
    if b < 2 * PAGE {
        return b;
    }
    let m = b % PAGE;
    if m >= SKEW {
        b - m + SKEW
    } else {
        b - m - PAGE + SKEW
    }
}

/// How an input is cut: `g1` groups of `lanes` blocks of `b1` samples, then
/// (when `b2 > 0`) one group of `lanes` blocks of `b2`, then a serial tail
/// from `tail`.
#[derive(Debug, Clone, Copy)]
struct Plan {
    lanes: usize,
    g1: usize,
    b1: usize,
    b2: usize,
    tail: usize,
}

impl Plan {
    fn new(len: usize, t: &Tuning, max_groups: usize) -> Option<Plan> {
        let lanes = t.isa.lanes();
        let threads = t.threads.max(1);
        let per = lanes * t.block.max(1);
        let mut g = len.div_ceil(per).max(threads).div_ceil(threads) * threads;
        g = g.min(max_groups);
        let b1 = loop {
            if g == 0 {
                return None;
            }
            let b = trim(len / (lanes * g));
            if b >= t.min_block.max(1) {
                break b;
            }
            g -= 1;
        };
        let rest = len - g * lanes * b1;
        let b2 = match trim(rest / lanes) {
            b if b >= t.min_block.max(1) && g < max_groups => b,
            _ => 0,
        };
        Some(Plan {
            lanes,
            g1: g,
            b1,
            b2,
            tail: g * lanes * b1 + lanes * b2,
        })
    }

    fn groups(&self) -> usize {
        self.g1 + usize::from(self.b2 > 0)
    }

    /// Start and block length of group `i`.
    fn group(&self, i: usize) -> (usize, usize) {
        if i < self.g1 {
            (i * self.lanes * self.b1, self.b1)
        } else {
            (self.g1 * self.lanes * self.b1, self.b2)
        }
    }
}

/// Scratch length [`run_in`] needs for `n` plays and `len` samples to run
/// with `t` (a shorter scratch gives fewer, longer blocks, or the serial run).
pub(crate) fn scratch_len(n: usize, len: usize, t: &Tuning) -> usize {
    let rl = record_len(n, t.isa.lanes());
    match Plan::new(len, t, MAX_GROUPS) {
        Some(p) => n + p.groups() * rl,
        None => 0,
    }
}

/// The instruction set the kernels use on this CPU: `"avx512"`, `"avx2"` or
/// `"portable"`.
pub fn simd() -> &'static str {
    Isa::detect().name()
}

/// Scratch length for the default tuning of `len` samples.
pub fn scratch_len_for(n: usize, len: usize) -> usize {
    scratch_len(n, len, &Tuning::for_len(len))
}

/// What a blocked run saw of the play inputs `f` of the whole input: whether
/// every one is finite, and then the largest `|f|`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seen {
    /// Every `f` finite.
    pub finite: bool,
    /// The largest `|f|` when every `f` is finite (otherwise unspecified: a
    /// block's record keeps only its extreme `f`, which may then be
    /// infinite).
    pub f_abs: f64,
}

impl Seen {
    /// Both seen.
    fn and(self, o: Seen) -> Seen {
        Seen {
            finite: self.finite && o.finite,
            f_abs: self.f_abs.max(o.f_abs),
        }
    }

    /// What `k`'s play inputs for `input` are, by a scan (`f` computed as the
    /// recurrence computes it).
    pub(crate) fn scan<K: Recurrence>(k: &K, input: &[f64]) -> Seen {
        input.iter().fold(
            Seen {
                finite: true,
                f_abs: 0.0,
            },
            |s, &u| {
                let f = k.input(Lanes1::splat(u)).0[0];
                Seen {
                    finite: s.finite && f.is_finite(),
                    f_abs: s.f_abs.max(f.abs()),
                }
            },
        )
    }
}

/// One lane of the portable vector (the scalar recurrence's own operations).
type Lanes1 = lanes::Lanes<1>;

/// Run `k` over `input` from `state` into `output` with `scratch`, bit for
/// bit as `k.serial`: blocked when the input is long enough and the scratch
/// holds a plan, otherwise serially. The blocked run also returns what it saw
/// of the play inputs (pass 1 scans them anyway); the serial run returns
/// `None`.
pub(crate) fn run_in<K: Recurrence, const N: usize>(
    k: &K,
    state: &mut [f64],
    input: &[f64],
    output: &mut [f64],
    scratch: &mut [f64],
    t: &Tuning,
) -> Option<Seen> {
    let n = k.n();
    let len = input.len().min(output.len());
    let plan = match scratch.len().checked_sub(n) {
        Some(room) if n <= N && state.len() == n && len >= t.min_block.max(1) => Plan::new(
            len,
            t,
            (room / record_len(n, t.isa.lanes())).min(MAX_GROUPS),
        ),
        _ => None,
    };
    let Some(plan) = plan else {
        k.serial(state, input, output);
        return None;
    };
    let (input, output) = (&input[..len], &mut output[..len]);
    let rl = record_len(n, plan.lanes);
    let (saved, records) = scratch.split_at_mut(n);
    saved.copy_from_slice(state);
    let records = &mut records[..plan.groups() * rl];
    let (main, tail) = output.split_at_mut(plan.tail);
    let isa = t.isa;
    let threads = t.threads.max(1).min(plan.groups());

    let ok = for_groups(&plan, threads, rl, input, main, records, &|x, y, b, rec| {
        isa.pass1::<K, N>(k, x, y, b, &mut Record::new(rec, n, plan.lanes));
        true
    }) && {
        for (i, rec) in records.chunks_mut(rl).enumerate() {
            Record::new(rec, n, plan.lanes).chain(state, |j| k.r(j), plan.group(i).1);
        }
        for_groups(&plan, threads, rl, input, main, records, &|x, y, b, rec| {
            isa.pass3::<K, N>(k, x, y, b, &Record::new(rec, n, plan.lanes))
        })
    };
    if ok {
        k.serial(state, &input[plan.tail..], tail);
    } else {
        #[cfg(test)]
        tests::FALLBACKS.fetch_add(1, core::sync::atomic::Ordering::Relaxed);
        state.copy_from_slice(saved);
        k.serial(state, input, output);
    }
    let seen = records
        .chunks(rl)
        .map(|rec| Record::seen_in(rec, n, plan.lanes))
        .fold(Seen::scan(k, &input[plan.tail..]), Seen::and);
    Some(seen)
}

/// A group's work: its input, its output, its block length, its record.
type GroupFn<'a> = dyn Fn(&[f64], &mut [f64], usize, &mut [f64]) -> bool + Sync + 'a;

/// Run `f` on every group, split into `threads` runs of consecutive groups;
/// `true` when every call returned `true`.
fn for_groups(
    plan: &Plan,
    threads: usize,
    rl: usize,
    x: &[f64],
    y: &mut [f64],
    records: &mut [f64],
    f: &GroupFn<'_>,
) -> bool {
    let groups = plan.groups();
    let run = |g0: usize, g1: usize, mut y: &mut [f64], mut recs: &mut [f64]| {
        let mut ok = true;
        for g in g0..g1 {
            let (start, b) = plan.group(g);
            let len = plan.lanes * b;
            let (yg, y_rest) = core::mem::take(&mut y).split_at_mut(len);
            let (rg, r_rest) = core::mem::take(&mut recs).split_at_mut(rl);
            ok &= f(&x[start..start + len], yg, b, rg);
            (y, recs) = (y_rest, r_rest);
        }
        ok
    };
    #[cfg(feature = "std")]
    if threads > 1 {
        return std::thread::scope(|scope| {
            let mut handles = std::vec::Vec::new();
            let mut inline = true;
            let (mut y, mut recs) = (y, records);
            let mut g0 = 0;
            for i in 0..threads {
                let g1 = groups * (i + 1) / threads;
                let end = if g1 < groups {
                    plan.group(g1).0
                } else {
                    plan.tail
                };
                let (yi, y_rest) = core::mem::take(&mut y).split_at_mut(end - plan.group(g0).0);
                let (ri, r_rest) = core::mem::take(&mut recs).split_at_mut((g1 - g0) * rl);
                (y, recs) = (y_rest, r_rest);
                let run = &run;
                let mut job = move || run(g0, g1, yi, ri);
                if i + 1 == threads {
                    inline &= job();
                } else {
                    match std::thread::Builder::new().spawn_scoped(scope, job) {
                        Ok(h) => handles.push(h),
                        // No thread: the work cannot be recovered from the
                        // moved closure, so report failure (the caller then
                        // runs serially).
                        Err(_) => inline = false,
                    }
                }
                g0 = g1;
            }
            handles
                .into_iter()
                .fold(inline, |ok, h| h.join().unwrap_or(false) && ok)
        });
    }
    let _ = threads;
    run(0, groups, y, records)
}

#[cfg(feature = "std")]
mod config {
    use crate::error::{Error, Result};
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// The thread count; 0 until first read or set.
    static THREADS: AtomicUsize = AtomicUsize::new(0);
    /// The most threads accepted.
    pub const MAX_THREADS: usize = 1024;

    /// The thread count long simulations use: the last [`set_threads`],
    /// else `HYSTCOMP_THREADS` (a whole number from 1 to [`MAX_THREADS`];
    /// anything else is ignored), else the number of cores.
    pub fn threads() -> usize {
        match THREADS.load(Ordering::Relaxed) {
            0 => {
                let n = std::env::var("HYSTCOMP_THREADS")
                    .ok()
                    .and_then(|v| v.trim().parse::<usize>().ok())
                    .filter(|n| (1..=MAX_THREADS).contains(n))
                    .unwrap_or_else(|| {
                        std::thread::available_parallelism().map_or(1, |n| n.get().min(MAX_THREADS))
                    });
                // Another thread may have set it meanwhile: keep theirs.
                match THREADS.compare_exchange(0, n, Ordering::Relaxed, Ordering::Relaxed) {
                    Ok(_) => n,
                    Err(set) => set,
                }
            }
            n => n,
        }
    }

    /// Set the thread count of long simulations (1 to [`MAX_THREADS`]).
    pub fn set_threads(n: usize) -> Result<()> {
        if n == 0 {
            return Err(Error::NotPositive("n"));
        }
        if n > MAX_THREADS {
            return Err(Error::AtMost("n", MAX_THREADS, "threads"));
        }
        THREADS.store(n, Ordering::Relaxed);
        Ok(())
    }
}

#[cfg(feature = "std")]
pub use config::{set_threads, threads, MAX_THREADS};

/// Without `std` there are no threads: always 1.
#[cfg(not(feature = "std"))]
pub fn threads() -> usize {
    1
}

#[cfg(test)]
mod tests;
