// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Benchmark-only (needs PCL: include it only from PCL-aware code, benchmark/Iterative_consolidation/pcl/):
// the fifth method of issue 12's end-to-end comparison, PCL's cleaning + MLS pipeline, returning
// points with oriented unit normals like the methods of support/pipelines.h.
//
// Stages (every parameter derived from the data, none tuned per mesh):
// 1. pcl::StatisticalOutlierRemoval: meanK 50, stddev multiplier 1.0 (PCL's tutorial values).
// 2. The spacing s of the cleaned cloud: CGAL::compute_average_spacing over 6 neighbours (the k of
//    pipelines.h's spacing measures), timed as a stage of this method.
// 3. pcl::MovingLeastSquares<PointXYZ, PointNormal>: polynomial order 2, search radius 4 s (with the
//    ~50 neighbours of a 4 s disc at spacing s the order-2 fit is used: PCL falls back to the plane
//    below 5 x 6 = 30 neighbours), setComputeNormals(true), PCL's default (SIMPLE) projection,
//    setNumberOfThreads(threads) (PCL's OpenMP loop; its VOXEL_GRID_DILATION projection of the
//    voxels runs on one thread, PCL's documentation says so), and one of PCL's up-sampling methods:
//    - NONE: the cleaned points projected to their MLS surfaces;
//    - SAMPLE_LOCAL_PLANE: upsampling radius 2 s, step s (a 5 x 5 grid over the disc: the 9 samples
//      inside radius 2 s, per input point, in place of it);
//    - RANDOM_UNIFORM_DENSITY: desired density round(pi (4 s / s)^2) = 50 points per search radius,
//      the count of a uniform sampling at spacing s (PCL adds floor(50 / 2 / n) random samples in the
//      disc of radius 2 s around a point with n < 25 neighbours; PCL seeds it with
//      std::random_device, so this variant is not reproducible);
//    - VOXEL_GRID_DILATION (PCL's hole filling): voxel size s, `dilation_iterations` dilations (the
//      output is the voxel centres projected to the MLS surface of their nearest input point).
// 4. Orientation (after putting PCL's output in a fixed order: see run_pcl): PCL's MLS normals
//    have no consistent sign; they are oriented as the CGAL
//    baselines' are, by CGAL::mst_orient_normals (k = 18) run once per connected component of the
//    k-NN graph, components under 1% of the points dropped (detail::mst_orient_by_component of
//    pipelines.h: the same code as the baselines' jet_and_mst, without its jet estimation).
// PCL's clouds hold floats: the scan is converted to float and the output back to double.
#ifndef ICON_TEST_SUPPORT_PCL_PIPELINE_H
#define ICON_TEST_SUPPORT_PCL_PIPELINE_H

#include "support/pipelines.h"

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>

#include <CGAL/compute_average_spacing.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace ICon_test {

/// PCL's up-sampling methods of MovingLeastSquares (DISTINCT_CLOUD needs a second cloud: not used).
enum class Pcl_upsampling { NONE, SAMPLE_LOCAL_PLANE, RANDOM_UNIFORM_DENSITY, VOXEL_GRID_DILATION };

inline const char* pcl_upsampling_name(Pcl_upsampling u) {
  switch (u) {
    case Pcl_upsampling::NONE:
      return "NONE";
    case Pcl_upsampling::SAMPLE_LOCAL_PLANE:
      return "SAMPLE_LOCAL_PLANE";
    case Pcl_upsampling::RANDOM_UNIFORM_DENSITY:
      return "RANDOM_UNIFORM_DENSITY";
    case Pcl_upsampling::VOXEL_GRID_DILATION:
      return "VOXEL_GRID_DILATION";
  }
  return "?";
}

/// StatisticalOutlierRemoval's meanK (PCL's tutorial).
constexpr int pcl_sor_mean_k = 50;
/// StatisticalOutlierRemoval's standard deviation multiplier (PCL's tutorial).
constexpr double pcl_sor_stddev = 1.0;
/// MLS search radius over the spacing s (see the file comment: ~50 neighbours, above PCL's 30 for order 2).
constexpr double pcl_mls_radius_over_spacing = 4.0;
/// MLS polynomial order (issue 12's brief: 2).
constexpr int pcl_mls_order = 2;
/// SAMPLE_LOCAL_PLANE: upsampling radius and step over s.
constexpr double pcl_plane_radius_over_spacing = 2.0;
constexpr double pcl_plane_step_over_spacing = 1.0;
/// VOXEL_GRID_DILATION: voxel size over s.
constexpr double pcl_voxel_over_spacing = 1.0;

struct Pcl_settings {
  Pcl_upsampling upsampling = Pcl_upsampling::VOXEL_GRID_DILATION;
  /// VOXEL_GRID_DILATION only. Default 4: the strongest on completeness at 1% of the 1-4 measured on
  /// the four scans of the end-to-end table (consolidation.md, "PCL"), and the farthest reach
  /// measured (far points grow with it: up to 3.9% at 4).
  int dilation_iterations = 4;
  unsigned threads = 2;  ///< MovingLeastSquares::setNumberOfThreads
};

/// "PCL <method>" (with the dilation count for VOXEL_GRID_DILATION).
inline std::string pcl_label(const Pcl_settings& s) {
  std::string l = std::string("PCL ") + pcl_upsampling_name(s.upsampling);
  if (s.upsampling == Pcl_upsampling::VOXEL_GRID_DILATION) l += " x" + std::to_string(s.dilation_iterations);
  return l;
}

/// PCL's pipeline on `scan` (see the file comment); method PCL, label pcl_label(s).
template <class ConcurrencyTag = CGAL::Parallel_if_available_tag>
Pipeline_result run_pcl(const std::vector<Point_3>& scan, const Pcl_settings& s = Pcl_settings()) {
  using Cloud = pcl::PointCloud<pcl::PointXYZ>;
  using Mls = pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal>;
  Pipeline_result r;
  r.method = Method::PCL;
  r.label = pcl_label(s);
  detail::Stage_timer t(r);
  Cloud::Ptr input(new Cloud), cleaned(new Cloud);
  input->reserve(scan.size());
  for (const Point_3& p : scan) input->push_back(pcl::PointXYZ(float(p.x()), float(p.y()), float(p.z())));
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
  sor.setInputCloud(input);
  sor.setMeanK(pcl_sor_mean_k);
  sor.setStddevMulThresh(pcl_sor_stddev);
  sor.filter(*cleaned);
  t.stage("StatisticalOutlierRemoval", cleaned->size());

  std::vector<Point_3> cleaned_points;
  cleaned_points.reserve(cleaned->size());
  for (const pcl::PointXYZ& p : *cleaned) cleaned_points.emplace_back(p.x, p.y, p.z);
  const double spacing = CGAL::compute_average_spacing<ConcurrencyTag>(cleaned_points, pipeline_spacing_neighbors);
  t.stage("spacing", 0);

  Mls mls;
  mls.setInputCloud(cleaned);
  mls.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  mls.setComputeNormals(true);
  mls.setPolynomialOrder(pcl_mls_order);
  const double radius = pcl_mls_radius_over_spacing * spacing;
  mls.setSearchRadius(radius);
  mls.setNumberOfThreads(s.threads);
  switch (s.upsampling) {
    case Pcl_upsampling::NONE:
      mls.setUpsamplingMethod(Mls::NONE);
      break;
    case Pcl_upsampling::SAMPLE_LOCAL_PLANE:
      mls.setUpsamplingMethod(Mls::SAMPLE_LOCAL_PLANE);
      mls.setUpsamplingRadius(pcl_plane_radius_over_spacing * spacing);
      mls.setUpsamplingStepSize(pcl_plane_step_over_spacing * spacing);
      break;
    case Pcl_upsampling::RANDOM_UNIFORM_DENSITY:
      mls.setUpsamplingMethod(Mls::RANDOM_UNIFORM_DENSITY);
      mls.setPointDensity(int(std::lround(M_PI * pcl_mls_radius_over_spacing * pcl_mls_radius_over_spacing)));
      break;
    case Pcl_upsampling::VOXEL_GRID_DILATION:
      mls.setUpsamplingMethod(Mls::VOXEL_GRID_DILATION);
      mls.setDilationVoxelSize(float(pcl_voxel_over_spacing * spacing));
      mls.setDilationIterations(s.dilation_iterations);
      break;
  }
  pcl::PointCloud<pcl::PointNormal> out;
  mls.process(out);
  t.stage("MovingLeastSquares", out.size());

  // PCL's OpenMP loop concatenates its threads' outputs in a run-dependent order, and the MST
  // orientation (which points it keeps) depends on the order: the output is put in a fixed order
  // first, stably by the input point each output point comes from (PCL's corresponding indices;
  // the samples of one input point are made in a fixed order).
  std::vector<std::size_t> order(out.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  const pcl::PointIndicesConstPtr from = mls.getCorrespondingIndices();
  if (from && from->indices.size() == out.size())
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return from->indices[a] < from->indices[b]; });
  r.points.reserve(out.size());
  for (std::size_t i : order) {
    const pcl::PointNormal& p = out[i];
    const Vector_3 n(p.normal_x, p.normal_y, p.normal_z);
    const double len = std::sqrt(n.squared_length());
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || !(len > 0) || !std::isfinite(len))
      continue;  // PCL marks failed fits with NaN
    r.points.emplace_back(Point_3(p.x, p.y, p.z), n / len);
  }
  detail::mst_orient_by_component(r.points);
  t.stage("order + MST orientation", r.points.size());
  return r;
}

}  // namespace ICon_test

#endif  // ICON_TEST_SUPPORT_PCL_PIPELINE_H
