//! The per-group kernels: `L` consecutive blocks of `b` samples run in
//! lock-step, one block per lane of a [`Simd`] vector, so that every operation
//! is a vertical (lane-wise) one. Each lane performs exactly the scalar
//! operations of the serial recurrence, in the same order, so lane results are
//! the serial results bit for bit.
//!
//! The input is read, and the output written, through small transposed tiles
//! of `TILE` samples per lane (`tile[t]` holds sample `t` of every lane's block).
use super::Recurrence;

/// A vector of `L` doubles and the operations the kernels use; each lane
/// computes what the scalar operation of the same name computes.
pub(crate) trait Simd: Copy {
    /// Lanes.
    const L: usize;
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// Lanes from the first `L` values of `s`.
    fn load(s: &[f64]) -> Self;
    /// Lanes into the first `L` values of `s`.
    fn store(self, s: &mut [f64]);
    /// `a + b`.
    fn add(self, b: Self) -> Self;
    /// `a - b`.
    fn sub(self, b: Self) -> Self;
    /// `a * b`.
    fn mul(self, b: Self) -> Self;
    /// `if a < b { a } else { b }` (x86 `minpd`).
    fn lt_pick(self, b: Self) -> Self;
    /// `if a > b { a } else { b }` (x86 `maxpd`).
    fn gt_pick(self, b: Self) -> Self;
    /// `if c.is_nan() { a } else { b }` per lane, with `c` = `self`.
    fn nan_pick(self, a: Self, b: Self) -> Self;
    /// Every lane of `self` and `b` equal bit for bit.
    fn same_bits(self, b: Self) -> bool;
    /// The library play [`crate::play::play`] per lane, `r`, `f` and `y`
    /// being `self`, `f` and `y`: its selections as x86 compiles them (the
    /// edge on ties; a NaN `f` leaves `y`), which the portable vector replaces
    /// by the function itself.
    fn library_play(self, f: Self, y: Self) -> Self {
        f.nan_pick(y, super::play_select(self, f, y))
    }
    /// Read `TILE` samples from time `t0` of each lane's block (`b` apart).
    fn load_tile(x: &[f64], b: usize, t0: usize, tile: &mut [Self; TILE]) {
        load_part(x, b, t0, TILE, tile)
    }
    /// Write `TILE` samples from time `t0` of each lane's block.
    fn store_tile(y: &mut [f64], b: usize, t0: usize, tile: &[Self; TILE]) {
        store_part(y, b, t0, TILE, tile)
    }
}

/// The most lanes of any [`Simd`].
const MAX_LANES: usize = 8;

/// Samples per lane in a tile (also how often the speculative pass checks
/// whether its two trajectories have met).
pub(super) const TILE: usize = 16;

/// Length of one group's record in the scratch, for `n` plays and `L` lanes:
/// the two trajectory ends, the state at the meeting point, the blocks'
/// initial states (each `n L`), the least and largest `f` of each block
/// (`L` each), the meeting time and whether every `f` of the group is finite.
pub(super) const fn record_len(n: usize, lanes: usize) -> usize {
    4 * n * lanes + 2 * lanes + 2
}

/// Offsets of the parts of a record.
#[derive(Clone, Copy)]
struct Layout {
    n: usize,
    lanes: usize,
}

impl Layout {
    fn end_lo(&self) -> usize {
        0
    }
    fn end_hi(&self) -> usize {
        self.n * self.lanes
    }
    fn meet(&self) -> usize {
        2 * self.n * self.lanes
    }
    fn init(&self) -> usize {
        3 * self.n * self.lanes
    }
    fn f_min(&self) -> usize {
        4 * self.n * self.lanes
    }
    fn f_max(&self) -> usize {
        self.f_min() + self.lanes
    }
    fn time(&self) -> usize {
        self.f_max() + self.lanes
    }
    fn finite(&self) -> usize {
        self.time() + 1
    }
}

/// A group's record, read and written by the passes.
pub(super) struct Record<'a> {
    data: &'a mut [f64],
    at: Layout,
}

impl<'a> Record<'a> {
    pub(super) fn new(data: &'a mut [f64], n: usize, lanes: usize) -> Self {
        Record {
            data,
            at: Layout { n, lanes },
        }
    }

    #[inline(always)]
    fn store<S: Simd>(&mut self, off: usize, p: &[S]) {
        for (j, v) in p.iter().take(self.at.n).enumerate() {
            v.store(&mut self.data[off + j * S::L..off + (j + 1) * S::L]);
        }
    }

    #[inline(always)]
    fn load<S: Simd>(&self, off: usize, p: &mut [S]) {
        for (j, v) in p.iter_mut().take(self.at.n).enumerate() {
            *v = S::load(&self.data[off + j * S::L..off + (j + 1) * S::L]);
        }
    }

    #[inline(always)]
    fn equals<S: Simd>(&self, off: usize, p: &[S]) -> bool {
        p.iter()
            .take(self.at.n)
            .enumerate()
            .all(|(j, v)| v.same_bits(S::load(&self.data[off + j * S::L..off + (j + 1) * S::L])))
    }

    /// The meeting time: the first sample from which the pass-1 output is the
    /// true output (`b` when the trajectories never met).
    pub(super) fn time(&self) -> usize {
        self.data[self.at.time()] as usize
    }

    /// What pass 1's scan saw of the play inputs `f` of the group whose
    /// record is `data`.
    pub(super) fn seen_in(data: &[f64], n: usize, lanes: usize) -> super::Seen {
        let at = Layout { n, lanes };
        let f = &data[at.f_min()..at.f_max() + lanes];
        super::Seen {
            finite: data[at.finite()] != 0.0,
            f_abs: f.iter().fold(0.0, |m: f64, v| m.max(v.abs())),
        }
    }

    /// The serial pass over a group's blocks: record each block's initial
    /// state from `s`, and advance `s` over the block with its composed clamp.
    /// `r(j)` is play `j`'s threshold.
    pub(super) fn chain(&mut self, s: &mut [f64], r: impl Fn(usize) -> f64, b: usize) {
        let (n, lanes) = (self.at.n, self.at.lanes);
        let met = self.time() < b;
        for l in 0..lanes {
            let f_min = self.data[self.at.f_min() + l];
            let f_max = self.data[self.at.f_max() + l];
            for (j, y) in s.iter_mut().enumerate().take(n) {
                let i = j * lanes + l;
                self.data[self.at.init() + i] = *y;
                let lo = self.data[self.at.end_lo() + i];
                let hi = self.data[self.at.end_hi() + i];
                *y = compose(*y, lo, hi, f_max - r(j), f_min + r(j));
                if !met {
                    // What pass 3 must arrive at by the end of the block.
                    self.data[self.at.meet() + i] = *y;
                }
            }
        }
    }
}

/// The state after a block, from the state `y` before it, where `lo` and `hi`
/// are the block's end states from minus and plus infinity, and a state stays
/// untouched exactly when `below < y < above` (`below` is the largest lower
/// edge `f - r` of the block, `above` the least upper edge `f + r`). The play
/// only selects among its operands and sends ties to the edge, so a state that
/// first leaves through the lower edge ends where minus infinity ends, one that
/// leaves through the upper edge (or NaN, which the step treats as above)
/// where plus infinity ends; a state that leaves through both edges only does
/// so after the two trajectories have met.
#[inline]
pub(super) fn compose(y: f64, lo: f64, hi: f64, below: f64, above: f64) -> f64 {
    if lo.to_bits() == hi.to_bits() || y <= below {
        lo
    } else if y < above {
        y
    } else {
        hi
    }
}

/// Read `m` samples from time `t0` of each lane's block (`b` samples apart).
#[inline(always)]
fn load_part<S: Simd>(x: &[f64], b: usize, t0: usize, m: usize, tile: &mut [S; TILE]) {
    let mut rows = [[0.0; MAX_LANES]; TILE];
    for l in 0..S::L {
        for (row, &v) in rows.iter_mut().zip(&x[l * b + t0..l * b + t0 + m]) {
            row[l] = v;
        }
    }
    for (v, row) in tile.iter_mut().zip(&rows) {
        *v = S::load(row);
    }
}

/// Write `m` samples from time `t0` of each lane's block.
#[inline(always)]
fn store_part<S: Simd>(y: &mut [f64], b: usize, t0: usize, m: usize, tile: &[S; TILE]) {
    let mut rows = [[0.0; MAX_LANES]; TILE];
    for (v, row) in tile.iter().zip(rows.iter_mut()) {
        v.store(row);
    }
    for l in 0..S::L {
        for (d, row) in y[l * b + t0..l * b + t0 + m].iter_mut().zip(&rows) {
            *d = row[l];
        }
    }
}

/// The input tile at `t0` (`m` samples), in full-tile form when it is one.
#[inline(always)]
fn read<S: Simd>(x: &[f64], b: usize, t0: usize, m: usize, tile: &mut [S; TILE]) {
    if m == TILE {
        S::load_tile(x, b, t0, tile)
    } else {
        load_part(x, b, t0, m, tile)
    }
}

/// Run the plays `p` with outputs over samples `from..to` of every lane.
#[inline(always)]
fn run_out<K: Recurrence, S: Simd, const N: usize>(
    k: &K,
    x: &[f64],
    y: &mut [f64],
    b: usize,
    from: usize,
    to: usize,
    p: &mut [S; N],
) {
    let n = k.n();
    let mut tile = [S::splat(0.0); TILE];
    let mut t0 = from;
    while t0 < to {
        let m = TILE.min(to - t0);
        read(x, b, t0, m, &mut tile);
        for v in tile.iter_mut().take(m) {
            let f = k.input(*v);
            for (j, pj) in p.iter_mut().enumerate().take(n) {
                *pj = K::play(S::splat(k.r(j)), f, *pj);
            }
            *v = k.output(f, p);
        }
        if m == TILE {
            S::store_tile(y, b, t0, &tile);
        } else {
            store_part(y, b, t0, m, &tile);
        }
        t0 += m;
    }
}

/// Pass 1 (speculative) over one group: run every block from minus and plus
/// infinity until the two trajectories meet in every play and lane (checked
/// once a tile), then on from the meeting point with outputs, which are then
/// the true outputs whatever the initial state. Fills the group's record.
#[inline(always)]
pub(super) fn pass1<K: Recurrence, S: Simd, const N: usize>(
    k: &K,
    x: &[f64],
    y: &mut [f64],
    b: usize,
    rec: &mut Record<'_>,
) {
    let n = k.n();
    let (lo_f, hi_f, finite) = scan::<K, S>(k, x, b);
    let (f_min, f_max) = (S::load(&lo_f), S::load(&hi_f));
    let mut lo = [S::splat(f64::NEG_INFINITY); N];
    let mut hi = [S::splat(f64::INFINITY); N];
    let mut met = b;
    // When every band is wider than the block's input range, no edge ever
    // pushes either trajectory back: from minus infinity a play ends at the
    // largest lower edge, from plus infinity at the least upper edge.
    let apart = finite
        && (0..n).all(|j| {
            let r = k.r(j);
            (0..S::L).all(|l| hi_f[l] - r < lo_f[l] + r)
        });
    if apart {
        for j in 0..n {
            let r = S::splat(k.r(j));
            lo[j] = f_max.sub(r);
            hi[j] = f_min.add(r);
        }
    } else {
        let mut tile = [S::splat(0.0); TILE];
        let mut t0 = 0;
        while t0 < b {
            let m = TILE.min(b - t0);
            read(x, b, t0, m, &mut tile);
            for &v in tile.iter().take(m) {
                let f = k.input(v);
                for j in 0..n {
                    let r = S::splat(k.r(j));
                    lo[j] = K::play(r, f, lo[j]);
                    hi[j] = K::play(r, f, hi[j]);
                }
            }
            t0 += m;
            let same = lo.iter().zip(&hi).take(n).all(|(a, c)| a.same_bits(*c));
            if same && t0 < b {
                met = t0;
                break;
            }
        }
    }
    #[cfg(test)]
    super::tests::count_meeting(met < b);
    let at = rec.at;
    debug_assert_eq!(at.lanes, S::L);
    if met < b {
        rec.store(at.meet(), &lo);
        run_out(k, x, y, b, met, b, &mut lo);
        hi = lo;
    }
    rec.store(at.end_lo(), &lo);
    rec.store(at.end_hi(), &hi);
    f_min.store(&mut rec.data[at.f_min()..at.f_min() + S::L]);
    f_max.store(&mut rec.data[at.f_max()..at.f_max() + S::L]);
    rec.data[at.time()] = met as f64;
    rec.data[at.finite()] = f64::from(u8::from(finite));
}

/// Each lane's (block's) least and largest play input `f` (NaN skipped), and
/// whether every `f` is finite.
#[inline(always)]
fn scan<K: Recurrence, S: Simd>(
    k: &K,
    x: &[f64],
    b: usize,
) -> ([f64; MAX_LANES], [f64; MAX_LANES], bool) {
    let (mut lo, mut hi) = ([0.0; MAX_LANES], [0.0; MAX_LANES]);
    let mut finite = true;
    for l in 0..S::L {
        let (mut mn, mut mx) = (S::splat(f64::INFINITY), S::splat(f64::NEG_INFINITY));
        // NaN exactly when some f is NaN or infinite.
        let mut poison = S::splat(0.0);
        let block = &x[l * b..(l + 1) * b];
        let chunks = block.chunks_exact(S::L);
        let rest = chunks.remainder();
        let mut see = |f: S| {
            mn = f.lt_pick(mn);
            mx = f.gt_pick(mx);
            poison = poison.add(f.mul(S::splat(0.0)));
        };
        for c in chunks {
            see(k.input(S::load(c)));
        }
        for &u in rest {
            see(k.input(S::splat(u)));
        }
        let (mut a, mut c, mut p) = ([0.0; MAX_LANES], [0.0; MAX_LANES], [0.0; MAX_LANES]);
        mn.store(&mut a);
        mx.store(&mut c);
        poison.store(&mut p);
        lo[l] = a[..S::L]
            .iter()
            .fold(f64::INFINITY, |m, &v| if v < m { v } else { m });
        hi[l] = c[..S::L]
            .iter()
            .fold(f64::NEG_INFINITY, |m, &v| if v > m { v } else { m });
        finite &= p[..S::L].iter().all(|v| !v.is_nan());
    }
    (lo, hi, finite)
}

/// Pass 3 over one group: from each block's true initial state, the outputs
/// up to the meeting time; `true` when the state reached there is the one
/// pass 1 (or the serial pass) predicted, bit for bit.
#[inline(always)]
pub(super) fn pass3<K: Recurrence, S: Simd, const N: usize>(
    k: &K,
    x: &[f64],
    y: &mut [f64],
    b: usize,
    rec: &Record<'_>,
) -> bool {
    let mut p = [S::splat(0.0); N];
    rec.load(rec.at.init(), &mut p);
    run_out(k, x, y, b, 0, rec.time(), &mut p);
    rec.equals(rec.at.meet(), &p)
}

/// The portable vector: `L` doubles, element by element.
#[derive(Clone, Copy)]
pub(crate) struct Lanes<const L: usize>(pub [f64; L]);

impl<const L: usize> Simd for Lanes<L> {
    const L: usize = L;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Lanes([v; L])
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self {
        Lanes(core::array::from_fn(|l| s[l]))
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        s[..L].copy_from_slice(&self.0)
    }
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        Lanes(core::array::from_fn(|l| self.0[l] + b.0[l]))
    }
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        Lanes(core::array::from_fn(|l| self.0[l] - b.0[l]))
    }
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        Lanes(core::array::from_fn(|l| self.0[l] * b.0[l]))
    }
    #[inline(always)]
    fn lt_pick(self, b: Self) -> Self {
        Lanes(core::array::from_fn(|l| {
            if self.0[l] < b.0[l] {
                self.0[l]
            } else {
                b.0[l]
            }
        }))
    }
    #[inline(always)]
    fn gt_pick(self, b: Self) -> Self {
        Lanes(core::array::from_fn(|l| {
            if self.0[l] > b.0[l] {
                self.0[l]
            } else {
                b.0[l]
            }
        }))
    }
    #[inline(always)]
    fn nan_pick(self, a: Self, b: Self) -> Self {
        Lanes(core::array::from_fn(|l| {
            if self.0[l].is_nan() {
                a.0[l]
            } else {
                b.0[l]
            }
        }))
    }
    #[inline(always)]
    fn same_bits(self, b: Self) -> bool {
        self.0
            .iter()
            .zip(&b.0)
            .all(|(x, y)| x.to_bits() == y.to_bits())
    }
    #[inline(always)]
    fn library_play(self, f: Self, y: Self) -> Self {
        Lanes(core::array::from_fn(|l| {
            crate::play::play(self.0[l], f.0[l], y.0[l])
        }))
    }
}
