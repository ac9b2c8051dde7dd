// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Tests of ICon::select_upsampled_points (thesis 3.4.2, erratum E9, issue 11): on a scan with a
// known hole the selected points lie in the hole; on a complete scan almost nothing is selected;
// anchors; the measurement behind the default radius (printed); bad input; range types.
#include <Iterative_consolidation/select_upsampled_points.h>
#include <Iterative_consolidation/upsample_point_set.h>
#include <Iterative_consolidation/internal/spacing.h>

#include <Iterative_consolidation/wlop_simplify_and_regularize.h>

#include <support/metrics.h>
#include <support/scanner.h>
#include <support/shapes.h>
#include "test_helpers.h"

#include <CGAL/Point_set_3.h>
#include <CGAL/property_map.h>

#include <catch2/catch.hpp>

#include <cmath>
#include <iostream>
#include <limits>
#include <tuple>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_select_upsampled_points_cpp {

namespace {

using namespace ICon_test;
using Pmap = CGAL::First_of_pair_property_map<Point_with_normal>;
using Nmap = CGAL::Second_of_pair_property_map<Point_with_normal>;
const auto pn = ICon::parameters::point_map(Pmap()).normal_map(Nmap());

std::vector<Point_3> points_of(const Point_with_normal_vector& pwn) {
  std::vector<Point_3> out;
  for (const auto& p : pwn) out.push_back(p.first);
  return out;
}

/// A user type with its own point map (the fifth range type).
struct Sample {
  double xyz[3];
  int tag;
};
struct Sample_map {
  using key_type = Sample;
  using value_type = Point_3;
  using reference = Point_3;
  using category = boost::readable_property_map_tag;
  friend Point_3 get(Sample_map, const Sample& s) { return Point_3(s.xyz[0], s.xyz[1], s.xyz[2]); }
};

double polar_angle(const Point_3& p) {
  return std::acos(detail::clamp(p.z() / std::sqrt(p.x() * p.x() + p.y() * p.y() + p.z() * p.z()), -1.0, 1.0));
}

/// The scan: 20000 near-even points of the unit sphere (a scanner's sampling is closer to a grid than
/// to a Poisson process) with Gaussian noise of 0.15 spacing, without the polar cap of
/// angular radius `cap` (the known hole). The particles: 1500 even points over the whole sphere (as
/// OAWLOP and APSS repulsion spread them into the hole), up-sampled to the scan's spacing.
struct Scene {
  Point_with_normal_vector scan;
  Point_with_normal_vector upsampled;
  double spacing = 0;  // P_min of the scan
  double h = 0;        // 2 L_avg of the particles
};

Scene compute_scene(double cap) {
  Scene sc;
  for (const auto& p : sphere_spiral(20000))
    if (polar_angle(p.first) >= cap) sc.scan.push_back(p);
  sc.spacing = p_min(points_of(sc.scan));
  add_gaussian_noise(sc.scan, 0.15 * sc.spacing, 32);
  sc.spacing = p_min(points_of(sc.scan));
  const Point_with_normal_vector particles = sphere_spiral(1500);
  ICon::internal::Vec3_array x;
  for (const auto& p : particles) x.emplace_back(p.first.x(), p.first.y(), p.first.z());
  ICon::internal::Kd_tree tree;
  tree.build(x.data(), x.size());
  sc.h = 2.0 * ICon::internal::mean_knn_spacing<CGAL::Sequential_tag>(x, tree, 20);
  ICon::upsample_point_set(particles, std::back_inserter(sc.upsampled), pn.target_spacing(sc.spacing));
  return sc;
}

/// The two scenes, computed once.
Scene make_scene(double cap) {
  static const Scene with_hole = compute_scene(0.35), complete = compute_scene(0.0);
  REQUIRE((cap == 0.35 || cap == 0.0));
  return cap == 0.0 ? complete : with_hole;
}

}  // namespace

TEST_CASE("select: on a scan with a known hole the selected points lie in the hole", "[upsample]") {
  const double cap = 0.35;
  Scene sc = make_scene(cap);
  REQUIRE(sc.upsampled.size() > 10000);
  const auto first_removed = ICon::select_upsampled_points(sc.upsampled, sc.scan, ICon::parameters::point_map(Pmap()),
                                                           ICon::parameters::point_map(Pmap()));
  const std::size_t kept = std::size_t(first_removed - sc.upsampled.begin());
  std::size_t outside = 0;
  const double margin = 2.0 * sc.spacing;  // within the radius of the rim the hole is still open
  for (auto it = sc.upsampled.begin(); it != first_removed; ++it)
    outside += polar_angle(it->first) > cap + margin ? 1 : 0;
  // The hole's area over the spacing^2 at hexagonal density: the points expected in it.
  const double hole_area = 2 * pi * (1 - std::cos(cap));
  const double expected = hole_area / (0.8660254 * sc.spacing * sc.spacing);
  std::cout << "[upsample] selection on a scan with a hole: kept " << kept << " of " << sc.upsampled.size()
            << " up-sampled points (" << kept / expected << " of the hole's count at the scan density), " << outside
            << " outside the hole (+2 spacings)\n";
  CHECK(double(outside) < 0.01 * double(kept));
  CHECK(double(kept) > 0.5 * expected);
  // The hole is covered by the scan and the kept points.
  std::vector<Point_3> merged = points_of(sc.scan), in_hole;
  for (auto it = sc.upsampled.begin(); it != first_removed; ++it) merged.push_back(it->first);
  for (const auto& p : sample_shape(Sphere(), 100000, 9))
    if (polar_angle(p.first) < cap) in_hole.push_back(p.first);
  const std::vector<double> d = nearest_within(merged, in_hole, 1.5 * sc.spacing);
  std::size_t covered = 0;
  for (double x : d) covered += std::isfinite(x) ? 1 : 0;
  CHECK(double(covered) > 0.99 * double(in_hole.size()));
}

TEST_CASE("select: on a complete scan almost nothing is selected", "[upsample]") {
  Scene sc = make_scene(0.0);
  const auto first_removed = ICon::select_upsampled_points(sc.upsampled, sc.scan, ICon::parameters::point_map(Pmap()),
                                                           ICon::parameters::point_map(Pmap()));
  const std::size_t kept = std::size_t(first_removed - sc.upsampled.begin());
  std::cout << "[upsample] selection on a complete scan: kept " << kept << " of " << sc.upsampled.size() << " ("
            << 100.0 * double(kept) / double(sc.upsampled.size()) << "%)\n";
  CHECK(double(kept) < 0.002 * double(sc.upsampled.size()));
}

TEST_CASE("select: the radius, measured (default 2 P_min versus others and the thesis' h / 200)", "[upsample]") {
  // For each radius: how much of the hole the merged set covers (completeness gained) and how
  // many points are merged outside the hole, i.e. onto the scan's own samples (where they would
  // smooth its details). The default must cover the hole and merge almost nothing elsewhere.
  const double cap = 0.35;
  const Scene base = make_scene(cap);
  std::vector<Point_3> in_hole, rim;
  for (const auto& p : sample_shape(Sphere(), 100000, 9)) {
    const double a = polar_angle(p.first);
    if (a < cap) in_hole.push_back(p.first);
  }
  struct Row {
    double factor;
    double cov, cov_wide;
    std::size_t outside, kept;
  };
  std::vector<Row> rows;
  const double thesis = base.h / 200.0;
  for (double f : {thesis / base.spacing, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0}) {
    Point_with_normal_vector up = base.upsampled;
    const auto first_removed = ICon::select_upsampled_points(
        up, base.scan, ICon::parameters::point_map(Pmap()).selection_radius(f * base.spacing),
        ICon::parameters::point_map(Pmap()));
    std::vector<Point_3> merged = points_of(base.scan);
    std::size_t outside = 0;
    for (auto it = up.begin(); it != first_removed; ++it) {
      merged.push_back(it->first);
      outside += polar_angle(it->first) > cap + 0.5 * base.spacing ? 1 : 0;
    }
    const std::vector<double> d = nearest_within(merged, in_hole, 1.5 * base.spacing);
    std::size_t covered = 0, covered_wide = 0;
    for (double x : d) {
      covered += x <= 0.75 * base.spacing ? 1 : 0;
      covered_wide += std::isfinite(x) ? 1 : 0;
    }
    rows.push_back({f, double(covered) / double(in_hole.size()), double(covered_wide) / double(in_hole.size()), outside,
                    std::size_t(first_removed - up.begin())});
    std::cout << "[upsample] selection radius " << f << " P_min" << (f < 0.2 ? " (thesis h/200)" : "") << ": kept "
              << rows.back().kept << ", merged outside the hole " << outside << " ("
              << 100.0 * double(outside) / double(base.scan.size()) << "% of the scan), hole covered within 0.75 P_min "
              << rows.back().cov << ", within 1.5 P_min " << rows.back().cov_wide << "\n";
  }
  // Thesis' radius: merges the up-sampled set almost everywhere (erratum E9).
  CHECK(double(rows[0].outside) > 0.5 * double(base.scan.size()));
  // Default (2 P_min): hole covered, almost nothing merged onto the scan.
  CHECK(rows[4].cov > 0.85);  // a ring of about (2 - 0.75) P_min along the rim stays open
  CHECK(rows[4].cov_wide > 0.99);
  CHECK(double(rows[4].outside) < 0.001 * double(base.scan.size()));
  // 1 P_min already merges points between the scan's noisy samples, 0.5 P_min about as many as the scan.
  CHECK(rows[2].outside > 10 * std::max<std::size_t>(rows[4].outside, 1));
  CHECK(double(rows[1].outside) > 0.5 * double(base.scan.size()));
}

TEST_CASE("select: anchors get no up-sampled point next to them", "[upsample]") {
  const double cap = 0.35;
  Scene sc = make_scene(cap);
  // Anchor the scan points of one side of the rim (x > 0).
  std::vector<std::tuple<Point_3, Vector_3, bool>> scan;
  for (const auto& p : sc.scan)
    scan.emplace_back(p.first, p.second, p.first.x() > 0 && polar_angle(p.first) < cap + 0.3);
  using T = std::tuple<Point_3, Vector_3, bool>;
  Point_with_normal_vector plain = sc.upsampled;
  const auto np_in = ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, T>());
  const auto end_plain = ICon::select_upsampled_points(plain, scan, ICon::parameters::point_map(Pmap()), np_in);
  const auto end_anchored =
      ICon::select_upsampled_points(sc.upsampled, scan, ICon::parameters::point_map(Pmap()),
                                    np_in.point_is_constrained_map(CGAL::Nth_of_tuple_property_map<2, T>()));
  // A kept point's nearest scan point is never an anchor (brute force).
  std::size_t violations = 0;
  for (auto it = sc.upsampled.begin(); it != end_anchored; ++it) {
    double best = std::numeric_limits<double>::infinity();
    bool anchor = false;
    for (const auto& s : scan) {
      const double d = CGAL::squared_distance(it->first, std::get<0>(s));
      if (d < best) {
        best = d;
        anchor = std::get<2>(s);
      }
    }
    violations += anchor ? 1 : 0;
  }
  CHECK(violations == 0);
  CHECK(end_anchored - sc.upsampled.begin() < end_plain - plain.begin());
  CHECK(end_anchored - sc.upsampled.begin() > 0);
}

TEST_CASE("select: thesis_literal mode, partition order, bad input, range types", "[upsample]") {
  Scene sc = make_scene(0.35);
  const Point_with_normal_vector original = sc.upsampled;
  // thesis_literal with neighbor_radius R = h / 2 equals selection_radius(h / 200).
  Point_with_normal_vector a = original, b = original;
  const auto ea = ICon::select_upsampled_points(a, sc.scan,
                                                ICon::parameters::point_map(Pmap())
                                                    .selection_mode(ICon::Selection_mode::THESIS_LITERAL)
                                                    .neighbor_radius(sc.h / 2),
                                                ICon::parameters::point_map(Pmap()));
  const auto eb =
      ICon::select_upsampled_points(b, sc.scan, ICon::parameters::point_map(Pmap()).selection_radius(sc.h / 200),
                                    ICon::parameters::point_map(Pmap()));
  CHECK(ea - a.begin() == eb - b.begin());
  CHECK(a == b);
  // Stable partition: the kept points in their original order, then the removed ones.
  Point_with_normal_vector c = original;
  const auto ec = ICon::select_upsampled_points(c, sc.scan, ICon::parameters::point_map(Pmap()),
                                                ICon::parameters::point_map(Pmap()));
  std::size_t j = 0;
  bool ordered = true;
  for (auto it = c.begin(); it != ec; ++it) {
    while (j < original.size() && original[j] != *it) ++j;
    ordered = ordered && j < original.size();
  }
  CHECK(ordered);
  CHECK(std::is_permutation(c.begin(), c.end(), original.begin()));

  // Bad input: nothing changes.
  Point_with_normal_vector d = original;
  Point_with_normal_vector empty;
  CHECK_THROWS_AS(
      ICon::select_upsampled_points(d, empty, ICon::parameters::point_map(Pmap()), ICon::parameters::point_map(Pmap())),
      ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::select_upsampled_points(d, sc.scan, ICon::parameters::point_map(Pmap()).selection_radius(0.0),
                                                ICon::parameters::point_map(Pmap())),
                  ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::select_upsampled_points(d, sc.scan, ICon::parameters::point_map(Pmap()).selection_radius(-1.0),
                                                ICon::parameters::point_map(Pmap())),
                  ICon::Invalid_input);
  CHECK_THROWS_AS(
      ICon::select_upsampled_points(
          d, sc.scan, ICon::parameters::point_map(Pmap()).selection_mode(ICon::Selection_mode::THESIS_LITERAL),
          ICon::parameters::point_map(Pmap())),
      ICon::Invalid_input);
  CHECK_THROWS_AS(
      ICon::select_upsampled_points(
          d, sc.scan,
          ICon::parameters::point_map(Pmap()).selection_radius(0.1).selection_mode(ICon::Selection_mode::INPUT_SPACING),
          ICon::parameters::point_map(Pmap())),
      ICon::Invalid_input);
  {
    Point_with_normal_vector dup(50, sc.scan[0]);
    CHECK_THROWS_AS(
        ICon::select_upsampled_points(d, dup, ICon::parameters::point_map(Pmap()), ICon::parameters::point_map(Pmap())),
        ICon::Invalid_input);
    Point_with_normal_vector bad = d;
    bad[5].first = Point_3(std::numeric_limits<double>::quiet_NaN(), 0, 0);
    const Point_with_normal_vector bad_copy = bad;
    CHECK_THROWS_AS(ICon::select_upsampled_points(bad, sc.scan, ICon::parameters::point_map(Pmap()),
                                                  ICon::parameters::point_map(Pmap())),
                    ICon::Invalid_input);
    CHECK(bad.size() == bad_copy.size());
  }
  CHECK(d == original);

  // Range types: vectors of Point_3, CGAL::Point_set_3 (input and up-sampled), tuples give the same selection.
  std::vector<Point_3> up_points = points_of(original), scan_points = points_of(sc.scan);
  const auto ep = ICon::select_upsampled_points(up_points, scan_points);
  CHECK(std::size_t(ep - up_points.begin()) == std::size_t(ec - c.begin()));
  CGAL::Point_set_3<Point_3> ps_up, ps_scan;
  for (const auto& p : original) ps_up.insert(p.first);
  for (const auto& p : sc.scan) ps_scan.insert(p.first);
  const auto eps = ICon::select_upsampled_points(ps_up, ps_scan);
  CHECK(std::size_t(std::distance(ps_up.begin(), eps)) == std::size_t(ec - c.begin()));
  ps_up.remove(eps, ps_up.end());
  ps_up.collect_garbage();
  bool same = ps_up.size() == std::size_t(ec - c.begin());
  for (std::size_t i = 0; same && i < ps_up.size(); ++i)
    same = ps_up.point(*(ps_up.begin() + std::ptrdiff_t(i))) == c[i].first;
  CHECK(same);
  using T = std::tuple<Point_3, int>;
  std::vector<T> tup;
  for (const auto& p : original) tup.emplace_back(p.first, 1);
  const auto et = ICon::select_upsampled_points(tup, scan_points,
                                                ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, T>()));
  CHECK(std::size_t(et - tup.begin()) == std::size_t(ec - c.begin()));
  std::vector<Sample> mine;
  for (const auto& p : original) mine.push_back({{p.first.x(), p.first.y(), p.first.z()}, 7});
  const auto em = ICon::select_upsampled_points(mine, sc.scan, ICon::parameters::point_map(Sample_map()),
                                                ICon::parameters::point_map(Pmap()));
  CHECK(std::size_t(em - mine.begin()) == std::size_t(ec - c.begin()));
  bool same_order = true;
  for (std::size_t i = 0; i < std::size_t(em - mine.begin()); ++i)
    same_order = same_order && get(Sample_map(), mine[i]) == c[i].first && mine[i].tag == 7;
  CHECK(same_order);
}

// The measurement behind the default radius on simulated scans of CGAL's meshes (hidden: about 40 s
// per mesh; run with `"[.selection_radius_scans]"`). Scan: 3 viewpoints, 200 x 200 jittered rays,
// depth noise 0.05% of the diagonal; particles: OAWLOP, 5%; up-sampled to the scan's P_min; for each
// radius, the completeness of scan + selected and the mean distances (% of the diagonal). The
// figures are in doc/Iterative_consolidation/upsampling.md.
TEST_CASE("select: radius measured on simulated scans of CGAL's meshes", "[.selection_radius_scans]") {
  for (const char* name : {"cow", "elk"}) {
    const auto mesh = load_development_mesh(name);
    REQUIRE(mesh);
    const Mesh_reference ref(*mesh);
    Scanner_options o;
    o.n_viewpoints = 3;
    o.grid_resolution = 200;
    o.depth_noise = 0.0005;
    o.jitter = true;
    o.seed = 3;
    const Scan sc = scan(*mesh, o);
    const Point_with_normal_vector P = sc.points_with_normals();
    const double pmin = p_min(sc.points);
    Point_with_normal_vector X, U;
    ICon::wlop_simplify_and_regularize(P, std::back_inserter(X), pn);
    ICon::internal::Vec3_array xv;
    for (const auto& p : X) xv.emplace_back(p.first.x(), p.first.y(), p.first.z());
    ICon::internal::Kd_tree tree;
    tree.build(xv.data(), xv.size());
    const double h = 2 * ICon::internal::mean_knn_spacing<CGAL::Sequential_tag>(xv, tree, 20);
    ICon::upsample_point_set(X, std::back_inserter(U), pn.target_spacing(pmin));
    const Completeness c0 = completeness(sc.points, ref);
    std::cout << "[upsample] " << name << ": scan " << P.size() << ", particles " << X.size() << ", up-sampled "
              << U.size() << "; scan completeness " << c0.at_half_percent << " / " << c0.at_one_percent
              << ", mean distance " << 100 * accuracy(sc.points, ref).mean << "% diag\n";
    for (double f : {h / 200 / pmin, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0}) {
      Point_with_normal_vector u = U;
      const auto e = ICon::select_upsampled_points(u, P, ICon::parameters::point_map(Pmap()).selection_radius(f * pmin),
                                                   ICon::parameters::point_map(Pmap()));
      std::vector<Point_3> merged = sc.points, sel;
      for (auto it = u.begin(); it != e; ++it) {
        merged.push_back(it->first);
        sel.push_back(it->first);
      }
      const Completeness c = completeness(merged, ref);
      std::cout << "  r = " << f << " P_min: selected " << sel.size() << " ("
                << 100.0 * double(sel.size()) / double(P.size()) << "% of the scan), completeness " << c.at_half_percent
                << " / " << c.at_one_percent << ", mean distance of the selected " << 100 * accuracy(sel, ref).mean
                << "%, of the merged set " << 100 * accuracy(merged, ref).mean << "% diag\n";
    }
    CHECK(c0.at_half_percent < 1.0);
  }
}

}  // namespace test_select_upsampled_points_cpp
