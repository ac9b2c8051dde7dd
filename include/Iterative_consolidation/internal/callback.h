// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The progress / cancel `callback` shared by long operators (DESIGN.md section 4): a
// `std::function<bool(double)>` given through the CGAL named parameter `callback`, called with a
// progress in [0, 1]; returning false asks the operator to stop. Operators call it from the
// calling thread only, between stages or iterations, never from inside a parallel loop, so user
// callbacks need not be thread-safe.
#ifndef ICON_INTERNAL_CALLBACK_H
#define ICON_INTERNAL_CALLBACK_H

#include <Iterative_consolidation/named_parameters.h>

#include <algorithm>
#include <functional>

namespace ICon {
namespace internal {

class Progress {
public:
  /// Reads `callback` from `np` (absent: progress is not reported and nothing cancels).
  template <typename NamedParameters>
  explicit Progress(const NamedParameters& np)
      : callback_(parameters::choose_parameter(parameters::get_parameter(np, CGAL::internal_np::callback),
                                               std::function<bool(double)>())) {}

  /// A sub-range [begin, end] of the overall progress, for an operator that calls another.
  Progress(const Progress& parent, double begin, double end)
      : callback_(parent.callback_), begin_(parent.map(begin)), end_(parent.map(end)) {}

  /// Reports `fraction` (clamped to [0, 1]) of this operator's work; returns true to go on.
  /// Once the callback has returned false, every later call returns false without calling it.
  bool report(double fraction) {
    if (cancelled_) return false;
    if (!callback_) return true;
    if (!callback_(map(std::clamp(fraction, 0.0, 1.0)))) cancelled_ = true;
    return !cancelled_;
  }

  bool cancelled() const { return cancelled_; }

private:
  double map(double f) const { return begin_ + (end_ - begin_) * f; }

  std::function<bool(double)> callback_;
  double begin_ = 0.0, end_ = 1.0;
  bool cancelled_ = false;
};

} // namespace internal
} // namespace ICon

#endif // ICON_INTERNAL_CALLBACK_H
