#include <iterative_consolidation.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <iostream>

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Pwn = std::pair<K::Point_3, K::Vector_3>;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: " << argv[0] << " points.xyz|.pwn|.ply|.off\n";
    return 1;
  }
  auto maps = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Pwn>())
                  .normal_map(CGAL::Second_of_pair_property_map<Pwn>());
  std::vector<Pwn> points;
  ICon::IO::read_points(argv[1], std::back_inserter(points), maps);
  // In place: outliers removed, holes filled, an oriented normal for every point (estimated
  // when the file has none).
  const ICon::Consolidation_report report = ICon::iterative_consolidation(points, maps);
  ICon::IO::write_points("consolidated.ply", points, maps);
  std::cout << report.input_points << " points in, " << report.removed_input_points << " removed, "
            << report.added_points << " added, " << report.iterations.size() << " iterations\n";
}
