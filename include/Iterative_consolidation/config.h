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

// Supported and tested (CI): CGAL 5.5.1 and 6.0.1. Older releases lack pieces the package uses
// (the named-parameter helpers of 5.5). This check protects only against those: named_parameters.h
// re-expands CGAL's internal list of options and defines every macro that list uses in 5.5 and 6.0,
// so a newer CGAL that adds another fails to compile there, not silently.
#if CGAL_VERSION_NR < 1050500000
#error "Iterative_consolidation requires CGAL 5.5 or later"
#endif

#if __cplusplus < 201703L
#error "Iterative_consolidation requires C++17"
#endif

#endif  // ICON_CONFIG_H
