// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The twisting tool of thesis Fig. 4.2 (left) as a program: a square bar (side 0.4, length 3,
// evenly sampled, open ends) is twisted by one and a half turns about its own axis. The bottom
// end (S) stays, the top end (the handle H) rotates rigidly, the middle (D) follows with the
// smoothstep shape function; then points are inserted where the faces stretched (Algorithm 5).
// Writes twist_0_bar.ply, twist_1_twisted.ply (before insertion) and twist_2_inserted.ply into the
// folder given as the first argument (default: the current directory).
// Usage: twist_bar [output_folder]
#include <Iterative_consolidation/IO/write_points.h>
#include <Iterative_consolidation/build_insertion_table.h>
#include <Iterative_consolidation/deform_points.h>
#include <Iterative_consolidation/insert_points_after_deformation.h>

#include "support/deformation_fixtures.h"

#include <CGAL/property_map.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <string>
#include <vector>

using namespace ICon_test;
using Role = ICon::Deformation_role;

int main(int argc, char** argv) {
  const std::string folder = argc >= 2 ? std::string(argv[1]) + "/" : std::string();
  const auto t0 = std::chrono::steady_clock::now();
  const auto np = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
                      .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>());
  try {
    const double side = 0.4, length = 3.0;
    Point_with_normal_vector pwn = jittered_bar(side, length, 0.02);
    std::vector<Role> roles;
    for (const auto& p : pwn)
      roles.push_back(p.first.z() < 0.3 ? Role::STATIC_REGION
                                        : (p.first.z() > 2.7 ? Role::HANDLE_REGION : Role::DEFORM_REGION));
    const auto role_map = CGAL::make_property_map(roles);
    ICon::IO::write_points(folder + "twist_0_bar.ply", pwn, np);

    const ICon::Insertion_table table = ICon::build_insertion_table(pwn, role_map, np);
    // Twisting: the rotation axis is the bar's own axis (through the centre of its end cap).
    const double turns = 1.5;
    const ICon::Deformation twist =
        ICon::Deformation::rotation_about(Point_3(0, 0, 0), Point_3(0, 0, 1), turns * 2 * pi);
    const Point_with_normal_vector before = pwn;
    ICon::deform_points(pwn, role_map, twist, np.shape_function(ICon::Shape_function::SMOOTHSTEP));
    ICon::IO::write_points(folder + "twist_1_twisted.ply", pwn, np);

    // Exactness figures: the handle turned rigidly, every point kept its distance to the axis.
    double axis_err = 0, handle_err = 0;
    const double c = std::cos(turns * 2 * pi), s = std::sin(turns * 2 * pi);
    for (std::size_t i = 0; i < pwn.size(); ++i) {
      const Point_3 &p = before[i].first, &q = pwn[i].first;
      axis_err = std::max(axis_err, std::abs(std::hypot(q.x(), q.y()) - std::hypot(p.x(), p.y())));
      if (roles[i] == Role::HANDLE_REGION)
        handle_err = std::max(handle_err, std::hypot(q.x() - (c * p.x() - s * p.y()), q.y() - (s * p.x() + c * p.y())));
    }
    Point_with_normal_vector inserted;
    ICon::insert_points_after_deformation(pwn, table, std::back_inserter(inserted), np);
    pwn.insert(pwn.end(), inserted.begin(), inserted.end());
    ICon::IO::write_points(folder + "twist_2_inserted.ply", pwn, np);
    std::printf(
        "twist by %.1f turns: %zu points, kmd %.4f, %zu inserted; largest change of a distance to the axis "
        "%.2e, largest error of the rigid handle %.2e\n",
        turns, before.size(), table.mean_distance(), inserted.size(), axis_err, handle_err);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("done in %.2f s; files twist_*.ply in %s\n", secs, folder.empty() ? "." : folder.c_str());
  return 0;
}
