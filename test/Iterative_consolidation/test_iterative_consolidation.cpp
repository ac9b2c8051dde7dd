// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Tests of ICon::iterative_consolidation (the driver, Algorithm 1), end to end against ground
// truth: simulated scans (support/scanner.h) of CGAL meshes with occlusion holes, depth noise and
// outliers, measured with support/metrics.h, beside CGAL's WLOP consolidation ("CON":
// wlop_simplify_and_regularize_point_set, jet normals, MST orientation) run in the same test.
#include <Iterative_consolidation/iterative_consolidation.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/orient_normals_engine.h>
#include <Iterative_consolidation/internal/poisson_implicit.h>

#include <support/metrics.h>
#include <support/scanner.h>

#include <CGAL/Point_set_3.h>
#include <CGAL/Random.h>
#include <CGAL/jet_estimate_normals.h>
#include <CGAL/mst_orient_normals.h>
#include <CGAL/property_map.h>
#include <CGAL/wlop_simplify_and_regularize_point_set.h>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <random>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_iterative_consolidation_cpp {

using namespace ICon_test;

namespace {

using Pmap = CGAL::First_of_pair_property_map<Point_with_normal>;
using Nmap = CGAL::Second_of_pair_property_map<Point_with_normal>;

auto maps() {
  return ICon::parameters::point_map(Pmap()).normal_map(Nmap());
}

struct Scanned {
  Surface_mesh mesh;
  Scan scan;
  std::vector<Point_with_normal> points;  // positions, zero normals (a raw scan has none)
};

Scanned make_scan(const std::string& name, double noise, double outliers, std::size_t resolution) {
  std::optional<Surface_mesh> mesh = load_development_mesh(name);
  REQUIRE(mesh);
  Scanner_options so;
  so.n_viewpoints = 4;
  so.grid_resolution = resolution;
  so.depth_noise = noise;
  so.outlier_fraction = outliers;
  so.n_clusters = 3;
  so.cluster_size = 30;
  so.seed = 1;
  Scanned s{*mesh, scan(*mesh, so), {}};
  for (const Point_3& p : s.scan.points) s.points.emplace_back(p, Vector_3(0, 0, 0));
  return s;
}

/// CGAL's WLOP consolidation: wlop_simplify_and_regularize_point_set (defaults), jet normals and
/// MST orientation (k = 18), the CON pipeline of the thesis' comparisons.
std::vector<Point_with_normal> cgal_consolidation(const std::vector<Point_with_normal>& scan) {
  std::vector<Point_3> pts, out;
  for (const auto& p : scan) pts.push_back(p.first);
  CGAL::wlop_simplify_and_regularize_point_set<CGAL::Parallel_tag>(pts, std::back_inserter(out));
  std::vector<Point_with_normal> r;
  for (const Point_3& p : out) r.emplace_back(p, Vector_3(0, 0, 1));
  CGAL::jet_estimate_normals<CGAL::Parallel_tag>(r, 18, CGAL::parameters::point_map(Pmap()).normal_map(Nmap()));
  CGAL::mst_orient_normals(r, 18, CGAL::parameters::point_map(Pmap()).normal_map(Nmap()));
  return r;
}

bool same(const std::vector<Point_with_normal>& a, const std::vector<Point_with_normal>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].first != b[i].first || a[i].second != b[i].second) return false;
  return true;
}

/// n exact samples of the unit sphere (exact normals), uniform at random, skipping those with
/// skip(z): a scan with a hole of a known shape, whose APSS is the sphere itself.
std::vector<Point_with_normal> random_unit_sphere(std::size_t n, std::uint64_t seed,
                                                  const std::function<bool(double)>& skip) {
  std::vector<Point_with_normal> out;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  while (out.size() < n) {
    const double z = 2.0 * uni(rng) - 1.0, t = 6.283185307179586 * uni(rng);
    if (skip(z)) continue;
    const double r = std::sqrt(1.0 - z * z);
    out.emplace_back(Point_3(r * std::cos(t), r * std::sin(t), z), Vector_3(r * std::cos(t), r * std::sin(t), z));
  }
  return out;
}

/// The points of an even (Fibonacci lattice) n-point sampling of the unit sphere with keep(z),
/// appended to P with their exact normals to N.
void fibonacci_unit_sphere(std::size_t n, const std::function<bool(double)>& keep, ICon::internal::Vec3_array& P,
                           ICon::internal::Vec3_array& N) {
  const double golden = 3.14159265358979323846 * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * double(i) + 1.0) / double(n);
    if (!keep(z)) continue;
    const double r = std::sqrt(1.0 - z * z), t = golden * double(i);
    P.push_back(ICon::internal::Vec3(r * std::cos(t), r * std::sin(t), z));
    N.push_back(P.back());
  }
}

/// The CGAL points of an array of Vec3 (for the evaluation's metrics).
std::vector<Point_3> cgal_points(const ICon::internal::Vec3_array& v) {
  std::vector<Point_3> r;
  for (const ICon::internal::Vec3& p : v) r.emplace_back(p.x(), p.y(), p.z());
  return r;
}

/// The rim extension with the parallel tag gives the sequential run's points and normals bit for
/// bit, and its counts of interpolated points and pocket centres where the caller has them.
void check_rims_same_in_parallel(const ICon::internal::Vec3_array& P, const ICon::internal::Vec3_array& N,
                                 const std::vector<std::uint8_t>& centres, const std::vector<std::uint8_t>& blocked,
                                 double support, const ICon::internal::Rim_extension_settings& rs,
                                 const ICon::internal::Vec3_array& out, const ICon::internal::Vec3_array& out_n,
                                 std::optional<std::size_t> interpolated, std::optional<std::size_t> pockets) {
  ICon::internal::Vec3_array par, par_n;
  std::size_t par_interpolated = 0, par_pockets = 0;
  REQUIRE(ICon::internal::extend_rims<CGAL::Parallel_if_available_tag>(
      P, N, centres, blocked, support, rs, par, par_n, [] { return true; }, &par_interpolated, &par_pockets));
  CHECK(par == out);
  CHECK(par_n == out_n);
  if (interpolated) CHECK(par_interpolated == *interpolated);
  if (pockets) CHECK(par_pockets == *pockets);
}

/// Fraction of `samples` with a point of P or `added` within `radius` (a hole's coverage).
double covered_fraction(const ICon::internal::Vec3_array& P, const ICon::internal::Vec3_array& added,
                        const std::vector<Point_3>& samples, double radius) {
  std::vector<Point_3> q = cgal_points(P);
  for (const ICon::internal::Vec3& p : added) q.emplace_back(p.x(), p.y(), p.z());
  const std::vector<double> d = nearest_within(q, samples, radius);
  std::size_t c = 0;
  for (double x : d) c += std::isfinite(x) ? 1 : 0;
  return double(c) / double(samples.size());
}

}  // namespace

TEST_CASE("iterative_consolidation against ground truth and CGAL's WLOP consolidation on scans of cow and bear",
          "[consolidation]") {
  for (const std::string name : {"cow", "bear"}) {
    INFO(name);
    Scanned s = make_scan(name, 0.0025, 0.02, 220);
    const Mesh_reference ref(s.mesh);
    const double diag = bbox_diagonal(ref);
    std::vector<Point_3> inliers;
    for (std::size_t i = 0; i < s.scan.points.size(); ++i)
      if (!s.scan.is_outlier[i]) inliers.push_back(s.scan.points[i]);
    const Accuracy raw_inlier_accuracy = accuracy(inliers, ref);
    const Cloud_report raw = evaluate(s.points, ref);
    const Cloud_report con = evaluate(cgal_consolidation(s.points), ref);

    std::vector<Point_with_normal> ours = s.points;
    const ICon::Consolidation_report rep = ICon::iterative_consolidation(ours, maps());
    const Cloud_report r = evaluate(ours, ref);
    std::printf(
        "%s (%zu points, diag %.3f): completeness@1%% raw %.4f CON %.4f ours %.4f | far > 1%% raw %.3f%% "
        "ours %.3f%% | mean distance raw inliers %.4f%% ours %.4f%% | outward %.4f | %zu iterations, "
        "%zu removed, %zu added, %.2f s\n",
        name.c_str(), s.points.size(), diag, raw.completeness.at_one_percent, con.completeness.at_one_percent,
        r.completeness.at_one_percent, 100 * raw.outlier_fraction, 100 * r.outlier_fraction,
        100 * raw_inlier_accuracy.mean, 100 * r.accuracy.mean, r.normals.orientation_consistency, rep.iterations.size(),
        rep.removed_input_points, rep.added_points, rep.time_total);
    CHECK(rep.output_points == ours.size());
    CHECK(rep.output_points == s.points.size() - rep.removed_input_points + rep.added_points);
    CHECK(rep.added_points > 0);
    CHECK(r.completeness.at_one_percent > raw.completeness.at_one_percent);
    CHECK(r.completeness.at_one_percent > con.completeness.at_one_percent);
    // Issue 12: at least 99% outward. With the MST orientation of the raw scan's PCA normals the cow
    // was at 98.92% (the horns' patches flipped); the priority policy, the default, gives 99.2%.
    CHECK(r.normals.orientation_consistency >= 0.99);
    CHECK(r.accuracy.mean <= 1.25 * raw_inlier_accuracy.mean);
    // Points farther than 1% of the diagonal from the mesh: at most 0.2% of the output (issue 12;
    // measured 0.18% on the cow, 0.19% on the bear, from 2.2% and 2.1% in the scans).
    CHECK(r.outlier_fraction <= 0.002);
  }
}

TEST_CASE("iterative_consolidation is deterministic across concurrency tags", "[consolidation]") {
  Scanned s = make_scan("cow", 0.003, 0.01, 120);
  std::vector<Point_with_normal> a = s.points, b = s.points;
  const auto ra = ICon::iterative_consolidation<CGAL::Sequential_tag>(a, maps().random_seed(7));
  const auto rb = ICon::iterative_consolidation<CGAL::Parallel_tag>(b, maps().random_seed(7));
  CHECK(ra.iterations.size() == rb.iterations.size());
  CHECK(ra.added_points == rb.added_points);
  CHECK(same(a, b));
  // Run after run too, with the heap in another state: the hole closure included (CGAL's Poisson
  // class, used by the closure before session 20, ordered its refinement by address).
  CHECK(ra.closed_hole_points > 0);
  std::vector<void*> heap_blocks;
  for (std::size_t i = 0; i < 64; ++i) heap_blocks.push_back(std::malloc(1 + (i * 7919) % 5000));
  std::vector<Point_with_normal> again = s.points;
  ICon::iterative_consolidation<CGAL::Parallel_tag>(again, maps().random_seed(7));
  for (void* p : heap_blocks) std::free(p);
  CHECK(same(a, again));
  // Another seed gives another (valid) result.
  std::vector<Point_with_normal> c = s.points;
  ICon::iterative_consolidation(c, maps().random_seed(8));
  CHECK(!same(a, c));
}

TEST_CASE("iterative_consolidation: a cancel leaves the points unchanged, progress is monotone", "[consolidation]") {
  Scanned s = make_scan("bear", 0.003, 0.01, 120);
  for (const double stop_at : {0.0, 0.05, 0.5, 0.9}) {
    INFO(stop_at);
    std::vector<Point_with_normal> p = s.points;
    double last = -1.0;
    bool monotone = true;
    std::function<bool(double)> cb = [&](double f) {
      monotone = monotone && f >= last && f <= 1.0;
      last = f;
      return f < stop_at;
    };
    CHECK_THROWS_AS(ICon::iterative_consolidation(p, maps().callback(cb)), ICon::Operation_cancelled);
    CHECK(same(p, s.points));
    CHECK(monotone);
  }
  std::vector<Point_with_normal> p = s.points;
  double last = -1.0;
  std::function<bool(double)> cb = [&](double f) {
    CHECK(f >= last);
    last = f;
    return true;
  };
  ICon::iterative_consolidation(p, maps().callback(cb));
  CHECK(last == 1.0);
}

TEST_CASE("iterative_consolidation: the termination rule stops early on a complete sampling", "[consolidation]") {
  // A complete, even (Fibonacci lattice), noise-free sampling of the unit sphere with exact normals:
  // nothing to fill. (A random, Poisson sampling is not complete at the scale of the selection
  // radius, 1.5 times the mean nearest-neighbour distance: part of its area has no sample that
  // close, and the driver fills those gaps.)
  auto fibonacci = [](std::size_t n) {
    std::vector<Point_with_normal> v;
    const double golden = 3.14159265358979323846 * (3.0 - std::sqrt(5.0));
    for (std::size_t i = 0; i < n; ++i) {
      const double z = 1.0 - (2.0 * double(i) + 1.0) / double(n);
      const double r = std::sqrt(1.0 - z * z), t = golden * double(i);
      v.emplace_back(Point_3(r * std::cos(t), r * std::sin(t), z), Vector_3(r * std::cos(t), r * std::sin(t), z));
    }
    return v;
  };
  std::vector<Point_with_normal> p = fibonacci(20000);
  const std::size_t n = p.size();
  const ICon::Consolidation_report rep = ICon::iterative_consolidation(p, maps());
  std::printf("complete sphere: %zu iterations, %zu added (%.3f%%), %zu removed, termination %d\n",
              rep.iterations.size(), rep.added_points, 100.0 * double(rep.added_points) / double(n),
              rep.removed_input_points, int(rep.termination));
  CHECK(rep.input_normals_used);
  CHECK(rep.iterations.size() <= 2);
  CHECK(rep.termination != ICon::Consolidation_termination::MAXIMUM_ITERATIONS);
  CHECK(double(rep.added_points) <= 0.01 * double(n));
  CHECK(rep.removed_input_points <= n / 1000);
  // The cap alone: one iteration.
  std::vector<Point_with_normal> q = fibonacci(20000);
  const auto one = ICon::iterative_consolidation(q, maps().maximum_number_of_iterations(1));
  CHECK(one.iterations.size() == 1);
  CHECK(one.termination == ICon::Consolidation_termination::MAXIMUM_ITERATIONS);
}

TEST_CASE("iterative_consolidation: the added points are projected onto the scanned surface", "[consolidation]") {
  // Exact samples of the unit sphere with exact normals, drawn at random (a Poisson sampling has
  // gaps wider than the selection radius, which the driver fills) with a polar cap missing: the
  // APSS of such points is the sphere itself (an algebraic sphere fits exact samples exactly), so
  // a projected added point lies on it up to rounding, while the up-sampled particle surface
  // (WLOP-relaxed particles, PN triangles) does not.
  const std::vector<Point_with_normal> holed = random_unit_sphere(8000, 12, [](double z) { return z > 0.8; });
  auto radial_errors = [&](const std::vector<Point_with_normal>& out, std::size_t kept) {
    std::vector<double> e;
    for (std::size_t i = kept; i < out.size(); ++i)
      e.push_back(std::abs(std::sqrt(out[i].first.x() * out[i].first.x() + out[i].first.y() * out[i].first.y() +
                                     out[i].first.z() * out[i].first.z()) -
                           1.0));
    return e;
  };
  std::vector<Point_with_normal> projected = holed, unprojected = holed;
  // (the hole closure off in both: it would close the cap on a Poisson implicit, not on the APSS)
  const auto rp = ICon::iterative_consolidation(projected, maps().close_holes(false));
  const auto ru = ICon::iterative_consolidation(unprojected, maps().project_added_points(false).close_holes(false));
  const std::size_t kept_p = projected.size() - rp.added_points, kept_u = unprojected.size() - ru.added_points;
  REQUIRE(rp.removed_input_points == 0);
  REQUIRE(ru.removed_input_points == 0);
  const std::vector<double> ep = radial_errors(projected, kept_p), eu = radial_errors(unprojected, kept_u);
  REQUIRE(ep.size() > 50);
  REQUIRE(eu.size() > 50);
  const double mean_p = detail::mean_of(ep), mean_u = detail::mean_of(eu);
  std::size_t on_sphere = 0;
  for (double x : ep) on_sphere += x <= 1e-9 ? 1 : 0;
  std::printf(
      "holed sphere: added %zu projected (mean |r - 1| %.3g, max %.3g, %zu within 1e-9), %zu unprojected "
      "(mean %.3g, max %.3g)\n",
      ep.size(), mean_p, *std::max_element(ep.begin(), ep.end()), on_sphere, eu.size(), mean_u,
      *std::max_element(eu.begin(), eu.end()));
  CHECK(mean_u > 1e-4);  // the particle surface is off the sphere: the comparison means something
  CHECK(mean_p <= 0.01 * mean_u);
  CHECK(double(on_sphere) >= 0.95 * double(ep.size()));
  // Normals of the projected points: the sphere's, outward.
  for (std::size_t i = kept_p; i < projected.size(); ++i) {
    const Vector_3 r = projected[i].first - CGAL::ORIGIN;
    CHECK(projected[i].second * r / std::sqrt(r.squared_length() * projected[i].second.squared_length()) > 1.0 - 1e-9);
  }
}

TEST_CASE("iterative_consolidation: a selected point with no surface of the scan under it is not added",
          "[consolidation]") {
  // The unit sphere without the band |z| < 0.12 (0.24 wide, about 6 input spacings), exact samples
  // and normals: the particles' PN triangles span the band, so some selected points lie farther
  // than the APSS support from every input point (measured: 1234 with this seed; bands 0.12 and
  // 0.2 wide gave 0 and 184). Those are counted and dropped; every point the loop adds is on the sphere
  // (projected: the APSS of exact samples is the sphere). Kept at their PN positions, as before,
  // they were not (mean |r - 1| of the unprojected points: see the test above).
  const std::vector<Point_with_normal> holed = random_unit_sphere(8000, 5, [](double z) { return std::abs(z) < 0.12; });
  std::vector<Point_with_normal> out = holed;
  // (the hole closure off: its points lie on a Poisson implicit, not on the APSS; the band is an
  // annulus, which it leaves open anyway)
  const auto rep = ICon::iterative_consolidation(out, maps().number_of_rim_extension_steps(0).close_holes(false));
  std::size_t unsupported = 0, selected = 0;
  for (const auto& it : rep.iterations) {
    unsupported += it.unsupported_points;
    selected += it.selected_points;
  }
  std::size_t off_sphere = 0;
  double worst = 0.0;
  for (std::size_t i = out.size() - rep.added_points; i < out.size(); ++i) {
    const double e = std::abs(std::sqrt((out[i].first - CGAL::ORIGIN).squared_length()) - 1.0);
    worst = std::max(worst, e);
    off_sphere += e > 1e-9 ? 1 : 0;
  }
  std::printf("band: %zu selected points added, %zu unsupported dropped, %zu added off the sphere (max %.3g)\n",
              selected, unsupported, off_sphere, worst);
  CHECK(unsupported > 0);                                      // the case is exercised
  CHECK(rep.densified_rim_points == 0);                        // no rim extension, so none after the densification
  CHECK(rep.added_points == selected + rep.densified_points);  // the densification's are projected too
  CHECK(selected > 0);
  CHECK(off_sphere == 0);
  // Without the projection nothing is dropped.
  std::vector<Point_with_normal> plain = holed;
  const auto rep_plain =
      ICon::iterative_consolidation(plain, maps().number_of_rim_extension_steps(0).project_added_points(false));
  for (const auto& it : rep_plain.iterations) CHECK(it.unsupported_points == 0);
}

TEST_CASE("iterative_consolidation: the rim extension fills a narrow strip and stops at an open border",
          "[consolidation]") {
  using namespace ICon::internal;
  const auto fibonacci = fibonacci_unit_sphere;
  auto support_of = [](const Vec3_array& P) {
    return support_over_l_avg * order_independent_mean_knn_spacing<CGAL::Sequential_tag>(P, l_avg_neighbors);
  };
  // The engine on a band |z| < 0.06 removed (5 spacings wide: two rims facing each other). On
  // these exact samples the driver's loop fills the band itself, so the engine is called alone.
  const double w = 0.06;
  Vec3_array P, N;
  fibonacci(
      20000, [&](double z) { return std::abs(z) >= w; }, P, N);
  Kd_tree tree(P.data(), P.size());
  const double spacing = nearest_neighbor_stats<CGAL::Sequential_tag>(P, tree).mean;
  Rim_extension_settings rs;
  rs.step = consolidation_default_selection_radius_over_spacing * spacing;
  rs.min_separation = spacing;
  const std::vector<std::uint8_t> all(P.size(), 1), none;
  const double strip_support = support_of(P);
  Vec3_array out, out_n;
  REQUIRE(extend_rims<CGAL::Sequential_tag>(P, N, all, none, strip_support, rs, out, out_n, [] { return true; }));
  REQUIRE(out.size() > 250);  // more than one rim's circumference (about 260 spacings)
  double worst_radius = 0.0, worst_normal = 1.0, nearest_min = 1e300, nearest_max = 0.0, closest_pair = 1e300;
  std::size_t in_strip = 0;
  const std::vector<Point_3> scan_points = cgal_points(P), rim_points = cgal_points(out);
  const std::vector<double> to_scan = nearest_within(scan_points, rim_points, 1.0);
  for (std::size_t i = 0; i < out.size(); ++i) {
    worst_radius = std::max(worst_radius, std::abs(out[i].norm() - 1.0));
    worst_normal = std::min(worst_normal, out_n[i].dot(out[i]) / (out_n[i].norm() * out[i].norm()));
    in_strip += std::abs(out[i].z()) < w ? 1 : 0;
    nearest_min = std::min(nearest_min, to_scan[i]);
    nearest_max = std::max(nearest_max, to_scan[i]);
    for (std::size_t j = 0; j < i; ++j) closest_pair = std::min(closest_pair, (out[i] - out[j]).norm());
  }
  // Coverage of the band: fine samples of it with a point within one spacing.
  Vec3_array band_v, band_n;
  fibonacci(
      400000, [&](double z) { return std::abs(z) < w; }, band_v, band_n);
  const std::vector<Point_3> band = cgal_points(band_v);
  auto covered = [&](const std::vector<Point_3>& q) {
    const std::vector<double> d = nearest_within(q, band, spacing);
    std::size_t c = 0;
    for (double x : d) c += std::isfinite(x) ? 1 : 0;
    return double(c) / double(band.size());
  };
  std::vector<Point_3> both = scan_points;
  both.insert(both.end(), rim_points.begin(), rim_points.end());
  const double c0 = covered(scan_points), c1 = covered(both);
  std::printf(
      "strip on a sphere: %zu rim points (%zu in the strip), max ||p| - 1| %.3g, min normal cosine %.12f, nearest "
      "scan point %.3f-%.3f steps, closest pair %.3f spacings; strip covered within one spacing %.1f%% -> %.1f%%\n",
      out.size(), in_strip, worst_radius, worst_normal, nearest_min / rs.step, nearest_max / rs.step,
      closest_pair / spacing, 100.0 * c0, 100.0 * c1);
  CHECK(in_strip == out.size());
  CHECK(worst_radius <= 1e-9);
  CHECK(worst_normal >= 1.0 - 1e-9);
  CHECK(nearest_min >= rim_extension_clearance_ratio * rs.step * (1.0 - 1e-12));
  CHECK(nearest_max <= 1.5 * rs.step);
  CHECK(closest_pair >= spacing * (1.0 - 1e-12));
  CHECK(c1 >= c0 + 0.3);

  // An open border: a hemisphere's rim has no far side, so nothing is added; without the far-side
  // test (across_neighbors = 0) the rim grows past the equator.
  Vec3_array H, HN;
  fibonacci(
      20000, [](double z) { return z > 0.0; }, H, HN);
  const std::vector<std::uint8_t> all_h(H.size(), 1);
  const double half_support = support_of(H);
  Vec3_array hout, hout_n;
  REQUIRE(extend_rims<CGAL::Sequential_tag>(H, HN, all_h, none, half_support, rs, hout, hout_n, [] { return true; }));
  const std::size_t with_test = hout.size();
  rs.across_neighbors = 0;
  REQUIRE(extend_rims<CGAL::Sequential_tag>(H, HN, all_h, none, half_support, rs, hout, hout_n, [] { return true; }));
  std::size_t below = 0;
  for (const Vec3& p : hout) below += p.z() < 0.0 ? 1 : 0;
  std::printf("hemisphere: %zu rim points; without the far-side test %zu, %zu below the equator\n", with_test,
              hout.size(), below);
  CHECK(with_test == 0);
  CHECK(below > 100);
  // Nor does the interpolation across holes grow it: nothing beyond the border surrounds a candidate.
  rs.across_neighbors = Rim_extension_settings().across_neighbors;
  rs.interpolation_reach = 0.45;
  Vec3_array iout, iout_n;
  REQUIRE(extend_rims<CGAL::Sequential_tag>(H, HN, all_h, none, half_support, rs, iout, iout_n, [] { return true; }));
  std::printf("hemisphere with the interpolation (reach 0.45): %zu rim points\n", iout.size());
  CHECK(iout.empty());
  rs.interpolation_reach = 0.0;
  // Blocked points (anchors, context) get no rim point next to them.
  Vec3_array bout, bout_n;
  const std::vector<std::uint8_t> blocked_all(P.size(), 1);
  rs.across_neighbors = Rim_extension_settings().across_neighbors;
  REQUIRE(
      extend_rims<CGAL::Sequential_tag>(P, N, all, blocked_all, strip_support, rs, bout, bout_n, [] { return true; }));
  CHECK(bout.empty());

  // The driver: on a scan, the rim points come after the loop's output, which they leave as it is.
  std::vector<Point_with_normal> hemisphere;
  for (std::size_t i = 0; i < H.size(); ++i)
    hemisphere.emplace_back(Point_3(H[i].x(), H[i].y(), H[i].z()), Vector_3(HN[i].x(), HN[i].y(), HN[i].z()));
  const auto rh = ICon::iterative_consolidation(hemisphere, maps());
  CHECK(rh.rim_extension_points == 0);
  Scanned s = make_scan("bear", 0.0025, 0.0, 160);
  std::vector<Point_with_normal> with_rim = s.points, without_rim = s.points;
  // (the densification and the hole closure off in both: their points depend on the rim points)
  const auto r1 = ICon::iterative_consolidation(with_rim, maps().densify_sparse_regions(false).close_holes(false));
  const auto r0 = ICon::iterative_consolidation(
      without_rim, maps().number_of_rim_extension_steps(0).densify_sparse_regions(false).close_holes(false));
  std::printf("bear scan: %zu rim points, %zu added by the loop, %.4f s\n", r1.rim_extension_points, r0.added_points,
              r1.time_rim_extension);
  CHECK(r0.rim_extension_points == 0);
  CHECK(r1.rim_extension_points > 20);
  REQUIRE(with_rim.size() == without_rim.size() + r1.rim_extension_points);
  CHECK(std::equal(without_rim.begin(), without_rim.end(), with_rim.begin()));
}

TEST_CASE("iterative_consolidation: the rim extension interpolates across a hole wider than its far-side test",
          "[consolidation]") {
  using namespace ICon::internal;
  // A cap of angular radius 0.3 removed from an even sampling of the unit sphere: a round hole 12
  // spacings in radius, wider than the far-side test's 128 neighbours reach (about 6 spacings), so
  // the plain rim extension adds almost nothing. The interpolating fit of exact sphere samples with
  // exact normals is the sphere itself.
  const double cap = std::cos(0.3);
  Vec3_array P, N;
  fibonacci_unit_sphere(
      20000, [&](double z) { return z <= cap; }, P, N);
  Kd_tree tree(P.data(), P.size());
  const double spacing = nearest_neighbor_stats<CGAL::Sequential_tag>(P, tree).mean;
  const double support =
      support_over_l_avg * order_independent_mean_knn_spacing<CGAL::Sequential_tag>(P, l_avg_neighbors);
  Rim_extension_settings rs;
  rs.step = consolidation_default_selection_radius_over_spacing * spacing;
  rs.min_separation = spacing;
  const std::vector<std::uint8_t> all(P.size(), 1), none;
  Vec3_array plain, plain_n, out, out_n;
  REQUIRE(extend_rims<CGAL::Sequential_tag>(P, N, all, none, support, rs, plain, plain_n, [] { return true; }));
  rs.interpolation_reach = 0.45;
  std::size_t interpolated = 0;
  REQUIRE(extend_rims<CGAL::Sequential_tag>(
      P, N, all, none, support, rs, out, out_n, [] { return true; }, &interpolated));
  double worst_radius = 0.0, worst_normal = 1.0, closest_pair = 1e300;
  std::size_t in_cap = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    worst_radius = std::max(worst_radius, std::abs(out[i].norm() - 1.0));
    worst_normal = std::min(worst_normal, out_n[i].dot(out[i]) / (out_n[i].norm() * out[i].norm()));
    in_cap += out[i].z() > cap ? 1 : 0;
    for (std::size_t j = 0; j < i; ++j) closest_pair = std::min(closest_pair, (out[i] - out[j]).norm());
  }
  // Coverage of the cap: fine samples of it with a point within two spacings.
  Vec3_array cap_v, cap_n;
  fibonacci_unit_sphere(
      400000, [&](double z) { return z > cap; }, cap_v, cap_n);
  const std::vector<Point_3> cap_points = cgal_points(cap_v);
  auto covered = [&](const Vec3_array& added) { return covered_fraction(P, added, cap_points, 2.0 * spacing); };
  const double c0 = covered(Vec3_array()), c_plain = covered(plain), c1 = covered(out);
  std::printf(
      "cap hole on a sphere: plain rim extension %zu points, with the interpolation %zu (%zu interpolated, %zu in the "
      "cap), max ||p| - 1| %.3g, min normal cosine %.12f, closest pair %.3f spacings; cap covered within two "
      "spacings %.1f%% -> %.1f%% (plain) -> %.1f%%\n",
      plain.size(), out.size(), interpolated, in_cap, worst_radius, worst_normal, closest_pair / spacing, 100.0 * c0,
      100.0 * c_plain, 100.0 * c1);
  CHECK(interpolated > 0);
  CHECK(interpolated <= out.size());
  CHECK(in_cap == out.size());
  CHECK(worst_radius <= 1e-9);
  CHECK(worst_normal >= 1.0 - 1e-9);
  CHECK(closest_pair >= spacing * (1.0 - 1e-12));
  // Measured: 24.6% -> 24.6% (plain: no point) -> 99.9%.
  CHECK(c1 >= 0.95);
  CHECK(c1 >= c_plain + 0.5);
  // The same points, bit for bit, in parallel.
  check_rims_same_in_parallel(P, N, all, none, support, rs, out, out_n, interpolated, std::nullopt);
}

TEST_CASE("iterative_consolidation: the interpolation across a saddle's hole falls back on a quadratic height field",
          "[consolidation]") {
  using namespace ICon::internal;
  // The saddle z = k (x^2 - y^2), k = 1.2, sampled on a staggered (x, y) grid of step 0.02 over
  // [-1, 1]^2 with exact normals, and a round hole of radius 0.3 (in x, y) centred at (0.45, 0).
  // No sphere has a saddle's normals (they turn in opposite senses along x and y), so the
  // interpolating sphere misfits; a quadratic height field over a tangent plane is exact in the
  // saddle's own frame and close to it in a tilted one.
  const double k = 1.2, hole = 0.3, cx = 0.45, grid = 0.02;
  auto on_saddle = [&](double x, double y) { return Vec3(x, y, k * (x * x - y * y)); };
  auto saddle_normal = [&](double x, double y) { return Vec3(-2.0 * k * x, 2.0 * k * y, 1.0).normalized(); };
  auto in_hole = [&](const Vec3& p) { return (p.x() - cx) * (p.x() - cx) + p.y() * p.y() < hole * hole; };
  auto height_error = [&](const Vec3& p) { return std::abs(p.z() - k * (p.x() * p.x() - p.y() * p.y())); };
  Vec3_array P, N;
  for (int j = 0; j * grid - 1.0 <= 1.0; ++j)
    for (int i = 0; i * grid - 1.0 <= 1.0; ++i) {
      const double x = -1.0 + (i + 0.5 * (j & 1)) * grid, y = -1.0 + j * grid;
      if (in_hole(Vec3(x, y, 0.0))) continue;
      P.push_back(on_saddle(x, y));
      N.push_back(saddle_normal(x, y));
    }
  Rim_extension_settings rs;
  rs.interpolation_reach = 0.45;

  // The fit alone: candidates in the hole, half a grid step above the surface along the normal of
  // the rim point (0.15, 0) (tilted by 20 degrees from the saddle's axis).
  Uniform_grid grid_of_p;
  grid_of_p.build(P.data(), P.size(), rs.interpolation_reach);
  rim_detail::Interpolation_buffers buffers;
  const Vec3 nc = saddle_normal(cx - hole, 0.0);
  double worst_error = 0.0, worst_cosine = 1.0;
  for (double dx : {0.0, 0.1, 0.2}) {
    const Vec3 q = on_saddle(cx - dx, 0.0) + 0.5 * grid * nc;
    Vec3 p, n;
    rs.interpolation_jet_max_normal_misfit = 0.0;
    CHECK_FALSE(rim_detail::interpolate_across(P, N, grid_of_p, q, nc, 0.0, rs, buffers, p, n));
    rs.interpolation_jet_max_normal_misfit = rim_extension_interpolation_jet_max_normal_misfit;
    REQUIRE(rim_detail::interpolate_across(P, N, grid_of_p, q, nc, 0.0, rs, buffers, p, n));
    worst_error = std::max(worst_error, height_error(p));
    worst_cosine = std::min(worst_cosine, n.dot(saddle_normal(p.x(), p.y())));
  }
  // Measured: 0.19 grid steps, cosine 0.99837.
  std::printf(
      "saddle hole, the height field alone: worst height error %.3g (%.3f grid steps), worst normal cosine %.6f\n",
      worst_error, worst_error / grid, worst_cosine);
  CHECK(worst_error <= 0.25 * grid);
  CHECK(worst_cosine >= std::cos(5.0 * 3.14159265358979323846 / 180.0));

  // The rim extension with and without it.
  Kd_tree tree(P.data(), P.size());
  const double spacing = nearest_neighbor_stats<CGAL::Sequential_tag>(P, tree).mean;
  const double support =
      support_over_l_avg * order_independent_mean_knn_spacing<CGAL::Sequential_tag>(P, l_avg_neighbors);
  rs.step = consolidation_default_selection_radius_over_spacing * spacing;
  rs.min_separation = spacing;
  const std::vector<std::uint8_t> all(P.size(), 1), none;
  auto run = [&](double jet_misfit, Vec3_array& out, Vec3_array& out_n, std::size_t& interpolated) {
    rs.interpolation_jet_max_normal_misfit = jet_misfit;
    interpolated = 0;
    REQUIRE(extend_rims<CGAL::Sequential_tag>(
        P, N, all, none, support, rs, out, out_n, [] { return true; }, &interpolated));
  };
  Vec3_array sphere_only, sphere_only_n, out, out_n;
  std::size_t sphere_interpolated = 0, interpolated = 0;
  run(0.0, sphere_only, sphere_only_n, sphere_interpolated);
  run(rim_extension_interpolation_jet_max_normal_misfit, out, out_n, interpolated);
  std::size_t in_holes = 0;
  for (const Vec3& p : out) in_holes += in_hole(p) ? 1 : 0;
  // Coverage of the hole: fine samples of it with a point within two spacings.
  std::vector<Point_3> hole_samples;
  for (int j = -100; j <= 100; ++j)
    for (int i = -100; i <= 100; ++i) {
      const double x = cx + hole * i / 100.0, y = hole * j / 100.0;
      if (in_hole(Vec3(x, y, 0.0))) {
        const Vec3 p = on_saddle(x, y);
        hole_samples.emplace_back(p.x(), p.y(), p.z());
      }
    }
  auto covered = [&](const Vec3_array& added) { return covered_fraction(P, added, hole_samples, 2.0 * spacing); };
  const double c0 = covered(Vec3_array()), c_sphere = covered(sphere_only), c1 = covered(out);
  std::printf(
      "saddle hole: sphere only %zu points (%zu interpolated), with the height field %zu (%zu interpolated, %zu in the "
      "hole); hole covered within two spacings %.1f%% -> %.1f%% (sphere only) -> %.1f%%\n",
      sphere_only.size(), sphere_interpolated, out.size(), interpolated, in_holes, 100.0 * c0, 100.0 * c_sphere,
      100.0 * c1);
  // Measured: 138 -> 194 points, 23.8% -> 79.5% (sphere only) -> 98.6% covered.
  CHECK(interpolated > sphere_interpolated);
  CHECK(in_holes == out.size());
  CHECK(c1 >= 0.95);
  CHECK(c1 >= c_sphere + 0.15);
  // The same points, bit for bit, in parallel.
  check_rims_same_in_parallel(P, N, all, none, support, rs, out, out_n, interpolated, std::nullopt);
}

TEST_CASE("iterative_consolidation: the rim extension fills pockets too narrow for its rim rule", "[consolidation]") {
  using namespace ICon::internal;
  // Eight round holes of 1.8 spacings in radius in a jittered even sampling of the unit sphere
  // (each point moved by up to 0.3 lattice spacings per coordinate, then put back on the sphere):
  // wider than the selection radius (1.5 spacings), and most of their border points are not rim
  // points (their 16-point rings leave no gap wider than 120 degrees).
  Vec3_array full, full_n;
  fibonacci_unit_sphere(
      20000, [](double) { return true; }, full, full_n);
  CGAL::Random jitter(5);
  const double lattice = std::sqrt(4.0 * 3.14159265358979323846 / 20000.0);
  for (Vec3& p : full) {
    const Vec3 d(jitter.get_double(-1.0, 1.0), jitter.get_double(-1.0, 1.0), jitter.get_double(-1.0, 1.0));
    p = (p + 0.3 * lattice * d).normalized();
  }
  full_n = full;
  Kd_tree full_tree(full.data(), full.size());
  const double spacing = nearest_neighbor_stats<CGAL::Sequential_tag>(full, full_tree).mean;
  const double hole_radius = 1.8 * spacing;
  Vec3_array centres;
  for (int i = 0; i < 8; ++i)
    centres.push_back(Vec3(i & 1 ? 1.0 : -1.0, i & 2 ? 1.0 : -1.0, i & 4 ? 1.0 : -1.0).normalized());
  auto in_hole = [&](const Vec3& p) {
    for (const Vec3& c : centres)
      if ((p - c).norm() < hole_radius) return true;
    return false;
  };
  Vec3_array P, N;
  for (std::size_t i = 0; i < full.size(); ++i)
    if (!in_hole(full[i])) {
      P.push_back(full[i]);
      N.push_back(full_n[i]);
    }
  const double support =
      support_over_l_avg * order_independent_mean_knn_spacing<CGAL::Sequential_tag>(P, l_avg_neighbors);
  Rim_extension_settings rs;
  rs.step = consolidation_default_selection_radius_over_spacing * spacing;
  rs.min_separation = spacing;
  const std::vector<std::uint8_t> all(P.size(), 1), none;
  Vec3_array plain, plain_n, out, out_n;
  REQUIRE(extend_rims<CGAL::Sequential_tag>(P, N, all, none, support, rs, plain, plain_n, [] { return true; }));
  rs.pocket_radius = rs.step;
  std::size_t pockets = 0;
  REQUIRE(extend_rims<CGAL::Sequential_tag>(
      P, N, all, none, support, rs, out, out_n, [] { return true; }, nullptr, &pockets));
  double worst_radius = 0.0, worst_normal = 1.0, nearest_min = 1e300;
  std::size_t in_holes = 0;
  std::vector<std::size_t> per_hole(centres.size(), 0);
  const std::vector<double> to_scan = nearest_within(cgal_points(P), cgal_points(out), 1.0);
  for (std::size_t i = 0; i < out.size(); ++i) {
    worst_radius = std::max(worst_radius, std::abs(out[i].norm() - 1.0));
    worst_normal = std::min(worst_normal, out_n[i].dot(out[i]) / (out_n[i].norm() * out[i].norm()));
    nearest_min = std::min(nearest_min, to_scan[i]);
    for (std::size_t c = 0; c < centres.size(); ++c)
      if ((out[i] - centres[c]).norm() < hole_radius) ++per_hole[c], ++in_holes;
  }
  // Coverage of the holes: fine samples of them with a point within one selection radius (the
  // selection's own standard of a gap) and within one spacing.
  Vec3_array fine, fine_n, hole_samples;
  fibonacci_unit_sphere(
      2000000, [](double) { return true; }, fine, fine_n);
  for (const Vec3& p : fine)
    if (in_hole(p)) hole_samples.push_back(p);
  const std::vector<Point_3> hole_points = cgal_points(hole_samples);
  auto covered = [&](const Vec3_array& added, double radius) {
    return covered_fraction(P, added, hole_points, radius);
  };
  const double c_plain = covered(plain, rs.step), c1 = covered(out, rs.step);
  const double f_plain = covered(plain, spacing), f1 = covered(out, spacing);
  std::printf(
      "pockets on a sphere: plain rim extension %zu points; with pockets %zu (%zu pocket centres, %zu in the holes, "
      "fewest per hole %zu), max ||p| - 1| %.3g, min normal cosine %.12f, nearest scan point %.3f steps; holes "
      "covered within a selection radius %.1f%% (plain) -> %.1f%%, within a spacing %.1f%% -> %.1f%%\n",
      plain.size(), out.size(), pockets, in_holes, *std::min_element(per_hole.begin(), per_hole.end()), worst_radius,
      worst_normal, nearest_min / rs.step, 100.0 * c_plain, 100.0 * c1, 100.0 * f_plain, 100.0 * f1);
  CHECK(pockets >= centres.size());
  CHECK(pockets <= out.size());
  CHECK(in_holes == out.size());
  CHECK(*std::min_element(per_hole.begin(), per_hole.end()) >= 1);
  CHECK(worst_radius <= 1e-9);
  CHECK(worst_normal >= 1.0 - 1e-9);
  CHECK(nearest_min >= rim_extension_clearance_ratio * rs.step * (1.0 - 1e-12));
  // Measured: 90.3% -> 100% within a selection radius, 51.6% -> 83.0% within a spacing.
  CHECK(c1 >= 0.99);
  CHECK(c1 >= c_plain + 0.05);
  CHECK(f1 >= f_plain + 0.2);
  // The same points, bit for bit, in parallel.
  check_rims_same_in_parallel(P, N, all, none, support, rs, out, out_n, std::nullopt, pockets);

  // No pocket in the jittered sampling itself, nor past an open border (a hemisphere), nor next to
  // blocked points.
  const std::vector<std::uint8_t> all_full(full.size(), 1);
  const double full_support =
      support_over_l_avg * order_independent_mean_knn_spacing<CGAL::Sequential_tag>(full, l_avg_neighbors);
  Vec3_array fout, fout_n;
  REQUIRE(extend_rims<CGAL::Sequential_tag>(full, full_n, all_full, none, full_support, rs, fout, fout_n,
                                            [] { return true; }));
  CHECK(fout.empty());
  Vec3_array H, HN;
  fibonacci_unit_sphere(
      20000, [](double z) { return z > 0.0; }, H, HN);
  const std::vector<std::uint8_t> all_h(H.size(), 1);
  const double half_support =
      support_over_l_avg * order_independent_mean_knn_spacing<CGAL::Sequential_tag>(H, l_avg_neighbors);
  Vec3_array hout, hout_n;
  REQUIRE(extend_rims<CGAL::Sequential_tag>(H, HN, all_h, none, half_support, rs, hout, hout_n, [] { return true; }));
  std::printf("pockets: %zu points on the whole jittered sphere, %zu on the hemisphere\n", fout.size(), hout.size());
  CHECK(hout.empty());
  const std::vector<std::uint8_t> blocked_all(P.size(), 1);
  Vec3_array bout, bout_n;
  REQUIRE(extend_rims<CGAL::Sequential_tag>(P, N, all, blocked_all, support, rs, bout, bout_n, [] { return true; }));
  CHECK(bout.empty());

  // The driver: fill_pockets(false) switches them off; the default fills some on a scan.
  Scanned s = make_scan("bear", 0.0025, 0.0, 160);
  std::vector<Point_with_normal> with_pockets = s.points, without_pockets = s.points;
  const auto r1 = ICon::iterative_consolidation(with_pockets, maps());
  const auto r0 = ICon::iterative_consolidation(without_pockets, maps().fill_pockets(false));
  std::printf("bear scan: %zu pocket points of %zu rim points (without pockets: %zu rim points)\n",
              r1.rim_pocket_points, r1.rim_extension_points, r0.rim_extension_points);
  CHECK(r0.rim_pocket_points == 0);
  CHECK(r1.rim_pocket_points > 20);
  CHECK(r1.rim_extension_points > r0.rim_extension_points);
}

TEST_CASE("iterative_consolidation: the densification fills a sparsely sampled cap on the surface", "[consolidation]") {
  using namespace ICon::internal;
  // The unit sphere sampled evenly below z = 0.6 (20 000 Fibonacci points) and 16 times more
  // sparsely above (the cap has a sixteenth of the points, its spacing is 4 times larger): the
  // cap is a sparse region, the rest is not.
  Vec3_array P, N;
  fibonacci_unit_sphere(
      20000, [](double z) { return z < 0.6; }, P, N);
  const std::size_t dense_count = P.size();
  fibonacci_unit_sphere(
      1250, [](double z) { return z >= 0.6; }, P, N);
  Kd_tree dense_tree(P.data(), dense_count);
  const Vec3_array dense(P.begin(), P.begin() + std::ptrdiff_t(dense_count));
  const double spacing = nearest_neighbor_stats<CGAL::Sequential_tag>(dense, dense_tree).mean;
  const double support =
      support_over_l_avg * order_independent_mean_knn_spacing<CGAL::Sequential_tag>(P, l_avg_neighbors);
  const std::vector<std::uint8_t> all(P.size(), 1), none(P.size(), 0);
  Vec3_array out, out_n;
  Progress progress;
  REQUIRE(densify_sparse_regions<CGAL::Sequential_tag>(P, N, all, none, none, spacing, support, out, out_n, progress));

  // Fine samples of the cap (away from its border): the largest distance to the points, before and after.
  Vec3_array cap, cap_n;
  fibonacci_unit_sphere(
      200000, [](double z) { return z >= 0.65; }, cap, cap_n);
  auto worst_gap = [&](const Vec3_array& pts) {
    Kd_tree t(pts.data(), pts.size());
    Knn_buffer b;
    double worst = 0.0;
    for (const Vec3& q : cap) {
      t.knn(q, 1, b);
      worst = std::max(worst, std::sqrt(b[0].squared_distance));
    }
    return worst;
  };
  Vec3_array after = P;
  after.insert(after.end(), out.begin(), out.end());
  const double before_gap = worst_gap(P), after_gap = worst_gap(after);
  double worst_radius = 0.0, worst_normal = 1.0, lowest = 1.0;
  for (std::size_t k = 0; k < out.size(); ++k) {
    worst_radius = std::max(worst_radius, std::abs(out[k].norm() - 1.0));
    worst_normal = std::min(worst_normal, out_n[k].normalized().dot(out[k].normalized()));
    lowest = std::min(lowest, out[k].z());
  }
  std::printf(
      "densification of a sparse cap: %zu points added (cap: %zu points); largest gap in the cap %.2f -> %.2f "
      "spacings; worst | |p| - 1 | %.2e, worst normal cosine %.6f, lowest z %.3f\n",
      out.size(), P.size() - dense_count, before_gap / spacing, after_gap / spacing, worst_radius, worst_normal,
      lowest);
  // Every new point on the sphere with its normal, in the cap or at its border, none closer than a
  // spacing to another point (the selection radius; the refinement keeps them apart by half of it).
  CHECK(out.size() > 1000);
  CHECK(worst_radius < 1e-3);
  CHECK(worst_normal > 0.999);
  CHECK(lowest > 0.6 - 3.0 * spacing);
  Kd_tree before_tree(P.data(), P.size());
  Knn_buffer b;
  std::size_t too_close = 0;
  for (const Vec3& q : out) {
    before_tree.knn(q, 1, b);
    if (b[0].squared_distance < 0.99 * spacing * spacing) ++too_close;
  }
  CHECK(too_close == 0);
  // The cap's largest gap shrinks by half (measured: from 3.2 to 1.5 spacings).
  CHECK(before_gap > 2.5 * spacing);
  CHECK(after_gap < 2.0 * spacing);
  // The flags of the centres of the densified regions' rim extension: the same points, each firmly
  // on the exact sphere (moved by far less than a tenth of a spacing, no extrapolated neighbours).
  Vec3_array fout, fout_n;
  std::vector<std::uint8_t> firm;
  REQUIRE(densify_sparse_regions<CGAL::Sequential_tag>(P, N, all, none, none, spacing, support, fout, fout_n, progress,
                                                       &firm));
  CHECK(fout == out);
  REQUIRE(firm.size() == out.size());
  CHECK(std::count(firm.begin(), firm.end(), std::uint8_t(1)) == std::ptrdiff_t(out.size()));
  // Extrapolated points around the cap's border (the band 0.5 <= z < 0.6 flagged): some densified
  // points are still kept (at most 5 of their 8 nearest flagged) but are not firm (more than 5 of 16).
  std::vector<std::uint8_t> border(P.size(), 0);
  for (std::size_t k = 0; k < P.size(); ++k) border[k] = P[k].z() >= 0.5 && P[k].z() < 0.6 ? 1 : 0;
  Vec3_array eout, eout_n;
  std::vector<std::uint8_t> efirm;
  REQUIRE(densify_sparse_regions<CGAL::Sequential_tag>(P, N, all, none, border, spacing, support, eout, eout_n,
                                                       progress, &efirm));
  REQUIRE(efirm.size() == eout.size());
  const std::ptrdiff_t efirm_count = std::count(efirm.begin(), efirm.end(), std::uint8_t(1));
  std::printf("with the cap's border flagged extrapolated: %zu densified points, %td firm\n", eout.size(), efirm_count);
  CHECK(efirm_count > 0);
  CHECK(efirm_count < std::ptrdiff_t(eout.size()));

  // Nothing on the evenly sampled part alone, nothing next to blocked points, nothing where most
  // neighbours are extrapolated; the same result for any concurrency tag.
  Vec3_array dense_n(N.begin(), N.begin() + std::ptrdiff_t(dense_count)), dout, dout_n;
  const std::vector<std::uint8_t> dense_all(dense_count, 1), dense_none(dense_count, 0);
  REQUIRE(densify_sparse_regions<CGAL::Sequential_tag>(dense, dense_n, dense_all, dense_none, dense_none, spacing,
                                                       support, dout, dout_n, progress));
  CHECK(dout.empty());
  Vec3_array bout, bout_n;
  REQUIRE(densify_sparse_regions<CGAL::Sequential_tag>(P, N, all, all, none, spacing, support, bout, bout_n, progress));
  CHECK(bout.empty());
  Vec3_array xout, xout_n;
  REQUIRE(densify_sparse_regions<CGAL::Sequential_tag>(P, N, all, none, all, spacing, support, xout, xout_n, progress));
  CHECK(xout.empty());
  Vec3_array nout, nout_n;
  REQUIRE(
      densify_sparse_regions<CGAL::Sequential_tag>(P, N, none, none, none, spacing, support, nout, nout_n, progress));
  CHECK(nout.empty());
  Vec3_array par, par_n;
  REQUIRE(densify_sparse_regions<CGAL::Parallel_if_available_tag>(P, N, all, none, none, spacing, support, par, par_n,
                                                                  progress));
  CHECK(par == out);
  CHECK(par_n == out_n);

  // The driver: the densification comes after the rim extension (densify_sparse_regions(false) gives
  // the same points without the densified ones and those of their rims' extension; the hole
  // closure, after it, off in both) and adds points on a scan with sparse grazing regions.
  Scanned s = make_scan("bear", 0.0025, 0.0, 160);
  std::vector<Point_with_normal> with = s.points, without = s.points;
  const auto r1 = ICon::iterative_consolidation(with, maps().close_holes(false));
  const auto r0 = ICon::iterative_consolidation(without, maps().densify_sparse_regions(false).close_holes(false));
  std::printf(
      "bear scan: %zu densified points, %zu by the rim extension of the densified regions (%zu added in "
      "all; without the densification %zu)\n",
      r1.densified_points, r1.densified_rim_points, r1.added_points, r0.added_points);
  CHECK(r0.densified_points == 0);
  CHECK(r0.densified_rim_points == 0);
  CHECK(r1.densified_points > 100);
  CHECK(r1.densified_rim_points > 0);
  CHECK(r1.added_points == r0.added_points + r1.densified_points + r1.densified_rim_points);
  REQUIRE(with.size() == without.size() + r1.densified_points + r1.densified_rim_points);
  CHECK(std::equal(without.begin(), without.end(), with.begin()));
}

TEST_CASE("iterative_consolidation: the hole closure's Poisson implicit of a sphere, one result for any run and tag",
          "[consolidation]") {
  using namespace ICon::internal;
  // An even sampling of the unit sphere with exact normals: the zero set of f is the sphere, f < 0
  // inside; the same values bit for bit from a second build in parallel after unrelated heap
  // blocks (CGAL's own Poisson class orders its refinement by address: it fails this on some
  // inputs); the same zero set for the points a thousand times larger and millions of units away.
  Vec3_array sphere, sphere_n;
  fibonacci_unit_sphere(
      5000, [](double) { return true; }, sphere, sphere_n);
  const std::vector<Vec3> P(sphere.begin(), sphere.end()), N(sphere_n.begin(), sphere_n.end());
  auto go = [] { return true; };
  Poisson_implicit f;
  REQUIRE(f.build<CGAL::Sequential_tag>(P, N, Poisson_implicit_settings{}, go));
  Vec3_array directions, unused;
  fibonacci_unit_sphere(
      200, [](double) { return true; }, directions, unused);
  // The radius of the zero crossing along each direction (bisection on [0.5, 1.5]).
  auto crossing = [&](Poisson_implicit::Evaluator& ev, const Vec3& d, double scale, const Vec3& offset) {
    double a = 0.5, b = 1.5;
    if (!(ev(scale * a * d + offset) < 0.0 && ev(scale * b * d + offset) > 0.0)) return -1.0;
    for (int it = 0; it < 50; ++it) {
      const double m = 0.5 * (a + b);
      (ev(scale * m * d + offset) < 0.0 ? a : b) = m;
    }
    return a;
  };
  Poisson_implicit::Evaluator ev(f);
  double worst = 0.0, mean = 0.0;
  for (const Vec3& d : directions) {
    const double r = crossing(ev, d, 1.0, Vec3::Zero());
    worst = std::max(worst, std::abs(r - 1.0));
    mean += std::abs(r - 1.0) / double(directions.size());
  }
  std::vector<void*> heap_blocks;
  for (std::size_t i = 0; i < 100; ++i) heap_blocks.push_back(std::malloc(1 + (i * 7919) % 3000));
  Poisson_implicit g;
  REQUIRE(g.build<CGAL::Parallel_if_available_tag>(P, N, Poisson_implicit_settings{}, go));
  for (void* b : heap_blocks) std::free(b);
  Poisson_implicit::Evaluator eg(g);
  std::size_t different = 0;
  for (const Vec3& d : directions)
    for (double r : {0.3, 0.9, 1.0, 1.1, 2.0}) different += ev(r * d) != eg(r * d) ? 1 : 0;
  const Vec3 offset(1e6, -2e6, 3e6);
  std::vector<Vec3> far_p;
  for (const Vec3& p : P) far_p.push_back(1000.0 * p + offset);
  Poisson_implicit h;
  REQUIRE(h.build<CGAL::Sequential_tag>(far_p, N, Poisson_implicit_settings{}, go));
  Poisson_implicit::Evaluator eh(h);
  double worst_far = 0.0;
  for (const Vec3& d : directions) worst_far = std::max(worst_far, std::abs(crossing(eh, d, 1000.0, offset) - 1.0));
  std::printf(
      "Poisson implicit of 5000 points on the unit sphere: %zu vertices, %zu cells, %zu solver iterations; zero "
      "crossing |r - 1| mean %.4f, max %.4f; 1000 times larger and 3.7e6 away: max %.4f; %zu values differ between "
      "two builds\n",
      f.stats().vertices, f.stats().cells, f.stats().solver_iterations, mean, worst, worst_far, different);
  // Measured: mean 0.0011, max 0.0055 (the spacing is 0.05); far: the same within rounding.
  CHECK(f.stats().vertices > P.size());
  CHECK(worst < 0.02);
  CHECK(worst_far < 0.02);
  CHECK(ev(Vec3::Zero()) < 0.0);
  CHECK(ev(Vec3(3.0, 0.0, 0.0)) > 0.0);
  CHECK(different == 0);

  // Points in a plane, too few points, a NaN, a cancel: false.
  std::vector<Vec3> flat, flat_n;
  for (int i = 0; i < 100; ++i) {
    flat.emplace_back(i % 10, i / 10, 0.0);
    flat_n.emplace_back(0.0, 0.0, 1.0);
  }
  Poisson_implicit k;
  CHECK_FALSE(k.build<CGAL::Sequential_tag>(flat, flat_n, Poisson_implicit_settings{}, go));
  CHECK_FALSE(k.build<CGAL::Sequential_tag>(std::vector<Vec3>(P.begin(), P.begin() + 3),
                                            std::vector<Vec3>(N.begin(), N.begin() + 3), Poisson_implicit_settings{},
                                            go));
  std::vector<Vec3> with_nan = P;
  with_nan[7].x() = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(k.build<CGAL::Sequential_tag>(with_nan, N, Poisson_implicit_settings{}, go));
  CHECK_FALSE(k.build<CGAL::Sequential_tag>(P, N, Poisson_implicit_settings{}, [] { return false; }));
}

TEST_CASE("iterative_consolidation: the hole closure closes a cap hole and leaves open borders and bridges open",
          "[consolidation]") {
  using namespace ICon::internal;
  // A cap of angular radius 0.5 removed from an even sampling of the unit sphere (exact normals): a
  // round hole about 20 spacings in radius. The closing surface is the implicit's zero set: close
  // to the sphere, not on it (flatter: the implicit is smooth across the hole, whose sagitta is
  // 5 spacings).
  const double cap = std::cos(0.5);
  Vec3_array P, N;
  fibonacci_unit_sphere(
      20000, [&](double z) { return z <= cap; }, P, N);
  Kd_tree tree(P.data(), P.size());
  const double spacing = nearest_neighbor_stats<CGAL::Sequential_tag>(P, tree).mean;
  Hole_closure_settings hs;
  hs.spacing = spacing;
  hs.reach = 0.6;  // the cap's middle is 0.48 from its rim
  const std::vector<std::uint8_t> none;
  Vec3_array out, out_n;
  Hole_closure_stats st;
  REQUIRE(close_holes<CGAL::Sequential_tag>(P, N, none, hs, out, out_n, st, [] { return true; }));
  double worst_radius = 0.0, mean_radius = 0.0, worst_normal = 1.0, mean_normal = 0.0, closest_pair = 1e300,
         closest_to_p = 1e300;
  std::size_t in_cap = 0;
  Knn_buffer b;
  for (std::size_t i = 0; i < out.size(); ++i) {
    worst_radius = std::max(worst_radius, std::abs(out[i].norm() - 1.0));
    mean_radius += std::abs(out[i].norm() - 1.0) / double(out.size());
    const double cosine = out_n[i].dot(out[i]) / (out_n[i].norm() * out[i].norm());
    worst_normal = std::min(worst_normal, cosine);
    mean_normal += cosine / double(out.size());
    in_cap += out[i].z() / out[i].norm() > cap ? 1 : 0;
    for (std::size_t j = 0; j < i; ++j) closest_pair = std::min(closest_pair, (out[i] - out[j]).norm());
    tree.knn(out[i], 1, b);
    closest_to_p = std::min(closest_to_p, std::sqrt(b[0].squared_distance));
  }
  Vec3_array cap_v, cap_n;
  fibonacci_unit_sphere(
      400000, [&](double z) { return z > cap; }, cap_v, cap_n);
  const std::vector<Point_3> cap_points = cgal_points(cap_v);
  const double c0 = covered_fraction(P, Vec3_array(), cap_points, 2.0 * spacing);
  const double c1 = covered_fraction(P, out, cap_points, 2.0 * spacing);
  std::printf(
      "hole closure, cap hole on a sphere: implicit of %zu points (cell %.2f spacings), %zu surface cells, %zu "
      "components (%zu closed), %zu points added (%zu in the cap), ||p| - 1| mean %.2f and max %.2f spacings, normal "
      "cosine mean %.4f and min %.4f, closest pair %.3f and to P %.3f spacings; cap covered within two spacings %.1f%% "
      "-> %.1f%%\n",
      st.implicit_points, st.cell / spacing, st.surface_cells, st.hole_components, st.closed_components, out.size(),
      in_cap, mean_radius / spacing, worst_radius / spacing, mean_normal, worst_normal, closest_pair / spacing,
      closest_to_p / spacing, 100.0 * c0, 100.0 * c1);
  CHECK(st.implicit_points <= hole_closure_default_max_implicit_points);
  CHECK(st.closed_components == 1);
  CHECK(out.size() > 200);
  CHECK(in_cap == out.size());
  // Measured: |r - 1| mean 1.08, max 2.38 spacings; normal cosine mean 0.978, min 0.84 (at the
  // fill's border; 0.967 and 0.69 with CGAL's implicit and a quarter-cell gradient step).
  CHECK(mean_radius <= 1.5 * spacing);
  CHECK(worst_radius <= 3.0 * spacing);
  CHECK(mean_normal >= 0.95);
  CHECK(worst_normal >= 0.6);
  CHECK(closest_pair >= spacing * (1.0 - 1e-12));
  CHECK(closest_to_p > hole_closure_uncovered_ratio * spacing);
  // Measured: 15.0% -> 92.1%.
  CHECK(c1 >= 0.9);
  CHECK(c1 >= c0 + 0.5);
  // The same points, bit for bit, in parallel; and a second run gives them again.
  Vec3_array par, par_n;
  REQUIRE(close_holes<CGAL::Parallel_if_available_tag>(P, N, none, hs, par, par_n, st, [] { return true; }));
  CHECK(par == out);
  CHECK(par_n == out_n);

  // A reach shorter than the hole's radius: the walk stops before the middle, the closing surface
  // is an annulus, nothing is added. Every point blocked: nothing. A cancel: false.
  Vec3_array short_out, short_n;
  Hole_closure_settings short_reach = hs;
  short_reach.reach = 0.25;
  REQUIRE(close_holes<CGAL::Sequential_tag>(P, N, none, short_reach, short_out, short_n, st, [] { return true; }));
  CHECK(short_out.empty());
  CHECK(st.hole_components >= 1);
  CHECK(st.closed_components == 0);
  const std::vector<std::uint8_t> blocked_all(P.size(), 1);
  REQUIRE(close_holes<CGAL::Sequential_tag>(P, N, blocked_all, hs, short_out, short_n, st, [] { return true; }));
  CHECK(short_out.empty());
  CHECK_FALSE(close_holes<CGAL::Sequential_tag>(P, N, none, hs, short_out, short_n, st, [] { return false; }));

  // An open hemisphere: its closure (a disk of radius 1) reaches farther than 0.6 from it; at most
  // a few points where the implicit meets the border (measured: 1, one spacing below it).
  Vec3_array H, HN, hout, hout_n;
  fibonacci_unit_sphere(
      20000, [&](double z) { return z >= 0.0; }, H, HN);
  REQUIRE(close_holes<CGAL::Sequential_tag>(H, HN, none, hs, hout, hout_n, st, [] { return true; }));
  double lowest = 0.0, off_hemisphere = 0.0;
  for (const Vec3& p : hout) {
    lowest = std::min(lowest, p.z());
    off_hemisphere = std::max(off_hemisphere, std::abs(p.norm() - 1.0));
  }
  std::printf(
      "hole closure, open hemisphere: %zu components, %zu closed, %zu points added, lowest z %.2f spacings, farthest "
      "%.2f spacings off the sphere\n",
      st.hole_components, st.closed_components, hout.size(), lowest / spacing, off_hemisphere / spacing);
  CHECK(hout.size() <= 10);
  CHECK(lowest >= -2.0 * spacing);
  CHECK(off_hemisphere <= spacing);

  // Two spheres 0.3 apart, each with the cap facing the other removed: whatever the implicit does
  // between them, no point is added off both spheres (a bridge would be).
  Vec3_array T, TN;
  for (const double side : {-1.0, 1.0}) {
    Vec3_array S, SN;
    fibonacci_unit_sphere(
        10000, [&](double z) { return z <= cap; }, S, SN);
    for (std::size_t i = 0; i < S.size(); ++i) {
      // the cap (around +z) turned to face the other sphere, the sphere moved to x = side * 1.15
      const Vec3 p(-side * S[i].z(), S[i].y(), side * S[i].x()), n(-side * SN[i].z(), SN[i].y(), side * SN[i].x());
      T.push_back(p + Vec3(side * 1.15, 0.0, 0.0));
      TN.push_back(n);
    }
  }
  Kd_tree ttree(T.data(), T.size());
  Hole_closure_settings ts = hs;
  ts.spacing = nearest_neighbor_stats<CGAL::Sequential_tag>(T, ttree).mean;
  Vec3_array tout, tout_n;
  REQUIRE(close_holes<CGAL::Sequential_tag>(T, TN, none, ts, tout, tout_n, st, [] { return true; }));
  double worst_off = 0.0;
  for (const Vec3& p : tout)
    worst_off = std::max(worst_off, std::min(std::abs((p - Vec3(-1.15, 0, 0)).norm() - 1.0),
                                             std::abs((p - Vec3(1.15, 0, 0)).norm() - 1.0)));
  std::printf(
      "hole closure, two spheres with facing holes: %zu components, %zu closed, %zu points added, farthest %.3f "
      "spacings off both spheres\n",
      st.hole_components, st.closed_components, tout.size(), worst_off / ts.spacing);
  CHECK(worst_off <= ts.spacing);

  // The driver: the closure is the last stage (close_holes(false) gives the same points without
  // the closing ones).
  Scanned s = make_scan("triceratops", 0.0025, 0.0, 160);
  std::vector<Point_with_normal> with = s.points, without = s.points;
  const auto r1 = ICon::iterative_consolidation(with, maps());
  const auto r0 = ICon::iterative_consolidation(without, maps().close_holes(false));
  std::printf("triceratops scan: %zu points close %zu holes, %.3f s (%zu added in all; without the closure %zu)\n",
              r1.closed_hole_points, r1.closed_holes, r1.time_hole_closure, r1.added_points, r0.added_points);
  CHECK(r0.closed_hole_points == 0);
  CHECK(r1.closed_hole_points > 0);
  CHECK(r1.added_points == r0.added_points + r1.closed_hole_points);
  REQUIRE(with.size() == without.size() + r1.closed_hole_points);
  CHECK(std::equal(without.begin(), without.end(), with.begin()));

  // The reach: by default the larger of the last iteration's h and 8% of the diagonal of P's box,
  // which lies between the scan inliers' box and the whole scan's (its 3 outlier clusters are
  // placed in the mesh's box grown by 10%); fixed from outside with hole_closure_reach, reported
  // as used; a negative reach is refused.
  Bounding_box inliers, whole_scan;
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    const Vec3 q(s.points[i].first.x(), s.points[i].first.y(), s.points[i].first.z());
    whole_scan.extend(q);
    if (!s.scan.is_outlier[i]) inliers.extend(q);
  }
  const double fraction = consolidation_closure_min_reach_over_diagonal;
  const double floor_inliers = fraction * inliers.diagonal(), floor_all = fraction * whole_scan.diagonal();
  const double h_last = r1.iterations.back().h;
  std::printf("triceratops scan: closure reach %.5f, h %.5f, 8%% of the diagonal %.5f (inliers) - %.5f (all)\n",
              r1.hole_closure_reach, h_last, floor_inliers, floor_all);
  CHECK(r1.hole_closure_reach >= h_last);
  CHECK(r1.hole_closure_reach >= 0.99 * floor_inliers);
  CHECK(r1.hole_closure_reach <= std::max(h_last, 1.01 * floor_all));
  // With h fixed at half the floor (h = 2R), the floor is the reach.
  std::vector<Point_with_normal> small = s.points;
  const auto r3 = ICon::iterative_consolidation(small, maps().neighbor_radius(0.25 * floor_inliers));
  std::printf("triceratops scan, h fixed at %.5f: closure reach %.5f\n", r3.iterations.back().h, r3.hole_closure_reach);
  CHECK(r3.hole_closure_reach > r3.iterations.back().h);
  CHECK(r3.hole_closure_reach >= 0.99 * floor_inliers);
  CHECK(r3.hole_closure_reach <= 1.01 * floor_all);
  std::vector<Point_with_normal> fixed = s.points;
  // Closing samples lie more than 1.5 target spacings from the points and within the reach: none
  // within a reach of one spacing.
  const auto r2 = ICon::iterative_consolidation(fixed, maps().hole_closure_reach(r1.spacing));
  CHECK(r2.hole_closure_reach == r1.spacing);
  CHECK(r2.closed_hole_points == 0);
  CHECK(r2.added_points == r0.added_points);
  std::vector<Point_with_normal> refused = s.points;
  CHECK_THROWS_AS(ICon::iterative_consolidation(refused, maps().hole_closure_reach(-1.0)), ICon::Invalid_input);
  CHECK(refused == s.points);
}

namespace {
struct Anchored {
  double xyz[3] = {0, 0, 0};
  double nxyz[3] = {0, 0, 0};
  bool anchor = false;
};
struct Anchored_point_map {
  using key_type = Anchored;
  using value_type = Point_3;
  using reference = Point_3;
  using category = boost::read_write_property_map_tag;
  friend Point_3 get(const Anchored_point_map&, const Anchored& a) { return Point_3(a.xyz[0], a.xyz[1], a.xyz[2]); }
  friend void put(const Anchored_point_map&, Anchored& a, const Point_3& p) {
    a.xyz[0] = p.x(), a.xyz[1] = p.y(), a.xyz[2] = p.z();
  }
};
struct Anchored_normal_map {
  using key_type = Anchored;
  using value_type = Vector_3;
  using reference = Vector_3;
  using category = boost::read_write_property_map_tag;
  friend Vector_3 get(const Anchored_normal_map&, const Anchored& a) {
    return Vector_3(a.nxyz[0], a.nxyz[1], a.nxyz[2]);
  }
  friend void put(const Anchored_normal_map&, Anchored& a, const Vector_3& n) {
    a.nxyz[0] = n.x(), a.nxyz[1] = n.y(), a.nxyz[2] = n.z();
  }
};
struct Anchor_flag_map {
  using key_type = Anchored;
  using value_type = bool;
  using reference = bool;
  using category = boost::readable_property_map_tag;
  friend bool get(const Anchor_flag_map&, const Anchored& a) { return a.anchor; }
};
}  // namespace

TEST_CASE("iterative_consolidation: a user struct with anchors, which are kept and get no new point nearby",
          "[consolidation]") {
  Scanned s = make_scan("cow", 0.003, 0.01, 120);
  std::vector<double> xs;
  for (const auto& p : s.points) xs.push_back(p.first.x());
  std::nth_element(xs.begin(), xs.begin() + std::ptrdiff_t(xs.size() / 2), xs.end());
  const double cut = xs[xs.size() / 2];
  std::vector<Anchored> pts;
  std::vector<Point_3> anchors;
  for (const auto& p : s.points) {
    Anchored a;
    a.xyz[0] = p.first.x(), a.xyz[1] = p.first.y(), a.xyz[2] = p.first.z();
    a.anchor = p.first.x() > cut;  // half the scan anchored
    if (a.anchor) anchors.push_back(p.first);
    pts.push_back(a);
  }
  const auto rep = ICon::iterative_consolidation(pts, ICon::parameters::point_map(Anchored_point_map())
                                                          .normal_map(Anchored_normal_map())
                                                          .point_is_constrained_map(Anchor_flag_map()));
  std::size_t kept_anchors = 0;
  for (const Anchored& a : pts) kept_anchors += a.anchor;
  CHECK(kept_anchors == anchors.size());  // no anchor removed
  // The anchors are the first kept points, unchanged, in their order.
  std::size_t j = 0;
  for (const Anchored& a : pts)
    if (a.anchor && j < anchors.size()) {
      CHECK(Point_3(a.xyz[0], a.xyz[1], a.xyz[2]) == anchors[j]);
      ++j;
    }
  // No added point has an anchor as its nearest input point.
  std::vector<Point_3> input;
  for (const auto& p : s.points) input.push_back(p.first);
  const std::size_t n_kept = s.points.size() - rep.removed_input_points;
  std::size_t next_to_anchor = 0;
  ICon::internal::Vec3_array in3;
  for (const Point_3& p : input) in3.emplace_back(p.x(), p.y(), p.z());
  ICon::internal::Kd_tree tree(in3.data(), in3.size());
  ICon::internal::Knn_buffer b;
  for (std::size_t i = n_kept; i < pts.size(); ++i) {
    tree.knn(ICon::internal::Vec3(pts[i].xyz[0], pts[i].xyz[1], pts[i].xyz[2]), 1, b);
    next_to_anchor += input[b[0].index].x() > cut;
  }
  std::printf("anchors: %zu anchored, %zu added, %zu of them nearest to an anchor\n", anchors.size(), rep.added_points,
              next_to_anchor);
  CHECK(rep.added_points > 0);
  CHECK(next_to_anchor == 0);
  for (const Anchored& a : pts)
    CHECK(std::abs(std::sqrt(a.nxyz[0] * a.nxyz[0] + a.nxyz[1] * a.nxyz[1] + a.nxyz[2] * a.nxyz[2]) - 1.0) < 1e-9);
}

TEST_CASE("iterative_consolidation on CGAL::Point_set_3, with and without normals", "[consolidation]") {
  Scanned s = make_scan("bear", 0.003, 0.01, 120);
  std::vector<Point_with_normal> ref = s.points;
  ICon::iterative_consolidation(ref, maps());
  CGAL::Point_set_3<Point_3, Vector_3> ps;  // no normal property: estimated, then added
  for (const auto& p : s.points) ps.insert(p.first);
  const auto rep = ICon::iterative_consolidation(ps);
  REQUIRE(ps.has_normal_map());
  REQUIRE(ps.size() == ref.size());
  CHECK(rep.output_points == ps.size());
  std::size_t i = 0, differ = 0;
  for (auto it = ps.begin(); it != ps.end(); ++it, ++i)
    differ += (ps.point(*it) != ref[i].first || ps.normal(*it) != ref[i].second);
  CHECK(differ == 0);
  // With valid normals, they are used (and kept for the input points).
  CGAL::Point_set_3<Point_3, Vector_3> ps2(true);
  for (const auto& p : ref) ps2.insert(p.first, p.second);
  const auto rep2 = ICon::iterative_consolidation(ps2);
  CHECK(rep2.input_normals_used);
  CHECK(rep2.time_normals == 0.0);
}

TEST_CASE("iterative_consolidation: bad input is refused before anything changes", "[consolidation]") {
  const Surface_mesh sphere = make_sphere_mesh(Point_3(0, 0, 0), 1.0);
  const std::vector<Point_with_normal> good = sample_mesh(sphere, 2000, 5);
  auto refused = [&](std::vector<Point_with_normal> p, const auto& np) {
    const std::vector<Point_with_normal> before = p;
    CHECK_THROWS_AS(ICon::iterative_consolidation(p, np), ICon::Invalid_input);
    return same(p, before);
  };
  CHECK(refused(std::vector<Point_with_normal>(good.begin(), good.begin() + 20), maps()));  // too few
  std::vector<Point_with_normal> nan = good;
  nan[17].first = Point_3(std::numeric_limits<double>::quiet_NaN(), 0, 0);
  CHECK_THROWS_AS(ICon::iterative_consolidation(nan, maps()), ICon::Invalid_input);
  CHECK(std::isnan(nan[17].first.x()));
  CHECK(nan.size() == good.size());
  std::vector<Point_with_normal> same_point(100, good[0]);
  CHECK(refused(same_point, maps()));
  CHECK(refused(good, maps().select_percentage(0.0)));
  CHECK(refused(good, maps().select_percentage(0.5)));  // 10 particles: too few
  CHECK(refused(good, maps().select_percentage(101.0)));
  CHECK(refused(good, maps().maximum_number_of_iterations(0)));
  CHECK(refused(good, maps().maximum_number_of_iterations(-1)));
  CHECK(refused(good, maps().number_of_repulsion_passes(-1)));
  CHECK(refused(good, maps().termination_drop_ratio(1.5)));
  CHECK(refused(good, maps().termination_min_new_fraction(-0.1)));
  CHECK(refused(good, maps().selection_radius(0.0)));
  CHECK(refused(good, maps().target_spacing(-1.0)));
  CHECK(refused(good, maps().neighbor_radius(std::numeric_limits<double>::infinity())));
  CHECK(refused(good, maps().threshold_distance(0.0)));
  CHECK(refused(good, maps().number_of_iterations(0)));
  CHECK(refused(good, maps().min_component_fraction(-0.1)));
  CHECK(refused(good, maps().min_component_fraction(1.0)));
  CHECK(refused(good, maps().min_component_fraction(std::numeric_limits<double>::quiet_NaN())));
  // Invalid normals are not refused: they are re-estimated (input_normals_used false).
  std::vector<Point_with_normal> zero_normals = good;
  zero_normals[3].second = Vector_3(0, 0, 0);
  const auto rep = ICon::iterative_consolidation(zero_normals, maps());
  CHECK(!rep.input_normals_used);
}

namespace {
/// Flags as a readable property map keyed by the element (pair): the flag of the element's address
/// offset in the vector it was built for.
struct Context_of_pair_map {
  using key_type = Point_with_normal;
  using value_type = bool;
  using reference = bool;
  using category = boost::readable_property_map_tag;
  const Point_with_normal* first = nullptr;
  const std::vector<std::uint8_t>* flags = nullptr;
  friend bool get(const Context_of_pair_map& m, const Point_with_normal& p) {
    return (*m.flags)[std::size_t(&p - m.first)] != 0;
  }
};

/// Mean distance from each of `a` to its nearest in `b`.
double mean_nn_distance(const std::vector<Point_3>& a, const std::vector<Point_3>& b) {
  if (a.empty() || b.empty()) return 0.0;
  ICon::internal::Vec3_array b3;
  for (const Point_3& p : b) b3.emplace_back(p.x(), p.y(), p.z());
  ICon::internal::Kd_tree tree(b3.data(), b3.size());
  ICon::internal::Knn_buffer buf;
  double sum = 0.0;
  for (const Point_3& p : a) {
    tree.knn(ICon::internal::Vec3(p.x(), p.y(), p.z()), 1, buf);
    sum += std::sqrt(buf[0].squared_distance);
  }
  return sum / double(a.size());
}
}  // namespace

TEST_CASE("iterative_consolidation: context points come back bit-identical and are never particles",
          "[consolidation]") {
  Scanned s = make_scan("cow", 0.003, 0.01, 120);
  std::vector<double> xs;
  for (const auto& p : s.points) xs.push_back(p.first.x());
  std::nth_element(xs.begin(), xs.begin() + std::ptrdiff_t(xs.size() / 3), xs.end());
  const double cut = xs[xs.size() / 3];
  std::vector<Point_with_normal> pts = s.points;
  for (std::size_t i = 0; i < pts.size(); ++i)  // recognisable normals on the context points
    if (pts[i].first.x() < cut) pts[i].second = Vector_3(0.25, -0.5, 1.5);
  std::vector<std::uint8_t> flags(pts.size());
  std::size_t n_context = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) n_context += (flags[i] = pts[i].first.x() < cut ? 1 : 0);
  const std::vector<Point_with_normal> before = pts;
  const auto rep =
      ICon::iterative_consolidation(pts, maps().point_is_context_map(Context_of_pair_map{pts.data(), &flags}));
  CHECK(rep.context_points == n_context);
  CHECK(!rep.input_normals_used);  // the context normals are not unit: every normal is estimated
  // Every context point is kept, unchanged bit for bit (point and normal), in its order.
  std::vector<Point_with_normal> ctx_before, ctx_after;
  for (const auto& p : before)
    if (p.first.x() < cut) ctx_before.push_back(p);
  const std::size_t n_kept = before.size() - rep.removed_input_points;
  for (std::size_t i = 0; i < n_kept; ++i)
    if (pts[i].second == Vector_3(0.25, -0.5, 1.5)) ctx_after.push_back(pts[i]);
  CHECK(same(ctx_before, ctx_after));
  // Particles: 5% of the other points only.
  REQUIRE(!rep.iterations.empty());
  const auto& it0 = rep.iterations[0];
  CHECK(it0.alive_particles + it0.removed_particles == std::size_t(0.05 * double(before.size() - n_context) + 1e-9));
  // No added point has a context point as its nearest input point.
  ICon::internal::Vec3_array in3;
  for (const auto& p : before) in3.emplace_back(p.first.x(), p.first.y(), p.first.z());
  ICon::internal::Kd_tree tree(in3.data(), in3.size());
  ICon::internal::Knn_buffer b;
  std::size_t next_to_context = 0;
  for (std::size_t i = n_kept; i < pts.size(); ++i) {
    tree.knn(ICon::internal::Vec3(pts[i].first.x(), pts[i].first.y(), pts[i].first.z()), 1, b);
    next_to_context += flags[b[0].index];
  }
  std::printf("context: %zu context points of %zu, %zu added, %zu nearest to a context point\n", n_context,
              before.size(), rep.added_points, next_to_context);
  CHECK(rep.added_points > 0);
  CHECK(next_to_context == 0);
  // All context: too few particles, refused before anything changes.
  std::vector<std::uint8_t> all(pts.size(), 1);
  std::vector<Point_with_normal> q = s.points;
  CHECK_THROWS_AS(ICon::iterative_consolidation(q, maps().point_is_context_map(Context_of_pair_map{q.data(), &all})),
                  ICon::Invalid_input);
  CHECK(same(q, s.points));
}

TEST_CASE("iterative_consolidation: a tile with its halo as context matches the whole cloud inside the tile",
          "[consolidation]") {
  // DESIGN.md section 12: a tiled run consolidates each tile with a halo of context points, with h,
  // the spacing, the selection radius and the noise distance fixed from outside. Here the tile is
  // the half x < 0 of a cow scan, the halo the points with 0 <= x < 2h; inside the core x < -h the
  // tile's output is compared with the whole cloud's (same fixed settings), and, as the yardstick,
  // the whole cloud's with another seed (the particles are a random subset: two seeds differ).
  Scanned s = make_scan("cow", 0.0025, 0.02, 160);
  // Oriented normals from the whole cloud (a tiled run gets them from a global pass).
  std::vector<Point_with_normal> cloud = s.points;
  {
    ICon::internal::Vec3_array p3, n3;
    for (const auto& p : cloud) p3.emplace_back(p.first.x(), p.first.y(), p.first.z());
    ICon::internal::Kd_tree t(p3.data(), p3.size());
    ICon::internal::pca_normals<CGAL::Parallel_tag>(p3, t, 18, n3);
    ICon::internal::orient_normals_priority<CGAL::Parallel_tag>(p3, t, 18, 1, n3);
    for (std::size_t i = 0; i < cloud.size(); ++i) cloud[i].second = Vector_3(n3[i].x(), n3[i].y(), n3[i].z());
  }
  std::vector<Point_with_normal> probe = cloud;
  const auto r0 = ICon::iterative_consolidation(probe, maps());
  REQUIRE(!r0.iterations.empty());
  const double h = r0.iterations[0].h;
  auto fixed = maps()
                   .neighbor_radius(h / 2)
                   .target_spacing(r0.spacing)
                   .selection_radius(r0.selection_radius)
                   .threshold_distance(r0.noise_threshold);
  struct Out {
    std::vector<Point_3> kept_core, added_core;
    std::size_t removed_core = 0;
  };
  const double core = -h;
  auto split_output = [&](const std::vector<Point_with_normal>& out, std::size_t n_kept) {
    Out o;
    for (std::size_t i = 0; i < out.size(); ++i)
      if (out[i].first.x() < core) (i < n_kept ? o.kept_core : o.added_core).push_back(out[i].first);
    return o;
  };
  std::size_t input_core = 0;
  for (const auto& p : cloud) input_core += p.first.x() < core;
  // The whole cloud, seeds 1 and 2.
  std::vector<Point_with_normal> w1 = cloud, w2 = cloud;
  const auto rw1 = ICon::iterative_consolidation(w1, fixed.random_seed(1));
  const auto rw2 = ICon::iterative_consolidation(w2, fixed.random_seed(2));
  const Out o1 = split_output(w1, cloud.size() - rw1.removed_input_points);
  const Out o2 = split_output(w2, cloud.size() - rw2.removed_input_points);
  // The tile with its halo.
  std::vector<Point_with_normal> tile;
  std::vector<std::uint8_t> flags;
  for (const auto& p : cloud)
    if (p.first.x() < 2 * h) {
      tile.push_back(p);
      flags.push_back(p.first.x() >= 0.0 ? 1 : 0);
    }
  const std::size_t tile_in = tile.size();
  const auto rt = ICon::iterative_consolidation(
      tile, fixed.random_seed(1).point_is_context_map(Context_of_pair_map{tile.data(), &flags}));
  const Out ot = split_output(tile, tile_in - rt.removed_input_points);
  // Metrics inside the core: input points removed, points added, and the mean distance from each
  // added point to the other run's output (in units of the target spacing).
  auto all_core = [](const Out& o) {
    std::vector<Point_3> v = o.kept_core;
    v.insert(v.end(), o.added_core.begin(), o.added_core.end());
    return v;
  };
  const double sp = r0.spacing;
  const std::size_t removed1 = input_core - o1.kept_core.size(), removed2 = input_core - o2.kept_core.size(),
                    removedt = input_core - ot.kept_core.size();
  const double d_seed =
      0.5 * (mean_nn_distance(o2.added_core, all_core(o1)) + mean_nn_distance(o1.added_core, all_core(o2))) / sp;
  const double d_tile =
      0.5 * (mean_nn_distance(ot.added_core, all_core(o1)) + mean_nn_distance(o1.added_core, all_core(ot))) / sp;
  std::printf(
      "tile: core %zu input points (of %zu), h %.4f, spacing %.5f | removed in core: whole %zu, whole seed 2 %zu, tile "
      "%zu | added in core: whole %zu, whole seed 2 %zu, tile %zu | mean added-to-output distance / spacing: seed 2 "
      "vs whole %.3f, tile vs whole %.3f\n",
      input_core, cloud.size(), h, sp, removed1, removed2, removedt, o1.added_core.size(), o2.added_core.size(),
      ot.added_core.size(), d_seed, d_tile);
  // The same points removed in the core, up to the seed's variation.
  const double removed_spread = std::abs(double(removed2) - double(removed1));
  CHECK(std::abs(double(removedt) - double(removed1)) <= 2.0 * removed_spread + 0.01 * double(removed1) + 2.0);
  // As many points added in the core, and as close to the whole cloud's output, as another seed.
  const double added_spread = std::abs(double(o2.added_core.size()) - double(o1.added_core.size()));
  CHECK(std::abs(double(ot.added_core.size()) - double(o1.added_core.size())) <=
        2.0 * added_spread + 0.1 * double(o1.added_core.size()) + 2.0);
  CHECK(d_tile <= 1.5 * d_seed + 0.05);
}

TEST_CASE("iterative_consolidation: the components of fewer than min_component_fraction points are removed",
          "[consolidation]") {
  // The engine's components against a brute-force union-find: 400 random points in the unit cube,
  // link 0.09 (a few large components and many small ones).
  {
    ICon_test::Random rng(3);
    ICon::internal::Vec3_array p;
    for (int i = 0; i < 400; ++i) p.emplace_back(rng.uniform(), rng.uniform(), rng.uniform());
    const double link = 0.09;
    std::vector<std::size_t> parent(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) parent[i] = i;
    std::function<std::size_t(std::size_t)> root = [&](std::size_t i) {
      return parent[i] == i ? i : parent[i] = root(parent[i]);
    };
    for (std::size_t i = 0; i < p.size(); ++i)
      for (std::size_t j = 0; j < i; ++j)
        if ((p[i] - p[j]).squaredNorm() <= link * link) parent[root(i)] = root(j);
    std::vector<std::size_t> size(p.size(), 0);
    for (std::size_t i = 0; i < p.size(); ++i) ++size[root(i)];
    const std::size_t largest = std::size_t(std::max_element(size.begin(), size.end()) - size.begin());
    for (std::size_t min_size : {std::size_t(2), std::size_t(5), std::size_t(1000)}) {
      std::vector<std::uint8_t> small, small_parallel;
      ICon::internal::small_component_flags<CGAL::Sequential_tag>(p, link, min_size, small);
      ICon::internal::small_component_flags<CGAL::Parallel_tag>(p, link, min_size, small_parallel);
      CHECK(small_parallel == small);
      std::size_t mismatches = 0, flagged = 0;
      for (std::size_t i = 0; i < p.size(); ++i) {
        const bool expected = root(i) != largest && size[root(i)] < min_size;
        mismatches += (small[i] != 0) != expected ? 1 : 0;
        flagged += small[i];
      }
      INFO("min_size " << min_size << ", flagged " << flagged);
      CHECK(mismatches == 0);
      CHECK((min_size == 2 ? flagged < p.size() : flagged > 0));
    }
  }
  // The tangent-plane exemption: a 20 x 20 grid of the plane z = 0 (spacing 1, normals +z); of the
  // flagged points, the one 0.5 above the plane is cleared (tolerance 2), the one 3 above and the
  // skipped one stay flagged.
  {
    ICon::internal::Vec3_array p, n;
    for (int i = 0; i < 20; ++i)
      for (int j = 0; j < 20; ++j) {
        p.emplace_back(i, j, 0.0);
        n.emplace_back(0.0, 0.0, 1.0);
      }
    const std::size_t a = p.size();
    p.emplace_back(9.5, 9.5, 0.5);
    p.emplace_back(4.5, 14.5, 3.0);
    p.emplace_back(14.5, 4.5, 0.2);
    for (int k = 0; k < 3; ++k) n.emplace_back(0.0, 0.0, 1.0);
    std::vector<std::uint8_t> flag(p.size(), 0), skip(p.size(), 0);
    flag[a] = flag[a + 1] = flag[a + 2] = 1;
    skip[a + 2] = 1;
    ICon::internal::unflag_near_tangent_plane<CGAL::Parallel_tag>(p, n, &skip, 2.0, flag);
    CHECK(flag[a] == 0);
    CHECK(flag[a + 1] == 1);
    CHECK(flag[a + 2] == 1);
    CHECK(std::count(flag.begin(), flag.end(), std::uint8_t(1)) == 2);
  }
  // The driver: a sampled unit sphere, an outlier cluster of 30 points (radius 0.05, centre 0.7
  // off the surface) and 6 isolated points 0.8 off it. The other outlier stages are off, so that
  // only the component removal can remove them; anchors are never removed.
  const Surface_mesh sphere = make_sphere_mesh(Point_3(0, 0, 0), 1.0);
  std::vector<Point_with_normal> cloud = sample_mesh(sphere, 3000, 7);
  const std::size_t n_sphere = cloud.size();
  const Point_3 centre(0, 0, 1.7);
  ICon_test::Random rng(5);
  for (int i = 0; i < 30; ++i) {
    const Vector_3 d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    cloud.emplace_back(centre + 0.05 / std::sqrt(3.0) * d, Vector_3(0, 0, 1));
  }
  const std::vector<Point_3> isolated = {Point_3(1.8, 0, 0),  Point_3(-1.8, 0, 0), Point_3(0, 1.8, 0),
                                         Point_3(0, -1.8, 0), Point_3(0, 0, -1.8), Point_3(1.3, 1.3, 0)};
  for (const Point_3& q : isolated) cloud.emplace_back(q, Vector_3(1, 0, 0));
  auto np = maps().remove_sample_noise(false).remove_particle_outliers(false);
  auto near = [](const std::vector<Point_with_normal>& out, const Point_3& q, double r) {
    std::size_t n = 0;
    for (const auto& p : out) n += CGAL::squared_distance(p.first, q) <= r * r ? 1 : 0;
    return n;
  };
  {
    std::vector<Point_with_normal> out = cloud;
    const auto rep = ICon::iterative_consolidation(out, np);
    std::printf("components: %zu removed as small components (of 36 outliers), %zu added, %zu out\n",
                rep.removed_component_points, rep.added_points, out.size());
    CHECK(rep.removed_component_points == 36);
    CHECK(rep.removed_input_points == 36);
    CHECK(rep.output_points == cloud.size() - 36 + rep.added_points);
    CHECK(near(out, centre, 0.3) == 0);  // the cluster and any point added around it
    for (const Point_3& q : isolated) CHECK(near(out, q, 0.3) == 0);
    // Every sphere sample kept, in order.
    bool kept = true;
    for (std::size_t i = 0; i < n_sphere; ++i) kept = kept && out[i].first == cloud[i].first;
    CHECK(kept);
  }
  {
    std::vector<Point_with_normal> out = cloud;
    const auto rep = ICon::iterative_consolidation(out, np.min_component_fraction(0.0));
    CHECK(rep.removed_component_points == 0);
    CHECK(near(out, centre, 0.06) >= 30);
    for (const Point_3& q : isolated) CHECK(near(out, q, 1e-9) == 1);
  }
  {
    // The isolated points as anchors: kept; the cluster still removed.
    std::vector<Point_with_normal> out = cloud;
    std::vector<std::uint8_t> anchor(cloud.size(), 0);
    for (std::size_t i = cloud.size() - isolated.size(); i < cloud.size(); ++i) anchor[i] = 1;
    const auto rep =
        ICon::iterative_consolidation(out, np.point_is_constrained_map(Context_of_pair_map{out.data(), &anchor}));
    CHECK(rep.removed_component_points == 30);
    CHECK(near(out, centre, 0.3) == 0);
    for (const Point_3& q : isolated) CHECK(near(out, q, 1e-9) == 1);
  }
}

// ============================================================= the normals' neighbourhood size

TEST_CASE("iterative_consolidation: the normals' neighbourhood grows with the depth noise", "[consolidation]") {
  using ICon::internal::Vec3;
  using ICon::internal::Vec3_array;
  // An even sampling of the unit sphere, spacing about sqrt(4 pi / n), displaced along the normal by
  // Gaussian noise s. On a plane the variation of a ball of radius r is s^2 / (s^2 + r^2 / 2): it
  // falls to 0.07 at k + 1 = pi r^2 / spacing^2 = 84 s^2 / spacing^2, about 5 for s = spacing / 4
  // (k = 18 is enough), 41 for s = 0.7 spacing and 84 for s = spacing.
  const std::size_t n = 20000;
  const double spacing = std::sqrt(4.0 * 3.14159265358979323846 / double(n));
  Vec3_array clean, truth;
  fibonacci_unit_sphere(
      n, [](double) { return true; }, clean, truth);
  std::vector<std::size_t> chosen;
  std::vector<double> error_auto, error_18;
  for (double s : {0.0, 0.25, 0.7, 1.0}) {
    Vec3_array pts = clean;
    std::mt19937_64 rng(3);
    std::normal_distribution<double> gauss(0.0, 1.0);
    for (std::size_t i = 0; i < pts.size(); ++i) pts[i] += s * spacing * gauss(rng) * truth[i];
    ICon::internal::Kd_tree tree;
    tree.build<CGAL::Sequential_tag>(pts.data(), pts.size());
    std::vector<double> medians;
    const std::size_t k = ICon::internal::choose_normal_neighbors<CGAL::Sequential_tag>(pts, tree, &medians);
    chosen.push_back(k);
    REQUIRE(!medians.empty());
    // The medians fall with k, the last one tried is the first under the target (or the largest k).
    for (std::size_t r = 1; r < medians.size(); ++r) CHECK(medians[r] < medians[r - 1]);
    CHECK((medians.back() <= ICon::internal::adaptive_normal_target_variation || k == 90));
    for (std::size_t r = 0; r + 1 < medians.size(); ++r)
      CHECK(medians[r] > ICon::internal::adaptive_normal_target_variation);
    // The driver's normals with that k and with k = 18: oriented, closer to the truth with the k chosen.
    auto mean_error = [&](std::size_t requested, Vec3_array& normals) {
      ICon::internal::estimate_consolidation_normals<CGAL::Parallel_tag>(
          pts, tree, ICon::Orientation_policy::PRIORITY_PROPAGATION, requested, normals);
      double sum = 0.0;
      std::size_t outward = 0;
      for (std::size_t i = 0; i < pts.size(); ++i) {
        sum += std::acos(std::min(1.0, std::abs(normals[i].dot(truth[i]))));
        outward += normals[i].dot(truth[i]) > 0.0;
      }
      CHECK(outward == pts.size());
      return sum / double(pts.size()) * 180.0 / 3.14159265358979323846;
    };
    Vec3_array normals_auto, normals_18;
    error_auto.push_back(mean_error(0, normals_auto));
    error_18.push_back(mean_error(18, normals_18));
    INFO("noise " << s << " spacing: k " << k << ", mean error " << error_auto.back()
                  << " deg (k = 18: " << error_18.back() << ")");
    CHECK(error_auto.back() <= error_18.back());
    if (k == 18) CHECK(error_auto.back() == error_18.back());
    if (s == 1.0) {
      // The thinned orientation is deterministic for any thread count.
      Vec3_array sequential;
      ICon::internal::estimate_consolidation_normals<CGAL::Sequential_tag>(
          pts, tree, ICon::Orientation_policy::PRIORITY_PROPAGATION, 0, sequential);
      CHECK(sequential == normals_auto);
    }
  }
  CHECK(chosen[0] == 18);
  CHECK(chosen[1] == 18);
  CHECK(chosen[2] > 18);
  CHECK(chosen[3] >= 60);
  for (std::size_t i = 1; i < chosen.size(); ++i) CHECK(chosen[i] >= chosen[i - 1]);
  // With noise of one spacing the larger neighbourhood at least halves the error of k = 18.
  CHECK(error_auto[3] < 0.5 * error_18[3]);
}

TEST_CASE("iterative_consolidation: normals of a dense scan whose noise exceeds its spacing", "[consolidation]") {
  // The cow at grid 600 (4 views, 0.25% depth noise, 2% outliers: 273k points, mean spacing 0.24%
  // of the diagonal): with k = 18 the PCA normals are 21 degrees off and 58% outward (normals.md,
  // "Neighbourhood size").
  if (!load_development_mesh("cow")) return;
  const Scanned s = make_scan("cow", 0.0025, 0.02, 600);
  ICon::internal::Vec3_array pts;
  for (const Point_3& p : s.scan.points) pts.emplace_back(p.x(), p.y(), p.z());
  ICon::internal::Kd_tree tree;
  tree.build<CGAL::Parallel_tag>(pts.data(), pts.size());
  for (std::size_t requested : {std::size_t(18), std::size_t(0)}) {
    ICon::internal::Vec3_array normals;
    const std::size_t k = ICon::internal::estimate_consolidation_normals<CGAL::Parallel_tag>(
        pts, tree, ICon::Orientation_policy::PRIORITY_PROPAGATION, requested, normals);
    std::size_t outward = 0;
    double error = 0.0;
    for (std::size_t i = 0; i < s.scan.n_inliers; ++i) {
      const ICon::internal::Vec3 t(s.scan.normals[i].x(), s.scan.normals[i].y(), s.scan.normals[i].z());
      outward += normals[i].dot(t) > 0.0;
      error += std::acos(std::min(1.0, std::abs(normals[i].dot(t))));
    }
    const double outward_pct = 100.0 * double(outward) / double(s.scan.n_inliers);
    error *= 180.0 / 3.14159265358979323846 / double(s.scan.n_inliers);
    INFO(pts.size() << " points, k " << k << ": inliers " << outward_pct << "% outward, mean error " << error
                    << " deg");
    if (requested == 18) {
      CHECK(error > 15.0);
      CHECK(outward_pct < 90.0);
    } else {
      CHECK(k >= 60);
      CHECK(error < 10.0);
      CHECK(outward_pct >= 99.0);
    }
  }
}

TEST_CASE("iterative_consolidation: the sample-noise removal keeps points on a sheet, not outliers or clusters",
          "[consolidation]") {
  using ICon::internal::Vec3;
  // A noisy 40 x 40 sheet of spacing 1 (noise 0.2 along z), one point 3 above it, one 1.5 above
  // it, a ball of 30 points of radius 1 above it, 30 far points: all flagged far; the sheet's
  // points are kept (keep_sheet_samples: variation <= 0.1, height <= 1 spacing, the 18th
  // neighbour within 4 spacings, which the sheet's corners, with a quarter disc, may miss), the
  // points off it are not. A ball's point sees 18 of its 29 others as a flattened cap: a few
  // pass (2 of 30 here); the small-component removal after the loop takes such clusters.
  ICon::internal::Vec3_array P;
  std::mt19937_64 rng(9);
  std::normal_distribution<double> gauss(0.0, 0.2);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) P.emplace_back(double(i), double(j), gauss(rng));
  const std::size_t sheet = P.size();
  P.emplace_back(20.3, 20.4, 3.0);
  P.emplace_back(10.3, 10.4, 1.5);
  while (P.size() < sheet + 32) {
    const Vec3 d(uni(rng), uni(rng), uni(rng));
    if (d.norm() <= 1.0) P.push_back(Vec3(30.0, 30.0, 8.0) + d);
  }
  for (int i = 0; i < 30; ++i) P.emplace_back(100.0 + 10.0 * i, -50.0, 40.0);
  ICon::internal::Kd_tree tree;
  tree.build<CGAL::Sequential_tag>(P.data(), P.size());
  std::vector<std::uint8_t> far(P.size(), 1);
  ICon::internal::keep_sheet_samples<CGAL::Parallel_tag>(P, tree, 1.0, far);
  std::size_t sheet_kept = 0, interior = 0, interior_kept = 0;
  for (std::size_t i = 0; i < sheet; ++i) {
    sheet_kept += far[i] == 0;
    const bool inside = P[i].x() >= 3.0 && P[i].x() <= 36.0 && P[i].y() >= 3.0 && P[i].y() <= 36.0;
    interior += inside;
    interior_kept += inside && far[i] == 0;
  }
  CHECK(interior_kept == interior);
  CHECK(sheet_kept >= sheet - 40);
  CHECK(far[sheet] == 1);
  CHECK(far[sheet + 1] == 1);
  std::size_t ball_kept = 0;
  for (std::size_t i = sheet + 2; i < sheet + 32; ++i) ball_kept += far[i] == 0;
  CHECK(ball_kept <= 5);
  for (std::size_t i = sheet + 32; i < P.size(); ++i) CHECK(far[i] == 1);
  // The thresholds: the same sheet with noise 0.8 (variation about 0.18) keeps less than half.
  for (std::size_t i = 0; i < sheet; ++i) P[i].z() *= 4.0;
  tree.build<CGAL::Sequential_tag>(P.data(), P.size());
  std::fill(far.begin(), far.end(), std::uint8_t(1));
  ICon::internal::keep_sheet_samples<CGAL::Sequential_tag>(P, tree, 1.0, far);
  sheet_kept = 0;
  for (std::size_t i = 0; i < sheet; ++i) sheet_kept += far[i] == 0;
  INFO(sheet_kept << " of " << sheet << " kept with noise 0.8");
  CHECK(sheet_kept < sheet / 2);
}

TEST_CASE("iterative_consolidation: the sample-noise removal gives back the points chained to the surface",
          "[consolidation]") {
  using ICon::internal::Vec3;
  // A 30 x 30 sheet of spacing 1 (not far), a thin strip leaving its border at the sheet's spacing
  // (a thin part's tip: 8 points along x, flagged far, 1 apart), a point 3 above the sheet, a ball
  // of 30 points of radius 1 centred 6 above it and 20 scattered points 10 apart (all far). The
  // chains give back the whole strip, one link per round, and nothing else (keep_chained_samples:
  // links of at most 2 spacings). Every point far: nothing to join to, nothing given back.
  ICon::internal::Vec3_array P;
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j) P.emplace_back(double(i), double(j), 0.0);
  const std::size_t sheet = P.size();
  for (int i = 0; i < 8; ++i) P.emplace_back(30.0 + double(i), 15.0, 0.1 * double(i % 2));
  const std::size_t strip_end = P.size();
  P.emplace_back(15.3, 15.4, 3.0);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  while (P.size() < strip_end + 31) {
    const Vec3 d(uni(rng), uni(rng), uni(rng));
    if (d.norm() <= 1.0) P.push_back(Vec3(10.0, 10.0, 6.0) + d);
  }
  for (int i = 0; i < 20; ++i) P.emplace_back(-20.0 - 10.0 * i, 50.0, 30.0);
  ICon::internal::Kd_tree tree;
  tree.build<CGAL::Sequential_tag>(P.data(), P.size());
  std::vector<std::uint8_t> far(P.size(), 1);
  std::fill(far.begin(), far.begin() + std::ptrdiff_t(sheet), std::uint8_t(0));
  std::vector<std::uint8_t> far_sequential = far;
  ICon::internal::keep_chained_samples<CGAL::Parallel_tag>(P, tree, 1.0, far);
  ICon::internal::keep_chained_samples<CGAL::Sequential_tag>(P, tree, 1.0, far_sequential);
  CHECK(far == far_sequential);
  for (std::size_t i = 0; i < sheet; ++i) CHECK(far[i] == 0);
  for (std::size_t i = sheet; i < strip_end; ++i) CHECK(far[i] == 0);
  for (std::size_t i = strip_end; i < P.size(); ++i) CHECK(far[i] == 1);
  // The link: a strip whose points are 2.5 spacings apart is not given back beyond the sheet's reach.
  for (std::size_t i = sheet; i < strip_end; ++i) P[i] = Vec3(29.0 + 2.5 * double(i - sheet + 1), 15.0, 0.0);
  tree.build<CGAL::Sequential_tag>(P.data(), P.size());
  std::fill(far.begin() + std::ptrdiff_t(sheet), far.end(), std::uint8_t(1));
  ICon::internal::keep_chained_samples<CGAL::Parallel_tag>(P, tree, 1.0, far);
  for (std::size_t i = sheet; i < P.size(); ++i) CHECK(far[i] == 1);
  std::fill(far.begin(), far.end(), std::uint8_t(1));
  ICon::internal::keep_chained_samples<CGAL::Parallel_tag>(P, tree, 1.0, far);
  for (std::size_t i = 0; i < P.size(); ++i) CHECK(far[i] == 1);
}

TEST_CASE("iterative_consolidation: particles with almost no input points nearby are not up-sampling centres",
          "[consolidation]") {
  using ICon::internal::Vec3;
  // A 60 x 60 grid of spacing 1 on z = 0 (the scan) and, 20 above it, isolated points 10 apart
  // (uniform outliers), plus a group of 2 and a group of 3 points 40 above it. Particles: every 4th
  // grid point (15 x 15), one on each isolated point and one on each group. With r = 4 a plane
  // particle away from the border has 51 points within r, the median is 51 and a centre needs
  // ceil(0.05 * 51) = 3: the particles on single points and on the pair lose their centre flag,
  // the one on the triple keeps it, a static particle (not a centre) stays so and is not counted.
  ICon::internal::Vec3_array P, X;
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) P.emplace_back(double(i), double(j), 0.0);
  for (int i = 0; i < 6; ++i) P.emplace_back(5.0 + 10.0 * i, 30.0, 20.0);
  P.emplace_back(10.0, 10.0, 40.0);
  P.emplace_back(10.5, 10.0, 40.0);
  P.emplace_back(40.0, 10.0, 40.0);
  P.emplace_back(40.5, 10.0, 40.0);
  P.emplace_back(40.0, 10.5, 40.0);
  for (int i = 2; i < 60; i += 4)
    for (int j = 2; j < 60; j += 4) X.emplace_back(double(i) + 0.3, double(j) + 0.2, 0.1);
  const std::size_t plane = X.size();
  for (int i = 0; i < 6; ++i) X.emplace_back(5.0 + 10.0 * i + 0.2, 30.0, 20.3);
  X.emplace_back(10.2, 10.1, 40.2);  // on the pair
  X.emplace_back(40.2, 10.1, 40.2);  // on the triple
  X.emplace_back(5.2, 30.0, 20.1);   // a static particle on an isolated point
  ICon::internal::Kd_tree tree;
  tree.build<CGAL::Sequential_tag>(P.data(), P.size());
  std::vector<std::uint8_t> centre(X.size(), 1);
  centre.back() = 0;
  std::vector<std::uint8_t> centre_sequential = centre;
  const std::size_t cleared = ICon::internal::exclude_unsupported_centres<CGAL::Parallel_tag>(X, tree, 4.0, centre);
  const std::size_t cleared_sequential =
      ICon::internal::exclude_unsupported_centres<CGAL::Sequential_tag>(X, tree, 4.0, centre_sequential);
  CHECK(centre == centre_sequential);
  CHECK(cleared == cleared_sequential);
  CHECK(cleared == 7);
  for (std::size_t i = 0; i < plane; ++i) CHECK(centre[i] == 1);
  for (std::size_t i = plane; i < plane + 7; ++i) CHECK(centre[i] == 0);
  CHECK(centre[plane + 7] == 1);
  CHECK(centre.back() == 0);
  // With r = 0.2 no scan point lies within r of a particle (the nearest is 0.22 or more away):
  // the median is 0 and nothing is cleared.
  std::fill(centre.begin(), centre.end(), std::uint8_t(1));
  CHECK(ICon::internal::exclude_unsupported_centres<CGAL::Sequential_tag>(X, tree, 0.2, centre) == 0);
  for (std::uint8_t c : centre) CHECK(c == 1);
}

}  // namespace test_iterative_consolidation_cpp
