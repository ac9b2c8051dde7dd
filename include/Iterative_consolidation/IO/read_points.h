// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Strict point-set readers for XYZ, PWN, OFF and PLY files (DESIGN.md section 10).
//
// How each format is read:
//  - XYZ / PWN: by our own line-based parser (std::from_chars, correctly rounded, so a file written
//    by ICon::IO::write_points reads back bit exact). CGAL::IO::read_XYZ is not used because it is
//    lenient in ways a command-line tool must not be: "1 2 3 abc" is read as a point, a line with 4
//    or 5 numbers is accepted, any single number on line 1 is skipped, and NaN is not reported.
//  - OFF (OFF, NOFF, COFF, CNOFF, STOFF, 4OFF, nOFF with n = 3, and "OFF BINARY": every variant
//    CGAL's File_scanner_OFF understands): by CGAL::IO::read_OFF into a polygon soup (faces are read
//    to validate the file, then dropped), plus our header and trailing-content checks.
//  - PLY (ascii, binary little and big endian): our own header validation, then
//    CGAL::IO::read_PLY for the body, then our count and trailing-content checks.
#ifndef ICON_IO_READ_POINTS_H
#define ICON_IO_READ_POINTS_H

#include <Iterative_consolidation/config.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/named_parameters.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/IO/internal/file_extension.h>

#include <CGAL/IO/OFF.h>
#include <CGAL/IO/read_ply_points.h>
#include <CGAL/Named_function_parameters.h>
#include <CGAL/Origin.h>
#include <CGAL/Point_set_3.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/boost/graph/named_params_helper.h>
// CGAL 6.0 moved is_iterator.h to type_traits/; the old path is CGAL 5.x's.
#if __has_include(<CGAL/type_traits/is_iterator.h>)
#include <CGAL/type_traits/is_iterator.h>
#else
#include <CGAL/is_iterator.h>
#endif
#include <CGAL/property_map.h>
#include <CGAL/value_type_traits.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <system_error>
#include <type_traits>
#include <utility>
#include <vector>

namespace ICon {
namespace IO {
namespace internal {
namespace reader {

/// The file's content in doubles, before anything is written to the caller's destination.
struct Raw_points {
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<double, 3>> normals;  ///< empty unless has_normals
  bool has_normals = false;
};

[[noreturn]] inline void fail(const std::string& path, const std::string& problem) {
  throw Io_error("ICon::IO::read_points: '" + path + "': " + problem);
}

/// A token quoted for an error message, cut to a readable length.
inline std::string quote(const std::string& token) {
  constexpr std::size_t max_shown = 40;  // long garbage lines are cut in messages
  if (token.size() <= max_shown) return "'" + token + "'";
  return "'" + token.substr(0, max_shown) + "...'";
}

/// Missing file, directory, unreadable file, empty file: all checked before any parsing.
inline void check_regular_nonempty_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) fail(path, "no such file");
  if (fs::is_directory(st)) fail(path, "is a directory, not a file");
  std::ifstream probe(path, std::ios::binary);
  if (!probe) fail(path, "cannot be opened for reading");
  if (probe.peek() == std::ifstream::traits_type::eof()) fail(path, "file is empty");
}

/// Parses a whole token as a double (an optional leading '+' is accepted). Accepts "nan"/"inf" so
/// that the caller can report them as non-finite values rather than as garbage.
inline bool parse_double(const char* first, const char* last, double& value) {
  if (first != last && *first == '+' && last - first > 1 && first[1] != '-' && first[1] != '+') ++first;
  const auto res = std::from_chars(first, last, value, std::chars_format::general);
  if (res.ec == std::errc::result_out_of_range) {
    // from_chars reports overflow (and may report underflow); classify by magnitude via strtod.
    const std::string s(first, last);
    value = std::strtod(s.c_str(), nullptr);
    return res.ptr == last;
  }
  return res.ec == std::errc() && res.ptr == last;
}

inline void check_finite(const Raw_points& raw, const std::string& path) {
  for (std::size_t i = 0; i < raw.points.size(); ++i) {
    const auto& p = raw.points[i];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
      fail(path, "point " + std::to_string(i) + " has a non-finite coordinate (NaN or infinity)");
    if (raw.has_normals) {
      const auto& n = raw.normals[i];
      if (!std::isfinite(n[0]) || !std::isfinite(n[1]) || !std::isfinite(n[2]))
        fail(path, "point " + std::to_string(i) + " has a non-finite normal (NaN or infinity)");
    }
  }
}

inline bool is_blank(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

/// XYZ / PWN: every non-blank line that does not start with '#' must be exactly 3 (position) or
/// 6 (position + normal) numbers, the same count on every line; the first data line may instead be
/// a single non-negative integer, the number of points (as CGAL's reader allows), which must then
/// match. `require_normals` (PWN) rejects 3-column files.
inline Raw_points read_xyz(const std::string& path, bool require_normals) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot be opened for reading");
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) fail(path, "read error");

  Raw_points raw;
  int columns = 0;                // 3 or 6 once the first point is seen
  long long declared_count = -1;  // from an optional count line
  bool seen_data_line = false;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  const std::size_t n = data.size();
  std::array<double, 7> v{};
  while (pos < n) {
    std::size_t eol = data.find('\n', pos);
    if (eol == std::string::npos) eol = n;
    ++line_no;
    const char* p = data.data() + pos;
    const char* e = data.data() + eol;
    pos = eol + 1;
    while (p < e && is_blank(*p)) ++p;
    if (p == e || *p == '#') continue;

    int count = 0;
    const char* first_tok = p;
    const char* first_tok_end = p;
    while (p < e) {
      const char* t = p;
      while (p < e && !is_blank(*p)) ++p;
      if (count == 0) first_tok_end = p;
      if (count >= 7) {
        ++count;
        break;
      }
      if (!parse_double(t, p, v[count]))
        fail(path, "line " + std::to_string(line_no) + ": " + quote(std::string(t, p)) + " is not a number");
      ++count;
      while (p < e && is_blank(*p)) ++p;
    }
    if (count == 1 && !seen_data_line) {
      // optional point count on the first data line
      long long c = -1;
      const auto r = std::from_chars(first_tok, first_tok_end, c);
      if (r.ec != std::errc() || r.ptr != first_tok_end || c < 0)
        fail(path, "line " + std::to_string(line_no) + ": a single value " +
                       quote(std::string(first_tok, first_tok_end)) + " is neither a point nor a point count");
      declared_count = c;
      seen_data_line = true;
      continue;
    }
    seen_data_line = true;
    if (count != 3 && count != 6)
      fail(path, "line " + std::to_string(line_no) + ": expected 3 numbers (x y z) or 6 (x y z nx ny nz), found " +
                     (count > 7 ? std::string("more than 7") : std::to_string(count)));
    if (columns == 0) {
      columns = count;
      if (require_normals && columns != 6)
        fail(path,
             "line " + std::to_string(line_no) + ": a .pwn file needs 6 numbers per line (x y z nx ny nz), found 3");
      raw.has_normals = (columns == 6);
    } else if (count != columns) {
      fail(path, "line " + std::to_string(line_no) + ": " + std::to_string(count) +
                     " numbers, but earlier lines have " + std::to_string(columns));
    }
    const std::size_t idx = raw.points.size();
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
      fail(path, "point " + std::to_string(idx) + " (line " + std::to_string(line_no) +
                     ") has a non-finite coordinate (NaN or infinity)");
    raw.points.push_back({v[0], v[1], v[2]});
    if (columns == 6) {
      if (!std::isfinite(v[3]) || !std::isfinite(v[4]) || !std::isfinite(v[5]))
        fail(path, "point " + std::to_string(idx) + " (line " + std::to_string(line_no) +
                       ") has a non-finite normal (NaN or infinity)");
      raw.normals.push_back({v[3], v[4], v[5]});
    }
  }
  if (raw.points.empty()) fail(path, "contains no points");
  if (declared_count >= 0 && static_cast<std::size_t>(declared_count) != raw.points.size())
    fail(path, "the first line declares " + std::to_string(declared_count) + " points but " +
                   std::to_string(raw.points.size()) + " are present");
  return raw;
}

/// Skips whitespace (and, if `comments`, '#' comment lines); true when nothing else is left.
inline bool only_blank_or_comments_left(std::istream& is, bool comments = true) {
  is.clear();
  for (;;) {
    const int c = is.get();
    if (c == std::istream::traits_type::eof()) return true;
    if (comments && c == '#') {
      std::string rest;
      std::getline(is, rest);
      continue;
    }
    if (!std::isspace(static_cast<unsigned char>(c))) return false;
  }
}

/// OFF family through CGAL::IO::read_OFF (polygon soup), with the header keyword checked first and
/// (for ascii files) nothing but whitespace or comments allowed after the declared faces.
inline Raw_points read_off(const std::string& path) {
  using K = CGAL::Simple_cartesian<double>;
  bool binary = false;
  std::size_t declared_vertices = 0;
  // The whole file is read into memory: CGAL's OFF reader checks `is.good()` after each vertex, so
  // a valid vertices-only file whose last line has no newline would fail at the end-of-file bit;
  // a newline is appended to make such files read.
  std::string data;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) fail(path, "cannot be opened for reading");
    data.assign((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) fail(path, "read error");
    if (!data.empty() && data.back() != '\n') data += '\n';
  }
  {
    std::istringstream hs(data);
    std::string line;
    bool found = false;
    while (std::getline(hs, line)) {
      std::istringstream ls(line);
      std::string kw;
      if (!(ls >> kw) || kw[0] == '#') continue;
      // [ST][C][N][4][n]OFF, as in CGAL's File_header_OFF
      if (kw.size() < 3 || kw.compare(kw.size() - 3, 3, "OFF") != 0)
        fail(path, "not an OFF file (first keyword " + quote(kw) + ", expected OFF, NOFF, COFF, ...)");
      std::string next;
      if (ls >> next) {
        if (next == "BINARY")
          binary = true;
        else {
          // counts on the header line
          long long nv = -1;
          const auto r = std::from_chars(next.data(), next.data() + next.size(), nv);
          if (r.ec == std::errc() && nv >= 0) declared_vertices = static_cast<std::size_t>(nv);
        }
      }
      found = true;
      if (!binary && declared_vertices == 0) {
        while (std::getline(hs, line)) {
          std::istringstream cs(line);
          std::string tok;
          if (!(cs >> tok) || tok[0] == '#') continue;
          long long nv = -1;
          const auto r = std::from_chars(tok.data(), tok.data() + tok.size(), nv);
          if (r.ec != std::errc() || r.ptr != tok.data() + tok.size() || nv < 0)
            fail(path, "malformed OFF header: expected the vertex count, found " + quote(tok));
          declared_vertices = static_cast<std::size_t>(nv);
          break;
        }
      }
      break;
    }
    if (!found) fail(path, "contains no OFF header");
  }

  std::vector<K::Point_3> points;
  std::vector<std::vector<std::size_t>> faces;
  std::vector<K::Vector_3> normals;
  std::istringstream is(std::move(data));
  const bool ok = CGAL::IO::read_OFF(
      is, points, faces, CGAL::parameters::vertex_normal_output_iterator(std::back_inserter(normals)).verbose(false));
  if (!ok)
    fail(path,
         "malformed OFF: fewer vertices or faces than the header declares, or a value that is "
         "not a number (CGAL::IO::read_OFF failed" +
             (declared_vertices ? ", header declares " + std::to_string(declared_vertices) + " vertices"
                                : std::string()) +
             ")");
  if (!binary && !only_blank_or_comments_left(is))
    fail(path, "malformed OFF: unexpected content after the " + std::to_string(points.size()) + " vertices and " +
                   std::to_string(faces.size()) + " faces the header declares (the header counts are too small?)");
  if (points.empty()) fail(path, "contains no points (OFF header declares 0 vertices)");

  Raw_points raw;
  raw.points.reserve(points.size());
  for (const auto& p : points) raw.points.push_back({p.x(), p.y(), p.z()});
  if (!normals.empty()) {
    if (normals.size() != points.size())
      fail(path, "malformed OFF: " + std::to_string(normals.size()) + " normals for " + std::to_string(points.size()) +
                     " vertices");
    raw.has_normals = true;
    raw.normals.reserve(normals.size());
    for (const auto& v : normals) raw.normals.push_back({v.x(), v.y(), v.z()});
  }
  check_finite(raw, path);
  return raw;
}

/// What our PLY header check learned.
struct Ply_header {
  std::size_t vertex_count = 0;
  bool ascii = true;
  bool has_normals = false;
};

/// Validates a PLY header the way CGAL's PLY_reader expects it, but strictly: CGAL silently reads
/// a missing x/y/z as 0, misaligns the data on an unknown property type, and asserts (or worse) when
/// x/y/z/nx/ny/nz are integer-typed or when a property precedes any element.
inline Ply_header check_ply_header(const std::string& path) {
  std::ifstream hs(path, std::ios::binary);
  if (!hs) fail(path, "cannot be opened for reading");
  static const char* const scalar_types[] = {"char",   "int8",    "uchar",  "uint8",  "short", "int16",
                                             "ushort", "uint16",  "int",    "int32",  "uint",  "uint32",
                                             "float",  "float32", "double", "float64"};
  auto is_scalar = [](const std::string& t) {
    return std::find_if(std::begin(scalar_types), std::end(scalar_types), [&](const char* s) { return t == s; }) !=
           std::end(scalar_types);
  };
  auto is_float = [](const std::string& t) {
    return t == "float" || t == "float32" || t == "double" || t == "float64";
  };
  Ply_header h;
  std::string line;
  std::size_t line_no = 0;
  bool in_vertex = false, has_vertex = false, ended = false;
  int elements = 0;
  // 0 = absent, 1 = float-typed scalar, 2 = other type
  int xyz[3] = {0, 0, 0}, nxyz[3] = {0, 0, 0};
  static const char* const xyz_names[3] = {"x", "y", "z"};
  static const char* const n_names[3] = {"nx", "ny", "nz"};
  while (std::getline(hs, line)) {
    ++line_no;
    std::istringstream ls(line);
    std::string kw;
    ls >> kw;
    if (line_no == 1) {
      if (kw != "ply") fail(path, "not a PLY file (first line is not 'ply')");
      continue;
    }
    if (line_no == 2) {
      std::string fmt, version;
      if (kw != "format" || !(ls >> fmt >> version))
        fail(path, "malformed PLY header: line 2 must be 'format <ascii|binary_little_endian|binary_big_endian> 1.0'");
      if (fmt == "ascii")
        h.ascii = true;
      else if (fmt == "binary_little_endian" || fmt == "binary_big_endian")
        h.ascii = false;
      else
        fail(path, "malformed PLY header: unknown format " + quote(fmt));
      continue;
    }
    const std::string where = "malformed PLY header, line " + std::to_string(line_no) + ": ";
    if (kw.empty() || kw == "comment" || kw == "obj_info") continue;
    if (kw == "end_header") {
      ended = true;
      break;
    }
    if (kw == "element") {
      std::string name, count;
      if (!(ls >> name >> count)) fail(path, where + "expected 'element <name> <count>'");
      unsigned long long c = 0;
      const auto r = std::from_chars(count.data(), count.data() + count.size(), c);
      if (r.ec != std::errc() || r.ptr != count.data() + count.size())
        fail(path, where + "element count " + quote(count) + " is not a non-negative integer");
      ++elements;
      in_vertex = (name == "vertex" || name == "vertices");
      if (in_vertex) {
        if (has_vertex) fail(path, where + "a second vertex element");
        has_vertex = true;
        h.vertex_count = static_cast<std::size_t>(c);
      }
      continue;
    }
    if (kw == "property") {
      if (elements == 0) fail(path, where + "property before any element");
      std::string type, name;
      if (!(ls >> type >> name)) fail(path, where + "expected 'property <type> <name>'");
      if (type == "list") {
        std::string index_type;
        if (!(ls >> index_type) || !is_scalar(name) || !is_scalar(index_type))
          fail(path, where + "malformed list property");
        // CGAL accepts only integer size types for lists
        if (is_float(name)) fail(path, where + "list size type " + quote(name) + " is not an integer type");
        ls >> name;
        type = "list";
      } else if (!is_scalar(type)) {
        fail(path, where + "unknown property type " + quote(type));
      }
      if (in_vertex) {
        for (int k = 0; k < 3; ++k) {
          if (name == xyz_names[k]) xyz[k] = is_float(type) ? 1 : 2;
          if (name == n_names[k]) nxyz[k] = is_float(type) ? 1 : 2;
        }
      }
      continue;
    }
    fail(path, where + "unknown keyword " + quote(kw));
  }
  if (line_no < 2) fail(path, "malformed PLY header: no format line");
  if (!ended) fail(path, "malformed PLY header: no end_header line");
  if (!has_vertex) fail(path, "PLY file has no vertex element");
  for (int k = 0; k < 3; ++k) {
    if (xyz[k] == 0) fail(path, std::string("PLY vertex element has no '") + xyz_names[k] + "' property");
    if (xyz[k] == 2) fail(path, std::string("PLY vertex property '") + xyz_names[k] + "' must be float or double");
  }
  const int nn = (nxyz[0] != 0) + (nxyz[1] != 0) + (nxyz[2] != 0);
  if (nn != 0 && nn != 3) fail(path, "PLY vertex element has some but not all of nx, ny, nz");
  for (int k = 0; k < 3; ++k)
    if (nxyz[k] == 2) fail(path, std::string("PLY vertex property '") + n_names[k] + "' must be float or double");
  h.has_normals = (nn == 3);
  if (h.vertex_count == 0) fail(path, "contains no points (PLY vertex element has count 0)");
  return h;
}

inline Raw_points read_ply(const std::string& path) {
  using K = CGAL::Simple_cartesian<double>;
  using PV = std::pair<K::Point_3, K::Vector_3>;
  const Ply_header h = check_ply_header(path);
  std::vector<PV> pv;
  pv.reserve(h.vertex_count);
  std::ifstream is(path, std::ios::binary);
  if (!is) fail(path, "cannot be opened for reading");
  bool ok;
  if (h.has_normals)
    ok = CGAL::IO::read_PLY(is, std::back_inserter(pv),
                            CGAL::parameters::point_map(CGAL::First_of_pair_property_map<PV>())
                                .normal_map(CGAL::Second_of_pair_property_map<PV>()));
  else
    ok = CGAL::IO::read_PLY(is, std::back_inserter(pv),
                            CGAL::parameters::point_map(CGAL::First_of_pair_property_map<PV>()));
  if (!ok)
    fail(path, std::string("malformed PLY: ") +
                   (h.ascii ? "fewer values than the header declares, or a value that is not a number (NaN and inf are "
                              "not accepted in ascii PLY)"
                            : "the binary data is truncated (fewer bytes than the header declares)") +
                   " (header declares " + std::to_string(h.vertex_count) +
                   " vertices, CGAL::IO::read_PLY failed after " + std::to_string(pv.size()) + ")");
  if (pv.size() != h.vertex_count)
    fail(path, "malformed PLY: header declares " + std::to_string(h.vertex_count) + " vertices, " +
                   std::to_string(pv.size()) + " read");
  // Trailing whitespace is tolerated (a final newline); anything else means the header counts are
  // wrong or the file is not what it claims.
  if (!only_blank_or_comments_left(is, false))
    fail(path, "malformed PLY: unexpected data after the elements the header declares");
  Raw_points raw;
  raw.has_normals = h.has_normals;
  raw.points.reserve(pv.size());
  if (h.has_normals) raw.normals.reserve(pv.size());
  for (const auto& e : pv) {
    raw.points.push_back({e.first.x(), e.first.y(), e.first.z()});
    if (h.has_normals) raw.normals.push_back({e.second.x(), e.second.y(), e.second.z()});
  }
  check_finite(raw, path);
  return raw;
}

/// Dispatch on the (case-insensitive) extension; all checks done, nothing written anywhere.
inline Raw_points read_raw(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext != ".xyz" && ext != ".pwn" && ext != ".off" && ext != ".ply")
    fail(path, "unknown file extension " + quote(ext.empty() ? std::string("(none)") : ext) +
                   " (expected .xyz, .pwn, .off or .ply)");
  check_regular_nonempty_file(path);
  if (ext == ".xyz") return read_xyz(path, false);
  if (ext == ".pwn") return read_xyz(path, true);
  if (ext == ".off") return read_off(path);
  return read_ply(path);
}

}  // namespace reader
}  // namespace internal

/// \ingroup PkgIconIO
/// \brief Reads a point set (positions, and normals when the file has them) from `path`, the format
/// chosen by the file extension (case-insensitive): `.xyz`, `.pwn`, `.off` or `.ply`.
///
/// Formats:
/// - `.xyz`: one point per line, `x y z` or `x y z nx ny nz` (the same count on every line); blank
///   lines and lines starting with `#` are skipped; the first data line may be a single integer, the
///   number of points, which must then be right. Parsed by our own strict reader.
/// - `.pwn`: as `.xyz`, but every line must have 6 numbers.
/// - `.off`: the vertices of any OFF variant CGAL's `File_scanner_OFF` reads (`OFF`, `NOFF`, `COFF`,
///   `CNOFF`, `STOFF`, `4OFF`, `OFF BINARY`, ...); normals come from `N` variants; faces, colours and
///   texture coordinates are validated, then ignored. Read with `CGAL::IO::read_OFF`.
/// - `.ply`: ascii, binary little endian or binary big endian; the `vertex` element's float or double
///   properties `x y z` and, if all three are present, `nx ny nz`; other properties and elements are
///   ignored. Header validated by us, body read with `CGAL::IO::read_PLY`.
///
/// Zero-length normals are accepted and passed through unchanged (they typically mean "unknown";
/// callers that need unit normals re-estimate them); they are not reported.
///
/// All parsing and validation happen before the first write through `output`: when this throws,
/// nothing has been written.
///
/// \tparam OutputIteratorValueType the type of the objects written through `output`;
///         default-constructible; defaults to `CGAL::value_type_traits<OutputIterator>::type`.
/// \tparam OutputIterator an output iterator over `OutputIteratorValueType`.
/// \param path the file to read.
/// \param output receives one object per point, in file order.
/// \param np optional named parameters:
///   - `point_map`: a `WritablePropertyMap` from `OutputIteratorValueType` to a point type;
///     default: `CGAL::Identity_property_map<OutputIteratorValueType>`.
///   - `normal_map`: a `WritablePropertyMap` from `OutputIteratorValueType` to `geom_traits::Vector_3`;
///     default: none, normals in the file are then not stored (the return value still says whether the
///     file had them). When given and the file has no normals, every normal is set to the null vector.
///   - `geom_traits`: the kernel, giving `FT` and `Vector_3`; default: deduced from the point type
///     with `CGAL::Kernel_traits`.
/// \returns `true` if the file has normals, `false` otherwise.
/// \throws ICon::Io_error when the file is missing, a directory, unreadable or empty; when its
///   extension is not one of the four; when it holds zero points; when it is malformed (see the
///   formats above: a token that is not a number, a line with another count of numbers, header counts
///   that disagree with the data, a truncated binary PLY, an invalid PLY header); when a coordinate or
///   normal is NaN or infinite (the message names the point, 0-based, and for XYZ/PWN the line).
template <typename OutputIteratorValueType, typename OutputIterator,
          typename NamedParameters = parameters::Default_named_parameters>
bool read_points(const std::string& path, OutputIterator output,
                 const NamedParameters& np = parameters::default_values()) {
  using Fake_range = CGAL::Point_set_processing_3::Fake_point_range<OutputIteratorValueType>;
  using Helper = CGAL::Point_set_processing_3_np_helper<Fake_range, NamedParameters>;
  using Point_map = typename Helper::Point_map;
  using Normal_map = typename Helper::Normal_map;
  using Kernel = typename Helper::Geom_traits;
  using FT = typename Kernel::FT;
  using Point = typename boost::property_traits<Point_map>::value_type;
  using Vector = typename Kernel::Vector_3;

  const internal::reader::Raw_points raw = internal::reader::read_raw(path);  // throws, writes nothing

  Point_map point_map = Helper::get_point_map(np);
  Normal_map normal_map = Helper::get_normal_map(np);
  for (std::size_t i = 0; i < raw.points.size(); ++i) {
    OutputIteratorValueType value;
    const auto& p = raw.points[i];
    put(point_map, value, Point(FT(p[0]), FT(p[1]), FT(p[2])));
    if constexpr (ICon::internal::normal_map_given<NamedParameters>()) {
      if (raw.has_normals) {
        const auto& n = raw.normals[i];
        put(normal_map, value, Vector(FT(n[0]), FT(n[1]), FT(n[2])));
      } else {
        put(normal_map, value, Vector(CGAL::NULL_VECTOR));
      }
    }
    *output++ = value;
  }
  return raw.has_normals;
}

/// \ingroup PkgIconIO
/// \brief Same as `read_points<OutputIteratorValueType>(path, output, np)` with
/// `OutputIteratorValueType` deduced as `CGAL::value_type_traits<OutputIterator>::type` (so
/// `std::back_inserter(vector)` works without naming the type).
template <typename OutputIterator, typename NamedParameters = parameters::Default_named_parameters>
bool read_points(const std::string& path, OutputIterator output,
                 const NamedParameters& np = parameters::default_values(),
                 typename std::enable_if<CGAL::is_iterator<OutputIterator>::value>::type* = nullptr) {
  return read_points<typename CGAL::value_type_traits<OutputIterator>::type>(path, output, np);
}

/// \ingroup PkgIconIO
/// \brief Reads `path` (same formats, checks and exceptions as the output-iterator form) into a
/// `CGAL::Point_set_3`.
///
/// On success `point_set` is replaced by the file's points, in file order, with a normal map
/// (`point_set.has_normal_map()`) exactly when the file has normals; whatever `point_set` held
/// before, including other properties, is discarded. When this throws, `point_set` is unchanged.
/// \returns `true` if the file has normals.
/// \throws ICon::Io_error as the output-iterator form.
template <typename Point, typename Vector>
bool read_points(const std::string& path, CGAL::Point_set_3<Point, Vector>& point_set) {
  using FT = typename CGAL::Kernel_traits<Point>::Kernel::FT;
  const internal::reader::Raw_points raw = internal::reader::read_raw(path);  // throws
  CGAL::Point_set_3<Point, Vector> result(raw.has_normals);
  result.reserve(raw.points.size());
  for (std::size_t i = 0; i < raw.points.size(); ++i) {
    const auto& p = raw.points[i];
    const Point point{FT(p[0]), FT(p[1]), FT(p[2])};
    if (raw.has_normals) {
      const auto& n = raw.normals[i];
      result.insert(point, Vector(FT(n[0]), FT(n[1]), FT(n[2])));
    } else {
      result.insert(point);
    }
  }
  point_set = result;
  return raw.has_normals;
}

}  // namespace IO
}  // namespace ICon

#endif  // ICON_IO_READ_POINTS_H
