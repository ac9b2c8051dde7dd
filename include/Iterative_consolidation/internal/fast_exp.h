// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// exp(x) written out so that a loop over an array of arguments auto-vectorises (GCC -O3, SSE2 and
// up, without -ffast-math: CGAL's targets add -frounding-math, and std::exp is an opaque libm call
// that no compiler vectorises under those flags). The WLOP sums evaluate their Gaussian weights
// theta(r) = exp(c r^2) on buffers of in-ball squared distances through scaled_exp_array().
//
// Method (Cody and Waite, "Software Manual for the Elementary Functions", 1980, ch. 6; the same
// reduction as fdlibm's e_exp.c):
//   x = k ln2 + r,  k = nearest integer to x / ln2,  |r| <= ln2 / 2
//   r = (x - k ln2_hi) - k ln2_lo, with ln2_hi holding the leading 32 bits of ln2 (so k ln2_hi is
//       exact for |k| < 2^21) and ln2_lo the next 53 bits: r carries ~85 bits of ln2
//   exp(r) = sum_{n=0}^{13} r^n / n! (Taylor, Horner; truncation |r|^14 / 14! < 4.2e-18 relative,
//            far below half an ulp, so the error is the rounding of Horner's scheme)
//   exp(x) = 2^k exp(r), 2^k built from its exponent bits (k + 1023) << 52.
// k is rounded with the 1.5 * 2^52 shifter: x / ln2 + shifter rounds to an integer (the default
// round-to-nearest mode, which -frounding-math does not change at run time), whose low mantissa
// bits hold k in two's complement; subtracting the shifter back gives k as a double. (x / ln2 is
// rounded first, so near a half-integer k may be the other neighbour and |r| exceed ln2 / 2 by an
// ulp or so; the Taylor bound above holds with a wide margin.)
//
// Accuracy (test_wlop.cpp, 1e7 points of [-4, 0], 1e6 of [-16, 0] and of [-708, 0]): at most
// 1 ulp from glibc's std::exp, relative error 2.22e-16; against a long double reference, 0.96 ulp
// (std::exp: 0.51). Monotone on those sweeps and across the reduction boundaries. It is a pure
// function of x (no tables, no state): every thread, and the vector and scalar iterations of one
// loop, compute the same bits. (With -ffp-contract=fast and an FMA target GCC may fuse the Horner
// steps; that changes the bits from a non-FMA build, not between threads.)
#ifndef ICON_INTERNAL_FAST_EXP_H
#define ICON_INTERNAL_FAST_EXP_H

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace ICon {
namespace internal {

/// Domain of fast_exp: exp is normal and finite on it (exp(-708.39) = DBL_MIN, exp(709.78) = DBL_MAX).
/// The WLOP weights use x = c r^2 in [-4 (1 + 2^-50), 0] (see wlop_engine.h).
constexpr double fast_exp_min_argument = -708.0;
constexpr double fast_exp_max_argument = 709.0;
/// Maximum error against std::exp (glibc), in units in the last place of std::exp's result, that
/// test_wlop.cpp checks over [-4, 0], [-16, 0] and [fast_exp_min_argument, 0] (measured: 1).
constexpr double fast_exp_max_ulp = 1.0;

/// exp(x) within fast_exp_max_ulp ulp, exactly 1 at x = 0 (k = 0, r = 0).
/// Precondition: x in [fast_exp_min_argument, fast_exp_max_argument] (outside, the exponent bits
/// wrap: garbage). The range is not clamped: any comparison, even a select, keeps GCC from
/// vectorising the loop under the default -ftrapping-math (a compare may raise FE_INVALID).
inline double fast_exp(double x) {
  constexpr double log2e = 1.4426950408889634074;        // 1 / ln2
  constexpr double ln2_hi = 6.93147180369123816490e-01;  // fdlibm: 0x3FE62E42FEE00000
  constexpr double ln2_lo = 1.90821492927058770002e-10;  // fdlibm: 0x3DEA39EF35793C76
  constexpr double shifter = 6755399441055744.0;         // 1.5 * 2^52
  constexpr std::uint64_t shifter_bits = 0x4338000000000000ull;
  // 1/n!, n = 2..13 (correctly rounded).
  constexpr double c2 = 0.5, c3 = 1.6666666666666666574e-01, c4 = 4.1666666666666664354e-02,
                   c5 = 8.3333333333333332177e-03, c6 = 1.3888888888888889419e-03, c7 = 1.9841269841269841253e-04,
                   c8 = 2.4801587301587301566e-05, c9 = 2.7557319223985892511e-06, c10 = 2.7557319223985888276e-07,
                   c11 = 2.5052108385441720224e-08, c12 = 2.0876756987868100187e-09, c13 = 1.6059043836821613341e-10;

  const double t = x * log2e + shifter;  // rounds x / ln2 to the nearest integer k
  const double k = t - shifter;          // exact
  const double r = (x - k * ln2_hi) - k * ln2_lo;
  double p = c13;
  p = p * r + c12;
  p = p * r + c11;
  p = p * r + c10;
  p = p * r + c9;
  p = p * r + c8;
  p = p * r + c7;
  p = p * r + c6;
  p = p * r + c5;
  p = p * r + c4;
  p = p * r + c3;
  p = p * r + c2;
  const double e_r = 1.0 + (r + (r * r) * p);  // the small part last: 1 + (r + r^2 p)
  std::uint64_t t_bits;
  std::memcpy(&t_bits, &t, sizeof t);
  // t_bits - shifter_bits = k (two's complement); exponent field of 2^k is k + 1023.
  const std::uint64_t scale_bits = (t_bits - shifter_bits + 1023u) << 52;
  double scale;
  std::memcpy(&scale, &scale_bits, sizeof scale);
  return e_r * scale;
}

/// out[i] = fast_exp(c * x[i]) for i in [0, n) (same precondition on c * x[i]). `out` may alias
/// `x`. Vectorises (GCC -O3: 2 lanes with SSE2, 4 with AVX2).
inline void scaled_exp_array(const double* x, double c, double* out, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) out[i] = fast_exp(c * x[i]);
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_FAST_EXP_H
