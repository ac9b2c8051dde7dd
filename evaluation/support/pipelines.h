// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Test- and benchmark-only: the four methods of the end-to-end comparison of issue 12 on one scan
// (raw positions only, no normals), each returning points with oriented unit normals and the time
// of each of its stages, and the Poisson route (CGAL's Delaunay-refinement Poisson reconstruction
// from a method's output) with the symmetric Chamfer distance of the reconstruction to a mesh.
//
// Methods (every parameter is derived from the data; none is tuned per mesh):
// * RAW: the scan as it is. It has no normals; for the Poisson reconstruction only, they are
//   estimated with CGAL's jet_estimate_normals and oriented with mst_orient_normals (k = 18, the
//   k of CGAL's examples and of the driver's own estimation), one MST per connected component of
//   the k-NN graph (see detail::jet_and_mst; components with less than 1% of the points dropped).
// * CGAL_CON: the thesis' "CON": CGAL::wlop_simplify_and_regularize_point_set with its defaults
//   (5% of the points, neighbor_radius 8 times the mean 6-NN distance, 35 iterations), then
//   jet_estimate_normals and mst_orient_normals (k = 18, per component as for RAW).
// * CGAL_CLEANING: a CGAL cleaning pipeline, the sequence of CGAL's point-set-processing manual:
//   remove_outliers (k = 24: the points whose root mean square distance to their 24 nearest
//   neighbours exceeds 2 s, s the scan's compute_average_spacing over the same 24 neighbours:
//   threshold_percent 100 and threshold_distance 2 s, CGAL's remove_outliers example), jet_smooth_point_set (k = 24), jet_estimate_normals and
//   mst_orient_normals (k = 18, per component as for RAW), then edge_aware_upsample_point_set
//   (sharpness angle 30 and edge sensitivity 1, CGAL's defaults; neighbor radius 3 times the mean
//   6-NN spacing of the cleaned points, CGAL's own default rule) up to twice the cleaned point
//   count (CGAL's example quadruples; doubling keeps the run time near the other methods').
// * OURS: ICon::iterative_consolidation with default settings.
// * PCL: a fifth method, defined in support/pcl_pipeline.h (included only by PCL-aware code:
//   benchmark/Iterative_consolidation/pcl/); run_method does not know it, evaluate_method adds its
//   rows to an evaluation.
#ifndef ICON_TEST_SUPPORT_PIPELINES_H
#define ICON_TEST_SUPPORT_PIPELINES_H

#include "support/metrics.h"
#include "support/scanner.h"

#include <Iterative_consolidation/iterative_consolidation.h>

#include <CGAL/Polygon_mesh_processing/distance.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/edge_aware_upsample_point_set.h>
#include <CGAL/jet_estimate_normals.h>
#include <CGAL/jet_smooth_point_set.h>
#include <CGAL/mst_orient_normals.h>
#include <CGAL/poisson_surface_reconstruction.h>
#include <CGAL/Random.h>
#include <CGAL/property_map.h>
#include <CGAL/remove_outliers.h>
#include <CGAL/wlop_simplify_and_regularize_point_set.h>

#include <chrono>
#include <cstdio>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace ICon_test {

enum class Method { RAW, CGAL_CON, CGAL_CLEANING, OURS, PCL };

/// The scans of the end-to-end evaluation (tests and bench_consolidation): depth noise 0.25% of
/// the diagonal, 2% uniform outliers plus 3 clusters of 30 points (issue 12: 0.2-0.5% noise,
/// 1-5% outliers), seed 1; `viewpoints` and the grid resolution set the coverage and size.
inline Scanner_options end_to_end_scanner(std::size_t resolution, std::size_t viewpoints) {
  Scanner_options so;
  so.n_viewpoints = viewpoints;
  so.grid_resolution = resolution;
  so.depth_noise = 0.0025;
  so.outlier_fraction = 0.02;
  so.n_clusters = 3;
  so.cluster_size = 30;
  so.seed = 1;
  return so;
}

inline const char* method_name(Method m) {
  switch (m) {
    case Method::RAW:
      return "raw scan";
    case Method::CGAL_CON:
      return "CGAL CON";
    case Method::CGAL_CLEANING:
      return "CGAL cleaning";
    case Method::OURS:
      return "ours";
    case Method::PCL:
      return "PCL";
  }
  return "?";
}

/// Every method run_method knows, in table order (PCL: support/pcl_pipeline.h).
inline std::vector<Method> all_methods() {
  return {Method::RAW, Method::CGAL_CON, Method::CGAL_CLEANING, Method::OURS};
}

struct Pipeline_stage {
  std::string name;
  double seconds = 0;
  std::size_t points_after = 0;  ///< size of the point set after the stage (0: not recorded)
};

/// Output of one method.
struct Pipeline_result {
  Method method = Method::RAW;
  /// The name printed in tables when not empty (variants of one method), else method_name(method).
  std::string label;
  /// The method's points with oriented unit normals (RAW: the scan; see `normals_estimated`).
  Point_with_normal_vector points;
  /// RAW only: normals estimated (jet + MST) for the Poisson reconstruction, not the method's.
  bool normals_estimated = false;
  std::vector<Pipeline_stage> stages;
  double seconds = 0;  ///< sum of the stages
  /// OURS only: the driver's report.
  std::optional<ICon::Consolidation_report> report;
};

/// k of the jet fits and MST orientations of the CGAL pipelines (CGAL's examples).
constexpr unsigned pipeline_normal_neighbors = 18;
/// k of remove_outliers and jet_smooth_point_set in the cleaning pipeline (CGAL's example: 24).
constexpr unsigned pipeline_cleaning_neighbors = 24;
/// remove_outliers threshold_distance over the mean 24-NN spacing (CGAL's example: 2).
constexpr double pipeline_outlier_distance_over_spacing = 2.0;
/// edge_aware_upsample_point_set: output size over its input size.
constexpr double pipeline_upsample_factor = 2.0;
/// Rounds of mst_orient_normals on the still unoriented points (one per connected component of the
/// k-NN graph: the object and the outlier clusters; see detail::jet_and_mst).
constexpr std::size_t pipeline_max_mst_rounds = 32;
/// Components of the k-NN graph with fewer than this fraction of the points are dropped (outlier
/// clusters): kept, they cost edge_aware_upsample_point_set minutes (measured on the cow scan of
/// the end-to-end test: 157 s for 19k points, against 2 s on the bear scan without them).
constexpr double pipeline_min_component_fraction = 0.01;
/// k of the mean spacing measures (CGAL's compute_average_spacing examples: 6).
constexpr unsigned pipeline_spacing_neighbors = 6;
/// Seed of CGAL's default random generator before each Poisson reconstruction (see
/// poisson_reconstruction()).
constexpr unsigned poisson_random_seed = 1;

namespace detail {

using Pwn_point_map = CGAL::First_of_pair_property_map<Point_with_normal>;
using Pwn_normal_map = CGAL::Second_of_pair_property_map<Point_with_normal>;

inline auto pwn_maps() {
  return CGAL::parameters::point_map(Pwn_point_map()).normal_map(Pwn_normal_map());
}

class Stage_timer {
 public:
  explicit Stage_timer(Pipeline_result& r) : r_(r), t_(std::chrono::steady_clock::now()) {}
  void stage(const char* name, std::size_t points_after) {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - t_).count();
    r_.stages.push_back({name, s, points_after});
    r_.seconds += s;
    t_ = now;
  }

 private:
  Pipeline_result& r_;
  std::chrono::steady_clock::time_point t_;
};

/// MST orientation in place of the normals already in `p` (one seed per connected component of the
/// k-NN graph; see jet_and_mst below for why and for what is dropped).
inline void mst_orient_by_component(Point_with_normal_vector& p) {
  std::size_t oriented = 0;
  for (std::size_t round = 0; round < pipeline_max_mst_rounds && p.size() - oriented > pipeline_normal_neighbors;
       ++round) {
    Point_with_normal_vector rest(p.begin() + std::ptrdiff_t(oriented), p.end());
    const std::size_t done =
        std::size_t(CGAL::mst_orient_normals(rest, pipeline_normal_neighbors, pwn_maps()) - rest.begin());
    std::copy(rest.begin(), rest.end(), p.begin() + std::ptrdiff_t(oriented));
    if (done == 0) break;
    if (double(done) < pipeline_min_component_fraction * double(p.size())) {
      // A small component (an outlier cluster): dropped, as a user of the pipeline would.
      p.erase(p.begin() + std::ptrdiff_t(oriented), p.begin() + std::ptrdiff_t(oriented + done));
      continue;
    }
    oriented += done;
  }
  p.resize(oriented);
}

/// Jet normals + MST orientation in place. mst_orient_normals orients the connected component of
/// the k-NN graph that holds its seed (the highest point, its normal turned to +z) and partitions
/// the others to the end: on a scan with clustered outliers the seed is often in a cluster, and a
/// single call leaves the object itself unoriented (measured on the cow scan of the end-to-end
/// test: 413 of 19480 points oriented). So the call is repeated on the unoriented rest, each
/// component getting its own seed (at most pipeline_max_mst_rounds rounds); components with fewer
/// than pipeline_min_component_fraction of the points, and what is still unoriented after that,
/// are dropped.
template <class ConcurrencyTag>
void jet_and_mst(Point_with_normal_vector& p) {
  CGAL::jet_estimate_normals<ConcurrencyTag>(p, pipeline_normal_neighbors, pwn_maps());
  mst_orient_by_component(p);
}

inline Point_with_normal_vector with_zero_normals(const std::vector<Point_3>& points) {
  Point_with_normal_vector p;
  p.reserve(points.size());
  for (const Point_3& x : points) p.emplace_back(x, Vector_3(0, 0, 0));
  return p;
}

}  // namespace detail

/// The raw scan, with jet + MST normals for the Poisson route (normals_estimated = true).
template <class ConcurrencyTag = CGAL::Parallel_if_available_tag>
Pipeline_result run_raw(const std::vector<Point_3>& scan) {
  Pipeline_result r;
  r.method = Method::RAW;
  r.normals_estimated = true;
  detail::Stage_timer t(r);
  r.points = detail::with_zero_normals(scan);
  detail::jet_and_mst<ConcurrencyTag>(r.points);
  t.stage("jet normals + MST", r.points.size());
  return r;
}

/// CGAL's WLOP consolidation ("CON"), defaults, then jet normals and MST orientation.
template <class ConcurrencyTag = CGAL::Parallel_if_available_tag>
Pipeline_result run_cgal_con(const std::vector<Point_3>& scan) {
  Pipeline_result r;
  r.method = Method::CGAL_CON;
  detail::Stage_timer t(r);
  std::vector<Point_3> copy = scan, out;  // CGAL shuffles its input
  CGAL::wlop_simplify_and_regularize_point_set<ConcurrencyTag>(copy, std::back_inserter(out));
  t.stage("WLOP", out.size());
  r.points = detail::with_zero_normals(out);
  detail::jet_and_mst<ConcurrencyTag>(r.points);
  t.stage("jet normals + MST", r.points.size());
  return r;
}

/// CGAL's cleaning pipeline (see the file comment for the parameters).
template <class ConcurrencyTag = CGAL::Parallel_if_available_tag>
Pipeline_result run_cgal_cleaning(const std::vector<Point_3>& scan) {
  Pipeline_result r;
  r.method = Method::CGAL_CLEANING;
  detail::Stage_timer t(r);
  Point_with_normal_vector p = detail::with_zero_normals(scan);
  const double s = CGAL::compute_average_spacing<ConcurrencyTag>(p, pipeline_cleaning_neighbors,
                                                                 CGAL::parameters::point_map(detail::Pwn_point_map()));
  p.erase(CGAL::remove_outliers<ConcurrencyTag>(p, pipeline_cleaning_neighbors,
                                                CGAL::parameters::point_map(detail::Pwn_point_map())
                                                    .threshold_percent(100.0)
                                                    .threshold_distance(pipeline_outlier_distance_over_spacing * s)),
          p.end());
  t.stage("remove_outliers", p.size());
  CGAL::jet_smooth_point_set<ConcurrencyTag>(p, pipeline_cleaning_neighbors,
                                             CGAL::parameters::point_map(detail::Pwn_point_map()));
  t.stage("jet_smooth_point_set", p.size());
  detail::jet_and_mst<ConcurrencyTag>(p);
  t.stage("jet normals + MST", p.size());
  const std::size_t target = std::size_t(pipeline_upsample_factor * double(p.size()));
  Point_with_normal_vector added;
  CGAL::edge_aware_upsample_point_set<ConcurrencyTag>(p, std::back_inserter(added),
                                                      detail::pwn_maps().number_of_output_points(target));
  p.insert(p.end(), added.begin(), added.end());
  t.stage("edge_aware_upsample_point_set", p.size());
  r.points = std::move(p);
  return r;
}

/// ICon::iterative_consolidation with default settings (its default seed included).
template <class ConcurrencyTag = CGAL::Parallel_if_available_tag>
Pipeline_result run_ours(const std::vector<Point_3>& scan) {
  Pipeline_result r;
  r.method = Method::OURS;
  r.points = detail::with_zero_normals(scan);
  const auto t0 = std::chrono::steady_clock::now();
  r.report = ICon::iterative_consolidation<ConcurrencyTag>(
      r.points, ICon::parameters::point_map(detail::Pwn_point_map()).normal_map(detail::Pwn_normal_map()));
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const ICon::Consolidation_report& rep = *r.report;
  r.stages.push_back({"normals", rep.time_normals});
  double wlop = 0, particle_outliers = 0, repulsion = 0, upsampling = 0, noise = 0, selection = 0;
  for (const auto& it : rep.iterations) {
    wlop += it.time_wlop, particle_outliers += it.time_particle_outliers, repulsion += it.time_repulsion;
    upsampling += it.time_upsampling, noise += it.time_sample_noise, selection += it.time_selection;
  }
  r.stages.push_back({"OAWLOP", wlop});
  r.stages.push_back({"particle outliers", particle_outliers});
  r.stages.push_back({"repulsion", repulsion});
  r.stages.push_back({"up-sampling", upsampling});
  r.stages.push_back({"sample noise", noise});
  r.stages.push_back({"selection", selection});
  r.stages.push_back({"rim extension", rep.time_rim_extension});
  r.stages.push_back({"densification", rep.time_densification});
  r.stages.push_back({"hole closure", rep.time_hole_closure});
  return r;
}

template <class ConcurrencyTag = CGAL::Parallel_if_available_tag>
Pipeline_result run_method(Method m, const std::vector<Point_3>& scan) {
  switch (m) {
    case Method::RAW:
      return run_raw<ConcurrencyTag>(scan);
    case Method::CGAL_CON:
      return run_cgal_con<ConcurrencyTag>(scan);
    case Method::CGAL_CLEANING:
      return run_cgal_cleaning<ConcurrencyTag>(scan);
    case Method::OURS:
      return run_ours<ConcurrencyTag>(scan);
    case Method::PCL:
      throw std::invalid_argument("run_method: PCL's pipeline is run_pcl, in support/pcl_pipeline.h");
  }
  return {};
}

// ---------------------------------------------------------------------------------------------
// Poisson route.

/// CGAL::poisson_surface_reconstruction_delaunay of oriented points, with the spacing CGAL's
/// example uses (compute_average_spacing, k = 6) and the default mesher criteria (angle 20
/// degrees, radius 30 spacings, distance 0.375 spacing). nullopt if it fails (or throws) or is empty.
template <class ConcurrencyTag = CGAL::Parallel_if_available_tag>
std::optional<Surface_mesh> poisson_reconstruction(const Point_with_normal_vector& points) {
  if (points.size() < 100) return std::nullopt;
  const double s = CGAL::compute_average_spacing<ConcurrencyTag>(points, pipeline_spacing_neighbors,
                                                                 CGAL::parameters::point_map(detail::Pwn_point_map()));
  // CGAL's surface mesher draws its initial points from CGAL::get_default_random(), which CGAL 5.5
  // seeds from the clock: the reconstruction and its Chamfer distance changed from run to run, and
  // in some runs CGAL crashed inside facets_in_complex_2_to_triangle_mesh (SIGSEGV on the homer's
  // end-to-end test, 3 of about 30 runs; CGAL issue #4996 on the fragility of this Poisson). A fixed
  // seed takes the clock out of the route (it still varies a little from run to run: consolidation.md,
  // "A fixed seed for CGAL's Poisson").
  CGAL::get_default_random() = CGAL::Random(poisson_random_seed);
  Surface_mesh m;
  try {
    if (!CGAL::poisson_surface_reconstruction_delaunay(points.begin(), points.end(), detail::Pwn_point_map(),
                                                       detail::Pwn_normal_map(), m, s) ||
        m.is_empty() || m.num_faces() == 0)
      return std::nullopt;
  } catch (const std::exception&) {
    // CGAL's surface mesher can fail an internal check on a badly oriented input (measured on the
    // raw cow scan: "already inserted on surface"): a failed reconstruction.
    return std::nullopt;
  }
  return m;
}

/// Symmetric Chamfer distance between two meshes: the mean of (mean distance of n area-uniform
/// samples of `a` to `b`) and (the same from `b` to `a`), over the bbox diagonal of `truth`.
struct Chamfer {
  double truth_to_surface = 0;  ///< mean distance of the truth's samples to the surface / diag
  double surface_to_truth = 0;  ///< mean distance of the surface's samples to the truth / diag
  double symmetric = 0;         ///< their mean
};

inline Chamfer chamfer_distance(const Surface_mesh& surface, const Mesh_reference& truth, std::size_t n_samples,
                                std::uint64_t seed = 11) {
  const Mesh_reference other(surface);
  const double diag = bbox_diagonal(truth);
  Chamfer c;
  c.truth_to_surface = detail::mean_of(distances_to(other, detail::surface_samples(truth, n_samples, seed))) / diag;
  c.surface_to_truth = detail::mean_of(distances_to(truth, detail::surface_samples(other, n_samples, seed + 1))) / diag;
  c.symmetric = 0.5 * (c.truth_to_surface + c.surface_to_truth);
  return c;
}

/// n area-uniform samples of a mesh (positions only).
inline std::vector<Point_3> dense_sampling(const Surface_mesh& m, std::size_t n, std::uint64_t seed = 13) {
  std::vector<Point_3> p;
  for (const auto& x : sample_mesh(m, n, seed)) p.push_back(x.first);
  return p;
}

// ---------------------------------------------------------------------------------------------
// The end-to-end table.

/// One method's figures on one scan (lengths over the mesh's bbox diagonal).
struct End_to_end_row {
  Method method = Method::RAW;
  std::string label;  ///< Pipeline_result::label
  std::size_t n_points = 0;
  double completeness = 0;     ///< completeness at 1% of the diagonal
  double far_fraction = 0;     ///< fraction of the points farther than 1% of the diagonal from the mesh
  double accuracy_mean = 0;    ///< mean point-to-mesh distance / diag (every point)
  double outward = -1;         ///< outward-normal fraction (points within 1%); -1 for RAW (no normals)
  double recovered = 0;        ///< fraction of the raw scan's missed area covered (recovered_fraction)
  bool poisson_run = false;    ///< the Poisson reconstruction was attempted (End_to_end_options)
  bool poisson_ok = false;     ///< the Poisson reconstruction succeeded
  Chamfer poisson;             ///< Chamfer distance of its Poisson reconstruction to the mesh
  double seconds = 0;          ///< the method's run time
  double poisson_seconds = 0;  ///< the Poisson reconstruction's
};

struct End_to_end_options {
  std::size_t completeness_samples = 200000;  ///< surface samples of completeness / recovered area
  std::size_t chamfer_samples = 100000;       ///< samples of each surface for the Chamfer distance
  std::size_t watertight_samples = 400000;    ///< dense sampling of the watertight reference
  bool poisson = true;                        ///< run the Poisson route
  bool poisson_raw = true;                    ///< ... on the raw scan too (its normals are jet + MST's)
};

/// The whole table of one scan.
struct End_to_end_evaluation {
  std::size_t scan_points = 0;
  double raw_missed = 0;           ///< fraction of the mesh's area the raw scan misses (1 - completeness)
  double raw_inlier_accuracy = 0;  ///< mean distance of the raw scan's inliers / diag
  /// Recovered fraction of the watertight reference: a dense sampling of the Poisson
  /// reconstruction of the CGAL cleaning pipeline's output (-1 if that reconstruction failed).
  double watertight_recovered = -1;
  std::vector<End_to_end_row> rows;  ///< in all_methods() order
  std::vector<Pipeline_result> outputs;
  const End_to_end_row& row(Method m) const {
    for (const auto& r : rows)
      if (r.method == m) return r;
    return rows.front();
  }
};

/// Measures one method's output `out` on `scan` and appends its row (and the output) to `e`, an
/// evaluation of that scan as evaluate_end_to_end makes it (its RAW row gives raw_missed).
template <class ConcurrencyTag = CGAL::Parallel_if_available_tag>
void evaluate_method(End_to_end_evaluation& e, Pipeline_result out, const Mesh_reference& ref, const Scan& scan,
                     const End_to_end_options& o = End_to_end_options()) {
  const Method m = out.method;
  End_to_end_row r;
  r.method = m;
  r.label = out.label;
  r.seconds = out.seconds;
  std::pair<std::vector<Point_3>, std::vector<Vector_3>> pn;  // the output split once (RAW: the scan)
  if (m != Method::RAW) pn = split(out.points);
  const std::vector<Point_3>& pts = m == Method::RAW ? scan.points : pn.first;
  r.n_points = pts.size();
  r.completeness = completeness_at(pts, ref, 0.01, o.completeness_samples);
  r.far_fraction = outlier_fraction(pts, ref, 0.01);
  r.accuracy_mean = accuracy(pts, ref).mean;
  if (m != Method::RAW) r.outward = normal_error(pn.first, pn.second, ref, 0.01).orientation_consistency;
  r.recovered = recovered_fraction(scan.points, pts, ref, 0.01, o.completeness_samples, 7,
                                   m == Method::RAW ? &e.raw_missed : nullptr);
  if (o.poisson && (o.poisson_raw || m != Method::RAW)) {
    r.poisson_run = true;
    const auto t0 = std::chrono::steady_clock::now();
    const std::optional<Surface_mesh> surface = poisson_reconstruction<ConcurrencyTag>(out.points);
    r.poisson_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (surface) {
      r.poisson_ok = true;
      r.poisson = chamfer_distance(*surface, ref, o.chamfer_samples);
      if (m == Method::CGAL_CLEANING)
        e.watertight_recovered = recovered_fraction(scan.points, dense_sampling(*surface, o.watertight_samples), ref,
                                                    0.01, o.completeness_samples);
    }
  }
  e.rows.push_back(r);
  e.outputs.push_back(std::move(out));
}

/// The table of one scan: every method of all_methods().
template <class ConcurrencyTag = CGAL::Parallel_if_available_tag>
End_to_end_evaluation evaluate_end_to_end(const Mesh_reference& ref, const Scan& scan,
                                          const End_to_end_options& o = End_to_end_options()) {
  End_to_end_evaluation e;
  e.scan_points = scan.size();
  e.raw_inlier_accuracy = accuracy(scan.inlier_points(), ref).mean;
  for (Method m : all_methods())
    evaluate_method<ConcurrencyTag>(e, run_method<ConcurrencyTag>(m, scan.points), ref, scan, o);
  return e;
}

/// The table as text, one line per method (percentages of the diagonal).
inline std::string print(const End_to_end_evaluation& e, const std::string& title) {
  std::string s;
  char buf[512], watertight[32] = "(not measured)";
  if (e.watertight_recovered >= 0) std::snprintf(watertight, sizeof watertight, "%.1f%%", 100 * e.watertight_recovered);
  std::snprintf(buf, sizeof buf,
                "%s: %zu scan points, raw misses %.3f%% of the area, raw inliers' mean distance %.4f%%, "
                "watertight reference recovers %s\n",
                title.c_str(), e.scan_points, 100 * e.raw_missed, 100 * e.raw_inlier_accuracy, watertight);
  s += buf;
  for (const auto& r : e.rows) {
    std::snprintf(buf, sizeof buf,
                  "  %-14s n=%7zu compl@1%%=%.4f recovered=%5.1f%% far>1%%=%.3f%% mean=%.4f%% outward=%.4f ",
                  r.label.empty() ? method_name(r.method) : r.label.c_str(), r.n_points, r.completeness,
                  100 * r.recovered, 100 * r.far_fraction, 100 * r.accuracy_mean, r.outward);
    s += buf;
    if (r.poisson_run)
      std::snprintf(buf, sizeof buf, "poisson chamfer=%s%.4f%% (t->s %.4f%% s->t %.4f%%) time %.2f s poisson %.2f s\n",
                    r.poisson_ok ? "" : "FAILED ", 100 * r.poisson.symmetric, 100 * r.poisson.truth_to_surface,
                    100 * r.poisson.surface_to_truth, r.seconds, r.poisson_seconds);
    else
      std::snprintf(buf, sizeof buf, "poisson not run time %.2f s\n", r.seconds);
    s += buf;
    const Pipeline_result& out = e.outputs[std::size_t(&r - e.rows.data())];
    s += "    stages:";
    for (const Pipeline_stage& st : out.stages) {
      if (st.points_after > 0)
        std::snprintf(buf, sizeof buf, " %s %.2f s (%zu points);", st.name.c_str(), st.seconds, st.points_after);
      else
        std::snprintf(buf, sizeof buf, " %s %.2f s;", st.name.c_str(), st.seconds);
      s += buf;
    }
    s += "\n";
  }
  return s;
}

}  // namespace ICon_test

#endif  // ICON_TEST_SUPPORT_PIPELINES_H
