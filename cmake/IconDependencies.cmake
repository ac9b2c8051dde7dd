# Dependencies of the IterativeConsolidation INTERFACE target, shared by the build tree and by the
# installed package configuration (so both resolve them the same way).
# CGAL 5.5 is required: the named-parameter extension re-expands CGAL's parameter list
# (CGAL/STL_Extension/internal/parameters_interface.h), whose shape is that of the 5.x series.
if(NOT TARGET CGAL::CGAL)
  find_package(CGAL 5.5 REQUIRED)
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
