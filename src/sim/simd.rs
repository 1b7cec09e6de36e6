//! Packs of trajectories: the kernel is written once over [`Pack`], a value holding one number of
//! each of `LANES` trajectories, and runs on
//! - `f32` / `f64` themselves (one trajectory: the scalar twin of the shader, used by tests and the
//!   damper-alone path),
//! - [`Lanes`], a plain array the compiler vectorises for whatever the build targets (portable
//!   fallback),
//! - on x86-64, AVX2+FMA and AVX-512 registers through `core::arch`, chosen at run time, and
//!   [`Two`] of them: two independent register sets, so that one RK4 stage's latency is hidden
//!   behind the other's work (measured: a single AVX-512 set is latency-bound at 2.8e8
//!   trajectory-steps/s per thread on W1's kernel, two reach 4.0e8, four spill).
//!
//! Writing the kernel on explicit registers, rather than on lane loops, is what puts the states in
//! registers: LLVM's vectoriser turned the lane-loop kernel into shuffles and spills (PERF_NOTES).

use super::Real;
use num_traits::Zero;
use std::fmt::Debug;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// One number of each of `LANES` trajectories, with the arithmetic the kernel needs.
///
/// `min`/`max` follow the vector units: `a.max(b)` is `if a > b { a } else { b }` (so a NaN in
/// `a` gives `b`), the same in every implementation.
pub trait Pack:
    Copy
    + Debug
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    type Scalar: Real;
    /// Result of a lane-wise comparison.
    type Mask: Copy;
    const LANES: usize;

    fn splat(x: Self::Scalar) -> Self;
    fn from_fn(f: impl FnMut(usize) -> Self::Scalar) -> Self;
    fn lane(self, l: usize) -> Self::Scalar;
    /// self · a + b: fused (one rounding) where the vector unit has FMA, else two roundings.
    fn mul_add(self, a: Self, b: Self) -> Self;
    fn abs(self) -> Self;
    fn min(self, other: Self) -> Self;
    fn max(self, other: Self) -> Self;
    fn lt(self, other: Self) -> Self::Mask;
    /// `a` where `mask` is set, else `b`.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// Whether any lane of `mask` is set (to skip work no lane needs).
    fn any(mask: Self::Mask) -> bool;
    /// 2^n, for `self` = n + [`Real::EXP_MAGIC`] (n a small integer): built from the bits.
    fn pow2_of_rounded(self) -> Self;
    /// The magnitude of `self` with the sign of `sign`.
    fn copy_sign(self, sign: Self) -> Self;

    /// (n, f): n the nearest integer (ties to even) and f = self - n in [-1/2, 1/2], exact, for
    /// |self| below 2^22 (f32) or 2^51 (f64). By the magic-number rounding where the vector
    /// unit has no instruction for it.
    #[inline(always)]
    fn round_split(self) -> (Self, Self) {
        let magic = Self::splat(Self::Scalar::EXP_MAGIC);
        let n = (self + magic) - magic;
        (n, self - n)
    }

    /// self · 2^n for an integral n: exact where the result is normal; an n below the normal
    /// exponents gives at most self · 2^[`Real::EXP2_MIN`], which every use treats as 0. Built
    /// from the bits where the vector unit has no scaling instruction.
    #[inline(always)]
    fn scale(self, n: Self) -> Self {
        let low = n.max(Self::splat(Self::Scalar::EXP2_MIN));
        self * (low + Self::splat(Self::Scalar::EXP_MAGIC)).pow2_of_rounded()
    }

    /// A scalar function applied lane by lane (for the rare paths with no vector form).
    #[inline(always)]
    fn map(self, f: impl Fn(Self::Scalar) -> Self::Scalar) -> Self {
        Self::from_fn(|l| f(self.lane(l)))
    }
}

/// 2^t for t <= 0, free of branches and calls so that it runs in vector registers (libm's exp is
/// a call): t = n + f with n the nearest integer, 2^f by a near-minimax polynomial on
/// [-1/2, 1/2] ([`Real::EXP2_POLY`]), scaled by 2^n. Relative error about one unit in the last
/// place; arguments below the normal range give at most the smallest normal, which every use
/// treats as 0. On AVX-512 the rounding and the scaling are one instruction each.
#[inline(always)]
pub fn exp2_nonpos<P: Pack>(t: P) -> P {
    let (n, f) = t.round_split();
    estrin(f, P::Scalar::EXP2_POLY).scale(n)
}

/// The polynomial with coefficients `c` (constant first) at `x` by Estrin's scheme to the
/// second level: quads (c_4j + c_4j+1 x) + (c_4j+2 + c_4j+3 x) x², whose pairs are
/// independent, then Horner's rule in x⁴ over the quads. Two operations more than Horner's rule
/// at degree 6, but a dependency chain of 3 fused steps instead of 6: in the exact-w step the
/// polynomial is on the critical path.
#[inline(always)]
pub fn estrin<P: Pack>(x: P, c: &[P::Scalar]) -> P {
    // Plain loops and no closures or buffers: a closure does not inherit the caller's vector
    // features and a buffer indexed in a loop stays in memory, so either would keep this out
    // of the registers.
    let square = x * x;
    let fourth = square * square;
    let quads = c.len().div_ceil(4);
    let mut sum = P::splat(P::Scalar::zero());
    for j in (0..quads).rev() {
        let i = 4 * j;
        let low = match c.get(i + 1) {
            Some(&odd) => P::splat(odd).mul_add(x, P::splat(c[i])),
            None => P::splat(c[i]),
        };
        let quad = match (c.get(i + 2), c.get(i + 3)) {
            (Some(&even), Some(&odd)) => P::splat(odd).mul_add(x, P::splat(even)),
            (Some(&even), None) => P::splat(even),
            _ => P::splat(P::Scalar::zero()),
        }
        .mul_add(square, low);
        sum = if j + 1 == quads {
            quad
        } else {
            sum.mul_add(fourth, quad)
        };
    }
    sum
}

/// The scalar types are packs of one trajectory.
macro_rules! scalar_pack {
    ($t:ty, $bits:ty, $bias:expr, $mantissa:expr) => {
        impl Pack for $t {
            type Scalar = $t;
            type Mask = bool;
            const LANES: usize = 1;
            #[inline(always)]
            fn splat(x: $t) -> Self {
                x
            }
            #[inline(always)]
            fn from_fn(mut f: impl FnMut(usize) -> $t) -> Self {
                f(0)
            }
            #[inline(always)]
            fn lane(self, _: usize) -> $t {
                self
            }
            #[inline(always)]
            fn mul_add(self, a: Self, b: Self) -> Self {
                // Not `<$t>::mul_add`: without FMA hardware in the build target it is a libm call.
                self * a + b
            }
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn min(self, other: Self) -> Self {
                if self < other {
                    self
                } else {
                    other
                }
            }
            #[inline(always)]
            fn max(self, other: Self) -> Self {
                if self > other {
                    self
                } else {
                    other
                }
            }
            #[inline(always)]
            fn lt(self, other: Self) -> bool {
                self < other
            }
            #[inline(always)]
            fn select(mask: bool, a: Self, b: Self) -> Self {
                if mask {
                    a
                } else {
                    b
                }
            }
            #[inline(always)]
            fn any(mask: bool) -> bool {
                mask
            }
            #[inline(always)]
            fn pow2_of_rounded(self) -> Self {
                // The low bits hold n; the shift drops the magic's own bits.
                <$t>::from_bits(self.to_bits().wrapping_add($bias) << $mantissa)
            }
            #[inline(always)]
            fn copy_sign(self, sign: Self) -> Self {
                <$t>::copysign(self, sign)
            }
        }
    };
}
scalar_pack!(f32, u32, 127, 23);
scalar_pack!(f64, u64, 1023, 52);

/// `L` trajectories in a plain array: the portable pack, vectorised by the compiler for the
/// build target.
#[derive(Clone, Copy, Debug)]
pub struct Lanes<T, const L: usize>(pub [T; L]);

macro_rules! lanes_binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<T: Real + Pack<Scalar = T>, const L: usize> $tr for Lanes<T, L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                Lanes(std::array::from_fn(|l| self.0[l] $op o.0[l]))
            }
        }
    };
}
lanes_binop!(Add, add, +);
lanes_binop!(Sub, sub, -);
lanes_binop!(Mul, mul, *);
lanes_binop!(Div, div, /);

impl<T: Real + Pack<Scalar = T>, const L: usize> Neg for Lanes<T, L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Lanes(self.0.map(|x| -x))
    }
}

impl<T: Real + Pack<Scalar = T, Mask = bool>, const L: usize> Pack for Lanes<T, L> {
    type Scalar = T;
    type Mask = [bool; L];
    const LANES: usize = L;
    #[inline(always)]
    fn splat(x: T) -> Self {
        Lanes([x; L])
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> T) -> Self {
        Lanes(std::array::from_fn(f))
    }
    #[inline(always)]
    fn lane(self, l: usize) -> T {
        self.0[l]
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        Lanes(std::array::from_fn(|l| {
            Pack::mul_add(self.0[l], a.0[l], b.0[l])
        }))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Lanes(self.0.map(Pack::abs))
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Lanes(std::array::from_fn(|l| Pack::min(self.0[l], o.0[l])))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Lanes(std::array::from_fn(|l| Pack::max(self.0[l], o.0[l])))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> [bool; L] {
        std::array::from_fn(|l| self.0[l] < o.0[l])
    }
    #[inline(always)]
    fn select(mask: [bool; L], a: Self, b: Self) -> Self {
        Lanes(std::array::from_fn(
            |l| if mask[l] { a.0[l] } else { b.0[l] },
        ))
    }
    #[inline(always)]
    fn any(mask: [bool; L]) -> bool {
        mask.iter().any(|&m| m)
    }
    #[inline(always)]
    fn pow2_of_rounded(self) -> Self {
        Lanes(self.0.map(Pack::pow2_of_rounded))
    }
    #[inline(always)]
    fn copy_sign(self, sign: Self) -> Self {
        Lanes(std::array::from_fn(|l| self.0[l].copy_sign(sign.0[l])))
    }
}

/// Two packs side by side: twice the lanes, and two independent dependency chains.
#[derive(Clone, Copy, Debug)]
pub struct Two<P>(pub P, pub P);

macro_rules! two_binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<P: Pack> $tr for Two<P> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                Two(self.0 $op o.0, self.1 $op o.1)
            }
        }
    };
}
two_binop!(Add, add, +);
two_binop!(Sub, sub, -);
two_binop!(Mul, mul, *);
two_binop!(Div, div, /);

impl<P: Pack> Neg for Two<P> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Two(-self.0, -self.1)
    }
}

impl<P: Pack> Pack for Two<P> {
    type Scalar = P::Scalar;
    type Mask = (P::Mask, P::Mask);
    const LANES: usize = 2 * P::LANES;
    #[inline(always)]
    fn splat(x: P::Scalar) -> Self {
        Two(P::splat(x), P::splat(x))
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> P::Scalar) -> Self {
        let a = P::from_fn(&mut f);
        Two(a, P::from_fn(|l| f(l + P::LANES)))
    }
    #[inline(always)]
    fn lane(self, l: usize) -> P::Scalar {
        if l < P::LANES {
            self.0.lane(l)
        } else {
            self.1.lane(l - P::LANES)
        }
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        Two(self.0.mul_add(a.0, b.0), self.1.mul_add(a.1, b.1))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Two(self.0.abs(), self.1.abs())
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Two(self.0.min(o.0), self.1.min(o.1))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Two(self.0.max(o.0), self.1.max(o.1))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self::Mask {
        (self.0.lt(o.0), self.1.lt(o.1))
    }
    #[inline(always)]
    fn select(m: Self::Mask, a: Self, b: Self) -> Self {
        Two(P::select(m.0, a.0, b.0), P::select(m.1, a.1, b.1))
    }
    #[inline(always)]
    fn any(m: Self::Mask) -> bool {
        P::any(m.0) || P::any(m.1)
    }
    #[inline(always)]
    fn pow2_of_rounded(self) -> Self {
        Two(self.0.pow2_of_rounded(), self.1.pow2_of_rounded())
    }
    #[inline(always)]
    fn copy_sign(self, sign: Self) -> Self {
        Two(self.0.copy_sign(sign.0), self.1.copy_sign(sign.1))
    }
    #[inline(always)]
    fn round_split(self) -> (Self, Self) {
        let (a, b) = (self.0.round_split(), self.1.round_split());
        (Two(a.0, b.0), Two(a.1, b.1))
    }
    #[inline(always)]
    fn scale(self, n: Self) -> Self {
        Two(self.0.scale(n.0), self.1.scale(n.1))
    }
}

// The library's unit tests run the CPU evaluator's fallback blocks only (eval/cpu.rs), so there
// the register packs go unused.
#[cfg(target_arch = "x86_64")]
#[cfg_attr(test, allow(unused_imports))]
pub(crate) use x86::{F32x16, F32x8, F64x4, F64x8};

/// AVX2+FMA and AVX-512 registers.
///
/// Safety: these types call `core::arch` intrinsics in safe methods. A value of them may only be
/// made (by `splat`/`from_fn`) inside code the CPU evaluator enters after checking the features
/// at run time (`eval::cpu`); the types are private to the crate for that reason.
#[cfg(target_arch = "x86_64")]
#[cfg_attr(test, allow(dead_code))]
mod x86 {
    use super::Pack;
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    macro_rules! vector_pack {
        (
            $name:ident, $reg:ty, $t:ty, $lanes:expr, mask $mask:ty,
            add $add:ident, sub $sub:ident, mul $mul:ident, div $div:ident,
            fma $fma:ident, min $min:ident, max $max:ident, splat $splat:ident,
            neg |$na:ident| $neg:expr, abs |$aa:ident| $abs:expr,
            lt |$la:ident, $lb:ident| $lt:expr, select |$sm:ident, $sa:ident, $sb:ident| $select:expr,
            any |$ym:ident| $any:expr, pow2 |$pa:ident| $pow2:expr,
            copy_sign |$ca:ident, $cs:ident| $copy_sign:expr, split |$ra:ident| $split:expr
            $(, scale |$xa:ident, $xn:ident| $scale:expr)?
        ) => {
            #[derive(Clone, Copy, Debug)]
            pub struct $name($reg);

            impl Add for $name {
                type Output = Self;
                #[inline(always)]
                fn add(self, o: Self) -> Self {
                    // SAFETY: the type exists only where the CPU has the feature (module doc).
                    $name(unsafe { $add(self.0, o.0) })
                }
            }
            impl Sub for $name {
                type Output = Self;
                #[inline(always)]
                fn sub(self, o: Self) -> Self {
                    // SAFETY: as above.
                    $name(unsafe { $sub(self.0, o.0) })
                }
            }
            impl Mul for $name {
                type Output = Self;
                #[inline(always)]
                fn mul(self, o: Self) -> Self {
                    // SAFETY: as above.
                    $name(unsafe { $mul(self.0, o.0) })
                }
            }
            impl Div for $name {
                type Output = Self;
                #[inline(always)]
                fn div(self, o: Self) -> Self {
                    // SAFETY: as above.
                    $name(unsafe { $div(self.0, o.0) })
                }
            }
            impl Neg for $name {
                type Output = Self;
                #[inline(always)]
                fn neg(self) -> Self {
                    let $na = self.0;
                    $name($neg)
                }
            }
            impl Pack for $name {
                type Scalar = $t;
                type Mask = $mask;
                const LANES: usize = $lanes;
                #[inline(always)]
                fn splat(x: $t) -> Self {
                    // SAFETY: as above.
                    $name(unsafe { $splat(x) })
                }
                #[inline(always)]
                fn from_fn(mut f: impl FnMut(usize) -> $t) -> Self {
                    let mut a = [0.0; $lanes];
                    for (l, x) in a.iter_mut().enumerate() {
                        *x = f(l);
                    }
                    // SAFETY: same size, and every bit pattern is a valid register.
                    $name(unsafe { std::mem::transmute::<[$t; $lanes], $reg>(a) })
                }
                #[inline(always)]
                fn lane(self, l: usize) -> $t {
                    // SAFETY: same size.
                    let a = unsafe { std::mem::transmute::<$reg, [$t; $lanes]>(self.0) };
                    a[l]
                }
                #[inline(always)]
                fn mul_add(self, a: Self, b: Self) -> Self {
                    // SAFETY: as above.
                    $name(unsafe { $fma(self.0, a.0, b.0) })
                }
                #[inline(always)]
                fn abs(self) -> Self {
                    let $aa = self.0;
                    $name($abs)
                }
                #[inline(always)]
                fn min(self, o: Self) -> Self {
                    // SAFETY: as above.
                    $name(unsafe { $min(self.0, o.0) })
                }
                #[inline(always)]
                fn max(self, o: Self) -> Self {
                    // SAFETY: as above.
                    $name(unsafe { $max(self.0, o.0) })
                }
                #[inline(always)]
                fn lt(self, o: Self) -> $mask {
                    let ($la, $lb) = (self.0, o.0);
                    $lt
                }
                #[inline(always)]
                fn select(m: $mask, a: Self, b: Self) -> Self {
                    let ($sm, $sa, $sb) = (m, a.0, b.0);
                    $name($select)
                }
                #[inline(always)]
                fn any(m: $mask) -> bool {
                    let $ym = m;
                    $any
                }
                #[inline(always)]
                fn pow2_of_rounded(self) -> Self {
                    let $pa = self.0;
                    $name($pow2)
                }
                #[inline(always)]
                fn copy_sign(self, sign: Self) -> Self {
                    let ($ca, $cs) = (self.0, sign.0);
                    $name($copy_sign)
                }
                #[inline(always)]
                fn round_split(self) -> (Self, Self) {
                    let $ra = self.0;
                    let (n, f) = $split;
                    ($name(n), $name(f))
                }
                $(
                #[inline(always)]
                fn scale(self, n: Self) -> Self {
                    let ($xa, $xn) = (self.0, n.0);
                    $name($scale)
                }
                )?
            }
        };
    }

    // SAFETY (all the expressions below): the intrinsics need the feature the type exists under.
    vector_pack!(
        F32x8, __m256, f32, 8, mask __m256,
        add _mm256_add_ps, sub _mm256_sub_ps, mul _mm256_mul_ps, div _mm256_div_ps,
        fma _mm256_fmadd_ps, min _mm256_min_ps, max _mm256_max_ps, splat _mm256_set1_ps,
        neg |a| unsafe { _mm256_xor_ps(a, _mm256_set1_ps(-0.0)) },
        abs |a| unsafe { _mm256_andnot_ps(_mm256_set1_ps(-0.0), a) },
        lt |a, b| unsafe { _mm256_cmp_ps::<_CMP_LT_OQ>(a, b) },
        select |m, a, b| unsafe { _mm256_blendv_ps(b, a, m) },
        any |m| unsafe { _mm256_movemask_ps(m) != 0 },
        pow2 |a| unsafe {
            let bits = _mm256_add_epi32(_mm256_castps_si256(a), _mm256_set1_epi32(127));
            _mm256_castsi256_ps(_mm256_slli_epi32::<23>(bits))
        },
        copy_sign |a, s| unsafe {
            let sign = _mm256_set1_ps(-0.0);
            _mm256_or_ps(_mm256_andnot_ps(sign, a), _mm256_and_ps(sign, s))
        },
        split |a| unsafe {
            let n = _mm256_round_ps::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(a);
            (n, _mm256_sub_ps(a, n))
        }
    );
    vector_pack!(
        F64x4, __m256d, f64, 4, mask __m256d,
        add _mm256_add_pd, sub _mm256_sub_pd, mul _mm256_mul_pd, div _mm256_div_pd,
        fma _mm256_fmadd_pd, min _mm256_min_pd, max _mm256_max_pd, splat _mm256_set1_pd,
        neg |a| unsafe { _mm256_xor_pd(a, _mm256_set1_pd(-0.0)) },
        abs |a| unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), a) },
        lt |a, b| unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(a, b) },
        select |m, a, b| unsafe { _mm256_blendv_pd(b, a, m) },
        any |m| unsafe { _mm256_movemask_pd(m) != 0 },
        pow2 |a| unsafe {
            let bits = _mm256_add_epi64(_mm256_castpd_si256(a), _mm256_set1_epi64x(1023));
            _mm256_castsi256_pd(_mm256_slli_epi64::<52>(bits))
        },
        copy_sign |a, s| unsafe {
            let sign = _mm256_set1_pd(-0.0);
            _mm256_or_pd(_mm256_andnot_pd(sign, a), _mm256_and_pd(sign, s))
        },
        split |a| unsafe {
            let n = _mm256_round_pd::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(a);
            (n, _mm256_sub_pd(a, n))
        }
    );
    vector_pack!(
        F32x16, __m512, f32, 16, mask __mmask16,
        add _mm512_add_ps, sub _mm512_sub_ps, mul _mm512_mul_ps, div _mm512_div_ps,
        fma _mm512_fmadd_ps, min _mm512_min_ps, max _mm512_max_ps, splat _mm512_set1_ps,
        neg |a| unsafe {
            let sign = _mm512_set1_epi32(i32::MIN);
            _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(a), sign))
        },
        abs |a| unsafe { _mm512_abs_ps(a) },
        lt |a, b| unsafe { _mm512_cmp_ps_mask::<_CMP_LT_OQ>(a, b) },
        select |m, a, b| unsafe { _mm512_mask_blend_ps(m, b, a) },
        any |m| m != 0,
        pow2 |a| unsafe {
            let bits = _mm512_add_epi32(_mm512_castps_si512(a), _mm512_set1_epi32(127));
            _mm512_castsi512_ps(_mm512_slli_epi32::<23>(bits))
        },
        // Bitwise select, the sign bit from `s` (truth table 0xD8: C ? B : A).
        copy_sign |a, s| unsafe {
            let (a, s) = (_mm512_castps_si512(a), _mm512_castps_si512(s));
            let sign = _mm512_set1_epi32(i32::MIN);
            _mm512_castsi512_ps(_mm512_ternarylogic_epi32::<0xD8>(a, s, sign))
        },
        // The reduced argument a - round(a) in one instruction (AVX512DQ), n from it exactly.
        split |a| unsafe {
            let f = _mm512_reduce_ps::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(a);
            (_mm512_sub_ps(a, f), f)
        },
        scale |a, n| unsafe { _mm512_scalef_ps(a, n) }
    );
    vector_pack!(
        F64x8, __m512d, f64, 8, mask __mmask8,
        add _mm512_add_pd, sub _mm512_sub_pd, mul _mm512_mul_pd, div _mm512_div_pd,
        fma _mm512_fmadd_pd, min _mm512_min_pd, max _mm512_max_pd, splat _mm512_set1_pd,
        neg |a| unsafe {
            let sign = _mm512_set1_epi64(i64::MIN);
            _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(a), sign))
        },
        abs |a| unsafe { _mm512_abs_pd(a) },
        lt |a, b| unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(a, b) },
        select |m, a, b| unsafe { _mm512_mask_blend_pd(m, b, a) },
        any |m| m != 0,
        pow2 |a| unsafe {
            let bits = _mm512_add_epi64(_mm512_castpd_si512(a), _mm512_set1_epi64(1023));
            _mm512_castsi512_pd(_mm512_slli_epi64::<52>(bits))
        },
        copy_sign |a, s| unsafe {
            let (a, s) = (_mm512_castpd_si512(a), _mm512_castpd_si512(s));
            let sign = _mm512_set1_epi64(i64::MIN);
            _mm512_castsi512_pd(_mm512_ternarylogic_epi64::<0xD8>(a, s, sign))
        },
        // The reduced argument a - round(a) in one instruction (AVX512DQ), n from it exactly.
        split |a| unsafe {
            let f = _mm512_reduce_pd::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(a);
            (_mm512_sub_pd(a, f), f)
        },
        scale |a, n| unsafe { _mm512_scalef_pd(a, n) }
    );
}
