// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Tests of ICon::wlop_simplify_and_regularize (WLOP / OAWLOP, issue 4): the CGAL oracle in the
// cgal_compatible setting, quality against CGAL's WLOP in the default setting, thin features,
// static particles, determinism, scale/offset invariance, bad input and cancel.
#include <Iterative_consolidation/wlop_simplify_and_regularize.h>

#include <support/metrics.h>
#include <support/scanner.h>
#include <support/shapes.h>
#include "test_helpers.h"

#include <CGAL/IO/read_points.h>
#include <CGAL/Point_set_3.h>
#include <CGAL/algorithm.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/property_map.h>
#include <CGAL/wlop_simplify_and_regularize_point_set.h>

#include <tbb/global_control.h>

#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <tuple>
#include <map>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_wlop_cpp {

namespace {

using namespace ICon_test;
using Pmap = CGAL::First_of_pair_property_map<Point_with_normal>;
using Nmap = CGAL::Second_of_pair_property_map<Point_with_normal>;

std::vector<Point_3> points_of(const Point_with_normal_vector& pwn) {
  std::vector<Point_3> out;
  out.reserve(pwn.size());
  for (const auto& p : pwn) out.push_back(p.first);
  return out;
}

/// CGAL's initial particles: it shuffles its input with CGAL::cpp98::random_shuffle and copies the
/// last floor(N * pct / 100) points. Reproduced on a copy.
std::vector<Point_3> cgal_initial_particles(std::vector<Point_3> points, double percentage = 5.0) {
  CGAL::cpp98::random_shuffle(points.begin(), points.end());
  const std::size_t m = std::size_t(double(points.size()) * (percentage / 100.0));
  return std::vector<Point_3>(points.end() - std::ptrdiff_t(m), points.end());
}

/// CGAL's WLOP on a copy (it reorders its input); radius <= 0: CGAL's default.
std::vector<Point_3> run_cgal(std::vector<Point_3> points, double radius = -1.0, bool uniform = false) {
  std::vector<Point_3> out;
  if (radius > 0)
    CGAL::wlop_simplify_and_regularize_point_set<CGAL::Parallel_tag>(
        points, std::back_inserter(out), CGAL::parameters::neighbor_radius(radius).require_uniform_sampling(uniform));
  else
    CGAL::wlop_simplify_and_regularize_point_set<CGAL::Parallel_tag>(points, std::back_inserter(out));
  return out;
}

double max_distance(const std::vector<Point_3>& a, const std::vector<Point_3>& b) {
  REQUIRE(a.size() == b.size());
  double d = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, std::sqrt(CGAL::squared_distance(a[i], b[i])));
  return d;
}

struct Quality {
  double mean_distance = 0;  // mean distance to the true surface / bbox diagonal
  double cv = 0;             // coefficient of variation of the nearest-neighbour distances
};

template <class Reference>
Quality quality(const Reference& ref, const std::vector<Point_3>& points) {
  Quality q;
  for (double d : distances_to(ref, points)) q.mean_distance += d;
  q.mean_distance /= double(points.size()) * bbox_diagonal(ref);
  q.cv = uniformity(points).cv;
  return q;
}

std::vector<Point_3> run_wlop(const std::vector<Point_3>& points) {
  std::vector<Point_3> out;
  ICon::wlop_simplify_and_regularize(points, std::back_inserter(out));
  return out;
}

std::vector<Point_with_normal> run_oawlop(const Point_with_normal_vector& pwn) {
  std::vector<Point_with_normal> out;
  ICon::wlop_simplify_and_regularize(pwn, std::back_inserter(out),
                                     ICon::parameters::point_map(Pmap()).normal_map(Nmap()));
  return out;
}

std::vector<Point_3> first_of(const std::vector<Point_with_normal>& v) {
  return points_of(v);
}

/// Oracle: cgal_compatible with CGAL's initial particles and radius equals CGAL after 35 iterations.
void check_oracle(const std::vector<Point_3>& points, const char* what, bool uniform = false) {
  const double diag = cloud_diagonal(points);
  const double radius = 8.0 * CGAL::compute_average_spacing<CGAL::Sequential_tag>(points, 6);
  const std::vector<Point_3> initial = cgal_initial_particles(points);
  const std::vector<Point_3> expected = run_cgal(points, radius, uniform);
  std::vector<Point_3> ours;
  ICon::wlop_simplify_and_regularize(points, std::back_inserter(ours),
                                     ICon::parameters::wlop_kernel(ICon::Wlop_kernel::CGAL_COMPATIBLE)
                                         .neighbor_radius(radius)
                                         .initial_particles(initial)
                                         .require_uniform_sampling(uniform));
  REQUIRE(ours.size() == expected.size());
  REQUIRE(ours.size() == initial.size());
  const double d = max_distance(ours, expected) / diag;
  // The particles did move (the comparison is not between two copies of the initial set).
  const double moved = max_distance(expected, initial) / diag;
  INFO(what << ": N = " << points.size() << ", m = " << ours.size() << ", max |ours - CGAL| / diag = " << d
            << ", max displacement / diag = " << moved);
  WARN(what << ": oracle max |ours - CGAL| / diag = " << d << " (m = " << ours.size() << ")");
  CHECK(moved > 1e-3);
  CHECK(d <= 1e-9);
}

}  // namespace

TEST_CASE("wlop: oracle, cgal_compatible equals CGAL on sphere_20k.xyz", "[wlop]") {
#ifdef ICON_DATA_DIR
  const std::string path = std::string(ICON_DATA_DIR) + "/points_3/sphere_20k.xyz";
  std::vector<Point_3> points;
  if (!std::ifstream(path) || !CGAL::IO::read_points(path, std::back_inserter(points)) || points.empty()) {
    FAIL(path << " missing"
              << " (CGAL's data set: libcgal-demo, installed by scripts/install-dependencies.sh)");
    return;
  }
  check_oracle(points, "sphere_20k.xyz");
#else
  FAIL("ICON_DATA_DIR not defined");
#endif
}

TEST_CASE("wlop: oracle, cgal_compatible equals CGAL on noisy scans", "[wlop]") {
  SECTION("analytic noisy torus with outliers, plain and with require_uniform_sampling") {
    Point_with_normal_vector pwn =
        sample_shape(Torus(Point_3(0.3, -0.2, 0.1), Vector_3(0, 0, 1), 1.0, 0.35), 12000, 21);
    add_gaussian_noise_relative(pwn, 0.003, 22);
    add_uniform_outliers(pwn, 60, 23);
    const std::vector<Point_3> points = points_of(pwn);
    check_oracle(points, "noisy torus");
    check_oracle(points, "noisy torus, require_uniform_sampling", true);
  }
  SECTION("simulated scan of the cow mesh") {
    const auto mesh = load_development_mesh("cow");
    if (!mesh) {
      FAIL("cow mesh not available"
           << " (CGAL's data set: libcgal-demo, installed by scripts/install-dependencies.sh)");
      return;
    }
    Scanner_options options;
    options.grid_resolution = 110;
    options.depth_noise = 0.001;
    options.outlier_fraction = 0.005;
    const Scan s = scan(*mesh, options);
    check_oracle(s.points, "cow scan");
  }
}

TEST_CASE("wlop: quality versus CGAL in the default setting", "[wlop]") {
  auto compare = [](const auto& ref, const Point_with_normal_vector& pwn, const char* what) {
    const std::vector<Point_3> points = points_of(pwn);
    const std::vector<Point_3> cgal = run_cgal(points);
    const std::vector<Point_3> wlop = run_wlop(points);
    const std::vector<Point_3> oawlop = first_of(run_oawlop(pwn));
    REQUIRE(wlop.size() == cgal.size());
    REQUIRE(oawlop.size() == cgal.size());
    const Quality qc = quality(ref, cgal), qw = quality(ref, wlop), qo = quality(ref, oawlop);
    WARN(what << " (N = " << points.size() << ", m = " << cgal.size() << "): mean distance / diag: CGAL "
              << qc.mean_distance << ", WLOP " << qw.mean_distance << ", OAWLOP " << qo.mean_distance
              << "; CV of NN distances: CGAL " << qc.cv << ", WLOP " << qw.cv << ", OAWLOP " << qo.cv);
    CHECK(qw.mean_distance <= qc.mean_distance);
    CHECK(qw.cv <= qc.cv);
    CHECK(qo.mean_distance <= qc.mean_distance);
    CHECK(qo.cv <= qc.cv);
  };
  SECTION("noisy sphere") {
    const Sphere sphere;
    Point_with_normal_vector pwn = sample_shape(sphere, 20000, 7);
    add_gaussian_noise_relative(pwn, 0.002, 3);
    compare(sphere, pwn, "noisy sphere");
  }
  SECTION("noisy torus") {
    const Torus torus(Point_3(0, 0, 0), Vector_3(0, 0, 1), 1.0, 0.35);
    Point_with_normal_vector pwn = sample_shape(torus, 20000, 7);
    add_gaussian_noise_relative(pwn, 0.002, 3);
    compare(torus, pwn, "noisy torus");
  }
  SECTION("simulated scan of the cow mesh") {
    const auto mesh = load_development_mesh("cow");
    if (!mesh) {
      FAIL("cow mesh not available"
           << " (CGAL's data set: libcgal-demo, installed by scripts/install-dependencies.sh)");
      return;
    }
    Scanner_options options;
    options.grid_resolution = 160;
    options.depth_noise = 0.001;
    const Scan s = scan(*mesh, options);
    const Mesh_reference ref(*mesh);
    compare(ref, s.points_with_normals(), "cow scan");
  }
}

TEST_CASE("wlop: thin features, OAWLOP keeps the sheets apart, WLOP and CGAL collapse them", "[wlop]") {
  const double gap = 0.02;
  auto run = [gap](const auto& shape, const char* what) {
    Point_with_normal_vector pwn = sample_shape(shape, 20000, 11);
    add_gaussian_noise_relative(pwn, 0.0005, 4);
    const std::vector<Point_3> points = points_of(pwn);
    // The gap is below the support h = 2 L_avg of the initial particles.
    {
      ICon::internal::Vec3_array x;
      ICon::internal::Random rng(ICon::internal::default_random_seed);
      for (std::size_t i : ICon::internal::random_subset(points.size(), points.size() / 20, rng))
        x.emplace_back(points[i].x(), points[i].y(), points[i].z());
      ICon::internal::Kd_tree tree(x.data(), x.size());
      const double h = 2.0 * ICon::internal::mean_knn_spacing<CGAL::Sequential_tag>(x, tree, 20);
      INFO("h = " << h << ", gap = " << gap);
      REQUIRE(gap < h / 4);
    }
    auto on_a_sheet = [&](const std::vector<Point_3>& particles) {
      std::size_t near = 0;
      for (const Point_3& p : particles)
        if (shape.distance(p) < gap / 4) ++near;
      return double(near) / double(particles.size());
    };
    const double f_cgal = on_a_sheet(run_cgal(points));
    const double f_wlop = on_a_sheet(run_wlop(points));
    const double f_oawlop = on_a_sheet(first_of(run_oawlop(pwn)));
    WARN(what << " (gap " << gap << "): fraction of particles within gap/4 of a sheet: CGAL " << f_cgal << ", WLOP "
              << f_wlop << ", OAWLOP " << f_oawlop);
    CHECK(f_cgal < 0.5);
    CHECK(f_wlop < 0.5);
    CHECK(f_oawlop >= 0.95);
  };
  SECTION("two parallel sheets") {
    run(Parallel_sheets(Plane_patch(Point_3(0, 0, 0), Vector_3(1, 0, 0), Vector_3(0, 1, 0), 0.5, 0.5), gap),
        "two sheets");
  }
  SECTION("thin closed plate") {
    run(thin_plate(Point_3(0, 0, 0), 1.0, 1.0, gap), "thin plate");
  }
}

namespace {
struct Static_map {  // particle_is_static_map: keyed by the element of initial_particles
  using key_type = Point_with_normal;
  using value_type = bool;
  using reference = bool;
  using category = boost::readable_property_map_tag;
  const std::map<Point_3, bool>* flags;
  friend bool get(const Static_map& m, const Point_with_normal& e) { return m.flags->at(e.first); }
};
}  // namespace

TEST_CASE("wlop: static particles stay fixed and weigh on the alive ones", "[wlop]") {
  Point_with_normal_vector pwn = sample_shape(Sphere(), 6000, 5);
  add_gaussian_noise_relative(pwn, 0.002, 6);
  // Initial particles: elements of the input's type, read through the same point_map; the static
  // flags are keyed by those elements (here: their position).
  Point_with_normal_vector initial;
  for (std::size_t i = 0; i < pwn.size(); i += 20) initial.push_back(pwn[i]);
  std::map<Point_3, bool> flags, none;
  for (std::size_t i = 0; i < initial.size(); ++i) {
    flags[initial[i].first] = (i % 2 == 0);
    none[initial[i].first] = false;
  }
  const auto np = ICon::parameters::point_map(Pmap()).normal_map(Nmap()).initial_particles(initial);

  std::vector<Point_with_normal> with_statics, all_alive, no_set;
  ICon::wlop_simplify_and_regularize(pwn, std::back_inserter(with_statics),
                                     np.particle_is_static_map(Static_map{&flags}));
  REQUIRE(with_statics.size() == initial.size());
  std::size_t moved = 0;
  for (std::size_t i = 0; i < initial.size(); ++i) {
    if (i % 2 == 0)
      CHECK(with_statics[i].first == initial[i].first);  // bit-identical
    else if (with_statics[i].first != initial[i].first)
      ++moved;
  }
  CHECK(moved == initial.size() / 2);

  ICon::wlop_simplify_and_regularize(pwn, std::back_inserter(all_alive), np.particle_is_static_map(Static_map{&none}));
  ICon::wlop_simplify_and_regularize(pwn, std::back_inserter(no_set), np);
  CHECK(same_bits(all_alive, no_set));
  // Statics count in the sums: the alive particles end elsewhere than in the all-alive run.
  double diff = 0;
  for (std::size_t i = 1; i < initial.size(); i += 2)
    diff = std::max(diff, std::sqrt(CGAL::squared_distance(with_statics[i].first, all_alive[i].first)));
  CHECK(diff > 1e-6);
}

TEST_CASE("wlop: few alive particles among statics: the densities they read only, the same bits", "[wlop]") {
  // The engine computes the particle densities w_q and the input densities v_j only where the
  // alive particles' sums read them when few are alive (wlop_few_alive_divisor), and after a first
  // full estimate redoes only the particle normals that can change; with the shortcut off
  // (few_alive_divisor = 0) it computes them all. The two must agree bit for bit.
  using namespace ICon::internal;
  Point_with_normal_vector pwn = sample_shape(Sphere(), 12000, 21);
  add_gaussian_noise_relative(pwn, 0.003, 22);
  Vec3_array P, PN;
  for (const auto& p : pwn) {
    P.emplace_back(p.first.x(), p.first.y(), p.first.z());
    PN.emplace_back(p.second.x(), p.second.y(), p.second.z());
  }
  Vec3_array X0, XN0;
  std::vector<std::uint8_t> is_static;
  for (std::size_t i = 0; i < P.size(); i += 20) {
    X0.push_back(P[i]);
    XN0.push_back(PN[i]);
    is_static.push_back(X0.size() % 16 == 1 ? 0 : 1);  // 38 of 600 alive
  }
  const std::size_t alive = std::size_t(std::count(is_static.begin(), is_static.end(), std::uint8_t(0)));
  REQUIRE(alive * wlop_few_alive_divisor <= X0.size());
  Kd_tree tree(X0.data(), X0.size());
  const double radius = mean_knn_spacing<CGAL::Sequential_tag>(X0, tree, 20);
  struct Case {
    const char* name;
    ICon::Wlop_kernel kernel;
    bool orientation_aware, input_density, initial_normals;
  } cases[] = {{"OAWLOP", ICon::Wlop_kernel::WLOP, true, true, true},
               {"OAWLOP, particle normals estimated first", ICon::Wlop_kernel::WLOP, true, true, false},
               {"WLOP", ICon::Wlop_kernel::WLOP, false, true, true},
               {"WLOP without v_j", ICon::Wlop_kernel::WLOP, false, false, true},
               {"CGAL_COMPATIBLE", ICon::Wlop_kernel::CGAL_COMPATIBLE, false, true, true}};
  // The alive particles start on the input points, or 0.7 radius off the surface, pulled back into
  // the neighbourhoods of statics; 25 iterations: normals at iterations 10 and 20 and at the end.
  // Off the surface, they enter statics' neighbourhoods that held no alive particle (ignoring
  // that case in the normals' update fails 4 checks here).
  for (const double offset : {0.0, 0.7})
    for (const Case& c : cases) {
      Vec3_array X_start = X0;
      for (std::size_t i = 0; i < X0.size(); ++i)
        if (!is_static[i]) X_start[i] += offset * radius * XN0[i];
      Wlop_settings s;
      s.kernel = c.kernel;
      s.radius = c.kernel == ICon::Wlop_kernel::CGAL_COMPATIBLE ? 2.0 * radius : radius;
      s.orientation_aware = c.orientation_aware;
      s.input_density = c.input_density;
      s.iterations = 25;
      auto run = [&](std::size_t divisor, Vec3_array& X, Vec3_array& XN) {
        s.few_alive_divisor = divisor;
        Wlop_reference ref;
        ref.build<CGAL::Parallel_tag>(P, &PN, s);
        X = X_start;
        XN = c.initial_normals ? XN0 : Vec3_array();
        Progress progress;
        REQUIRE(wlop_relax<CGAL::Parallel_tag>(ref, X, XN, is_static, s, true, progress));
      };
      Vec3_array X_all, XN_all, X_few, XN_few;
      run(0, X_all, XN_all);
      run(wlop_few_alive_divisor, X_few, XN_few);
      INFO(c.name << ", alive particles offset by " << offset << " radius");
      std::size_t moved = 0;
      for (std::size_t i = 0; i < X0.size(); ++i) moved += X_all[i] != X_start[i];
      CHECK(moved == alive);
      CHECK(std::memcmp(X_all.data(), X_few.data(), X_all.size() * sizeof(Vec3)) == 0);
      REQUIRE(XN_all.size() == X0.size());
      REQUIRE(XN_few.size() == X0.size());
      CHECK(std::memcmp(XN_all.data(), XN_few.data(), XN_all.size() * sizeof(Vec3)) == 0);
    }
}

TEST_CASE("wlop: deterministic for any concurrency tag and thread count", "[wlop]") {
  Point_with_normal_vector pwn = sample_shape(Torus(Point_3(0, 0, 0), Vector_3(0, 0, 1), 1.0, 0.35), 12000, 8);
  add_gaussian_noise_relative(pwn, 0.002, 9);
  const std::vector<Point_3> points = points_of(pwn);
  const auto np = ICon::parameters::point_map(Pmap()).normal_map(Nmap()).normal_update_period(1);
  const auto np_cgal = ICon::parameters::wlop_kernel(ICon::Wlop_kernel::CGAL_COMPATIBLE).require_uniform_sampling(true);

  std::vector<Point_with_normal> ref_oa;
  std::vector<Point_3> ref_cgal;
  ICon::wlop_simplify_and_regularize<CGAL::Sequential_tag>(pwn, std::back_inserter(ref_oa), np);
  ICon::wlop_simplify_and_regularize<CGAL::Sequential_tag>(points, std::back_inserter(ref_cgal), np_cgal);
  REQUIRE(ref_oa.size() == 600);
  for (int threads : {1, 2, 3, 4}) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    std::vector<Point_with_normal> oa;
    std::vector<Point_3> cg;
    ICon::wlop_simplify_and_regularize<CGAL::Parallel_tag>(pwn, std::back_inserter(oa), np);
    ICon::wlop_simplify_and_regularize<CGAL::Parallel_tag>(points, std::back_inserter(cg), np_cgal);
    INFO("threads = " << threads);
    CHECK(same_bits(oa, ref_oa));
    CHECK(same_bits(cg, ref_cgal));
  }
}

TEST_CASE("wlop: invariant under scaling by 1000 and translation by 1e6", "[wlop]") {
  Point_with_normal_vector pwn = sample_shape(Sphere(), 8000, 12);
  add_gaussian_noise_relative(pwn, 0.002, 13);
  const double diag = cloud_diagonal(points_of(pwn));
  const std::vector<Point_with_normal> base = run_oawlop(pwn);
  const std::vector<Point_3> base_plain = run_wlop(points_of(pwn));

  auto transformed = [&](double scale, const Vector_3& offset) {
    Point_with_normal_vector t = pwn;
    for (auto& p : t)
      p.first =
          Point_3(scale * p.first.x() + offset.x(), scale * p.first.y() + offset.y(), scale * p.first.z() + offset.z());
    return t;
  };
  auto back = [](const std::vector<Point_3>& v, double scale, const Vector_3& offset) {
    std::vector<Point_3> out;
    for (const Point_3& p : v)
      out.emplace_back((p.x() - offset.x()) / scale, (p.y() - offset.y()) / scale, (p.z() - offset.z()) / scale);
    return out;
  };
  for (const auto& [scale, offset] : {std::pair<double, Vector_3>(1000.0, Vector_3(0, 0, 0)),
                                      std::pair<double, Vector_3>(1.0, Vector_3(1e6, -1e6, 1e6))}) {
    const Point_with_normal_vector t = transformed(scale, offset);
    const std::vector<Point_with_normal> r = run_oawlop(t);
    const double d_oa = max_distance(back(first_of(r), scale, offset), first_of(base)) / diag;
    const double d_plain = max_distance(back(run_wlop(points_of(t)), scale, offset), base_plain) / diag;
    double normal_dev = 0;
    for (std::size_t i = 0; i < r.size(); ++i)
      normal_dev = std::max(normal_dev, std::sqrt((r[i].second - base[i].second).squared_length()));
    INFO("scale " << scale << ", offset " << offset << ": max deviation / diag OAWLOP " << d_oa << ", WLOP " << d_plain
                  << ", normals " << normal_dev);
    CHECK(d_oa <= 1e-7);
    CHECK(d_plain <= 1e-7);
    CHECK(normal_dev <= 1e-5);
  }
}

TEST_CASE("wlop: bad input throws ICon::Invalid_input and changes nothing", "[wlop]") {
  Point_with_normal_vector pwn = sample_shape(Sphere(), 1000, 14);
  const Point_with_normal_vector copy = pwn;
  std::vector<Point_3> points = points_of(pwn);
  const std::vector<Point_3> points_copy = points;
  std::vector<Point_3> out;
  std::vector<Point_with_normal> out_n;
  const auto pn = ICon::parameters::point_map(Pmap()).normal_map(Nmap());

  CHECK_THROWS_AS(
      ICon::wlop_simplify_and_regularize(points, std::back_inserter(out), ICon::parameters::repulsion_weight(0.5)),
      ICon::Invalid_input);
  CHECK_THROWS_AS(
      ICon::wlop_simplify_and_regularize(points, std::back_inserter(out), ICon::parameters::repulsion_weight(-0.01)),
      ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::wlop_simplify_and_regularize(pwn, std::back_inserter(out_n), pn.repulsion_weight(0.7)),
                  ICon::Invalid_input);
  // Zero particles.
  CHECK_THROWS_AS(
      ICon::wlop_simplify_and_regularize(points, std::back_inserter(out), ICon::parameters::select_percentage(0.05)),
      ICon::Invalid_input);
  CHECK_THROWS_AS(
      ICon::wlop_simplify_and_regularize(points, std::back_inserter(out), ICon::parameters::select_percentage(0.0)),
      ICon::Invalid_input);
  CHECK_THROWS_AS(
      ICon::wlop_simplify_and_regularize(points, std::back_inserter(out), ICon::parameters::select_percentage(150.0)),
      ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::wlop_simplify_and_regularize(points, std::back_inserter(out),
                                                     ICon::parameters::initial_particles(std::vector<Point_3>())),
                  ICon::Invalid_input);
  // One particle: no L_avg, so no default radius.
  CHECK_THROWS_AS(
      ICon::wlop_simplify_and_regularize(points, std::back_inserter(out), ICon::parameters::select_percentage(0.1)),
      ICon::Invalid_input);
  // Too few points, empty range, coincident points.
  {
    std::vector<Point_3> two(points.begin(), points.begin() + 2), none, same(10, Point_3(1, 2, 3));
    CHECK_THROWS_AS(ICon::wlop_simplify_and_regularize(two, std::back_inserter(out)), ICon::Invalid_input);
    CHECK_THROWS_AS(ICon::wlop_simplify_and_regularize(none, std::back_inserter(out)), ICon::Invalid_input);
    CHECK_THROWS_AS(
        ICon::wlop_simplify_and_regularize(same, std::back_inserter(out), ICon::parameters::select_percentage(50)),
        ICon::Invalid_input);
  }
  // NaN in points, normals, initial particles.
  {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::vector<Point_3> bad = points;
    bad[17] = Point_3(nan, 0, 0);
    const std::vector<Point_3> bad_copy = bad;
    CHECK_THROWS_AS(ICon::wlop_simplify_and_regularize(bad, std::back_inserter(out)), ICon::Invalid_input);
    CHECK(same_bits(bad, bad_copy));
    Point_with_normal_vector bad_n = pwn;
    bad_n[3].second = Vector_3(0, nan, 0);
    CHECK_THROWS_AS(ICon::wlop_simplify_and_regularize(bad_n, std::back_inserter(out_n), pn), ICon::Invalid_input);
    std::vector<Point_3> init(points.begin(), points.begin() + 50);
    init[4] = Point_3(0, 0, std::numeric_limits<double>::infinity());
    CHECK_THROWS_AS(
        ICon::wlop_simplify_and_regularize(points, std::back_inserter(out), ICon::parameters::initial_particles(init)),
        ICon::Invalid_input);
  }
  // Options out of range.
  CHECK_THROWS_AS(
      ICon::wlop_simplify_and_regularize(points, std::back_inserter(out), ICon::parameters::neighbor_radius(-1.0)),
      ICon::Invalid_input);
  CHECK_THROWS_AS(
      ICon::wlop_simplify_and_regularize(points, std::back_inserter(out), ICon::parameters::neighbor_radius(0.0)),
      ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::wlop_simplify_and_regularize(pwn, std::back_inserter(out_n), pn.normal_update_period(0)),
                  ICon::Invalid_input);
  CHECK_THROWS_AS(
      ICon::wlop_simplify_and_regularize(points, std::back_inserter(out), ICon::parameters::orientation_aware(true)),
      ICon::Invalid_input);

  CHECK(out.empty());
  CHECK(out_n.empty());
  CHECK(same_bits(points, points_copy));
  CHECK(pwn == copy);
}

TEST_CASE("wlop: cancel returns no particles and leaves the input as it was", "[wlop]") {
  Point_with_normal_vector pwn = sample_shape(Sphere(), 4000, 15);
  add_gaussian_noise_relative(pwn, 0.002, 16);
  const Point_with_normal_vector copy = pwn;
  for (const bool orientation_aware : {false, true}) {
    std::vector<double> progress;
    std::vector<Point_with_normal> out;
    const std::function<bool(double)> cb = [&](double f) {
      progress.push_back(f);
      return progress.size() < 4;
    };
    CHECK_THROWS_AS(
        ICon::wlop_simplify_and_regularize<CGAL::Parallel_tag>(
            pwn, std::back_inserter(out),
            ICon::parameters::point_map(Pmap()).normal_map(Nmap()).orientation_aware(orientation_aware).callback(cb)),
        ICon::Operation_cancelled);
    CHECK(out.empty());
    CHECK(progress.size() == 4);
    CHECK(pwn == copy);
    // Uncancelled: progress increases to 1 and particles come out, with oriented unit normals.
    progress.clear();
    const std::function<bool(double)> all = [&](double f) {
      progress.push_back(f);
      return true;
    };
    ICon::wlop_simplify_and_regularize(
        pwn, std::back_inserter(out),
        ICon::parameters::point_map(Pmap()).normal_map(Nmap()).orientation_aware(orientation_aware).callback(all));
    REQUIRE(out.size() == 200);
    CHECK(progress.back() == 1.0);
    CHECK(std::is_sorted(progress.begin(), progress.end()));
    std::size_t outward = 0;
    for (const auto& p : out) {
      CHECK(std::abs(std::sqrt(p.second.squared_length()) - 1.0) < 1e-9);
      if (p.second * (p.first - CGAL::ORIGIN) > 0) ++outward;
    }
    CHECK(outward == out.size());
  }
}

TEST_CASE("wlop: options are read (iterations, repulsion weight, percentage, radius)", "[wlop]") {
  Point_with_normal_vector pwn = sample_shape(Sphere(), 5000, 17);
  add_gaussian_noise_relative(pwn, 0.002, 18);
  const std::vector<Point_3> points = points_of(pwn);
  std::vector<Point_3> zero, ten, fewer;
  // 0 iterations output the initial subset: points of the input, in increasing input order.
  ICon::wlop_simplify_and_regularize(points, std::back_inserter(zero), ICon::parameters::number_of_iterations(0));
  REQUIRE(zero.size() == 250);
  std::size_t found = 0, last = 0;
  bool increasing = true;
  for (const Point_3& p : zero) {
    const auto it = std::find(points.begin(), points.end(), p);
    if (it != points.end()) {
      ++found;
      const std::size_t idx = std::size_t(it - points.begin());
      if (found > 1 && idx <= last) increasing = false;
      last = idx;
    }
  }
  CHECK(found == zero.size());
  CHECK(increasing);
  ICon::wlop_simplify_and_regularize(points, std::back_inserter(ten), ICon::parameters::select_percentage(10));
  CHECK(ten.size() == 500);
  // A different seed draws a different subset; mu = 0 gives a less uniform result.
  std::vector<Point_3> seeded, no_repulsion, with_repulsion;
  ICon::wlop_simplify_and_regularize(points, std::back_inserter(seeded),
                                     ICon::parameters::random_seed(99).number_of_iterations(0));
  CHECK(!same_bits(seeded, zero));
  ICon::wlop_simplify_and_regularize(points, std::back_inserter(no_repulsion), ICon::parameters::repulsion_weight(0.0));
  ICon::wlop_simplify_and_regularize(points, std::back_inserter(with_repulsion));
  CHECK(uniformity(with_repulsion).cv < 0.8 * uniformity(no_repulsion).cv);
}

TEST_CASE("wlop: CGAL::Point_set_3 and tuple ranges give the vector's particles", "[wlop]") {
  Point_with_normal_vector pwn = sample_shape(Sphere(), 4000, 23);
  add_gaussian_noise_relative(pwn, 0.002, 24);
  const auto pn = ICon::parameters::point_map(Pmap()).normal_map(Nmap());
  std::vector<Point_with_normal> expected;
  ICon::wlop_simplify_and_regularize(pwn, std::back_inserter(expected), pn);
  REQUIRE(expected.size() == 200);

  // Point_set_3 with a normal map: OAWLOP by default (the range carries its normals), pairs out.
  CGAL::Point_set_3<Point_3, Vector_3> ps;
  ps.add_normal_map();
  for (const Point_with_normal& p : pwn) ps.insert(p.first, p.second);
  std::vector<Point_with_normal> from_ps;
  ICon::wlop_simplify_and_regularize(ps, std::back_inserter(from_ps));
  CHECK(same_bits(from_ps, expected));
  // ... and with its own parameters() pack extended by ours.
  std::vector<Point_with_normal> from_ps_np;
  ICon::wlop_simplify_and_regularize(ps, std::back_inserter(from_ps_np),
                                     ICon::parameters::extend(ps.parameters()).normal_update_period(10));
  CHECK(same_bits(from_ps_np, expected));
  // orientation_aware(false) on the point set: plain WLOP, as from a vector of points (normals
  // are still output, by Algorithm 2 at the end).
  std::vector<Point_with_normal> from_ps_plain;
  std::vector<Point_3> from_points;
  ICon::wlop_simplify_and_regularize(ps, std::back_inserter(from_ps_plain),
                                     ICon::parameters::extend(ps.parameters()).orientation_aware(false));
  const std::vector<Point_3> plain_points = points_of(pwn);
  ICon::wlop_simplify_and_regularize(plain_points, std::back_inserter(from_points));
  CHECK(same_bits(first_of(from_ps_plain), from_points));

  // Tuples with an extra field.
  using T = std::tuple<Point_3, Vector_3, int>;
  std::vector<T> tup;
  for (const Point_with_normal& p : pwn) tup.emplace_back(p.first, p.second, 3);
  std::vector<Point_with_normal> from_tuples;
  ICon::wlop_simplify_and_regularize(tup, std::back_inserter(from_tuples),
                                     ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, T>())
                                         .normal_map(CGAL::Nth_of_tuple_property_map<1, T>()));
  CHECK(same_bits(from_tuples, expected));
  CHECK(std::get<2>(tup[7]) == 3);  // the input is untouched
}

TEST_CASE("wlop: the tabulated attraction weight matches theta / max(r, 0.2 h)", "[wlop]") {
  using Table = ICon::internal::Wlop_attraction_table;
  const Table& table = Table::instance();
  double worst = 0.0;
  for (int k = 0; k <= 200000; ++k) {
    const double t = double(k) / 200000.0;  // r^2 / R^2 over the ball
    const double exact = Table::exact(t);
    worst = std::max(worst, std::abs(table(t) - exact) / exact);
  }
  INFO("max relative error " << worst);
  CHECK(worst < 1e-7);
  CHECK(table(1.0 + 1e-12) == table(1.0));  // rounding at the ball's boundary reads g(1)
  CHECK(std::abs(table(1.0) - std::exp(-4.0)) <= 1e-15);
  // Exactly the thesis' weight: R theta(r) / max(r, 0.2 h) with h = 2 R, theta = exp(-16 r^2 / h^2).
  const double R = 0.37, r = 0.23, h = 2 * R;
  const double thesis = R * std::exp(-16 * r * r / (h * h)) / std::max(r, 0.2 * h);
  CHECK(std::abs(table(r * r / (R * R)) - thesis) <= 1e-7 * thesis);
}

TEST_CASE("wlop: fast_exp is within 1 ulp of std::exp, exact at 0, monotone, and vectorises alike", "[wlop]") {
  using ICon::internal::fast_exp;
  CHECK(fast_exp(0.0) == 1.0);
  CHECK(fast_exp(-0.0) == 1.0);
  // Max error in ulps of std::exp's result over the WLOP range [-4, 0] (x = c r^2 on the ball),
  // [-16, 0] and the whole domain [-708, 0]; 1e7 points each for the first, 1e6 for the others.
  // Each range is also walked through scaled_exp_array, which must give the scalar bits.
  const struct {
    double lo;
    std::size_t n;
  } ranges[] = {{-4.0, 10000000}, {-16.0, 1000000}, {ICon::internal::fast_exp_min_argument, 1000000}};
  for (const auto& range : ranges) {
    const std::size_t block = 4096;
    std::vector<double> x(block), y(block);
    double worst_ulp = 0.0, worst_rel = 0.0, previous = 0.0;
    bool monotone = true, same_as_scalar = true;
    for (std::size_t start = 0; start < range.n; start += block) {
      const std::size_t len = std::min(block, range.n - start);
      // Increasing arguments from lo to 0 (0 included at the end).
      for (std::size_t i = 0; i < len; ++i) x[i] = range.lo * (1.0 - double(start + i) / double(range.n - 1));
      ICon::internal::scaled_exp_array(x.data(), 1.0, y.data(), len);
      for (std::size_t i = 0; i < len; ++i) {
        const double ref = std::exp(x[i]);
        const double ulp = std::nextafter(ref, std::numeric_limits<double>::infinity()) - ref;
        worst_ulp = std::max(worst_ulp, std::abs(y[i] - ref) / ulp);
        worst_rel = std::max(worst_rel, std::abs(y[i] - ref) / ref);
        if (start + i > 0 && y[i] < previous) monotone = false;
        previous = y[i];
        if (fast_exp(x[i]) != y[i]) same_as_scalar = false;
      }
    }
    INFO("range [" << range.lo << ", 0], " << range.n << " points: max error " << worst_ulp
                   << " ulp, max relative error " << worst_rel);
    WARN("fast_exp on [" << range.lo << ", 0]: max " << worst_ulp << " ulp of std::exp, relative " << worst_rel);
    CHECK(worst_ulp <= ICon::internal::fast_exp_max_ulp);
    CHECK(worst_rel < 4e-16);
    CHECK(monotone);
    CHECK(same_as_scalar);
    CHECK(previous == 1.0);  // the walk ends at x = 0
  }
  // Monotone across the range-reduction boundaries x = (k - 1/2) ln2, where r jumps from -ln2/2 to
  // +ln2/2 and a different 2^k is used: 400 consecutive doubles around each one in [-16, 0].
  bool monotone_at_boundaries = true;
  for (int k = -23; k <= 0; ++k) {
    double x = (double(k) - 0.5) * 0.69314718055994530942;
    for (int s = 0; s < 200; ++s) x = std::nextafter(x, -std::numeric_limits<double>::infinity());
    double previous = fast_exp(x);
    for (int s = 0; s < 400; ++s) {
      x = std::nextafter(x, std::numeric_limits<double>::infinity());
      const double y = fast_exp(x);
      if (y < previous) monotone_at_boundaries = false;
      previous = y;
    }
  }
  CHECK(monotone_at_boundaries);
  // Positive arguments (not used by WLOP, but in the domain).
  for (double x : {1e-300, 0.5, 1.0, 10.0, 700.0}) {
    const double ref = std::exp(x);
    CHECK(std::abs(fast_exp(x) - ref) <= (std::nextafter(ref, std::numeric_limits<double>::infinity()) - ref));
  }
}

}  // namespace test_wlop_cpp
