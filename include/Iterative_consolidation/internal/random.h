// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Seeded randomness with results that are the same on every platform: std::mt19937_64 is fully
// specified by the standard, but the std:: distributions are not, so the few draws the operators
// need are written here.
#ifndef ICON_INTERNAL_RANDOM_H
#define ICON_INTERNAL_RANDOM_H

#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/named_parameters.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <vector>

namespace ICon {
namespace internal {

/// Seed used when the caller gives no `random_seed`: fixed, so that runs are reproducible.
constexpr unsigned int default_random_seed = 20120901u;  // CG&A 2012, the framework's paper

/// The package's random engine.
class Random {
 public:
  explicit Random(std::uint64_t seed = default_random_seed) : engine_(seed) {}

  /// Uniform integer in [0, n), n > 0, by rejection (no modulo bias).
  std::uint64_t uniform_index(std::uint64_t n) {
    const std::uint64_t limit =
        std::numeric_limits<std::uint64_t>::max() - std::numeric_limits<std::uint64_t>::max() % n;
    std::uint64_t r;
    do r = engine_();
    while (r >= limit);
    return r % n;
  }

  /// Uniform double in [0, 1) from the 53 high bits.
  double uniform01() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

  std::mt19937_64& engine() { return engine_; }

 private:
  std::mt19937_64 engine_;
};

/// The seed read from the `random_seed` named parameter (default: default_random_seed).
template <typename NamedParameters>
std::uint64_t random_seed(const NamedParameters& np) {
  return static_cast<std::uint64_t>(
      parameters::choose_parameter(parameters::get_parameter(np, CGAL::internal_np::random_seed), default_random_seed));
}

/// `m` distinct indices drawn uniformly from [0, n), returned in increasing order (a stable
/// order keeps later stages independent of the draw's internal order). Partial Fisher-Yates.
inline std::vector<std::size_t> random_subset(std::size_t n, std::size_t m, Random& rng) {
  m = std::min(m, n);
  std::vector<std::size_t> perm(n);
  std::iota(perm.begin(), perm.end(), std::size_t(0));
  for (std::size_t i = 0; i < m; ++i) std::swap(perm[i], perm[i + rng.uniform_index(n - i)]);
  perm.resize(m);
  std::sort(perm.begin(), perm.end());
  return perm;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_RANDOM_H
