//! The instruction set of the lane kernels, chosen at run time.
//!
//! The kernels are written once, in portable Rust ([`super::lanes`]); here they
//! are compiled again inside `#[target_feature]` functions for AVX2 and
//! AVX-512, and called only after `std::arch` has detected those features on
//! the running CPU. Calling a `#[target_feature]` function is the one
//! `unsafe` operation of the core (the caller must make sure the CPU has the
//! features); this module and the closed loop's `fused` are the only places
//! that do it.
#![allow(unsafe_code)]

use super::lanes::{self, Lanes, Record};
use super::Recurrence;

/// An instruction set for the lane kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Isa {
    /// The build's own target (SSE2 on x86-64, NEON on aarch64).
    Portable,
    /// AVX2, four lanes.
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// AVX-512F, eight lanes.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

/// Lanes of the portable kernels.
const PORTABLE_LANES: usize = 2;

impl Isa {
    /// The best instruction set of the running CPU (detected once, with
    /// `std`; without `std`, [`Isa::Portable`]).
    pub(crate) fn detect() -> Isa {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        {
            use core::sync::atomic::{AtomicU8, Ordering};
            static CHOSEN: AtomicU8 = AtomicU8::new(0);
            let isa = match CHOSEN.load(Ordering::Relaxed) {
                1 => Isa::Portable,
                2 => Isa::Avx2,
                3 => Isa::Avx512,
                _ => {
                    let isa = if std::arch::is_x86_feature_detected!("avx512f") {
                        Isa::Avx512
                    } else if std::arch::is_x86_feature_detected!("avx2") {
                        Isa::Avx2
                    } else {
                        Isa::Portable
                    };
                    CHOSEN.store(isa.rank(), Ordering::Relaxed);
                    isa
                }
            };
            return isa;
        }
        #[allow(unreachable_code)]
        Isa::Portable
    }

    fn rank(self) -> u8 {
        match self {
            Isa::Portable => 1,
            Isa::Avx2 => 2,
            Isa::Avx512 => 3,
        }
    }

    /// Its name, as `simd()` reports it.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => "avx2",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => "avx512",
        }
    }

    /// Every instruction set the running CPU has (for tests and benchmarks).
    #[allow(dead_code)]
    pub(crate) fn available() -> impl Iterator<Item = Isa> {
        let best = Isa::detect();
        [
            Isa::Portable,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512,
        ]
        .into_iter()
        .filter(move |i| i.rank() <= best.rank())
    }

    /// Blocks run side by side.
    pub(crate) fn lanes(self) -> usize {
        match self {
            Isa::Portable => PORTABLE_LANES,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => 4,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => 8,
        }
    }

    /// Pass 1 of one group (see [`lanes::pass1`]).
    pub(super) fn pass1<K: Recurrence, const N: usize>(
        self,
        k: &K,
        x: &[f64],
        y: &mut [f64],
        b: usize,
        rec: &mut Record<'_>,
    ) {
        match self {
            Isa::Portable => lanes::pass1::<K, Lanes<PORTABLE_LANES>, N>(k, x, y, b, rec),
            // SAFETY: `Avx2` and `Avx512` come only from `detect` (and
            // `available`, which filters by it), which saw the features on
            // this CPU.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { x86::pass1_avx2::<K, N>(k, x, y, b, rec) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { x86::pass1_avx512::<K, N>(k, x, y, b, rec) },
        }
    }

    /// Pass 3 of one group (see [`lanes::pass3`]).
    pub(super) fn pass3<K: Recurrence, const N: usize>(
        self,
        k: &K,
        x: &[f64],
        y: &mut [f64],
        b: usize,
        rec: &Record<'_>,
    ) -> bool {
        match self {
            Isa::Portable => lanes::pass3::<K, Lanes<PORTABLE_LANES>, N>(k, x, y, b, rec),
            // SAFETY: as in `pass1`.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { x86::pass3_avx2::<K, N>(k, x, y, b, rec) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { x86::pass3_avx512::<K, N>(k, x, y, b, rec) },
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::super::lanes::{self, Record, Simd, TILE};
    use super::super::Recurrence;
    use core::arch::x86_64::*;

    /// `[f(0), f(1), ...]`: `core::array::from_fn` as a loop that is always
    /// inlined (from_fn may stay a call, compiled without the kernel's target
    /// features, that moves every vector through memory and calls even the
    /// load intrinsics as functions).
    #[inline(always)]
    fn each<T: Copy, const L: usize>(init: T, f: impl Fn(usize) -> T) -> [T; L] {
        let mut a = [init; L];
        for (i, v) in a.iter_mut().enumerate() {
            *v = f(i);
        }
        a
    }

    /// Four lanes in an AVX2 register.
    #[derive(Clone, Copy)]
    pub(super) struct V4(__m256d);

    /// Eight lanes in an AVX-512 register.
    #[derive(Clone, Copy)]
    pub(super) struct V8(__m512d);

    /// `impl Simd` for a register type `$v` of `$l` lanes, from its
    /// intrinsics: broadcast, load and store, each binary method `$op` as
    /// `$intrinsic` (`lt_pick` and `gt_pick` are the min and max instructions,
    /// which return their second operand on NaN), the tiles through its
    /// `$l x $l` transpose, and the two methods that differ in shape between
    /// AVX2 and AVX-512 (`nan_pick`, `same_bits`) as `$extra`.
    macro_rules! simd_impl {
        (
            $v:ident, $l:literal, $transpose:ident,
            $set1:ident, $loadu:ident, $storeu:ident,
            [$($op:ident = $intrinsic:ident),*],
            { $($extra:tt)* }
        ) => {
            impl Simd for $v {
                const L: usize = $l;
                #[inline(always)]
                fn splat(v: f64) -> Self {
                    $v(unsafe { $set1(v) })
                }
                #[inline(always)]
                fn load(s: &[f64]) -> Self {
                    $v(unsafe { $loadu(s[..$l].as_ptr()) })
                }
                #[inline(always)]
                fn store(self, s: &mut [f64]) {
                    unsafe { $storeu(s[..$l].as_mut_ptr(), self.0) }
                }
                $(
                    #[inline(always)]
                    fn $op(self, b: Self) -> Self {
                        $v(unsafe { $intrinsic(self.0, b.0) })
                    }
                )*
                #[inline(always)]
                fn load_tile(x: &[f64], b: usize, t0: usize, tile: &mut [Self; TILE]) {
                    for (q, rows) in tile.chunks_exact_mut($l).enumerate() {
                        let t = t0 + $l * q;
                        let r: [$v; $l] =
                            each($v::splat(0.0), |l| $v::load(&x[l * b + t..l * b + t + $l]));
                        rows.copy_from_slice(&$transpose(r));
                    }
                }
                #[inline(always)]
                fn store_tile(y: &mut [f64], b: usize, t0: usize, tile: &[Self; TILE]) {
                    for (q, rows) in tile.chunks_exact($l).enumerate() {
                        let t = t0 + $l * q;
                        let c = $transpose(each($v::splat(0.0), |i| rows[i]));
                        for (l, v) in c.iter().enumerate() {
                            v.store(&mut y[l * b + t..l * b + t + $l]);
                        }
                    }
                }
                $($extra)*
            }
        };
    }

    // SAFETY (every `unsafe` block below): these types are only used inside
    // the `#[target_feature]` kernels of this module, which run only on CPUs
    // where `Isa::detect` saw the feature; the loads and stores read and
    // write slices whose length is checked first.
    simd_impl! {
        V4, 4, transpose4, _mm256_set1_pd, _mm256_loadu_pd, _mm256_storeu_pd,
        [add = _mm256_add_pd, sub = _mm256_sub_pd, mul = _mm256_mul_pd,
         lt_pick = _mm256_min_pd, gt_pick = _mm256_max_pd],
        {
            #[inline(always)]
            fn nan_pick(self, a: Self, b: Self) -> Self {
                unsafe {
                    let nan = _mm256_cmp_pd::<_CMP_UNORD_Q>(self.0, self.0);
                    V4(_mm256_blendv_pd(b.0, a.0, nan))
                }
            }
            #[inline(always)]
            fn same_bits(self, b: Self) -> bool {
                unsafe {
                    let eq =
                        _mm256_cmpeq_epi64(_mm256_castpd_si256(self.0), _mm256_castpd_si256(b.0));
                    _mm256_movemask_pd(_mm256_castsi256_pd(eq)) == 0xF
                }
            }
        }
    }

    /// The 4 x 4 transpose of the lanes of `r`.
    #[inline(always)]
    fn transpose4(r: [V4; 4]) -> [V4; 4] {
        unsafe {
            let t0 = _mm256_unpacklo_pd(r[0].0, r[1].0);
            let t1 = _mm256_unpackhi_pd(r[0].0, r[1].0);
            let t2 = _mm256_unpacklo_pd(r[2].0, r[3].0);
            let t3 = _mm256_unpackhi_pd(r[2].0, r[3].0);
            [
                V4(_mm256_permute2f128_pd::<0x20>(t0, t2)),
                V4(_mm256_permute2f128_pd::<0x20>(t1, t3)),
                V4(_mm256_permute2f128_pd::<0x31>(t0, t2)),
                V4(_mm256_permute2f128_pd::<0x31>(t1, t3)),
            ]
        }
    }

    simd_impl! {
        V8, 8, transpose8, _mm512_set1_pd, _mm512_loadu_pd, _mm512_storeu_pd,
        [add = _mm512_add_pd, sub = _mm512_sub_pd, mul = _mm512_mul_pd,
         lt_pick = _mm512_min_pd, gt_pick = _mm512_max_pd],
        {
            #[inline(always)]
            fn nan_pick(self, a: Self, b: Self) -> Self {
                unsafe {
                    let nan = _mm512_cmp_pd_mask::<_CMP_UNORD_Q>(self.0, self.0);
                    V8(_mm512_mask_blend_pd(nan, b.0, a.0))
                }
            }
            #[inline(always)]
            fn same_bits(self, b: Self) -> bool {
                unsafe {
                    _mm512_cmpeq_epi64_mask(_mm512_castpd_si512(self.0), _mm512_castpd_si512(b.0))
                        == 0xFF
                }
            }
        }
    }

    /// The 8 x 8 transpose of the lanes of `r`.
    #[inline(always)]
    fn transpose8(r: [V8; 8]) -> [V8; 8] {
        unsafe {
            // t[2i], t[2i + 1]: rows 2i and 2i + 1 interleaved (even, odd columns).
            let zero = _mm512_setzero_pd();
            let t: [__m512d; 8] = each(zero, |i| {
                let (a, b) = (r[i & !1].0, r[i | 1].0);
                if i % 2 == 0 {
                    _mm512_unpacklo_pd(a, b)
                } else {
                    _mm512_unpackhi_pd(a, b)
                }
            });
            // u[q] (rows 0-3 for q < 4, rows 4-7 above) holds columns c and
            // c + 4 with c = [0, 2, 1, 3][q % 4].
            let u: [__m512d; 8] = each(zero, |q| {
                let base = 4 * (q / 4);
                let (a, b) = match q % 4 {
                    0 | 1 => (t[base], t[base + 2]),
                    _ => (t[base + 1], t[base + 3]),
                };
                if q % 2 == 0 {
                    _mm512_shuffle_f64x2::<0x88>(a, b)
                } else {
                    _mm512_shuffle_f64x2::<0xDD>(a, b)
                }
            });
            each(V8(zero), |c| {
                let q = [0, 2, 1, 3][c % 4];
                if c < 4 {
                    V8(_mm512_shuffle_f64x2::<0x88>(u[q], u[q + 4]))
                } else {
                    V8(_mm512_shuffle_f64x2::<0xDD>(u[q], u[q + 4]))
                }
            })
        }
    }

    /// The two passes compiled for one instruction set: `$pass1` and `$pass3`
    /// run [`lanes::pass1`] and [`lanes::pass3`] on the register type `$v`
    /// inside `#[target_feature(enable = $feature)]`.
    macro_rules! kernels {
        ($feature:literal, $v:ident, $pass1:ident, $pass3:ident) => {
            #[target_feature(enable = $feature)]
            pub(super) fn $pass1<K: Recurrence, const N: usize>(
                k: &K,
                x: &[f64],
                y: &mut [f64],
                b: usize,
                rec: &mut Record<'_>,
            ) {
                lanes::pass1::<K, $v, N>(k, x, y, b, rec)
            }

            #[target_feature(enable = $feature)]
            pub(super) fn $pass3<K: Recurrence, const N: usize>(
                k: &K,
                x: &[f64],
                y: &mut [f64],
                b: usize,
                rec: &Record<'_>,
            ) -> bool {
                lanes::pass3::<K, $v, N>(k, x, y, b, rec)
            }
        };
    }

    kernels!("avx2", V4, pass1_avx2, pass3_avx2);
    kernels!("avx512f", V8, pass1_avx512, pass3_avx512);
}
