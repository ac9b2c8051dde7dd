// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
#ifndef ICON_EXCEPTIONS_H
#define ICON_EXCEPTIONS_H

#include <stdexcept>
#include <string>

namespace ICon {

/// \ingroup PkgIconRef
/// Thrown when the data given to a function cannot be processed: an empty range, fewer points than
/// the operator needs, a NaN or infinite coordinate, a degenerate (zero-extent, collinear or
/// coincident) point set, or a parameter outside its documented range.
/// It is always thrown *before* anything is modified, so the caller's data is left as it was.
/// `what()` names the function and the problem, e.g.
/// `"ICon::wlop_simplify_and_regularize: point 17 has a non-finite coordinate"`.
class Invalid_input : public std::invalid_argument {
 public:
  explicit Invalid_input(const std::string& message) : std::invalid_argument(message) {}
};

/// \ingroup PkgIconRef
/// Thrown by the point-set readers and writers when a file cannot be opened, is empty, or is not
/// a well-formed file of the format named by its extension. Nothing is written on failure.
class Io_error : public std::runtime_error {
 public:
  explicit Io_error(const std::string& message) : std::runtime_error(message) {}
};

/// \ingroup PkgIconRef
/// Thrown by a long operator when its `callback` returned `false` (a cancel). Every operator that
/// takes a `callback` throws it the same way, and only after restoring what it had started to
/// change: the caller's data is left exactly as it was before the call. `what()` names the function,
/// e.g. `"ICon::orient_normals: cancelled by the callback"`.
class Operation_cancelled : public std::runtime_error {
 public:
  explicit Operation_cancelled(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace ICon

#endif  // ICON_EXCEPTIONS_H
