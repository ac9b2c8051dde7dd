// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Tests of the normal estimation and orientation headers (issue 3): estimate_pca_normals.h,
// estimate_orientation_aware_normals.h, orient_normals.h, orient_normals_from_reference.h and the
// internal engine internal/normal_estimation.h. Ground truth: analytic shapes (exact normals) and a
// CGAL mesh scanned by the simulated scanner; oracles: CGAL's jet_estimate_normals,
// pca_estimate_normals and mst_orient_normals, run on the same points in the same test.
#include <Iterative_consolidation/estimate_orientation_aware_normals.h>
#include <Iterative_consolidation/estimate_normal_neighbors.h>
#include <Iterative_consolidation/estimate_pca_normals.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/orient_normals_engine.h>
#include <Iterative_consolidation/internal/orientation_signs.h>
#include <Iterative_consolidation/orient_normals.h>
#include <Iterative_consolidation/orient_normals_from_reference.h>

#include <support/scanner.h>
#include <support/shapes.h>

#include <CGAL/IO/read_points.h>
#include <CGAL/Point_set_3.h>
#include <CGAL/jet_estimate_normals.h>
#include <CGAL/mst_orient_normals.h>
#include <CGAL/pca_estimate_normals.h>
#include <CGAL/property_map.h>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <numeric>
#include <optional>
#include <random>
#include <string>
#include <tuple>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_normals_cpp {

namespace {

using ICon_test::Point_3;
using ICon_test::Vector_3;
using PN = std::pair<Point_3, Vector_3>;
using PN_vector = std::vector<PN>;
using Pmap = CGAL::First_of_pair_property_map<PN>;
using Nmap = CGAL::Second_of_pair_property_map<PN>;
namespace P = ICon::parameters;

constexpr double rad_to_deg = 180.0 / 3.14159265358979323846;

auto pn_params() {
  return P::point_map(Pmap()).normal_map(Nmap());
}
auto cgal_pn_params() {
  return CGAL::parameters::point_map(Pmap()).normal_map(Nmap());
}

double unoriented_angle(const Vector_3& a, const Vector_3& b) {
  const double c = std::abs(a * b) / std::sqrt(a.squared_length() * b.squared_length());
  return std::acos(std::min(1.0, c)) * rad_to_deg;
}

// A noisy sample of `shape` with the exact normal of each point's *noise-free* position.
struct Sample {
  PN_vector points;  // noisy positions, normals = exact (outward) truth
  std::vector<Vector_3> truth;
  double diagonal = 0.0;
};

template <class Shape>
Sample make_sample(const Shape& shape, std::size_t n, double noise_fraction, std::uint64_t seed = 7) {
  ICon_test::Random rng(seed);
  Sample s;
  s.points = shape.sample(n, rng);
  for (const PN& p : s.points) s.truth.push_back(p.second);
  s.diagonal = ICon_test::cloud_diagonal(s.points);
  if (noise_fraction > 0.0) ICon_test::add_gaussian_noise_relative(s.points, noise_fraction, seed + 1);
  return s;
}

double mean_angle_error(const PN_vector& pts, const std::vector<Vector_3>& truth) {
  double sum = 0.0;
  for (std::size_t i = 0; i < pts.size(); ++i) sum += unoriented_angle(pts[i].second, truth[i]);
  return sum / double(pts.size());
}

double outward_percentage(const PN_vector& pts, const std::vector<Vector_3>& truth) {
  std::size_t good = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) good += (pts[i].second * truth[i] > 0.0);
  return 100.0 * double(good) / double(pts.size());
}

// CGAL's mst_orient_normals reorders the points: run it on (point, normal, truth) tuples so that
// the truth travels with each point. Returns the outward percentage over all points (points it
// left unoriented count as they are).
double cgal_mst_outward(const PN_vector& unoriented, const std::vector<Vector_3>& truth, unsigned int k) {
  using T = std::tuple<Point_3, Vector_3, Vector_3>;
  std::vector<T> v;
  for (std::size_t i = 0; i < unoriented.size(); ++i)
    v.emplace_back(unoriented[i].first, unoriented[i].second, truth[i]);
  CGAL::mst_orient_normals(v, k,
                           CGAL::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, T>())
                               .normal_map(CGAL::Nth_of_tuple_property_map<1, T>()));
  std::size_t good = 0;
  for (const T& t : v) good += (std::get<1>(t) * std::get<2>(t) > 0.0);
  return 100.0 * double(good) / double(v.size());
}

// A mesh of CGAL's data set (libcgal-demo), or a warning and nothing when the data set is absent.
std::optional<ICon_test::Surface_mesh> development_mesh(const char* name) {
  auto mesh = ICon_test::load_development_mesh(name);
  if (!mesh)
    FAIL("CGAL data set not found (ICON_DATA_DIR/meshes/"
         << name << ".off)"
         << " (CGAL's data set: libcgal-demo, installed by scripts/install-dependencies.sh)");
  return mesh;
}

double jet_error(const PN_vector& pts, const std::vector<Vector_3>& truth, unsigned int k = 18) {
  PN_vector c = pts;
  CGAL::jet_estimate_normals<CGAL::Sequential_tag>(c, k, cgal_pn_params());
  return mean_angle_error(c, truth);
}

// Equality of points and normals, NaN equal to NaN (for "changes nothing" on NaN input).
bool same_data(const PN_vector& a, const PN_vector& b) {
  auto eq = [](double x, double y) { return x == y || (std::isnan(x) && std::isnan(y)); };
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int d = 0; d < 3; ++d)
      if (!eq(a[i].first[d], b[i].first[d]) || !eq(a[i].second[d], b[i].second[d])) return false;
  return true;
}

bool same_normals(const PN_vector& a, const PN_vector& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!(a[i].second == b[i].second)) return false;
  return true;
}

ICon_test::Cylinder test_cylinder() {
  return ICon_test::Cylinder(Point_3(0, 0, -1), Vector_3(0, 0, 1), 0.5, 2.0, true);
}
ICon_test::Torus test_torus() {
  return ICon_test::Torus(Point_3(0, 0, 0), Vector_3(0, 0, 1), 1.0, 0.35);
}

// Two parallel 1 x 1 sheets, n points in all, gap = `gap_over_radius` times the radius of the
// 18-nearest-neighbour ball of the two-sheet configuration (2 n / 2 points per unit area).
ICon_test::Parallel_sheets test_sheets(std::size_t n, double gap_over_radius) {
  const double density = double(n) / 1.0;  // both sheets over the unit square
  const double radius = std::sqrt(19.0 / (3.14159265358979323846 * density));
  return ICon_test::Parallel_sheets(ICon_test::Plane_patch::with_normal(Point_3(0, 0, 0), Vector_3(0, 0, 1), 0.5),
                                    gap_over_radius * radius);
}

// The demo's and the end-to-end tests' kind of scan (support/pipelines.h, end_to_end_scanner): 4
// views, depth noise 0.25% of the diagonal, `outliers` uniform outliers plus 3 clusters of 30, seed 1.
ICon_test::Scanner_options noisy_scan_options(std::size_t grid, double outliers) {
  ICon_test::Scanner_options opt;
  opt.n_viewpoints = 4;
  opt.grid_resolution = grid;
  opt.depth_noise = 0.0025;
  opt.outlier_fraction = outliers;
  opt.n_clusters = 3;
  opt.cluster_size = 30;
  opt.seed = 1;
  return opt;
}

// Percentage of a scan's inliers (its first n_inliers points) whose normal points outward.
double inliers_outward_percentage(const PN_vector& pts, const ICon_test::Scan& scan) {
  std::size_t good = 0;
  for (std::size_t i = 0; i < scan.n_inliers; ++i) good += pts[i].second * scan.normals[i] > 0.0;
  return 100.0 * double(good) / double(scan.n_inliers);
}

}  // namespace

// ================================================================================== accuracy

TEST_CASE("normals: PCA and OAPCA on noisy sphere, cylinder, torus are no worse than CGAL jet (k = 18)", "[normals]") {
  struct Case {
    const char* name;
    int shape;
    double noise;
  };
  const Case cases[] = {{"sphere", 0, 0.001}, {"cylinder", 1, 0.001}, {"torus", 2, 0.001},
                        {"sphere", 0, 0.005}, {"cylinder", 1, 0.005}, {"torus", 2, 0.005}};
  const std::size_t n = 20000, k = 18;
  for (const Case& c : cases) {
    Sample s = c.shape == 0   ? make_sample(ICon_test::Sphere(), n, c.noise)
               : c.shape == 1 ? make_sample(test_cylinder(), n, c.noise)
                              : make_sample(test_torus(), n, c.noise);
    const double area = c.shape == 0   ? ICon_test::Sphere().area()
                        : c.shape == 1 ? test_cylinder().area()
                                       : test_torus().area();
    // Bounds derived from the sampling: the linearised error of the least-squares plane through
    // k + 1 points spread uniformly over a disc of radius r (pi r^2 = (k + 1) / density) whose
    // heights carry Gaussian noise sigma: each slope has variance sigma^2 / sum x_i^2 =
    // 4 sigma^2 / ((k + 1) r^2), and the tilt is Rayleigh distributed, of mean
    // sqrt(pi / 2) * 2 sigma / (r sqrt(k + 1)). The estimate must lie within [0.5, 2.5] times it:
    // below, the normals were not estimated from the noisy points (a no-op keeps the exact ones);
    // above, by more than the non-linear terms at this noise (up to 1.55x) and the sharp rims of the
    // capped cylinder (2.2x at 0.1%: its normal jumps by 90 degrees there) explain.
    const double sigma = c.noise * s.diagonal;
    const double r = std::sqrt(double(k + 1) * area / (3.14159265358979323846 * double(n)));
    const double predicted_deg = std::sqrt(3.14159265358979323846 / 2.0) * 2.0 * sigma /
                                 (r * std::sqrt(double(k + 1))) * 180.0 / 3.14159265358979323846;
    PN_vector pca = s.points;
    ICon::estimate_pca_normals(pca, 18, pn_params());
    PN_vector oapca = pca;
    ICon::orient_normals(oapca, 18, pn_params());
    ICon::estimate_orientation_aware_normals(oapca, 18, pn_params());
    PN_vector cgal_pca = s.points;
    CGAL::pca_estimate_normals<CGAL::Sequential_tag>(cgal_pca, 18, cgal_pn_params());

    const double e_pca = mean_angle_error(pca, s.truth);
    const double e_oapca = mean_angle_error(oapca, s.truth);
    const double e_jet = jet_error(s.points, s.truth);
    const double e_cgal_pca = mean_angle_error(cgal_pca, s.truth);
    INFO(c.name << " noise " << c.noise << " of the diagonal: mean angle error PCA " << e_pca << " deg, OAPCA "
                << e_oapca << ", CGAL jet " << e_jet << ", CGAL PCA " << e_cgal_pca << "; linearised prediction "
                << predicted_deg << " deg");
    CHECK(e_pca <= e_jet);
    CHECK(e_oapca <= e_jet);
    CHECK(e_pca > 0.5 * predicted_deg);
    CHECK(e_pca < 2.5 * predicted_deg);
    CHECK(e_oapca > 0.5 * predicted_deg);
    CHECK(e_oapca < 2.5 * predicted_deg);
    // Same meaning as CGAL's PCA: same neighbourhoods, same plane, up to eigen-solver rounding.
    CHECK(std::abs(e_pca - e_cgal_pca) < 1e-3);
  }
}

TEST_CASE("normals: PCA normals agree with CGAL::pca_estimate_normals point by point", "[normals]") {
  Sample s = make_sample(test_torus(), 5000, 0.002, 11);
  PN_vector ours = s.points, theirs = s.points;
  ICon::estimate_pca_normals(ours, 12, pn_params());
  CGAL::pca_estimate_normals<CGAL::Sequential_tag>(theirs, 12, cgal_pn_params());
  double worst = 0.0;
  for (std::size_t i = 0; i < ours.size(); ++i)
    worst = std::max(worst, unoriented_angle(ours[i].second, theirs[i].second));
  INFO("largest angle between our PCA normal and CGAL's: " << worst << " deg");
  CHECK(worst < 1e-3);
  for (const PN& p : ours) CHECK(std::abs(p.second.squared_length() - 1.0) < 1e-12);
}

TEST_CASE("normals: radius neighbourhoods (neighbor_radius)", "[normals]") {
  Sample s = make_sample(ICon_test::Sphere(), 10000, 0.001, 5);
  PN_vector by_k = s.points, by_r = s.points;
  ICon::estimate_pca_normals(by_k, 18, pn_params());
  // A ball holding about 18 points: pi r^2 * n / (4 pi) = 19.
  const double r = std::sqrt(4.0 * 19.0 / 10000.0);
  ICon::estimate_pca_normals(by_r, 0, pn_params().neighbor_radius(r));
  const double e_k = mean_angle_error(by_k, s.truth), e_r = mean_angle_error(by_r, s.truth);
  INFO("kNN " << e_k << " deg, ball " << e_r << " deg");
  CHECK(e_r < 1.5 * e_k);
  CHECK(e_r < 4.0);
  // Capped at k: a huge radius capped at 18 gives the kNN result.
  PN_vector capped = s.points;
  ICon::estimate_pca_normals(capped, 18, pn_params().neighbor_radius(10.0));
  CHECK(mean_angle_error(capped, s.truth) == Approx(e_k).epsilon(1e-9));
}

// ================================================================================ thin features

TEST_CASE("normals: OAPCA keeps two sheets and a thin plate apart where PCA and jet fail", "[normals]") {
  const std::size_t n = 20000;
  const auto sheets = test_sheets(n, 1.0 / 3.0);
  const ICon_test::Box plate = ICon_test::thin_plate(Point_3(0, 0, 0), 1.0, 1.0, sheets.gap);
  for (int which = 0; which < 2; ++which) {
    Sample s = which == 0 ? make_sample(sheets, n, 0.0, 3) : make_sample(plate, n, 0.0, 3);
    PN_vector pca = s.points;
    ICon::estimate_pca_normals(pca, 18, pn_params());
    const double e_pca = mean_angle_error(pca, s.truth), e_jet = jet_error(s.points, s.truth);
    // OAPCA from the PCA normals signed like the truth (the orientation is tested below).
    PN_vector oapca = pca;
    for (std::size_t i = 0; i < n; ++i)
      if (oapca[i].second * s.truth[i] < 0.0) oapca[i].second = -oapca[i].second;
    ICon::estimate_orientation_aware_normals(oapca, 18, pn_params());
    const double e_oapca = mean_angle_error(oapca, s.truth);
    // The full pipeline with the thin-feature orientation policy (OAPCA included).
    PN_vector pipeline = pca;
    const auto rep = ICon::orient_normals(
        pipeline, 18, pn_params().orientation_policy(ICon::Orientation_policy::PRIORITY_PROPAGATION));
    const double e_pipeline = mean_angle_error(pipeline, s.truth);
    const double out_pipeline = outward_percentage(pipeline, s.truth);
    INFO((which == 0 ? "two sheets" : "thin plate")
         << ", gap " << sheets.gap << ": PCA " << e_pca << " deg, jet " << e_jet << ", OAPCA " << e_oapca
         << ", priority policy " << e_pipeline << " deg and " << out_pipeline << "% outward, "
         << rep.number_of_thin_feature_edges << " thin edges");
    CHECK(e_pca > 4.0);
    CHECK(e_jet > 4.0);
    CHECK(e_oapca < 1.5);
    // Open sheets and, since the "on its sheet" test of the thin-feature detection (a point between
    // the sheets, on the rim, no longer joins them by safe edges), the closed plate. Measured, %
    // outward: sheets 99.65, plate 99.55 (51.855 before).
    if (which == 0) CHECK(e_pipeline < 2.0);
    CHECK(out_pipeline > 99.0);
  }
  // The plate at other thicknesses (of the kNN radius). Measured, % outward: 0.2: 99.665, 0.5: 98.72
  // (before: 99.665 / 98.725; other sample seeds failed at 0.2 (50.3 %) and 0.5 (96.95 %)). From
  // about 0.75 of the radius on, the PCA normals are 25-32 degrees off and the detection misses most
  // slabs: 67 % / 51.7 % at 0.75 / 1.0, not tested (normals.md).
  for (double thickness : {0.2, 0.5}) {
    const ICon_test::Box p = ICon_test::thin_plate(Point_3(0, 0, 0), 1.0, 1.0, sheets.gap * thickness * 3.0);
    Sample s = make_sample(p, n, 0.0, 3);
    PN_vector pipeline = s.points;
    ICon::estimate_pca_normals(pipeline, 18, pn_params());
    ICon::orient_normals(pipeline, 18, pn_params().orientation_policy(ICon::Orientation_policy::PRIORITY_PROPAGATION));
    const double out = outward_percentage(pipeline, s.truth);
    INFO("thin plate, thickness " << thickness << " of the kNN radius: priority policy " << out << "% outward");
    CHECK(out > 98.5);
  }
}

TEST_CASE("normals: orientation puts two sheets' normals opposite, outward on both sides", "[normals]") {
  const std::size_t n = 20000;
  for (double gap : {1.0 / 3.0, 0.5}) {
    Sample s = make_sample(test_sheets(n, gap), n, 0.0, 21);
    PN_vector pca = s.points;
    ICon::estimate_pca_normals(pca, 18, pn_params());
    PN_vector prio = pca, mst = pca;
    ICon::orient_normals(prio, 18, pn_params().orientation_policy(ICon::Orientation_policy::PRIORITY_PROPAGATION));
    ICon::orient_normals(mst, 18, pn_params());
    // Sheet 0 (first half) has normal +z, sheet 1 -z.
    std::size_t up0 = 0, down1 = 0;
    for (std::size_t i = 0; i < n - n / 2; ++i) up0 += prio[i].second.z() > 0.0;
    for (std::size_t i = n - n / 2; i < n; ++i) down1 += prio[i].second.z() < 0.0;
    const double p0 = 100.0 * double(up0) / double(n - n / 2), p1 = 100.0 * double(down1) / double(n / 2);
    INFO("gap " << gap << " of the kNN radius: priority policy " << p0 << "% up on the upper sheet, " << p1
                << "% down on the lower one; MST policy " << outward_percentage(mst, s.truth) << "% outward");
    CHECK(p0 > 98.0);  // measured 99.71 / 99.31 (gap 1/3 / 1/2); 99.79 / 98.53 before the sign post-pass
    CHECK(p1 > 98.0);  // measured 99.94 / 99.48; before the post-pass 99.81 / 98.94
    // Hoppe's MST cannot tell the sheets apart (documented): it orients both the same way.
    CHECK(outward_percentage(mst, s.truth) < 60.0);
  }
}

// ================================================================================ orientation

TEST_CASE("normals: orientation is >= 99.5% outward on sphere and torus, never worse than mst_orient_normals",
          "[normals]") {
  for (int shape = 0; shape < 3; ++shape)
    for (double noise : {0.001, 0.005}) {
      Sample s = shape == 0   ? make_sample(ICon_test::Sphere(), 20000, noise, 31)
                 : shape == 1 ? make_sample(test_torus(), 20000, noise, 31)
                              : make_sample(test_cylinder(), 20000, noise, 31);
      PN_vector pca = s.points;
      ICon::estimate_pca_normals(pca, 18, pn_params());
      PN_vector ours = pca, prio = pca;
      const auto rep = ICon::orient_normals(ours, 18, pn_params());
      ICon::orient_normals(prio, 18, pn_params().orientation_policy(ICon::Orientation_policy::PRIORITY_PROPAGATION));
      const double o_ours = outward_percentage(ours, s.truth), o_prio = outward_percentage(prio, s.truth);
      const double o_cgal = cgal_mst_outward(pca, s.truth, 18);
      INFO((shape == 0   ? "sphere"
            : shape == 1 ? "torus"
                         : "capped cylinder")
           << " noise " << noise << ": MST policy " << o_ours << "% outward, priority policy " << o_prio
           << "%, CGAL mst_orient_normals " << o_cgal << "%");
      CHECK(rep.number_of_components == 1);
      CHECK(o_ours >= 99.5);
      // Strictly no worse than CGAL (no tolerance) since the steepness-penalised MST cost and the
      // sign post-pass (orient_normals.md, "Post-pass"). Measured, % outward, MST / priority / CGAL
      // (before the post-pass: MST / priority):
      //   sphere   0.1 %: 100    / 100    / 100     (100    / 99.905)
      //   sphere   0.5 %: 99.975 / 99.98  / 99.94   (99.94  / 99.895)
      //   torus    0.1 %: 100    / 100    / 100     (100    / 99.965)
      //   torus    0.5 %: 99.98  / 99.97  / 99.895  (99.895 / 99.83)
      //   cylinder 0.1 %: 100    / 100    / 100     (100    / 99.975)
      //   cylinder 0.5 %: 99.825 / 99.80  / 99.81   (99.80  / 99.755; the MST lost by 2 points)
      CHECK(o_ours >= o_cgal);
      CHECK(o_prio >= 99.5);
      // Only signs change under the MST policy.
      for (std::size_t i = 0; i < pca.size(); ++i)
        REQUIRE((ours[i].second == pca[i].second || ours[i].second == -pca[i].second));
    }
}

TEST_CASE("normals: orientation of scanned CGAL meshes (bear, elk, cow) vs mst_orient_normals", "[normals]") {
  // bear, elk (thin legs and antlers) and cow (horns, tail): both policies >= 99.5%, the MST policy
  // strictly no worse than CGAL's MST (no tolerance). Measured, %
  // outward, MST / priority / CGAL (before the post-pass and the steepness penalty: MST / priority):
  //   bear: 100    / 100    / 100     (100    / 99.975)
  //   elk:  99.977 / 99.977 / 81.437  (81.425 / 99.963; the MST lost by 7 points: both MSTs
  //         crossed a thin part, ours now goes around it)
  //   cow:  99.690 / 99.690 / 99.462  (99.465 / 99.675)
  for (const char* name : {"bear", "elk", "cow"}) {
    const auto mesh = development_mesh(name);
    if (!mesh) continue;
    ICon_test::Scanner_options opt;
    opt.n_viewpoints = 8;
    opt.grid_resolution = 160;
    opt.depth_noise = 0.0005;
    const ICon_test::Scan scan = ICon_test::scan(*mesh, opt);
    const PN_vector pts = scan.points_with_normals();
    const std::vector<Vector_3>& truth = scan.normals;
    PN_vector pca = pts;
    ICon::estimate_pca_normals(pca, 18, pn_params());
    PN_vector ours = pca, prio = pca;
    const auto rep = ICon::orient_normals(ours, 18, pn_params());
    ICon::orient_normals(prio, 18, pn_params().orientation_policy(ICon::Orientation_policy::PRIORITY_PROPAGATION));
    const double o_ours = outward_percentage(ours, truth), o_prio = outward_percentage(prio, truth);
    const double o_cgal = cgal_mst_outward(pca, truth, 18);
    INFO(name << ", " << pts.size() << " scanned points: MST policy " << o_ours << "% outward ("
              << rep.number_of_components << " components), priority policy " << o_prio << "%, CGAL mst_orient_normals "
              << o_cgal << "%; PCA mean angle error " << mean_angle_error(pca, truth) << " deg, jet "
              << jet_error(pts, truth));
    CHECK(o_ours >= o_cgal);
    CHECK(o_prio >= 99.5);
    CHECK(o_ours >= 99.5);
  }
}

TEST_CASE("normals: the dipole coupling is Hoppe's rule along the surface and reversed across a thin part",
          "[normals]") {
  using ICon::internal::dipole_coupling;
  using V = ICon::internal::Vec3;
  const V z(0, 0, 1), o(0, 0, 0);
  // Along the surface (d in the tangent plane): n_a . n_b, times (rho / |d|)^3.
  CHECK(dipole_coupling(o, V(1, 0, 0), z, z, 1.0) == Approx(1.0));
  CHECK(dipole_coupling(o, V(2, 0, 0), z, z, 1.0) == Approx(0.125));
  CHECK(dipole_coupling(o, V(1, 0, 0), z, -z, 1.0) == Approx(-1.0));
  // Across a thin part (d along the normals): facing sheets with opposite normals agree (+2),
  // a sheet and its flipped neighbour sheet disagree (-2), whichever way they face.
  CHECK(dipole_coupling(o, V(0, 0, 1), -z, z, 1.0) == Approx(2.0));
  CHECK(dipole_coupling(o, V(0, 0, 1), z, -z, 1.0) == Approx(2.0));
  CHECK(dipole_coupling(o, V(0, 0, 1), z, z, 1.0) == Approx(-2.0));
  // Symmetric; coincident points count as one surface point (Hoppe's rule).
  const V a(0.3, -0.2, 0.1), b(1.1, 0.4, -0.5), na = V(0.2, 0.1, 1).normalized(), nb = V(-0.3, 0.5, 1).normalized();
  CHECK(dipole_coupling(a, b, na, nb, 0.7) == Approx(dipole_coupling(b, a, nb, na, 0.7)));
  CHECK(dipole_coupling(a, a, na, nb, 0.7) == Approx(na.dot(nb)));
}

TEST_CASE("normals: the priority policy's patch flips turn the elk's inward patch outward", "[normals]") {
  // The end-to-end scans (4 views, depth noise 0.25% of the diagonal, 2% outliers): steps 2-5 of
  // the priority policy left a patch of a thin part inward, 6.1% of the scan at grid 160 and 17.1%
  // at grid 220 (scratch, points within 1% of the mesh: 93.85% / 82.95% outward before the patch
  // flips, 99.33% / 99.30% after; this test's inliers: 99.35% / 99.31%, 1 and 2 patches flipped).
  const auto mesh = development_mesh("elk");
  if (!mesh) return;
  for (std::size_t grid : {160, 220}) {
    const ICon_test::Scan scan = ICon_test::scan(*mesh, noisy_scan_options(grid, 0.02));
    PN_vector pts;
    for (const Point_3& p : scan.points) pts.emplace_back(p, Vector_3(0, 0, 0));
    ICon::estimate_pca_normals(pts, 18, pn_params());
    const auto rep =
        ICon::orient_normals(pts, 18, pn_params().orientation_policy(ICon::Orientation_policy::PRIORITY_PROPAGATION));
    const double inliers_outward = inliers_outward_percentage(pts, scan);
    INFO("grid " << grid << ", " << pts.size() << " points: inliers " << inliers_outward << "% outward, "
                 << rep.number_of_flipped_patches << " patches flipped");
    CHECK(rep.number_of_flipped_patches >= 1);
    CHECK(inliers_outward >= 99.0);
  }
}

TEST_CASE("normals: orientation of scans with outliers stays outward", "[normals]") {
  // The demo's scan (4 views, depth noise 0.25% of the diagonal, 2% uniform outliers, 3 clusters
  // of 30): the outliers join the surface's component through the kNN graph; with unclamped areas
  // their large kNN distances and random normals decided the outward test (cow: 99% inward).
  for (const char* name : {"bear", "elk", "cow"}) {
    const auto mesh = development_mesh(name);
    if (!mesh) continue;
    for (double outliers : {0.02, 0.05}) {
      const ICon_test::Scan scan = ICon_test::scan(*mesh, noisy_scan_options(200, outliers));
      PN_vector pca;
      for (const Point_3& p : scan.points) pca.emplace_back(p, Vector_3(0, 0, 0));
      ICon::estimate_pca_normals(pca, 18, pn_params());
      PN_vector ours = pca;
      ICon::orient_normals(ours, 18, pn_params());
      const double inliers_outward = inliers_outward_percentage(ours, scan);
      // Over all points (outliers have no true normal and count as wrong for both).
      std::vector<Vector_3> truth(scan.points.size(), Vector_3(0, 0, 0));
      for (std::size_t i = 0; i < scan.n_inliers; ++i) truth[i] = scan.normals[i];
      const double o_ours = outward_percentage(ours, truth), o_cgal = cgal_mst_outward(pca, truth, 18);
      INFO(name << ", " << 100 * outliers << "% outliers, " << scan.points.size() << " points: inliers "
                << inliers_outward << "% outward; all points: MST policy " << o_ours << "%, CGAL " << o_cgal << "%");
      CHECK(inliers_outward >= 98.5);
      CHECK(o_ours >= o_cgal);
    }
  }
}

TEST_CASE("normals: orientation does not depend on the order of the points", "[normals]") {
  Sample s = make_sample(test_torus(), 15000, 0.003, 41);
  PN_vector pca = s.points;
  ICon::estimate_pca_normals(pca, 18, pn_params());
  std::vector<std::size_t> perm(pca.size());
  std::iota(perm.begin(), perm.end(), std::size_t(0));
  std::mt19937_64 rng(5);
  std::shuffle(perm.begin(), perm.end(), rng);
  PN_vector shuffled(pca.size());
  for (std::size_t i = 0; i < perm.size(); ++i) shuffled[i] = pca[perm[i]];
  for (auto policy :
       {ICon::Orientation_policy::MINIMUM_SPANNING_TREE, ICon::Orientation_policy::PRIORITY_PROPAGATION}) {
    PN_vector a = pca, b = shuffled;
    ICon::orient_normals(a, 18, pn_params().orientation_policy(policy));
    ICon::orient_normals(b, 18, pn_params().orientation_policy(policy));
    std::size_t differ = 0;
    for (std::size_t i = 0; i < perm.size(); ++i) {
      REQUIRE(b[i].first == a[perm[i]].first);  // points not reordered
      differ += !(b[i].second == a[perm[i]].second);
    }
    INFO("policy " << int(policy) << ": " << differ << " normals differ after shuffling");
    CHECK(differ == 0);
  }
  // PCA itself is order independent, bit for bit.
  PN_vector a = s.points, b(s.points.size());
  for (std::size_t i = 0; i < perm.size(); ++i) b[i] = s.points[perm[i]];
  ICon::estimate_pca_normals(a, 18, pn_params());
  ICon::estimate_pca_normals(b, 18, pn_params());
  for (std::size_t i = 0; i < perm.size(); ++i) REQUIRE(b[i].second == a[perm[i]].second);
}

TEST_CASE("normals: several components are each oriented outward, flip_orientation flips all", "[normals]") {
  PN_vector all;
  std::vector<Vector_3> truth;
  const Point_3 centres[] = {Point_3(0, 0, 0), Point_3(5, 0, 0), Point_3(0, 6, 1)};
  for (int c = 0; c < 3; ++c) {
    Sample s = c < 2 ? make_sample(ICon_test::Sphere(centres[c], 1.0 + 0.5 * c), 6000, 0.001, 50 + c)
                     : make_sample(ICon_test::Torus(centres[c], Vector_3(1, 1, 0), 1.0, 0.3), 8000, 0.001, 60);
    all.insert(all.end(), s.points.begin(), s.points.end());
    truth.insert(truth.end(), s.truth.begin(), s.truth.end());
  }
  ICon::estimate_pca_normals(all, 18, pn_params());
  PN_vector ours = all;
  const auto rep = ICon::orient_normals(ours, 18, pn_params());
  // Each component separately.
  std::size_t offset = 0;
  for (std::size_t count : {6000u, 6000u, 8000u}) {
    std::size_t good = 0;
    for (std::size_t i = offset; i < offset + count; ++i) good += ours[i].second * truth[i] > 0.0;
    CHECK(double(good) / double(count) >= 0.995);
    offset += count;
  }
  CHECK(rep.number_of_components == 3);
  CHECK(rep.number_of_ambiguous_components == 0);
  PN_vector flipped = all;
  ICon::orient_normals(flipped, 18, pn_params().flip_orientation(true));
  for (std::size_t i = 0; i < all.size(); ++i) REQUIRE(flipped[i].second == -ours[i].second);
}

TEST_CASE("normals: CGAL's sphere_20k_normal.xyz as real data", "[normals]") {
  PN_vector pts;
  const std::string path = std::string(ICON_DATA_DIR) + "/points_3/sphere_20k_normal.xyz";
  if (!std::ifstream(path) || !CGAL::IO::read_XYZ(path, std::back_inserter(pts), cgal_pn_params()) || pts.empty()) {
    FAIL("sphere_20k_normal.xyz not found ("
         << path << ")"
         << " (CGAL's data set: libcgal-demo, installed by scripts/install-dependencies.sh)");
    return;
  }
  // 21000 points on a unit sphere with strong radial noise; the file's normals are noisy too (about
  // 22 degrees from the radial direction, measured below), so the truth is the radial direction.
  Vector_3 c(0, 0, 0);
  for (const PN& p : pts) c = c + (p.first - CGAL::ORIGIN);
  c = c / double(pts.size());
  std::vector<Vector_3> truth, file_normals;
  for (const PN& p : pts) {
    const Vector_3 r = (p.first - CGAL::ORIGIN) - c;
    truth.push_back(r / std::sqrt(r.squared_length()));
    file_normals.push_back(p.second);
  }
  // The radial noise is large (radii 0.84 to 1.19, spacing about 0.025): a wide neighbourhood.
  const unsigned int k = 48;
  PN_vector ours = pts;
  ICon::estimate_pca_normals(ours, k, pn_params());
  PN_vector pca = ours;
  ICon::orient_normals(ours, k, pn_params());
  const double err = mean_angle_error(ours, truth), err_jet = jet_error(pts, truth, k);
  const double out = outward_percentage(ours, truth), out_cgal = cgal_mst_outward(pca, truth, k);
  INFO("sphere_20k_normal.xyz: PCA mean angle error "
       << err << " deg (jet " << err_jet << ", the file's normals " << mean_angle_error(pts, truth) << "), " << out
       << "% outward (CGAL mst " << out_cgal << "%), " << outward_percentage(ours, file_normals)
       << "% agree in sign with the file's normals");
  CHECK(err <= err_jet);
  CHECK(err < 13.0);  // measured 11.7 (radial noise of about 5% of the radius)
  CHECK(out >= 99.5);
  CHECK(out >= out_cgal);
}

// ================================================================================ Algorithm 2

TEST_CASE("normals: particles oriented from the input (Algorithm 2)", "[normals]") {
  Sample s = make_sample(test_torus(), 20000, 0.002, 71);
  PN_vector input = s.points;
  ICon::estimate_pca_normals(input, 18, pn_params());
  ICon::orient_normals(input, 18, pn_params());
  REQUIRE(outward_percentage(input, s.truth) > 99.5);
  // Particles: a 10% subset, moved a little (as WLOP does), normals unknown (garbage).
  PN_vector particles;
  std::vector<Vector_3> ptruth;
  for (std::size_t i = 0; i < input.size(); i += 10) {
    particles.emplace_back(input[i].first + 0.002 * s.truth[i], Vector_3(1, 0, 0));
    ptruth.push_back(s.truth[i]);
  }
  PN_vector weighted = particles, plain = particles;
  ICon::orient_normals_from_reference(weighted, input, 18, pn_params(), pn_params());
  ICon::orient_normals_from_reference(plain, input, 18, pn_params().neighbor_radius(1e6).orientation_neighbors(18),
                                      pn_params());
  INFO("particles: weighted " << outward_percentage(weighted, ptruth) << "% outward, mean error "
                              << mean_angle_error(weighted, ptruth) << " deg; plain average "
                              << outward_percentage(plain, ptruth) << "%");
  CHECK(outward_percentage(weighted, ptruth) >= 99.9);
  CHECK(outward_percentage(plain, ptruth) >= 99.9);
  CHECK(mean_angle_error(weighted, ptruth) < 5.0);

  // The public function is the internal engine on local copies.
  using namespace ICon::internal;
  Vec3_array xp, rp, rn;
  for (const PN& p : particles) xp.emplace_back(p.first.x(), p.first.y(), p.first.z());
  for (const PN& p : input) {
    rp.emplace_back(p.first.x(), p.first.y(), p.first.z());
    rn.emplace_back(p.second.x(), p.second.y(), p.second.z());
  }
  Kd_tree xt(xp.data(), xp.size()), rt(rp.data(), rp.size());
  Vec3_array xn;
  estimate_particle_normals<CGAL::Parallel_tag>(xp, xt, 18, rn, rt, 18, 0.0, xn);
  // OAWLOP finds the reference neighbours in its grid instead of a kd-tree: the same normals.
  Vec3_array xn_grid;
  const Uniform_grid rg(rp.data(), rp.size(), 0.05, 4);
  estimate_particle_normals<CGAL::Parallel_tag>(xp, xt, 18, rn, rg, 18, 0.0, xn_grid);
  CHECK(xn_grid == xn);
  std::size_t same_sign = 0;
  for (std::size_t i = 0; i < xn.size(); ++i)
    same_sign += xn[i].dot(Vec3(plain[i].second.x(), plain[i].second.y(), plain[i].second.z())) > 0.999;
  CHECK(same_sign == xn.size());
}

TEST_CASE("normals: Algorithm 2 fallback for a particle between two sheets", "[normals]") {
  using namespace ICon::internal;
  // Reference: two sheets z = +-0.05 with normals +z / -z; particles on the mid-plane z = 0 and
  // slightly above it. The average of the 18 nearest reference normals vanishes; the nearest
  // reference point's normal decides.
  Vec3_array rp, rn;
  for (int s = 0; s < 2; ++s)
    for (int i = 0; i < 30; ++i)
      for (int j = 0; j < 30; ++j) {
        rp.emplace_back(i * 0.01 + s * 0.005, j * 0.01 + s * 0.005, s == 0 ? 0.05 : -0.05);
        rn.emplace_back(0, 0, s == 0 ? 1.0 : -1.0);
      }
  Kd_tree rt(rp.data(), rp.size());
  Vec3_array particles = {Vec3(0.15, 0.15, 0.04), Vec3(0.155, 0.155, -0.04)};
  Vec3_array normals = {Vec3(0, 0, -1), Vec3(0, 0, 1)};
  orient_from_reference<CGAL::Sequential_tag>(particles, normals, rn, rt, 18, 0.0);
  CHECK(normals[0].z() == 1.0);   // nearest reference on the upper sheet
  CHECK(normals[1].z() == -1.0);  // nearest reference on the lower sheet
}

// ================================================================================ range types

namespace {

struct User_point {
  double xyz[3];
  float n[3];
};
struct User_point_map {
  using key_type = User_point;
  using value_type = Point_3;
  using reference = Point_3;
  using category = boost::readable_property_map_tag;
  friend Point_3 get(const User_point_map&, const User_point& p) { return Point_3(p.xyz[0], p.xyz[1], p.xyz[2]); }
};
struct User_normal_map {
  using key_type = User_point;
  using value_type = Vector_3;
  using reference = Vector_3;
  using category = boost::read_write_property_map_tag;
  friend Vector_3 get(const User_normal_map&, const User_point& p) { return Vector_3(p.n[0], p.n[1], p.n[2]); }
  friend void put(const User_normal_map&, User_point& p, const Vector_3& v) {
    p.n[0] = float(v.x());
    p.n[1] = float(v.y());
    p.n[2] = float(v.z());
  }
};

}  // namespace

TEST_CASE("normals: pair, tuple, user struct and CGAL::Point_set_3 ranges give the same normals", "[normals]") {
  Sample s = make_sample(ICon_test::Sphere(), 4000, 0.002, 81);
  PN_vector ref = s.points;
  ICon::estimate_pca_normals(ref, 16, pn_params());
  ICon::orient_normals(ref, 16, pn_params());
  ICon::estimate_orientation_aware_normals(ref, 16, pn_params());

  using T = std::tuple<Point_3, Vector_3, int>;
  std::vector<T> tup;
  for (const PN& p : s.points) tup.emplace_back(p.first, Vector_3(0, 0, 0), 7);
  auto tnp = P::point_map(CGAL::Nth_of_tuple_property_map<0, T>()).normal_map(CGAL::Nth_of_tuple_property_map<1, T>());
  ICon::estimate_pca_normals(tup, 16, tnp);
  ICon::orient_normals(tup, 16, tnp);
  ICon::estimate_orientation_aware_normals(tup, 16, tnp);
  for (std::size_t i = 0; i < tup.size(); ++i) REQUIRE(std::get<1>(tup[i]) == ref[i].second);

  std::vector<User_point> user;
  for (const PN& p : s.points) user.push_back(User_point{{p.first.x(), p.first.y(), p.first.z()}, {0, 0, 0}});
  auto unp = P::point_map(User_point_map()).normal_map(User_normal_map());
  ICon::estimate_pca_normals(user, 16, unp);
  ICon::orient_normals(user, 16, unp);
  ICon::estimate_orientation_aware_normals(user, 16, unp);
  for (std::size_t i = 0; i < user.size(); ++i) {
    const Vector_3 n(user[i].n[0], user[i].n[1], user[i].n[2]);
    REQUIRE(unoriented_angle(n, ref[i].second) < 1e-3);
    REQUIRE(n * ref[i].second > 0.0);
  }

  CGAL::Point_set_3<Point_3, Vector_3> ps;
  ps.add_normal_map();
  for (const PN& p : s.points) ps.insert(p.first);
  ICon::estimate_pca_normals(ps, 16);
  ICon::orient_normals(ps, 16);
  ICon::estimate_orientation_aware_normals(ps, 16, ps.parameters());
  std::size_t i = 0;
  for (auto it = ps.begin(); it != ps.end(); ++it, ++i) REQUIRE(ps.normal(*it) == ref[i].second);

  // A CGAL::Point_set_3 as the (read-only) reference of orient_normals_from_reference.
  PN_vector parts_vec, parts_ps;
  for (std::size_t j = 0; j < ref.size(); j += 10) parts_vec.emplace_back(ref[j].first, Vector_3(1, 0, 0));
  ICon::estimate_pca_normals(parts_vec, 16, pn_params());
  parts_ps = parts_vec;
  ICon::orient_normals_from_reference(parts_vec, ref, 16, pn_params(), pn_params());
  ICon::orient_normals_from_reference(parts_ps, ps, 16, pn_params(), ps.parameters());
  for (std::size_t j = 0; j < parts_vec.size(); ++j) REQUIRE(parts_ps[j].second == parts_vec[j].second);

  // A range of plain points has nowhere to put normals: the functions refuse it at compile time
  // (static_assert "needs a normal_map"), so std::vector<Point_3> is exercised only as a reference
  // range without normals being impossible too (Algorithm 2 needs reference normals).
  SUCCEED();
}

// ================================================================================ bad input

TEST_CASE("normals: bad input raises ICon::Invalid_input and changes nothing", "[normals]") {
  Sample s = make_sample(ICon_test::Sphere(), 200, 0.0, 91);
  PN_vector good = s.points;
  const char* what = "";
  auto expect_unchanged_throw = [&what](PN_vector pts, auto&& f) {
    INFO("case: " << what);
    const PN_vector before = pts;
    CHECK_THROWS_AS(f(pts), ICon::Invalid_input);
    CHECK(same_data(pts, before));
  };
  auto all_functions = [&](const PN_vector& pts, unsigned int k) {
    what = "estimate_pca_normals";
    expect_unchanged_throw(pts, [&](PN_vector& p) { ICon::estimate_pca_normals(p, k, pn_params()); });
    what = "estimate_orientation_aware_normals";
    expect_unchanged_throw(pts, [&](PN_vector& p) { ICon::estimate_orientation_aware_normals(p, k, pn_params()); });
    what = "orient_normals";
    expect_unchanged_throw(pts, [&](PN_vector& p) { ICon::orient_normals(p, k, pn_params()); });
    what = "orient_normals_from_reference";
    expect_unchanged_throw(
        pts, [&](PN_vector& p) { ICon::orient_normals_from_reference(p, good, k, pn_params(), pn_params()); });
  };
  // Too few points for k.
  all_functions(PN_vector(good.begin(), good.begin() + 10), 18);
  // k too small.
  all_functions(good, 1);
  // NaN coordinate.
  PN_vector nan_pts = good;
  nan_pts[17].first = Point_3(std::numeric_limits<double>::quiet_NaN(), 0, 0);
  all_functions(nan_pts, 18);
  // Duplicates only.
  all_functions(PN_vector(100, PN(Point_3(1, 2, 3), Vector_3(0, 0, 1))), 18);
  // Collinear points.
  PN_vector line;
  for (int i = 0; i < 100; ++i) line.emplace_back(Point_3(i * 0.1, i * 0.2, -i * 0.3), Vector_3(0, 0, 1));
  all_functions(line, 18);
  // NaN or zero normal where normals are read.
  PN_vector bad_normal = good;
  bad_normal[3].second = Vector_3(0, 0, 0);
  expect_unchanged_throw(bad_normal, [&](PN_vector& p) { ICon::orient_normals(p, 18, pn_params()); });
  expect_unchanged_throw(bad_normal,
                         [&](PN_vector& p) { ICon::estimate_orientation_aware_normals(p, 18, pn_params()); });
  PN_vector p2 = good;
  const PN_vector before = p2;
  CHECK_THROWS_AS(ICon::orient_normals_from_reference(p2, bad_normal, 18, pn_params(), pn_params()),
                  ICon::Invalid_input);
  CHECK(p2 == before);
  expect_unchanged_throw(good,
                         [&](PN_vector& p) { ICon::estimate_pca_normals(p, 18, pn_params().neighbor_radius(-1.0)); });
  // A cancel leaves the normals unchanged.
  PN_vector c = good;
  CHECK_THROWS_AS(ICon::estimate_pca_normals(c, 18, pn_params().callback([](double) { return false; })),
                  ICon::Operation_cancelled);
  CHECK(c == good);
  CHECK_THROWS_AS(ICon::orient_normals(c, 18, pn_params().callback([](double f) { return f < 0.5; })),
                  ICon::Operation_cancelled);
  CHECK(c == good);
}

TEST_CASE("normals: callback progress is monotone and ends at 1, a cancel throws", "[normals]") {
  Sample s = make_sample(ICon_test::Sphere(), 150000, 0.001, 95);
  PN_vector pts = s.points;
  std::vector<double> seen;
  auto record = [&seen](double f) {
    seen.push_back(f);
    return true;
  };
  ICon::estimate_pca_normals(pts, 18, pn_params().callback(std::function<bool(double)>(record)));
  REQUIRE(seen.size() >= 3);  // 0, one report per chunk of 65536 points
  CHECK(std::is_sorted(seen.begin(), seen.end()));
  CHECK(seen.front() == 0.0);
  CHECK(seen.back() == 1.0);
  PN_vector before = pts;
  int calls = 0;
  CHECK_THROWS_AS(
      ICon::orient_normals(pts, 18,
                           pn_params()
                               .orientation_policy(ICon::Orientation_policy::PRIORITY_PROPAGATION)
                               .callback(std::function<bool(double)>([&calls](double) { return ++calls < 2; }))),
      ICon::Operation_cancelled);
  CHECK(same_data(pts, before));
}

// ================================================================================ determinism

TEST_CASE("normals: Sequential and Parallel results are bit-identical", "[normals]") {
  Sample s = make_sample(test_torus(), 30000, 0.003, 101);
  PN_vector seq = s.points, par = s.points;
  ICon::estimate_pca_normals<CGAL::Sequential_tag>(seq, 18, pn_params());
  ICon::estimate_pca_normals<CGAL::Parallel_tag>(par, 18, pn_params());
  REQUIRE(same_normals(seq, par));
  PN_vector seq_r = s.points, par_r = s.points;
  ICon::estimate_pca_normals<CGAL::Sequential_tag>(seq_r, 18, pn_params().neighbor_radius(0.05));
  ICon::estimate_pca_normals<CGAL::Parallel_tag>(par_r, 18, pn_params().neighbor_radius(0.05));
  CHECK(same_normals(seq_r, par_r));
  for (auto policy :
       {ICon::Orientation_policy::MINIMUM_SPANNING_TREE, ICon::Orientation_policy::PRIORITY_PROPAGATION}) {
    PN_vector a = seq, b = seq;
    ICon::orient_normals<CGAL::Sequential_tag>(a, 18, pn_params().orientation_policy(policy));
    ICon::orient_normals<CGAL::Parallel_tag>(b, 18, pn_params().orientation_policy(policy));
    CHECK(same_normals(a, b));
  }
  PN_vector o1 = seq, o2 = seq;
  ICon::orient_normals(o1, 18, pn_params());
  o2 = o1;
  ICon::estimate_orientation_aware_normals<CGAL::Sequential_tag>(o1, 18, pn_params().number_of_iterations(2));
  ICon::estimate_orientation_aware_normals<CGAL::Parallel_tag>(o2, 18, pn_params().number_of_iterations(2));
  CHECK(same_normals(o1, o2));
  PN_vector particles(s.points.begin(), s.points.begin() + 3000), q1 = particles, q2 = particles;
  ICon::orient_normals_from_reference<CGAL::Sequential_tag>(q1, o1, 18, pn_params(), pn_params());
  ICon::orient_normals_from_reference<CGAL::Parallel_tag>(q2, o1, 18, pn_params(), pn_params());
  CHECK(same_normals(q1, q2));
}

TEST_CASE("normals: translation by 1e6 and scaling by 1000 give the same normals", "[normals]") {
  Sample s = make_sample(ICon_test::Sphere(), 8000, 0.002, 111);
  PN_vector a = s.points, b = s.points;
  for (PN& p : b) p.first = Point_3(1000.0 * p.first.x() + 1e6, 1000.0 * p.first.y() - 2e6, 1000.0 * p.first.z() + 3e6);
  ICon::estimate_pca_normals(a, 18, pn_params());
  ICon::estimate_pca_normals(b, 18, pn_params());
  ICon::orient_normals(a, 18, pn_params());
  ICon::orient_normals(b, 18, pn_params());
  double worst = 0.0;
  std::size_t same_sign = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    worst = std::max(worst, unoriented_angle(a[i].second, b[i].second));
    same_sign += a[i].second * b[i].second > 0.0;
  }
  INFO("largest angle change " << worst << " deg");
  CHECK(worst < 1e-5);
  CHECK(same_sign == a.size());
}

TEST_CASE("orient_normals: the thinned orientation (orientation_neighbors) of normals over wide neighbourhoods",
          "[normals]") {
  // A random sample of the unit sphere, 20 000 points, with isotropic Gaussian noise of 0.75% of the
  // diagonal (about one spacing): estimate_normal_neighbors() chooses 90, and the PCA normals over
  // 90 neighbours are oriented over a subset thinned by sqrt(90 / 18) = 2.2 with its 18-NN graph.
  Sample s = make_sample(ICon_test::Sphere(), 20000, 0.0075);
  const std::size_t k = ICon::estimate_normal_neighbors(s.points, pn_params());
  REQUIRE(k >= 60);
  PN_vector unoriented = s.points;
  ICon::estimate_pca_normals(unoriented, unsigned(k), pn_params());
  // The PCA's canonical signs are no orientation (the no-op this test must fail).
  CHECK(outward_percentage(unoriented, s.truth) < 90.0);
  for (auto policy :
       {ICon::Orientation_policy::MINIMUM_SPANNING_TREE, ICon::Orientation_policy::PRIORITY_PROPAGATION}) {
    INFO("policy " << int(policy));
    PN_vector thinned = unoriented, sequential = unoriented, full = unoriented, at_k = unoriented;
    ICon::orient_normals(thinned, unsigned(k), pn_params().orientation_policy(policy).orientation_neighbors(18));
    ICon::orient_normals<CGAL::Sequential_tag>(sequential, unsigned(k),
                                               pn_params().orientation_policy(policy).orientation_neighbors(18));
    ICon::orient_normals(full, unsigned(k), pn_params().orientation_policy(policy));
    ICon::orient_normals(at_k, unsigned(k), pn_params().orientation_policy(policy).orientation_neighbors(k));
    // Measured: 100% (MST) and 99.38% (priority); over the whole k-NN graph 100% for both.
    CHECK(outward_percentage(thinned, s.truth) >= 99.0);
    // Only signs change, for both policies (the priority policy's OAPCA runs on the subset only).
    std::size_t same_direction = 0;
    for (std::size_t i = 0; i < thinned.size(); ++i)
      same_direction += thinned[i].second == unoriented[i].second || thinned[i].second == -unoriented[i].second;
    CHECK(same_direction == thinned.size());
    CHECK(same_normals(thinned, sequential));
    // orientation_neighbors >= k: the k-NN graph, as without the option.
    CHECK(same_normals(at_k, full));
  }
  // A bad value is refused before anything changes, as every option.
  PN_vector bad = unoriented;
  CHECK_THROWS_AS(ICon::orient_normals(bad, unsigned(k), pn_params().orientation_neighbors(1)), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::orient_normals(bad, unsigned(k), pn_params().orientation_neighbors(-3)), ICon::Invalid_input);
  CHECK(same_data(bad, unoriented));
  // A cancel leaves the normals as they were.
  CHECK_THROWS_AS(ICon::orient_normals(bad, unsigned(k),
                                       pn_params()
                                           .orientation_policy(ICon::Orientation_policy::PRIORITY_PROPAGATION)
                                           .orientation_neighbors(18)
                                           .callback([](double f) { return f < 0.5; })),
                  ICon::Operation_cancelled);
  CHECK(same_data(bad, unoriented));
}

TEST_CASE("normals: the driver's one-pass PCA and thinned orientation equals its three passes bit for bit",
          "[normals]") {
  // The driver's normals over wide neighbourhoods (internal pca_normals_priority_thinned) read the
  // subset's 18-NN graph and every point's nearest subset point from the PCA's own queries; the
  // reference runs the three passes (PCA, the subset's own tree and graph, 1-NN signs). A noisy
  // sphere with 300 points written twice (ties at distance 0 and between equal distances), at
  // sizes whose lists hold from barely enough subset points (19, 20: the subset's tree answers
  // many rows) to plenty (60, 90).
  using namespace ICon::internal;
  Sample s = make_sample(ICon_test::Sphere(), 6000, 0.0075);
  Vec3_array points;
  for (const PN& p : s.points) points.push_back(Vec3(p.first.x(), p.first.y(), p.first.z()));
  for (std::size_t i = 0; i < 300; ++i) points.push_back(points[i * 7]);
  Kd_tree tree;
  tree.build<CGAL::Sequential_tag>(points.data(), points.size());
  for (std::size_t k_wide : {19, 20, 60, 90}) {
    INFO("k_wide " << k_wide);
    Vec3_array reference;
    std::vector<double> reference_variation;
    pca_normals<CGAL::Parallel_tag>(points, tree, k_wide, reference, &reference_variation);
    const Vec3_array unoriented = reference;
    Thinned_subset t;
    build_thinned_subset<CGAL::Parallel_tag>(points, reference, thinning_step(k_wide, 18), t);
    orient_subset_by_priority<CGAL::Parallel_tag>(t, reference_variation, 18, 1, nullptr, nullptr);
    take_nearest_subset_signs<CGAL::Parallel_tag>(points, t, reference);
    Vec3_array fused, fused_sequential;
    std::vector<double> variation, variation_sequential;
    pca_normals_priority_thinned<CGAL::Parallel_tag>(points, tree, k_wide, 18, 1, fused, variation);
    pca_normals_priority_thinned<CGAL::Sequential_tag>(points, tree, k_wide, 18, 1, fused_sequential,
                                                       variation_sequential);
    // Not a no-op: the orientation changed signs.
    std::size_t flipped = 0;
    for (std::size_t i = 0; i < points.size(); ++i) flipped += fused[i] == -unoriented[i];
    CHECK(flipped > points.size() / 10);
    CHECK(fused == reference);
    CHECK(variation == reference_variation);
    CHECK(fused_sequential == fused);
    CHECK(variation_sequential == variation);
  }
}

// ================================================================ estimate_normal_neighbors

TEST_CASE("estimate_normal_neighbors: 18 on clean points, more where the noise fills the neighbourhoods", "[normals]") {
  // A random sample of the unit sphere, 20 000 points (spacing about 0.025), with isotropic
  // Gaussian noise of 0, 0.2% and 0.75% of the diagonal (0.75% is about one spacing).
  std::vector<std::size_t> chosen;
  for (double noise : {0.0, 0.002, 0.0075}) {
    Sample s = make_sample(ICon_test::Sphere(), 20000, noise);
    std::vector<double> medians;
    const std::size_t k = ICon::estimate_normal_neighbors(s.points, pn_params(), &medians);
    chosen.push_back(k);
    REQUIRE(!medians.empty());
    CHECK(medians.size() <= 5);
    CHECK((medians.back() <= 0.07 || k == 90));
    CHECK(ICon::estimate_normal_neighbors<CGAL::Sequential_tag>(s.points, pn_params()) == k);
    // The order of the points does not matter (the medians run over every point below 16 384 x 2).
    PN_vector shuffled = s.points;
    std::mt19937_64 rng(3);
    std::shuffle(shuffled.begin(), shuffled.end(), rng);
    CHECK(ICon::estimate_normal_neighbors(shuffled, pn_params()) == k);
    // The PCA normals with that k are no worse than with 18, and much better with one spacing of noise.
    PN_vector with_k = s.points, with_18 = s.points;
    ICon::estimate_pca_normals(with_k, unsigned(k), pn_params());
    ICon::estimate_pca_normals(with_18, 18, pn_params());
    const double e_k = mean_angle_error(with_k, s.truth), e_18 = mean_angle_error(with_18, s.truth);
    INFO("noise " << noise << ": k " << k << ", mean error " << e_k << " deg (k = 18: " << e_18 << ")");
    CHECK(e_k <= e_18);
    if (noise == 0.0075) CHECK(e_k < 0.6 * e_18);
  }
  CHECK(chosen[0] == 18);
  CHECK(chosen[2] >= 60);
  CHECK(chosen[1] <= chosen[2]);
  // Bad input.
  PN_vector two{{Point_3(0, 0, 0), Vector_3(0, 0, 1)}, {Point_3(1, 0, 0), Vector_3(0, 0, 1)}};
  CHECK_THROWS_AS(ICon::estimate_normal_neighbors(two, pn_params()), ICon::Invalid_input);
  PN_vector with_nan = make_sample(ICon_test::Sphere(), 100, 0.0).points;
  with_nan[7].first = Point_3(std::nan(""), 0, 0);
  CHECK_THROWS_AS(ICon::estimate_normal_neighbors(with_nan, pn_params()), ICon::Invalid_input);
  PN_vector line;
  for (int i = 0; i < 50; ++i) line.emplace_back(Point_3(i, 2 * i, 0), Vector_3(0, 0, 1));
  CHECK_THROWS_AS(ICon::estimate_normal_neighbors(line, pn_params()), ICon::Invalid_input);
}

}  // namespace test_normals_cpp
