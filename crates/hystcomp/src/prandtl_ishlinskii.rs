//! The Prandtl-Ishlinskii operator of Shan & Leang eq. (10), in its discrete form
//!
//! ```text
//! v = offset + k f + sum_j w_j P_{r_j}[f],     f = g0 u + g1,
//! ```
//!
//! and its exact analytic inverse, itself a P-I operator.
//!
//! The state is the vector of play outputs `p_j` (length `n`); each play starts at
//! its initial output (zero by default, the "virgin" state of Shan & Leang eq. (8)).
//!
//! # The exact inverse
//! From the virgin state, a monotone increasing `f` from 0 traces the initial
//! loading curve `phi(f) = k f + sum_j w_j max(f - r_j, 0)`, piecewise linear with
//! slope `a_i = k + w_0 + ... + w_i` on `[r_i, r_{i+1}]` (slope `k` on `[0, r_0]`).
//! When every slope is positive, `phi` is invertible and the inverse operator is
//! the P-I operator with thresholds `r'_i = phi(r_i)` and weights
//! `k' = 1/k`, `w'_i = 1/a_i - 1/a_{i-1}` (`a_{-1} = k`), started from its virgin
//! state (Brokate & Sprekels 1996, sec. 2.3; Kuhnen 2003). A play with
//! `r_0 = 0` is the identity and is folded into `k` first (the inverse keeps a
//! zero-weight play at threshold 0 in its place, so both have `n` plays). The input and output
//! affine maps are inverted around it: `u = (f - g1)/g0` and `f` is fed
//! `v - offset`; a negative `g0` is moved into the inverse's input map with the
//! plays' odd symmetry `P_r[-x] = -P_r[x]` (from the virgin state), so the inverse
//! keeps positive `k'`.
use crate::error::{check_finite, check_finite1, Error, Result};
use crate::math;
#[cfg(feature = "alloc")]
use crate::operator::Operator;
use crate::play::play;
use crate::time_parallel::{self, BlockRun, Blocked, Recurrence, Simd};

#[cfg(feature = "alloc")]
use alloc::vec::Vec;

/// Largest number of plays accepted (a guard against hostile model files).
pub const MAX_PLAYS: usize = 1 << 16;

/// Parameters of a Prandtl-Ishlinskii operator, owning its arrays (needs
/// `alloc`; [`PrandtlIshlinskiiRef`] is the same operator on borrowed arrays).
#[cfg(feature = "alloc")]
#[derive(Debug, Clone, PartialEq)]
pub struct PrandtlIshlinskii {
    thresholds: Vec<f64>,
    weights: Vec<f64>,
    initial: Vec<f64>,
    k: f64,
    g0: f64,
    g1: f64,
    offset: f64,
    /// Each play's `(g1 + r_j, g1 - r_j)`, which a closed loop's chain step
    /// adds to `g0 u` ([`PrandtlIshlinskii::step_on_chain`]): formed once here
    /// rather than on every sample.
    chain: Vec<[f64; 2]>,
}

#[cfg(feature = "alloc")]
impl PrandtlIshlinskii {
    /// Build from thresholds (finite, >= 0, strictly increasing), weights (same
    /// length, finite), `k`, `g0` (non-zero), `g1` and the output `offset`.
    /// The plays start at zero.
    pub fn new(
        thresholds: Vec<f64>,
        weights: Vec<f64>,
        k: f64,
        g0: f64,
        g1: f64,
        offset: f64,
    ) -> Result<Self> {
        let n = thresholds.len();
        Self::with_initial(thresholds, weights, k, g0, g1, offset, alloc::vec![0.0; n])
    }

    /// As [`PrandtlIshlinskii::new`], with the plays' initial outputs given.
    pub fn with_initial(
        thresholds: Vec<f64>,
        weights: Vec<f64>,
        k: f64,
        g0: f64,
        g1: f64,
        offset: f64,
        initial: Vec<f64>,
    ) -> Result<Self> {
        PrandtlIshlinskiiRef {
            thresholds: &thresholds,
            weights: &weights,
            k,
            g0,
            g1,
            offset,
        }
        .check(Some(&initial))?;
        let chain = thresholds.iter().map(|&r| [g1 + r, g1 - r]).collect();
        Ok(PrandtlIshlinskii {
            thresholds,
            weights,
            initial,
            k,
            g0,
            g1,
            offset,
            chain,
        })
    }

    /// Shan & Leang's exponential form: `r_j = rho j` for `j = 1..n` and
    /// `w_j = lam exp(-delta r_j) rho` (`rho` is the quadrature step of eq. (10)).
    #[allow(clippy::too_many_arguments)]
    pub fn exponential(
        n: usize,
        rho: f64,
        lam: f64,
        delta: f64,
        k: f64,
        g0: f64,
        g1: f64,
        offset: f64,
    ) -> Result<Self> {
        let (thresholds, weights) = exponential_density(n, rho, lam, delta)?;
        Self::new(thresholds, weights, k, g0, g1, offset)
    }

    /// Thresholds `r_j`.
    pub fn thresholds(&self) -> &[f64] {
        &self.thresholds
    }
    /// Weights `w_j`.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
    /// Initial play outputs.
    pub fn initial(&self) -> &[f64] {
        &self.initial
    }
    /// Linear gain `k`.
    pub fn k(&self) -> f64 {
        self.k
    }
    /// Input gain `g0`.
    pub fn g0(&self) -> f64 {
        self.g0
    }
    /// Input offset `g1`.
    pub fn g1(&self) -> f64 {
        self.g1
    }
    /// Output offset.
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// The exact inverse operator (see the module documentation). Fails with
    /// [`Error::NoInverse`] when the initial loading curve is not strictly
    /// increasing (`"slopes"`), or when the plays do not start at zero
    /// (`"initial"`).
    pub fn inverse(&self) -> Result<PrandtlIshlinskii> {
        let n = self.thresholds.len();
        let mut thr = alloc::vec![0.0; n];
        let mut w = alloc::vec![0.0; n];
        let inv = self
            .as_ref()
            .inverse_into(&self.initial, &mut thr, &mut w)?;
        thr.truncate(inv.n);
        w.truncate(inv.n);
        PrandtlIshlinskii::new(thr, w, inv.k, inv.g0, inv.g1, inv.offset)
    }

    /// The parameters as a borrowed [`PrandtlIshlinskiiRef`].
    pub fn as_ref(&self) -> PrandtlIshlinskiiRef<'_> {
        PrandtlIshlinskiiRef {
            thresholds: &self.thresholds,
            weights: &self.weights,
            k: self.k,
            g0: self.g0,
            g1: self.g1,
            offset: self.offset,
        }
    }
}

#[cfg(feature = "alloc")]
impl PrandtlIshlinskii {
    /// One sample on a closed loop's serial chain: [`Operator::step`] up to
    /// rounding. For 8, 16 and 32 plays each play's bounds are formed as
    /// `g0 u + (g1 -+ r_j)`, one operation after `u` (`FUSED`: one
    /// multiply-add, [`crate::math::mul_add`]); other sizes take the step.
    #[inline(always)]
    pub(crate) fn step_on_chain<const FUSED: bool>(&self, state: &mut [f64], u: f64) -> f64 {
        macro_rules! try_n {
            ($n:literal) => {
                if let (Ok(p), Ok(c), Ok(w)) = (
                    <&mut [f64; $n]>::try_from(&mut *state),
                    <&[[f64; 2]; $n]>::try_from(&self.chain[..]),
                    <&[f64; $n]>::try_from(&self.weights[..]),
                ) {
                    return self.chain_fixed::<$n, FUSED>(p, c, w, u);
                }
            };
        }
        match state.len() {
            8 => try_n!(8),
            16 => try_n!(16),
            32 => try_n!(32),
            _ => {}
        }
        self.step(state, u)
    }

    /// [`PrandtlIshlinskii::step_on_chain`] for `N` plays.
    #[inline(always)]
    fn chain_fixed<const N: usize, const FUSED: bool>(
        &self,
        p: &mut [f64; N],
        c: &[[f64; 2]; N],
        w: &[f64; N],
        u: f64,
    ) -> f64 {
        let (g0, g1) = (self.g0, self.g1);
        let gu = g0 * u;
        let mut acc = [0.0; N];
        for j in 0..N {
            let [up, down] = c[j];
            let (hi, lo) = if FUSED {
                let m = crate::math::mul_add::<true>;
                (m(g0, u, up), m(g0, u, down))
            } else {
                (gu + up, gu + down)
            };
            let t = if p[j] < hi { p[j] } else { hi };
            p[j] = if t > lo { t } else { lo };
            acc[j] = w[j] * p[j];
        }
        self.offset + self.k * (gu + g1) + pairwise(&mut acc, |a, b| a + b, 0.0)
    }
}

/// The scalar parameters of an exact inverse written by
/// [`PrandtlIshlinskiiRef::inverse_into`]; its thresholds and weights are the first
/// `n` elements of the output slices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseParts {
    /// Number of plays of the inverse: `n`, as the forward operator (a folded
    /// zero-threshold play leaves a zero-weight play at threshold 0).
    pub n: usize,
    /// Linear gain `k'`.
    pub k: f64,
    /// Input gain `g0'` (+1 or -1).
    pub g0: f64,
    /// Input offset `g1'`.
    pub g1: f64,
    /// Output offset.
    pub offset: f64,
}

/// P-I parameters borrowed from storage the caller owns (a C struct, fixed-size
/// arrays): the same validation, step, block and exact inverse as
/// [`PrandtlIshlinskii`], without allocation. Construct it from parameters that
/// passed [`PrandtlIshlinskiiRef::validate`]; invalid parameters give meaningless
/// outputs (never undefined behaviour).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrandtlIshlinskiiRef<'a> {
    /// Thresholds `r_j` (finite, >= 0, strictly increasing).
    pub thresholds: &'a [f64],
    /// Weights `w_j`, one per threshold.
    pub weights: &'a [f64],
    /// Linear gain `k`.
    pub k: f64,
    /// Input gain `g0` (non-zero).
    pub g0: f64,
    /// Input offset `g1`.
    pub g1: f64,
    /// Output offset.
    pub offset: f64,
}

impl InverseParts {
    /// The inverse as a view of the arrays [`PrandtlIshlinskiiRef::inverse_into`]
    /// wrote (pass those arrays: the view takes their first `n` elements, or
    /// all of a shorter array, which never happens with them).
    pub fn view<'a>(&self, thresholds: &'a [f64], weights: &'a [f64]) -> PrandtlIshlinskiiRef<'a> {
        PrandtlIshlinskiiRef {
            thresholds: &thresholds[..self.n.min(thresholds.len())],
            weights: &weights[..self.n.min(weights.len())],
            k: self.k,
            g0: self.g0,
            g1: self.g1,
            offset: self.offset,
        }
    }
}

impl PrandtlIshlinskiiRef<'_> {
    /// The checks of [`PrandtlIshlinskii::with_initial`], with `initial` the
    /// plays' initial outputs.
    pub fn validate(&self, initial: &[f64]) -> Result<()> {
        self.check(Some(initial))
    }

    /// As [`PrandtlIshlinskiiRef::validate`] with every play starting at zero
    /// (the checks of [`PrandtlIshlinskii::new`]).
    pub fn validate_virgin(&self) -> Result<()> {
        self.check(None)
    }

    /// The checks, in one order for every entry point; `None`: plays at zero.
    pub(crate) fn check(&self, initial: Option<&[f64]>) -> Result<()> {
        let thresholds = self.thresholds;
        check_finite("thresholds", thresholds)?;
        check_finite("weights", self.weights)?;
        if let Some(initial) = initial {
            check_finite("initial", initial)?;
        }
        check_finite1("k", self.k)?;
        check_finite1("g0", self.g0)?;
        check_finite1("g1", self.g1)?;
        check_finite1("offset", self.offset)?;
        if thresholds.len() > MAX_PLAYS {
            return Err(Error::AtMost("thresholds", MAX_PLAYS, "plays"));
        }
        if self.weights.len() != thresholds.len() {
            return Err(Error::LengthMismatch("weights"));
        }
        if initial.is_some_and(|i| i.len() != thresholds.len()) {
            return Err(Error::LengthMismatch("initial"));
        }
        if thresholds.iter().any(|&r| r < 0.0) {
            return Err(Error::Negative("thresholds"));
        }
        if thresholds.windows(2).any(|w| w[1] <= w[0]) {
            return Err(Error::NotIncreasing("thresholds"));
        }
        if self.g0 == 0.0 {
            return Err(Error::Zero("g0"));
        }
        Ok(())
    }

    /// The exact inverse (see the module documentation) written into
    /// `thresholds_out` and `weights_out` (each at least `n` long); returns its
    /// scalars and play count ([`InverseParts::view`] turns the three into the
    /// inverse operator). `initial` holds the plays' initial outputs, which must
    /// all be zero (an empty slice stands for all zero). Fails as
    /// [`PrandtlIshlinskii::inverse`] does, and with [`Error::TooLarge`] when an
    /// output slice is too short.
    pub fn inverse_into(
        &self,
        initial: &[f64],
        thresholds_out: &mut [f64],
        weights_out: &mut [f64],
    ) -> Result<InverseParts> {
        if initial.iter().any(|&p| p != 0.0) {
            return Err(Error::NoInverse("initial"));
        }
        // Fold a zero-threshold play (the identity) into k.
        let (k, thr, wts) = match (self.thresholds.split_first(), self.weights.split_first()) {
            (Some((&0.0, thr)), Some((&w0, wts))) => (self.k + w0, thr, wts),
            _ => (self.k, self.thresholds, self.weights),
        };
        if k <= 0.0 {
            return Err(Error::NoInverse("slopes"));
        }
        let n = self.thresholds.len();
        if thresholds_out.len() < n || weights_out.len() < n {
            return Err(Error::TooLarge("thresholds"));
        }
        // Keep the play count: the folded identity play becomes a zero-weight play.
        let first = n - thr.len();
        if first == 1 {
            thresholds_out[0] = 0.0;
            weights_out[0] = 0.0;
        }
        let s = 1.0 / math::abs(self.g0);
        let sign = math::signum(self.g0);
        let mut slope_prev = k;
        let mut phi = 0.0; // phi(r_{i-1})
        let mut r_prev = 0.0;
        for (i, (&r, &w)) in (first..).zip(thr.iter().zip(wts)) {
            phi += slope_prev * (r - r_prev);
            let slope = slope_prev + w;
            if slope <= 0.0 || !slope.is_finite() {
                return Err(Error::NoInverse("slopes"));
            }
            thresholds_out[i] = phi;
            weights_out[i] = (1.0 / slope - 1.0 / slope_prev) * s;
            slope_prev = slope;
            r_prev = r;
        }
        // Thresholds must stay strictly increasing in floating point.
        if thresholds_out[..n].windows(2).any(|w| w[1] <= w[0]) {
            return Err(Error::NoInverse("thresholds"));
        }
        // Inverse: u = (F[v - offset] - g1)/g0 where F is the inverse loading P-I.
        // With g0 < 0: (F[x])/g0 = F[-x]/|g0| by odd symmetry, so the input map
        // becomes -(v - offset).
        Ok(InverseParts {
            n,
            k: (1.0 / k) * s,
            g0: sign,
            g1: -sign * self.offset,
            offset: -self.g1 / self.g0,
        })
    }

    /// One sample (as [`Operator::step`]); `state` holds one play output per
    /// threshold.
    #[inline]
    pub fn step(&self, state: &mut [f64], u: f64) -> f64 {
        // n = 8, 16, 32 run the block path's code, so step and block agree bit
        // for bit.
        let mut y = [0.0];
        if self.fixed(state, &[u], &mut y) {
            return y[0];
        }
        let f = self.g0 * u + self.g1;
        // The generic path (other n; the block form calls this per sample).
        let mut acc = 0.0;
        for ((p, &r), &w) in state.iter_mut().zip(self.thresholds).zip(self.weights) {
            *p = play(r, f, *p);
            acc += w * *p;
        }
        self.offset + self.k * f + acc
    }

    /// A block of samples from `state`, run as `how` says: the one block-run
    /// entry point. Every choice gives the serial recurrence's outputs and
    /// final state bit for bit (fixed-size paths for `n = 8, 16, 32`; see
    /// [`BlockRun`] and [`time_parallel`]). `scratch` is the caller's for
    /// [`BlockRun::Scratch`] and [`BlockRun::Tuned`] (`&mut []` otherwise).
    /// Returns what a time-parallel run saw of the play inputs (`None` for a
    /// serial run).
    #[inline]
    pub fn run_block(
        &self,
        state: &mut [f64],
        input: &[f64],
        output: &mut [f64],
        scratch: &mut [f64],
        how: BlockRun,
    ) -> Option<time_parallel::Seen> {
        time_parallel::run_block(self, state, input, output, scratch, how)
    }

    /// [`Self::run_block`] with [`BlockRun::Stack`], and whether every input and
    /// output sample is finite (as [`Operator::step_block_finite`]) at no cost
    /// beyond the run: the time-parallel run scans its input anyway, and an
    /// output can only overflow when `|f|` times the weights approaches the
    /// largest double ([`Self::output_bound`]); only then is the output
    /// scanned.
    pub fn step_block_finite(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) -> bool {
        let len = input.len().min(output.len());
        let (input, output) = (&input[..len], &mut output[..len]);
        let seen = self
            .run_block(state, input, output, &mut [], BlockRun::Stack)
            .unwrap_or_else(|| time_parallel::Seen::scan(self, input));
        seen.finite
            && (self.output_bound(seen.f_abs) < f64::MAX / 4.0
                || crate::error::first_nonfinite(output).is_none())
    }

    /// A bound on `|output|` (and on every partial sum the output's
    /// evaluation forms) when every play input has `|f| <= f_abs`: each play
    /// output is within `r_j` of `f`, so `|v| <= |offset| + |k| F + sum |w_j|
    /// (F + r_j)`.
    fn output_bound(&self, f_abs: f64) -> f64 {
        let plays = self
            .thresholds
            .iter()
            .zip(self.weights)
            .fold(0.0, |b, (&r, &w)| b + w.abs() * (f_abs + r));
        self.offset.abs() + self.k.abs() * f_abs + plays
    }

    /// The serial recurrence over a block.
    fn serial_block(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
        if !self.fixed(state, input, output) {
            for (y, &x) in output.iter_mut().zip(input) {
                *y = self.step(state, x);
            }
        }
    }

    /// Run the fixed-size path when `n` is 8, 16 or 32 (fixed-size arrays the
    /// compiler keeps in registers and vectorises across the plays); `false`
    /// (nothing done) for other `n`.
    #[inline(always)]
    fn fixed(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) -> bool {
        macro_rules! try_n {
            ($n:literal) => {
                if let (Ok(s), Ok(r), Ok(w)) = (
                    <&mut [f64; $n]>::try_from(&mut *state),
                    <&[f64; $n]>::try_from(self.thresholds),
                    <&[f64; $n]>::try_from(self.weights),
                ) {
                    block_fixed(
                        s,
                        r,
                        w,
                        self.k,
                        self.g0,
                        self.g1,
                        self.offset,
                        input,
                        output,
                    );
                    return true;
                }
            };
        }
        match state.len() {
            8 => try_n!(8),
            16 => try_n!(16),
            32 => try_n!(32),
            _ => {}
        }
        false
    }
}

/// Thresholds and weights of Shan & Leang's exponential density (see
/// [`PrandtlIshlinskii::exponential`]).
#[cfg(feature = "alloc")]
pub fn exponential_density(
    n: usize,
    rho: f64,
    lam: f64,
    delta: f64,
) -> Result<(Vec<f64>, Vec<f64>)> {
    check_density(n, rho, lam, delta)?;
    let mut thresholds = alloc::vec![0.0; n];
    let mut weights = alloc::vec![0.0; n];
    exponential_density_into(n, rho, lam, delta, &mut thresholds, &mut weights)?;
    Ok((thresholds, weights))
}

/// [`exponential_density`] into caller arrays: the first `n` elements of
/// `thresholds_out` and `weights_out` (`TooLarge("n")` when either is shorter).
/// With them, `PrandtlIshlinskiiRef { thresholds: &thresholds_out[..n], .. }`
/// is the operator of [`PrandtlIshlinskii::exponential`], without a heap.
pub fn exponential_density_into(
    n: usize,
    rho: f64,
    lam: f64,
    delta: f64,
    thresholds_out: &mut [f64],
    weights_out: &mut [f64],
) -> Result<()> {
    check_density(n, rho, lam, delta)?;
    if thresholds_out.len() < n || weights_out.len() < n {
        return Err(Error::TooLarge("n"));
    }
    let (thresholds, weights) = (&mut thresholds_out[..n], &mut weights_out[..n]);
    for ((r, w), j) in thresholds.iter_mut().zip(weights.iter_mut()).zip(1usize..) {
        *r = rho * j as f64;
        *w = lam * libm::exp(-delta * *r) * rho;
    }
    if !weights.iter().all(|w| w.is_finite()) {
        return Err(Error::NonFinite("delta"));
    }
    Ok(())
}

fn check_density(n: usize, rho: f64, lam: f64, delta: f64) -> Result<()> {
    check_finite1("rho", rho)?;
    check_finite1("lam", lam)?;
    check_finite1("delta", delta)?;
    if n == 0 {
        return Err(Error::Empty("n"));
    }
    if n > MAX_PLAYS {
        return Err(Error::AtMost("n", MAX_PLAYS, "plays"));
    }
    if rho <= 0.0 {
        return Err(Error::NotPositive("rho"));
    }
    Ok(())
}

#[cfg(feature = "alloc")]
impl Operator for PrandtlIshlinskii {
    fn state_len(&self) -> usize {
        self.thresholds.len()
    }

    fn init_state(&self, state: &mut [f64]) {
        for (s, &p) in state.iter_mut().zip(&self.initial) {
            *s = p;
        }
    }

    #[inline]
    fn step(&self, state: &mut [f64], u: f64) -> f64 {
        self.as_ref().step(state, u)
    }

    fn step_block(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
        self.as_ref()
            .run_block(state, input, output, &mut [], BlockRun::Stack);
    }

    fn step_block_finite(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) -> bool {
        self.as_ref().step_block_finite(state, input, output)
    }
}

/// The play step of [`play`] as one `minsd` and one `maxsd`: `f64::min`/`max`
/// carry NaN handling that x86 turns into extra instructions on the loop-carried
/// path. Inputs are finite here (validated parameters, finite state), where both
/// give the same value (up to the sign of a zero).
#[inline(always)]
fn play_fast(r: f64, x: f64, y: f64) -> f64 {
    let hi = x + r;
    let lo = x - r;
    let t = if y < hi { y } else { hi };
    if t > lo {
        t
    } else {
        lo
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn block_fixed<const N: usize>(
    state: &mut [f64; N],
    r: &[f64; N],
    w: &[f64; N],
    k: f64,
    g0: f64,
    g1: f64,
    offset: f64,
    input: &[f64],
    output: &mut [f64],
) {
    let mut p = *state;
    for (y, &u) in output.iter_mut().zip(input) {
        let f = g0 * u + g1;
        let mut acc = [0.0; N];
        for j in 0..N {
            p[j] = play_fast(r[j], f, p[j]);
            acc[j] = w[j] * p[j];
        }
        // Pairwise sum: a short dependency chain that stays in vector registers
        // (step() runs this same code for n = 8, so the two agree bit for bit).
        *y = offset + k * f + pairwise(&mut acc, |a, b| a + b, 0.0);
    }
    *state = p;
}

/// The pairwise sum of `acc` (destroyed), in the one order the fixed-size path
/// and its time-parallel form share; `zero` when `N = 0`.
#[inline(always)]
fn pairwise<T: Copy, const N: usize>(acc: &mut [T; N], add: impl Fn(T, T) -> T, zero: T) -> T {
    let mut m = N;
    while m > 1 {
        let half = m / 2;
        for j in 0..half {
            acc[j] = add(acc[j], acc[j + half]);
        }
        if m % 2 == 1 {
            acc[0] = add(acc[0], acc[m - 1]);
        }
        m = half;
    }
    if N > 0 {
        acc[0]
    } else {
        zero
    }
}

/// Plays of the generic (not fixed-size) path the time-parallel run takes;
/// more run serially.
const GENERIC_PLAYS: usize = 32;

/// The fixed-size path (`M` = 8, 16 or 32 plays) as a time-parallel recurrence.
struct Fixed<'a, const M: usize> {
    r: &'a [f64; M],
    w: &'a [f64; M],
    op: &'a PrandtlIshlinskiiRef<'a>,
}

impl<const M: usize> Recurrence for Fixed<'_, M> {
    #[inline(always)]
    fn n(&self) -> usize {
        M
    }
    #[inline(always)]
    fn r(&self, j: usize) -> f64 {
        self.r[j]
    }
    #[inline(always)]
    fn input<S: Simd>(&self, u: S) -> S {
        S::splat(self.op.g0).mul(u).add(S::splat(self.op.g1))
    }
    #[inline(always)]
    fn play<S: Simd>(r: S, f: S, y: S) -> S {
        time_parallel::play_select(r, f, y)
    }
    #[inline(always)]
    fn output<S: Simd, const N: usize>(&self, f: S, p: &[S; N]) -> S {
        // A plain loop, not `array::from_fn`: for 16 and 32 plays that call is
        // not inlined, so it would run once a sample outside the kernel's
        // instruction set, with its vectors through memory.
        let mut acc = [S::splat(0.0); M];
        for (a, (&w, &pj)) in acc.iter_mut().zip(self.w.iter().zip(p)) {
            *a = S::splat(w).mul(pj);
        }
        let sum = pairwise(&mut acc, S::add, S::splat(0.0));
        let (k, offset) = (S::splat(self.op.k), S::splat(self.op.offset));
        offset.add(k.mul(f)).add(sum)
    }
    fn serial(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
        self.op.serial_block(state, input, output)
    }
}

/// The P-I's time-parallel run picks its kernel by the number of plays.
impl Blocked for PrandtlIshlinskiiRef<'_> {
    /// On the fixed-size path's recurrence for `n = 8, 16, 32`, the generic
    /// one otherwise.
    fn tuned(
        &self,
        state: &mut [f64],
        input: &[f64],
        output: &mut [f64],
        scratch: &mut [f64],
        t: &time_parallel::Tuning,
    ) -> Option<time_parallel::Seen> {
        macro_rules! try_n {
            ($n:literal) => {
                if let (Ok(r), Ok(w)) = (
                    <&[f64; $n]>::try_from(self.thresholds),
                    <&[f64; $n]>::try_from(self.weights),
                ) {
                    let k = Fixed { r, w, op: self };
                    return time_parallel::run_in::<_, $n>(&k, state, input, output, scratch, t);
                }
            };
        }
        match state.len() {
            8 => try_n!(8),
            16 => try_n!(16),
            32 => try_n!(32),
            _ => {}
        }
        time_parallel::run_in::<_, GENERIC_PLAYS>(self, state, input, output, scratch, t)
    }
}

/// The generic path (any number of plays) as a time-parallel recurrence.
impl Recurrence for PrandtlIshlinskiiRef<'_> {
    #[inline(always)]
    fn n(&self) -> usize {
        self.thresholds.len()
    }
    #[inline(always)]
    fn r(&self, j: usize) -> f64 {
        self.thresholds[j]
    }
    #[inline(always)]
    fn input<S: Simd>(&self, u: S) -> S {
        S::splat(self.g0).mul(u).add(S::splat(self.g1))
    }
    #[inline(always)]
    fn play<S: Simd>(r: S, f: S, y: S) -> S {
        time_parallel::play_std(r, f, y)
    }
    #[inline(always)]
    fn output<S: Simd, const N: usize>(&self, f: S, p: &[S; N]) -> S {
        let mut acc = S::splat(0.0);
        for (pj, &w) in p.iter().zip(self.weights) {
            acc = acc.add(S::splat(w).mul(*pj));
        }
        S::splat(self.offset).add(S::splat(self.k).mul(f)).add(acc)
    }
    fn serial(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
        self.serial_block(state, input, output)
    }
}

operator_kind!(PrandtlIshlinskii => PrandtlIshlinskii);

// The P-I operator's model-file params.
model_file_params! {
    use super::PrandtlIshlinskii;
    params PiParams;

    play_sum_params! {
        /// `"PrandtlIshlinskii"`: thresholds, weights and the affine maps.
        pub struct PiParams {
            /// Output offset (default 0).
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub offset: Option<f64>,
            /// The plays' initial outputs (default all 0).
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub initial: Option<Vec<f64>>,
        }
    }

    impl PlainParams for PiParams {
        fn check(&self, kind: &str) -> Result<(), FileError> {
            plays(kind, &self.thresholds)
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let (t, w, k, g0, g1) = self.play_args();
            let offset = self.offset.unwrap_or(0.0);
            let initial = self
                .initial
                .clone()
                .unwrap_or_else(|| alloc::vec![0.0; t.len()]);
            let op = PrandtlIshlinskii::with_initial(t, w, k, g0, g1, offset, initial);
            Ok(Model::PrandtlIshlinskii(op.map_err(core(kind))?))
        }
    }
}

// Tests of the borrowed form: they need no heap in the code under test (the
// test code itself uses std), so they run under every feature set.
#[cfg(test)]
mod view_tests {
    use super::*;
    use proptest::prelude::*;
    use std::{vec, vec::Vec};

    /// Run a view from zero plays.
    fn run(op: &PrandtlIshlinskiiRef<'_>, u: &[f64]) -> Vec<f64> {
        let mut s = vec![0.0; op.thresholds.len()];
        let mut y = vec![0.0; u.len()];
        op.run_block(&mut s, u, &mut y, &mut [], BlockRun::Stack);
        y
    }

    /// `back` (the inverse run on `v`, the forward run on `u`) and `fwd` (the
    /// forward run on the inverse's run on `u`) both give `u` again, to 1e-9
    /// of the range of `v` (at least 1).
    pub(super) fn check_round_trip(
        u: &[f64],
        v: &[f64],
        back: &[f64],
        fwd: &[f64],
    ) -> core::result::Result<(), TestCaseError> {
        let range =
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min);
        let scale = range.max(1.0);
        for (a, b) in u.iter().zip(back) {
            prop_assert!((a - b).abs() <= 1e-9 * scale, "u {} back {}", a, b);
        }
        for (a, b) in u.iter().zip(fwd) {
            prop_assert!(
                (a - b).abs() <= 1e-9 * scale,
                "u {} forward of inverse {}",
                a,
                b
            );
        }
        Ok(())
    }

    fn view<'a>(thresholds: &'a [f64], weights: &'a [f64], k: f64) -> PrandtlIshlinskiiRef<'a> {
        PrandtlIshlinskiiRef {
            thresholds,
            weights,
            k,
            g0: 1.0,
            g1: 0.0,
            offset: 0.0,
        }
    }

    #[test]
    fn hand_worked_two_plays_on_arrays() {
        // v = 0.5 f + 1*P_1[f] + 2*P_2[f], f = u; P_1: 0, 2, 2, 0;  P_2: 0, 1, 1, 1.
        let op = view(&[1.0, 2.0], &[1.0, 2.0], 0.5);
        assert_eq!(op.validate_virgin(), Ok(()));
        let mut s = [0.0; 2];
        let mut y = [0.0; 4];
        op.run_block(
            &mut s,
            &[0.5, 3.0, 1.5, -1.0],
            &mut y,
            &mut [],
            BlockRun::Stack,
        );
        assert_eq!(
            y,
            [0.25, 1.5 + 2.0 + 2.0, 0.75 + 2.0 + 2.0, -0.5 + 0.0 + 2.0]
        );
        assert_eq!(s, [0.0, 1.0]);
        // The affine maps: f = 2 u + 1, output offset 3: one play r = 1, w = 1.
        let op = PrandtlIshlinskiiRef {
            g0: 2.0,
            g1: 1.0,
            offset: 3.0,
            ..view(&[1.0], &[1.0], 0.5)
        };
        let mut s = [0.0];
        // u = 1: f = 3, P = 2, v = 3 + 1.5 + 2; u = 0: f = 1, P = 2, v = 3 + 0.5 + 2.
        assert_eq!(op.step(&mut s, 1.0), 6.5);
        assert_eq!(op.step(&mut s, 0.0), 5.5);
    }

    #[test]
    fn inverse_into_hand_examples() {
        // k = 1, one play r = 1 with w = 1: phi has slope 1 on [0,1], 2 beyond.
        let (mut t, mut w) = ([9.0; 3], [9.0; 3]);
        let inv = view(&[1.0], &[1.0], 1.0)
            .inverse_into(&[0.0], &mut t, &mut w)
            .unwrap();
        assert_eq!(
            inv,
            InverseParts {
                n: 1,
                k: 1.0,
                g0: 1.0,
                g1: -0.0,
                offset: -0.0
            }
        );
        assert_eq!((t[0], w[0]), (1.0, -0.5));
        assert_eq!((t[1], w[1]), (9.0, 9.0), "only n elements are written");
        let v = inv.view(&t, &w);
        assert_eq!((v.thresholds, v.weights), (&[1.0][..], &[-0.5][..]));
        // A play at threshold 0 is folded into k (0.5 + 0.5 = 1) and stays as a
        // zero-weight play at 0; the next slope is 1 + 1 = 2: w' = 1/2 - 1.
        let inv = view(&[0.0, 1.0], &[0.5, 1.0], 0.5)
            .inverse_into(&[], &mut t, &mut w)
            .unwrap();
        assert_eq!((inv.n, inv.k), (2, 1.0));
        assert_eq!((&t[..2], &w[..2]), (&[0.0, 1.0][..], &[0.0, -0.5][..]));
        // g0 = -2, g1 = 1, offset 3: u = (F[v - 3] - 1) / -2 = F[-(v - 3)] / 2 + 1/2.
        let op = PrandtlIshlinskiiRef {
            g0: -2.0,
            g1: 1.0,
            offset: 3.0,
            ..view(&[1.0], &[1.0], 1.0)
        };
        let inv = op.inverse_into(&[0.0], &mut t, &mut w).unwrap();
        assert_eq!((inv.k, inv.g0, inv.g1, inv.offset), (0.5, -1.0, 3.0, 0.5));
        assert_eq!((t[0], w[0]), (1.0, -0.25));
    }

    #[test]
    fn inverse_into_conditions() {
        let (mut t, mut w) = ([0.0; 2], [0.0; 2]);
        let falling = view(&[1.0, 2.0], &[-0.6, 0.1], 0.5);
        assert_eq!(
            falling.inverse_into(&[], &mut t, &mut w),
            Err(Error::NoInverse("slopes"))
        );
        let flat = view(&[1.0], &[1.0], 0.0);
        assert_eq!(
            flat.inverse_into(&[], &mut t, &mut w),
            Err(Error::NoInverse("slopes"))
        );
        let op = view(&[1.0, 2.0], &[1.0, 1.0], 1.0);
        assert_eq!(
            op.inverse_into(&[0.0, 0.5], &mut t, &mut w),
            Err(Error::NoInverse("initial"))
        );
        let mut short = [0.0; 1];
        assert_eq!(
            op.inverse_into(&[], &mut short, &mut w),
            Err(Error::TooLarge("thresholds"))
        );
        assert_eq!(
            op.inverse_into(&[], &mut t, &mut short),
            Err(Error::TooLarge("thresholds"))
        );
        assert!(op.inverse_into(&[], &mut t, &mut w).is_ok());
    }

    #[test]
    fn validate_rejects_bad_parameters() {
        let e = |t: &[f64], w: &[f64]| view(t, w, 1.0).validate_virgin().unwrap_err();
        assert_eq!(
            e(&[1.0, 1.0], &[1.0, 1.0]),
            Error::NotIncreasing("thresholds")
        );
        assert_eq!(e(&[-1.0], &[1.0]), Error::Negative("thresholds"));
        assert_eq!(e(&[1.0], &[1.0, 2.0]), Error::LengthMismatch("weights"));
        assert_eq!(e(&[f64::NAN], &[1.0]), Error::NonFinite("thresholds"));
        assert_eq!(e(&[1.0], &[f64::INFINITY]), Error::NonFinite("weights"));
        let op = view(&[1.0, 2.0], &[1.0, 1.0], 1.0);
        assert_eq!(op.validate(&[0.0]), Err(Error::LengthMismatch("initial")));
        assert_eq!(
            op.validate(&[0.0, f64::NAN]),
            Err(Error::NonFinite("initial"))
        );
        assert_eq!(op.validate(&[0.0, 0.5]), Ok(()));
        assert_eq!(op.validate_virgin(), Ok(()));
        let zero_gain = PrandtlIshlinskiiRef { g0: 0.0, ..op };
        assert_eq!(zero_gain.validate_virgin(), Err(Error::Zero("g0")));
        let nan_offset = PrandtlIshlinskiiRef {
            offset: f64::NAN,
            ..op
        };
        assert_eq!(
            nan_offset.validate_virgin(),
            Err(Error::NonFinite("offset"))
        );
    }

    #[test]
    fn exponential_density_into_hand_worked() {
        // delta = 0: every weight is lam * rho.
        let (mut t, mut w) = ([7.0; 3], [7.0; 3]);
        exponential_density_into(2, 0.5, 2.0, 0.0, &mut t, &mut w).unwrap();
        assert_eq!((t, w), ([0.5, 1.0, 7.0], [1.0, 1.0, 7.0]));
        // delta = ln 2 / rho halves each weight: lam exp(-delta r_j) rho.
        let d = core::f64::consts::LN_2 / 0.5;
        exponential_density_into(3, 0.5, 2.0, d, &mut t, &mut w).unwrap();
        for (got, want) in w.iter().zip([0.5, 0.25, 0.125]) {
            assert!((got - want).abs() < 1e-15, "{got} vs {want}");
        }
        assert_eq!(
            exponential_density_into(4, 0.5, 1.0, 0.0, &mut t, &mut w),
            Err(Error::TooLarge("n"))
        );
        assert_eq!(
            exponential_density_into(0, 0.5, 1.0, 0.0, &mut t, &mut w),
            Err(Error::Empty("n"))
        );
        assert_eq!(
            exponential_density_into(2, 0.0, 1.0, 0.0, &mut t, &mut w),
            Err(Error::NotPositive("rho"))
        );
        assert_eq!(
            exponential_density_into(2, 0.5, 1.0, -1e4, &mut t, &mut w),
            Err(Error::NonFinite("delta"))
        );
        assert_eq!(
            exponential_density_into(MAX_PLAYS + 1, 0.5, 1.0, 0.0, &mut t, &mut w),
            Err(Error::AtMost("n", MAX_PLAYS, "plays"))
        );
    }

    /// Arbitrary valid parameters: thresholds, weights and (k, g0, g1, offset).
    pub(super) fn arb_params() -> impl Strategy<Value = (Vec<f64>, Vec<f64>, [f64; 4])> {
        (
            1usize..10,
            0.1f64..2.0,
            -1.0f64..1.0,
            0.0f64..0.5,
            0.2f64..3.0,
            -0.5f64..0.5,
            -1.0f64..1.0,
        )
            .prop_flat_map(|(n, k, g1, r0, g0, off, sgn)| {
                (
                    prop::collection::vec(0.01f64..1.0, n),
                    prop::collection::vec(0.0f64..1.0, n),
                    Just((k, g1, r0, if sgn < 0.0 { -g0 } else { g0 }, off)),
                )
            })
            .prop_map(|(gaps, w, (k, g1, r0, g0, off))| {
                let mut r = r0;
                let thr: Vec<f64> = gaps
                    .iter()
                    .map(|g| {
                        let t = r;
                        r += g;
                        t
                    })
                    .collect();
                (thr, w, [k, g0, g1, off])
            })
    }

    proptest! {
        #[test]
        fn inverse_into_round_trip((thr, w, [k, g0, g1, offset]) in arb_params(),
                                   u in prop::collection::vec(-3.0f64..3.0, 1..80)) {
            let op = PrandtlIshlinskiiRef { thresholds: &thr, weights: &w, k, g0, g1, offset };
            prop_assert_eq!(op.validate_virgin(), Ok(()));
            let (mut t_inv, mut w_inv) = ([0.0; 16], [0.0; 16]);
            let parts = op.inverse_into(&[], &mut t_inv, &mut w_inv).unwrap();
            let inv = parts.view(&t_inv, &w_inv);
            prop_assert_eq!(inv.validate_virgin(), Ok(()));
            prop_assert_eq!(inv.thresholds.len(), thr.len());
            let v = run(&op, &u);
            check_round_trip(&u, &v, &run(&inv, &v), &run(&op, &run(&inv, &u)))?;
        }

        #[test]
        fn block_equals_steps_bitwise_fixed_n(n in prop::sample::select(vec![8usize, 16, 32]),
                                              seed in prop::collection::vec(0.01f64..1.0, 64),
                                              u in prop::collection::vec(-3.0f64..3.0, 1..200)) {
            let gaps = &seed[..n];
            let w: Vec<f64> = seed[32..32 + n].iter().map(|x| 1.2 * x - 0.2).collect();
            let thr: Vec<f64> = gaps.iter().scan(0.0, |r, g| { *r += g; Some(*r) }).collect();
            let op = PrandtlIshlinskiiRef { thresholds: &thr, weights: &w, k: 0.7, g0: 1.1, g1: 0.05, offset: -0.2 };
            let mut s = vec![0.0; n];
            let stepped: Vec<f64> = u.iter().map(|&x| op.step(&mut s, x)).collect();
            prop_assert_eq!(stepped, run(&op, &u));
        }
    }
}

/// Tests of the owning form.
#[cfg(all(test, feature = "alloc"))]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::vec;

    fn run(op: &PrandtlIshlinskii, u: &[f64]) -> Vec<f64> {
        let mut s = alloc::vec![0.0; op.state_len()];
        op.init_state(&mut s);
        let mut y = alloc::vec![0.0; u.len()];
        op.step_block(&mut s, u, &mut y);
        y
    }

    #[test]
    fn hand_worked_two_plays() {
        // v = 0.5 f + 1*P_1[f] + 2*P_2[f], f = u.
        let op =
            PrandtlIshlinskii::new(vec![1.0, 2.0], vec![1.0, 2.0], 0.5, 1.0, 0.0, 0.0).unwrap();
        let u = [0.5, 3.0, 1.5, -1.0];
        // P_1: 0, 2, 2, 0;  P_2: 0, 1, 1, 1
        let want = [0.25, 1.5 + 2.0 + 2.0, 0.75 + 2.0 + 2.0, -0.5 + 0.0 + 2.0];
        assert_eq!(run(&op, &u), want);
    }

    #[test]
    fn inverse_of_hand_example() {
        // k = 1, one play r = 1 with w = 1: phi has slope 1 on [0,1], 2 beyond.
        let op = PrandtlIshlinskii::new(vec![1.0], vec![1.0], 1.0, 1.0, 0.0, 0.0).unwrap();
        let inv = op.inverse().unwrap();
        assert_eq!(inv.thresholds(), &[1.0]);
        assert_eq!(inv.weights(), &[-0.5]);
        assert_eq!(inv.k(), 1.0);
    }

    #[test]
    fn inverse_conditions() {
        let op =
            PrandtlIshlinskii::new(vec![1.0, 2.0], vec![-0.6, 0.1], 0.5, 1.0, 0.0, 0.0).unwrap();
        assert_eq!(op.inverse(), Err(Error::NoInverse("slopes")));
        let op = PrandtlIshlinskii::new(vec![1.0], vec![1.0], 0.0, 1.0, 0.0, 0.0).unwrap();
        assert_eq!(op.inverse(), Err(Error::NoInverse("slopes")));
        let op =
            PrandtlIshlinskii::with_initial(vec![1.0], vec![1.0], 1.0, 1.0, 0.0, 0.0, vec![0.5])
                .unwrap();
        assert_eq!(op.inverse(), Err(Error::NoInverse("initial")));
    }

    #[test]
    fn rejects_bad_parameters() {
        let e = |t: Vec<f64>, w: Vec<f64>| {
            PrandtlIshlinskii::new(t, w, 1.0, 1.0, 0.0, 0.0).unwrap_err()
        };
        assert_eq!(
            e(vec![1.0, 1.0], vec![1.0, 1.0]),
            Error::NotIncreasing("thresholds")
        );
        assert_eq!(e(vec![-1.0], vec![1.0]), Error::Negative("thresholds"));
        assert_eq!(
            e(vec![1.0], vec![1.0, 2.0]),
            Error::LengthMismatch("weights")
        );
        assert_eq!(e(vec![f64::NAN], vec![1.0]), Error::NonFinite("thresholds"));
        assert_eq!(
            PrandtlIshlinskii::new(vec![1.0], vec![1.0], 1.0, 0.0, 0.0, 0.0).unwrap_err(),
            Error::Zero("g0")
        );
        assert_eq!(
            exponential_density(8, 0.0, 1.0, 1.0).unwrap_err(),
            Error::NotPositive("rho")
        );
        assert_eq!(
            exponential_density(0, 0.1, 1.0, 1.0).unwrap_err(),
            Error::Empty("n")
        );
    }

    fn arb_op() -> impl Strategy<Value = PrandtlIshlinskii> {
        super::view_tests::arb_params().prop_map(|(thr, w, [k, g0, g1, off])| {
            PrandtlIshlinskii::new(thr, w, k, g0, g1, off).unwrap()
        })
    }

    proptest! {
        #[test]
        fn inverse_round_trip(op in arb_op(), u in prop::collection::vec(-3.0f64..3.0, 1..80)) {
            let inv = op.inverse().unwrap();
            let v = run(&op, &u);
            super::view_tests::check_round_trip(&u, &v, &run(&inv, &v), &run(&op, &run(&inv, &u)))?;
        }

        #[test]
        fn block_equals_steps(op in arb_op(), u in prop::collection::vec(-3.0f64..3.0, 1..50)) {
            let mut s = alloc::vec![0.0; op.state_len()];
            op.init_state(&mut s);
            let stepped: Vec<f64> = u.iter().map(|&x| op.step(&mut s, x)).collect();
            let block = run(&op, &u);
            for (a, b) in stepped.iter().zip(&block) {
                prop_assert!((a - b).abs() <= 1e-12 * (1.0 + a.abs()));
            }
        }

        #[test]
        fn rate_independent(op in arb_op(), u in prop::collection::vec(-3.0f64..3.0, 2..40), m in 1usize..5) {
            // Insert m extra samples on each segment between samples (monotone there).
            let mut dense = alloc::vec![u[0]];
            let mut idx = alloc::vec![0usize];
            for w in u.windows(2) {
                for i in 1..=m {
                    dense.push(w[0] + (w[1] - w[0]) * i as f64 / (m + 1) as f64);
                }
                dense.push(w[1]);
                idx.push(dense.len() - 1);
            }
            let a = run(&op, &u);
            let b = run(&op, &dense);
            for (i, &j) in idx.iter().enumerate() {
                prop_assert!((a[i] - b[j]).abs() <= 1e-12 * (1.0 + a[i].abs()));
            }
        }
    }
}
