// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The package's own named parameters, one line each: ICON_add_named_parameter(tag type, tag value,
// function name). Like CGAL/STL_Extension/internal/parameters_interface.h this file has no include
// guard on purpose: named_parameters.h includes it several times with different definitions of the
// macro (tag enums, member functions, free functions).
//
// Each option is documented with the functions that read it; an option listed here that a function
// does not read is ignored by that function, and its documentation says which ones it reads.

// WLOP / OAWLOP (ALGORITHMS.md section 1 and 2)
ICON_add_named_parameter(repulsion_weight_t, repulsion_weight, repulsion_weight)
    ICON_add_named_parameter(orientation_aware_t, orientation_aware, orientation_aware)
        ICON_add_named_parameter(wlop_kernel_t, wlop_kernel, wlop_kernel)
            ICON_add_named_parameter(normal_update_period_t, normal_update_period, normal_update_period)
                ICON_add_named_parameter(particle_is_static_map_t, particle_is_static_map, particle_is_static_map)
                    ICON_add_named_parameter(initial_particles_t, initial_particles, initial_particles)

    // Normals and orientation (section 2 and 7)
    ICON_add_named_parameter(orientation_policy_t, orientation_policy, orientation_policy)
        ICON_add_named_parameter(orientation_neighbors_t, orientation_neighbors, orientation_neighbors)
            ICON_add_named_parameter(flip_orientation_t, flip_orientation, flip_orientation)

    // Outlier removal: mean shift (section 3) and sample-noise removal (section 5.6)
    ICON_add_named_parameter(mean_shift_factor_t, mean_shift_factor, mean_shift_factor)
        ICON_add_named_parameter(outlier_map_t, outlier_map, outlier_map)

    // APSS projection and APSS-based repulsion (section 4)
    ICON_add_named_parameter(projection_tolerance_t, projection_tolerance, projection_tolerance)
        ICON_add_named_parameter(repulsion_angle_factor_t, repulsion_angle_factor, repulsion_angle_factor)
            ICON_add_named_parameter(orientation_reference_t, orientation_reference, orientation_reference)

    // Up-sampling and selection of the up-sampled points (section 5)
    ICON_add_named_parameter(target_spacing_t, target_spacing, target_spacing)
        ICON_add_named_parameter(number_of_neighbors_t, number_of_neighbors, number_of_neighbors)
            ICON_add_named_parameter(selection_radius_t, selection_radius, selection_radius)
                ICON_add_named_parameter(selection_mode_t, selection_mode, selection_mode)

    // Shape modelling (section 8): deform_points, compute_deformation_scale, the selections,
    // build_insertion_table (number_of_neighbors: above)
    ICON_add_named_parameter(shape_function_t, shape_function, shape_function)
        ICON_add_named_parameter(view_direction_t, view_direction, view_direction)
            ICON_add_named_parameter(normal_update_t, normal_update, normal_update)
                ICON_add_named_parameter(deformation_scale_t, deformation_scale, deformation_scale)

    // The iterative consolidation driver (section 6): iterative_consolidation
    ICON_add_named_parameter(remove_particle_outliers_t, remove_particle_outliers, remove_particle_outliers)
        ICON_add_named_parameter(remove_sample_noise_t, remove_sample_noise,
                                 remove_sample_noise) ICON_add_named_parameter(number_of_repulsion_passes_t,
                                                                               number_of_repulsion_passes,
                                                                               number_of_repulsion_passes)
            ICON_add_named_parameter(maximum_number_of_iterations_t, maximum_number_of_iterations,
                                     maximum_number_of_iterations) ICON_add_named_parameter(termination_drop_ratio_t,
                                                                                            termination_drop_ratio,
                                                                                            termination_drop_ratio)
                ICON_add_named_parameter(termination_min_new_fraction_t, termination_min_new_fraction,
                                         termination_min_new_fraction)
                    ICON_add_named_parameter(point_is_context_map_t, point_is_context_map, point_is_context_map)
                        ICON_add_named_parameter(min_component_fraction_t, min_component_fraction,
                                                 min_component_fraction)
                            ICON_add_named_parameter(project_added_points_t, project_added_points, project_added_points)
                                ICON_add_named_parameter(number_of_rim_extension_steps_t, number_of_rim_extension_steps,
                                                         number_of_rim_extension_steps)
                                    ICON_add_named_parameter(rim_interpolation_reach_t, rim_interpolation_reach,
                                                             rim_interpolation_reach)
                                        ICON_add_named_parameter(fill_pockets_t, fill_pockets, fill_pockets)
                                            ICON_add_named_parameter(densify_sparse_regions_t, densify_sparse_regions,
                                                                     densify_sparse_regions)
                                                ICON_add_named_parameter(close_holes_t, close_holes, close_holes)
                                                    ICON_add_named_parameter(hole_closure_max_points_t,
                                                                             hole_closure_max_points,
                                                                             hole_closure_max_points)
                                                        ICON_add_named_parameter(hole_closure_reach_t,
                                                                                 hole_closure_reach, hole_closure_reach)
