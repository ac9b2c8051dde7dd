// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// consolidate INPUT OUTPUT [options]: runs ICon::iterative_consolidation on a point file.
// Reads XYZ / PWN / OFF / PLY (ICon::IO::read_points), writes PLY / XYZ / PWN with oriented normals
// (ICon::IO::write_points: a temporary file and a rename, so a failure never leaves a partial or
// empty output). Exit status: 0 on success, 1 on bad input or a failed run, 2 on bad arguments;
// every failure prints one line "consolidate: <reason>" on stderr.
#include <iterative_consolidation.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/property_map.h>

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/global_control.h>
#endif

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <unistd.h>

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point_3 = Kernel::Point_3;
using Vector_3 = Kernel::Vector_3;
using Point_with_normal = std::pair<Point_3, Vector_3>;

const char* usage_text =
    "Usage: consolidate INPUT OUTPUT [options]\n"
    "Consolidates a scanned point set (thesis Algorithm 1): removes outliers, fills holes with\n"
    "up-sampled points, and writes oriented normals for every point.\n"
    "  INPUT   .xyz, .pwn, .off or .ply (normals in the file are used when every one is valid)\n"
    "  OUTPUT  .ply (binary), .xyz or .pwn; written atomically (never partial)\n"
    "Options (defaults are derived from the data; none is needed on a typical scan):\n"
    "  --particles PERCENT      initial particles, percent of the input (default 5)\n"
    "  --iterations N           maximum outer iterations (default 6)\n"
    "  --wlop-iterations N      WLOP iterations per outer iteration (default 35)\n"
    "  --plain-wlop             plain WLOP instead of orientation-aware WLOP\n"
    "  --no-particle-outliers   skip the mean-shift removal of particle outliers\n"
    "  --no-noise-removal       skip the removal of input points far from the up-sampled set (of\n"
    "                           which those a chain of points joins to the rest, thin parts' tips,\n"
    "                           are given back after the loop)\n"
    "  --noise-distance D       distance of that removal (default 3h/8, h of the first iteration)\n"
    "  --min-component-fraction F  at the end, remove the points of connected components (points\n"
    "                           closer than 3 spacings) with fewer than F x the input points\n"
    "                           (default 0.01; 0: none; the largest component is always kept)\n"
    "  --mean-shift-factor F    mean-shift outlier factor (default 3)\n"
    "  --repulsion-passes N     APSS repulsion passes per iteration (default 2)\n"
    "  --selection-radius R     up-sampled points closer than R to a point are dropped\n"
    "                           (default 1.5 x the input's mean nearest-neighbour spacing)\n"
    "  --no-projection          keep the added points on the up-sampled particle surface instead\n"
    "                           of projecting them onto the scan's own (APSS) surface (which\n"
    "                           also drops those with no scan surface under them)\n"
    "  --rim-steps N            after the loop, fronts of the rim extension: each rim point of the\n"
    "                           scan adds a point one selection radius across its gap, on the\n"
    "                           scan's APSS surface, where the gap has a far side\n"
    "                           (default 3; 0: none)\n"
    "  --rim-reach R            reach of the rim extension's interpolation across holes: rays of\n"
    "                           candidates up to R into each gap, placed on one sphere fitted to\n"
    "                           the scan around them where its points surround them (default h,\n"
    "                           the WLOP support of the last iteration; 0: none)\n"
    "  --no-pockets             the rim extension does not fill pockets (empty circles of one to\n"
    "                           four selection radii, too narrow for its rim rule: their centres\n"
    "                           are added where the scan surrounds them; default: filled)\n"
    "  --no-densify             skip the densification of the regions the scan samples sparsely\n"
    "                           (the points themselves up-sampled to the spacing, new points on the\n"
    "                           scan's APSS surface, then the rims those regions show extended once\n"
    "                           more; default: densified)\n"
    "  --no-close-holes         skip the last stage, the closure of the holes that remain (by the\n"
    "                           zero set of a watertight Poisson implicit of the points, where it\n"
    "                           is a disk in front of the points around it; default: closed)\n"
    "  --hole-closure-points N  points of that implicit at most (default 10000; more resolves\n"
    "                           narrower holes, at about 30 microseconds per point)\n"
    "  --hole-closure-reach L   how far from the points a closing surface may lie, which bounds the\n"
    "                           holes closed (default the larger of h, the WLOP support of the last\n"
    "                           iteration, and 8% of the points' bounding-box diagonal; 0: that)\n"
    "  --spacing S              target spacing of the up-sampling (default the input's spacing)\n"
    "  --radius R               WLOP ball radius, h = 2R (default L_avg of the particles)\n"
    "  --drop-ratio F           stop when new points drop by less than F per iteration (default 0.4)\n"
    "  --min-new-fraction F     stop when an iteration adds at most F x input points (default 0.001)\n"
    "  --anchors FILE           indices (0-based, whitespace separated) of points kept as they are\n"
    "  --context FILE           indices (0-based) of context-only points: used in every sum, never\n"
    "                           moved, removed or written differently, no point added next to them\n"
    "                           (a tile's halo)\n"
    "  --normal-neighbors K     k of the PCA normals when the input has none (default 0: chosen by\n"
    "                           the noise, 18 to 90)\n"
    "  --orientation-policy P   orientation of estimated normals: priority (default) or mst\n"
    "  --seed N                 random seed (default fixed: runs are reproducible)\n"
    "  --threads N              worker threads (default all)\n"
    "  --report FILE.json       write the per-iteration report, the settings and the timings\n"
    "  --ascii                  ascii PLY output\n"
    "  --quiet                  no progress or summary\n"
    "  --help                   this text\n";

struct Bad_arguments : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Options {
  std::string input, output, report, anchors, context;
  ICon::Orientation_policy policy = ICon::Orientation_policy::PRIORITY_PROPAGATION;
  std::optional<double> mean_shift_factor, particles, noise_distance, selection_radius, rim_reach, spacing, radius,
      drop_ratio, min_new_fraction, min_component_fraction, hole_closure_reach;
  std::optional<long long> iterations, wlop_iterations, repulsion_passes, rim_steps, normal_neighbors, threads,
      hole_closure_points;
  std::optional<unsigned long long> seed;
  bool plain_wlop = false, no_particle_outliers = false, no_noise_removal = false, no_projection = false,
       no_pockets = false, no_densify = false, no_close_holes = false, quiet = false, ascii = false;
};

double parse_real(const std::string& opt, const std::string& v) {
  char* end = nullptr;
  errno = 0;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || errno != 0 || !std::isfinite(x))
    throw Bad_arguments(opt + " needs a finite number, got '" + v + "'");
  return x;
}

long long parse_integer(const std::string& opt, const std::string& v) {
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || errno != 0) throw Bad_arguments(opt + " needs an integer, got '" + v + "'");
  return x;
}

Options parse(int argc, char** argv, bool& help) {
  Options o;
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw Bad_arguments(a + " needs a value");
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      help = true;
      return o;
    } else if (a == "--particles")
      o.particles = parse_real(a, value());
    else if (a == "--iterations")
      o.iterations = parse_integer(a, value());
    else if (a == "--wlop-iterations")
      o.wlop_iterations = parse_integer(a, value());
    else if (a == "--plain-wlop")
      o.plain_wlop = true;
    else if (a == "--no-particle-outliers")
      o.no_particle_outliers = true;
    else if (a == "--no-noise-removal")
      o.no_noise_removal = true;
    else if (a == "--no-projection")
      o.no_projection = true;
    else if (a == "--no-pockets")
      o.no_pockets = true;
    else if (a == "--no-densify")
      o.no_densify = true;
    else if (a == "--no-close-holes")
      o.no_close_holes = true;
    else if (a == "--hole-closure-points")
      o.hole_closure_points = parse_integer(a, value());
    else if (a == "--hole-closure-reach")
      o.hole_closure_reach = parse_real(a, value());
    else if (a == "--noise-distance")
      o.noise_distance = parse_real(a, value());
    else if (a == "--normal-neighbors")
      o.normal_neighbors = parse_integer(a, value());
    else if (a == "--rim-steps")
      o.rim_steps = parse_integer(a, value());
    else if (a == "--rim-reach")
      o.rim_reach = parse_real(a, value());
    else if (a == "--repulsion-passes")
      o.repulsion_passes = parse_integer(a, value());
    else if (a == "--selection-radius")
      o.selection_radius = parse_real(a, value());
    else if (a == "--spacing")
      o.spacing = parse_real(a, value());
    else if (a == "--radius")
      o.radius = parse_real(a, value());
    else if (a == "--drop-ratio")
      o.drop_ratio = parse_real(a, value());
    else if (a == "--min-new-fraction")
      o.min_new_fraction = parse_real(a, value());
    else if (a == "--min-component-fraction")
      o.min_component_fraction = parse_real(a, value());
    else if (a == "--anchors")
      o.anchors = value();
    else if (a == "--context")
      o.context = value();
    else if (a == "--mean-shift-factor")
      o.mean_shift_factor = parse_real(a, value());
    else if (a == "--orientation-policy") {
      const std::string v = value();
      if (v == "priority")
        o.policy = ICon::Orientation_policy::PRIORITY_PROPAGATION;
      else if (v == "mst")
        o.policy = ICon::Orientation_policy::MINIMUM_SPANNING_TREE;
      else
        throw Bad_arguments("--orientation-policy must be priority or mst, got '" + v + "'");
    } else if (a == "--seed") {
      const long long s = parse_integer(a, value());
      if (s < 0) throw Bad_arguments("--seed must be non-negative");
      o.seed = static_cast<unsigned long long>(s);
    } else if (a == "--threads")
      o.threads = parse_integer(a, value());
    else if (a == "--report")
      o.report = value();
    else if (a == "--ascii")
      o.ascii = true;
    else if (a == "--quiet" || a == "-q")
      o.quiet = true;
    else if (a.size() > 1 && a[0] == '-')
      throw Bad_arguments("unknown option " + a + " (see --help)");
    else
      positional.push_back(a);
  }
  if (positional.size() != 2)
    throw Bad_arguments("expected INPUT and OUTPUT, got " + std::to_string(positional.size()) +
                        " file names (see --help)");
  o.input = positional[0];
  o.output = positional[1];
  if (o.threads && (*o.threads < 1 || *o.threads > 4096)) throw Bad_arguments("--threads must be in [1, 4096]");
  return o;
}

std::string extension_of(const std::string& path) {
  const auto dot = path.find_last_of('.');
  const auto slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string e = path.substr(dot + 1);
  for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

std::vector<std::uint8_t> read_indices(const std::string& path, std::size_t n, const char* what = "anchor") {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(std::string("cannot read the ") + what + " file '" + path + "'");
  std::vector<std::uint8_t> flags(n, 0);
  std::string token;
  while (in >> token) {
    char* end = nullptr;
    errno = 0;
    const long long i = std::strtoll(token.c_str(), &end, 10);
    if (*end != '\0' || errno != 0 || i < 0 || std::size_t(i) >= n)
      throw std::runtime_error(std::string(what) + " file '" + path + "': '" + token +
                               "' is not a point index in [0, " + std::to_string(n) + ")");
    flags[std::size_t(i)] = 1;
  }
  return flags;
}

const char* termination_name(ICon::Consolidation_termination t) {
  switch (t) {
    case ICon::Consolidation_termination::MAXIMUM_ITERATIONS:
      return "maximum_iterations";
    case ICon::Consolidation_termination::FEW_NEW_POINTS:
      return "few_new_points";
    case ICon::Consolidation_termination::SLOW_DECREASE:
      return "slow_decrease";
  }
  return "unknown";
}

std::string json_report(const Options& o, const ICon::Consolidation_report& r) {
  std::ostringstream s;
  s.precision(17);
  s << "{\n  \"input\": \"" << o.input << "\",\n  \"output\": \"" << o.output << "\",\n";
  s << "  \"settings\": {\"select_percentage\": "
    << o.particles.value_or(ICon::internal::consolidation_default_select_percentage) << ", \"maximum_iterations\": "
    << o.iterations.value_or(static_cast<long long>(ICon::internal::consolidation_default_max_iterations))
    << ", \"wlop_iterations\": "
    << o.wlop_iterations.value_or(static_cast<long long>(ICon::internal::wlop_default_iterations))
    << ", \"orientation_aware\": " << (o.plain_wlop ? "false" : "true")
    << ", \"remove_particle_outliers\": " << (o.no_particle_outliers ? "false" : "true")
    << ", \"remove_sample_noise\": " << (o.no_noise_removal ? "false" : "true")
    << ", \"noise_distance\": " << r.noise_threshold << ", \"repulsion_passes\": "
    << o.repulsion_passes.value_or(static_cast<long long>(ICon::internal::apss_default_repulsion_passes))
    << ", \"selection_radius\": " << r.selection_radius
    << ", \"project_added_points\": " << (o.no_projection ? "false" : "true") << ", \"rim_extension_steps\": "
    << o.rim_steps.value_or(static_cast<long long>(ICon::internal::consolidation_default_rim_extension_steps))
    << ", \"rim_interpolation_reach\": " << r.rim_interpolation_reach
    << ", \"fill_pockets\": " << (o.no_pockets ? "false" : "true")
    << ", \"densify_sparse_regions\": " << (o.no_densify ? "false" : "true")
    << ", \"close_holes\": " << (o.no_close_holes ? "false" : "true") << ", \"hole_closure_max_points\": "
    << o.hole_closure_points.value_or(static_cast<long long>(ICon::internal::hole_closure_default_max_implicit_points))
    << ", \"hole_closure_reach\": " << r.hole_closure_reach << ", \"spacing\": " << r.spacing
    << ", \"drop_ratio\": " << o.drop_ratio.value_or(ICon::internal::consolidation_default_drop_ratio)
    << ", \"min_new_fraction\": " << o.min_new_fraction.value_or(ICon::internal::consolidation_default_min_new_fraction)
    << ", \"min_component_fraction\": "
    << o.min_component_fraction.value_or(ICon::internal::consolidation_default_min_component_fraction)
    << ", \"mean_shift_factor\": " << o.mean_shift_factor.value_or(ICon::internal::mean_shift_default_factor)
    << ", \"normal_neighbors\": " << r.normal_neighbors << ", \"orientation_policy\": \""
    << (o.policy == ICon::Orientation_policy::MINIMUM_SPANNING_TREE ? "mst" : "priority") << "\", \"seed\": ";
  if (o.seed)
    s << *o.seed;
  else
    s << "null";
  s << "},\n";
  s << "  \"input_points\": " << r.input_points << ", \"context_points\": " << r.context_points
    << ", \"removed_input_points\": " << r.removed_input_points
    << ", \"removed_component_points\": " << r.removed_component_points
    << ", \"restored_noise_points\": " << r.restored_noise_points << ", \"added_points\": " << r.added_points
    << ", \"rim_extension_points\": " << r.rim_extension_points
    << ", \"rim_interpolated_points\": " << r.rim_interpolated_points
    << ", \"rim_pocket_points\": " << r.rim_pocket_points << ", \"densified_points\": " << r.densified_points
    << ", \"densified_rim_points\": " << r.densified_rim_points << ", \"closed_hole_points\": " << r.closed_hole_points
    << ", \"closed_holes\": " << r.closed_holes << ", \"output_points\": " << r.output_points
    << ",\n  \"input_normals_used\": " << (r.input_normals_used ? "true" : "false") << ", \"termination\": \""
    << termination_name(r.termination) << "\", \"time_normals\": " << r.time_normals
    << ", \"time_rim_extension\": " << r.time_rim_extension << ", \"time_densification\": " << r.time_densification
    << ", \"time_hole_closure\": " << r.time_hole_closure << ", \"time_total\": " << r.time_total
    << ",\n  \"iterations\": [";
  for (std::size_t i = 0; i < r.iterations.size(); ++i) {
    const auto& it = r.iterations[i];
    s << (i ? ",\n" : "\n") << "    {\"alive_particles\": " << it.alive_particles
      << ", \"static_particles\": " << it.static_particles << ", \"removed_particles\": " << it.removed_particles
      << ", \"unsupported_particles\": " << it.unsupported_particles
      << ", \"upsampled_points\": " << it.upsampled_points << ", \"selected_points\": " << it.selected_points
      << ", \"unsupported_points\": " << it.unsupported_points
      << ", \"removed_input_points\": " << it.removed_input_points << ", \"h\": " << it.h
      << ", \"time_wlop\": " << it.time_wlop << ", \"time_particle_outliers\": " << it.time_particle_outliers
      << ", \"time_repulsion\": " << it.time_repulsion << ", \"time_upsampling\": " << it.time_upsampling
      << ", \"time_sample_noise\": " << it.time_sample_noise << ", \"time_selection\": " << it.time_selection
      << ", \"time_total\": " << it.time_total << "}";
  }
  s << "\n  ]\n}\n";
  return s.str();
}

/// Writes `text` to `path` through a temporary file and a rename (never a partial file).
void write_text_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write the report '" + path + "'");
    out << text;
    out.flush();
    if (!out) {
      out.close();
      std::remove(tmp.c_str());
      throw std::runtime_error("cannot write the report '" + path + "'");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write the report '" + path + "'");
  }
}

/// Anchor flags by position in the vector (the driver reads them on the elements in place).
struct Anchor_map {
  using key_type = Point_with_normal;
  using value_type = bool;
  using reference = bool;
  using category = boost::readable_property_map_tag;
  const Point_with_normal* base;
  const std::vector<std::uint8_t>* flags;
  friend bool get(const Anchor_map& m, const Point_with_normal& p) { return (*m.flags)[std::size_t(&p - m.base)] != 0; }
};

template <typename NP>
ICon::Consolidation_report run(std::vector<Point_with_normal>& points, const Options& o, const NP& base,
                               const std::vector<std::uint8_t>& anchors, const std::vector<std::uint8_t>& context) {
  // Options not given take the driver's defaults (its named constants, also those the JSON report prints).
  auto np = base.select_percentage(o.particles.value_or(ICon::internal::consolidation_default_select_percentage))
                .maximum_number_of_iterations(
                    o.iterations.value_or(static_cast<long long>(ICon::internal::consolidation_default_max_iterations)))
                .number_of_iterations(
                    o.wlop_iterations.value_or(static_cast<long long>(ICon::internal::wlop_default_iterations)))
                .orientation_aware(!o.plain_wlop)
                .remove_particle_outliers(!o.no_particle_outliers)
                .remove_sample_noise(!o.no_noise_removal)
                .project_added_points(!o.no_projection)
                .fill_pockets(!o.no_pockets)
                .densify_sparse_regions(!o.no_densify)
                .close_holes(!o.no_close_holes)
                .hole_closure_max_points(std::size_t(std::max(  // a negative count: refused as 0
                    0LL, o.hole_closure_points.value_or(
                             static_cast<long long>(ICon::internal::hole_closure_default_max_implicit_points)))))
                .hole_closure_reach(o.hole_closure_reach.value_or(0.0))  // 0: the default reach
                .number_of_rim_extension_steps(o.rim_steps.value_or(
                    static_cast<long long>(ICon::internal::consolidation_default_rim_extension_steps)))
                .number_of_repulsion_passes(
                    o.repulsion_passes.value_or(static_cast<long long>(ICon::internal::apss_default_repulsion_passes)))
                .termination_drop_ratio(o.drop_ratio.value_or(ICon::internal::consolidation_default_drop_ratio))
                .termination_min_new_fraction(
                    o.min_new_fraction.value_or(ICon::internal::consolidation_default_min_new_fraction))
                .min_component_fraction(
                    o.min_component_fraction.value_or(ICon::internal::consolidation_default_min_component_fraction))
                .mean_shift_factor(o.mean_shift_factor.value_or(ICon::internal::mean_shift_default_factor))
                .number_of_neighbors(o.normal_neighbors.value_or(0LL))
                .orientation_policy(o.policy)
                .random_seed(static_cast<unsigned int>(o.seed.value_or(ICon::internal::default_random_seed)));
  auto with_radius = [&](const auto& p1) {
    auto with_spacing = [&](const auto& p2) {
      auto with_selection = [&](const auto& p3) {
        auto with_noise = [&](const auto& p4) {
          // The flags are indexed by position: the maps read the flag of a point through its address.
          auto with_context = [&](const auto& p5) {
            if (!anchors.empty())
              return ICon::iterative_consolidation(points,
                                                   p5.point_is_constrained_map(Anchor_map{points.data(), &anchors}));
            return ICon::iterative_consolidation(points, p5);
          };
          return context.empty() ? with_context(p4)
                                 : with_context(p4.point_is_context_map(Anchor_map{points.data(), &context}));
        };
        return o.noise_distance ? with_noise(p3.threshold_distance(*o.noise_distance)) : with_noise(p3);
      };
      auto with_reach = [&](const auto& p3) {
        return o.selection_radius ? with_selection(p3.selection_radius(*o.selection_radius)) : with_selection(p3);
      };
      return o.rim_reach ? with_reach(p2.rim_interpolation_reach(*o.rim_reach)) : with_reach(p2);
    };
    return o.spacing ? with_spacing(p1.target_spacing(*o.spacing)) : with_spacing(p1);
  };
  return o.radius ? with_radius(np.neighbor_radius(*o.radius)) : with_radius(np);
}

}  // namespace

int main(int argc, char** argv) {
  // Opt-in (index.md, "Memory"): this program owns its process. Measured on the bench's scans: 2%
  // faster at 200k points, 7% at 1M (benchmarks.md, session 17).
  ICon::set_huge_page_arrays(true);
  Options o;
  try {
    bool help = false;
    o = parse(argc, argv, help);
    if (help) {
      std::cout << usage_text;
      return 0;
    }
  } catch (const std::exception& e) {
    std::cerr << "consolidate: " << e.what() << "\n";
    return 2;
  }
  try {
    const std::string out_ext = extension_of(o.output);
    if (out_ext != "ply" && out_ext != "xyz" && out_ext != "pwn")
      throw Bad_arguments("OUTPUT must end in .ply, .xyz or .pwn, got '" + o.output + "'");
#ifdef CGAL_LINKED_WITH_TBB
    std::unique_ptr<tbb::global_control> threads;
    if (o.threads)
      threads =
          std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, std::size_t(*o.threads));
#endif
    std::vector<Point_with_normal> points;
    const auto maps = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
                          .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>());
    ICon::IO::read_points(o.input, std::back_inserter(points), maps);
    const std::vector<std::uint8_t> anchors =
        o.anchors.empty() ? std::vector<std::uint8_t>() : read_indices(o.anchors, points.size());
    const std::vector<std::uint8_t> context =
        o.context.empty() ? std::vector<std::uint8_t>() : read_indices(o.context, points.size(), "context");
    const bool progress_bar = !o.quiet && ::isatty(2);
    int last = -1;
    auto callback = [&](double f) {
      const int pct = int(f * 100.0);
      if (progress_bar && pct != last) {
        last = pct;
        std::fprintf(stderr, "\rconsolidating %3d%%", pct);
        if (pct >= 100) std::fprintf(stderr, "\n");
      }
      return true;
    };
    const ICon::Consolidation_report r =
        run(points, o, maps.callback(std::function<bool(double)>(callback)), anchors, context);
    ICon::IO::write_points(o.output, points, maps.use_binary_mode(!o.ascii));
    if (!o.report.empty()) write_text_atomically(o.report, json_report(o, r));
    if (!o.quiet)
      std::cout << "consolidate: " << r.input_points << " points in, " << r.removed_input_points << " removed, "
                << r.added_points << " added (" << r.rim_extension_points << " by the rim extension), "
                << r.output_points << " written to " << o.output << " (" << r.iterations.size() << " iterations, "
                << r.time_total << " s)\n";
    return 0;
  } catch (const Bad_arguments& e) {
    std::cerr << "consolidate: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "consolidate: " << e.what() << "\n";
    return 1;
  }
}
