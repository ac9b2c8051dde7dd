// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The set-up every operator does, once (doc/Iterative_consolidation/extending.md): read the points
// (and normals) through the property maps, validate them, and move them into a local frame centred
// on the data. Nothing of the caller's data is modified here, so an operator that throws during
// set-up leaves it unchanged.
#ifndef ICON_INTERNAL_OPERATOR_INPUT_H
#define ICON_INTERNAL_OPERATOR_INPUT_H

#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/spatial_order.h>
#include <Iterative_consolidation/internal/types.h>
#include <Iterative_consolidation/internal/validation.h>

#include <cstddef>
#include <string>

namespace ICon {
namespace internal {

/// What an operator does with the normals of its input.
enum class Normal_use {
  NONE,          ///< not read
  IF_AVAILABLE,  ///< read and validated when the range has them (has_normals()), else none
  REQUIRED       ///< must be there: Invalid_input when a Point_set_3 has no normal property
};

/// An operator's input in local coordinates.
struct Operator_input {
  Local_frame frame;   ///< world = local + frame.origin
  Vec3_array points;   ///< local coordinates, in range order
  Vec3_array normals;  ///< unit normals in range order; empty when not read
  bool has_normals() const { return !normals.empty(); }
};

/// Checks that every normal is finite and non-zero and makes it unit length. An all-zero normal set
/// gets its own message: that is what reading a file without normals into a normal map gives.
inline void validate_and_normalize_normals(const char* fn, Vec3_array& normals, const char* what = "normal") {
  check_finite(fn, normals, what);
  std::size_t zeros = 0, first_zero = 0;
  for (std::size_t i = 0; i < normals.size(); ++i)
    if (!(normals[i].squaredNorm() > 0.0)) {
      if (zeros++ == 0) first_zero = i;
    }
  if (zeros == normals.size() && !normals.empty())
    throw_invalid(fn, std::string("every ") + what +
                          " is zero (points read from a file without normals?): estimate normals first, or "
                          "give no normal_map");
  if (zeros > 0)
    throw_invalid(fn, std::string(what) + " " + std::to_string(first_zero) + " is zero (" + std::to_string(zeros) +
                          " zero " + what + "s in all)");
  for (Vec3& n : normals) {
    // Scale first so that huge or tiny (but finite, non-zero) vectors normalise without overflow.
    const double m = n.cwiseAbs().maxCoeff();
    n /= m;
    n.normalize();
  }
}

/// Reads and validates the input of operator `fn` through `access` (internal/point_range.h):
/// check_points() with `req`, then the normals per `normals`, then the local frame. Throws
/// ICon::Invalid_input naming `fn` and the first problem.
template <typename Access>
Operator_input read_operator_input(const char* fn, const Access& access, const Input_requirements& req,
                                   Normal_use normals) {
  Operator_input in;
  access.read_points(in.points);
  check_points(fn, in.points, req);
  if constexpr (Access::may_have_normals()) {
    if (normals == Normal_use::REQUIRED && !access.has_normals())
      throw_invalid(fn, "needs normals, and the point set has no normal map");
    if (normals != Normal_use::NONE && access.has_normals()) {
      access.read_normals(in.normals);
      validate_and_normalize_normals(fn, in.normals);
    }
  } else {
    if (normals == Normal_use::REQUIRED) throw_invalid(fn, "needs normals: give a normal_map");
  }
  in.frame = make_local_frame(in.points);
  to_local(in.frame, in.points);
  return in;
}

/// An operator's points permuted into spatial order, with a kd-tree on them: the per-point loops
/// visit neighbours that are close in memory (speed only; results are scattered back to range order).
struct Sorted_input {
  Spatial_permutation permutation;
  Vec3_array points, normals;  // permuted copies (normals empty when the input has none)
  Kd_tree tree;

  template <typename ConcurrencyTag>
  Sorted_input(const Operator_input& in, ConcurrencyTag tag)
      : permutation(in.points, tag), points(permutation.gather(in.points)) {
    if (!in.normals.empty()) normals = permutation.gather(in.normals);
    tree.build<ConcurrencyTag>(points.data(), points.size());
  }
};

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_OPERATOR_INPUT_H
