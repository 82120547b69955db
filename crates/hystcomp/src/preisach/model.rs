//! The Preisach operator simulated by its memory curve (Leang & Devasia section III).
//!
//! # Memory curve
//! The state is the stack of dominant extrema `e_0, e_1, ..., e_{m-1}` of the
//! input history (alternating maxima and minima, each pair nested inside the
//! previous one) and the current input `u`. `e_0` is a sentinel: `u_min` for a
//! history that starts in negative saturation, `u_max` for positive saturation.
//! With `G(a, b)` the weight of the relays with `alpha` below `a` and `beta`
//! above `b` (see `grid.rs`), every monotone stretch from `x` to `y` switches
//! exactly the relays of one triangle, so
//!
//! ```text
//! v = B_{m-1} + 2 seg(e_{m-1}, u),   B_k = B_{k-1} + 2 seg(e_{k-1}, e_k),
//! B_0 = -W (negative saturation) or +W (positive),
//! seg(x, y) = +G(y, x) if y > x,  -G(x, y) if y < x,
//! ```
//!
//! (Leang & Devasia eq. (26)-(27)). The stack stores `(e_k, B_k)`; a sample that
//! continues the current stretch changes only `u`; a reversal pushes the old `u`;
//! an input that reaches the extremum before last wipes out the last two
//! (Leang & Devasia's wiping-out property). Each sample costs O(1) amortised: every
//! extremum is pushed once and popped at most once, and `G` is O(1).
//!
//! # Bounded memory
//! * `tolerance` (input units): a reversal of at most `tolerance` is ignored (the
//!   output is held at its value at the turning point until the input has come
//!   back by more than `tolerance`; if it turns again first, the wiggle is
//!   forgotten). The output error is at most the weight of a triangle of side
//!   `tolerance`, `mu_max tolerance^2 <= 2 w_max (tolerance / d)^2`, and it
//!   vanishes once the input leaves the band. Default: `d * 1e-6` for "cell"
//!   (error `<= 2e-12 w_max`, below `1e-12` of the output range), 0 for "relay".
//! * "relay" additionally merges two extrema of the same kind that lie between
//!   the same two relay thresholds (an exact operation: no relay can tell them
//!   apart), so its stack never holds more than `2 L + 3` entries.
//! * `capacity`: the stack never holds more than `capacity` entries. When a push
//!   would exceed it, the adjacent pair of extrema whose removal changes the
//!   output least is merged (removed); the change is the weight of one rectangle
//!   of the plane, `2 |integral of mu|` over it, at most
//!   `2 mu_max (2 (u_max - u_min) / (capacity - 1))^2` (the rectangles' sides are
//!   decrements between successive extrema of one kind, which add up to at most
//!   `2 (u_max - u_min)`); it persists until the input wipes the region out, and
//!   several merges can add up meanwhile. Default: `4 L + 40` ("cell"), `2 L + 4` ("relay",
//!   never reached). The state vector has `4 + 2 (capacity + 1)` values.
//!
//! # Saturation
//! Inputs are clamped to `[u_min, u_max]` (outside that range no relay changes,
//! so the clamped input gives the same output). `strict = true` makes
//! [`Preisach::run`] return an error for such inputs instead; `step` always
//! clamps. A NaN input leaves the state unchanged and returns NaN.
use alloc::sync::Arc;
use alloc::vec::Vec;

use super::grid::{f64_index, index_f64, Density, DensityG, Everett, Grid};
use crate::error::{check_finite, check_finite1, Error, Result};
use crate::math;
use crate::operator::Operator;

/// Header slots of the state vector.
const M: usize = 0;
const S: usize = 1;
const U: usize = 2;
const V: usize = 3;
/// Number of header values before the stack.
pub const HEADER: usize = 4;

/// Largest stack capacity accepted.
pub const MAX_CAPACITY: usize = 1 << 20;
/// Smallest stack capacity accepted.
pub const MIN_CAPACITY: usize = 4;

/// Number of cycles of the demagnetising sinusoid per grid level (at least
/// [`DEMAG_MIN_CYCLES`]): the amplitude falls by `d / 4` per half cycle.
pub const DEMAG_CYCLES_PER_LEVEL: usize = 1;
/// Fewest cycles of the demagnetising sinusoid.
pub const DEMAG_MIN_CYCLES: usize = 16;
/// Samples per cycle of the demagnetising sinusoid.
pub const DEMAG_SAMPLES_PER_CYCLE: usize = 16;

/// The state a model starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    /// All relays at -1 (the input came from below `u_min`).
    Negative,
    /// All relays at +1.
    Positive,
    /// The state a decaying sinusoid leaves (Leang & Devasia section VI): from
    /// positive saturation, `u(t) = c + a(t) cos(2 pi t)` for `t` in `[0, N]` with
    /// `c = (u_min + u_max) / 2`, `a(t) = (u_max - u_min) / 2 * (1 - t / N)`,
    /// `N = max(L, 16)` cycles of 16 samples each, ending at `u = c`.
    Demagnetized,
}

impl Initial {
    /// The names a model file and the bindings use.
    pub const NAMES: &'static str =
        "\"negative\", \"positive\", \"demagnetized\" or a recorded state";

    /// The initial state named `name`.
    pub fn from_name(name: &str) -> crate::error::Result<Initial> {
        match name {
            "negative" => Ok(Initial::Negative),
            "positive" => Ok(Initial::Positive),
            "demagnetized" => Ok(Initial::Demagnetized),
            _ => Err(crate::Error::NotOneOf("initial", Self::NAMES)),
        }
    }
}

/// Options of a Preisach model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreisachConfig {
    /// How each cell's weight is spread.
    pub density: Density,
    /// The initial state (a recorded state is set with [`Preisach::with_initial_state`]).
    pub initial: Initial,
    /// Stack capacity (`None`: the default for the density).
    pub capacity: Option<usize>,
    /// Reversal tolerance in input units (`None`: the default for the density).
    pub tolerance: Option<f64>,
    /// Make [`Preisach::run`] refuse inputs outside `[u_min, u_max]`.
    pub strict: bool,
}

impl Default for PreisachConfig {
    fn default() -> Self {
        PreisachConfig {
            density: Density::Cell,
            initial: Initial::Negative,
            capacity: None,
            tolerance: None,
            strict: false,
        }
    }
}

/// A Preisach model: validated weights, tables, options and initial state.
#[derive(Clone, PartialEq)]
pub struct Preisach {
    pub(crate) grid: Arc<Grid>,
    density: Density,
    capacity: usize,
    tolerance: f64,
    strict: bool,
    initial_kind: Option<Initial>,
    initial: Vec<f64>,
    mu: (f64, f64),
}

impl core::fmt::Debug for Preisach {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let mut d = f.debug_struct("Preisach");
        self.grid.debug_range(&mut d);
        d.field("density", &self.density)
            .field("capacity", &self.capacity)
            .field("tolerance", &self.tolerance)
            .field("strict", &self.strict)
            .field("initial", &self.initial_kind)
            .finish_non_exhaustive()
    }
}

/// The checks of a validated block run (`run` of the model and of its
/// inverse), in this order: a state of `state_len` values (`BadState`), an
/// output as long as the input (`LengthMismatch("output")`), a finite input
/// (`NonFinite` naming it).
pub(super) fn check_run(
    state: &[f64],
    state_len: usize,
    (name, input): (&'static str, &[f64]),
    output: &[f64],
) -> Result<()> {
    if state.len() != state_len {
        return Err(Error::BadState("state"));
    }
    if output.len() != input.len() {
        return Err(Error::LengthMismatch("output"));
    }
    check_finite(name, input)
}

/// Signed contribution of a monotone stretch from `x` to `y`.
#[inline(always)]
fn seg(grid: &Grid, density: Density, x: f64, y: f64) -> f64 {
    seg_with(&mut DensityG(grid, density), x, y)
}

/// [`seg`] with `G` given (evaluated at one place, so that it is inlined once).
#[inline(always)]
pub(super) fn seg_with(g: &mut impl Everett, x: f64, y: f64) -> f64 {
    let rising = y > x;
    let (a, b) = if rising { (y, x) } else { (x, y) };
    let r = g.g(a, b);
    if rising {
        r
    } else {
        -r
    }
}

impl Preisach {
    /// Build a model from an `L x L` row-major lower-triangular weight grid
    /// (`weights.len() == levels^2`), the input range and the options.
    pub fn new(
        weights: &[f64],
        levels: usize,
        u_min: f64,
        u_max: f64,
        config: PreisachConfig,
    ) -> Result<Self> {
        let grid = Arc::new(Grid::new(weights, levels, u_min, u_max)?);
        let capacity = match config.capacity {
            Some(c) => c,
            None => match config.density {
                Density::Cell => 4 * levels + 40,
                Density::Relay => 2 * levels + 4,
            },
        };
        if capacity < MIN_CAPACITY {
            return Err(Error::OutOfRange("capacity"));
        }
        if capacity > MAX_CAPACITY {
            return Err(Error::AtMost("capacity", MAX_CAPACITY, "extrema"));
        }
        let tolerance = match config.tolerance {
            Some(t) => t,
            None => match config.density {
                Density::Cell => grid.d * 1e-6,
                Density::Relay => 0.0,
            },
        };
        check_finite1("tolerance", tolerance)?;
        if tolerance < 0.0 {
            return Err(Error::Negative("tolerance"));
        }
        let mu = grid.mu_bounds();
        let mut p = Preisach {
            grid,
            density: config.density,
            capacity,
            tolerance,
            strict: config.strict,
            initial_kind: Some(config.initial),
            initial: Vec::new(),
            mu,
        };
        p.initial = p.make_initial(config.initial);
        Ok(p)
    }

    /// The same model started from a recorded state (checked with
    /// [`Operator::check_state`]).
    pub fn with_initial_state(mut self, state: &[f64]) -> Result<Self> {
        self.check_state(state)?;
        self.initial = state.to_vec();
        self.initial_kind = None;
        Ok(self)
    }

    fn saturated(&self, positive: bool) -> Vec<f64> {
        let mut s = alloc::vec![0.0; self.state_len()];
        let w = self.grid.total;
        let (e0, b0, dir) = if positive {
            (self.grid.u_max, w, -1.0)
        } else {
            (self.grid.u_min, -w, 1.0)
        };
        s[M] = 1.0;
        s[S] = dir;
        s[U] = e0;
        s[V] = b0;
        s[HEADER] = e0;
        s[HEADER + 1] = b0;
        s
    }

    fn make_initial(&self, kind: Initial) -> Vec<f64> {
        match kind {
            Initial::Negative => self.saturated(false),
            Initial::Positive => self.saturated(true),
            Initial::Demagnetized => {
                let mut s = self.saturated(true);
                let cycles = (DEMAG_CYCLES_PER_LEVEL * self.grid.levels).max(DEMAG_MIN_CYCLES);
                let n = DEMAG_SAMPLES_PER_CYCLE;
                let c = 0.5 * (self.grid.u_min + self.grid.u_max);
                let a0 = 0.5 * (self.grid.u_max - self.grid.u_min);
                let cosines: Vec<f64> = (0..n)
                    .map(|k| libm::cos(2.0 * core::f64::consts::PI * k as f64 / n as f64))
                    .collect();
                for cyc in 0..cycles {
                    for (k, &ck) in cosines.iter().enumerate() {
                        let t = cyc as f64 + k as f64 / n as f64;
                        let a = a0 * (1.0 - t / cycles as f64);
                        self.step(&mut s, c + a * ck);
                    }
                }
                self.step(&mut s, c);
                s
            }
        }
    }

    /// Number of grid levels `L`.
    pub fn levels(&self) -> usize {
        self.grid.levels
    }
    /// Lower end of the input range.
    pub fn u_min(&self) -> f64 {
        self.grid.u_min
    }
    /// Upper end of the input range.
    pub fn u_max(&self) -> f64 {
        self.grid.u_max
    }
    /// The cell side `d = (u_max - u_min) / L`.
    pub fn cell(&self) -> f64 {
        self.grid.d
    }
    /// The weights, `L x L` row-major (row = alpha index).
    pub fn weights(&self) -> &[f64] {
        &self.grid.weights
    }
    /// The density.
    pub fn density(&self) -> Density {
        self.density
    }
    /// The stack capacity.
    pub fn capacity(&self) -> usize {
        self.capacity
    }
    /// The reversal tolerance.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }
    /// Whether [`Preisach::run`] refuses inputs outside the range.
    pub fn strict(&self) -> bool {
        self.strict
    }
    /// The kind of initial state (`None` for a recorded state).
    pub fn initial_kind(&self) -> Option<Initial> {
        self.initial_kind
    }
    /// The initial state vector.
    pub fn initial_state(&self) -> &[f64] {
        &self.initial
    }
    /// Sum of the weights `W`: the output is `-W` in negative and `+W` in positive
    /// saturation.
    pub fn total_weight(&self) -> f64 {
        self.grid.total
    }
    /// The output swing between the saturations, `v(u_max) - v(u_min) = 2 W`.
    pub fn output_range(&self) -> f64 {
        2.0 * self.grid.total
    }
    /// Smallest value of the density `mu(alpha, beta)` over the Preisach plane
    /// (per unit area: `w / d^2` off the diagonal, `2 w / d^2` on it; for "relay"
    /// the density of the equivalent "cell" model). Leang & Devasia Assumption 2.
    pub fn mu_min(&self) -> f64 {
        self.mu.0
    }
    /// Largest value of the density (see [`Preisach::mu_min`]).
    pub fn mu_max(&self) -> f64 {
        self.mu.1
    }
    /// The Everett function `E(alpha, beta)`: the weight of the triangle
    /// `beta <= beta' <= alpha' <= alpha` (for "relay": of the relays with
    /// `alpha_i < alpha` and `beta_j > beta`); zero when `alpha <= beta`.
    /// Arguments are clamped to the input range. The output after rising from
    /// negative saturation to `u` is `-W + 2 E(u, u_min)`.
    pub fn everett(&self, alpha: f64, beta: f64) -> f64 {
        let c = |x: f64| x.max(self.grid.u_min).min(self.grid.u_max);
        if alpha.is_nan() || beta.is_nan() {
            return f64::NAN;
        }
        self.grid.g(self.density, c(alpha), c(beta))
    }
    /// Largest vertical width of the major loop (output units) and the input
    /// where it occurs.
    pub fn major_loop_width(&self) -> (f64, f64) {
        self.grid.major_loop_width(self.density)
    }

    /// Number of extrema on the stack of a state (sentinel included).
    pub fn stack_len(state: &[f64]) -> usize {
        state.get(M).map_or(0, |&m| m as usize)
    }

    /// The extrema on the stack of a state (sentinel first).
    pub fn extrema(state: &[f64]) -> impl Iterator<Item = f64> + '_ {
        let m = Self::stack_len(state);
        state
            .get(HEADER..)
            .unwrap_or(&[])
            .chunks_exact(2)
            .take(m)
            .map(|p| p[0])
    }

    /// The current (held) input of a state.
    pub fn state_input(state: &[f64]) -> f64 {
        state.get(U).copied().unwrap_or(f64::NAN)
    }

    /// The current output of a state.
    pub fn state_output(state: &[f64]) -> f64 {
        state.get(V).copied().unwrap_or(f64::NAN)
    }

    /// Simulate a block with validation: `output.len() == input.len()`, every
    /// input finite, and in strict mode inside `[u_min, u_max]`. On error the
    /// state is unchanged.
    pub fn run(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) -> Result<()> {
        check_run(state, self.state_len(), ("u", input), output)?;
        if self.strict
            && input
                .iter()
                .any(|&x| x < self.grid.u_min || x > self.grid.u_max)
        {
            return Err(Error::OutOfRange("u"));
        }
        self.step_block(state, input, output);
        Ok(())
    }

    /// Merge one pair of extrema when the stack is over capacity: the pair whose
    /// removal changes the output least. `m` is the stack length (capacity + 1),
    /// `x` the current input. O(capacity); only runs when the stack is full.
    fn merge_one(&self, st: &mut [f64], m: usize, x: f64) -> usize {
        let e = |st: &[f64], k: usize| st[HEADER + 2 * k];
        let b = |st: &[f64], k: usize| st[HEADER + 2 * k + 1];
        // output at the current input with the stack as it is
        let top = e(st, m - 1);
        let v_now = b(st, m - 1) + 2.0 * seg(&self.grid, self.density, top, x);
        let mut best_k = 1;
        let mut best_cost = f64::INFINITY;
        for k in 1..m - 1 {
            let (n, bn) = if k + 2 < m {
                (e(st, k + 2), b(st, k + 2))
            } else {
                (x, v_now)
            };
            let prev = e(st, k - 1);
            let after = b(st, k - 1) + 2.0 * seg(&self.grid, self.density, prev, n);
            let cost = math::abs(after - bn);
            if cost < best_cost {
                best_cost = cost;
                best_k = k;
            }
        }
        let k = best_k;
        // remove entries k and k+1
        let from = HEADER + 2 * (k + 2);
        let to = HEADER + 2 * k;
        let end = HEADER + 2 * m;
        st.copy_within(from..end, to);
        let m = m - 2;
        for j in k..m {
            let prev_e = e(st, j - 1);
            let cur_e = e(st, j);
            let val = b(st, j - 1) + 2.0 * seg(&self.grid, self.density, prev_e, cur_e);
            st[HEADER + 2 * j + 1] = val;
        }
        m
    }

    /// Relay class of an extremum: what the relays can see of it.
    #[inline(always)]
    fn relay_class(&self, x: f64, is_max: bool) -> usize {
        if is_max {
            self.grid.count_lt(x)
        } else {
            self.grid.count_le(x)
        }
    }
}

impl Operator for Preisach {
    fn state_len(&self) -> usize {
        HEADER + 2 * (self.capacity + 1)
    }

    fn input_range(&self) -> Option<(f64, f64)> {
        self.strict.then_some((self.grid.u_min, self.grid.u_max))
    }

    fn init_state(&self, state: &mut [f64]) {
        if state.len() == self.initial.len() {
            state.copy_from_slice(&self.initial);
        }
    }

    #[inline]
    fn step(&self, st: &mut [f64], x: f64) -> f64 {
        self.step_with(st, x, &mut DensityG(&self.grid, self.density))
    }

    /// The samples one after another (as [`Operator::step`], bit for bit),
    /// with the "cell" density's `G` memoised across samples
    /// ([`super::grid::CellMemo`]): along a stretch one end of `G` stays put
    /// and the other stays in one grid cell for many samples.
    fn step_block(&self, st: &mut [f64], input: &[f64], output: &mut [f64]) {
        match self.density {
            Density::Cell => {
                let mut memo = self.grid.cell_memo();
                for (y, &x) in output.iter_mut().zip(input) {
                    *y = self.step_with(st, x, &mut memo);
                }
            }
            Density::Relay => {
                for (y, &x) in output.iter_mut().zip(input) {
                    *y = self.step(st, x);
                }
            }
        }
    }

    fn check_state(&self, st: &[f64]) -> Result<()> {
        self.check_state_impl(st)
    }
}

impl Preisach {
    /// One sample of [`Operator::step`] with `G` evaluated by `g` (the
    /// density's `G`, possibly memoised).
    #[inline(always)]
    pub(super) fn step_with(&self, st: &mut [f64], x: f64, g: &mut impl Everett) -> f64 {
        if st.len() != HEADER + 2 * (self.capacity + 1) || x.is_nan() {
            return f64::NAN;
        }
        let (lo, hi) = (self.grid.u_min, self.grid.u_max);
        let x = if x < lo {
            lo
        } else if x > hi {
            hi
        } else {
            x
        };
        let mf = st[M];
        if !(mf >= 1.0 && mf <= index_f64(self.capacity)) {
            return f64::NAN;
        }
        let mut m = f64_index(mf);
        let mut s = st[S];
        let u = st[U];
        let dx = x - u;
        if dx == 0.0 {
            return st[V];
        }
        if dx * s < 0.0 {
            // a reversal
            if -dx * s <= self.tolerance {
                return st[V];
            }
            st[HEADER + 2 * m] = u;
            st[HEADER + 2 * m + 1] = st[V];
            m += 1;
            s = -s;
            if (x - st[HEADER + 2 * (m - 2)]) * s < 0.0 {
                // not wiped out at once
                if self.density == Density::Relay && m >= 3 {
                    let is_max = s < 0.0;
                    let c_new = self.relay_class(u, is_max);
                    let c_old = self.relay_class(st[HEADER + 2 * (m - 3)], is_max);
                    if c_new == c_old {
                        m -= 2;
                    }
                }
                if m > self.capacity {
                    m = self.merge_one(st, m, x);
                }
            }
        }
        // wiping out
        while m >= 2 && (x - st[HEADER + 2 * (m - 2)]) * s >= 0.0 {
            if m >= 3 {
                m -= 2;
            } else {
                m = 1;
                s = if st[HEADER] <= lo { 1.0 } else { -1.0 };
                break;
            }
        }
        let top = st[HEADER + 2 * (m - 1)];
        let base = st[HEADER + 2 * (m - 1) + 1];
        let v = base + 2.0 * seg_with(g, top, x);
        st[M] = index_f64(m);
        st[S] = s;
        st[U] = x;
        st[V] = v;
        v
    }

    fn check_state_impl(&self, st: &[f64]) -> Result<()> {
        let bad = Err(Error::BadState("state"));
        if st.len() != self.state_len() {
            return bad;
        }
        let m_f = st[M];
        if !m_f.is_finite() || math::fract(m_f) != 0.0 || m_f < 1.0 || m_f > self.capacity as f64 {
            return bad;
        }
        let m = m_f as usize;
        let used = &st[..HEADER + 2 * m];
        if used.iter().any(|x| !x.is_finite()) {
            return bad;
        }
        let (lo, hi) = (self.grid.u_min, self.grid.u_max);
        let w = self.grid.total;
        let tol = 1e-9 * (1.0 + w);
        let e = |k: usize| st[HEADER + 2 * k];
        let b = |k: usize| st[HEADER + 2 * k + 1];
        let s = st[S];
        if s != 1.0 && s != -1.0 {
            return bad;
        }
        // sentinel
        let first_dir = if e(0) == lo && math::abs(b(0) + w) <= tol {
            1.0
        } else if e(0) == hi && math::abs(b(0) - w) <= tol {
            -1.0
        } else {
            return bad;
        };
        // Dominant extrema alternate and shrink: each one lies strictly between
        // the two before it. Positions are compared, not amplitudes, so that a
        // state the stepper wrote is accepted whatever the rounding of `e_k -
        // e_{k-1}` (e.g. next to a subnormal u_min).
        let inside = |x: f64, k: usize, dir: f64| k < 2 || (x - e(k - 2)) * dir < 0.0;
        let mut dir = first_dir;
        for k in 1..m {
            let ek = e(k);
            if !(lo..=hi).contains(&ek) {
                return bad;
            }
            if (ek - e(k - 1)) * dir <= 0.0 || !inside(ek, k, dir) {
                return bad;
            }
            let want = b(k - 1) + 2.0 * seg(&self.grid, self.density, e(k - 1), ek);
            if math::abs(want - b(k)) > tol {
                return bad;
            }
            dir = -dir;
        }
        // the current stretch: from e_{m-1} in direction s, not past e_{m-2}
        if s != dir {
            return bad;
        }
        let u = st[U];
        if !(lo..=hi).contains(&u) {
            return bad;
        }
        if (u - e(m - 1)) * s < 0.0 || !inside(u, m, s) {
            return bad;
        }
        let want = b(m - 1) + 2.0 * seg(&self.grid, self.density, e(m - 1), u);
        if math::abs(want - st[V]) > tol {
            return bad;
        }
        Ok(())
    }
}

#[cfg(feature = "serde")]
pub use self::file::{PreisachInitial, PreisachParams};

impl crate::OperatorKind for Preisach {
    fn inverse_any(&self) -> Result<crate::AnyOperator> {
        Ok(crate::AnyOperator::PreisachInverse(self.inverse()))
    }
}

/// The Preisach model's model-file params.
#[cfg(feature = "serde")]
mod file {
    use super::{Initial, Preisach, PreisachConfig};
    use crate::model_file::kit::*;
    use crate::preisach::{Density, MAX_LEVELS};

    /// The initial state of a Preisach model: a name or a recorded state.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(untagged)]
    pub enum PreisachInitial {
        /// `"negative"`, `"positive"` or `"demagnetized"`.
        Named(String),
        /// A state vector recorded from a stepper of the same model.
        State(Vec<f64>),
    }

    /// `"Preisach"`: the weight grid, the input range and the options.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct PreisachParams {
        /// `L x L` lower-triangular weights, one row per alpha level.
        pub weights: Vec<Vec<f64>>,
        /// Lower end of the input range.
        pub u_min: f64,
        /// Upper end of the input range.
        pub u_max: f64,
        /// `"cell"` (default) or `"relay"`.
        #[serde(
            default,
            deserialize_with = "present",
            skip_serializing_if = "Option::is_none"
        )]
        pub density: Option<String>,
        /// The initial state (default `"negative"`).
        #[serde(
            default,
            deserialize_with = "present",
            skip_serializing_if = "Option::is_none"
        )]
        pub initial: Option<PreisachInitial>,
        /// Capacity of the stack of extrema (`null`: the density's default).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub capacity: Option<u64>,
        /// Reversal tolerance in input units (`null`: the density's default).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub tolerance: Option<f64>,
        /// Refuse inputs outside the range (default false).
        #[serde(
            default,
            deserialize_with = "present",
            skip_serializing_if = "Option::is_none"
        )]
        pub strict: Option<bool>,
    }

    impl KindParams for PreisachParams {
        /// Keys and types, and a square grid of at most [`MAX_LEVELS`] levels.
        fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
            let p: PreisachParams = typed(kind, raw)?;
            let levels = p.weights.len();
            if levels > MAX_LEVELS {
                return Err(FileError::new(
                    FileErrorCode::TooLarge,
                    "weights",
                    format!(
                        "{kind}: weights: expected at most {MAX_LEVELS} levels, got {levels} rows"
                    ),
                ));
            }
            if levels == 0 {
                return Err(FileError::from_core(kind, Error::Empty("weights")));
            }
            if let Some((i, row)) = p
                .weights
                .iter()
                .enumerate()
                .find(|(_, r)| r.len() != levels)
            {
                return Err(FileError::new(
                    FileErrorCode::Invalid,
                    "weights",
                    format!(
                        "{kind}: weights: expected a square L x L array, row {i} has {} values for {levels} rows",
                        row.len()
                    ),
                ));
            }
            Ok(p)
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            f("weights", Field::Grid(&self.weights));
            f("u_min", Field::Number(self.u_min));
            f("u_max", Field::Number(self.u_max));
            if let Some(d) = &self.density {
                f("density", Field::Str(d));
            }
            match &self.initial {
                Some(PreisachInitial::Named(n)) => f("initial", Field::Str(n)),
                Some(PreisachInitial::State(s)) => f("initial", Field::Array(s)),
                None => {}
            }
            if let Some(c) = self.capacity {
                f("capacity", Field::Count(c));
            }
            opt(f, "tolerance", self.tolerance);
            if let Some(s) = self.strict {
                f("strict", Field::Bool(s));
            }
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            Ok(Model::Preisach(self.model().map_err(core(kind))?))
        }
    }

    impl PreisachParams {
        /// The Preisach model of these (checked-square) params.
        pub(crate) fn model(&self) -> crate::error::Result<Preisach> {
            let levels = self.weights.len();
            let flat: Vec<f64> = self.weights.iter().flatten().copied().collect();
            let density = match self.density.as_deref() {
                None => Density::Cell,
                Some(name) => Density::from_name(name)?,
            };
            let (initial, state) = match &self.initial {
                None => (Initial::Negative, None),
                Some(PreisachInitial::Named(n)) => (Initial::from_name(n)?, None),
                Some(PreisachInitial::State(s)) => (Initial::Negative, Some(s)),
            };
            let capacity = match self.capacity {
                Some(c) => Some(usize::try_from(c).map_err(|_| Error::TooLarge("capacity"))?),
                None => None,
            };
            let config = PreisachConfig {
                density,
                initial,
                capacity,
                tolerance: self.tolerance,
                strict: self.strict.unwrap_or(false),
            };
            let model = Preisach::new(&flat, levels, self.u_min, self.u_max, config)?;
            match state {
                Some(s) => model.with_initial_state(s),
                None => Ok(model),
            }
        }
    }
}
