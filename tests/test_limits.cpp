// Limits on hostile input (core/limits.h): every reader refuses an input over a limit with an
// InputError naming the limit's flag, before allocating for it; the CLI sets them from flags.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>  // getpid: a temporary folder per test process (ctest -j runs tests at once)

#include <chrono>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "cli.h"
#include "core/file_io.h"
#include "core/limits.h"
#include "formats/asset.h"
#include "formats/cage_io.h"
#include "mesh/mesh.h"

using namespace cagemark;
namespace fs = std::filesystem;

namespace {

/// A closed n × m quad torus as OBJ text (n·m vertices, n·m faces, 4·n·m indices).
std::string torus_obj(int n, int m) {
  std::ostringstream s;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double a = 6.283185307179586 * i / n, b = 6.283185307179586 * j / m;
      s << "v " << (2 + std::cos(b)) * std::cos(a) << ' ' << (2 + std::cos(b)) * std::sin(a) << ' '
        << std::sin(b) << '\n';
    }
  auto id = [&](int i, int j) { return ((i + n) % n) * m + (j + m) % m + 1; };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j)
      s << "f " << id(i, j) << ' ' << id(i + 1, j) << ' ' << id(i + 1, j + 1) << ' ' << id(i, j + 1)
        << '\n';
  return s.str();
}

/// The message of the InputError f throws ("" when it throws nothing).
template <class F>
std::string input_error(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace

TEST(Limits, DefaultsAreTheDocumentedOnes) {
  const Limits l;
  EXPECT_EQ(l.max_file_bytes, 256u << 20);
  EXPECT_EQ(l.max_vertices, 2'000'000u);
  EXPECT_EQ(l.max_faces, 4'000'000u);
  EXPECT_EQ(l.max_face_indices, 16'000'000u);
  EXPECT_EQ(l.max_buffer_bytes, 256u << 20);
  EXPECT_EQ(l.max_json_depth, 64u);
  EXPECT_EQ(l.max_meshes, 4096u);
  EXPECT_EQ(l.max_record_bytes, 16u << 20);
  EXPECT_EQ(l.max_json_values, 2'000'000u);
}

TEST(Limits, ScopedLimitsRestoreAndZeroIsRefused) {
  const std::size_t before = limits().max_vertices;
  {
    Limits l;
    l.max_vertices = 7;
    ScopedLimits s(l);
    EXPECT_EQ(limits().max_vertices, 7u);
  }
  EXPECT_EQ(limits().max_vertices, before);
  Limits zero;
  zero.max_faces = 0;
  try {
    set_limits(zero);
    FAIL() << "a zero limit was accepted";
  } catch (const UsageError& e) {
    EXPECT_TRUE(contains(e.what(), "--max-faces")) << e.what();
  }
  EXPECT_EQ(limits().max_faces, Limits().max_faces);
}

TEST(Limits, CageReadersRefuseOverLimitCounts) {
  const std::string obj = torus_obj(8, 6);  // 48 vertices, 48 quads, 192 indices
  ASSERT_EQ(parse_cage(obj, CageFormat::Obj, "t").cage.num_vertices(), 48u);
  Limits l;
  l.max_vertices = 47;
  {
    ScopedLimits s(l);
    const std::string m = input_error([&] { parse_cage(obj, CageFormat::Obj, "t"); });
    EXPECT_TRUE(contains(m, "48 vertices exceed the limit of 47; raise it with --max-vertices"))
        << m;
  }
  l = Limits();
  l.max_faces = 10;
  {
    ScopedLimits s(l);
    const std::string m = input_error([&] { parse_cage(obj, CageFormat::Obj, "t"); });
    EXPECT_TRUE(contains(m, "11 faces exceed the limit of 10; raise it with --max-faces")) << m;
  }
  l = Limits();
  l.max_face_indices = 191;
  {
    ScopedLimits s(l);
    const std::string m = input_error([&] { parse_cage(obj, CageFormat::Obj, "t"); });
    EXPECT_TRUE(contains(m, "192 face-vertex indices exceed the limit of 191")) << m;
  }

  // OFF and PLY check the declared counts before allocating anything for them.
  const Cage cage = parse_cage(obj, CageFormat::Obj, "t").cage;
  const std::string off = serialize_cage(cage, CageFormat::Off);
  const std::string ply = serialize_cage(cage, CageFormat::Ply);
  l = Limits();
  l.max_vertices = 40;
  {
    ScopedLimits s(l);
    EXPECT_TRUE(contains(input_error([&] { parse_cage(off, CageFormat::Off, "t"); }),
                         "48 vertices exceed the limit of 40"));
    EXPECT_TRUE(contains(input_error([&] { parse_cage(ply, CageFormat::Ply, "t"); }),
                         "48 vertices exceed the limit of 40"));
  }
  l = Limits();
  l.max_faces = 47;
  {
    ScopedLimits s(l);
    EXPECT_TRUE(contains(input_error([&] { parse_cage(off, CageFormat::Off, "t"); }),
                         "48 faces exceed the limit of 47"));
    EXPECT_TRUE(contains(input_error([&] { parse_cage(ply, CageFormat::Ply, "t"); }),
                         "48 faces exceed the limit of 47"));
  }
  // At the limit exactly, everything is read.
  l = Limits();
  l.max_vertices = 48;
  l.max_faces = 48;
  l.max_face_indices = 192;
  ScopedLimits s(l);
  EXPECT_EQ(parse_cage(off, CageFormat::Off, "t").cage.num_vertices(), 48u);
  EXPECT_EQ(parse_cage(ply, CageFormat::Ply, "t").cage.topology.face_vertices.size(), 192u);
}

TEST(Limits, FileSizeLimitAppliesToAssetsBeforeReading) {
  const fs::path dir =
      fs::temp_directory_path() / ("cagemark_limits_file_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "t.obj").string();
  const std::string obj = torus_obj(8, 6);
  write_file_atomic(path, obj);
  Limits l;
  l.max_file_bytes = obj.size() - 1;
  {
    ScopedLimits s(l);
    const std::string m = input_error([&] { read_asset(path); });
    EXPECT_TRUE(contains(m, "over the limit of " + std::to_string(obj.size() - 1) + " bytes")) << m;
    EXPECT_TRUE(contains(m, "--max-file-bytes")) << m;
    EXPECT_TRUE(contains(input_error([&] { read_cage(path); }), "--max-file-bytes"));
  }
  l.max_file_bytes = obj.size();
  ScopedLimits s(l);
  EXPECT_EQ(read_asset(path)->meshes.at(0).cage.num_vertices(), 48u);
  fs::remove_all(dir);
}

TEST(Limits, CliFlagsSetTheLimitsOnEveryCommand) {
  const fs::path dir =
      fs::temp_directory_path() / ("cagemark_limits_cli_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string in = (dir / "t.obj").string(), out = (dir / "m.obj").string();
  write_file_atomic(in, torus_obj(12, 10));
  const std::string key = (dir / "key").string();
  write_file_atomic(key, "limits-test-key-0123456789\n");
  ::chmod(key.c_str(), 0600);
  auto run_cli = [](std::vector<std::string> args, std::string* err_text) {
    args.insert(args.begin(), "cagemark");
    std::ostringstream o, e;
    const int code = run(args, o, e);
    *err_text = e.str();
    return code;
  };
  std::string err;
  // OBJ is counted as it is read: the first vertex over the limit stops it.
  EXPECT_EQ(run_cli({"inspect", in, "--max-vertices", "100"}, &err), 3);
  EXPECT_TRUE(contains(err, "101 vertices exceed the limit of 100; raise it with --max-vertices"))
      << err;
  EXPECT_EQ(run_cli({"embed", in, out, "-m", "x", "--key-file", key, "--max-faces", "50"}, &err),
            3);
  EXPECT_TRUE(contains(err, "--max-faces")) << err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out + ".cagemark.json"));
  EXPECT_EQ(run_cli({"inspect", in, "--max-file-bytes", "100"}, &err), 3);
  EXPECT_TRUE(contains(err, "--max-file-bytes")) << err;
  EXPECT_EQ(run_cli({"inspect", in, "--max-meshes", "0"}, &err), 2);
  EXPECT_TRUE(contains(err, "--max-meshes must be at least 1")) << err;
  // The flags hold for that run only: the process-wide limits are back to what they were.
  EXPECT_EQ(limits().max_vertices, Limits().max_vertices);
  EXPECT_EQ(run_cli({"inspect", in}, &err), 0) << err;
  fs::remove_all(dir);
}

TEST(Limits, HugePolygonsAreCheckedInLinearTime) {
  // One polygon of a million vertices (as a 22 MB OBJ would give, within every default limit):
  // validation used to compare every pair of its corners (5e11 comparisons, hours); it must be
  // linear (a fraction of a second here; the bound leaves room for sanitizer builds).
  const std::uint32_t n = 1'000'000;
  Topology t;
  t.num_vertices = n;
  t.face_sizes = {n};
  t.face_vertices.resize(n);
  Positions p(n, 3);
  for (std::uint32_t i = 0; i < n; ++i) {
    t.face_vertices[i] = i;
    const double a = 6.283185307179586 * i / n;
    p.row(i) << std::cos(a), std::sin(a), 0;
  }
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_NO_THROW(validate_mesh(t, p));
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(s, 30.0) << "validating one " << n << "-gon took " << s << " s";
  // A repeated corner is still found, at the very end of the polygon.
  t.face_vertices.back() = 16;
  try {
    validate_mesh(t, p);
    ADD_FAILURE() << "a repeated corner was not found";
  } catch (const InputError& e) {
    EXPECT_TRUE(contains(e.what(), "face 0 is degenerate: it uses vertex 16 twice")) << e.what();
  }
}
