// Thin features (thesis Fig. 3.3): two parallel sheets closer than the WLOP support h. Plain WLOP
// (CGAL's, or ours without normals) pulls particles of one sheet towards the other and they meet
// in the middle; orientation-aware WLOP gates out input points whose normal disagrees with the
// particle's, so each sheet keeps its own particles.
//
// Usage: thin_sheets [OUTPUT_DIR]   (with a directory: writes the input and the three particle sets
//                                    as PLY, for the manual's figure)
#include <iterative_consolidation.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/wlop_simplify_and_regularize_point_set.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Pwn = std::pair<Point, K::Vector_3>;

int main(int argc, char** argv) {
  // Two 1 x 1 sheets at z = +-gap/2 with outward normals, 10000 points each, slight noise.
  const double gap = 0.02;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  std::normal_distribution<double> noise(0.0, 0.0005);
  std::vector<Pwn> points;
  for (int sheet = 0; sheet < 2; ++sheet) {
    const double z = sheet == 0 ? gap / 2 : -gap / 2;
    for (int i = 0; i < 10000; ++i)
      points.emplace_back(Point(u(rng), u(rng), z + noise(rng)), K::Vector_3(0, 0, sheet == 0 ? 1 : -1));
  }
  const auto maps = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Pwn>())
                        .normal_map(CGAL::Second_of_pair_property_map<Pwn>());

  std::vector<Pwn> oawlop;  // orientation-aware: the input has normals
  ICon::wlop_simplify_and_regularize(points, std::back_inserter(oawlop), maps);
  std::vector<Point> wlop;  // the same without normals: plain WLOP
  ICon::wlop_simplify_and_regularize(points, std::back_inserter(wlop),
                                     ICon::parameters::point_map(CGAL::First_of_pair_property_map<Pwn>()));
  std::vector<Pwn> copy = points;  // CGAL's WLOP shuffles its input
  std::vector<Point> cgal;
  CGAL::wlop_simplify_and_regularize_point_set<CGAL::Parallel_if_available_tag>(
      copy, std::back_inserter(cgal), CGAL::parameters::point_map(CGAL::First_of_pair_property_map<Pwn>()));

  auto on_own_sheet = [&](auto get_z, const auto& particles) {
    std::size_t near = 0;
    for (const auto& p : particles) near += std::abs(std::abs(get_z(p)) - gap / 2) < gap / 4;
    return 100.0 * double(near) / double(particles.size());
  };
  const double f_oawlop = on_own_sheet([](const Pwn& p) { return p.first.z(); }, oawlop);
  const double f_wlop = on_own_sheet([](const Point& p) { return p.z(); }, wlop);
  const double f_cgal = on_own_sheet([](const Point& p) { return p.z(); }, cgal);
  std::printf("two sheets %.3g apart, %zu points: particles within gap/4 of a sheet\n", gap, points.size());
  std::printf("  CGAL WLOP %5.1f %%   ICon WLOP %5.1f %%   ICon OAWLOP %5.1f %%\n", f_cgal, f_wlop, f_oawlop);

  if (argc > 1) {
    const std::string dir = argv[1];
    ICon::IO::write_points(dir + "/sheets_input.ply", points, maps);
    ICon::IO::write_points(dir + "/sheets_oawlop.ply", oawlop, maps);
    ICon::IO::write_points(dir + "/sheets_wlop.ply", wlop);
    ICon::IO::write_points(dir + "/sheets_cgal.ply", cgal);
  }
  return f_oawlop > 95.0 && f_cgal < 50.0 ? 0 : 1;
}
