//! The arithmetic the contact law is written in: one f64 (a pair alone) or four in a 256-bit
//! AVX register (four pairs at once). Both take the IEEE-rounded result of each operation
//! (add, sub, mul, div, sqrt are correctly rounded in either form, and nothing is fused), and
//! the law's branches are selections, so a pair gets the same bits in either form and whatever
//! its neighbours in a batch: a build without AVX evaluates pairs one at a time, and the
//! tests compare the two.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A number of the law, per lane.
pub trait Lane:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Per-lane truth value of a comparison.
    type Mask: Copy;
    /// `x` in every lane.
    fn splat(x: f64) -> Self;
    /// √x (correctly rounded).
    fn sqrt(self) -> Self;
    /// x where x > 0, else +0 (so NaN and −0 give +0). `f64::max(x, 0.0)`, which the law used
    /// before, agrees except perhaps at x = −0, which the law never meets: it takes this of
    /// F_n = k_n δ^{3/2} − η_n δ^{1/4} v_n, a difference is −0 only as (−0) − (+0), and
    /// k_n δ^{3/2} is never −0 (k_n > 0, and δ = (R_i + R_j) − r is +0 at worst).
    fn max_zero(self) -> Self;
    /// x > y (false where either is NaN).
    fn gt(self, y: Self) -> Self::Mask;
    /// x < y (false where either is NaN).
    fn lt(self, y: Self) -> Self::Mask;
    /// Per lane: `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
}

impl Lane for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn max_zero(self) -> Self {
        // As the AVX form: +0 for NaN and for either zero, else x.
        if self > 0.0 {
            self
        } else {
            0.0
        }
    }
    #[inline(always)]
    fn gt(self, y: Self) -> bool {
        self > y
    }
    #[inline(always)]
    fn lt(self, y: Self) -> bool {
        self < y
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
}

#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
pub use avx::F64x4;

#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
mod avx {
    use super::Lane;
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    /// Four f64 in one AVX register (in builds for CPUs with AVX only).
    #[derive(Clone, Copy, Debug)]
    pub struct F64x4(pub __m256d);

    impl F64x4 {
        /// The lanes `[x[0], x[1], x[2], x[3]]`.
        #[inline(always)]
        pub fn from_array(x: [f64; 4]) -> Self {
            // SAFETY: the build targets CPUs with AVX (the module's cfg).
            F64x4(unsafe { _mm256_set_pd(x[3], x[2], x[1], x[0]) })
        }
        /// Lane l is `f(l)`: four pairs' values gathered into one register.
        #[inline(always)]
        pub fn gather(f: impl Fn(usize) -> f64) -> Self {
            Self::from_array([f(0), f(1), f(2), f(3)])
        }
        /// Component c of lane l is `f(c, l)`: four pairs' vectors gathered by component.
        #[inline(always)]
        pub fn gather3(f: impl Fn(usize, usize) -> f64) -> [Self; 3] {
            [0, 1, 2].map(|c| Self::gather(|l| f(c, l)))
        }
        /// The four lanes.
        #[inline(always)]
        pub fn to_array(self) -> [f64; 4] {
            let mut out = [0.0; 4];
            // SAFETY: as above; `out` holds four f64.
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
    }

    macro_rules! binary {
        ($trait:ident, $method:ident, $intrinsic:ident) => {
            impl $trait for F64x4 {
                type Output = F64x4;
                #[inline(always)]
                fn $method(self, o: F64x4) -> F64x4 {
                    // SAFETY: as in `from_array`.
                    F64x4(unsafe { $intrinsic(self.0, o.0) })
                }
            }
        };
    }
    binary!(Add, add, _mm256_add_pd);
    binary!(Sub, sub, _mm256_sub_pd);
    binary!(Mul, mul, _mm256_mul_pd);
    binary!(Div, div, _mm256_div_pd);

    impl Neg for F64x4 {
        type Output = F64x4;
        #[inline(always)]
        fn neg(self) -> F64x4 {
            // The sign bit flipped, as scalar negation does.
            // SAFETY: as in `from_array`.
            F64x4(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
        }
    }

    impl Lane for F64x4 {
        type Mask = __m256d;
        #[inline(always)]
        fn splat(x: f64) -> Self {
            // SAFETY: as in `from_array`.
            F64x4(unsafe { _mm256_set1_pd(x) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            // SAFETY: as in `from_array`.
            F64x4(unsafe { _mm256_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn max_zero(self) -> Self {
            let zero = Self::splat(0.0);
            Self::select(self.gt(zero), self, zero)
        }
        #[inline(always)]
        fn gt(self, y: Self) -> __m256d {
            // SAFETY: as in `from_array`.
            unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, y.0) }
        }
        #[inline(always)]
        fn lt(self, y: Self) -> __m256d {
            // SAFETY: as in `from_array`.
            unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, y.0) }
        }
        #[inline(always)]
        fn select(m: __m256d, a: Self, b: Self) -> Self {
            // SAFETY: as in `from_array`.
            F64x4(unsafe { _mm256_blendv_pd(b.0, a.0, m) })
        }
    }
}

#[cfg(all(test, target_arch = "x86_64", target_feature = "avx"))]
mod tests {
    use super::*;

    /// The edge values of each operation: zeros of both signs, NaN, infinities, subnormals
    /// (bit for bit, except that a NaN need only be a NaN: its payload is not compared).
    #[test]
    fn four_lanes_round_and_compare_as_one() {
        let edge = [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE / 4.0,
            -1.5,
            2.0e-300,
            3.0,
            1.0 / 3.0,
            -7.25e12,
            f64::MAX,
        ];
        let bits = |x: f64| x.to_bits();
        for &a in &edge {
            for &b in &edge {
                let (fa, fb) = (F64x4::splat(a), F64x4::splat(b));
                let lane0 = |v: F64x4| v.to_array()[0];
                let same = |v: F64x4, s: f64| {
                    let x = lane0(v);
                    assert!(
                        bits(x) == bits(s) || (x.is_nan() && s.is_nan()),
                        "{a} {b}: {x} vs {s}"
                    );
                };
                same(fa + fb, a + b);
                same(fa - fb, a - b);
                same(fa * fb, a * b);
                same(fa / fb, a / b);
                same(-fa, -a);
                same(fa.sqrt(), a.sqrt());
                same(fa.max_zero(), a.max_zero());
                same(F64x4::select(fa.gt(fb), fa, fb), f64::select(a.gt(b), a, b));
                same(F64x4::select(fa.lt(fb), fa, fb), f64::select(a.lt(b), a, b));
            }
        }
    }
}
