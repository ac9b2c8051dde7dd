// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The internal working types. Operators copy the user's points (through the property maps) into
// contiguous arrays of Vec3 in a local frame centred on the data (DESIGN.md section 5), run there,
// and write results back through the property maps.
#ifndef ICON_INTERNAL_TYPES_H
#define ICON_INTERNAL_TYPES_H

#include <Iterative_consolidation/internal/memory.h>

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace ICon {
namespace internal {

using Vec3 = Eigen::Vector3d;
using Index = std::uint32_t;     ///< point index in the internal arrays (< 4e9 points)
using Vec3_array = Array<Vec3>;  ///< large arrays: huge-page backed (memory.h)

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_TYPES_H
