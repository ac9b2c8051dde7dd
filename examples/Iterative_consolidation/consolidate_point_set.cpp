// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Consolidates a point file (thesis Algorithm 1): removes the outliers, fills the holes with
// up-sampled points, writes an oriented normal for every point, and writes the result as PLY.
// Usage: consolidate_point_set [INPUT [OUTPUT.ply]]
//   INPUT   .xyz / .pwn / .off / .ply (default: CGAL's kitten.xyz scan from the data set); normals
//           in the file are used when every one is valid, else estimated and oriented;
//   OUTPUT  default consolidated.ply.
#include <Iterative_consolidation/IO/read_points.h>
#include <Iterative_consolidation/IO/write_points.h>
#include <Iterative_consolidation/iterative_consolidation.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/property_map.h>

#include <cstdio>
#include <exception>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Pwn = std::pair<K::Point_3, K::Vector_3>;

int main(int argc, char** argv) {
#ifdef ICON_DATA_DIR
  const std::string default_input = std::string(ICON_DATA_DIR) + "/points_3/kitten.xyz";
#else
  const std::string default_input = "kitten.xyz";
#endif
  const std::string input = argc >= 2 ? argv[1] : default_input;
  const std::string output = argc >= 3 ? argv[2] : "consolidated.ply";
  const auto maps = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Pwn>())
                        .normal_map(CGAL::Second_of_pair_property_map<Pwn>());
  try {
    std::vector<Pwn> points;
    ICon::IO::read_points(input, std::back_inserter(points), maps);
    const std::size_t n_in = points.size();
    // Default settings: every one is derived from the data (spacing, h, selection radius, ...).
    const ICon::Consolidation_report report = ICon::iterative_consolidation(points, maps);
    for (std::size_t i = 0; i < report.iterations.size(); ++i) {
      const ICon::Consolidation_iteration& it = report.iterations[i];
      std::printf(
          "iteration %zu: %zu alive particles, %zu static, h %.4g, %zu up-sampled, %zu selected, %zu input "
          "points removed, %.2f s\n",
          i, it.alive_particles, it.static_particles, it.h, it.upsampled_points, it.selected_points,
          it.removed_input_points, it.time_total);
    }
    ICon::IO::write_points(output, points, maps);
    std::printf("%s: %zu points in (normals %s), %zu removed, %zu added, %zu written to %s, %.2f s\n", input.c_str(),
                n_in, report.input_normals_used ? "given" : "estimated", report.removed_input_points,
                report.added_points, points.size(), output.c_str(), report.time_total);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consolidate_point_set: %s\n", e.what());
    return 1;
  }
  return 0;
}
