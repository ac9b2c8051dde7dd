// A consumer of the installed package: includes the umbrella header, chains CGAL's and our
// named parameters, and validates a point set. Exit code 0 means the installed headers work.
#include <iterative_consolidation.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <iostream>
#include <vector>

int main() {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  std::vector<K::Point_3> points;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) points.emplace_back(i, j, 0.1 * ((i + j) % 3));
  const auto np = ICon::parameters::repulsion_weight(0.4).random_seed(1u);
  const double mu = ICon::parameters::choose_parameter(
      ICon::parameters::get_parameter(np, ICon::internal_np::repulsion_weight), 0.45);
  ICon::internal::Point_range_access<std::vector<K::Point_3>, std::decay_t<decltype(np)>> access(points, np);
  ICon::internal::Vec3_array local;
  access.read_points(local);
  ICon::internal::check_points("consumer", local, ICon::internal::Input_requirements{});
  std::cout << "IterativeConsolidation " << ICON_VERSION_MAJOR << '.' << ICON_VERSION_MINOR
            << " consumer OK: " << local.size() << " points, mu = " << mu << '\n';
  return (local.size() == 100 && mu == 0.4) ? 0 : 1;
}
