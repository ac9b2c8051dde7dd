// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The progress / cancel `callback` shared by long operators (DESIGN.md section 4): a
// `std::function<bool(double)>` given through the CGAL named parameter `callback`, called with a
// progress in [0, 1]; returning false asks the operator to stop. Operators call it from the
// calling thread only, between stages, iterations or chunks of points, never from inside a
// parallel loop, so user callbacks need not be thread-safe. A cancelled operator leaves the
// caller's data unchanged and throws ICon::Operation_cancelled (throw_cancelled).
#ifndef ICON_INTERNAL_CALLBACK_H
#define ICON_INTERNAL_CALLBACK_H

#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/named_parameters.h>

#include <algorithm>
#include <cstddef>
#include <functional>
#include <string>

namespace ICon {
namespace internal {

class Progress {
 public:
  /// Reads `callback` from `np` (absent: progress is not reported and nothing cancels).
  template <typename NamedParameters>
  explicit Progress(const NamedParameters& np)
      : callback_(parameters::choose_parameter(parameters::get_parameter(np, CGAL::internal_np::callback),
                                               std::function<bool(double)>())) {}

  /// No callback: reports nothing, never cancels (engines called without a user callback).
  Progress() = default;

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

/// The one way operators report a cancel: ICon::Operation_cancelled naming the function. Called by
/// the public functions (never by engines, which return false so that their caller can restore
/// what it changed first).
[[noreturn]] inline void throw_cancelled(const char* function) {
  throw Operation_cancelled(std::string("ICon::") + function + ": cancelled by the callback");
}

/// Reports `fraction`; throws Operation_cancelled when the callback cancels. For public functions
/// at points where nothing of the caller's data has been changed yet.
inline void report_or_throw(Progress& progress, double fraction, const char* function) {
  if (!progress.report(fraction)) throw_cancelled(function);
}

/// Points processed between two progress reports of the per-point loops (a few milliseconds).
constexpr std::size_t progress_chunk_size = std::size_t(1) << 16;

/// Calls `f(first, last)` on consecutive chunks of [0, n) and `report(fraction done)` after each;
/// stops and returns false as soon as `report` returns false (a cancel).
template <class Report, class F>
bool for_each_chunk(std::size_t n, Report&& report, F&& f) {
  for (std::size_t first = 0; first < n; first += progress_chunk_size) {
    const std::size_t last = std::min(n, first + progress_chunk_size);
    f(first, last);
    if (!report(double(last) / double(n))) return false;
  }
  return true;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_CALLBACK_H
