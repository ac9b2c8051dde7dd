# Dependencies of the IterativeConsolidation INTERFACE target, shared by the build tree and by the
# installed package configuration (so both resolve them the same way).
# Supported and tested (CI): CGAL 5.5.1 (Debian 12) and 6.0.1 (Debian 13). 5.5 is the oldest that
# builds; nothing here guards a newer CGAL: named_parameters.h re-expands CGAL's internal list of
# options and defines every macro that list uses in 5.5 and 6.0, so a release that adds one fails
# to compile there, loudly, until it is added.
if(NOT TARGET CGAL::CGAL)
  find_package(CGAL 5.5 REQUIRED)
endif()
# A build that must use one CGAL (scripts/test-cgal6.sh) says so, and stops if another was found.
set(ICON_EXPECT_CGAL_MAJOR "" CACHE STRING "Fail unless the CGAL found has this major version (empty: any)")
if(ICON_EXPECT_CGAL_MAJOR AND DEFINED CGAL_MAJOR_VERSION AND NOT CGAL_MAJOR_VERSION EQUAL ICON_EXPECT_CGAL_MAJOR)
  message(FATAL_ERROR "Found CGAL ${CGAL_MAJOR_VERSION}.${CGAL_MINOR_VERSION} in ${CGAL_DIR}, expected major version ${ICON_EXPECT_CGAL_MAJOR}")
endif()
if(NOT TARGET CGAL::Eigen3_support)
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  include(CGAL_Eigen3_support)
endif()
if(NOT TARGET CGAL::TBB_support)
  find_package(TBB REQUIRED)
  include(CGAL_TBB_support)
endif()
if(NOT TARGET CGAL::Eigen3_support OR NOT TARGET CGAL::TBB_support)
  message(FATAL_ERROR "IterativeConsolidation needs Eigen3 and oneTBB (Debian: libeigen3-dev libtbb-dev)")
endif()
