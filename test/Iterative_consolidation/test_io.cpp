// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Tests of Iterative_consolidation/IO/read_points.h and write_points.h: bit-exact round trips,
// reading OFF and CGAL's data files, every malformed-input error, atomic writes.
#include <Iterative_consolidation/IO/read_points.h>
#include <Iterative_consolidation/IO/write_points.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Point_set_3.h>
#include <CGAL/property_map.h>

#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_io_cpp {

namespace {

namespace fs = std::filesystem;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Vector = K::Vector_3;
using PV = std::pair<Point, Vector>;
using Point_set = CGAL::Point_set_3<Point, Vector>;
using Point_map = CGAL::First_of_pair_property_map<PV>;
using Normal_map = CGAL::Second_of_pair_property_map<PV>;

/// A fresh directory under temp_directory_path(), removed with its content at the end of the test.
struct Temp_dir {
  fs::path dir;
  explicit Temp_dir(const std::string& name) {
    static std::atomic<int> counter{0};
    std::random_device rd;
    dir = fs::temp_directory_path() /
          ("icon_test_io_" + name + "_" + std::to_string(rd()) + "_" + std::to_string(counter++));
    fs::create_directories(dir);
  }
  ~Temp_dir() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  std::string operator/(const std::string& file) const { return (dir / file).string(); }
  /// Names of the entries of the directory (to detect left-over temporary files).
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }
};

void write_text(const std::string& path, const std::string& text) {
  std::ofstream os(path, std::ios::binary);
  os << text;
  REQUIRE(os.good());
}

std::string read_text(const std::string& path) {
  std::ifstream is(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
}

/// Hard values for a text round trip: not representable in few digits, large offsets, extremes.
std::vector<PV> tricky_points() {
  const double third = 1.0 / 3.0;
  std::vector<PV> pts = {
      {Point(1e6 + 1e-7, -(1e6 + 1e-7), third), Vector(third, -2.0 / 3.0, 2.0 / 3.0)},
      {Point(0.1, 0.2, 0.30000000000000004), Vector(0.0, 0.0, 1.0)},
      {Point(-0.0, 1e-300, -1.7976931348623157e308), Vector(0.0, 0.0, 0.0)},  // zero normal allowed
      {Point(4.9406564584124654e-324, 2.2250738585072014e-308, 123456789.12345679),
       Vector(std::sqrt(0.5), -std::sqrt(0.5), 0.0)},
      {Point(6378137.123456789, 4.5e-7, -3.141592653589793), Vector(1e-17, 1.0, -1e-17)},
  };
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(-1e5, 1e5);
  for (int i = 0; i < 200; ++i)
    pts.push_back({Point(u(rng), u(rng) * 1e-9, u(rng) + 1e6), Vector(u(rng), u(rng), u(rng))});
  return pts;
}

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof(double)) == 0;
}

void require_same_points(const std::vector<PV>& expected, const std::vector<PV>& got, bool normals) {
  REQUIRE(got.size() == expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    INFO("point " << i);
    for (int k = 0; k < 3; ++k) {
      REQUIRE(same_bits(got[i].first[k], expected[i].first[k]));
      if (normals) REQUIRE(same_bits(got[i].second[k], expected[i].second[k]));
    }
  }
}

void require_same_points(const std::vector<PV>& expected, const Point_set& got, bool normals) {
  REQUIRE(got.size() == expected.size());
  REQUIRE(got.has_normal_map() == normals);
  std::size_t i = 0;
  for (auto it = got.begin(); it != got.end(); ++it, ++i) {
    INFO("point " << i);
    for (int k = 0; k < 3; ++k) {
      REQUIRE(same_bits(got.point(*it)[k], expected[i].first[k]));
      if (normals) REQUIRE(same_bits(got.normal(*it)[k], expected[i].second[k]));
    }
  }
}

/// Reads `path` with a destination holding a sentinel; requires Io_error whose message contains
/// every string of `needles`, and both destinations (output iterator and Point_set_3) unchanged.
void require_read_error(const std::string& path, const std::vector<std::string>& needles) {
  INFO("file " << path);
  std::vector<PV> dest = {{Point(7, 8, 9), Vector(1, 0, 0)}};
  std::string message;
  try {
    ICon::IO::read_points(path, std::back_inserter(dest),
                          CGAL::parameters::point_map(Point_map()).normal_map(Normal_map()));
    FAIL("no exception for " << path);
  } catch (const ICon::Io_error& e) {
    message = e.what();
  }
  INFO("message: " << message);
  CHECK(message.find(path) != std::string::npos);
  for (const auto& n : needles) CHECK(message.find(n) != std::string::npos);
  REQUIRE(dest.size() == 1);
  CHECK(dest[0].first == Point(7, 8, 9));

  Point_set ps(true);
  ps.insert(Point(1, 2, 3), Vector(0, 0, 1));
  CHECK_THROWS_AS(ICon::IO::read_points(path, ps), ICon::Io_error);
  REQUIRE(ps.size() == 1);
  CHECK(ps.has_normal_map());
  CHECK(ps.point(*ps.begin()) == Point(1, 2, 3));
}

/// A binary PLY written by hand (so that NaN and odd layouts can be produced).
std::string binary_ply(const std::vector<std::array<double, 6>>& rows, bool normals, std::size_t declared) {
  std::ostringstream os;
  os << "ply\nformat binary_little_endian 1.0\nelement vertex " << declared
     << "\nproperty double x\nproperty double y\nproperty double z\n";
  if (normals) os << "property double nx\nproperty double ny\nproperty double nz\n";
  os << "end_header\n";
  for (const auto& r : rows) os.write(reinterpret_cast<const char*>(r.data()), sizeof(double) * (normals ? 6 : 3));
  return os.str();
}

}  // namespace

TEST_CASE("io: write-read round trips are bit exact", "[io]") {
  Temp_dir tmp("round_trip");
  const std::vector<PV> pts = tricky_points();
  std::vector<Point> positions;
  for (const auto& p : pts) positions.push_back(p.first);

  struct Case {
    std::string file;
    bool normals;
    bool binary;
  };
  const Case cases[] = {{"a.xyz", false, true},        {"b.xyz", true, true},        {"c.pwn", true, true},
                        {"d_ascii.ply", false, false}, {"e_ascii.ply", true, false}, {"f_bin.ply", false, true},
                        {"g_bin.ply", true, true},     {"H.XYZ", true, true},        {"i.Ply", true, true}};
  for (const auto& c : cases) {
    SECTION(c.file) {
      const std::string path = tmp / c.file;
      if (c.normals)
        ICon::IO::write_points(
            path, pts, CGAL::parameters::point_map(Point_map()).normal_map(Normal_map()).use_binary_mode(c.binary));
      else
        ICon::IO::write_points(path, positions, CGAL::parameters::use_binary_mode(c.binary));
      // no temporary file left behind
      REQUIRE(tmp.entries() == std::vector<std::string>{c.file});

      // the PLY flavour asked for
      const std::string text = read_text(path);
      if (c.file.find("ply") != std::string::npos || c.file.find("Ply") != std::string::npos)
        CHECK(text.find(c.binary ? "format binary_little_endian 1.0" : "format ascii 1.0") != std::string::npos);

      std::vector<PV> back;
      const bool has_normals = ICon::IO::read_points(path, std::back_inserter(back),
                                                     CGAL::parameters::point_map(Point_map()).normal_map(Normal_map()));
      CHECK(has_normals == c.normals);
      require_same_points(pts, back, c.normals);
      if (!c.normals)
        for (const auto& e : back) CHECK(e.second == CGAL::NULL_VECTOR);

      Point_set ps;
      CHECK(ICon::IO::read_points(path, ps) == c.normals);
      require_same_points(pts, ps, c.normals);

      // positions only, normals ignored, value type deduced from a Point_3 output iterator
      std::vector<Point> only;
      CHECK(ICon::IO::read_points(path, std::back_inserter(only)) == c.normals);
      REQUIRE(only.size() == pts.size());
      for (std::size_t i = 0; i < pts.size(); ++i) CHECK(only[i] == pts[i].first);

      // Point_set_3 writer gives the same file content as the property-map writer
      const std::string path2 = tmp / ("ps_" + c.file);
      ICon::IO::write_points(path2, ps, CGAL::parameters::use_binary_mode(c.binary));
      CHECK(read_text(path2) == text);
    }
  }
}

TEST_CASE("io: ascii precision and explicit options", "[io]") {
  Temp_dir tmp("options");
  const std::vector<Point> pts = {Point(1.0 / 3.0, 0.1, 1e6 + 1e-7)};
  ICon::IO::write_points(tmp / "short.xyz", pts);
  // shortest round-trip representation by default
  CHECK(read_text(tmp / "short.xyz") == "0.3333333333333333 0.1 1000000.0000001\n");
  ICon::IO::write_points(tmp / "p17.xyz", pts, CGAL::parameters::stream_precision(17));
  CHECK(read_text(tmp / "p17.xyz") == "0.33333333333333331 0.10000000000000001 1000000.0000001\n");
  std::vector<Point> back;
  ICon::IO::read_points(tmp / "p17.xyz", std::back_inserter(back));
  REQUIRE(back.size() == 1);
  CHECK(back[0] == pts[0]);
  ICon::IO::write_points(tmp / "p6.xyz", pts, CGAL::parameters::stream_precision(6));
  CHECK(read_text(tmp / "p6.xyz") == "0.333333 0.1 1e+06\n");
  // binary PLY by default: header + 3 doubles
  ICon::IO::write_points(tmp / "b.ply", pts);
  const std::string bin = read_text(tmp / "b.ply");
  const auto header_end = bin.find("end_header\n");
  REQUIRE(header_end != std::string::npos);
  CHECK(bin.size() == header_end + 11 + 3 * sizeof(double));
}

TEST_CASE("io: reading OFF variants", "[io]") {
  Temp_dir tmp("off");
  SECTION("OFF with faces and comments") {
    write_text(tmp / "m.off",
               "OFF\n# a comment\n4 2 0\n0 0 0\n1 0 0\n0 1 0.3333333333333333\n1e6 -2.5 7\n"
               "3 0 1 2\n3 1 3 2\n");
    std::vector<Point> pts;
    CHECK_FALSE(ICon::IO::read_points(tmp / "m.off", std::back_inserter(pts)));
    REQUIRE(pts.size() == 4);
    CHECK(pts[2] == Point(0, 1, 1.0 / 3.0));
    CHECK(pts[3] == Point(1e6, -2.5, 7));
  }
  SECTION("NOFF with normals") {
    write_text(tmp / "n.OFF", "NOFF\n3 0 0\n0 0 0 0 0 1\n1 0 0 0 1 0\n0 1 0 1 0 0\n");
    Point_set ps;
    CHECK(ICon::IO::read_points(tmp / "n.OFF", ps));
    REQUIRE(ps.size() == 3);
    REQUIRE(ps.has_normal_map());
    CHECK(ps.normal(*(ps.begin() + 1)) == Vector(0, 1, 0));
    CHECK(ps.point(*(ps.begin() + 2)) == Point(0, 1, 0));
  }
  SECTION("no final newline, counts on the header line, homogeneous 4OFF") {
    write_text(tmp / "nonl.off", "OFF\n2 0 0\n0 0 0\n1 0 0.5");
    write_text(tmp / "hdr.off", "OFF 2 0 0\n0 0 0\n1 0 0.5\n");
    write_text(tmp / "h.off", "4OFF\n2 0 0\n0 0 0 1\n2 0 1 2\n");
    for (const char* f : {"nonl.off", "hdr.off", "h.off"}) {
      INFO(f);
      std::vector<Point> pts;
      CHECK_FALSE(ICon::IO::read_points(tmp / f, std::back_inserter(pts)));
      REQUIRE(pts.size() == 2);
      CHECK(pts[1] == Point(1, 0, 0.5));
    }
  }
  SECTION("COFF with vertex colours") {
    write_text(tmp / "c.off", "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n");
    std::vector<Point> pts;
    CHECK_FALSE(ICon::IO::read_points(tmp / "c.off", std::back_inserter(pts)));
    REQUIRE(pts.size() == 3);
    CHECK(pts[1] == Point(1, 0, 0));
    CHECK(pts[2] == Point(0, 1, 0));
  }
}

TEST_CASE("io: CGAL data files", "[io]") {
#ifdef ICON_DATA_DIR
  const std::string data = ICON_DATA_DIR;
#else
  const std::string data;
#endif
  const std::string p3 = data + "/points_3/";
  if (data.empty() || !fs::exists(p3 + "oni.pwn")) {
    FAIL("CGAL data directory not found ('"
         << p3 << "')"
         << " (CGAL's data set: libcgal-demo, installed by scripts/install-dependencies.sh)");
    return;
  }
  auto count_lines = [](const std::string& path) {
    std::ifstream is(path);
    std::string line;
    std::size_t n = 0;
    while (std::getline(is, line))
      if (line.find_first_not_of(" \t\r") != std::string::npos && line[0] != '#') ++n;
    return n;
  };
  auto first_row = [](const std::string& path) {
    std::ifstream is(path);
    std::array<double, 6> r{};
    for (auto& v : r) is >> v;
    return r;
  };
  for (const char* name : {"oni.pwn", "kitten.xyz", "sphere_20k_normal.xyz"}) {
    const std::string path = p3 + name;
    if (!fs::exists(path)) {
      FAIL("missing " << path << " (CGAL's data set: libcgal-demo, installed by scripts/install-dependencies.sh)");
      continue;
    }
    INFO(path);
    std::vector<PV> pts;
    CHECK(ICon::IO::read_points(path, std::back_inserter(pts),
                                CGAL::parameters::point_map(Point_map()).normal_map(Normal_map())));
    CHECK(pts.size() == count_lines(path));
    const auto r = first_row(path);
    REQUIRE(!pts.empty());
    for (int k = 0; k < 3; ++k) {
      CHECK(pts[0].first[k] == r[k]);
      CHECK(pts[0].second[k] == r[k + 3]);
    }
  }
  const std::string hippo = p3 + "hippo1.ply";
  if (fs::exists(hippo)) {
    Point_set ps;
    CHECK(ICon::IO::read_points(hippo, ps));
    CHECK(ps.size() == 6104);
    // the first vertex, decoded independently from the raw bytes after the header
    const std::string bytes = read_text(hippo);
    const auto start = bytes.find("end_header\n");
    REQUIRE(start != std::string::npos);
    double row[6];
    std::memcpy(row, bytes.data() + start + 11, sizeof(row));
    for (int k = 0; k < 3; ++k) {
      CHECK(ps.point(*ps.begin())[k] == row[k]);
      CHECK(ps.normal(*ps.begin())[k] == row[k + 3]);
    }
  } else {
    FAIL("missing " << hippo << " (CGAL's data set: libcgal-demo, installed by scripts/install-dependencies.sh)");
  }
  const std::string kitten_off = data + "/points_3/kitten.off";
  if (fs::exists(kitten_off)) {
    std::vector<Point> pts;
    ICon::IO::read_points(kitten_off, std::back_inserter(pts));
    CHECK(pts.size() > 1000);
  }
}

TEST_CASE("io: read errors on missing, unreadable and unknown files", "[io]") {
  Temp_dir tmp("read_errors_files");
  require_read_error(tmp / "missing.xyz", {"no such file"});
  fs::create_directories(tmp / "adir.ply");
  require_read_error(tmp / "adir.ply", {"directory"});
  write_text(tmp / "points.txt", "1 2 3\n");
  require_read_error(tmp / "points.txt", {"unknown file extension", ".txt"});
  write_text(tmp / "noext", "1 2 3\n");
  require_read_error(tmp / "noext", {"unknown file extension"});
  for (const char* f : {"empty.xyz", "empty.pwn", "empty.off", "empty.ply"}) {
    write_text(tmp / f, "");
    require_read_error(tmp / f, {"empty"});
  }
  write_text(tmp / "comments.xyz", "# only a comment\n\n   \n");
  require_read_error(tmp / "comments.xyz", {"no points"});
}

TEST_CASE("io: read errors on malformed XYZ and PWN", "[io]") {
  Temp_dir tmp("read_errors_xyz");
  struct Case {
    const char* file;
    const char* text;
    std::vector<std::string> needles;
  };
  const std::vector<Case> cases = {
      {"garbage.xyz", "1 2 3\nhello world foo\n", {"line 2", "'hello'", "not a number"}},
      {"trailing.xyz", "1 2 3 abc\n", {"line 1", "'abc'"}},
      {"glued.xyz", "1 2 3x\n", {"'3x'"}},
      {"comma.xyz", "1,2,3\n", {"not a number"}},
      {"two.xyz", "1 2 3\n4 5\n", {"line 2", "found 2"}},
      {"four.xyz", "1 2 3 4\n", {"found 4"}},
      {"five.pwn", "1 2 3 4 5\n", {"found 5"}},
      {"many.xyz", "1 2 3 4 5 6 7 8 9\n", {"more than 7"}},
      {"mixed.xyz", "1 2 3 0 0 1\n4 5 6\n", {"line 2", "earlier lines have 6"}},
      {"nan.xyz", "1 2 3\n4 nan 6\n", {"point 1", "line 2", "non-finite coordinate"}},
      {"inf.xyz", "1 2 3\n4 5 6\n-inf 0 0\n", {"point 2", "non-finite"}},
      {"infinity.pwn", "1 2 3 0 0 1\n4 5 6 0 inf 1\n", {"point 1", "non-finite normal"}},
      {"overflow.xyz", "1e999 0 0\n", {"point 0", "non-finite"}},
      {"pwn3.pwn", "1 2 3\n", {"6 numbers"}},
      {"count.xyz", "3\n1 2 3\n4 5 6\n", {"declares 3", "2 are present"}},
      {"lone.xyz", "1 2 3\n7\n", {"line 2", "found 1"}},
      {"badcount.xyz", "2.5\n1 2 3\n", {"point count"}},
  };
  for (const auto& c : cases) {
    write_text(tmp / c.file, c.text);
    require_read_error(tmp / c.file, c.needles);
  }
  // accepted variants: count line, CRLF, tabs, '+' signs, comments
  write_text(tmp / "ok.xyz", "# header\r\n2\r\n+1\t2 3e0\r\n\r\n  4 5 -6  \r\n");
  std::vector<Point> pts;
  CHECK_FALSE(ICon::IO::read_points(tmp / "ok.xyz", std::back_inserter(pts)));
  REQUIRE(pts.size() == 2);
  CHECK(pts[0] == Point(1, 2, 3));
  CHECK(pts[1] == Point(4, 5, -6));
}

TEST_CASE("io: read errors on malformed PLY", "[io]") {
  Temp_dir tmp("read_errors_ply");
  const std::string xyz_props = "property double x\nproperty double y\nproperty double z\n";
  // header only: declared vertices absent, or zero vertices
  write_text(tmp / "header_only.ply", "ply\nformat ascii 1.0\nelement vertex 3\n" + xyz_props + "end_header\n");
  require_read_error(tmp / "header_only.ply", {"malformed PLY", "declares 3"});
  write_text(tmp / "header_only_bin.ply",
             "ply\nformat binary_little_endian 1.0\nelement vertex 3\n" + xyz_props + "end_header\n");
  require_read_error(tmp / "header_only_bin.ply", {"truncated"});
  write_text(tmp / "zero.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 0\n" + xyz_props + "end_header\n");
  require_read_error(tmp / "zero.ply", {"no points"});
  write_text(tmp / "no_end.ply", "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz_props);
  require_read_error(tmp / "no_end.ply", {"end_header"});
  write_text(tmp / "not_ply.ply", "1 2 3\n");
  require_read_error(tmp / "not_ply.ply", {"not a PLY file"});
  write_text(tmp / "no_z.ply",
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nproperty double y\n"
             "end_header\n1 2\n");
  require_read_error(tmp / "no_z.ply", {"'z'"});
  write_text(tmp / "int_x.ply",
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty int x\nproperty double y\n"
             "property double z\nend_header\n1 2 3\n");
  require_read_error(tmp / "int_x.ply", {"'x'", "float or double"});
  write_text(tmp / "bad_type.ply",
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty int64 x\n" + xyz_props + "end_header\n1 2 3\n");
  require_read_error(tmp / "bad_type.ply", {"unknown property type"});
  write_text(tmp / "partial_normal.ply",
             "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz_props + "property double nx\nend_header\n1 2 3 4\n");
  require_read_error(tmp / "partial_normal.ply", {"nx, ny, nz"});
  write_text(tmp / "garbage.ply",
             "ply\nformat ascii 1.0\nelement vertex 2\n" + xyz_props + "end_header\n1 2 3\n4 five 6\n");
  require_read_error(tmp / "garbage.ply", {"malformed PLY"});
  write_text(tmp / "nan_ascii.ply", "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz_props + "end_header\nnan 2 3\n");
  require_read_error(tmp / "nan_ascii.ply", {"malformed PLY"});
  write_text(tmp / "extra.ply", "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz_props + "end_header\n1 2 3\n4 5 6\n");
  require_read_error(tmp / "extra.ply", {"unexpected data"});

  // truncated binary PLY: a good file cut short
  const std::vector<Point> pts = {Point(1, 2, 3), Point(4, 5, 6), Point(7, 8, 9)};
  ICon::IO::write_points(tmp / "cut.ply", pts);
  {
    std::vector<Point> ok;
    ICon::IO::read_points(tmp / "cut.ply", std::back_inserter(ok));
    REQUIRE(ok.size() == 3);
  }
  fs::resize_file(tmp / "cut.ply", fs::file_size(tmp / "cut.ply") - 5);
  require_read_error(tmp / "cut.ply", {"truncated"});

  // NaN and infinity in binary data, coordinates and normals
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  write_text(tmp / "nan_bin.ply", binary_ply({{0, 0, 0, 0, 0, 1}, {1, nan, 2, 0, 0, 1}}, true, 2));
  require_read_error(tmp / "nan_bin.ply", {"point 1", "non-finite coordinate"});
  write_text(tmp / "inf_normal.ply", binary_ply({{0, 0, 0, 0, 0, 1}, {1, 1, 2, 0, -inf, 1}}, true, 2));
  require_read_error(tmp / "inf_normal.ply", {"point 1", "non-finite normal"});
  // more bytes than declared
  write_text(tmp / "long_bin.ply", binary_ply({{0, 0, 0, 0, 0, 1}, {1, 1, 2, 0, 0, 1}}, false, 1));
  require_read_error(tmp / "long_bin.ply", {"unexpected data"});
  // and the hand-made binary PLY reads when it is right
  write_text(tmp / "good_bin.ply", binary_ply({{0, 0, 0, 0, 0, 1}, {1, 1, 2, 0, 0, 0}}, true, 2));
  std::vector<PV> good;
  CHECK(ICon::IO::read_points(tmp / "good_bin.ply", std::back_inserter(good),
                              CGAL::parameters::point_map(Point_map()).normal_map(Normal_map())));
  REQUIRE(good.size() == 2);
  CHECK(good[1].second == CGAL::NULL_VECTOR);  // zero-length normal passed through
}

TEST_CASE("io: read errors on malformed OFF", "[io]") {
  Temp_dir tmp("read_errors_off");
  write_text(tmp / "few.off", "OFF\n4 0 0\n0 0 0\n1 0 0\n0 1 0\n");
  require_read_error(tmp / "few.off", {"malformed OFF", "declares 4"});
  write_text(tmp / "few_faces.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  require_read_error(tmp / "few_faces.off", {"malformed OFF"});
  write_text(tmp / "many.off", "OFF\n2 0 0\n0 0 0\n1 0 0\n0 1 0\n");
  require_read_error(tmp / "many.off", {"unexpected content"});
  write_text(tmp / "zero.off", "OFF\n0 0 0\n");
  require_read_error(tmp / "zero.off", {"no points"});
  write_text(tmp / "nan.off", "OFF\n2 0 0\n0 0 0\nnan 0 0\n");
  require_read_error(tmp / "nan.off", {"malformed OFF"});
  write_text(tmp / "notoff.off", "PLY\n2 0 0\n0 0 0\n1 0 0\n");
  require_read_error(tmp / "notoff.off", {"not an OFF file"});
  write_text(tmp / "badcount.off", "OFF\nthree 0 0\n0 0 0\n");
  require_read_error(tmp / "badcount.off", {"vertex count"});
  write_text(tmp / "noff_short.off", "NOFF\n2 0 0\n0 0 0 0 0 1\n1 0 0\n");
  require_read_error(tmp / "noff_short.off", {"malformed OFF"});
}

TEST_CASE("io: failed writes leave no file and keep an existing target", "[io]") {
  Temp_dir tmp("write_errors");
  const std::vector<Point> pts = {Point(1, 2, 3), Point(4, 5, 6)};
  const std::string original = "original content\n";
  write_text(tmp / "keep.xyz", original);
  const std::vector<std::string> before = tmp.entries();

  auto require_io_error = [&](const std::string& path, const std::string& needle) {
    INFO(path);
    try {
      ICon::IO::write_points(path, pts);
      FAIL("no exception");
    } catch (const ICon::Io_error& e) {
      INFO(e.what());
      CHECK(std::string(e.what()).find(needle) != std::string::npos);
    }
    CHECK(tmp.entries() == before);
    CHECK(read_text(tmp / "keep.xyz") == original);
  };
  require_io_error(tmp / "no_such_dir/out.xyz", "does not exist");
  require_io_error(tmp / "keep.xyz/out.ply", "not a directory");  // parent is a regular file
  require_io_error(tmp / "out.txt", "unknown file extension");
  require_io_error(tmp / "out", "unknown file extension");
  require_io_error(tmp / "out.pwn", "needs normals");
  fs::create_directories(tmp / "target_dir.xyz");
  const std::vector<std::string> before_dir = tmp.entries();
  CHECK_THROWS_AS(ICon::IO::write_points(tmp / "target_dir.xyz", pts), ICon::Io_error);
  CHECK(tmp.entries() == before_dir);
  CHECK(fs::is_directory(tmp / "target_dir.xyz"));
  fs::remove(tmp / "target_dir.xyz");

  // data errors: Invalid_input, nothing created, target intact
  const std::vector<Point> empty;
  CHECK_THROWS_AS(ICon::IO::write_points(tmp / "keep.xyz", empty), ICon::Invalid_input);
  const std::vector<Point> bad = {Point(1, 2, 3), Point(std::nan(""), 0, 0)};
  try {
    ICon::IO::write_points(tmp / "keep.xyz", bad);
    FAIL("no exception");
  } catch (const ICon::Invalid_input& e) {
    CHECK(std::string(e.what()).find("point 1") != std::string::npos);
  }
  std::vector<PV> bad_normal = {{Point(1, 2, 3), Vector(0, std::numeric_limits<double>::infinity(), 0)}};
  CHECK_THROWS_AS(ICon::IO::write_points(tmp / "keep.ply", bad_normal,
                                         CGAL::parameters::point_map(Point_map()).normal_map(Normal_map())),
                  ICon::Invalid_input);
  CHECK(tmp.entries() == before);
  CHECK(read_text(tmp / "keep.xyz") == original);

  // a failure in the middle of writing (stream error, exception): temporary removed, target intact
  CHECK_THROWS_AS(ICon::IO::internal::writer::write_atomically(tmp / "keep.xyz",
                                                               [](std::ostream& os) {
                                                                 os << "partial";
                                                                 os.setstate(std::ios::badbit);
                                                               }),
                  ICon::Io_error);
  CHECK(tmp.entries() == before);
  CHECK(read_text(tmp / "keep.xyz") == original);
  CHECK_THROWS_AS(ICon::IO::internal::writer::write_atomically(tmp / "keep.xyz",
                                                               [](std::ostream& os) {
                                                                 os << "partial";
                                                                 throw std::runtime_error("boom");
                                                               }),
                  std::runtime_error);
  CHECK(tmp.entries() == before);
  CHECK(read_text(tmp / "keep.xyz") == original);

  // a successful write replaces the existing target
  ICon::IO::write_points(tmp / "keep.xyz", pts);
  CHECK(tmp.entries() == before);
  CHECK(read_text(tmp / "keep.xyz") == "1 2 3\n4 5 6\n");
}

}  // namespace test_io_cpp
