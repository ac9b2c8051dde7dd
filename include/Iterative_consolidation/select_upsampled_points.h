// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Selection of the up-sampled points that fall where the input lacks samples (thesis section
// 3.4.2, erratum E9; ALGORITHMS.md 5.5 and 6.5, decision 6). Manual:
// doc/Iterative_consolidation/upsampling.md. Engine: internal::select_far_from_input
// (internal/refinement_engine.h).
#ifndef ICON_SELECT_UPSAMPLED_POINTS_H
#define ICON_SELECT_UPSAMPLED_POINTS_H

#include <Iterative_consolidation/config.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/named_parameters.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/refinement_engine.h>
#include <Iterative_consolidation/internal/spacing.h>
#include <Iterative_consolidation/internal/validation.h>

#include <CGAL/tags.h>

#include <boost/range/iterator.hpp>

#include <cmath>
#include <cstdint>
#include <iterator>
#include <string>
#include <vector>

namespace ICon {

/// \ingroup PkgIconRef
/// How select_upsampled_points() derives its radius when `selection_radius` is not given.
enum class Selection_mode {
  /// `selection_default_radius_over_spacing` (2) times the mean positive nearest-neighbour
  /// distance of the input (erratum E9; the factor was measured, see the manual).
  INPUT_SPACING,
  /// The thesis' literal h / 200 (section 3.4.2), h = 2 * `neighbor_radius` (which is then required).
  THESIS_LITERAL
};

/// Default selection radius over the input's mean nearest-neighbour spacing P_min (ALGORITHMS.md
/// 5.5, candidate 2; measured in doc/Iterative_consolidation/upsampling.md, "Selection radius").
constexpr double selection_default_radius_over_spacing = 2.0;
/// The thesis' radius h / 200 (section 3.4.2).
constexpr double selection_thesis_divisor = 200.0;

/// \ingroup PkgIconRef
/// \brief Keeps the up-sampled points that lie where `input` has no sample: an up-sampled point
/// q is kept when no input point lies closer than the selection radius and the input point
/// nearest to q is not an anchor (`point_is_constrained_map`: nothing is inserted next to the
/// anchors, ALGORITHMS.md 6.5). The others are moved to the end of `upsampled`, as
/// `CGAL::remove_outliers` does: the kept points first, both groups in their original order.
///
/// \param upsampled the up-sampled points (e.g. the output of upsample_point_set() stored in a
///        range); partitioned in place.
/// \param input the input points P (read only).
/// \param np_upsampled options of `upsampled`, all optional:
///  - `point_map`, `geom_traits`: as in CGAL.
///  - `selection_radius` (default: by `selection_mode`): the radius, positive and finite.
///  - `selection_mode` (default `Selection_mode::INPUT_SPACING`: 2 times the mean positive
///    nearest-neighbour distance of `input`, thesis Eq. 3.18 with erratum E8):
///    `Selection_mode::THESIS_LITERAL` is h / 200 with h = 2 * `neighbor_radius`.
///  - `neighbor_radius` (no default; required by `THESIS_LITERAL` only): the WLOP radius R, h = 2R.
/// \param np_input options of `input`, all optional:
///  - `point_map`: as in CGAL.
///  - `point_is_constrained_map` (default: no anchor): a readable property map whose key is the
///    input range's value type and whose value converts to `bool`: the anchors.
///
/// \returns the iterator to the first removed point (`end` when all are kept).
/// \throws ICon::Invalid_input before anything is modified when: `input` is empty or has a
/// non-finite coordinate or a zero nearest-neighbour spacing (the default radius cannot be
/// derived), an up-sampled point is not finite, `selection_radius` is not positive and finite,
/// `THESIS_LITERAL` is asked without a positive `neighbor_radius`, or both `selection_radius` and
/// `selection_mode` are given.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename UpsampledRange, typename InputRange,
          typename NamedParameters1 = parameters::Default_named_parameters,
          typename NamedParameters2 = parameters::Default_named_parameters>
typename boost::range_iterator<UpsampledRange>::type select_upsampled_points(
    UpsampledRange& upsampled, InputRange& input, const NamedParameters1& np_upsampled = parameters::default_values(),
    const NamedParameters2& np_input = parameters::default_values()) {
  using namespace internal;
  const char* fn = "select_upsampled_points";
  constexpr bool radius_given = is_given<NamedParameters1, ICon::internal_np::selection_radius_t>();
  constexpr bool mode_given = is_given<NamedParameters1, ICon::internal_np::selection_mode_t>();
  constexpr bool has_anchors = is_given<NamedParameters2, CGAL::internal_np::point_is_constrained_t>();

  // ---- options
  const double given_radius =
      real_option(fn, "selection_radius", np_upsampled, ICon::internal_np::selection_radius, 0.0, positive_reals());
  const Selection_mode mode =
      value_option(np_upsampled, ICon::internal_np::selection_mode, Selection_mode::INPUT_SPACING);
  const double wlop_radius =
      real_option(fn, "neighbor_radius", np_upsampled, CGAL::internal_np::neighbor_radius, 0.0, positive_reals());
  require(!(radius_given && mode_given), fn, "give either selection_radius or selection_mode, not both");
  require(radius_given || mode != Selection_mode::THESIS_LITERAL ||
              is_given<NamedParameters1, CGAL::internal_np::neighbor_radius_t>(),
          fn, "Selection_mode::THESIS_LITERAL needs neighbor_radius (h = 2 * neighbor_radius)");

  // ---- read and validate
  Point_range_access<UpsampledRange, NamedParameters1> up_access(upsampled, np_upsampled);
  Point_range_access<InputRange, NamedParameters2> in_access(input, np_input);
  Vec3_array up;
  up_access.read_points(up);
  check_finite(fn, up, "up-sampled point");
  Operator_input in = read_operator_input(fn, in_access, Input_requirements{1, 1, false, false}, Normal_use::NONE);
  std::vector<std::uint8_t> anchor;
  if constexpr (has_anchors) {
    const auto amap = parameters::get_parameter(np_input, CGAL::internal_np::point_is_constrained);
    anchor.reserve(in.points.size());
    for (auto it = std::begin(input); it != std::end(input); ++it) anchor.push_back(bool(get(amap, *it)) ? 1 : 0);
  }
  to_local(in.frame, up);

  // ---- radius
  Kd_tree tree;
  tree.build<ConcurrencyTag>(in.points.data(), in.points.size());
  double radius = given_radius;
  if (!radius_given) {
    if (mode == Selection_mode::THESIS_LITERAL) {
      radius = 2.0 * wlop_radius / selection_thesis_divisor;
    } else {
      const double p_min = nearest_neighbor_stats<ConcurrencyTag>(in.points, tree).mean;
      require(p_min > 0.0 && std::isfinite(p_min), fn,
              "the input's nearest-neighbour spacing is zero: give selection_radius");
      radius = selection_default_radius_over_spacing * p_min;
    }
  }

  // ---- select, then partition (kept first, both groups in order)
  std::vector<std::uint8_t> keep;
  select_far_from_input<ConcurrencyTag>(up, tree, anchor, radius, keep);
  using Value = typename std::iterator_traits<typename boost::range_iterator<UpsampledRange>::type>::value_type;
  std::vector<Value> kept, removed;
  std::size_t i = 0;
  for (auto it = std::begin(upsampled); it != std::end(upsampled); ++it, ++i) (keep[i] ? kept : removed).push_back(*it);
  auto out = std::begin(upsampled);
  for (const Value& v : kept) *out++ = v;
  const auto first_removed = out;
  for (const Value& v : removed) *out++ = v;
  return first_removed;
}

}  // namespace ICon

#endif  // ICON_SELECT_UPSAMPLED_POINTS_H
