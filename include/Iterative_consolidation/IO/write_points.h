// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Atomic point-set writers for PLY and XYZ/PWN files (DESIGN.md section 10): the file is written
// to a temporary file in the target's directory, flushed and checked, then renamed onto the target,
// so a failure never leaves a partial output file nor clobbers an existing one.
//
// The writers are our own (not CGAL::IO::write_PLY / write_XYZ) so that the ascii precision, the
// PLY property types (always double) and every stream check are under our control; the files they
// produce are read back by CGAL's readers (see read_points.h) bit exact.
#ifndef ICON_IO_WRITE_POINTS_H
#define ICON_IO_WRITE_POINTS_H

#include <Iterative_consolidation/config.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/named_parameters.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/IO/internal/file_extension.h>

#include <CGAL/Named_function_parameters.h>
#include <CGAL/Point_set_3.h>
#include <CGAL/boost/graph/named_params_helper.h>
#include <CGAL/property_map.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

namespace ICon {
namespace IO {
namespace internal {
namespace writer {

[[noreturn]] inline void fail(const std::string& path, const std::string& problem) {
  throw Io_error("ICon::IO::write_points: '" + path + "': " + problem);
}

/// A fresh name in `dir` for the temporary file: hidden, derived from the target's name, with a
/// random + counter suffix (several writers, threads or processes, may target the same directory).
inline std::filesystem::path temporary_name(const std::filesystem::path& dir,
                                            const std::filesystem::path& target_name) {
  static std::atomic<unsigned long long> counter{0};
  std::random_device rd;
  const unsigned long long salt =
      (static_cast<unsigned long long>(rd()) << 32) ^ static_cast<unsigned long long>(rd()) ^
      static_cast<unsigned long long>(std::chrono::steady_clock::now().time_since_epoch().count());
  for (int attempt = 0;; ++attempt) {
    std::ostringstream name;
    name << '.' << target_name.string() << ".icon-tmp-" << std::hex << salt << '-' << counter++;
    std::filesystem::path candidate = dir / name.str();
    std::error_code ec;
    if (!std::filesystem::exists(candidate, ec) || attempt > 100) return candidate;
  }
}

/// Writes `path` atomically: `body` writes into a stream on a temporary file in the same directory;
/// the stream is flushed and checked, closed and checked, then renamed onto `path`. On any failure
/// (including an exception thrown by `body`) the temporary file is removed and the existing target,
/// if any, is left untouched; the exception is an ICon::Io_error (exceptions from `body` that are
/// not are rethrown unchanged after the clean-up).
inline void write_atomically(const std::string& path, const std::function<void(std::ostream&)>& body) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  if (target.filename().empty() || target.filename() == "." || target.filename() == "..") fail(path, "not a file name");
  std::error_code ec;
  if (fs::is_directory(target, ec)) fail(path, "is a directory");
  fs::path dir = target.parent_path();
  if (dir.empty()) dir = ".";
  const fs::file_status dst = fs::status(dir, ec);
  if (!fs::exists(dst)) fail(path, "directory '" + dir.string() + "' does not exist");
  if (!fs::is_directory(dst)) fail(path, "'" + dir.string() + "' is not a directory");

  const fs::path tmp = temporary_name(dir, target.filename());
  auto remove_tmp = [&] {
    std::error_code ignored;
    fs::remove(tmp, ignored);
  };
  {
    std::ofstream os(tmp, std::ios::binary | std::ios::trunc);
    if (!os) {
      remove_tmp();
      fail(path, "cannot create a temporary file in '" + dir.string() + "' (" + std::strerror(errno) + ")");
    }
    try {
      body(os);
      os.flush();
      if (!os) fail(path, "write error (disk full?) while writing the temporary file");
      os.close();
      if (os.fail()) fail(path, "write error while closing the temporary file");
    } catch (...) {
      os.close();
      remove_tmp();
      throw;
    }
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    remove_tmp();
    fail(path, "cannot rename the temporary file onto the target (" + ec.message() + ")");
  }
}

/// Points and normals in doubles, gathered (and checked) before any file is created.
struct Raw_points {
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<double, 3>> normals;  ///< empty unless has_normals
  bool has_normals = false;
};

/// Appends `v` to `out`: the shortest string that reads back to the same double when
/// `precision <= 0`, else `%.<precision>g`.
inline void append_double(std::string& out, double v, int precision) {
  char buf[64];
  const auto r = precision <= 0 ? std::to_chars(buf, buf + sizeof(buf), v)
                                : std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::general, precision);
  out.append(buf, r.ptr);
}

inline void write_xyz(std::ostream& os, const Raw_points& raw, int precision) {
  std::string line;
  for (std::size_t i = 0; i < raw.points.size(); ++i) {
    line.clear();
    const auto& p = raw.points[i];
    append_double(line, p[0], precision);
    line += ' ';
    append_double(line, p[1], precision);
    line += ' ';
    append_double(line, p[2], precision);
    if (raw.has_normals) {
      const auto& n = raw.normals[i];
      line += ' ';
      append_double(line, n[0], precision);
      line += ' ';
      append_double(line, n[1], precision);
      line += ' ';
      append_double(line, n[2], precision);
    }
    line += '\n';
    os.write(line.data(), static_cast<std::streamsize>(line.size()));
    if (!os) return;  // checked by write_atomically
  }
}

inline bool host_is_little_endian() {
  const std::uint16_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

inline void write_ply(std::ostream& os, const Raw_points& raw, bool binary, int precision) {
  os << "ply\n"
     << "format " << (binary ? "binary_little_endian" : "ascii") << " 1.0\n"
     << "comment Written by Iterative_consolidation (ICon::IO::write_points)\n"
     << "element vertex " << raw.points.size() << '\n'
     << "property double x\nproperty double y\nproperty double z\n";
  if (raw.has_normals) os << "property double nx\nproperty double ny\nproperty double nz\n";
  os << "end_header\n";
  if (!binary) {
    write_xyz(os, raw, precision);  // the ascii body is the XYZ/PWN line format
    return;
  }
  const bool swap = !host_is_little_endian();
  const std::size_t per_point = raw.has_normals ? 6 : 3;
  std::vector<char> buf;
  constexpr std::size_t chunk_points = 4096;  // bytes are written in chunks of this many points
  buf.reserve(chunk_points * per_point * sizeof(double));
  auto put = [&](double v) {
    char b[sizeof(double)];
    std::memcpy(b, &v, sizeof(double));
    if (swap) std::reverse(b, b + sizeof(double));
    buf.insert(buf.end(), b, b + sizeof(double));
  };
  for (std::size_t i = 0; i < raw.points.size(); ++i) {
    for (double v : raw.points[i]) put(v);
    if (raw.has_normals)
      for (double v : raw.normals[i]) put(v);
    if ((i + 1) % chunk_points == 0 || i + 1 == raw.points.size()) {
      os.write(buf.data(), static_cast<std::streamsize>(buf.size()));
      buf.clear();
      if (!os) return;
    }
  }
}

/// Checks the data and the extension, then writes atomically.
inline void write_raw(const std::string& path, const Raw_points& raw, bool binary, int precision) {
  const std::string ext = lower_extension(path);
  if (ext != ".ply" && ext != ".xyz" && ext != ".pwn")
    fail(path,
         "unknown file extension '" + (ext.empty() ? std::string("(none)") : ext) + "' (expected .ply, .xyz or .pwn)");
  if (ext == ".pwn" && !raw.has_normals) fail(path, "a .pwn file needs normals: give a normal_map, or write .xyz");
  if (raw.points.empty()) throw Invalid_input("ICon::IO::write_points: '" + path + "': no points to write");
  for (std::size_t i = 0; i < raw.points.size(); ++i) {
    const auto& p = raw.points[i];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
      throw Invalid_input("ICon::IO::write_points: '" + path + "': point " + std::to_string(i) +
                          " has a non-finite coordinate");
    if (raw.has_normals) {
      const auto& n = raw.normals[i];
      if (!std::isfinite(n[0]) || !std::isfinite(n[1]) || !std::isfinite(n[2]))
        throw Invalid_input("ICon::IO::write_points: '" + path + "': point " + std::to_string(i) +
                            " has a non-finite normal");
    }
  }
  if (ext == ".ply")
    write_atomically(path, [&](std::ostream& os) { write_ply(os, raw, binary, precision); });
  else
    write_atomically(path, [&](std::ostream& os) { write_xyz(os, raw, precision); });
}

/// The default of `stream_precision`: 0 means the shortest round-trip representation.
constexpr int shortest_round_trip = 0;

template <typename NamedParameters>
void read_write_options(const NamedParameters& np, bool& binary, int& precision) {
  using CGAL::parameters::choose_parameter;
  using CGAL::parameters::get_parameter;
  binary = choose_parameter(get_parameter(np, CGAL::internal_np::use_binary_mode), true);
  precision = choose_parameter(get_parameter(np, CGAL::internal_np::stream_precision), shortest_round_trip);
  if (precision > 17) precision = 17;  // more digits than max_digits10 add nothing
}

}  // namespace writer
}  // namespace internal

/// \ingroup PkgIconIO
/// \brief Writes the points of `points` (and their normals when `normal_map` is given) to `path`,
/// atomically, the format chosen by the extension (case-insensitive):
/// - `.ply`: binary little endian by default, ascii with `use_binary_mode(false)`; `element vertex`
///   with `double` properties `x y z` and, with normals, `nx ny nz`.
/// - `.xyz`: one point per line, `x y z`, or `x y z nx ny nz` with normals.
/// - `.pwn`: as `.xyz` with normals; requires `normal_map`.
///
/// Ascii numbers are written with full double precision, so that `read_points` gives back the same
/// bits. Atomicity: the data are written to a hidden temporary file in the target's directory, the
/// stream is flushed and checked, then the file is renamed onto `path` (`std::filesystem::rename`,
/// POSIX `rename`: atomic on the same file system). On failure the temporary file is removed and an
/// existing file at `path` is left as it was. (No `fsync`: atomic with respect to other processes
/// and to failures of this one, not to a power loss.)
///
/// \tparam PointRange a range of objects from which `point_map` (and `normal_map`) read.
/// \param path the file to write.
/// \param points the points, written in range order.
/// \param np optional named parameters:
///   - `point_map`: a `ReadablePropertyMap` from the range's value type to a point type;
///     default: `CGAL::Identity_property_map` (the range holds points).
///   - `normal_map`: a `ReadablePropertyMap` from the value type to `geom_traits::Vector_3`;
///     default: none, and then no normals are written.
///   - `geom_traits`: the kernel; default: deduced from the point type with `CGAL::Kernel_traits`.
///   - `use_binary_mode`: `true` for binary PLY, `false` for ascii PLY; default `true`. Read for
///     `.ply` only (XYZ and PWN are always ascii).
///   - `stream_precision`: the number of significant digits of ascii numbers (ascii PLY, XYZ, PWN);
///     default: the shortest representation that reads back to the same double (at most 17 digits,
///     `std::numeric_limits<double>::max_digits10`); values above 17 are treated as 17. A value below
///     17 loses the bit-exact round trip.
/// \throws ICon::Io_error when the extension is not `.ply`, `.xyz` or `.pwn`; when writing `.pwn`
///   without `normal_map`; when `path` is a directory, its directory does not exist or is not a
///   directory, the temporary file cannot be created or written (disk full, permissions), or the
///   rename fails.
/// \throws ICon::Invalid_input when `points` is empty, or a coordinate or normal is NaN or infinite
///   (the message names the point): the reader would reject such a file. Nothing is created.
template <typename PointRange, typename NamedParameters = parameters::Default_named_parameters>
void write_points(const std::string& path, const PointRange& points,
                  const NamedParameters& np = parameters::default_values()) {
  using Helper = CGAL::Point_set_processing_3_np_helper<PointRange, NamedParameters>;
  const auto point_map = Helper::get_const_point_map(points, np);
  const auto normal_map = Helper::get_normal_map(points, np);
  bool binary;
  int precision;
  internal::writer::read_write_options(np, binary, precision);

  internal::writer::Raw_points raw;
  raw.has_normals = ICon::internal::normal_map_given<NamedParameters>();
  for (const auto& e : points) {
    const auto& p = get(point_map, e);
    raw.points.push_back({CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z())});
    if constexpr (ICon::internal::normal_map_given<NamedParameters>()) {
      const auto& n = get(normal_map, e);
      raw.normals.push_back({CGAL::to_double(n.x()), CGAL::to_double(n.y()), CGAL::to_double(n.z())});
    }
  }
  internal::writer::write_raw(path, raw, binary, precision);
}

/// \ingroup PkgIconIO
/// \brief Writes a `CGAL::Point_set_3` to `path` (same formats, atomicity and exceptions as the
/// property-map form), with its normals exactly when `point_set.has_normal_map()`. Removed (garbage)
/// points are not written. Other properties are not written.
/// \param np optional named parameters: `use_binary_mode` (default `true`, `.ply` only) and
///   `stream_precision` (default: shortest round-trip), as in the property-map form; `point_map` and
///   `normal_map` are not read (the point set's own maps are used).
/// \throws ICon::Io_error, ICon::Invalid_input as the property-map form (`.pwn` needs a normal map).
template <typename Point, typename Vector, typename NamedParameters = parameters::Default_named_parameters>
void write_points(const std::string& path, const CGAL::Point_set_3<Point, Vector>& point_set,
                  const NamedParameters& np = parameters::default_values()) {
  bool binary;
  int precision;
  internal::writer::read_write_options(np, binary, precision);
  internal::writer::Raw_points raw;
  raw.has_normals = point_set.has_normal_map();
  raw.points.reserve(point_set.size());
  for (auto it = point_set.begin(); it != point_set.end(); ++it) {
    const Point& p = point_set.point(*it);
    raw.points.push_back({CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z())});
    if (raw.has_normals) {
      const Vector& n = point_set.normal(*it);
      raw.normals.push_back({CGAL::to_double(n.x()), CGAL::to_double(n.y()), CGAL::to_double(n.z())});
    }
  }
  internal::writer::write_raw(path, raw, binary, precision);
}

}  // namespace IO
}  // namespace ICon

#endif  // ICON_IO_WRITE_POINTS_H
