// A consumer of the installed package: includes the umbrella header, chains CGAL's and our named
// parameters, and runs public operators on its own data. Exit code 0 means the installed package
// works: headers found, dependencies resolved, results right.
#include <iterative_consolidation.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/property_map.h>

#include <cmath>
#include <iostream>
#include <utility>
#include <vector>

int main() {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Pwn = std::pair<K::Point_3, K::Vector_3>;
  // A unit sphere sampled evenly (Fibonacci lattice).
  std::vector<Pwn> points;
  const int n = 3000;
  const double golden = std::acos(-1.0) * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / n, r = std::sqrt(1.0 - z * z);
    points.emplace_back(K::Point_3(r * std::cos(golden * i), r * std::sin(golden * i), z), K::Vector_3(0, 0, 0));
  }
  const auto np = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Pwn>())
                      .normal_map(CGAL::Second_of_pair_property_map<Pwn>())
                      .orientation_policy(ICon::Orientation_policy::MINIMUM_SPANNING_TREE);
  ICon::estimate_pca_normals(points, 12, np);
  ICon::orient_normals(points, 12, np);
  std::size_t outward = 0;
  for (const Pwn& p : points) outward += (p.second * (p.first - CGAL::ORIGIN) > 0);
  std::cout << "IterativeConsolidation " << ICON_VERSION_MAJOR << '.' << ICON_VERSION_MINOR << " consumer: " << outward
            << " of " << points.size() << " normals outward\n";
  return outward == points.size() ? 0 : 1;
}
