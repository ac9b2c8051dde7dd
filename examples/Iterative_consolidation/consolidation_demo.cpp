// The main job of the README: a simulated scan of one of CGAL's meshes (occlusion holes, grazing
// dropout, depth noise, outliers) is consolidated with what the package implements, and the
// result is measured against the mesh: holes (completeness), outliers, uniformity, accuracy,
// normals, time.
//
// Usage: consolidation_demo [--mesh NAME] [--views N] [--noise F] [--outliers F]
//                           [--particles PERCENT] [--seed S] [--output-dir DIR]
//   NAME: a mesh of CGAL's data set (cow, bear, triceratops, homer, elk, knot1, diplodocus,
//   fandisk; default cow); a torus is used when the data set is not installed.
#include <iterative_consolidation.h>
#include <Iterative_consolidation/IO/write_points.h>
#include <Iterative_consolidation/estimate_pca_normals.h>
#include <Iterative_consolidation/orient_normals.h>
#include <Iterative_consolidation/iterative_consolidation.h>

#include <support/metrics.h>
#include <support/scanner.h>

#include <CGAL/property_map.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <cstdlib>
#include <iostream>
#include <iterator>
#include <optional>
#include <thread>
#include <string>
#include <vector>

namespace {

using ICon_test::Point_3;
using ICon_test::Point_with_normal;
using ICon_test::Vector_3;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Options {
  std::string mesh = "cow";
  int views = 4;
  double noise = 0.0025;   // depth noise, fraction of the bounding-box diagonal
  double outliers = 0.02;  // uniform outliers, fraction of the scanned points
  double particles = 5.0;  // percentage of the scan drawn as initial particles (the driver's default)
  unsigned seed = 1;
  std::string output_dir = ".";
};

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "consolidation_demo: " << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--mesh")
      o.mesh = value();
    else if (a == "--views")
      o.views = std::stoi(value());
    else if (a == "--noise")
      o.noise = std::stod(value());
    else if (a == "--outliers")
      o.outliers = std::stod(value());
    else if (a == "--particles")
      o.particles = std::stod(value());
    else if (a == "--seed")
      o.seed = unsigned(std::stoul(value()));
    else if (a == "--output-dir")
      o.output_dir = value();
    else {
      std::cerr << "consolidation_demo: unknown option " << a << "\n";
      std::exit(2);
    }
  }
  return o;
}

// Uniformity of the points within 1% of the diagonal from the mesh: a few far outliers would
// otherwise dominate the coefficient of variation.
template <typename Range>
ICon_test::Uniformity inlier_uniformity(const Range& cloud, const ICon_test::Mesh_reference& reference) {
  std::vector<Point_3> pts;
  for (const auto& p : cloud) pts.push_back(p.first);
  const std::vector<double> d = ICon_test::distances_to(reference, pts);
  const double tau = 0.01 * ICon_test::bbox_diagonal(reference);
  std::vector<Point_3> inliers;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (d[i] <= tau) inliers.push_back(pts[i]);
  return ICon_test::uniformity(inliers);
}

void print_row(const char* name, double scan, double result, const char* fmt) {
  char a[32], b[32];
  std::snprintf(a, sizeof a, fmt, scan);
  std::snprintf(b, sizeof b, fmt, result);
  std::printf("  %-34s %14s %14s\n", name, a, b);
}

}  // namespace

static int run_demo(const Options& opt) {
  std::filesystem::create_directories(opt.output_dir);

  // ---- ground truth and scan
  std::optional<ICon_test::Surface_mesh> mesh = ICon_test::load_development_mesh(opt.mesh);
  std::string mesh_name = opt.mesh;
  if (!mesh) {
    std::cout << "CGAL's data set (libcgal-demo) not found: scanning an analytic torus instead\n";
    mesh = ICon_test::make_torus_mesh();
    mesh_name = "torus";
  }
  ICon_test::Scanner_options so;
  so.n_viewpoints = opt.views;
  so.grid_resolution = 200;
  so.depth_noise = opt.noise;
  so.outlier_fraction = opt.outliers;
  so.n_clusters = 3;
  so.cluster_size = 30;
  so.seed = opt.seed;
  const ICon_test::Scan scan = ICon_test::scan(*mesh, so);
  std::vector<Point_with_normal> points;
  for (std::size_t i = 0; i < scan.points.size(); ++i) points.emplace_back(scan.points[i], Vector_3(0, 0, 0));
  const ICon_test::Mesh_reference reference(*mesh);

  const auto point_map = CGAL::First_of_pair_property_map<Point_with_normal>();
  const auto normal_map = CGAL::Second_of_pair_property_map<Point_with_normal>();
  const auto maps = ICon::parameters::point_map(point_map).normal_map(normal_map);
  std::cout << "Scan of '" << mesh_name << "': " << scan.points.size() << " points from " << opt.views
            << " viewpoints (" << scan.n_inliers << " on the surface, " << scan.points.size() - scan.n_inliers
            << " outliers), depth noise " << 100 * opt.noise << "% of the diagonal\n";
  ICon::IO::write_points(opt.output_dir + "/" + mesh_name + "_scan.ply", points,
                         ICon::parameters::point_map(point_map));

  // ---- normals: PCA, then a consistent outward orientation (priority propagation: the
  // driver's own choice when it estimates normals, more robust than the MST on thin parts)
  auto t0 = Clock::now();
  ICon::estimate_pca_normals(points, 18, maps);
  ICon::orient_normals(points, 18, maps.orientation_policy(ICon::Orientation_policy::PRIORITY_PROPAGATION));
  const double t_normals = seconds_since(t0);
  // the scan's own normals, for the "before" column
  const ICon_test::Cloud_report before = ICon_test::evaluate(points, reference);

  // ---- the iterative consolidation (Algorithm 1): OAWLOP, mean-shift outlier removal, APSS
  // repulsion, up-sampling, sample-noise removal, selection, iterated on the newly filled regions
  t0 = Clock::now();
  std::vector<Point_with_normal> consolidated = points;
  const ICon::Consolidation_report report =
      ICon::iterative_consolidation(consolidated, maps.select_percentage(opt.particles).random_seed(opt.seed));
  const double t_consolidation = seconds_since(t0);
  const std::vector<Point_with_normal>& particles = consolidated;
  const ICon_test::Cloud_report after = ICon_test::evaluate(particles, reference);
  const std::string out = opt.output_dir + "/" + mesh_name + "_consolidated.ply";
  ICon::IO::write_points(out, particles, maps);

  // ---- what changed
  std::printf("\n  %-34s %14s %14s\n", "", "scan", "consolidated");
  print_row("points", double(before.n_points), double(after.n_points), "%.0f");
  print_row("holes: mesh area not covered, 1%", 100 * (1 - before.completeness.at_one_percent),
            100 * (1 - after.completeness.at_one_percent), "%.2f %%");
  print_row("holes: mesh area not covered, 0.5%", 100 * (1 - before.completeness.at_half_percent),
            100 * (1 - after.completeness.at_half_percent), "%.2f %%");
  print_row("outliers (> 1% of diagonal)", 100 * before.outlier_fraction, 100 * after.outlier_fraction, "%.2f %%");
  print_row("distance to mesh, mean (% diag)", 100 * before.accuracy.mean, 100 * after.accuracy.mean, "%.3f");
  print_row("distance to mesh, p95 (% diag)", 100 * before.accuracy.p95, 100 * after.accuracy.p95, "%.3f");
  const ICon_test::Uniformity u_before = inlier_uniformity(points, reference);
  const ICon_test::Uniformity u_after = inlier_uniformity(particles, reference);
  print_row("uniformity: CV of NN distance (*)", u_before.cv, u_after.cv, "%.3f");
  print_row("mean NN spacing (% diag) (*)", 100 * u_before.mean_spacing / before.diagonal,
            100 * u_after.mean_spacing / after.diagonal, "%.3f");
  print_row("normal error, mean (degrees)", before.normals.mean_unoriented_degrees,
            after.normals.mean_unoriented_degrees, "%.2f");
  print_row("normals oriented outward", 100 * before.normals.orientation_consistency,
            100 * after.normals.orientation_consistency, "%.2f %%");
  std::printf("  (*) on the points within 1%% of the diagonal from the mesh\n");
  std::printf("\n  time: normals %.2f s, iterative consolidation %.2f s (%u threads max)\n", t_normals, t_consolidation,
              std::thread::hardware_concurrency());
  std::printf(
      "  %zu iterations: %zu input points removed (%zu as noise, %zu in small components; %zu more taken as noise "
      "were given back as thin parts' tips), %zu points added\n",
      report.iterations.size(), report.removed_input_points,
      report.removed_input_points - report.removed_component_points, report.removed_component_points,
      report.restored_noise_points, report.added_points);
  for (std::size_t i = 0; i < report.iterations.size(); ++i) {
    const ICon::Consolidation_iteration& it = report.iterations[i];
    std::printf(
        "    iteration %zu: %zu alive + %zu static particles (%zu outliers removed; %zu not up-sampled: too few "
        "scan points nearby), %zu up-sampled, %zu selected (%zu more had no surface of the scan under them), %.2f s\n",
        i, it.alive_particles, it.static_particles, it.removed_particles, it.unsupported_particles, it.upsampled_points,
        it.selected_points, it.unsupported_points, it.time_total);
  }
  std::printf(
      "    after the loop: %zu points added by the rim extension (%zu interpolated across holes, %zu in pockets), "
      "%.2f s\n",
      report.rim_extension_points, report.rim_interpolated_points, report.rim_pocket_points, report.time_rim_extension);
  std::printf(
      "    then: %zu points added by the densification of the sparse regions, %zu by the extension of their rims, "
      "%.2f s\n",
      report.densified_points, report.densified_rim_points, report.time_densification);
  std::printf("    last: %zu points added by the closure of %zu remaining holes, %.2f s\n", report.closed_hole_points,
              report.closed_holes, report.time_hole_closure);
  std::printf("  wrote %s\n", out.c_str());
  // One line the test suite checks (examples/Iterative_consolidation/CMakeLists.txt).
  std::printf("\n  consolidation check: completeness %s, outliers %s\n",
              after.completeness.at_one_percent > before.completeness.at_one_percent ? "higher" : "NOT higher",
              after.outlier_fraction < before.outlier_fraction ? "fewer" : "NOT fewer");
  return 0;
}

int main(int argc, char** argv) {
  ICon::set_huge_page_arrays(true);  // opt-in (index.md, "Memory"): this program owns its process
  const Options opt = parse(argc, argv);
  try {
    return run_demo(opt);
  } catch (const std::exception& e) {  // an unwritable output directory, a failed read
    std::fprintf(stderr, "consolidation_demo: %s\n", e.what());
    return 1;
  }
}
