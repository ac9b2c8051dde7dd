// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Input checks shared by the APSS operators (apss_project, apss_repulse, fit_algebraic_sphere):
// the oriented normals every APSS fit needs, read and refused when missing, zero or non-finite.
#ifndef ICON_INTERNAL_APSS_INPUT_H
#define ICON_INTERNAL_APSS_INPUT_H

#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/Point_set_3.h>

#include <string>
#include <type_traits>

namespace ICon {
namespace internal {

/// True unless `range` is a CGAL::Point_set_3 without a normal property (its normal map is then
/// an invalid property map that must not be read).
template <class Range>
bool range_carries_normals(const Range&) { return true; }
template <class P, class V>
bool range_carries_normals(const CGAL::Point_set_3<P, V>& ps) { return ps.has_normal_map(); }

/// Reads the normals of `access` into `out` and checks them: the range must carry normals (a
/// Point_set_3 without a normal property gives Invalid_input unless `normal_map` is given), each
/// must be finite and non-zero.
template <class Access, class NamedParameters>
void read_apss_normals(const char* fn, const Access& access, const NamedParameters&, Vec3_array& out) {
  constexpr bool given = !parameters::is_default_parameter<NamedParameters, CGAL::internal_np::normal_t>::value;
  if (!given)
    require(range_carries_normals(access.range), fn,
            "the point set has no normal property: APSS needs oriented normals (add a normal map or give normal_map)");
  access.read_normals(out);
  check_finite(fn, out, "normal");
  for (std::size_t i = 0; i < out.size(); ++i)
    require(out[i].squaredNorm() > 0.0, fn, "normal " + std::to_string(i) + " is zero: APSS needs oriented normals");
}

} // namespace internal
} // namespace ICon

#endif // ICON_INTERNAL_APSS_INPUT_H
