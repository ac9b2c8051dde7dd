// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Version, compiler and dependency checks shared by every header of the package.
#ifndef ICON_CONFIG_H
#define ICON_CONFIG_H

#include <CGAL/version.h>

#define ICON_VERSION_MAJOR 0
#define ICON_VERSION_MINOR 1
#define ICON_VERSION_PATCH 0

// The named-parameter extension (internal/named_parameters_impl.h) re-expands CGAL's list of named
// parameters; it is written against the layout of CGAL 5.5 and later 5.x releases.
#if CGAL_VERSION_NR < 1050500000
#error "Iterative_consolidation requires CGAL 5.5 or later"
#endif

#if __cplusplus < 201703L
#error "Iterative_consolidation requires C++17"
#endif

#endif // ICON_CONFIG_H
