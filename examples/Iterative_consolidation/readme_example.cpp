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
  std::vector<Pwn> points, particles;
  ICon::IO::read_points(argv[1], std::back_inserter(points), maps);
  ICon::estimate_pca_normals(points, 18, maps);  // unoriented PCA normals
  ICon::orient_normals(points, 18, maps);        // consistent, outward
  ICon::wlop_simplify_and_regularize(points, std::back_inserter(particles), maps.select_percentage(10));
  ICon::IO::write_points("particles.ply", particles, maps);  // evenly spread, oriented
  std::cout << points.size() << " points -> " << particles.size() << " particles\n";
}
