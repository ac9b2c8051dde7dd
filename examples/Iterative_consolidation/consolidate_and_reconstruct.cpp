// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The thesis' POS pipeline: consolidate a scan (ICon::iterative_consolidation: outliers removed,
// holes filled, oriented normals), then reconstruct a surface from the consolidated points with
// CGAL's Poisson surface reconstruction, and write it as OFF.
// Usage: consolidate_and_reconstruct [INPUT [OUTPUT.off [SPACING_FACTOR]]]
//   INPUT           .xyz / .pwn / .off / .ply (default: CGAL's kitten.xyz scan from the data set);
//   OUTPUT          default consolidated_poisson.off;
//   SPACING_FACTOR  the spacing given to CGAL's Poisson, as a fraction of the consolidated points'
//                   average spacing (default 0.5; 1 is CGAL's example; at least 0.1).
#include <Iterative_consolidation/IO/read_points.h>
#include <Iterative_consolidation/iterative_consolidation.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/poisson_surface_reconstruction.h>
#include <CGAL/property_map.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Pwn = std::pair<K::Point_3, K::Vector_3>;
using Mesh = CGAL::Surface_mesh<K::Point_3>;

/// Neighbours of CGAL's average spacing, the scale of the Poisson meshing (CGAL's Poisson example).
constexpr unsigned spacing_neighbors = 6;
/// CGAL's mesher criteria scale with the spacing it is given (facet radius 30 spacings, distance to
/// the implicit 0.375 spacing), so the spacing sets the surface's resolution. The consolidation
/// keeps about the scan's density, and with the average spacing itself (CGAL's example) the surface
/// is coarse. Half of it, measured on the tests' scans of the cow, bear, triceratops and homer:
/// Chamfer distance to the true mesh 20-35% smaller, 2.4-2.6 times the faces, 1.3-1.8 times the
/// Poisson's time (consolidation.md, "Poisson Chamfer").
constexpr double default_spacing_factor = 0.5;
/// A floor against typos: the mesher's work grows about as the inverse square of the factor
/// (measured: 1.6-1.75 times the faces from 0.5 to 0.35).
constexpr double min_spacing_factor = 0.1;

int main(int argc, char** argv) {
#ifdef ICON_DATA_DIR
  const std::string default_input = std::string(ICON_DATA_DIR) + "/points_3/kitten.xyz";
#else
  const std::string default_input = "kitten.xyz";
#endif
  if (argc > 4) {
    std::fprintf(stderr, "usage: consolidate_and_reconstruct [INPUT [OUTPUT.off [SPACING_FACTOR]]]\n");
    return 1;
  }
  const std::string input = argc >= 2 ? argv[1] : default_input;
  const std::string output = argc >= 3 ? argv[2] : "consolidated_poisson.off";
  double spacing_factor = default_spacing_factor;
  if (argc >= 4) {
    char* end = nullptr;
    spacing_factor = std::strtod(argv[3], &end);
    if (end == argv[3] || *end != '\0' || !std::isfinite(spacing_factor) || !(spacing_factor >= min_spacing_factor)) {
      std::fprintf(stderr, "consolidate_and_reconstruct: SPACING_FACTOR must be a number of at least %g, got '%s'\n",
                   min_spacing_factor, argv[3]);
      return 1;
    }
  }
  const auto pmap = CGAL::First_of_pair_property_map<Pwn>();
  const auto nmap = CGAL::Second_of_pair_property_map<Pwn>();
  const auto maps = ICon::parameters::point_map(pmap).normal_map(nmap);
  try {
    std::vector<Pwn> points;
    ICon::IO::read_points(input, std::back_inserter(points), maps);
    const std::size_t n_in = points.size();
    // 1. Consolidation, default settings.
    const ICon::Consolidation_report report = ICon::iterative_consolidation(points, maps);
    std::printf("consolidation: %zu points in, %zu removed, %zu added, %zu iterations, %.2f s\n", n_in,
                report.removed_input_points, report.added_points, report.iterations.size(), report.time_total);
    // 2. Poisson reconstruction from the consolidated points and their oriented normals.
    const auto t0 = std::chrono::steady_clock::now();
    const double average_spacing = CGAL::compute_average_spacing<CGAL::Sequential_tag>(
        points, spacing_neighbors, CGAL::parameters::point_map(pmap));
    const double spacing = spacing_factor * average_spacing;
    Mesh mesh;
    if (!CGAL::poisson_surface_reconstruction_delaunay(points.begin(), points.end(), pmap, nmap, mesh, spacing)) {
      std::fprintf(stderr, "consolidate_and_reconstruct: the Poisson reconstruction failed\n");
      return 1;
    }
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::ofstream out(output);
    out.precision(17);
    out << mesh;  // OFF
    out.close();
    if (!out) {
      std::fprintf(stderr, "consolidate_and_reconstruct: cannot write %s\n", output.c_str());
      return 1;
    }
    std::printf("Poisson: %zu vertices, %zu faces (spacing %.4g: %.3g x the average %.4g), %.2f s; written to %s\n",
                std::size_t(mesh.number_of_vertices()), std::size_t(mesh.number_of_faces()), spacing, spacing_factor,
                average_spacing, t, output.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consolidate_and_reconstruct: %s\n", e.what());
    return 1;
  }
  return 0;
}
