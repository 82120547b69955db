//! The numerical inverse of a Preisach model.
//!
//! Given a desired output `v` and the forward state, the input that produces
//! `v` from that state: the output is monotone along the branch from the current
//! state (Leang & Devasia Property 2), and that branch is known piecewise in closed
//! form: it passes the stored extrema at the stored outputs `B_k`, and between
//! two of them it is `B + 2 G(x, e)` (rising) or `B - 2 G(e, x)` (falling). So
//!
//! 1. the stretch that holds `v` is found by a search over the stack from the
//!    nearest stored extremum (galloping, then bisection),
//! 2. the grid cell that holds it by a search over the grid lines from the
//!    current input's cell (likewise),
//! 3. the input inside the cell from the quadratic the "cell" density gives
//!    there (closed form, a numerically stable root in the bracket).
//!
//! Cost per sample: `O(log capacity + log L)` at most plus one forward step;
//! no iteration limit is needed. The "cell" block run keeps what depends only
//! on the current stretch and the current input's cell between samples
//! ([`CellRun`]), so its common sample (the target moves on along the stretch
//! and the input stays in its cell) costs a few table reads and one square
//! root, bit for bit the general sample. The result is accurate to rounding (the round trip
//! `H[H^-1[v]] = v` holds to ~1e-15 of the range, tested to 1e-9) except inside
//! the forward model's reversal band (`tolerance`), where the forward model holds
//! its output, an error of at most `mu_max tolerance^2`.
//!
//! For "relay" the output takes finitely many values: the inverse returns the
//! grid line (or stored extremum) on the branch whose output is nearest `v`.
//!
//! Outputs outside the reachable set `[-W, W]` saturate at `u_min` / `u_max`
//! and the result says so ([`Saturation`]).
use super::grid::{f64_index, index_f64, CellEverett, CellMemo, Density, DensityG, Everett, Grid};
use super::model::{check_run, seg_with, Preisach, HEADER};
use crate::error::{Error, Result};
use crate::math;
use crate::operator::Operator;

/// Where an inverse step saturated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Saturation {
    /// The desired output was reachable.
    None,
    /// The desired output was below `-W`: the input is `u_min`.
    Lower,
    /// The desired output was above `+W`: the input is `u_max`.
    Upper,
}

impl Saturation {
    /// -1, 0, +1.
    pub fn code(self) -> f64 {
        match self {
            Saturation::None => 0.0,
            Saturation::Lower => -1.0,
            Saturation::Upper => 1.0,
        }
    }
}

/// One inverse sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseStep {
    /// The input the inverse chose (and fed to the forward state).
    pub input: f64,
    /// The forward output at that input.
    pub output: f64,
    /// Whether (and where) the desired output was out of reach.
    pub saturation: Saturation,
}

/// The numerical inverse operator of a [`Preisach`] model. Its state is the
/// forward state followed by one slot holding the last [`Saturation`] code.
#[derive(Debug, Clone, PartialEq)]
pub struct PreisachInverse {
    forward: Preisach,
}

impl Preisach {
    /// The numerical inverse (shares the tables).
    pub fn inverse(&self) -> PreisachInverse {
        PreisachInverse {
            forward: self.clone(),
        }
    }
}

#[inline(always)]
fn e(st: &[f64], k: usize) -> f64 {
    st[HEADER + 2 * k]
}
#[inline(always)]
fn b(st: &[f64], k: usize) -> f64 {
    st[HEADER + 2 * k + 1]
}

impl PreisachInverse {
    /// The forward model.
    pub fn forward(&self) -> &Preisach {
        &self.forward
    }

    /// The last saturation recorded in an inverse state.
    pub fn saturation(state: &[f64]) -> Saturation {
        match state.last() {
            Some(&c) if c > 0.5 => Saturation::Upper,
            Some(&c) if c < -0.5 => Saturation::Lower,
            _ => Saturation::None,
        }
    }

    /// The input that takes the forward state `fwd` (forward layout) to output
    /// `v`, without changing it.
    pub fn solve(&self, fwd: &[f64], v: f64) -> (f64, Saturation) {
        self.solve_with(fwd, v, &mut &*self.forward.grid)
    }

    /// [`PreisachInverse::solve`] with the "cell" density's `G` evaluated by
    /// `g_cell` (possibly memoised).
    #[inline(always)]
    fn solve_with(&self, fwd: &[f64], v: f64, g_cell: &mut impl CellEverett) -> (f64, Saturation) {
        let p = &self.forward;
        if fwd.len() != p.state_len() || v.is_nan() {
            return (f64::NAN, Saturation::None);
        }
        let mf = fwd[0];
        if !(mf >= 1.0 && mf <= index_f64(p.capacity())) {
            return (f64::NAN, Saturation::None);
        }
        let m = f64_index(mf);
        let w = p.total_weight();
        let (lo, hi) = (p.u_min(), p.u_max());
        if v > w {
            return (hi, Saturation::Upper);
        }
        if v < -w {
            return (lo, Saturation::Lower);
        }
        let s = fwd[1];
        let u = fwd[2];
        let vn = fwd[3];
        if v == vn {
            return (u, Saturation::None);
        }
        let up = v > vn;
        // Chain of the stored extrema the branch passes, nearest first: indices
        // k0, k0 - 2, ... (maxima when rising, minima when falling). The stretch
        // below chain element j starts at stack index k0 - 2j + 1 (or at the
        // current point, "virtual" index m, when the move reverses).
        let dir = if up { 1.0 } else { -1.0 };
        let k0: isize = if s == dir {
            m as isize - 2
        } else {
            m as isize - 1
        };
        let count = if k0 >= 0 { (k0 / 2 + 1) as usize } else { 0 };
        let reached = |j: usize| {
            let k = (k0 - 2 * j as isize) as usize;
            if up {
                b(fwd, k) >= v
            } else {
                b(fwd, k) <= v
            }
        };
        let j = first_reached(0, count, reached);
        let start_idx = k0 - 2 * j as isize + 1; // stack index of the stretch's start
        let (from, base) = if start_idx as usize >= m {
            (u, vn)
        } else {
            let k = start_idx as usize;
            (e(fwd, k), b(fwd, k))
        };
        let end = if j < count {
            e(fwd, (k0 - 2 * j as isize) as usize)
        } else if up {
            hi
        } else {
            lo
        };
        let begin = if j == 0 {
            u
        } else {
            e(fwd, (k0 - 2 * (j as isize - 1)) as usize)
        };
        let x = match (p.density(), up) {
            (Density::Cell, true) => self.solve_cell_up(from, base, v, begin, end, g_cell),
            (Density::Cell, false) => self.solve_cell_down(from, base, v, end, begin, g_cell),
            (Density::Relay, true) => self.solve_relay(from, base, v, begin, end, true),
            (Density::Relay, false) => self.solve_relay(from, base, v, begin, end, false),
        };
        (x, Saturation::None)
    }

    /// Rising stretch from minimum `from` with output `base + 2 G(x, from)`;
    /// root in `[xa, xb]`.
    fn solve_cell_up(
        &self,
        from: f64,
        base: f64,
        v: f64,
        xa: f64,
        xb: f64,
        g_cell: &mut impl CellEverett,
    ) -> f64 {
        let g = &self.forward.grid;
        if !(xb > xa) {
            return xb;
        }
        let need = 0.5 * (v - base);
        // the stretch starts at xa: search up from its cell
        let ic = last_cell(g, xa, xb, false, |line| g_cell.g_cell(line, from) <= need);
        let q = g_cell.quad(true, ic, from);
        let t = (cell_pos(g, ic, xa), cell_pos(g, ic, xb));
        root_up(g, ic, q, g.coord(from), t, need, (xa, xb))
    }

    /// Falling stretch from maximum `from` with output `base - 2 G(from, x)`;
    /// root in `[xa, xb]`.
    fn solve_cell_down(
        &self,
        from: f64,
        base: f64,
        v: f64,
        xa: f64,
        xb: f64,
        g_cell: &mut impl CellEverett,
    ) -> f64 {
        let g = &self.forward.grid;
        if !(xb > xa) {
            return xa;
        }
        let need = 0.5 * (base - v);
        // the stretch starts at xb: search down from its cell
        let ic = last_cell(g, xa, xb, true, |line| g_cell.g_cell(from, line) >= need);
        let q = g_cell.quad(false, ic, from);
        let t = (cell_pos(g, ic, xa), cell_pos(g, ic, xb));
        root_down(g, ic, q, g.coord(from), t, need, (xa, xb))
    }

    /// Relay density: among the grid lines strictly inside the bracket and its
    /// ends, the point whose output is nearest `v`.
    fn solve_relay(&self, from: f64, base: f64, v: f64, begin: f64, end: f64, up: bool) -> f64 {
        let p = &self.forward;
        let g = &p.grid;
        let f = |x: f64| {
            if up {
                base + 2.0 * g.g_relay(x, from)
            } else {
                base - 2.0 * g.g_relay(from, x)
            }
        };
        // candidates in order of travel: begin, grid lines between, end
        let (lo, hi) = if up { (begin, end) } else { (end, begin) };
        let first = {
            let (k, t) = g.coord(lo);
            if t > 0.0 || g.line(k) <= lo {
                k + 1
            } else {
                k
            }
        };
        let last = {
            let (k, t) = g.coord(hi);
            let k = if t >= 1.0 { k + 1 } else { k };
            if g.line(k) >= hi {
                k.saturating_sub(1)
            } else {
                k
            }
        };
        let n_lines = if last >= first && first <= g.levels {
            last - first + 1
        } else {
            0
        };
        // candidate i: 0 = begin, 1..=n_lines grid lines in travel order, n+1 = end
        let cand = |i: usize| -> f64 {
            if i == 0 {
                begin
            } else if i > n_lines {
                end
            } else if up {
                g.line(first + i - 1)
            } else {
                g.line(last + 1 - i)
            }
        };
        let past = |i: usize| {
            let y = f(cand(i));
            if up {
                y >= v
            } else {
                y <= v
            }
        };
        let a = first_reached(1, n_lines + 1, past);
        let x1 = cand(a);
        let x0 = cand(a - 1);
        let (y0, y1) = (f(x0), f(x1));
        if math::abs(y1 - v) < math::abs(y0 - v) {
            x1
        } else {
            x0
        }
    }

    /// One inverse sample with its details; advances the forward state.
    pub fn step_full(&self, state: &mut [f64], v: f64) -> InverseStep {
        let g = &self.forward.grid;
        let d = self.forward.density();
        self.step_full_with(state, v, &mut &**g, &mut DensityG(g, d))
    }

    /// [`PreisachInverse::step_full`] with the density's `G` evaluated by
    /// `search` in the inverse's own search ("cell" only) and by `step` in the
    /// forward step (each possibly memoised: the two look at different cells).
    #[inline(always)]
    fn step_full_with(
        &self,
        state: &mut [f64],
        v: f64,
        search: &mut impl CellEverett,
        step: &mut impl Everett,
    ) -> InverseStep {
        let n = self.forward.state_len();
        if state.len() != n + 1 {
            return InverseStep {
                input: f64::NAN,
                output: f64::NAN,
                saturation: Saturation::None,
            };
        }
        let (x, sat) = self.solve_with(&state[..n], v, search);
        if x.is_nan() {
            return InverseStep {
                input: f64::NAN,
                output: f64::NAN,
                saturation: Saturation::None,
            };
        }
        let y = self.forward.step_with(&mut state[..n], x, step);
        state[n] = sat.code();
        InverseStep {
            input: x,
            output: y,
            saturation: sat,
        }
    }

    /// Invert a block with validation (finite targets, matching lengths).
    pub fn run(&self, state: &mut [f64], targets: &[f64], inputs: &mut [f64]) -> Result<()> {
        check_run(state, self.state_len(), ("v", targets), inputs)?;
        self.step_block(state, targets, inputs);
        Ok(())
    }
}

/// What the "cell" inverse's block run keeps between samples for its common
/// sample, [`PreisachInverse::step_along`]: values that depend only on the
/// current stretch (its start, its end, its direction) and on the cell of the
/// current input, computed as the general sample computes them.
struct CellRun {
    /// The stretch they are for: `from`, `end` (bits) and the direction.
    key: Option<(u64, u64, bool)>,
    /// `coord(from)` and the cell of `end`.
    from_coord: (usize, f64),
    end_cell: usize,
    /// The cell of the current input they are for (`usize::MAX`: none).
    cell: usize,
    /// The value of `G` that the general search compares `need` with first
    /// (rising: at the cell's upper line; falling: at its lower line), or
    /// infinity when the stretch ends in the cell (no comparison).
    probe: f64,
    /// `G` in the cell as a quadratic in the position (`quad_in_alpha` rising,
    /// `quad_in_beta` falling).
    quad: (f64, f64, f64),
    /// The position of `end` in the cell.
    t_end: f64,
}

impl CellRun {
    fn new() -> Self {
        CellRun {
            key: None,
            from_coord: (0, 0.0),
            end_cell: 0,
            cell: usize::MAX,
            probe: f64::INFINITY,
            quad: (0.0, 0.0, 0.0),
            t_end: 0.0,
        }
    }
}

impl PreisachInverse {
    /// The common sample of the "cell" block run: the target moves on along
    /// the current stretch and the input that reaches it lies in the cell of
    /// the current input. Then the general sample
    /// ([`PreisachInverse::step_full_with`]) takes the stretch of the top of
    /// the stack, searches no further than that cell and solves its
    /// quadratic; this does the same arithmetic on the values `run` keeps, so
    /// the result and the state are the same bit for bit. `None` (state
    /// untouched) for any other sample.
    #[inline(always)]
    fn step_along(
        &self,
        run: &mut CellRun,
        state: &mut [f64],
        v: f64,
        step: &mut CellMemo<'_>,
    ) -> Option<f64> {
        let p = &self.forward;
        let g = &*p.grid;
        let n = p.state_len();
        if state.len() != n + 1 {
            return None;
        }
        let fwd = &state[..n];
        let mf = fwd[0];
        // at least two extrema (the stretch ends at a stored one); v reachable
        if !(mf >= 2.0 && mf <= index_f64(p.capacity()) && math::abs(v) <= p.total_weight()) {
            return None;
        }
        let m = f64_index(mf);
        let (s, u, vn) = (fwd[1], fwd[2], fwd[3]);
        let up = v > vn;
        if v == vn || s != if up { 1.0 } else { -1.0 } {
            return None;
        }
        let (from, base, end) = (e(fwd, m - 1), b(fwd, m - 1), e(fwd, m - 2));
        // the target is on this stretch, which has room
        let inside = if up {
            b(fwd, m - 2) >= v && end > u
        } else {
            b(fwd, m - 2) <= v && u > end
        };
        if !inside {
            return None;
        }
        let key = Some((from.to_bits(), end.to_bits(), up));
        if run.key != key {
            run.key = key;
            run.from_coord = g.coord(from);
            run.end_cell = g.coord(end).0;
            run.cell = usize::MAX;
        }
        let ic = g.coord(u).0;
        if run.cell != ic {
            run.cell = ic;
            // the general search's first comparison (none when the cells
            // of the stretch's ends are the same)
            run.probe = if up && run.end_cell > ic {
                g.g_cell(g.line(ic + 1), from)
            } else if !up && run.end_cell < ic {
                g.g_cell(from, g.line(ic))
            } else {
                f64::INFINITY
            };
            run.quad = if up {
                g.quad_in_alpha(ic, from)
            } else {
                g.quad_in_beta(ic, from)
            };
            run.t_end = cell_pos(g, ic, end);
        }
        let x = if up {
            let need = 0.5 * (v - base);
            if run.probe <= need {
                return None;
            }
            let t = (cell_pos(g, ic, u), run.t_end);
            root_up(g, ic, run.quad, run.from_coord, t, need, (u, end))
        } else {
            let need = 0.5 * (base - v);
            if !(run.probe >= need) {
                return None;
            }
            let t = (run.t_end, cell_pos(g, ic, u));
            root_down(g, ic, run.quad, run.from_coord, t, need, (end, u))
        };
        if x.is_nan() {
            return None;
        }
        // The forward step (as `Preisach::step_with`): an input that moves on
        // along the stretch short of its end pushes and wipes out nothing.
        let (lo, hi) = (g.u_min, g.u_max);
        let xc = if x < lo {
            lo
        } else if x > hi {
            hi
        } else {
            x
        };
        if (xc - u) * s > 0.0 && (xc - end) * s < 0.0 {
            let y = base + 2.0 * seg_with(step, from, xc);
            state[0] = index_f64(m);
            state[2] = xc;
            state[3] = y;
        } else {
            p.step_with(&mut state[..n], x, step);
        }
        state[n] = Saturation::None.code();
        Some(x)
    }
}

/// The last cell `k` from the cell of `xa` to the cell of `xb` whose lower
/// grid line satisfies `ok` (`ok` holds up to some cell and not after it; the
/// first cell when it holds nowhere). The answer is usually next to the
/// current input, so the search gallops from one end (the top when
/// `from_top`, else the bottom) and bisects the bracket it finds: the same
/// cell as a bisection of the whole range, in fewer evaluations.
fn last_cell(g: &Grid, xa: f64, xb: f64, from_top: bool, mut ok: impl FnMut(f64) -> bool) -> usize {
    let (ka, _) = g.coord(xa);
    let (kb, _) = g.coord(xb);
    if ka >= kb {
        return ka;
    }
    // a bracket (a, z): the answer is in a..=z, `a` satisfies `ok` (or is ka)
    let (mut a, mut z) = if from_top {
        let mut bad = kb + 1; // the lowest cell known not to satisfy `ok`
        let mut step = 1;
        loop {
            let p = bad.saturating_sub(step).max(ka);
            if p == ka {
                break (ka, bad - 1);
            }
            if ok(g.line(p)) {
                break (p, bad - 1);
            }
            bad = p;
            step *= 2;
        }
    } else {
        let mut good = ka;
        let mut step = 1;
        loop {
            let p = good + step;
            if p > kb {
                break (good, kb);
            }
            if !ok(g.line(p)) {
                break (good, p - 1);
            }
            good = p;
            step *= 2;
        }
    };
    while a < z {
        let mid = (a + z).div_ceil(2);
        if ok(g.line(mid)) {
            a = mid;
        } else {
            z = mid - 1;
        }
    }
    a
}

/// The first `k` in `lo..hi` for which `reached` holds (it holds from some
/// `k` on), or `hi`. The answer is usually `lo` or next to it, so the search
/// gallops up from `lo` and bisects the bracket it finds: the answer of a
/// bisection of the whole range, in fewer evaluations.
fn first_reached(mut lo: usize, mut hi: usize, reached: impl Fn(usize) -> bool) -> usize {
    // every k < lo is not reached; hi is reached (or the end)
    let mut step = 1;
    while lo < hi {
        let p = (lo + step - 1).min(hi - 1);
        if reached(p) {
            hi = p;
            break;
        }
        lo = p + 1;
        step *= 2;
    }
    while lo < hi {
        let mid = (lo + hi) / 2;
        if reached(mid) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    lo
}

/// The root in cell `ic` of a rising stretch from `from` (grid coordinate
/// `(jq, fq)`): the smallest `x` in the bracket `[xa, xb]` (positions `t0`,
/// `t1` in the cell) with `G(x, from) = need`, `G` the cell's quadratic
/// `(qa, qb, qc)` in the position.
#[inline(always)]
fn root_up(
    g: &Grid,
    ic: usize,
    (qa, qb, qc): (f64, f64, f64),
    (jq, fq): (usize, f64),
    (mut t0, t1): (f64, f64),
    need: f64,
    (xa, xb): (f64, f64),
) -> f64 {
    if jq == ic && t0 < fq {
        t0 = fq;
    }
    let t = t0 + rise(qa, qb, qc, t0, t1, need);
    let x = g.u_min + (index_f64(ic) + t) * g.d;
    x.clamp(xa, xb)
}

/// The root in cell `ic` of a falling stretch from `from` (grid coordinate
/// `(ip, fp)`): the largest `x` in `[xa, xb]` with `G(from, x) = need`, as
/// [`root_up`].
#[inline(always)]
fn root_down(
    g: &Grid,
    ic: usize,
    (qa, qb, qc): (f64, f64, f64),
    (ip, fp): (usize, f64),
    (t0, mut t1): (f64, f64),
    need: f64,
    (xa, xb): (f64, f64),
) -> f64 {
    if ip == ic && t1 > fp {
        t1 = fp;
    }
    // G(t) decreasing in t: substitute tau = t1 - t
    let a2 = qa + qb * t1 + qc * t1 * t1;
    let b2 = -(qb + 2.0 * qc * t1);
    let tau = rise(a2, b2, qc, 0.0, t1 - t0, need);
    let x = g.u_min + (index_f64(ic) + t1 - tau) * g.d;
    x.clamp(xa, xb)
}

/// The position of `x` in cell `ic`, clamped to `[0, 1]`.
#[inline]
fn cell_pos(g: &Grid, ic: usize, x: f64) -> f64 {
    ((x - g.u_min) * g.inv_d - index_f64(ic)).clamp(0.0, 1.0)
}

/// Smallest `tau` in `[0, t1 - t0]` with `a + b tau + c tau^2 = need` for the
/// quadratic re-expanded at `t0` (`a`, `b`, `c` given at `t = 0`), clamped.
/// With `t0 = 0` the arguments are the re-expanded coefficients themselves.
#[inline]
fn rise(a: f64, b: f64, c: f64, t0: f64, t1: f64, need: f64) -> f64 {
    let a0 = a + b * t0 + c * t0 * t0;
    let b0 = (b + 2.0 * c * t0).max(0.0);
    let span = (t1 - t0).max(0.0);
    let r = need - a0;
    if !(r > 0.0) {
        return 0.0;
    }
    let disc = b0 * b0 + 4.0 * c * r;
    let den = b0 + if disc > 0.0 { libm::sqrt(disc) } else { 0.0 };
    if !(den > 0.0) {
        return span;
    }
    let tau = 2.0 * r / den;
    if tau < span {
        tau
    } else {
        span
    }
}

impl Operator for PreisachInverse {
    fn state_len(&self) -> usize {
        self.forward.state_len() + 1
    }

    fn init_state(&self, state: &mut [f64]) {
        let n = self.forward.state_len();
        if state.len() == n + 1 {
            self.forward.init_state(&mut state[..n]);
            state[n] = 0.0;
        }
    }

    #[inline]
    fn step(&self, state: &mut [f64], v: f64) -> f64 {
        self.step_full(state, v).input
    }

    /// The samples one after another (as [`Operator::step`], bit for bit),
    /// with the "cell" density's `G` memoised across samples (see
    /// [`Preisach`]'s block run).
    fn step_block(&self, state: &mut [f64], targets: &[f64], inputs: &mut [f64]) {
        match self.forward.density() {
            Density::Cell => {
                let (mut search, mut step) =
                    (self.forward.grid.cell_memo(), self.forward.grid.cell_memo());
                let mut run = CellRun::new();
                for (x, &v) in inputs.iter_mut().zip(targets) {
                    *x = match self.step_along(&mut run, state, v, &mut step) {
                        Some(x) => x,
                        None => self.step_full_with(state, v, &mut search, &mut step).input,
                    };
                }
            }
            Density::Relay => {
                for (x, &v) in inputs.iter_mut().zip(targets) {
                    *x = self.step(state, v);
                }
            }
        }
    }

    fn check_state(&self, state: &[f64]) -> Result<()> {
        let n = self.forward.state_len();
        if state.len() != n + 1 {
            return Err(Error::BadState("state"));
        }
        let c = state[n];
        if c != 0.0 && c != 1.0 && c != -1.0 {
            return Err(Error::BadState("state"));
        }
        self.forward.check_state(&state[..n])
    }
}

impl From<Preisach> for PreisachInverse {
    /// The numerical inverse of a forward model ([`Preisach::inverse`]).
    fn from(forward: Preisach) -> Self {
        forward.inverse()
    }
}

impl crate::OperatorKind for PreisachInverse {
    fn inverse_any(&self) -> Result<crate::AnyOperator> {
        Ok(crate::AnyOperator::Preisach(self.forward().clone()))
    }
}

#[cfg(feature = "serde")]
pub use self::file::PreisachInverseParams;

/// The numerical inverse's model-file params: the forward model, nested.
#[cfg(feature = "serde")]
mod file {
    use crate::model_file::kit::*;

    /// `"PreisachInverse"`: the forward model, nested as a whole model.
    #[derive(Debug, Clone, PartialEq)]
    pub struct PreisachInverseParams {
        /// The forward model's params (always [`Params::Preisach`]; its envelope
        /// in the file is `"Preisach"`, schema 1).
        pub forward: Box<Params>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct PreisachInverseRaw<'a> {
        #[serde(borrow)]
        forward: &'a RawValue,
    }

    impl KindParams for PreisachInverseParams {
        fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
            let r: PreisachInverseRaw<'_> = typed(kind, raw)?;
            let inner =
                envelope(r.forward.get(), "forward").map_err(|e| e.context("PreisachInverse"))?;
            if Kind::from_name(&inner.kind) != Kind::Preisach {
                return Err(FileError::parse(
                    "forward",
                    format!(
                        "forward: expected a Preisach model, got kind {:?}",
                        inner.kind
                    ),
                ));
            }
            let forward = KindParams::decode("Preisach", inner.params)?;
            Ok(PreisachInverseParams {
                forward: Box::new(Params::Preisach(forward)),
            })
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            f("forward", Field::Model(Kind::Preisach, &self.forward));
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            match self.forward.build()? {
                Model::Preisach(forward) => Ok(Model::PreisachInverse(forward)),
                _ => Err(core(kind)(Error::Invalid("forward"))),
            }
        }
    }
}
