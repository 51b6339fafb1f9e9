//! Small fixed-width value packs for the per-pixel loops of the gradient
//! fits.
//!
//! The line and point-line fits (`ouellet.rs`, `patraucean.rs`) run the
//! same arithmetic on every one of a target's ~400 strong pixels, twice:
//! once to accumulate the scatter matrix, once to propagate the pixel noise
//! to the centre. Written one pixel at a time those loops are scalar code;
//! written on a [`Lanes4`] type — four pixels side by side — every
//! operation is one operation on four lanes.
//!
//! # Three implementations, one chosen at run time
//!
//! Left to itself, the compiler turns `[f64; 4]` arithmetic into a poor mix
//! of two-lane and scalar instructions with many shuffles (measured: about
//! 500 instructions per four pixels of the point-line scatter, more than
//! the scalar code). The lane types therefore say which instructions to
//! use: [`Sse4`] is two SSE2 registers (the x86-64 baseline), [`Avx4`] one
//! AVX register, [`F4`] a plain array for other architectures. [`wide_fn!`]
//! writes a loop once, generic over the lane type, and runs the AVX version
//! (compiled with AVX2 enabled) on CPUs that have it
//! (`is_x86_feature_detected!`, a cached flag), the SSE2 version otherwise.
//!
//! # Determinism
//!
//! Each lane accumulates its own partial sums and [`Lanes4::sum`] adds them
//! in a fixed order, so the result depends only on the data, not on the
//! implementation: all three execute the same IEEE operations in the same
//! order (no fused multiply-add, no reassociation) and give identical bits
//! (tested, for the lane types here and for the fits in `patraucean.rs`).
//! It differs from a one-pixel-at-a-time sum by rounding only (relative
//! 1e-16 per addition).

use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// Defines a function whose body is written once, generic over the lane
/// type (`fn name<L>(…)`, with `L: Lanes4`), and runs it with [`Avx4`] in a
/// function compiled for AVX2 on CPUs that have it, with [`Sse4`]
/// otherwise (see the module essay). Everything the body calls on lanes
/// must be `#[inline(always)]`, so that it is compiled for AVX2 too.
macro_rules! wide_fn {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident<$lane:ident>($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block
    ) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            use $crate::pipeline::targets::lanes as lanes;
            #[inline(always)]
            fn body<$lane: lanes::Lanes4>($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                    body::<lanes::Avx4>($($arg),*)
                }
                if lanes::use_avx2() {
                    // SAFETY: the CPU supports AVX2 (`use_avx2` checked).
                    return unsafe { avx2($($arg),*) };
                }
                body::<lanes::Sse4>($($arg),*)
            }
            #[cfg(not(target_arch = "x86_64"))]
            body::<lanes::F4>($($arg),*)
        }
    };
    // Without a lane type: a loop the compiler vectorises by itself, over
    // wider registers in the AVX2 version.
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block
    ) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn body($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                    body($($arg),*)
                }
                if $crate::pipeline::targets::lanes::use_avx2() {
                    // SAFETY: the CPU supports AVX2 (`use_avx2` checked).
                    return unsafe { avx2($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
}
pub(crate) use wide_fn;

/// Whether [`wide_fn!`] runs the AVX version: the CPU has AVX2 and
/// [`force_baseline`] is off on this thread.
#[cfg(target_arch = "x86_64")]
#[inline]
pub fn use_avx2() -> bool {
    !BASELINE.with(|b| b.get()) && std::arch::is_x86_feature_detected!("avx2")
}

thread_local! {
    static BASELINE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Makes [`wide_fn!`] functions on this thread run their baseline (SSE2)
/// version even on a CPU with AVX2: the tests compare both versions bit
/// for bit, the benchmarks time both.
pub fn force_baseline(on: bool) {
    BASELINE.with(|b| b.set(on));
}

/// The arithmetic the accumulators (`scatter.rs`) need: implemented by
/// `f64` (one row at a time) and the [`Lanes4`] types (four at a time).
pub trait Lane:
    Copy
    + Default
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Mul<f64, Output = Self>
    + AddAssign
{
}

impl Lane for f64 {}

/// Four values, one per pixel of a group of four.
pub trait Lanes4: Lane + Neg<Output = Self> {
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// The lanes from an array.
    fn from_array(a: [f64; 4]) -> Self;
    /// The lanes as an array.
    fn to_array(self) -> [f64; 4];
    /// Lanes 0 and 1 swapped, and 2 and 3: [l1, l0, l3, l2].
    fn swap_pairs(self) -> Self;
    /// The sum of the four lanes, always as (l0 + l1) + (l2 + l3).
    #[inline(always)]
    fn sum(self) -> f64 {
        let [a, b, c, d] = self.to_array();
        (a + b) + (c + d)
    }
}

/// Implements lane-wise arithmetic for a `[f64; N]` newtype.
macro_rules! lanes {
    ($name:ident, $n:literal) => {
        impl Add for $name {
            type Output = $name;
            #[inline(always)]
            fn add(self, o: $name) -> $name {
                $name(std::array::from_fn(|i| self.0[i] + o.0[i]))
            }
        }

        impl Sub for $name {
            type Output = $name;
            #[inline(always)]
            fn sub(self, o: $name) -> $name {
                $name(std::array::from_fn(|i| self.0[i] - o.0[i]))
            }
        }

        impl Mul for $name {
            type Output = $name;
            #[inline(always)]
            fn mul(self, o: $name) -> $name {
                $name(std::array::from_fn(|i| self.0[i] * o.0[i]))
            }
        }

        impl Mul<f64> for $name {
            type Output = $name;
            #[inline(always)]
            fn mul(self, k: f64) -> $name {
                $name(std::array::from_fn(|i| self.0[i] * k))
            }
        }

        impl Neg for $name {
            type Output = $name;
            #[inline(always)]
            fn neg(self) -> $name {
                $name(self.0.map(|v| -v))
            }
        }

        impl AddAssign for $name {
            #[inline(always)]
            fn add_assign(&mut self, o: $name) {
                *self = *self + o;
            }
        }

        impl SubAssign for $name {
            #[inline(always)]
            fn sub_assign(&mut self, o: $name) {
                *self = *self - o;
            }
        }

        impl $name {
            /// Every lane `v`.
            #[inline(always)]
            pub fn splat(v: f64) -> $name {
                $name([v; $n])
            }
        }

        impl Lane for $name {}
    };
}

/// A pair of values — one per centre coordinate (x, y) — with lane-wise
/// arithmetic.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct V2(pub [f64; 2]);

lanes!(V2, 2);

/// Four values as a plain array (architectures without [`Sse4`]; the
/// reference the others are tested against).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct F4(pub [f64; 4]);

lanes!(F4, 4);

impl Lanes4 for F4 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        F4([v; 4])
    }
    #[inline(always)]
    fn from_array(a: [f64; 4]) -> Self {
        F4(a)
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 4] {
        self.0
    }
    #[inline(always)]
    fn swap_pairs(self) -> Self {
        let [a, b, c, d] = self.0;
        F4([b, a, d, c])
    }
}

// Crate-visible only: an Avx4 made outside `wide_fn!`'s AVX2 function
// could execute AVX instructions on a CPU without them.
#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{Avx4, Sse4};

#[cfg(target_arch = "x86_64")]
mod x86 {
    //! The x86-64 lane types. SSE2 is part of x86-64, so [`Sse4`] runs
    //! everywhere; [`Avx4`]'s instructions exist only on CPUs with AVX, and
    //! it is used only by [`wide_fn!`] inside a function compiled for AVX2
    //! that runs after `use_avx2()` confirmed the CPU has it.
    // Whether an SSE2 intrinsic needs `unsafe` depends on the compiler
    // version (newer ones know that x86-64 always has SSE2).
    #![allow(unused_unsafe)]

    use super::{Lane, Lanes4};
    use std::arch::x86_64::*;
    use std::ops::{Add, AddAssign, Mul, Neg, Sub};

    /// Four values in two SSE2 registers.
    #[derive(Debug, Clone, Copy)]
    pub struct Sse4(__m128d, __m128d);

    /// Four values in one AVX register (see the module doc).
    #[derive(Debug, Clone, Copy)]
    pub struct Avx4(__m256d);

    /// Implements the lane traits for one of the types, given its
    /// lane-wise binary operation `$bin(a, b, op)`, splat, load and store.
    macro_rules! x86_lanes {
        ($t:ident, $bin:ident, $splat:expr, $load:expr, $store:expr, $swap:expr) => {
            impl Default for $t {
                #[inline(always)]
                fn default() -> Self {
                    <$t as Lanes4>::splat(0.0)
                }
            }
            impl Add for $t {
                type Output = $t;
                #[inline(always)]
                fn add(self, o: $t) -> $t {
                    $bin!(self, o, add)
                }
            }
            impl Sub for $t {
                type Output = $t;
                #[inline(always)]
                fn sub(self, o: $t) -> $t {
                    $bin!(self, o, sub)
                }
            }
            impl Mul for $t {
                type Output = $t;
                #[inline(always)]
                fn mul(self, o: $t) -> $t {
                    $bin!(self, o, mul)
                }
            }
            impl Mul<f64> for $t {
                type Output = $t;
                #[inline(always)]
                fn mul(self, k: f64) -> $t {
                    self * <$t as Lanes4>::splat(k)
                }
            }
            impl Neg for $t {
                type Output = $t;
                #[inline(always)]
                fn neg(self) -> $t {
                    // Flips the sign bit, as scalar negation does.
                    $bin!(self, <$t as Lanes4>::splat(-0.0), xor)
                }
            }
            impl AddAssign for $t {
                #[inline(always)]
                fn add_assign(&mut self, o: $t) {
                    *self = *self + o;
                }
            }
            impl Lane for $t {}
            impl Lanes4 for $t {
                #[inline(always)]
                fn splat(v: f64) -> Self {
                    $splat(v)
                }
                #[inline(always)]
                fn from_array(a: [f64; 4]) -> Self {
                    $load(a)
                }
                #[inline(always)]
                fn to_array(self) -> [f64; 4] {
                    $store(self)
                }
                #[inline(always)]
                fn swap_pairs(self) -> Self {
                    $swap(self)
                }
            }
        };
    }

    macro_rules! sse_bin {
        ($a:expr, $b:expr, add) => {
            unsafe { Sse4(_mm_add_pd($a.0, $b.0), _mm_add_pd($a.1, $b.1)) }
        };
        ($a:expr, $b:expr, sub) => {
            unsafe { Sse4(_mm_sub_pd($a.0, $b.0), _mm_sub_pd($a.1, $b.1)) }
        };
        ($a:expr, $b:expr, mul) => {
            unsafe { Sse4(_mm_mul_pd($a.0, $b.0), _mm_mul_pd($a.1, $b.1)) }
        };
        ($a:expr, $b:expr, xor) => {
            unsafe { Sse4(_mm_xor_pd($a.0, $b.0), _mm_xor_pd($a.1, $b.1)) }
        };
    }

    // SAFETY (every `unsafe` of Avx4): the instructions exist on the CPU,
    // because Avx4 values are only made inside `wide_fn!`'s AVX2 function,
    // which runs only after `use_avx2()` (module doc).
    macro_rules! avx_bin {
        ($a:expr, $b:expr, add) => {
            unsafe { Avx4(_mm256_add_pd($a.0, $b.0)) }
        };
        ($a:expr, $b:expr, sub) => {
            unsafe { Avx4(_mm256_sub_pd($a.0, $b.0)) }
        };
        ($a:expr, $b:expr, mul) => {
            unsafe { Avx4(_mm256_mul_pd($a.0, $b.0)) }
        };
        ($a:expr, $b:expr, xor) => {
            unsafe { Avx4(_mm256_xor_pd($a.0, $b.0)) }
        };
    }

    x86_lanes!(
        Sse4,
        sse_bin,
        |v: f64| unsafe { Sse4(_mm_set1_pd(v), _mm_set1_pd(v)) },
        |a: [f64; 4]| unsafe { Sse4(_mm_set_pd(a[1], a[0]), _mm_set_pd(a[3], a[2])) },
        |v: Sse4| {
            let mut out = [0.0f64; 4];
            // SAFETY: `out` holds four f64, two per store.
            unsafe {
                _mm_storeu_pd(out.as_mut_ptr(), v.0);
                _mm_storeu_pd(out.as_mut_ptr().add(2), v.1);
            }
            out
        },
        |v: Sse4| unsafe { Sse4(_mm_shuffle_pd::<1>(v.0, v.0), _mm_shuffle_pd::<1>(v.1, v.1)) }
    );

    x86_lanes!(
        Avx4,
        avx_bin,
        |v: f64| unsafe { Avx4(_mm256_set1_pd(v)) },
        |a: [f64; 4]| unsafe { Avx4(_mm256_set_pd(a[3], a[2], a[1], a[0])) },
        |v: Avx4| {
            let mut out = [0.0f64; 4];
            // SAFETY: `out` holds the four f64 of one store.
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v.0) };
            out
        },
        |v: Avx4| unsafe { Avx4(_mm256_permute_pd::<0b0101>(v.0)) }
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs the same arithmetic on one lane type.
    fn exercise<L: Lanes4>(a: [f64; 4], b: [f64; 4]) -> [[f64; 4]; 8] {
        let (x, y) = (L::from_array(a), L::from_array(b));
        let mut acc = L::default();
        acc += x * y;
        acc += -(x - y) * 0.1;
        [
            (x + y).to_array(),
            (x - y).to_array(),
            (x * y).to_array(),
            (x * 3.0).to_array(),
            (-x).to_array(),
            acc.to_array(),
            [acc.sum(), L::splat(1.5).sum(), 0.0, 0.0],
            x.swap_pairs().to_array(),
        ]
    }

    #[test]
    fn lane_types_agree_bit_for_bit() {
        let a = [1.0 / 3.0, -2.5e-7, 7.0e12, -0.0];
        let b = [0.1, 3.0, -1.0 / 7.0, 2.0];
        let reference = exercise::<F4>(a, b);
        assert_eq!(reference[6][1], 6.0);
        assert_eq!(reference[7], [a[1], a[0], a[3], a[2]]);
        assert_eq!(reference[4][3].to_bits(), 0.0f64.to_bits());
        #[cfg(target_arch = "x86_64")]
        {
            let bits = |r: [[f64; 4]; 8]| r.map(|row| row.map(f64::to_bits));
            assert_eq!(bits(exercise::<Sse4>(a, b)), bits(reference));
            if std::arch::is_x86_feature_detected!("avx2") {
                #[target_feature(enable = "avx2")]
                unsafe fn with_avx(a: [f64; 4], b: [f64; 4]) -> [[f64; 4]; 8] {
                    exercise::<Avx4>(a, b)
                }
                // SAFETY: the CPU has AVX2, checked just above.
                assert_eq!(bits(unsafe { with_avx(a, b) }), bits(reference));
            }
        }
    }

    #[test]
    fn lane_wise_arithmetic() {
        let a = F4([1.0, 2.0, 3.0, 4.0]);
        let b = F4([0.5, -1.0, 2.0, 0.25]);
        assert_eq!(a + b, F4([1.5, 1.0, 5.0, 4.25]));
        assert_eq!(a - b, F4([0.5, 3.0, 1.0, 3.75]));
        assert_eq!(a * b, F4([0.5, -2.0, 6.0, 1.0]));
        assert_eq!(a * 2.0, F4([2.0, 4.0, 6.0, 8.0]));
        let mut c = a;
        c += b;
        c -= a;
        assert_eq!(c, b);
        assert_eq!(a.sum(), 10.0);
        assert_eq!(-b, F4([-0.5, 1.0, -2.0, -0.25]));
        assert_eq!(F4::splat(1.5).sum(), 6.0);
        assert_eq!(V2([1.0, 2.0]) * V2::splat(3.0), V2([3.0, 6.0]));
    }
}
