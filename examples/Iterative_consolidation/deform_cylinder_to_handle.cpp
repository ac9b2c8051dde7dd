// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Thesis Fig. 4.6 as a program: a cylinder is progressively deformed towards the handle of a mug.
// 0. an evenly sampled open cylinder (as after a consolidation), radius 0.25, length 3;
// 1. stretch: its top end (the handle region H) is pulled up by the cylinder's length, the bottom
//    end (S) stays, the middle (D) stretches (smoothstep shape function); points are inserted
//    where it stretched most (Algorithm 5);
// 2. bend: H is rotated by 180 degrees about an axis across the cylinder, which bends D into an
//    arch, the shape of a mug handle; points are inserted again where the outer side stretched;
// 3. one consolidation pass of the driver (ICon::iterative_consolidation) on D, with S and H as
//    context points (in every sum, never moved, removed or changed, no point added next to them):
//    it fills the gaps the insertion left in D (the points' own normals are used);
// 4. one relaxation pass (WLOP with S and H static) evens out the insertion "patterns".
// Each stage is written as a PLY file with normals into the folder given as the first argument
// (default: the current directory); the program prints the figures of each stage.
// Usage: deform_cylinder_to_handle [output_folder]
#include <Iterative_consolidation/IO/write_points.h>
#include <Iterative_consolidation/build_insertion_table.h>
#include <Iterative_consolidation/deform_points.h>
#include <Iterative_consolidation/insert_points_after_deformation.h>
#include <Iterative_consolidation/iterative_consolidation.h>
#include <Iterative_consolidation/wlop_simplify_and_regularize.h>

#include "support/deformation_fixtures.h"
#include "support/metrics.h"

#include <CGAL/property_map.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <string>
#include <tuple>
#include <vector>

using namespace ICon_test;  // the test suite's analytic shapes and metrics
using Role = ICon::Deformation_role;

namespace {

auto pwn_np() {
  return ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
      .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>());
}

// Coefficient of variation of the nearest-neighbour distances of the points of D (neighbours
// among all points): 0 for a perfectly even sampling.
double deform_region_cv(const Point_with_normal_vector& pwn, const std::vector<Role>& roles) {
  std::vector<Point_3> pts;
  for (const auto& p : pwn) pts.push_back(p.first);
  const std::vector<double> d = nearest_neighbour_distances(pts);
  double s = 0, s2 = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < d.size(); ++i)
    if (roles[i] == Role::DEFORM_REGION) {
      s += d[i];
      s2 += d[i] * d[i];
      ++n;
    }
  const double m = s / double(n);
  return std::sqrt(std::max(0.0, s2 / double(n) - m * m)) / m;
}

// Context-only flags of the driver, read by position in the vector (the driver reads them on the
// elements in place, before it changes anything).
struct Context_map {
  using key_type = Point_with_normal;
  using value_type = bool;
  using reference = bool;
  using category = boost::readable_property_map_tag;
  const Point_with_normal* first;
  const std::vector<bool>* flags;
  friend bool get(const Context_map& m, const Point_with_normal& p) { return (*m.flags)[std::size_t(&p - m.first)]; }
};

// Deforms `pwn` (roles carried along), then inserts points into D; returns how many.
std::size_t deform_and_insert(Point_with_normal_vector& pwn, std::vector<Role>& roles, const ICon::Deformation& d,
                              double& kmd) {
  const auto role_map = CGAL::make_property_map(roles);
  const ICon::Insertion_table table = ICon::build_insertion_table(pwn, role_map, pwn_np());
  ICon::deform_points(pwn, role_map, d, pwn_np().shape_function(ICon::Shape_function::SMOOTHSTEP));
  Point_with_normal_vector inserted;
  ICon::insert_points_after_deformation(pwn, table, std::back_inserter(inserted), pwn_np());
  for (const auto& p : inserted) {
    pwn.push_back(p);
    roles.push_back(Role::DEFORM_REGION);  // new points belong to the region they fill
  }
  kmd = table.mean_distance();
  return inserted.size();
}

}  // namespace

int main(int argc, char** argv) {
  const std::string folder = argc >= 2 ? std::string(argv[1]) + "/" : std::string();
  const auto t0 = std::chrono::steady_clock::now();
  try {
    // An evenly sampled open cylinder of radius 0.25 along z, from 0 to 3 (spacing 0.025, about
    // 7 500 points): S = z < 0.4, H = z > 2.6.
    const double length = 3.0, radius = 0.25;
    Point_with_normal_vector pwn = jittered_cylinder(radius, length, 0.025);
    std::vector<Role> roles;
    for (const auto& p : pwn)
      roles.push_back(p.first.z() < 0.4 ? Role::STATIC_REGION
                                        : (p.first.z() > 2.6 ? Role::HANDLE_REGION : Role::DEFORM_REGION));
    ICon::IO::write_points(folder + "handle_0_cylinder.ply", pwn, pwn_np());
    std::printf("0 cylinder     : %6zu points, NN CV in D %.3f\n", pwn.size(), deform_region_cv(pwn, roles));

    // 1. Stretch: H pulled up by the length (D: 2.2 -> 5.2 long).
    double kmd = 0;
    std::size_t added = deform_and_insert(pwn, roles, ICon::Deformation::translation_by(Vector_3(0, 0, length)), kmd);
    ICon::IO::write_points(folder + "handle_1_stretched.ply", pwn, pwn_np());
    std::printf("1 stretched    : %6zu points (+%zu inserted, kmd %.4f), NN CV in D %.3f\n", pwn.size(), added, kmd,
                deform_region_cv(pwn, roles));

    // 2. Bend: H rotated by 180 degrees about the axis parallel to y through (1.5, 0, 3), half-way
    // up the stretched cylinder, which brings the top end down beside the bottom one: an arch.
    const double mid = length;
    const ICon::Deformation bend = ICon::Deformation::rotation_about(Point_3(1.5, 0, mid), Point_3(1.5, 1, mid), pi);
    added = deform_and_insert(pwn, roles, bend, kmd);
    ICon::IO::write_points(folder + "handle_2_bent.ply", pwn, pwn_np());
    const double cv_before = deform_region_cv(pwn, roles);
    std::printf("2 bent         : %6zu points (+%zu inserted, kmd %.4f), NN CV in D %.3f\n", pwn.size(), added, kmd,
                cv_before);

    // 3. The driver on D, S and H as context (read through the roles, by position in the vector).
    {
      std::vector<bool> context;
      for (Role r : roles) context.push_back(r != Role::DEFORM_REGION);
      // The deformed set has no scan noise: no sample-noise removal, so every input point is kept in
      // its order and the added points (which fill D) follow.
      const ICon::Consolidation_report rep = ICon::iterative_consolidation(
          pwn, pwn_np().remove_sample_noise(false).point_is_context_map(Context_map{pwn.data(), &context}));
      roles.resize(pwn.size(), Role::DEFORM_REGION);
      ICon::IO::write_points(folder + "handle_3_consolidated.ply", pwn, pwn_np());
      std::printf(
          "3 consolidated : %6zu points (+%zu added, %zu removed, %zu context, %zu iterations), NN CV in D "
          "%.3f\n",
          pwn.size(), rep.added_points, rep.removed_input_points, rep.context_points, rep.iterations.size(),
          deform_region_cv(pwn, roles));
    }

    // 4. One relaxation pass: every point is a particle, S and H static (they did not change
    // shape), D and the inserted points move under WLOP's attraction to the current points and
    // their mutual repulsion.
    // Particles and points are the same elements, (point, normal, is static), read through the
    // tuple's property maps.
    using Particle = std::tuple<Point_3, Vector_3, bool>;
    std::vector<Particle> particles;
    for (std::size_t i = 0; i < pwn.size(); ++i)
      particles.emplace_back(pwn[i].first, pwn[i].second, roles[i] != Role::DEFORM_REGION);
    Point_with_normal_vector relaxed;
    ICon::wlop_simplify_and_regularize(particles, std::back_inserter(relaxed),
                                       ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, Particle>())
                                           .normal_map(CGAL::Nth_of_tuple_property_map<1, Particle>())
                                           .initial_particles(particles)
                                           .particle_is_static_map(CGAL::Nth_of_tuple_property_map<2, Particle>())
                                           .number_of_iterations(20));
    ICon::IO::write_points(folder + "handle_4_relaxed.ply", relaxed, pwn_np());
    const double cv_after = deform_region_cv(relaxed, roles);
    std::printf("4 relaxed      : %6zu points, NN CV in D %.3f -> %.3f\n", relaxed.size(), cv_before, cv_after);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("done in %.2f s; files handle_*.ply in %s\n", s, folder.empty() ? "." : folder.c_str());
  return 0;
}
