// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Named parameters of the package: CGAL's own options (point_map, normal_map, geom_traits,
// callback, random_seed, number_of_iterations, ...) and ours (repulsion_weight,
// orientation_aware, ...) travel together in one pack, chained with dots in any order:
//
//   ICon::parameters::point_map(pm).repulsion_weight(0.4).normal_map(nm).random_seed(7)
//
// Mechanism (DESIGN.md section 4, "a derived pack class"): ICon::Named_function_parameters derives
// from CGAL::Named_function_parameters and re-declares every chaining member, CGAL's list (by
// re-expanding CGAL/STL_Extension/internal/parameters_interface.h) and ours, so that each link
// returns our class again. The stored layout is CGAL's own, so
//  - CGAL's get_parameter()/choose_parameter() read our packs, and every CGAL function accepts
//    them (template deduction binds a derived class to its CGAL base);
//  - a CGAL pack, e.g. `point_set.parameters()`, is extended with ICon::parameters::extend(np).
// The price is the dependency on the shape of CGAL's internal parameter list: CGAL 6.0 added four
// macros to it (options kept compatible with their Boost.Parameter names), defined here for both
// versions. Supported and tested by CI: CGAL 5.5.1 and 6.0.1 (scripts/test-cgal6.sh); a CGAL that
// adds another macro fails to compile here until it is added.
#ifndef ICON_NAMED_PARAMETERS_H
#define ICON_NAMED_PARAMETERS_H

#include <Iterative_consolidation/config.h>

#include <CGAL/Named_function_parameters.h>

#include <functional>

namespace ICon {

/// Tags of the package's own options (the analogue of CGAL::internal_np).
namespace internal_np {
#define ICON_add_named_parameter(X, Y, Z) enum X { Y };
#include <Iterative_consolidation/internal/parameters_interface.h>
#undef ICON_add_named_parameter
}  // namespace internal_np

/// \ingroup PkgIconRef
/// A named-parameter pack: CGAL's pack with the package's options added to its chaining members.
/// Users never name this type; they build it with the functions of `ICon::parameters`.
template <typename T, typename Tag, typename Base = CGAL::internal_np::No_property>
struct Named_function_parameters : CGAL::Named_function_parameters<T, Tag, Base> {
  using Cgal_pack = CGAL::Named_function_parameters<T, Tag, Base>;
  using self = Named_function_parameters<T, Tag, Base>;

  Named_function_parameters() = default;
  Named_function_parameters(const T& v) : Cgal_pack(v) {}
  Named_function_parameters(const T& v, const Base& b) : Cgal_pack(v, b) {}
  /// Wraps a CGAL pack so that the package's options can be chained onto it.
  explicit Named_function_parameters(const Cgal_pack& pack) : Cgal_pack(pack) {}

  // CGAL's options. CGAL 6.0 lists some with four more macros (Mesh_3 options kept compatible
  // with their Boost.Parameter names); each gets the member function CGAL gives it.
#define CGAL_add_named_parameter(X, Y, Z)                                        \
  template <typename K>                                                          \
  Named_function_parameters<K, CGAL::internal_np::X, self> Z(const K& k) const { \
    return Named_function_parameters<K, CGAL::internal_np::X, self>(k, *this);   \
  }
#define CGAL_add_named_parameter_with_compatibility(X, Y, Z) CGAL_add_named_parameter(X, Y, Z)
#define CGAL_add_extra_named_parameter_with_compatibility(X, Y, Z) CGAL_add_named_parameter(X, Y, Z)
#define CGAL_add_named_parameter_with_compatibility_cref_only(X, Y, Z)                                          \
  template <typename K>                                                                                         \
  Named_function_parameters<std::reference_wrapper<const K>, CGAL::internal_np::X, self> Z(const K& k) const {  \
    return Named_function_parameters<std::reference_wrapper<const K>, CGAL::internal_np::X, self>(std::cref(k), \
                                                                                                  *this);       \
  }
#define CGAL_add_named_parameter_with_compatibility_ref_only(X, Y, Z)                                            \
  template <typename K>                                                                                          \
  Named_function_parameters<std::reference_wrapper<K>, CGAL::internal_np::X, self> Z(K& k) const {               \
    return Named_function_parameters<std::reference_wrapper<K>, CGAL::internal_np::X, self>(std::ref(k), *this); \
  }
#include <CGAL/STL_Extension/internal/parameters_interface.h>
#undef CGAL_add_named_parameter
#undef CGAL_add_named_parameter_with_compatibility
#undef CGAL_add_extra_named_parameter_with_compatibility
#undef CGAL_add_named_parameter_with_compatibility_cref_only
#undef CGAL_add_named_parameter_with_compatibility_ref_only

#define ICON_add_named_parameter(X, Y, Z)                                        \
  template <typename K>                                                          \
  Named_function_parameters<K, ICon::internal_np::X, self> Z(const K& k) const { \
    return Named_function_parameters<K, ICon::internal_np::X, self>(k, *this);   \
  }
#include <Iterative_consolidation/internal/parameters_interface.h>
#undef ICON_add_named_parameter
};

/// Free functions that start a pack, for CGAL's options and ours:
/// `ICon::parameters::point_map(pm)`, `ICon::parameters::repulsion_weight(0.4)`, ...
namespace parameters {

using Default_named_parameters = ICon::Named_function_parameters<bool, CGAL::internal_np::all_default_t>;

/// The empty pack: every option takes its default.
inline Default_named_parameters default_values() {
  return Default_named_parameters();
}

/// Turns a CGAL pack (for instance `CGAL::Point_set_3::parameters()`) into one of ours, onto
/// which the package's options can be chained. The CGAL options it holds are kept.
template <typename T, typename Tag, typename Base>
ICon::Named_function_parameters<T, Tag, Base> extend(const CGAL::Named_function_parameters<T, Tag, Base>& pack) {
  return ICon::Named_function_parameters<T, Tag, Base>(pack);
}

#define CGAL_add_named_parameter(X, Y, Z)                                  \
  template <typename K>                                                    \
  ICon::Named_function_parameters<K, CGAL::internal_np::X> Z(const K& k) { \
    return ICon::Named_function_parameters<K, CGAL::internal_np::X>(k);    \
  }
#define CGAL_add_named_parameter_with_compatibility(X, Y, Z) CGAL_add_named_parameter(X, Y, Z)
#define CGAL_add_extra_named_parameter_with_compatibility(X, Y, Z) CGAL_add_named_parameter(X, Y, Z)
#define CGAL_add_named_parameter_with_compatibility_cref_only(X, Y, Z)                                           \
  template <typename K>                                                                                          \
  ICon::Named_function_parameters<std::reference_wrapper<const K>, CGAL::internal_np::X> Z(const K& k) {         \
    return ICon::Named_function_parameters<std::reference_wrapper<const K>, CGAL::internal_np::X>(std::cref(k)); \
  }
#define CGAL_add_named_parameter_with_compatibility_ref_only(X, Y, Z)                                     \
  template <typename K>                                                                                   \
  ICon::Named_function_parameters<std::reference_wrapper<K>, CGAL::internal_np::X> Z(K& k) {              \
    return ICon::Named_function_parameters<std::reference_wrapper<K>, CGAL::internal_np::X>(std::ref(k)); \
  }
#include <CGAL/STL_Extension/internal/parameters_interface.h>
#undef CGAL_add_named_parameter
#undef CGAL_add_named_parameter_with_compatibility
#undef CGAL_add_extra_named_parameter_with_compatibility
#undef CGAL_add_named_parameter_with_compatibility_cref_only
#undef CGAL_add_named_parameter_with_compatibility_ref_only

#define ICON_add_named_parameter(X, Y, Z)                                  \
  template <typename K>                                                    \
  ICon::Named_function_parameters<K, ICon::internal_np::X> Z(const K& k) { \
    return ICon::Named_function_parameters<K, ICon::internal_np::X>(k);    \
  }
#include <Iterative_consolidation/internal/parameters_interface.h>
#undef ICON_add_named_parameter

// Reading options back: CGAL's accessors work on our packs and on CGAL's alike.
using CGAL::parameters::choose_parameter;
using CGAL::parameters::get_parameter;
using CGAL::parameters::get_parameter_reference;
using CGAL::parameters::is_default_parameter;

}  // namespace parameters
}  // namespace ICon

#endif  // ICON_NAMED_PARAMETERS_H
