// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Tests of ICon::remove_points_far_from_reference (sample-noise removal, issue 9): points off a
// sphere farther than the threshold from a reference sampling of the sphere are removed and the
// others kept exactly (against a brute-force nearest distance), anchors survive, the default
// threshold, determinism, scale/offset invariance, bad input, cancel and the five range types.
#include <Iterative_consolidation/remove_points_far_from_reference.h>

#include <support/shapes.h>

#include <CGAL/Point_set_3.h>
#include <CGAL/property_map.h>

#include <tbb/global_control.h>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <tuple>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_remove_points_far_from_reference_cpp {

namespace {

using namespace ICon_test;

std::vector<Point_3> points_of(const Point_with_normal_vector& v) {
  std::vector<Point_3> out;
  for (const auto& p : v) out.push_back(p.first);
  return out;
}

/// Brute-force nearest distance from p to the reference set.
double nearest(const Point_3& p, const std::vector<Point_3>& ref) {
  double d2 = std::numeric_limits<double>::infinity();
  for (const Point_3& q : ref) d2 = std::min(d2, CGAL::to_double(CGAL::squared_distance(p, q)));
  return std::sqrt(d2);
}

/// A noisy cloud around the unit sphere: points at radial offsets spread over [-0.3, 0.3], so that
/// every distance to the reference occurs, plus uniform outliers in [-1.5, 1.5]^3.
struct Fixture {
  std::vector<Point_3> reference;  // 4000 points on the sphere (the "up-sampled surface")
  std::vector<Point_3> points;     // 3000 points off the sphere + 300 outliers
  Fixture() {
    reference = points_of(sample_shape(Sphere(Point_3(0, 0, 0), 1.0), 4000, 1));
    Random rng(2);
    for (const auto& p : sample_shape(Sphere(Point_3(0, 0, 0), 1.0), 3000, 3)) {
      const double r = 1.0 + rng.uniform(-0.3, 0.3);
      points.emplace_back(r * p.first.x(), r * p.first.y(), r * p.first.z());
    }
    for (int i = 0; i < 300; ++i)
      points.emplace_back(rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5));
  }
};

std::vector<std::pair<Point_3, std::size_t>> with_indices(const std::vector<Point_3>& pts) {
  std::vector<std::pair<Point_3, std::size_t>> v;
  for (std::size_t i = 0; i < pts.size(); ++i) v.emplace_back(pts[i], i);
  return v;
}
using Indexed = std::pair<Point_3, std::size_t>;
using Indexed_pmap = CGAL::First_of_pair_property_map<Indexed>;

TEST_CASE("far points: removed exactly when farther than the threshold from the reference", "[outliers]") {
  const Fixture f;
  const double threshold = 0.1;
  std::vector<Point_3> v = f.points;
  auto it = ICon::remove_points_far_from_reference(v, f.reference, ICon::parameters::threshold_distance(threshold));
  // Expected by brute force, stable order.
  std::vector<Point_3> kept, removed;
  for (const Point_3& p : f.points) (nearest(p, f.reference) > threshold ? removed : kept).push_back(p);
  std::printf("far points: threshold 0.1 on a unit sphere: %zu of %zu removed\n", removed.size(), f.points.size());
  REQUIRE(kept.size() > 800);
  REQUIRE(removed.size() > 1000);
  CHECK(std::size_t(it - v.begin()) == kept.size());
  CHECK(std::equal(kept.begin(), kept.end(), v.begin()));
  CHECK(std::equal(removed.begin(), removed.end(), it));
  // Closed ball: a point at exactly the threshold from a reference point is kept.
  std::vector<Point_3> ref1 = {Point_3(0, 0, 0), Point_3(1, 0, 0)};
  std::vector<Point_3> probe = {Point_3(0.25, 0, 0), Point_3(0, 0, 0.25), Point_3(0, 0, -0.5), Point_3(0.5, 0, 0)};
  auto it1 = ICon::remove_points_far_from_reference(probe, ref1, ICon::parameters::threshold_distance(0.25));
  CHECK(std::size_t(it1 - probe.begin()) == 2);
  CHECK(probe[0] == Point_3(0.25, 0, 0));
  CHECK(probe[1] == Point_3(0, 0, 0.25));
}

TEST_CASE("far points: anchors (point_is_constrained_map) are never removed", "[outliers]") {
  const Fixture f;
  auto v = with_indices(f.points);
  // Every fifth point is an anchor.
  std::map<Indexed, bool> anchors_storage;
  for (const auto& e : v) anchors_storage[e] = e.second % 5 == 0;
  boost::associative_property_map<std::map<Indexed, bool>> anchors(anchors_storage);
  auto it = ICon::remove_points_far_from_reference(
      v, f.reference,
      ICon::parameters::point_map(Indexed_pmap()).threshold_distance(0.1).point_is_constrained_map(anchors));
  std::size_t anchors_removed = 0, wrong = 0, far_anchors = 0;
  for (auto r = it; r != v.end(); ++r) anchors_removed += r->second % 5 == 0;
  for (auto r = v.begin(); r != it; ++r) {
    const bool far = nearest(r->first, f.reference) > 0.1;
    far_anchors += far;
    wrong += far && r->second % 5 != 0;
  }
  for (auto r = it; r != v.end(); ++r) wrong += nearest(r->first, f.reference) <= 0.1;
  CHECK(anchors_removed == 0);
  CHECK(wrong == 0);
  CHECK(far_anchors > 100);  // far anchors did exist, and stayed
}

TEST_CASE("far points: default threshold is h = 2 L_avg of the reference", "[outliers]") {
  const Fixture f;
  ICon::internal::Vec3_array r;
  for (const Point_3& p : f.reference) r.emplace_back(p.x(), p.y(), p.z());
  ICon::internal::Kd_tree tree;
  tree.build(r.data(), r.size());
  const double h = 2.0 * ICon::internal::mean_knn_spacing<CGAL::Sequential_tag>(r, tree, 20);
  std::vector<Point_3> a = f.points, b = f.points;
  auto ia = ICon::remove_points_far_from_reference(a, f.reference);
  auto ib = ICon::remove_points_far_from_reference(b, f.reference, ICon::parameters::threshold_distance(h));
  std::printf("far points: default threshold h = 2 L_avg = %.4f (unit sphere, 4000 reference points)\n", h);
  CHECK(h > 0.05);
  CHECK(h < 0.2);
  CHECK(ia - a.begin() == ib - b.begin());
  // Within a relative 1e-12 of h (rounding of L_avg in another frame), no point decides otherwise.
  CHECK(a == b);
}

TEST_CASE("far points: deterministic for any tag and thread count, scale and offset invariant", "[outliers]") {
  const Fixture f;
  std::vector<Point_3> expected = f.points;
  auto ie = ICon::remove_points_far_from_reference<CGAL::Sequential_tag>(expected, f.reference);
  for (int threads : {1, 2, 3}) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    std::vector<Point_3> v = f.points;
    auto it = ICon::remove_points_far_from_reference<CGAL::Parallel_tag>(v, f.reference);
    CHECK(it - v.begin() == ie - expected.begin());
    CHECK(v == expected);
  }
  auto move = [](const std::vector<Point_3>& in) {
    std::vector<Point_3> out;
    for (const Point_3& p : in) out.emplace_back(1000 * p.x() + 1e6, 1000 * p.y() + 2e6, 1000 * p.z() - 1e6);
    return out;
  };
  auto v = with_indices(move(f.points));
  const std::vector<Point_3> mref = move(f.reference);
  auto it = ICon::remove_points_far_from_reference(v, mref, ICon::parameters::point_map(Indexed_pmap()));
  auto w = with_indices(f.points);
  auto iw = ICon::remove_points_far_from_reference(w, f.reference, ICon::parameters::point_map(Indexed_pmap()));
  REQUIRE(it - v.begin() == iw - w.begin());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < v.size(); ++i) differ += v[i].second != w[i].second;
  CHECK(differ == 0);
}

TEST_CASE("far points: bad input throws ICon::Invalid_input and changes nothing, cancel", "[outliers]") {
  const Fixture f;
  std::vector<Point_3> v = f.points;
  using ICon::parameters::threshold_distance;
  auto throws = [&](auto&& call) {
    CHECK_THROWS_AS(call(), ICon::Invalid_input);
    CHECK(v == f.points);
  };
  const std::vector<Point_3> empty;
  throws([&] { ICon::remove_points_far_from_reference(v, empty); });
  throws([&] { ICon::remove_points_far_from_reference(v, f.reference, threshold_distance(0.0)); });
  throws([&] { ICon::remove_points_far_from_reference(v, f.reference, threshold_distance(-1.0)); });
  throws([&] { ICon::remove_points_far_from_reference(v, f.reference, threshold_distance(std::nan(""))); });
  throws([&] { ICon::remove_points_far_from_reference(v, f.reference, threshold_distance(HUGE_VAL)); });
  const std::vector<Point_3> one(3, Point_3(1, 1, 1));
  throws([&] { ICon::remove_points_far_from_reference(v, one); });  // no spacing to derive h from
  std::vector<Point_3> bad_ref = f.reference;
  bad_ref[5] = Point_3(std::nan(""), 0, 0);
  throws([&] { ICon::remove_points_far_from_reference(v, bad_ref, threshold_distance(0.1)); });
  std::vector<Point_3> none;
  CHECK_THROWS_AS(ICon::remove_points_far_from_reference(none, f.reference), ICon::Invalid_input);
  std::vector<Point_3> bad = f.points;
  bad[3] = Point_3(0, 0, std::nan(""));
  CHECK_THROWS_AS(ICon::remove_points_far_from_reference(bad, f.reference), ICon::Invalid_input);
  try {
    ICon::remove_points_far_from_reference(v, empty);
  } catch (const ICon::Invalid_input& e) {
    CHECK(std::string(e.what()) == "ICon::remove_points_far_from_reference: the reference range is empty");
  }
  // Cancel
  std::vector<double> seen;
  std::function<bool(double)> stop = [&](double x) {
    seen.push_back(x);
    return x < 0.3;
  };
  CHECK_THROWS_AS(ICon::remove_points_far_from_reference(v, f.reference, ICon::parameters::callback(stop)),
                  ICon::Operation_cancelled);
  CHECK(v == f.points);
  CHECK(seen.size() >= 2);
  seen.clear();
  std::function<bool(double)> go = [&](double x) {
    seen.push_back(x);
    return true;
  };
  ICon::remove_points_far_from_reference(v, f.reference, ICon::parameters::callback(go));
  CHECK(seen.front() == 0.0);
  CHECK(seen.back() == 1.0);
  CHECK(std::is_sorted(seen.begin(), seen.end()));
}

struct My_point {
  float xyz[3];
  bool anchor, far;
};
struct My_point_map {
  using key_type = My_point;
  using value_type = Point_3;
  using reference = Point_3;
  using category = boost::readable_property_map_tag;
  friend Point_3 get(const My_point_map&, const My_point& p) { return Point_3(p.xyz[0], p.xyz[1], p.xyz[2]); }
};
struct My_anchor_map {
  using key_type = My_point;
  using value_type = bool;
  using reference = bool;
  using category = boost::readable_property_map_tag;
  friend bool get(const My_anchor_map&, const My_point& p) { return p.anchor; }
};
struct My_far_map {
  using key_type = My_point;
  using value_type = bool;
  using reference = bool;
  using category = boost::read_write_property_map_tag;
  friend bool get(const My_far_map&, const My_point& p) { return p.far; }
  friend void put(const My_far_map&, My_point& p, bool b) { p.far = b; }
};

TEST_CASE("far points: pairs, tuples, user struct, Point_set_3 with and without normals, outlier_map", "[outliers]") {
  const Fixture f;
  std::vector<std::uint8_t> expected;
  for (const Point_3& p : f.points) expected.push_back(nearest(p, f.reference) > 0.1);
  const std::size_t n_far = std::size_t(std::count(expected.begin(), expected.end(), 1));
  const auto np = ICon::parameters::threshold_distance(0.1);
  {  // pairs, reference as pairs with its own maps
    std::vector<Point_with_normal> v, ref;
    for (const Point_3& p : f.points) v.emplace_back(p, Vector_3(1, 0, 0));
    for (const Point_3& p : f.reference) ref.emplace_back(p, Vector_3(0, 1, 0));
    const auto pm = CGAL::First_of_pair_property_map<Point_with_normal>();
    auto it = ICon::remove_points_far_from_reference(v, ref, np.point_map(pm), ICon::parameters::point_map(pm));
    CHECK(std::size_t(v.end() - it) == n_far);
  }
  {  // tuples
    using T = std::tuple<Point_3, int>;
    std::vector<T> v;
    for (std::size_t i = 0; i < f.points.size(); ++i) v.emplace_back(f.points[i], int(i));
    auto it =
        ICon::remove_points_far_from_reference(v, f.reference, np.point_map(CGAL::Nth_of_tuple_property_map<0, T>()));
    std::size_t bad = 0;
    for (auto r = it; r != v.end(); ++r) bad += !expected[std::size_t(std::get<1>(*r))];
    CHECK(std::size_t(v.end() - it) == n_far);
    CHECK(bad == 0);
  }
  {  // user struct with anchors and an outlier_map: flags written, order kept, anchors never flagged
    std::vector<My_point> v;
    for (std::size_t i = 0; i < f.points.size(); ++i)
      v.push_back(My_point{{float(f.points[i].x()), float(f.points[i].y()), float(f.points[i].z())}, i % 2 == 0, true});
    auto it = ICon::remove_points_far_from_reference(
        v, f.reference,
        np.point_map(My_point_map()).point_is_constrained_map(My_anchor_map()).outlier_map(My_far_map()));
    CHECK(it == v.end());
    std::size_t bad = 0, flagged = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      const Point_3 p(v[i].xyz[0], v[i].xyz[1], v[i].xyz[2]);
      bad += v[i].far != (!v[i].anchor && nearest(p, f.reference) > 0.1);
      flagged += v[i].far;
    }
    CHECK(bad == 0);
    CHECK(flagged > 100);
  }
  {  // Point_set_3 with normals, reference a Point_set_3 without
    CGAL::Point_set_3<Point_3, Vector_3> ps(true), ref(false);
    for (const Point_3& p : f.points) ps.insert(p, Vector_3(0, 0, 1));
    for (const Point_3& p : f.reference) ref.insert(p);
    auto it = ICon::remove_points_far_from_reference(ps, ref, np);
    ps.remove(it, ps.end());
    ps.collect_garbage();
    CHECK(ps.size() == f.points.size() - n_far);
    std::size_t bad = 0, j = 0;
    for (std::size_t i = 0; i < f.points.size(); ++i)
      if (!expected[i]) bad += ps.point(*(ps.begin() + std::ptrdiff_t(j++))) != f.points[i];
    CHECK(bad == 0);
  }
  {  // Point_set_3 without normals, flags in a property map of the set
    CGAL::Point_set_3<Point_3, Vector_3> ps(false);
    for (const Point_3& p : f.points) ps.insert(p);
    auto flags = ps.add_property_map<bool>("far", false).first;
    auto it = ICon::remove_points_far_from_reference(
        ps, f.reference, ICon::parameters::extend(ps.parameters()).threshold_distance(0.1).outlier_map(flags));
    CHECK(it == ps.end());
    std::size_t bad = 0, i = 0;
    for (auto idx : ps) bad += flags[idx] != bool(expected[i++]);
    CHECK(bad == 0);
  }
}

}  // namespace

}  // namespace test_remove_points_far_from_reference_cpp
