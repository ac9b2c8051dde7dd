// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The umbrella header: `#include <iterative_consolidation.h>` gives the whole package: every public
// header, and no internal one (internal/ is reached only through the public headers that use it).
#ifndef ICON_ITERATIVE_CONSOLIDATION_H
#define ICON_ITERATIVE_CONSOLIDATION_H

#include <Iterative_consolidation/config.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/huge_page_arrays.h>
#include <Iterative_consolidation/named_parameters.h>
#include <Iterative_consolidation/Orientation_policy.h>
#include <Iterative_consolidation/Wlop_kernel.h>

// Normals (doc/Iterative_consolidation/normals.md)
#include <Iterative_consolidation/estimate_pca_normals.h>
#include <Iterative_consolidation/estimate_normal_neighbors.h>
#include <Iterative_consolidation/estimate_orientation_aware_normals.h>
#include <Iterative_consolidation/orient_normals.h>
#include <Iterative_consolidation/orient_normals_from_reference.h>

// WLOP and orientation-aware WLOP (doc/Iterative_consolidation/wlop.md)
#include <Iterative_consolidation/wlop_simplify_and_regularize.h>
#include <Iterative_consolidation/remove_outliers_by_mean_shift.h>
#include <Iterative_consolidation/remove_points_far_from_reference.h>

// APSS: algebraic sphere fit, projection, APSS-based repulsion (doc/Iterative_consolidation/apss.md)
#include <Iterative_consolidation/algebraic_sphere.h>
#include <Iterative_consolidation/fit_algebraic_sphere.h>
#include <Iterative_consolidation/apss_project.h>
#include <Iterative_consolidation/apss_repulse.h>

// Up-sampling and selection of the up-sampled points (doc/Iterative_consolidation/upsampling.md)
#include <Iterative_consolidation/upsample_point_set.h>
#include <Iterative_consolidation/select_upsampled_points.h>

// The iterative consolidation driver, Algorithm 1 (doc/Iterative_consolidation/consolidation.md)
#include <Iterative_consolidation/iterative_consolidation.h>

// Point-set IO (doc/Iterative_consolidation/io.md)
#include <Iterative_consolidation/Deformation.h>
#include <Iterative_consolidation/make_deformation_roles.h>
#include <Iterative_consolidation/compute_deformation_scale.h>
#include <Iterative_consolidation/deform_points.h>
#include <Iterative_consolidation/select_points_in_polygon.h>
#include <Iterative_consolidation/pick_point.h>
#include <Iterative_consolidation/select_points_in_ball.h>
#include <Iterative_consolidation/Insertion_table.h>
#include <Iterative_consolidation/build_insertion_table.h>
#include <Iterative_consolidation/insert_points_after_deformation.h>
#include <Iterative_consolidation/IO/read_points.h>
#include <Iterative_consolidation/IO/write_points.h>

#endif  // ICON_ITERATIVE_CONSOLIDATION_H
