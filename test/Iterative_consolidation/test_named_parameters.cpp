// Tests of include/Iterative_consolidation/named_parameters.h: CGAL's options and ours travel in one
// pack, in any order, and reach both our functions and CGAL's.
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Point_set_3.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/property_map.h>

#include <catch2/catch.hpp>

#include <functional>
#include <type_traits>
#include <utility>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_named_parameters_cpp {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Vector = K::Vector_3;
using Pwn = std::pair<Point, Vector>;

namespace np = CGAL::parameters;  // the accessors, used exactly as a CGAL function does
namespace inp = CGAL::internal_np;

// What a library function sees of a pack: each option read as our operators read them.
struct Seen {
  double repulsion_weight;
  bool orientation_aware;
  unsigned int seed;
  int iterations;
  bool has_callback;
  bool callback_result;
  bool point_map_is_pair_first;
};

template <typename NamedParameters>
Seen read_options(const NamedParameters& pack) {
  using PMap = typename CGAL::internal_np::Lookup_named_param_def<inp::point_t, NamedParameters,
                                                                  CGAL::Identity_property_map<Point>>::type;
  Seen s;
  s.repulsion_weight = np::choose_parameter(np::get_parameter(pack, ICon::internal_np::repulsion_weight), 0.45);
  s.orientation_aware = np::choose_parameter(np::get_parameter(pack, ICon::internal_np::orientation_aware), true);
  s.seed = np::choose_parameter(np::get_parameter(pack, inp::random_seed), 0u);
  s.iterations = np::choose_parameter(np::get_parameter(pack, inp::number_of_iterations), 35);
  auto cb = np::choose_parameter(np::get_parameter(pack, inp::callback), std::function<bool(double)>());
  s.has_callback = bool(cb);
  s.callback_result = cb ? cb(0.5) : false;
  s.point_map_is_pair_first = std::is_same<PMap, CGAL::First_of_pair_property_map<Pwn>>::value;
  return s;
}

}  // namespace

TEST_CASE(
    "named_parameters: an empty pack holds no option (every read falls back, the code defaults are checked in "
    "test_conventions.cpp)",
    "[named_parameters]") {
  const Seen s = read_options(ICon::parameters::default_values());
  CHECK(s.repulsion_weight == 0.45);
  CHECK(s.orientation_aware);
  CHECK(s.seed == 0u);
  CHECK(s.iterations == 35);
  CHECK_FALSE(s.has_callback);
  CHECK_FALSE(s.point_map_is_pair_first);
}

TEST_CASE("named_parameters: ours and CGAL's chain in any order", "[named_parameters]") {
  std::function<bool(double)> cb = [](double p) { return p < 0.9; };
  // starting from one of ours
  const auto a = ICon::parameters::repulsion_weight(0.3)
                     .point_map(CGAL::First_of_pair_property_map<Pwn>())
                     .orientation_aware(false)
                     .random_seed(7u)
                     .callback(cb)
                     .number_of_iterations(12);
  // starting from one of CGAL's names, through our namespace
  const auto b = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Pwn>())
                     .number_of_iterations(12)
                     .random_seed(7u)
                     .orientation_aware(false)
                     .callback(cb)
                     .repulsion_weight(0.3);
  for (const Seen& s : {read_options(a), read_options(b)}) {
    CHECK(s.repulsion_weight == 0.3);
    CHECK_FALSE(s.orientation_aware);
    CHECK(s.seed == 7u);
    CHECK(s.iterations == 12);
    CHECK(s.has_callback);
    CHECK(s.callback_result);
    CHECK(s.point_map_is_pair_first);
  }
}

TEST_CASE("named_parameters: the value chained last wins, for our options as for CGAL's", "[named_parameters]") {
  // CGAL looks options up from the most recently chained link outward.
  const auto p = ICon::parameters::repulsion_weight(0.1).repulsion_weight(0.2);
  const double first_found = np::choose_parameter(np::get_parameter(p, ICon::internal_np::repulsion_weight), 0.0);
  const auto q = CGAL::parameters::number_of_iterations(3).number_of_iterations(4);
  const int cgal_first_found = np::choose_parameter(np::get_parameter(q, inp::number_of_iterations), 0);
  CHECK(cgal_first_found == 4);
  CHECK(first_found == 0.2);
}

TEST_CASE("named_parameters: a CGAL pack is extended with our options", "[named_parameters]") {
  CGAL::Point_set_3<Point> ps;
  ps.insert(Point(0, 0, 0));
  auto pack = ICon::parameters::extend(ps.parameters()).repulsion_weight(0.25).random_seed(3u);
  CHECK(np::choose_parameter(np::get_parameter(pack, ICon::internal_np::repulsion_weight), 0.45) == 0.25);
  CHECK(np::choose_parameter(np::get_parameter(pack, inp::random_seed), 0u) == 3u);
  // the Point_set_3's own point map is still in the pack
  auto pm = np::get_parameter(pack, inp::point_map);
  static_assert(!std::is_same<decltype(pm), CGAL::internal_np::Param_not_found>::value,
                "point_map of the extended pack must be found");
  CHECK(get(pm, *ps.begin()) == Point(0, 0, 0));

  // extending a plain CGAL pack keeps its options too
  auto pack2 = ICon::parameters::extend(CGAL::parameters::number_of_iterations(9)).orientation_aware(false);
  CHECK(np::choose_parameter(np::get_parameter(pack2, inp::number_of_iterations), 35) == 9);
  CHECK_FALSE(np::choose_parameter(np::get_parameter(pack2, ICon::internal_np::orientation_aware), true));
}

TEST_CASE("named_parameters: CGAL's own functions accept our packs", "[named_parameters]") {
  std::vector<Pwn> pts;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) pts.emplace_back(Point(i, j, 0), Vector(0, 0, 1));
  const auto ours = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Pwn>()).repulsion_weight(0.3);
  const double with_ours = CGAL::compute_average_spacing<CGAL::Sequential_tag>(pts, 4, ours);
  const double with_cgal = CGAL::compute_average_spacing<CGAL::Sequential_tag>(
      pts, 4, CGAL::parameters::point_map(CGAL::First_of_pair_property_map<Pwn>()));
  CHECK(with_ours == with_cgal);
  CHECK(with_ours > 0.5);
  CHECK(with_ours < 2.0);
}

TEST_CASE("named_parameters: geom_traits given by the caller is the one resolved", "[named_parameters]") {
  using SC = CGAL::Simple_cartesian<double>;
  const auto pack = ICon::parameters::orientation_aware(true).geom_traits(SC());
  using GT =
      typename CGAL::internal_np::Lookup_named_param_def<inp::geom_traits_t, std::decay_t<decltype(pack)>, K>::type;
  STATIC_REQUIRE(std::is_same<GT, SC>::value);
}

}  // namespace test_named_parameters_cpp
