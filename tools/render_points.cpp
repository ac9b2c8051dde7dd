// Renders point sets to a PNG for the manual: orthographic view, z-buffered splats sized from each
// set's spacing, Lambert shading from the normals. Points whose normal faces away from the viewer
// are culled, except with --show-back, which draws them red (orientation errors then show).
// Several inputs are drawn side by side, each in its own panel, at one common scale.
//
// Usage: render_points OUT.png [--view x y z] [--up x y z] [--clip x0 x1 y0 y1 z0 z1] [--stretch F] [--dots] [--size W] [--splat R] [--show-back] IN1.ply [IN2.ply ...]
#include <Iterative_consolidation/IO/read_points.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/compute_average_spacing.h>
#include <CGAL/property_map.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Pwn = std::pair<K::Point_3, K::Vector_3>;

void put_be32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(std::uint8_t(v >> s));
}

void chunk(std::vector<std::uint8_t>& png, const char* type, const std::vector<std::uint8_t>& data) {
  put_be32(png, std::uint32_t(data.size()));
  std::vector<std::uint8_t> body(type, type + 4);
  body.insert(body.end(), data.begin(), data.end());
  png.insert(png.end(), body.begin(), body.end());
  put_be32(png, std::uint32_t(::crc32(0L, body.data(), uInt(body.size()))));
}

// PNG through zlib's deflate.
bool write_png(const std::string& path, int w, int h, const std::vector<std::uint8_t>& rgb) {
  std::vector<std::uint8_t> raw;
  for (int y = 0; y < h; ++y) {
    raw.push_back(0);  // filter type "none" for every row
    raw.insert(raw.end(), rgb.begin() + std::size_t(y) * w * 3, rgb.begin() + std::size_t(y + 1) * w * 3);
  }
  uLongf zsize = compressBound(uLong(raw.size()));
  std::vector<std::uint8_t> z(zsize);
  if (compress2(z.data(), &zsize, raw.data(), uLong(raw.size()), 9) != Z_OK) return false;
  z.resize(zsize);
  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  std::vector<std::uint8_t> ihdr;
  put_be32(ihdr, std::uint32_t(w));
  put_be32(ihdr, std::uint32_t(h));
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});
  chunk(png, "IHDR", ihdr);
  chunk(png, "IDAT", z);
  chunk(png, "IEND", {});
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(png.data()), std::streamsize(png.size()));
  return bool(f);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: render_points OUT.png [--view x y z] [--up x y z] [--clip x0 x1 y0 y1 z0 z1] [--stretch F] "
                 "[--dots] [--size W] [--splat R] [--show-back] IN.ply...\n";
    return 2;
  }
  const std::string out = argv[1];
  Eigen::Vector3d view(1, 0.4, 0.6);
  Eigen::Vector3d world_up = Eigen::Vector3d::UnitZ();
  // Only points inside this box are drawn (a slab of a large set, for close-ups).
  Eigen::Vector3d clip_lo = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  Eigen::Vector3d clip_hi = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  int size = 480;
  double splat = 1.2;  // minimum splat radius in pixels
  bool show_back = false;
  double stretch = 1.0;  // vertical exaggeration of the image (thin features seen edge-on)
  bool dots = false;     // scatter-plot mode: fixed splat radius, flat colour, nothing culled
  std::vector<std::vector<Pwn>> sets;
  std::vector<bool> has_normals;
  try {
    for (int i = 2; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "--view" && i + 3 < argc) {
        view = {std::stod(argv[i + 1]), std::stod(argv[i + 2]), std::stod(argv[i + 3])};
        i += 3;
      } else if (a == "--up" && i + 3 < argc) {
        world_up = {std::stod(argv[i + 1]), std::stod(argv[i + 2]), std::stod(argv[i + 3])};
        i += 3;
      } else if (a == "--clip" && i + 6 < argc) {
        for (int c = 0; c < 3; ++c) {
          clip_lo[c] = std::stod(argv[i + 1 + 2 * c]);
          clip_hi[c] = std::stod(argv[i + 2 + 2 * c]);
        }
        i += 6;
      } else if (a == "--size" && i + 1 < argc)
        size = std::stoi(argv[++i]);
      else if (a == "--splat" && i + 1 < argc)
        splat = std::stod(argv[++i]);
      else if (a == "--show-back")
        show_back = true;
      else if (a == "--stretch" && i + 1 < argc)
        stretch = std::stod(argv[++i]);
      else if (a == "--dots")
        dots = true;
      else {
        sets.emplace_back();
        has_normals.push_back(ICon::IO::read_points(a, std::back_inserter(sets.back()),
                                                    CGAL::parameters::point_map(CGAL::First_of_pair_property_map<Pwn>())
                                                        .normal_map(CGAL::Second_of_pair_property_map<Pwn>())));
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "render_points: " << e.what() << '\n';
    return 1;
  }
  for (auto& s : sets)
    s.erase(std::remove_if(s.begin(), s.end(),
                           [&](const Pwn& p) {
                             const Eigen::Vector3d q(p.first.x(), p.first.y(), p.first.z());
                             return !((q.array() >= clip_lo.array()).all() && (q.array() <= clip_hi.array()).all());
                           }),
            s.end());
  // Camera frame: looking along -view, up is world_up projected on the image plane.
  const Eigen::Vector3d d = view.normalized();
  Eigen::Vector3d up = world_up - world_up.dot(d) * d;
  if (up.norm() < 1e-6) up = Eigen::Vector3d::UnitY();
  up.normalize();
  const Eigen::Vector3d right = up.cross(d);
  // One scale for all panels: the largest projected extent.
  double extent = 0;
  std::vector<Eigen::Vector2d> centres;
  for (const auto& s : sets) {
    Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
    for (const Pwn& p : s) {
      const Eigen::Vector3d q(p.first.x(), p.first.y(), p.first.z());
      const Eigen::Vector2d uv(q.dot(right), stretch * q.dot(up));
      lo = lo.cwiseMin(uv);
      hi = hi.cwiseMax(uv);
    }
    extent = std::max(extent, (hi - lo).maxCoeff());
    // every panel is centred like the first, so that the sets are compared in place
    centres.push_back(centres.empty() ? Eigen::Vector2d(0.5 * (lo + hi)) : centres.front());
  }
  const int w = size * int(sets.size()), h = size;
  std::vector<std::uint8_t> rgb(std::size_t(w) * h * 3, 255);
  std::vector<double> depth(std::size_t(w) * h, -std::numeric_limits<double>::infinity());
  const double scale = 0.92 * size / extent;
  const Eigen::Vector3d light = (d + 0.5 * up + 0.3 * right).normalized();
  for (std::size_t k = 0; k < sets.size(); ++k) {
    // Splats cover the gaps of the set's own sampling, so sparse sets render as surfaces too.
    const double spacing = !dots && sets[k].size() > 7
                               ? CGAL::compute_average_spacing<CGAL::Sequential_tag>(
                                     sets[k], 6, CGAL::parameters::point_map(CGAL::First_of_pair_property_map<Pwn>()))
                               : 0.0;
    const double radius = std::max(splat, 0.6 * spacing * scale);
    for (const Pwn& p : sets[k]) {
      const Eigen::Vector3d q(p.first.x(), p.first.y(), p.first.z());
      const Eigen::Vector3d n(p.second.x(), p.second.y(), p.second.z());
      const double px = size * (k + 0.5) + (q.dot(right) - centres[k].x()) * scale;
      const double py = 0.5 * size - (stretch * q.dot(up) - centres[k].y()) * scale;
      const double z = q.dot(d);
      std::array<double, 3> colour = {0.55, 0.6, 0.7};
      if (has_normals[k] && n.norm() > 0 && !dots) {
        const Eigen::Vector3d nn = n.normalized();
        if (nn.dot(d) < 0 && !show_back) continue;
        const double shade = 0.25 + 0.75 * std::abs(nn.dot(light));
        colour = nn.dot(d) >= 0 ? std::array<double, 3>{0.75 * shade, 0.8 * shade, 0.9 * shade}
                                : std::array<double, 3>{0.95 * shade, 0.25 * shade, 0.2 * shade};
      }
      const int r = int(std::ceil(radius));
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          if (dx * dx + dy * dy > radius * radius) continue;
          const int x = int(px) + dx, y = int(py) + dy;
          if (x < int(size * k) || x >= int(size * (k + 1)) || y < 0 || y >= h) continue;
          const std::size_t idx = std::size_t(y) * w + x;
          if (z <= depth[idx]) continue;
          depth[idx] = z;
          for (int c = 0; c < 3; ++c) rgb[idx * 3 + c] = std::uint8_t(255 * std::clamp(colour[c], 0.0, 1.0));
        }
    }
  }
  if (!write_png(out, w, h, rgb)) {
    std::cerr << "render_points: cannot write " << out << '\n';
    return 1;
  }
  std::cout << "wrote " << out << " (" << w << "x" << h << ")\n";
  return 0;
}
